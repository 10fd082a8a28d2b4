"""Validated configuration with the paper's defaults.

Every section is a frozen pydantic model that forbids unknown keys, so a typo in
a TOML file is an error, not a silently ignored value. Units are SI and every
field name carries its unit where it could be ambiguous. ``load_config`` reads
a TOML file; ``Config().to_toml()`` prints the full default configuration
(``insertkit config show``).

Defaults (paper, section VI-A; docs/design/measurements.md): peg 20 mm, hole 22 mm, stiffness
controller Kx = Ky = 10 N/mm and Kz = 2 N/mm at 280 Hz, accommodation on z.
"""

from __future__ import annotations

import json
import math
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

import tomli_w
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError, model_validator

from insertkit.errors import ConfigError

Axis = Literal["x", "y", "z", "rx", "ry", "rz"]
AXES: tuple[str, ...] = ("x", "y", "z", "rx", "ry", "rz")

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]


class _Section(BaseModel):
    """Base of every config section: immutable, no unknown keys, finite numbers."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)


#: validated part ranges: peg sizes of IndustReal's and common assembly parts are
#: 8-16 mm (Tang et al., "IndustReal", RSS 2023) and the paper's 20 mm; 6-40 mm covers them
PEG_SIZE_RANGE_M = (0.006, 0.040)
#: the smallest clearance (radial, or per side) the contact model resolves: the bore is exact to
#: 1 um (sim/scene.py), so 20 um leaves 20x margin; ISO 286 H7/g6 at 10-18 mm is 6-35 um
MIN_CLEARANCE_M = 2e-5
MAX_CHAMFER_M = 0.002


#: the largest peg tilt (deg, per axis) the contact model is validated for (tests/test_tilt_contact.py)
MAX_TILT_DEG = 3.0
#: the largest yaw (deg) of a rectangular peg the contact model supports: the contact region clips
#: the turned face exactly at any yaw; 5 deg covers a gripper's yaw error on a rectangular part and
#: is the range the yaw contact and yaw model are tested over
MAX_YAW_DEG = 5.0


def _tilt_half_width(v: float) -> float:
    if v > MAX_TILT_DEG:
        raise ValueError(f"tilt beyond the {MAX_TILT_DEG} deg the contact model supports")
    return v


def _yaw_half_width(v: float) -> float:
    if v > MAX_YAW_DEG:
        raise ValueError(f"yaw beyond the {MAX_YAW_DEG} deg the contact model supports")
    return v


TiltHalfWidth = Annotated[float, Field(ge=0), AfterValidator(_tilt_half_width)]
YawHalfWidth = Annotated[float, Field(ge=0), AfterValidator(_yaw_half_width)]


class GeometryConfig(_Section):
    """Peg, plate and hole. The plate's top surface is the world plane z = 0.

    ``shape = "round"``: a cylinder of ``peg_diameter_m`` in a hole of ``hole_diameter_m``.
    ``shape = "rectangular"``: a prism of ``peg_size_m = [a, b]`` (x and y side lengths) in a
    rectangular hole of ``hole_size_m = [A, B]`` (a square: a = b), sides along the base x/y.
    Chamfers (45 deg, width in m) apply to both shapes. The plate is a square of half side
    ``plate_half_width_m`` about the hole: nothing supports the peg beyond it.
    """

    shape: Literal["round", "rectangular"] = "round"
    peg_diameter_m: PositiveFloat = 0.020
    hole_diameter_m: PositiveFloat = 0.022
    peg_size_m: tuple[PositiveFloat, PositiveFloat] | None = Field(
        None, description="rectangular: peg side lengths along x and y"
    )
    hole_size_m: tuple[PositiveFloat, PositiveFloat] | None = Field(
        None, description="rectangular: hole side lengths along x and y"
    )
    peg_length_m: PositiveFloat = 0.080
    plate_thickness_m: PositiveFloat = 0.020
    plate_half_width_m: PositiveFloat = Field(0.040, description="half side of the square plate")
    hole_xy_m: tuple[FiniteFloat, FiniteFloat] = (0.0, 0.0)
    hole_chamfer_m: NonNegFloat = Field(0.0, description="45 deg chamfer width on the hole edge")
    peg_chamfer_m: NonNegFloat = Field(0.0, description="45 deg chamfer width on the peg tip edge")

    @model_validator(mode="after")
    def _peg_fits(self) -> GeometryConfig:
        if self.shape == "round":
            self._check_round_fit()
        else:
            self._check_rectangular_fit()
        self._check_chamfers()
        return self

    def _check_round_fit(self) -> None:
        """A round peg: diameter in the validated range, smaller than the hole by the resolvable clearance."""
        lo, hi = PEG_SIZE_RANGE_M
        if self.peg_size_m is not None or self.hole_size_m is not None:
            raise ValueError(
                "geometry.peg_size_m / geometry.hole_size_m are for shape = 'rectangular' "
                "(a round part uses geometry.peg_diameter_m / geometry.hole_diameter_m)"
            )
        if self.peg_diameter_m >= self.hole_diameter_m:
            raise ValueError(
                f"geometry.peg_diameter_m ({self.peg_diameter_m}) must be smaller than "
                f"geometry.hole_diameter_m ({self.hole_diameter_m})"
            )
        if not lo <= self.peg_diameter_m <= hi:
            raise ValueError(f"geometry.peg_diameter_m must be in [{lo}, {hi}] m")
        if self.clearance_m < MIN_CLEARANCE_M - 1e-15:
            raise ValueError(
                "geometry.hole_diameter_m - geometry.peg_diameter_m: the radial clearance "
                f"({self.clearance_m:.3g} m) must be at least {MIN_CLEARANCE_M} m"
            )

    def _check_rectangular_fit(self) -> None:
        """A rectangular peg: both sides in range, each smaller than the hole's by twice the clearance."""
        lo, hi = PEG_SIZE_RANGE_M
        if self.peg_size_m is None or self.hole_size_m is None:
            raise ValueError(
                "geometry.shape = 'rectangular' needs geometry.peg_size_m and geometry.hole_size_m"
            )
        for side, p, h in zip("xy", self.peg_size_m, self.hole_size_m, strict=True):
            if not lo <= p <= hi:
                raise ValueError(f"geometry.peg_size_m ({side}) must be in [{lo}, {hi}] m")
            if p >= h:
                raise ValueError(
                    f"geometry.peg_size_m ({side}: {p}) must be smaller than geometry.hole_size_m ({h})"
                )
            if (h - p) / 2 < MIN_CLEARANCE_M - 1e-15:
                raise ValueError(
                    f"geometry.hole_size_m - geometry.peg_size_m ({side}): the clearance per side "
                    f"({(h - p) / 2:.3g} m) must be at least {MIN_CLEARANCE_M} m"
                )

    def _check_chamfers(self) -> None:
        """Chamfers: each at most MAX_CHAMFER_M, inside the peg, the wall and the plate's thickness."""
        for key, value in (("hole_chamfer_m", self.hole_chamfer_m), ("peg_chamfer_m", self.peg_chamfer_m)):
            if value > MAX_CHAMFER_M:
                raise ValueError(f"geometry.{key} must be in [0, {MAX_CHAMFER_M}] m (got {value})")
        if self.peg_chamfer_m >= self.peg_radius_m:
            raise ValueError("geometry.peg_chamfer_m must be smaller than the peg radius (half its smaller side)")
        hole_half = max(self.hole_half_size_m)
        if hole_half + self.hole_chamfer_m >= self.plate_half_width_m:
            raise ValueError(
                "geometry.hole_chamfer_m is wider than the wall: geometry.plate_half_width_m must "
                "exceed the hole's half size plus geometry.hole_chamfer_m"
            )
        if self.hole_chamfer_m >= self.plate_thickness_m:
            raise ValueError("geometry.hole_chamfer_m must be smaller than geometry.plate_thickness_m")

    @property
    def peg_half_size_m(self) -> tuple[float, float]:
        """Half extents of the peg face along x and y (m): (a, a) for a round peg of radius a."""
        if self.shape == "rectangular" and self.peg_size_m is not None:
            return self.peg_size_m[0] / 2, self.peg_size_m[1] / 2
        return self.peg_diameter_m / 2, self.peg_diameter_m / 2

    @property
    def hole_half_size_m(self) -> tuple[float, float]:
        """Half extents of the hole along x and y (m): (b, b) for a round hole of radius b."""
        if self.shape == "rectangular" and self.hole_size_m is not None:
            return self.hole_size_m[0] / 2, self.hole_size_m[1] / 2
        return self.hole_diameter_m / 2, self.hole_diameter_m / 2

    @property
    def peg_radius_m(self) -> float:
        """Round: the peg radius; rectangular: half the peg's smaller side (m)."""
        return min(self.peg_half_size_m)

    @property
    def hole_radius_m(self) -> float:
        """Round: the hole radius; rectangular: the peg's half smaller side plus the clearance (m)."""
        if self.shape == "rectangular":
            return self.peg_radius_m + self.clearance_m
        return self.hole_diameter_m / 2

    def over_plate(self, xy: Any, hole_xy: tuple[float, float] | None = None) -> bool:
        """True where the tip's centre ``xy`` (2,) (m, base frame; a sequence or an array) lies
        over the plate: within ``plate_half_width_m`` of the hole centre on both axes (the plate
        moves with the hole; default: the nominal ``hole_xy_m``, the few mm a hole is moved by
        are far inside the plate). A tip below the surface elsewhere fell off the plate, not into the hole."""
        hx, hy = self.hole_xy_m if hole_xy is None else hole_xy
        w = self.plate_half_width_m
        return abs(float(xy[0]) - hx) <= w and abs(float(xy[1]) - hy) <= w

    @property
    def clearance_m(self) -> float:
        """Radial clearance (round) or the smaller clearance per side (rectangular) (m): the
        largest misalignment that still drops in (along the tighter axis)."""
        if self.shape == "rectangular":
            p, h = self.peg_half_size_m, self.hole_half_size_m
            return min(h[0] - p[0], h[1] - p[1])
        return self.hole_diameter_m / 2 - self.peg_diameter_m / 2


class SensorConfig(_Section):
    """Wrist force/torque sensor: mounting, noise and bias (an ATI Mini45 by default)."""

    offset_m: PositiveFloat = Field(0.060, description="height of the sensor origin above the peg tip")
    lateral_offset_m: tuple[FiniteFloat, FiniteFloat] = (0.0, 0.0)
    tilt_deg: tuple[FiniteFloat, FiniteFloat] | tuple[FiniteFloat, FiniteFloat, FiniteFloat] = Field(
        (0.0, 0.0),
        description="sensor frame rotation about the peg's x, then y, then z axis ([x, y] or [x, y, z]; "
        "a sensor turned about the tool axis by its mounting bolt pattern is a z rotation)",
    )
    force_gain: PositiveFloat = Field(
        1.0,
        description="the sensor's sensitivity against its data sheet, one factor on every channel (a "
        "strain-gauge bridge's excitation or amplifier gain error scales forces and torques alike); 1: exact",
    )
    noise_force_n: NonNegFloat = 0.05
    noise_torque_nm: NonNegFloat = 0.0005
    bias_force_n: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = (0.3, -0.2, 0.5)
    bias_torque_nm: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = (0.004, -0.003, 0.001)
    range_force_n: PositiveFloat = Field(290.0, description="saturation, per force axis")
    range_torque_nm: PositiveFloat = Field(10.0, description="saturation, per torque axis")
    tare_samples: Annotated[int, Field(ge=1, le=1000)] = Field(8, description="ticks averaged by tare (the latest raw readings)")
    zero_follows_pose: bool | None = Field(
        None,
        description="the sensor's free-space reading moves with the arm's pose by more than its noise (a robot's "
        "built-in sensor, whose gravity and payload compensation is only as good as its model: a UR5e's is accurate "
        "to 4.0 N / 0.3 N*m over its workspace, Universal Robots' UR5e technical specifications): an approach from "
        "far (the DMP's, from the demonstration's start) then pauses in free space at descent.hover_height_m, where "
        "the exploration tared and every re-approach tares, and tares there before its contact; None: true for "
        "robot.backend 'ur-rtde' (getActualTCPForce is the built-in sensor), false otherwise (a wrist sensor "
        "whose tool weight does not turn in its frame)",
    )

    def zero_moves_with_pose(self, backend: str) -> bool:
        """:attr:`zero_follows_pose`, its None resolved for ``backend`` (robot.backend)."""
        return backend == "ur-rtde" if self.zero_follows_pose is None else self.zero_follows_pose


