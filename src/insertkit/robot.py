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
from typing import Protocol, runtime_checkable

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
        (rx, ry, rz), (fx, fy, fz) = self.sensor_offset, w[:3]
        # the cross product written out: np.cross's axis handling costs more than the product, every tick
        w[3] += ry * fz - rz * fy
        w[4] += rz * fx - rx * fz
        w[5] += rx * fy - ry * fx
        return w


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


@runtime_checkable
class SimRobot(Protocol):
    """What a *simulated* robot offers beyond the :class:`Robot` interface.

    Exploration, evaluation protocols and benchmarks need to place the peg, move the
    hole and read the noise-free contact wrench; a real arm cannot, so these are not
    part of :class:`Robot`. Frames and units as in this module: base frame, z up, plate
    top at z = 0, positions in m, time in s.
    """

    def reset(self, tip_position: ArrayLike, hole_xy: ArrayLike | None = None) -> None:
        """Teleport the peg at rest to ``tip_position`` (3,) (m, base frame) and command it
        there; robot time and sequence number restart at 0. ``hole_xy`` (2,) (m) moves the
        hole centre first (None keeps it)."""

    @property
    def hole_xy(self) -> NDArray[np.float64]:
        """(2,) the hole centre (m), base frame."""

    def set_hole_xy(self, hole_xy: ArrayLike) -> None:
        """Move the hole centre to ``hole_xy`` (2,) (m), base frame."""

    @property
    def tip_position(self) -> NDArray[np.float64]:
        """(3,) the true TCP (peg tip centre) position (m), base frame, after the last tick."""

    @property
    def sim_time_s(self) -> float:
        """Simulated time since the last reset (s)."""

    def true_contact_wrench(self) -> NDArray[np.float64]:
        """(6,) noise- and bias-free contact wrench on the peg ``[F, M]`` (N, N*m), base frame,
        moment about the TCP, from the last physics step."""


class SimulatedRobot(Robot, ABC):
    """A :class:`Robot` that is also a :class:`SimRobot`: the nominal type of a simulation
    backend (what :func:`insertkit.robots.make_sim_robot` returns), so that one object can
    be passed to controllers (which take a Robot) and be reset by the caller."""

    @abstractmethod
    def reset(self, tip_position: ArrayLike, hole_xy: ArrayLike | None = None) -> None:
        """See :meth:`SimRobot.reset`."""

    @property
    @abstractmethod
    def hole_xy(self) -> NDArray[np.float64]:
        """See :attr:`SimRobot.hole_xy`."""

    @abstractmethod
    def set_hole_xy(self, hole_xy: ArrayLike) -> None:
        """See :meth:`SimRobot.set_hole_xy`."""

    @property
    @abstractmethod
    def tip_position(self) -> NDArray[np.float64]:
        """See :attr:`SimRobot.tip_position`."""

    @property
    @abstractmethod
    def sim_time_s(self) -> float:
        """See :attr:`SimRobot.sim_time_s`."""

    @abstractmethod
    def true_contact_wrench(self) -> NDArray[np.float64]:
        """See :meth:`SimRobot.true_contact_wrench`."""


class SimRobotWrapper(SimulatedRobot):
    """A :class:`SimulatedRobot` around another one: every call (the Robot interface and the
    simulation extras) goes to ``inner`` unchanged. Wrappers that observe, record or corrupt
    (rendering, timelines, fault injection, benchmarks) override only the calls they change."""

    def __init__(self, inner: SimulatedRobot) -> None:
        self.inner = inner

    @property
    def control_period_s(self) -> float:
        return self.inner.control_period_s

    def read(self) -> RobotState:
        return self.inner.read()

    def command(self, position: ArrayLike, orientation: ArrayLike | None = None) -> None:
        self.inner.command(position, orientation)

    def tare(self) -> None:
        self.inner.tare()

    def stop(self) -> None:
        self.inner.stop()

    def close(self) -> None:
        self.inner.close()

    def reset(self, tip_position: ArrayLike, hole_xy: ArrayLike | None = None) -> None:
        self.inner.reset(tip_position, hole_xy=hole_xy)

    @property
    def hole_xy(self) -> NDArray[np.float64]:
        return self.inner.hole_xy

    def set_hole_xy(self, hole_xy: ArrayLike) -> None:
        self.inner.set_hole_xy(hole_xy)

    @property
    def tip_position(self) -> NDArray[np.float64]:
        return self.inner.tip_position

    @property
    def sim_time_s(self) -> float:
        return self.inner.sim_time_s

    def true_contact_wrench(self) -> NDArray[np.float64]:
        return self.inner.true_contact_wrench()


