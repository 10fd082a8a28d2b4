"""The Robot interface: the one seam between controllers and the world.

Controllers, data collection and evaluation talk only to a :class:`Robot`. The
MuJoCo simulation (:mod:`insertkit.sim`) is the default backend; a real arm is
another subclass behind the same five calls.

Frames and units
----------------
* ``base``: the robot's base frame, z up; the plate's top surface is z = 0 in the
  simulation. Positions in m.
* The TCP is the centre of the peg's bottom face (the tip).
* ``sensor``: the F/T sensor frame, on the wrist above the tip. The wrench in a
  :class:`RobotState` is the *contact wrench acting on the peg* from the world,
  expressed in the sensor frame and taken about the sensor origin, after tare:
  ``[Fx, Fy, Fz, Mx, My, Mz]`` in N and N*m. Pressing the peg down on the plate
  gives Fz > 0 (the plate pushes up on the peg) when the sensor is aligned with
  the base frame.

Timing
------
:meth:`Robot.command` sends the commanded TCP pose for the next control tick and
returns once that tick has elapsed (as a real 280 Hz servo interface blocks), so
one ``command`` call is one control period.
"""

from __future__ import annotations

import enum
from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray


class Health(enum.IntFlag):
    """Health flags a backend reports with each state; OK is no flag set."""

    OK = 0
    SATURATED = enum.auto()  #: a wrench channel reached the sensor's range
    SENSOR_FAULT = enum.auto()  #: the sensor reported an internal error
    NOT_TARED = enum.auto()  #: the sensor has not been tared since start
    PROTECTIVE_STOP = enum.auto()  #: the arm stopped itself


@dataclass(frozen=True, slots=True)
class RobotState:
    """One reading of the robot.

    Attributes:
        time_s: robot clock (s), monotonic.
        seq: sequence number of the sensor packet; advances by one per fresh packet.
        position: (3,) TCP position in the base frame (m).
        orientation: (4,) TCP orientation quaternion (w, x, y, z) in the base frame.
        wrench: (6,) contact wrench on the peg [Fx, Fy, Fz, Mx, My, Mz] (N, N*m),
            in ``wrench_frame`` about its origin, tared.
        commanded_position: (3,) the TCP position last commanded (m), base frame.
        wrench_frame: name of the frame of ``wrench`` ("sensor").
        sensor_rotation: (3, 3) rotation of the sensor frame in the base frame.
        sensor_offset: (3,) position of the sensor origin relative to the TCP, base frame (m).
        health: health flags.
    """

    time_s: float
    seq: int
    position: NDArray[np.float64]
    orientation: NDArray[np.float64]
    wrench: NDArray[np.float64]
    commanded_position: NDArray[np.float64]
    wrench_frame: str = "sensor"
    sensor_rotation: NDArray[np.float64] = field(default_factory=lambda: np.eye(3))
    sensor_offset: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    health: Health = Health.OK

    def wrench_in_base(self) -> NDArray[np.float64]:
        """(6,) the wrench rotated into the base frame, still about the sensor origin."""
        r = self.sensor_rotation
        return np.concatenate([r @ self.wrench[:3], r @ self.wrench[3:]])

    def wrench_at_tcp(self) -> NDArray[np.float64]:
        """(6,) the wrench in the base frame about the TCP: M_tcp = M_s + (p_s - p_tcp) x F."""
        w = self.wrench_in_base()
        return np.concatenate([w[:3], w[3:] + np.cross(self.sensor_offset, w[:3])])


class Robot(ABC):
    """Abstract robot with a Cartesian stiffness controller and a wrist F/T sensor."""

    @property
    @abstractmethod
    def control_period_s(self) -> float:
        """Control period T (s); 1/280 s on the paper's MELFA arm."""

    @abstractmethod
    def read(self) -> RobotState:
        """The latest state. Does not advance time."""

    @abstractmethod
    def command(self, position: ArrayLike, orientation: ArrayLike | None = None) -> None:
        """Command the TCP pose for the next tick and wait one control period.

        Args:
            position: (3,) commanded TCP position in the base frame (m).
            orientation: (4,) quaternion (w, x, y, z); None keeps the current command.
        """

    @abstractmethod
    def tare(self) -> None:
        """Zero the F/T sensor at the current (free-space) load."""

    @abstractmethod
    def stop(self) -> None:
        """Hold the current measured pose and stop following commands until the next ``command``."""

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release resources (connections, viewers)."""

    def __enter__(self) -> Robot:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