Six = tuple[FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat]
SixNonNeg = tuple[NonNegFloat, NonNegFloat, NonNegFloat, NonNegFloat, NonNegFloat, NonNegFloat]


class ArmConfig(_Section):
    """The simulated UR5e (backend "ur5e", sim/ur5e.py, sim/arm_robot.py).

    The Cartesian stiffness is robot.stiffness_n_per_mm; the rotational stiffness is
    robot.rotational_stiffness_nm_per_rad when set, else ``rotational_stiffness_nm_per_rad`` here
    (an arm's impedance is never rotationally rigid). Joint damping, friction and armature are
    estimates (sim/ur5e.py says why).
    """

    base_position_m: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = Field(
        (0.5, 0.13, 0.0), description="arm base (DH frame 0) in the scene frame (plate top z = 0)"
    )
    base_yaw_deg: FiniteFloat = 0.0
    rotational_stiffness_nm_per_rad: PositiveFloat = Field(
        500.0, description="used when robot.rotational_stiffness_nm_per_rad is None"
    )
    joint_damping_nms_per_rad: SixNonNeg = (2.0, 2.0, 2.0, 0.5, 0.5, 0.5)
    joint_friction_nm: SixNonNeg = Field(
        (0.1, 0.1, 0.1, 0.02, 0.02, 0.02), description="residual Coulomb friction after compensation"
    )
    joint_armature_kgm2: SixNonNeg = (0.1, 0.1, 0.1, 0.02, 0.02, 0.02)
    posture_deg: Six = Field(
        (0.0, -60.0, 110.0, -140.0, -90.0, 0.0), description="seed of the inverse kinematics (elbow up, tool down)"
    )


class RtdeConfig(_Section):
    """The real UR arm through ur_rtde (backend "ur-rtde", hardware/ur_rtde.py)."""

    frequency_hz: PositiveFloat = Field(500.0, description="RTDE / servoL rate (an e-Series: 500 Hz)")
    servo_lookahead_s: Annotated[float, Field(ge=0.03, le=0.2)] = Field(
        0.03, description="servoL lookahead_time (ur_rtde's range 0.03-0.2 s; short: less lag)"
    )
    servo_gain: Annotated[float, Field(ge=100, le=2000)] = Field(300.0, description="servoL gain (100-2000)")
    connect_timeout_s: PositiveFloat = Field(5.0, description="give up on an unreachable host after this")
    command_timeout_s: PositiveFloat = Field(
        5.0,
        description="longest wait for a blocking ur_rtde command (servoStop, stopScript, zeroFtSensor, teachMode, "
        "endTeachMode, isPoseWithinSafetyLimits): a UR answers in milliseconds, and a controller that went away "
        "under the call would leave ur_rtde waiting and reconnecting for minutes; past it the link counts as lost",
    )
    plate_origin_m: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = Field(
        (0.0, 0.0, 0.0), description="insertkit's origin (the plate top above the hole area) in the UR base frame"
    )
    force_sign: Literal[1, -1] = Field(1, description="getActualTCPForce times this is the force on the peg")
    max_step_m: PositiveFloat = Field(0.002, description="refuse a commanded TCP jump larger than this per tick")


class Ros2Config(_Section):
    """An arm behind a ROS 2 Cartesian compliance (or impedance) controller (backend "ros2", hardware/ros2.py).

    The topic defaults are FZI cartesian_controllers' conventions for a controller named
    ``cartesian_compliance_controller``: it subscribes ``<name>/target_frame`` (PoseStamped) and
    ``<name>/ft_sensor_wrench`` (WrenchStamped, the sensor's stream) and publishes ``<name>/current_pose``.
    """

    target_topic: str = Field(
        "/cartesian_compliance_controller/target_frame",
        description="geometry_msgs/PoseStamped insertkit publishes: the commanded TCP pose, frame base_frame (m)",
    )
    pose_topic: str = Field(
        "/cartesian_compliance_controller/current_pose",
        description="geometry_msgs/PoseStamped insertkit reads: the measured TCP (peg tip) pose, frame base_frame (m)",
    )
    wrench_topic: str = Field(
        "/cartesian_compliance_controller/ft_sensor_wrench",
        description="geometry_msgs/WrenchStamped insertkit reads: the raw (untared) F/T reading in the sensor frame "
        "(N, N*m); insertkit tares it itself (the mean of the last sensor.tare_samples messages)",
    )
    base_frame: str = Field("base_link", description="frame_id of the target (FZI: the controller's robot_base_link)")
    plate_origin_m: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = Field(
        (0.0, 0.0, 0.0), description="insertkit's origin (the plate top above the hole area) in base_frame (m), axes parallel"
    )
    force_sign: Literal[1, -1] = Field(1, description="the wrench message times this is the wrench on the peg from the world")
    state_qos: Literal["sensor_data", "reliable"] = Field(
        "sensor_data", description="QoS of the pose and wrench subscriptions: sensor_data (best effort, matches any "
        "publisher) or reliable; history keep-last qos_depth, volatile",
    )
    target_qos: Literal["reliable", "best_effort"] = Field(
        "reliable", description="QoS of the target publisher (reliable matches FZI's default-QoS subscription)"
    )
    qos_depth: Annotated[int, Field(ge=1, le=100)] = Field(1, description="keep-last history depth of every topic")
    pacing: Literal["wall", "stream"] = Field(
        "wall",
        description="wall: each command lasts at least one control period of wall-clock time (a controller that "
        "runs on its own clock, a real arm); stream: a command lasts until a pose and wrench newer than it arrive "
        "(a stand-in that steps once per target, insertkit ros2-sim)",
    )
    connect_timeout_s: PositiveFloat = Field(
        3.0, description="give up when no pose and wrench message arrived within this (s) of connecting (a controller "
        "publishes at its rate, 100 Hz or more; local discovery takes well under a second)"
    )
    state_timeout_s: PositiveFloat = Field(
        0.5, description="the most a command waits for a pose and wrench newer than it (s); then the reading is stale"
    )
    lost_after_s: PositiveFloat = Field(
        0.25, description="no wrench message for this long (s, wall clock): the stream is lost (Health.SENSOR_FAULT)"
    )
    max_step_m: PositiveFloat = Field(
        0.002, description="refuse a target farther than this (m) from both the last target and the measured TCP"
    )
    node_name: str = Field("insertkit", description="name of insertkit's ROS 2 node")


class UrEmulatorConfig(_Section):
    """The UR controller emulator (``insertkit ur-emulator``, emulation/): the simulated UR5e served on UR's
    protocols. A test instrument; the ranges below are a UR5e's published figures where named, else estimates."""

    servo_stiffness_n_per_mm: PositiveFloat = Field(
        100.0,
        description="Cartesian stiffness of the emulated position servo (N/mm): an ESTIMATE of a UR5e's TCP "
        "stiffness, the order of its harmonic drives' torsional stiffness (~3e4 N*m/rad, Harmonic Drive CSF-25 "
        "catalogue K3) over a ~0.5 m lever, three joints in series",
    )
    servo_rotational_stiffness_nm_per_rad: PositiveFloat = Field(
        5000.0, description="rotational stiffness of the emulated servo at the TCP (N*m/rad): an estimate, wrist drives"
    )
    force_limit_n: PositiveFloat = Field(
        150.0, description="the robot's own safety force limit (N): |F| at the TCP above it is a protective stop "
        "(UR e-Series default, normal mode)",
    )
    tcp_speed_limit_m_s: PositiveFloat = Field(
        1.5, description="TCP speed limit (m/s): the servo's set-point is slowed to it (UR e-Series default)"
    )
    joint_speed_limit_rad_s: PositiveFloat = Field(
        3.14, description="joint speed limit (rad/s): faster is a protective stop (UR5e: 180 deg/s)"
    )
    ft_noise_force_n: NonNegFloat = Field(
        0.3, description="white noise (1 sigma, N) on each getActualTCPForce force sample: an estimate"
    )
    ft_noise_torque_nm: NonNegFloat = Field(0.01, description="white noise (1 sigma, N*m) on each torque sample: an estimate")
    ft_offset_force_n: NonNegFloat = Field(
        4.0, description="amplitude (N) of the pose-dependent force offset: the UR5e datasheet's F/T accuracy (4.0 N)"
    )
    ft_offset_torque_nm: NonNegFloat = Field(
        0.3, description="amplitude (N*m) of the pose-dependent torque offset: the datasheet's torque accuracy (0.3 N*m)"
    )
    ft_drift_n_per_sqrt_s: NonNegFloat = Field(
        0.04, description="random-walk drift of each force axis (N/sqrt(s)): ~1 N in 10 min, an estimate"
    )
    ft_drift_nm_per_sqrt_s: NonNegFloat = Field(0.002, description="random-walk drift of each torque axis (N*m/sqrt(s))")
    teach_damping_n_s_per_m: PositiveFloat = Field(
        200.0, description="teach mode: the arm moves at F / this (m/s) under an external force F (N): an estimate"
    )
    seed: Annotated[int, Field(ge=0)] = Field(0, description="seed of the emulated sensor's noise, offset and drift")