@runtime_checkable
class PhaseObserver(Protocol):
    """A robot wrapper that wants to know the insertion's phases (a recording).

    The insertion loop's clock (:class:`insertkit.control.insertion.result.PhaseClock`) tells it
    where each attempt begins and every piece of robot time it accounts for, as it accounts for it: the phase ``name``
    ("approach", "contact", "retract", ...) ran from ``start_s`` to ``end_s`` (robot clock, s,
    the :attr:`RobotState.time_s` of the robot the loop drives). Segments arrive in time order
    and do not overlap.
    """

    def observe_phase(self, name: str, start_s: float, end_s: float) -> None:
        """Phase ``name`` ran over [start_s, end_s) of robot time (s)."""

    def observe_attempt(self, attempt: int, start_s: float) -> None:
        """Attempt ``attempt`` (1, 2, ...; the loop's attempt log) begins at robot time ``start_s`` (s)."""


def phase_observer(robot: object) -> PhaseObserver | None:
    """The first :class:`PhaseObserver` in ``robot``'s chain of wrappers (``robot``, ``robot.inner``,
    ...), or None: a recorder below another wrapper (an orientation error, injected faults) still
    hears the phases."""
    r: object | None = robot
    for _ in range(16):  # a chain of wrappers is a few deep; a cycle must not hang the loop
        if r is None:
            return None
        if isinstance(r, PhaseObserver):
            return r
        r = getattr(r, "inner", None)
    return None


@runtime_checkable
class SubstepForcePeak(Protocol):
    """A simulator that can record the peak true contact force over its physics substeps.

    A touchdown impact lasts about one control tick, so sampling
    :meth:`SimRobot.true_contact_wrench` once per tick can miss its peak; benchmarks of
    the force limit use this instead.
    """

    def track_substep_peak(self) -> None:
        """Start (or restart) recording; the peak is reset to 0 N."""

    @property
    def substep_peak_force_n(self) -> float:
        """Largest |F| (N) of the simulated contact force over every physics substep since
        :meth:`track_substep_peak`; 0.0 when not tracking."""


@runtime_checkable
class HandGuiding(Protocol):
    """A robot that an operator can lead by hand (a UR's teach mode, a Franka's guiding mode).

    In teach mode the arm's position servo is off: it holds its own weight and the tool's
    (gravity compensation) and follows the forces of the operator's hand, with the arm's own
    viscous feel. :meth:`~Robot.command` must not be called until :meth:`end_teach_mode`; the
    clock of the recording is :meth:`teach_tick`. The F/T reading stays the wrench on the peg
    from the world below the sensor (the operator holds the arm above it).
    """

    def teach_mode(self) -> None:
        """Release the arm to the operator's hand (the servo's stiffness off, gravity compensated)."""

    def end_teach_mode(self) -> None:
        """Take the arm back: it holds the pose it has now (until the next ``command``)."""

    def teach_tick(self) -> None:
        """Wait one control period while the operator guides the arm (a simulation steps its physics)."""


@runtime_checkable
class ReachCheck(Protocol):
    """A robot that knows where it can put its TCP (an arm's kinematics and its safety limits)."""

    def within_reach(self, position: ArrayLike) -> bool:
        """Whether the TCP can be at ``position`` (3,) (m, base frame) with the peg vertical
        (its axis along the base z, the orientation of every insertion). Moves nothing."""



def _wrapped(robot: object) -> list[object]:
    """``robot`` and the robots it wraps, outermost first (the ``inner`` chain of wrappers such as
    :class:`SimRobotWrapper`)."""
    out: list[object] = []
    r: object | None = robot
    while r is not None and all(r is not o for o in out):
        out.append(r)
        r = getattr(r, "inner", None)
    return out


def hand_guiding(robot: object) -> HandGuiding | None:
    """``robot``, or the first robot it wraps, that has a teach mode (:class:`HandGuiding`); None if none has."""
    return next((r for r in _wrapped(robot) if isinstance(r, HandGuiding)), None)


def reach_check(robot: object) -> ReachCheck | None:
    """``robot``, or the first robot it wraps, that knows its reach (:class:`ReachCheck`); None if none does
    (a Cartesian robot whose axes have no limits, such as the simulated point robot)."""
    return next((r for r in _wrapped(robot) if isinstance(r, ReachCheck)), None)