class RobotConfig(_Section):
    """The robot's own Cartesian stiffness controller (paper, section VI-A)."""

    backend: Literal["point", "ur5e", "ur-rtde", "ros2"] = Field(
        "point", description="point: the MuJoCo point robot; ur5e: the simulated UR5e; ur-rtde: a real UR arm; "
        "ros2: an arm behind a ROS 2 Cartesian compliance controller (robot.ros2)"
    )
    host: str | None = Field(None, description="ur-rtde: the robot's (or URSim's) IP address or host name")

    control_rate_hz: PositiveFloat = 280.0
    stiffness_n_per_mm: tuple[PositiveFloat, PositiveFloat, PositiveFloat] = (10.0, 10.0, 2.0)
    rotational_stiffness_nm_per_rad: PositiveFloat | None = Field(
        None, description="None: a rotationally rigid wrist (the default, 'stiff')"
    )
    damping_ratio: PositiveFloat = Field(1.0, description="damping of the Cartesian impedance (1: critical)")
    grasp_tilt_deg: tuple[float, float] = Field(
        (0.0, 0.0),
        description="deg: the peg's tilt in the grasp, about the TCP's x axis then its y axis (R_x R_y), the "
        "rest orientation of a compliant wrist's spring for an identity command; needs "
        "rotational_stiffness_nm_per_rad (a rigid wrist holds the peg upright)",
    )
    mass_kg: PositiveFloat = Field(1.0, description="effective moving mass of the arm at the TCP")
    tool_mass_kg: PositiveFloat = Field(0.1, description="peg below the sensor; tared away")
    arm: ArmConfig = ArmConfig()
    rtde: RtdeConfig = RtdeConfig()
    ros2: Ros2Config = Ros2Config()
    safe_height_m: PositiveFloat = Field(
        0.03,
        description="tip height above the plate: the top of the guarded zone (safety.contact_guard_height_m "
        "None) and, for a robot that is not a simulation (a real arm), the height of the high route of the "
        "supervised moves between trials when it is quicker than crossing low; "
        "a simulation resets instead",
    )

    @model_validator(mode="after")
    def _grasp_tilt_needs_wrist(self) -> RobotConfig:
        tx, ty = self.grasp_tilt_deg
        if (tx != 0.0 or ty != 0.0) and self.rotational_stiffness_nm_per_rad is None:
            raise ValueError("robot.grasp_tilt_deg needs a compliant wrist (robot.rotational_stiffness_nm_per_rad)")
        if max(abs(tx), abs(ty)) > 10.0:
            raise ValueError(f"robot.grasp_tilt_deg must be within +-10 deg (got {self.grasp_tilt_deg})")
        return self

    @model_validator(mode="after")
    def _host_for_real_arm(self) -> RobotConfig:
        if self.backend == "ur-rtde" and not self.host:
            raise ValueError("robot.host must name the robot (IP or host name) when robot.backend = 'ur-rtde'")
        return self

    @property
    def control_period_s(self) -> float:
        return 1.0 / self.control_rate_hz

    @property
    def stiffness_n_per_m(self) -> tuple[float, float, float]:
        return tuple(1000.0 * k for k in self.stiffness_n_per_mm)  # type: ignore[return-value]


class ContactConfig(_Section):
    """Elastic-foundation contact of the peg's bottom face on the plate (see sim/contact/foundation.py)."""

    foundation_modulus_n_per_m3: PositiveFloat = 1e10
    foundation_damping_n_s_per_m3: NonNegFloat = 2e6
    friction: NonNegFloat = Field(0.3, description="Coulomb coefficient of the peg on the plate (dry steel: 0.1-0.8)")
    friction_slip_m_s: PositiveFloat = Field(1e-4, description="regularisation of Coulomb friction")
    max_penetration_m: PositiveFloat = Field(1e-3, description="foundation layer depth (force cap)")
    chamfer_modulus_n_per_m3: PositiveFloat = Field(
        1e12, description="Winkler modulus of chamfer (edge) contacts: small areas, so stiffer"
    )
    edge_stiffness_n_per_m: PositiveFloat = Field(
        1e6, description="normal stiffness floor of a small contact region (the peg on the hole's edge)"
    )
    quadrature_sectors: Annotated[int, Field(ge=16, le=4096)] = Field(
        360, description="angular sectors of the general (tilt/chamfer) foundation quadrature"
    )
    path: Literal["auto", "quadrature"] = Field(
        "auto", description="auto: closed forms where exact; quadrature: always the polar quadrature (validation)"
    )


class SimConfig(_Section):
    """MuJoCo integration settings."""

    substeps: Annotated[int, Field(ge=1, le=64)] = Field(4, description="MuJoCo steps per control tick")
    solver_iterations: Annotated[int, Field(ge=1, le=1000)] = Field(50, description="MuJoCo constraint solver iterations")
    wall_segments: Annotated[int, Field(ge=8, le=1024)] | None = Field(
        None, description="boxes in the ring that forms a round hole's bore; None: enough for a bore exact to 1 um"
    )
    contact: ContactConfig = ContactConfig()
    friction_model: Literal["regularised", "stiction"] = Field(
        "regularised",
        description="regularised: the foundation's memoryless Coulomb law; stiction: an elasto-plastic "
        "bristle that sticks below mu*F_n, so lateral forces keep a history",
    )
    stiction_stiffness_n_per_m: PositiveFloat = Field(
        2e5, description="tangential contact stiffness k_t of the stiction model (pre-sliding mu*F_n/k_t)"
    )
    bore_contact: Literal["walls", "two_point"] = Field(
        "walls",
        description="the peg in the bore with a compliant wrist. walls: the analytic top of the bore above "
        "MuJoCo's wall ring; two_point: rigid round parts (docs/contact-model.md): the peg's rim on the bore "
        "wall, the hole chamfer and the plate's top edge, the bore's top edge on the peg's side, each a "
        "point contact with Coulomb stick-slip friction (one- and two-point contact, wedging, jamming)",
    )


class AccommodationConfig(_Section):
    """Generalized accommodation controller, eq. (1) of the paper.

    x_c[k] = x_c[k-1] + dx_r[k] + sum_{i<=k} gamma^(k-i) K_a f[i]; with a reference
    advancing at speed v the contact force converges to v*T*(1-gamma)/K_a.
    """

    axes: tuple[Axis, ...] = Field(("z",), description="axes the accommodation law acts on (x, y, z, rx, ry, rz)")
    gamma: Annotated[float, Field(gt=0, lt=1)] = Field(
        0.5, description="forgetting factor of eq. (1), in (0, 1): the steady force scales with 1 - gamma"
    )
    gain_m_per_n: PositiveFloat = Field(2.0e-6, description="K_a: position correction per newton per control step")
    approach_speed_m_s: PositiveFloat = Field(0.010, description="reference speed v in contact")
    max_correction_m_per_tick: PositiveFloat = Field(
        2e-4, description="bound on the accommodation correction per tick (spike guard)"
    )

    def predicted_force_n(self, control_period_s: float) -> float:
        """Steady contact force v*T*(1-gamma)/K_a (N)."""
        return self.approach_speed_m_s * control_period_s * (1 - self.gamma) / self.gain_m_per_n


class SafetyConfig(_Section):
    """Safety supervisor below every strategy: force, torque and drift limits, the guard and clear zone."""

    force_limit_n: PositiveFloat = Field(30.0, description="hard contact-force limit, |F|")
    torque_limit_nm: PositiveFloat = Field(3.0, description="hard contact-torque limit, |M|")
    stale_ticks: Annotated[int, Field(ge=1, le=1000)] = Field(
        5, description="sequence number not advancing for this many ticks is a fault"
    )
    drift_tolerance_n: PositiveFloat = Field(0.5, description="free-space |F| after retract")
    drift_tolerance_nm: PositiveFloat = Field(0.02, description="free-space |M| after retract")
    noise_false_alarm: Annotated[float, Field(gt=0, lt=0.5)] = Field(
        1e-6,
        description="probability that sensor noise alone trips a noise-scaled check on one reading: once the "
        "noise has been measured in free space after the tare, the drift tolerances are at least the "
        "(1 - p) quantile of the norm of a window mean of pure noise (chi, 3 degrees of freedom) and the "
        "sensor-mismatch tolerance at least the two-sided (1 - p) quantile of one reading's Fz noise",
    )
    mismatch_tolerance_n: NonNegFloat = Field(
        8.0, description="|Fz(sensor) - Kz*(z - z_c)| above this is a sensor fault; 0: no cross-check"
    )
    mismatch_ticks: Annotated[int, Field(ge=1, le=10000)] = Field(
        42, description="ticks the disagreement must persist (filters impacts and tracking lag)"
    )
    soft_limit_fraction: Annotated[float, Field(gt=0, le=1)] = Field(
        0.8, description="the stop threshold is this fraction of the hard limits (margin for the ticks a stop takes)"
    )
    contact_safe_speed_m_s: PositiveFloat | None = Field(
        0.002,
        description="m/s: the highest TCP reference speed of a free-space move below robot.safe_height_m above "
        "the expected plate surface, where it may strike a surface (a misplaced plate, a part on it; rising "
        "vertical retracts excepted): a strike at speed v on a stiff surface peaks at F ~ v*sqrt(k m) within a "
        "millisecond, before any reading can stop it (simulated UR5e, rigid box: 11 kN per m/s vertically), "
        "so 2 mm/s: ~23 N, under the 24 N soft limit; None: no cap",
    )
    contact_safe_lateral_speed_m_s: PositiveFloat | None = Field(
        0.004,
        description="m/s: the same for a horizontal move (the loops' lateral moves near the plate), whose worst "
        "strike has a horizontal normal on the arm's lighter lateral axes (simulated UR5e: 5.6 kN per m/s, so "
        "4 mm/s: ~22 N); None: contact_safe_speed_m_s",
    )
    move_force_limit_n: PositiveFloat | None = Field(
        12.0,
        description="N: |F| at which a free-space move that started unloaded stops, below the "
        "soft limit: it expects no contact at all, and a contact sliding under a growing load on a rigid surface "
        "chatters, its true peak up to 1.7x the reading (simulated UR5e); a loaded start follows its load down to "
        "this; None: the soft limit",
    )
    clear_radius_m: NonNegFloat | None = Field(
        None,
        description="m: TCP radius about the hole estimate (the camera's; the nominal hole for the exploration) "
        "inside which the cell holds nothing but the plate (a disc of this radius plus the peg's half-width, "
        "up to robot.safe_height_m): there a horizontal or rising move runs at its own speed; outside it the "
        "caps above apply, also to a descent's free part, the spiral's and the slide's speed and the finishing "
        "searches. None: insertion.max_divergence_m (15 mm), the area that every "
        "strategy already lands the peg on (the loop's reach; spiral search's spiral.max_radius_m, slid over in "
        "contact at 10 mm/s); 0: a cluttered cell, every move near the plate capped",
    )
    contact_guard_height_m: PositiveFloat | None = Field(
        None,
        description="m above the expected plate surface: the top of the zone where safety.contact_safe_speed_m_s "
        "applies; None: robot.safe_height_m (above it is free space by the cell's set-up); a large value "
        "(e.g. 10) caps every free-space move",
    )

    @property
    def soft_force_limit_n(self) -> float:
        """|F| (N) at which a descent is stopped: below the hard limit by the stop's margin."""
        return self.soft_limit_fraction * self.force_limit_n

    @property
    def soft_torque_limit_nm(self) -> float:
        """|M| (N*m) at which a descent is stopped."""
        return self.soft_limit_fraction * self.torque_limit_nm


class SteadyStateConfig(_Section):
    """Online quasi-static wrench detector (moving window)."""

    window_s: PositiveFloat = 0.2
    force_tolerance_n: PositiveFloat = Field(0.02, description="max change of the window mean, force")
    torque_tolerance_nm: PositiveFloat = Field(0.0005, description="same for torques")
    min_contact_force_n: PositiveFloat = Field(1.0, description="|Fz| below this is free space")
    noise_sigmas: NonNegFloat = Field(
        2.0,
        description="tolerances are at least this many standard deviations of the difference of two "
        "window means, from the noise measured in free space after the tare; 0: absolute tolerances only",
    )
    contact_sigmas: NonNegFloat = Field(
        5.0, description="contact needs base-frame Fz above this many noise standard deviations too"
    )


class DescentConfig(_Section):
    """One descent attempt onto the hole."""

    hover_height_m: PositiveFloat = Field(0.004, description="start height of the tip above the plate")
    insert_depth_m: PositiveFloat = Field(0.005, description="tip depth below the plate that counts as inserted")
    retract_height_m: PositiveFloat = Field(0.004, description="tip height after a vertical retract")
    max_duration_s: PositiveFloat = Field(30.0, description="cap on one attempt (the paper's 30 s)")
    retract_speed_m_s: PositiveFloat = 0.02
    move_speed_m_s: PositiveFloat = 0.02
    touchdown_force_n: PositiveFloat | None = Field(
        6.0,
        description="target peak of the touchdown impact; the reference slows near the expected contact "
        "height so that v*(sqrt(k_c*m) + c_c) stays below it (k_c, c_c: the plate's stiffness and damping "
        "under the whole peg face); None: no slowing",
    )
    touchdown_band_m: NonNegFloat = Field(
        0.001, description="the slow zone starts this far above the highest expected plate surface"
    )


class JamConfig(_Section):
    """Jam and wedge detection in the bore and its bounded recovery (control/safety/jam.py)."""

    enabled: bool = Field(True, description="watch the descent in the bore for a stall (force rising, depth not)")
    bore_margin_m: PositiveFloat = Field(
        3e-4, description="m: the tip counts as in the bore this far below the bore's top edge (plate less chamfer)"
    )
    window_s: PositiveFloat = Field(0.15, description="s: the window over which the tip's progress is judged")
    progress_fraction: Annotated[float, Field(gt=0, lt=1)] = Field(
        0.25, description="stalled: the tip followed less than this fraction of the reference's descent in the window"
    )
    min_force_n: PositiveFloat = Field(2.0, description="N: a stall needs the contact to push back with more than this")
    force_fraction: Annotated[float, Field(gt=0, le=1)] = Field(
        0.6, description="in the bore, Fz at this fraction of safety.force_limit_n is a stall at once"
    )
    max_recoveries: Annotated[int, Field(ge=0, le=20)] = Field(
        5, description="recoveries (realign, back off, re-descend with a wiggle) before the descent ends jammed/wedged "
        "(on the 8.04 mm hole with grasp tilts to 1.5 deg, 1.2 are needed on average; a few trials need a fourth)"
    )
    backoff_m: PositiveFloat = Field(
        5e-4, description="m: a recovery lifts the reference this far above the bore's top edge (out of the bore)"
    )
    realign_gain: NonNegFloat = Field(
        1.0, description="the realignment turns the command by gain times the estimated tilt in the grasp, "
        "M_tip / K_theta plus the two-point contact's (D - d) / depth (0: no realignment)"
    )
    max_tilt_deg: PositiveFloat = Field(
        3.0, description="deg: the largest tilt in the grasp the realignment assumes (caps the two-point estimate "
        "(D - d) / depth, which grows without bound at a stall just inside the bore)"
    )
    wiggle_deg: NonNegFloat = Field(0.25, description="deg: amplitude of the compliant wiggle on re-descent (0: none)")
    wiggle_hz: PositiveFloat = Field(5.0, description="Hz: the wiggle's frequency (two tilt axes in quadrature)")
    wiggle_s: NonNegFloat = Field(0.4, description="s: how long the wiggle lasts on each re-descent")
    wedge_pull_n: PositiveFloat = Field(
        1.5, description="N: a back-off in which the contact holds the peg down by more than this, the tip not rising, "
        "is a wedge (the bore holds the peg against the arm)"
    )


class ExplorationConfig(_Section):
    """Self-supervised data collection (paper, section VI-A)."""

    trials: Annotated[int, Field(ge=1)] = Field(1200, description="exploration trials to collect (collect --trials overrides)")
    radius_m: PositiveFloat | None = Field(None, description="R; None: the peg radius")
    region: Literal["square", "disc"] = "square"
    approach: Literal["straight", "dmp"] = "straight"
    transfer_speed_m_s: PositiveFloat = Field(
        0.05, description="free-space move between two trials on a real arm (robot-time accounting, collect --json)"
    )
    tilt_deg: TiltHalfWidth = Field(
        0.0, description="labelled peg tilt T: uniform in [-T, T] about x and about y (needs "
        "robot.rotational_stiffness_nm_per_rad); 0: untilted"
    )
    yaw_deg: YawHalfWidth = Field(
        0.0, description="labelled yaw of a rectangular peg about its axis, uniform in [-Y, Y] (Y <= 5; an "
        "unchamfered rectangular part on the point robot's rigid wrist); 0: aligned"
    )
    strategy: Literal["uniform", "active"] = Field(
        "uniform",
        description="uniform: every d drawn at random in the region (the paper's protocol); active: a space-filling "
        "first batch, then batches aimed where the model is least sure of the direction (insertkit.learning.active)",
    )
    stop_at_accuracy: Annotated[float, Field(gt=0.5, le=1.0)] | None = Field(
        None,
        description="active strategy: stop collecting once the estimated direction accuracy per axis over the "
        "uniform region (leave-one-out on the trials so far, stratified by the distance to the axis; no held-out "
        "trials) reaches this on both axes; None: run every trial",
    )
    active_initial_trials: Annotated[int, Field(ge=1)] = Field(
        8, description="active strategy: trials of the first, space-filling batch (scrambled Sobol design)"
    )
    active_batch_trials: Annotated[int, Field(ge=1)] = Field(
        4,
        description="active strategy: trials planned per model refit; they run in parallel on --workers, and the "
        "data do not depend on the worker count",
    )
    active_candidates: Annotated[int, Field(ge=16, le=65536)] = Field(
        1024, description="active strategy: Sobol candidate aims scored per batch (and for the accuracy estimate)"
    )


class ModelConfig(_Section):
    """Gaussian-process models of the misalignment (RBF + White kernel)."""

    length_scale: PositiveFloat = Field(1.0, description="initial RBF length scale (standardised inputs)")
    noise_level: PositiveFloat = Field(0.1, description="initial White-kernel noise level (standardised targets)")
    n_restarts_optimizer: Annotated[int, Field(ge=0, le=20)] = Field(
        1, description="extra seeded starts of the hyperparameter fit"
    )
    max_train_points: Annotated[int, Field(ge=10)] = Field(
        600,
        description="the most trials an exact GP holds (its n x n kernel matrix; one prediction costs O(n^2), "
        "CPU p99 0.8 ms at 600): method auto fits the exact GP up to this many trials and the inducing-point GP "
        "on every trial beyond; method exact keeps a seeded subsample of this many",
    )
    method: Literal["auto", "exact", "sparse"] = Field(
        "auto",
        description="auto: the exact GP while the trials fit in max_train_points, else the inducing-point GP on "
        "every trial; exact: always the exact GP (a seeded subsample beyond max_train_points); sparse: always "
        "the inducing-point GP (DTC; memory n * inducing_points)",
    )
    inducing_points: Annotated[int, Field(ge=10)] = Field(
        500,
        description="m, the inducing inputs of the sparse GP (a seeded subset of the training wrenches): fit "
        "O(n m^2) time and n m memory, one prediction O(m^2)",
    )
    anisotropic: bool = Field(True, description="one RBF length scale per wrench component (ARD)")
    hyperopt_points: Annotated[int, Field(ge=10)] = Field(
        400, description="hyperparameters are fitted on a seeded subsample of at most this many trials"
    )
    moment_transform: Literal["none", "signed_sqrt"] = Field(
        "none",
        description="none: the paper's wrench as the input; signed_sqrt: Mx, My -> sign(M) sqrt(|M| / 1 N*m), "
        "which spreads the small moments just beyond a rectangular part's blind band apart",
    )


class InsertionConfig(_Section):
    """Corrective insertion loop (paper, section VI-D)."""

    step_m: PositiveFloat = Field(0.002, description="unit correction step per axis")
    step_shrink: Annotated[float, Field(gt=0, lt=1)] = Field(0.5, description="factor on an axis's step when its sign flips")
    min_step_m: PositiveFloat = 0.0005
    max_attempts: Annotated[int, Field(ge=1, le=1000)] = Field(10, description="descents before the loop gives up")
    max_divergence_m: PositiveFloat = 0.015
    familiarity_min: Annotated[float, Field(ge=0, lt=1)] = Field(
        0.01,
        description="a reading whose familiarity to the model (a conformal p-value: the fraction of training "
        "readings at least as far from their neighbours) is below this is unfamiliar: the one-shot does not "
        "jump by the mean (a sign step instead); for in-domain readings this is the fraction falsely called "
        "unfamiliar; 0: every reading is familiar",
    )
    unfamiliar_limit: Annotated[int, Field(ge=1, le=1000)] = Field(
        3, description="the loop stops with reason 'unfamiliar' after this many unfamiliar readings in a row"
    )
    contradiction_factor: NonNegFloat = Field(
        3.0,
        description="the loop stops with reason 'unfamiliar' at once where a reading and the step taken since the "
        "last one disagree by more than this times their combined calibrated 95% half-widths and by more than "
        "step_m on some axis (the model reads another cell: a sensor turned or moved on its mount); 0: never",
    )
    strategy: Literal["sign", "regression", "oneshot"] = Field(
        "sign",
        description="sign: the paper's unit steps; regression: jump by the GP mean first; "
        "oneshot: move by the GP mean when its std is small, sign steps otherwise",
    )
    confidence: Annotated[float, Field(ge=0, le=0.5)] = Field(
        0.3, description="regression strategy: use the GP mean only where |P(d>0) - 1/2| >= this"
    )
    oneshot_max_std_m: PositiveFloat = Field(
        0.0005, description="oneshot strategy: move by the GP mean when its predictive std is below this on both axes"
    )
    oneshot_retract_height_m: PositiveFloat = Field(
        0.001, description="oneshot strategy: tip height above the plate for the lateral move (only as high as needed)"
    )
    oneshot_move_speed_m_s: PositiveFloat = Field(
        0.05, description="oneshot strategy: mean speed of the free-space retract and lateral move"
    )
    oneshot_motion: Literal["hop", "slide"] = Field(
        "hop",
        description="oneshot strategy: how the peg gets to the new aim after a reading on the plate: hop: retract to "
        "oneshot_retract_height_m, lateral move (at oneshot_move_speed_m_s inside the clear zone, "
        "safety.clear_radius_m; beyond it capped by the obstacle guard, safety.contact_safe_lateral_speed_m_s), "
        "re-approach; slide: in contact, pressed by the accommodation "
        "controller, at slide_speed_m_s (no retract, lift or free-space move)",
    )
    slide_speed_m_s: PositiveFloat = Field(
        0.002,
        description="oneshot slide: peak speed (m/s) of the in-contact slide. A slide that meets a rigid box on the "
        "plate strikes it like a free-space move (F ~ v sqrt(k m)): true substep peaks on the simulated UR5e, 4 "
        "directions, 10.5-20.5 N at 2 mm/s, up to 34 N at 4 mm/s and 63 N at 10 mm/s (tests/test_slide.py; "
        "the measurement is recorded in CHANGELOG.md), so 2 mm/s, the guard's safety.contact_safe_speed_m_s; "
        "a faster slide is obstacle-safe only "
        "inside a declared clear zone (safety.clear_radius_m; a path that leaves it runs at the guard's speed)",
    )
    finish: Literal["auto", "none", "spiral", "yaw_sweep", "posterior"] = Field(
        "auto",
        description="the loop's last step for fits tighter than its resolution, "
        "a bounded local search: none; spiral: a short bounded spiral once the model's signs "
        "bracket the hole; yaw_sweep: that spiral, then again at each yaw of a grid over "
        "insertion.yaw_search_deg (a rectangular peg); posterior: a spiral about the model's "
        "posterior hole estimate, out to its std, after the first reading (for a tilted peg); "
        "auto: yaw_sweep where yaw_search_deg > 0, else posterior where the world draws an unknown tilt "
        "(camera.tilt_error_deg, variability.grasp_tilt_deg), else spiral where clearance + hole chamfer is "
        "below what the loop's min_step_m can hit, none elsewhere",
    )
    tilt_tolerance_deg: PositiveFloat = Field(
        0.5, description="with a tilt model: the loop turns the peg by the opposite of the predicted tilt "
        "when it exceeds this about x or y"
    )
    yaw_tolerance_deg: PositiveFloat = Field(
        0.5, description="with a yaw model (a rectangular peg): the loop turns the peg about its axis by the "
        "opposite of the predicted yaw when it exceeds this and the yaw GP's std"
    )
    yaw_search_deg: YawHalfWidth = Field(
        0.0, description="a rectangular peg: the yaw range [-Y, Y] (deg, the peg's yaw tolerance as the cell "
        "knows it) the yaw_sweep finish covers when the spiral at the loop's yaw misses; 0: no sweep"
    )


class ReadingConfig(_Section):
    """When the wrench the model reads is taken.

    ``steady`` (the paper): when the steady-state detector fires. ``early``: ``read_time_s``
    after first contact, the mean over the last ``window_s``, scaled by the accommodation
    controller's known steady force over its own Fz (control/sensing/early_reading.py); the same
    reading ends an exploration trial, so the model trains on the features it is given.
    """

    mode: Literal["steady", "early"] | None = Field(
        None,
        description="steady: wait for the steady state; early: read_time_s after the contact carries the peg; "
        "None (unset): the strategy's reading, early for insertion.strategy = 'oneshot' (the fast path), "
        "steady otherwise (Config.reading_mode)",
    )
    read_time_s: PositiveFloat = Field(0.15, description="early: time after first contact (Fz > min_contact_force_n)")
    window_s: PositiveFloat = Field(0.05, description="early: the reading is the mean wrench over this window")


class SpiralConfig(_Section):
    """Spiral search, the industry's baseline (control/laws/spiral.py): press, then an Archimedean spiral."""

    force_n: PositiveFloat = Field(8.0, description="contact force held by the accommodation controller during the search")
    pitch_m: PositiveFloat | None = Field(
        None, description="radial advance per turn; None: min(2 mm, 2 x radial clearance + hole chamfer)"
    )
    speed_m_s: PositiveFloat = Field(0.010, description="tangential speed along the spiral")
    max_radius_m: PositiveFloat = Field(0.015, description="the spiral stops growing here")
    budget_s: PositiveFloat = Field(30.0, description="search time after first contact")


class RenderedCameraConfig(_Section):
    """The rendered overhead camera (``camera.model = "rendered"``; sim/rendered_camera.py).

    A pinhole camera ``height_m`` above the nominal hole, looking straight down, image x along
    base +x and image up along base +y, principal point at the image centre. Its *true* pose is
    the nominal one moved by ``calibration_error_m`` (base frame) and rotated by
    ``calibration_error_deg`` (about base x, y, z); detections are mapped to the base frame with
    the *nominal* pose, so the difference is the estimate's bias. The default translation,
    -(4 mm at 35 deg), makes the estimate's bias the error model's ``camera.bias_m`` at
    ``camera.bias_direction_deg`` (what the paper saw), so both camera models agree on average.
    """

    image_size_px: tuple[Annotated[int, Field(ge=64, le=4096)], Annotated[int, Field(ge=64, le=4096)]] = (640, 480)
    focal_px: PositiveFloat = Field(1500.0, description="focal length in pixels (square pixels)")
    height_m: PositiveFloat = Field(0.45, description="nominal camera height above the plate top")
    calibration_error_m: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = Field(
        (-0.0032766, -0.0022943, 0.0), description="true minus nominal camera position, base frame"
    )
    calibration_error_deg: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = Field(
        (0.0, 0.0, 0.0), description="true camera rotated from nominal about base x, y, z"
    )
    # Temporal noise of a few DN at 8 bit is what industrial CMOS cameras' EMVA 1288 data sheets
    # show at moderate gain; 2 DN is the default, 0 disables it.
    pixel_noise_dn: NonNegFloat = Field(2.0, description="Gaussian pixel noise, std in 8-bit grey levels")
    ambient: Annotated[float, Field(ge=0, le=1)] = Field(0.3, description="headlight ambient intensity")
    diffuse: Annotated[float, Field(ge=0, le=1)] = Field(0.5, description="headlight diffuse intensity")


class CameraConfig(_Section):
    """A camera's error on the hole position."""

    error_radius_m: PositiveFloat | None = Field(None, description="'error added': uniform in [-R, R]^2; None: R")
    bias_m: PositiveFloat = Field(0.004, description="'moving hole': bias magnitude")
    bias_direction_deg: FiniteFloat = 35.0
    noise_m: NonNegFloat = 0.0015
    region_m: tuple[PositiveFloat, PositiveFloat] = (0.12, 0.10)
    model: Literal["error", "rendered"] = Field(
        "error", description="error: the error models above; rendered: an overhead camera image, OpenCV hole detection"
    )
    rendered: RenderedCameraConfig = RenderedCameraConfig()
    tilt_error_deg: TiltHalfWidth = Field(
        0.0, description="both protocols: the peg's unknown tilt against the hole axis (a grasp or fixture error), "
        "uniform in [-T, T] about x and about y (needs robot.rotational_stiffness_nm_per_rad)"
    )
    yaw_error_deg: YawHalfWidth = Field(
        0.0, description="both protocols: a rectangular peg's unknown yaw about its axis, uniform in [-Y, Y] (Y <= 5; "
        "an unchamfered rectangular part on the point robot's rigid wrist)"
    )


class DMPConfig(_Section):
    """Discrete DMP per Cartesian axis (Ijspeert et al. 2013; see skills/dmp.py).

    tau*ds/dt = -alpha_s*s;  tau*dz = alpha_z*(beta_z*(g - y) - z) + f(s);  tau*dy = z.
    """

    n_basis: Annotated[int, Field(ge=2, le=1000)] = Field(50, description="Gaussian basis functions per axis")
    alpha_z: PositiveFloat = Field(25.0, description="transformation system gain (1/s per tau)")
    beta_z: PositiveFloat | None = Field(None, description="None: alpha_z / 4 (critical damping)")
    alpha_s: PositiveFloat = Field(4.605170185988091, description="phase at t = tau is exp(-alpha_s) (0.01)")
    basis_overlap: Annotated[float, Field(gt=0, lt=1)] = Field(
        0.5, description="value of a basis function at its neighbours' centres"
    )
    regularization: NonNegFloat = Field(1e-9, description="ridge penalty per sample on the weights")
    min_amplitude_m: PositiveFloat = Field(
        1e-3, description="|g - y0| below this: the axis's forcing term is not scaled by (g - y0)"
    )
    min_amplitude_ratio: Annotated[float, Field(ge=0, le=1)] = Field(
        0.2, description="same, relative to the demonstration's extent on that axis"
    )
    dt_s: PositiveFloat = Field(1 / 280, description="integration step of a rollout (the control period)")


class DemoConfig(_Section):
    """The scripted teacher: a person with a joystick (learning/demonstration.py)."""

    start_position_m: tuple[FiniteFloat, FiniteFloat, PositiveFloat] = Field(
        (0.05, -0.04, 0.08), description="TCP (peg tip) start in the base frame"
    )
    hover_height_m: PositiveFloat = Field(0.02, description="tip height above the plate for the pause")
    insert_depth_m: Annotated[float, Field(gt=0, le=0.05)] = Field(
        0.008, description="final tip depth below the plate's top surface"
    )
    approach_speed_m_s: PositiveFloat = Field(0.04, description="mean speed from the start to above the hole")
    descent_speed_m_s: PositiveFloat = Field(0.01, description="mean speed from above the hole into it")
    pause_s: NonNegFloat = Field(1.0, description="pause above the hole")
    final_hold_s: NonNegFloat = Field(0.5, description="rest at the end, so the demonstration ends still")
    speed_unevenness: Annotated[float, Field(ge=0, lt=0.9)] = Field(
        0.2, description="relative amplitude of the slow random speed modulation"
    )
    path_bow_m: NonNegFloat = Field(0.004, description="largest sideways bow of the approach path")
    seed_offset: Annotated[int, Field(ge=0)] = Field(1000, description="separates the teacher's random stream")


class RecordConfig(_Section):
    """A demonstration led by hand in the arm's teach mode (``insertkit demo --record``, learning/recording.py).

    The recording logs the TCP every control tick until the operator presses Enter or the peg
    rests in the hole, then checks it. In simulation a scripted hand (sim/hand.py) leads the arm
    along the scripted teacher's path (``[demo]``); the ``hand_*`` keys are that hand's.
    """

    rest_speed_m_s: PositiveFloat = Field(
        0.001, description="m/s: the TCP counts as at rest below this speed (mean over rest_s)"
    )
    rest_s: PositiveFloat = Field(
        0.5, description="s: the peg at rest in the hole for this long ends the recording"
    )
    min_depth_m: PositiveFloat = Field(
        0.002, description="m: the tip must end at least this far below the plate top to count as in the hole"
    )
    max_duration_s: PositiveFloat = Field(
        120.0, description="s of robot time: a recording not ended by then is refused (timeout)"
    )
    hand_stiffness_n_per_m: PositiveFloat = Field(
        800.0, description="N/m: simulation only, the scripted hand's stiffness (a human hand: 300-1000 N/m)"
    )
    hand_damping_n_s_per_m: NonNegFloat = Field(
        10.0, description="N*s/m: simulation only, the scripted hand's damping (a human arm: ~5-20 N*s/m)"
    )
    hand_max_force_n: PositiveFloat = Field(
        20.0, description="N: simulation only, the scripted hand's largest push on the arm"
    )
    hand_align_fraction: Annotated[float, Field(gt=0, le=1)] = Field(
        0.25, description="simulation only: the scripted hand pushes the peg in once the tip is within this "
        "fraction of geometry.clearance_m of the hole axis"
    )


class FaultConfig(_Section):
    """Faults injected into the wrench stream (insertkit.faults.FaultyRobot); all off by default.

    Times are seconds of robot time since the wrapper was created or reset.
    """

    noise_force_n: NonNegFloat = Field(0.0, description="extra Gaussian noise, force channels")
    noise_torque_nm: NonNegFloat = Field(0.0, description="extra Gaussian noise, torque channels")
    bias_step_force_n: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = (0.0, 0.0, 0.0)
    bias_step_torque_nm: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = (0.0, 0.0, 0.0)
    bias_step_at_s: NonNegFloat = Field(0.0, description="time of the bias step")
    drift_force_n_per_s: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = Field(
        (0.0, 0.0, 0.0), description="bias ramp (thermal drift), force channels"
    )
    drift_torque_nm_per_s: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = (0.0, 0.0, 0.0)
    dropout_probability: Annotated[float, Field(ge=0, lt=1)] = Field(
        0.0, description="per tick: the packet is not refreshed (repeated sequence number)"
    )
    dropout_burst_ticks: Annotated[int, Field(ge=1, le=100000)] = Field(1, description="length of one dropout (ticks)")
    nan_at_s: NonNegFloat | None = Field(None, description="start of a NaN burst; None: none")
    nan_ticks: Annotated[int, Field(ge=1, le=100000)] = 3
    latency_ticks: Annotated[int, Field(ge=0, le=1000)] = Field(0, description="wrench delayed by k ticks")
    saturation_force_n: PositiveFloat | None = Field(None, description="clip |F_i| at this range and flag")
    saturation_torque_nm: PositiveFloat | None = None


def _ordered(v: tuple[float, float]) -> tuple[float, float]:
    if v[0] > v[1]:
        raise ValueError(f"low end {v[0]} exceeds high end {v[1]}")
    return v


def _non_negative(v: tuple[float, float]) -> tuple[float, float]:
    if v[0] < 0:
        raise ValueError(f"a tolerance cannot be negative (got {v[0]})")
    return v


def _above_minus_one(v: tuple[float, float]) -> tuple[float, float]:
    if v[0] <= -1.0:
        raise ValueError(f"a relative change must be > -1 (got {v[0]})")
    return v


def _tilt_supported(v: tuple[float, float]) -> tuple[float, float]:
    if max(abs(v[0]), abs(v[1])) > MAX_TILT_DEG:
        raise ValueError(f"tilt beyond the {MAX_TILT_DEG} deg the contact model supports (got {v})")
    return v


Range = Annotated[tuple[FiniteFloat, FiniteFloat], AfterValidator(_ordered)]
ToleranceRange = Annotated[tuple[FiniteFloat, FiniteFloat], AfterValidator(_ordered), AfterValidator(_non_negative)]
RelativeRange = Annotated[tuple[FiniteFloat, FiniteFloat], AfterValidator(_ordered), AfterValidator(_above_minus_one)]
TiltRange = Annotated[tuple[FiniteFloat, FiniteFloat], AfterValidator(_ordered), AfterValidator(_tilt_supported)]


class CalibrationConfig(_Section):
    """The wrist F/T sensor's mounting as ``insertkit calibrate`` measured it (its ``--toml`` output).

    When set, every reading is corrected before any detector, controller or model sees it: the
    wrench is turned into the peg's axes, divided by the gain and its moment moved to the point
    ``sensor.offset_m`` above the tip on the peg axis, i.e. what a sensor mounted exactly as
    ``[sensor]`` says would read (robots.py's factory wraps the robot). All unset: no correction.
    """

    sensor_offset_m: tuple[FiniteFloat, FiniteFloat, FiniteFloat] | None = Field(
        None, description="the sensor origin relative to the peg tip, in the peg's axes; None: as [sensor] says"
    )
    sensor_tilt_deg: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = Field(
        (0.0, 0.0, 0.0), description="the sensor frame's rotation in the peg frame, about x, then y, then z (fixed axes)"
    )
    force_gain: PositiveFloat = Field(1.0, description="the sensor's sensitivity: reading = gain x true wrench")

    @property
    def active(self) -> bool:
        """True when any correction is set."""
        return self != CalibrationConfig()


class VariabilityConfig(_Section):
    """Per-trial variation of the simulated cell; every range (low, high) is drawn
    uniformly per trial from the trial's seed. All zero (the default): no variation at all,
    the simulation is exactly the nominal one (tested bit-identical).

    Offsets and deviations are added to the nominal value; ``*_scale`` ranges are relative
    (the value is multiplied by ``1 + u``); per-axis ranges are drawn independently per axis.
    """

    friction: ToleranceRange | None = Field(
        None, description="Coulomb coefficient of the peg on the plate, absolute; None: sim.contact.friction"
    )
    grasp_offset_m: Range = Field((0.0, 0.0), description="peg axis lateral offset in the gripper, per axis x, y")
    grasp_tilt_deg: TiltRange = Field(
        (0.0, 0.0), description="peg tilt in the gripper about x and y (needs robot.rotational_stiffness_nm_per_rad)"
    )
    regrasp_every: Annotated[int, Field(ge=1)] = Field(
        1, description="the grasp (offset, tilt) is redrawn every this many trials"
    )
    hole_position_m: Range = Field((0.0, 0.0), description="true hole position minus the nominal one, per axis")
    hole_diameter_m: Range = Field((0.0, 0.0), description="hole diameter deviation (e.g. ISO 286 H7)")
    peg_diameter_m: Range = Field((0.0, 0.0), description="peg diameter deviation (e.g. ISO 286 h6)")
    plate_height_m: Range = Field((0.0, 0.0), description="plate top height minus the nominal z = 0")
    stiffness_scale: RelativeRange = Field((0.0, 0.0), description="relative change of robot.stiffness_n_per_mm")
    noise_scale: RelativeRange = Field((0.0, 0.0), description="relative change of the sensor noise")
    drift_force_n_per_min: Range = Field((0.0, 0.0), description="sensor bias drift per force channel")
    drift_torque_nm_per_min: Range = Field((0.0, 0.0), description="sensor bias drift per torque channel")
    hysteresis_force_n: ToleranceRange = Field(
        (0.0, 0.0), description="half-width of the sensor's force hysteresis (a play operator on the true load)"
    )

    @property
    def active(self) -> bool:
        """True when any range is non-zero (a varied world is drawn per trial)."""
        return self != VariabilityConfig()


class Config(_Section):
    """The whole insertkit configuration."""

    seed: Annotated[int, Field(ge=0)] = Field(0, description="master seed: every random draw derives from it")
    geometry: GeometryConfig = GeometryConfig()
    sensor: SensorConfig = SensorConfig()
    robot: RobotConfig = RobotConfig()
    sim: SimConfig = SimConfig()
    accommodation: AccommodationConfig = AccommodationConfig()
    safety: SafetyConfig = SafetyConfig()
    steady_state: SteadyStateConfig = SteadyStateConfig()
    descent: DescentConfig = DescentConfig()
    jam: JamConfig = JamConfig()
    exploration: ExplorationConfig = ExplorationConfig()
    model: ModelConfig = ModelConfig()
    insertion: InsertionConfig = InsertionConfig()
    reading: ReadingConfig = ReadingConfig()
    spiral: SpiralConfig = SpiralConfig()
    camera: CameraConfig = CameraConfig()
    faults: FaultConfig = FaultConfig()
    dmp: DMPConfig = DMPConfig()
    demo: DemoConfig = DemoConfig()
    record: RecordConfig = RecordConfig()
    variability: VariabilityConfig = VariabilityConfig()
    calibration: CalibrationConfig = CalibrationConfig()
    ur_emulator: UrEmulatorConfig = UrEmulatorConfig()

    @model_validator(mode="after")
    def _two_point_bore_applies(self) -> Config:
        if self.sim.bore_contact != "two_point":
            return self
        if self.geometry.shape != "round" or self.geometry.peg_chamfer_m > 0.0:
            raise ValueError("sim.bore_contact = 'two_point' models a round part with a sharp peg "
                             "(geometry.shape = 'round', geometry.peg_chamfer_m = 0; a hole chamfer is modelled)")
        if self.robot.rotational_stiffness_nm_per_rad is None:
            raise ValueError("sim.bore_contact = 'two_point' needs a compliant wrist (robot.rotational_stiffness_nm_per_rad)")
        if self.robot.backend != "point":
            raise ValueError("sim.bore_contact = 'two_point' is built for the point robot (robot.backend = 'point')")
        return self

    @model_validator(mode="after")
    def _variability_fits(self) -> Config:
        v, g = self.variability, self.geometry
        if v.grasp_tilt_deg != (0.0, 0.0) and self.robot.rotational_stiffness_nm_per_rad is None:
            raise ValueError(
                "variability.grasp_tilt_deg needs a compliant wrist: set robot.rotational_stiffness_nm_per_rad"
            )
        grasp = max(abs(v.grasp_tilt_deg[0]), abs(v.grasp_tilt_deg[1]))
        tilts = (("exploration.tilt_deg", self.exploration.tilt_deg), ("camera.tilt_error_deg", self.camera.tilt_error_deg))
        for key, t in tilts:
            if t > 0 and self.robot.rotational_stiffness_nm_per_rad is None:
                raise ValueError(f"{key} needs a compliant wrist: set robot.rotational_stiffness_nm_per_rad")
            if t > 0 and t + grasp > MAX_TILT_DEG:
                raise ValueError(
                    f"{key} + variability.grasp_tilt_deg: tilt beyond the {MAX_TILT_DEG} deg the contact model supports"
                )
        yaws = (
            ("exploration.yaw_deg", self.exploration.yaw_deg),
            ("camera.yaw_error_deg", self.camera.yaw_error_deg),
            ("insertion.yaw_search_deg", self.insertion.yaw_search_deg),
        )
        for key, y in yaws:
            if y > 0 and g.shape != "rectangular":
                raise ValueError(f"{key}: a yaw is modelled for a rectangular part only (geometry.shape = 'rectangular')")
            if y > 0 and (g.hole_chamfer_m > 0 or g.peg_chamfer_m > 0):
                raise ValueError(f"{key}: a yaw is modelled for an unchamfered part only (geometry.*_chamfer_m)")
            if y > 0 and (
                self.robot.rotational_stiffness_nm_per_rad is not None
                or self.robot.backend != "point"
                or self.sim.contact.path != "auto"
            ):
                raise ValueError(
                    f"{key}: a yaw is modelled for the point robot's rigid wrist only (robot.backend = 'point', "
                    "robot.rotational_stiffness_nm_per_rad unset, sim.contact.path = 'auto')"
                )
        if g.peg_diameter_m + v.peg_diameter_m[1] >= g.hole_diameter_m + v.hole_diameter_m[0]:
            raise ValueError("variability.peg_diameter_m / hole_diameter_m: the largest peg must fit the smallest hole")
        if g.peg_diameter_m + v.peg_diameter_m[0] <= 0:
            raise ValueError("variability.peg_diameter_m: the smallest peg diameter must be > 0")
        return self

    @property
    def reading_mode(self) -> Literal["steady", "early"]:
        """How the wrench is read: ``reading.mode`` when set, else early for the one-shot strategy (whose
        models read early as well as steady: the early reading is scaled to the steady force) and steady
        for every other strategy and for exploration with them."""
        if self.reading.mode is not None:
            return self.reading.mode
        return "early" if self.insertion.strategy == "oneshot" else "steady"

    @property
    def camera_error_m(self) -> float:
        """R, the camera's configured error per axis (m): ``camera.error_radius_m``, default the peg radius."""
        return self.geometry.peg_radius_m if self.camera.error_radius_m is None else self.camera.error_radius_m

    @property
    def camera_reach_m(self) -> float:
        """The farthest a hole can lie from the camera's estimate under ``[camera]`` (m): the corner of
        the error-added square, ``R sqrt(2)`` (R = :attr:`camera_error_m`); the moving-hole error is
        drawn within R in norm, inside it."""
        return math.sqrt(2.0) * self.camera_error_m

    @property
    def divergence_bound_m(self) -> float:
        """The loop's reach from its first aim (m): ``insertion.max_divergence_m``, widened so that every
        hole within the camera's configured error can be reached: at least :attr:`camera_reach_m` plus two
        unit steps (a step may overshoot the hole by one step, and a one-shot jump that misses leaves the
        peg up to a step from the hole before the next sign step)."""
        return max(self.insertion.max_divergence_m, self.camera_reach_m + 2.0 * self.insertion.step_m)

    @property
    def exploration_radius_m(self) -> float:
        """R of the exploration square/disc (m): the peg radius unless set."""
        r = self.exploration.radius_m
        return self.geometry.peg_radius_m if r is None else r

    def to_toml(self) -> str:
        """The full configuration as TOML (None values are omitted: they mean 'default')."""
        return tomli_w.dumps(_drop_none(self.model_dump(mode="json")))

    def with_updates(self, **sections: Any) -> Config:
        """A copy with some fields replaced, validated: ``cfg.with_updates(accommodation={"gamma": .7})``."""
        data = self.model_dump()
        for name, values in sections.items():
            if isinstance(values, dict):
                data.setdefault(name, {}).update(values)
            else:
                data[name] = values
        return validate_config(data)


def _drop_none(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: _drop_none(v) for k, v in d.items() if v is not None}
    return d


def _section_model(path: tuple[str, ...] | list[str]) -> type[BaseModel] | None:
    """The section class at ``path`` of :class:`Config` (``("sim", "contact")`` -> ContactConfig); None if none."""
    model: type[BaseModel] = Config
    for part in path:
        info = model.model_fields.get(str(part))
        ann = getattr(info, "annotation", None)
        if not (isinstance(ann, type) and issubclass(ann, BaseModel)):
            return None
        model = ann
    return model


def _all_keys(model: type[BaseModel], prefix: str = "") -> list[str]:
    """Every dotted key of ``model`` (sections and leaves): ``accommodation``, ``accommodation.gamma``, ..."""
    out: list[str] = []
    for name, info in model.model_fields.items():
        key = f"{prefix}{name}"
        out.append(key)
        ann = info.annotation
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            out.extend(_all_keys(ann, key + "."))
    return out


def did_you_mean(path: tuple[str, ...] | list[str], name: str) -> str:
    """`` (did you mean ...?)`` for an unknown key ``name`` in the section at ``path`` ("" if nothing is close).

    Close spellings in the same section come first (:func:`difflib.get_close_matches`); else the
    same name (or a close one) in another section (``gamma`` at the top -> ``accommodation.gamma``).
    """
    import difflib

    section = _section_model(path)
    where = ".".join(str(p) for p in path)
    if section is not None:
        close = difflib.get_close_matches(name, list(section.model_fields), n=1, cutoff=0.75)
        if close:
            key = f"{where}.{close[0]}" if where else close[0]
            sub = _section_model([*path, close[0]])
            return f" (did you mean [{key}]?)" if sub is not None else f" (did you mean {key}?)"
    everywhere = _all_keys(Config)
    leaves = {k: k.rsplit(".", 1)[-1] for k in everywhere}
    same = [k for k, leaf in leaves.items() if leaf == name]
    if not same:
        close = difflib.get_close_matches(name, sorted(set(leaves.values())), n=1, cutoff=0.8)
        same = [k for k, leaf in leaves.items() if close and leaf == close[0]]
    if same:
        return f" (did you mean {' or '.join(same[:3])}?)"
    return ""


def _format_validation_error(exc: ValidationError) -> str:
    parts = []
    for err in exc.errors():
        loc = ".".join(str(p) for p in err["loc"]) or "config"
        msg = err["msg"]
        if err["type"] == "extra_forbidden":
            *where, leaf = (str(p) for p in err["loc"])
            kind = "unknown section" if isinstance(err.get("input"), dict) else "unknown key"
            msg = kind + did_you_mean(where, leaf)
        elif msg.startswith("Value error, "):
            msg = msg[len("Value error, ") :]
        parts.append(
            f"{loc}: {msg}"
            + (f" (got {err['input']!r})" if err["type"] != "extra_forbidden" and not isinstance(err.get("input"), dict) else "")
        )
    return "invalid config: " + "; ".join(parts)


def _raw_slips(data: Any, prefix: str = "") -> list[str]:
    """Unit slips in a config dict that does not validate (:func:`unit_slips` on what can be judged
    without the part: the cell's bound): a length typed in mm often breaks a cross-check first
    (a 22 m hole is wider than its plate), and the slip is what to name."""
    out: list[str] = []
    if not isinstance(data, dict):
        return out
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out += _raw_slips(value, name + ".")
            continue
        nums = _numbers(value)
        if not nums or name in UNBOUNDED_LENGTH_KEYS:
            continue
        unit, big = unit_of(str(key)), max(abs(v) for v in nums)
        shown = _toml_value(list(value)) if isinstance(value, list | tuple) else f"{big:g}"
        if unit == "m" and big > CELL_SCALE_M or unit == "m/s" and big > MAX_SPEED_M_S:
            hint = _toml_value([v / 1000 for v in nums]) if isinstance(value, list | tuple) else f"{big / 1000:g}"
            what = "lengths are in metres" if unit == "m" else "speeds are in m/s"
            out.append(f"{name} = {shown} {unit} is far beyond any arm's scale: {what} (did you mean {hint}?)")
    return out


def validate_config(data: dict[str, Any]) -> Config:
    """Build a :class:`Config` from a dict, raising :class:`ConfigError` with one clear line."""
    try:
        return Config.model_validate(data)
    except ValidationError as exc:
        slips = _raw_slips(data)
        if slips:  # name the slip, not the cross-check it broke
            raise ConfigError("impossible config: " + "; ".join(slips)) from None
        raise ConfigError(_format_validation_error(exc)) from None


def _read_toml(p: Path) -> dict[str, Any]:
    """One TOML file as a dict; ConfigError (one line) when it is missing, not text or not TOML."""
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise ConfigError(f"config file not found: {p}") from None
    except IsADirectoryError:
        raise ConfigError(f"cannot read config file {p}: it is a folder, not a TOML file") from None
    except OSError as exc:
        raise ConfigError(f"cannot read config file {p}: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        what = "an HDF5 file" if raw.startswith(b"\x89HDF") else "binary data"
        raise ConfigError(
            f"cannot read config file {p}: it is {what}, not a TOML text file (see `insertkit config show`)"
        ) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"malformed TOML in {p}: {exc}") from None


def merge_tables(base: dict[str, Any], update: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``update`` laid over it, table by table (a later file's key wins; tables merge)."""
    out = dict(base)
    for key, value in update.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge_tables(out[key], value)
        else:
            out[key] = value
    return out


def load_config(path: str | Path | Sequence[str | Path] | None) -> Config:
    """Load a TOML config file, or several merged in order; ``None`` gives the defaults.

    Missing keys take defaults. With several files (a part, then a profile), each file's
    tables are laid over the earlier ones: a later key wins, the other keys of a table stay.
    """
    if path is None:
        return Config()
    paths = [Path(path)] if isinstance(path, str | Path) else [Path(p) for p in path]
    if not paths:
        return Config()
    data: dict[str, Any] = {}
    for p in paths:
        data = merge_tables(data, _read_toml(p))
    return validate_config(data)


def finite(value: float, name: str) -> float:
    """Return ``value`` if finite, else raise ConfigError naming ``name``."""
    if not math.isfinite(value):
        raise ConfigError(f"{name} must be a finite number (got {value})")
    return value


# --------------------------------------------------------------------------- overrides


def apply_overrides(config: Config, overrides: list[str]) -> Config:
    """``config`` with ``section.key=value`` overrides applied (the command line's ``--set``).

    The value is read as a TOML value (``0.6``, ``[5, 5, 2]``, ``true``, ``"disc"``); a bare word
    that is not TOML is taken as a string (``exploration.region=disc``). Nested sections use
    dots (``sim.contact.friction=0.5``). Raises ConfigError naming the override.
    """
    data = config.model_dump(mode="json")
    for item in overrides:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key or "." not in key and key != "seed":
            raise ConfigError(f"<set> {item!r}: expected section.key=value (e.g. accommodation.gamma=0.6)")
        try:
            value = tomllib.loads(f"v = {raw.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw.strip()
        *path, leaf = key.split(".")
        node = data
        for i, part in enumerate(path):
            child = node.get(part)
            if not isinstance(child, dict):
                raise ConfigError(f"<set> {key}: unknown section {part!r}" + did_you_mean(path[:i], part))
            node = child
        if leaf not in node and leaf not in _section_fields(config, path):
            raise ConfigError(f"<set> {key}: unknown key {leaf!r} in [{'.'.join(path)}]" + did_you_mean(path, leaf))
        node[leaf] = value
    try:
        return Config.model_validate(data)
    except ValidationError as exc:
        slips = _raw_slips(data)
        if slips:
            raise ConfigError("impossible <set>: " + "; ".join(slips)) from None
        raise ConfigError(_format_validation_error(exc).replace("invalid config:", "invalid <set>:", 1)) from None


def _section_fields(config: Config, path: list[str]) -> set[str]:
    """Field names of the section at ``path`` (None-valued keys are absent from a dump)."""
    node: Any = config
    for part in path:
        node = getattr(node, part, None)
    return set(type(node).model_fields) if isinstance(node, BaseModel) else set()


# --------------------------------------------------------------------------- plausibility
# Ranges a real setup lies in; a value outside is a warning (it may be a unit slip), not an
# error. Sources: the paper's stiffness controller, 10 N/mm on the MELFA arm (section VI-A), and
# the Cartesian impedance mode of the KUKA LBR iiwa (Sunrise.OS manual: at most 5000 N/m per
# translational axis); 0.1-100 N/mm brackets them with a factor of 10 either way. Control
# rates: the paper's 280 Hz, UR e-series RTDE 500 Hz. Dry metal-on-metal friction 0.1-0.8
# (Marks' Standard Handbook for Mechanical Engineers, coefficients of friction). Wrist F/T
# noise: the ATI Mini45 resolves 1/16 N (ATI data sheet).


def plausibility_warnings(config: Config) -> list[str]:
    """One line per physically implausible value (which key, the value, why); [] if none.

    Raises:
        ConfigError: a value or combination that cannot work (:func:`check_physical`).
    """
    check_physical(config)
    out: list[str] = []
    r, s, g = config.robot, config.sensor, config.geometry
    odd = [f"{axis} {k:g}" for axis, k in zip("xyz", r.stiffness_n_per_mm, strict=True) if not 0.1 <= k <= 100]
    if odd:
        out.append(
            f"robot.stiffness_n_per_mm ({', '.join(odd)} N/mm) is outside 0.1-100 N/mm, the Cartesian stiffness "
            "a compliant arm renders (the paper uses 10 N/mm, a KUKA iiwa at most 5 N/mm)"
        )
    if not 100 <= r.control_rate_hz <= 2000:
        out.append(
            f"robot.control_rate_hz = {r.control_rate_hz:g} Hz is outside 100-2000 Hz (the paper's arm: 280 Hz, a UR: 500 Hz)"
        )
    for name in ("peg_diameter_m", "hole_diameter_m", "peg_length_m", "plate_thickness_m", "plate_half_width_m"):
        v = getattr(g, name)
        if not 1e-3 <= v <= 0.5:
            out.append(f"geometry.{name} = {v:g} m is outside 1 mm-0.5 m (lengths in the config are metres)")
    if g.clearance_m > 0.25 * g.peg_diameter_m:
        out.append(
            f"geometry: radial clearance {1e3 * g.clearance_m:g} mm is over a quarter of the peg diameter: "
            "not a fit (the paper's is 1 mm on 20 mm)"
        )
    mu = config.sim.contact.friction
    if not 0.05 <= mu <= 1.0:
        out.append(f"sim.contact.friction = {mu:g} is outside 0.05-1.0 (dry metal on metal: 0.1-0.8)")
    if s.noise_force_n > 1.0:
        out.append(f"sensor.noise_force_n = {s.noise_force_n:g} N is over 1 N (a wrist F/T sensor resolves 1/16 N)")
    pred = config.accommodation.predicted_force_n(r.control_period_s)
    soft = config.safety.soft_force_limit_n
    if pred >= soft:  # below the hard limit (else check_physical refused it)
        out.append(
            f"accommodation: the steady contact force v T (1 - gamma) / K_a = {pred:.1f} N is above the soft limit "
            f"{soft:g} N (safety.soft_limit_fraction {config.safety.soft_limit_fraction:g} x safety.force_limit_n "
            f"{config.safety.force_limit_n:g} N), where a descent is stopped: contacts will stop before they settle"
        )
    if not 0.05 <= r.mass_kg <= 50:
        out.append(f"robot.mass_kg = {r.mass_kg:g} kg is outside 0.05-50 kg (effective TCP mass of an arm)")
    return out


# --------------------------------------------------------------------------- impossible values
# A length typed in millimetres into a metre key is 1000x too large. Every key whose name ends
# in ``_m`` (a length, or a tuple of lengths) and ``_m_s`` (a speed) is checked, in every section,
# nested ones and keys added later included: a length may not exceed its scale's ceiling.
#  * "part" keys are motions and tolerances about the peg and the hole (steps, hover heights,
#    search radii, chamfers, camera errors): at most PART_SCALE_FACTOR x the part's size (the
#    hole's diameter, or its larger side). The largest of them by default, insertion.max_divergence_m
#    (15 mm on the 22 mm hole), is 0.7x.
#  * every other length key is "cell" scale (positions in the work cell, tool lengths, heights):
#    at most CELL_SCALE_M, beyond the reach of the largest collaborative arm (UR20: 1.75 m,
#    Universal Robots data sheet).
#  * speeds at most MAX_SPEED_M_S, the typical TCP speed of a UR e-Series arm (UR5e data sheet:
#    1 m/s); an insertion runs at mm/s to cm/s.
#  * keys in UNBOUNDED_LENGTH_KEYS document large values as meaningful (skipped).

#: "part"-scale length keys (dotted; a key of a tuple checks each element); all other ``*_m`` keys are "cell"
PART_SCALE_KEYS: frozenset[str] = frozenset({
    "exploration.radius_m",
    "descent.hover_height_m", "descent.insert_depth_m", "descent.retract_height_m", "descent.touchdown_band_m",
    "insertion.step_m", "insertion.min_step_m", "insertion.max_divergence_m", "insertion.oneshot_retract_height_m",
    "spiral.pitch_m", "spiral.max_radius_m",
    "camera.error_radius_m", "camera.bias_m", "camera.noise_m",
    "sensor.lateral_offset_m", "sim.contact.max_penetration_m", "dmp.min_amplitude_m",
    "demo.hover_height_m", "demo.insert_depth_m", "demo.path_bow_m",
    "geometry.hole_chamfer_m", "geometry.peg_chamfer_m", "robot.rtde.max_step_m",
    "variability.grasp_offset_m", "variability.hole_position_m", "variability.hole_diameter_m",
    "variability.peg_diameter_m", "variability.plate_height_m",
})
#: length or speed keys whose documented range is open-ended (``contact_guard_height_m``: "e.g. 10 caps every
#: move"; the emulated UR's TCP speed limit is a safety setting, 1.5 m/s by default on an e-Series, not a motion)
UNBOUNDED_LENGTH_KEYS: frozenset[str] = frozenset({"safety.contact_guard_height_m", "ur_emulator.tcp_speed_limit_m_s"})
PART_SCALE_FACTOR = 10.0
CELL_SCALE_M = 2.0
MAX_SPEED_M_S = 1.0


def _leaves(model: BaseModel, prefix: str = "") -> list[tuple[str, Any]]:
    """(dotted key, value) of every leaf of ``model``, nested sections included."""
    out: list[tuple[str, Any]] = []
    for name in type(model).model_fields:
        value = getattr(model, name)
        if isinstance(value, BaseModel):
            out.extend(_leaves(value, f"{prefix}{name}."))
        else:
            out.append((f"{prefix}{name}", value))
    return out


def _numbers(value: Any) -> list[float]:
    if isinstance(value, bool) or value is None:
        return []
    if isinstance(value, int | float):
        return [float(value)]
    if isinstance(value, list | tuple):
        return [float(v) for v in value if isinstance(v, int | float) and not isinstance(v, bool)]
    return []


def unit_slips(config: Config) -> list[str]:
    """One line per length or speed key beyond its scale (a unit slip, mm typed as m); [] if none."""
    part = 2.0 * max(config.geometry.hole_half_size_m)
    out: list[str] = []
    for key, value in _leaves(config):
        nums = _numbers(value)
        if not nums or key in UNBOUNDED_LENGTH_KEYS:
            continue
        big = max(abs(v) for v in nums)
        shown = _toml_value(list(value)) if isinstance(value, list | tuple) else f"{value:g}"
        hint = _toml_value([v / 1000 for v in value]) if isinstance(value, list | tuple) else f"{big / 1000:g}"
        unit = unit_of(key.rsplit(".", 1)[-1])
        if unit == "m/s":
            if big > MAX_SPEED_M_S:
                out.append(
                    f"{key} = {shown} m/s is above {MAX_SPEED_M_S:g} m/s, a UR arm's typical TCP speed: "
                    f"speeds are in m/s (did you mean {hint}?)"
                )
        elif unit == "m":
            if key in PART_SCALE_KEYS:
                if big > PART_SCALE_FACTOR * part:
                    out.append(
                        f"{key} = {shown} m is over {PART_SCALE_FACTOR:g}x the part's size "
                        f"({1e3 * part:g} mm): lengths are in metres (did you mean {hint}?)"
                    )
            elif big > CELL_SCALE_M:
                out.append(
                    f"{key} = {shown} m is over {CELL_SCALE_M:g} m, beyond any arm's reach: lengths are in "
                    f"metres (did you mean {hint}?)"
                )
    return out


def check_physical(config: Config) -> None:
    """Refuse a configuration that cannot work, with every reason on one line (ConfigError).

    * a length or speed key beyond its scale (:func:`unit_slips`);
    * the steady contact force of eq. (1), v T (1 - gamma) / K_a, at or above the hard limit
      ``safety.force_limit_n``: no contact could ever settle, every descent would end in a stop;
    * the hard force limit at or above the sensor's range (saturation hides it from the supervisor).
    """
    problems = unit_slips(config)
    acc, r, safety = config.accommodation, config.robot, config.safety
    pred = acc.predicted_force_n(r.control_period_s)
    if pred >= safety.force_limit_n:
        problems.append(
            f"accommodation: the steady contact force v T (1 - gamma) / K_a = {acc.approach_speed_m_s:g} m/s x "
            f"{r.control_period_s:.4g} s x {1 - acc.gamma:g} / {acc.gain_m_per_n:g} m/N = {pred:,.1f} N is not below "
            f"safety.force_limit_n ({safety.force_limit_n:g} N): no contact can settle (lower "
            "accommodation.approach_speed_m_s or raise accommodation.gain_m_per_n)"
        )
    if safety.force_limit_n >= config.sensor.range_force_n:
        problems.append(
            f"safety.force_limit_n ({safety.force_limit_n:g} N) must be below sensor.range_force_n "
            f"({config.sensor.range_force_n:g} N): a saturated sensor cannot see the limit"
        )
    if problems:
        raise ConfigError("impossible config: " + "; ".join(problems))


# --------------------------------------------------------------------------- commented TOML

#: Units from the end of a key's name (longest suffix first).
_UNIT_SUFFIXES = (
    ("_n_s_per_m3", "N*s/m^3"),
    ("_n_per_m3", "N/m^3"),
    ("_n_s_per_m", "N*s/m"),
    ("_nm_per_sqrt_s", "N*m/sqrt(s)"),
    ("_n_per_sqrt_s", "N/sqrt(s)"),
    ("_nms_per_rad", "N*m*s/rad"),
    ("_nm_per_rad", "N*m/rad"),
    ("_kgm2", "kg*m^2"),
    ("_n_per_mm", "N/mm"),
    ("_nm_per_min", "N*m/min"),
    ("_n_per_min", "N/min"),
    ("_n_per_m", "N/m"),
    ("_m_per_n", "m/N"),
    ("_n_per_s", "N/s"),
    ("_nm_per_s", "N*m/s"),
    ("_m_per_tick", "m per control tick"),
    ("_m_s", "m/s"),
    ("_hz", "Hz"),
    ("_deg", "deg"),
    ("_kg", "kg"),
    ("_nm", "N*m"),
    ("_n", "N"),
    ("_m", "m"),
    ("_s", "s"),
    ("_ticks", "control ticks"),
    ("_px", "px"),
    ("_dn", "DN"),
    ("_samples", "samples"),
    ("_points", "trials"),
    ("_sectors", "sectors"),
    ("_segments", "boxes"),
)


def unit_of(key: str) -> str:
    """The unit a key's name carries (``stiffness_n_per_mm`` -> ``N/mm``), "" if none (dimensionless)."""
    return _split_unit(key)[1]


def _split_unit(key: str) -> tuple[str, str]:
    """(name without its unit suffix, unit); the unit is "" when the name carries none."""
    for suffix, unit in _UNIT_SUFFIXES:
        if key.endswith(suffix) and len(key) > len(suffix):
            keep = suffix in ("_ticks", "_samples", "_points", "_sectors", "_segments")
            return (key if keep else key[: -len(suffix)]), unit
    return key, ""


def _toml_value(value: Any) -> str:
    """One TOML value on one line (arrays and tables inline); ``value`` is JSON-like (a model dump)."""
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value if v is not None) + "]"
    if isinstance(value, dict):
        bare = {k: k if k.replace("_", "").isalnum() else json.dumps(k) for k in value}  # a TOML key, quoted if needed
        items = [f"{bare[k]} = {_toml_value(v)}" for k, v in value.items() if v is not None]
        return "{ " + ", ".join(items) + " }" if items else "{}"
    return tomli_w.dumps({"v": value})[len("v = ") :].strip()


def _key_comment(section: type[BaseModel], key: str) -> str:
    """'[unit] description': the unit its name carries and the field's description ("" when it has neither)."""
    from typing import get_args, get_origin

    info = section.model_fields[key]
    unit = unit_of(key)
    text = info.description or ""  # never the key's name in words: that only repeats the key
    if unit and text.startswith(f"{unit}: "):  # the description's own unit is the bracket's: say it once
        text = text[len(unit) + 2 :]
    if get_origin(info.annotation) is Literal:  # a choice: say which values are allowed
        text += (" " if text else "") + "(one of: " + ", ".join(str(v) for v in get_args(info.annotation)) + ")"
    return " ".join(p for p in (f"[{unit}]" if unit else "", text) if p)


def commented_toml(config: Config) -> str:
    """The whole configuration as TOML with a ``# [unit] comment`` per key and arrays on one line.

    Keys whose value is None (meaning "the default rule") appear commented out with their
    description, so the output still parses to ``config`` (``tomllib.loads`` round-trips).
    """
    lines: list[str] = []

    def emit(model: BaseModel, header: str | None) -> None:
        cls = type(model)
        dumped = model.model_dump(mode="json")  # TOML-ready leaves (enums, paths, tuples as JSON values)
        subsections: list[tuple[str, BaseModel]] = []
        if header is not None:
            doc = (cls.__doc__ or "").strip().splitlines()
            lines.append("")
            lines.append(f"[{header}]" + (f"  # {doc[0]}" if doc else ""))
        for key in cls.model_fields:
            value = getattr(model, key)
            if isinstance(value, BaseModel):
                subsections.append((key, value))
                continue
            comment = _key_comment(cls, key)
            tail = f"  # {comment}" if comment else ""
            if value is None:
                lines.append(f"# {key} = (unset){tail}")
            else:
                lines.append(f"{key} = {_toml_value(dumped[key])}{tail}")
        for key, sub in subsections:
            emit(sub, key if header is None else f"{header}.{key}")

    emit(config, None)
    return "\n".join(lines).lstrip("\n") + "\n"
