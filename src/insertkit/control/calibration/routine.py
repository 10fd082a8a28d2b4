"""Calibrate the wrist F/T sensor's mounting from a short supervised routine on the plate.

What it estimates: the sensor frame relative to the peg tip, ``p`` (m, the sensor origin in the
peg frame) and ``R`` (its rotation in the peg frame, as angles about the peg's fixed x, then y,
then z axis), and the sensor's gain ``g`` (reading = g x true wrench).

The routine (:func:`run_calibration`), as a real arm runs it: a supervised move to hover height
above a calibration spot on the flat plate, away from the hole (the whole peg face on the plate);
a tare there in free space and a short hold that measures the noise; a slow descent until the
raw reading shows a contact (over 1 N and 6 noise standard deviations); then with the
whole face pressed on the plate, holds at a few commanded depths (contact forces ~4-12 N) and
slow lateral slides in +x, -x, +y, -y while pressed, and a lift back to free space. Every tick
is checked by the safety supervisor; robot time about 20 s.

The reference is the arm's own impedance: held still or moving at a constant speed, the contact
force on the peg equals the Cartesian spring's and damper's, ``f = K (x - x_c) + D v`` per axis
(``robot.stiffness_n_per_mm``, ``D = 2 zeta sqrt(K m)`` with ``zeta = robot.damping_ratio`` and ``m``
the arm's and tool's mass; ``x`` the measured, ``x_c`` the commanded TCP position, ``v`` the commanded
velocity, base frame = peg frame for an unturned peg), and a
flat face pressed on a flat plate, sliding or not, carries the contact at the face centre, the
tip: pressure and friction both act in the face plane, so about the tip they have no moment in
x or y. A sample ``i`` held still or sliding at constant speed thus gives

    w_f,i = g R^T f_i,       w_m,i = g R^T (f_i x p)                     (sensor frame)

Every equation is taken about the samples' mean (each sample's reading and reference force less the
mean of all): a bias common to every sample, the residual of the tare (the mean of
``sensor.tare_samples`` noisy readings, ``sigma / sqrt(n)`` per channel: 0.14 N at 1 N of noise,
which tilted the estimate by 2.4 deg, 8 of its standard errors), drops out; the centred presses
(4, 8, 12 N) and slides still span the directions. Estimation, in this order: ``R`` by Wahba's
problem on the force directions
(:meth:`scipy.spatial.transform.Rotation.align_vectors`: the vertical presses fix the sensor's
z axis, the slides' friction, whose direction in the peg frame is known, the rotation about it);
``g`` by least squares of ``R w_f`` on ``f``; ``p`` by linear least squares of
``m_i = R w_m,i / g = [R w_f,i / g]_x p`` (three equations per sample; the presses fix ``p_x, p_y``,
the slides' lateral forces ``p_z``): the lever from the sensor's own force, since the impedance
model's force is only as good as the arm's lateral stiffness and damping (measured in simulation:
the model's force put ``p_z`` 2.0 mm high, 62.0 mm for 60 mm; the sensor's own, 60.1 +- 0.1 mm).
Standard errors: ordinary least squares for ``g`` and ``p`` (residual variance times
``(A^T A)^-1``), the rotation's from the sensitivity matrix of ``align_vectors`` times the force
residual variance, mapped to the angles through the numerical Jacobian of the angle convention.

What it does not model: a peg turned in the gripper (the peg frame is the commanded one), a
stiffness other than the configured one (the gain is relative to it: on a real arm the
impedance controller's stiffness must be the configured one, or the gain absorbs the
difference), a plate that is not flat or not level under the face.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from insertkit.config import Config
from insertkit.control.motion.free_space import move_to, retract
from insertkit.control.safety.supervisor import SafetySupervisor
from insertkit.control.sensing.noise import NoiseEstimator
from insertkit.errors import ConfigError, InsertkitError
from insertkit.robot import Robot

__all__ = ["CalibrationError", "CalibrationResult", "CalibrationSample", "calibration_spot", "estimate", "run_calibration"]

#: contact force levels held on the plate (N): well inside the 24 N soft limit, above the noise
PRESS_FORCES_N = (4.0, 8.0, 12.0)
#: the pressing force held during the slides (N) and their length (m) and speed (m/s)
SLIDE_FORCE_N = 8.0
SLIDE_LENGTH_M = 0.003
SLIDE_SPEED_M_S = 0.002
#: hold before a press is read (s): several time constants of the servo on the plate
SETTLE_S = 0.4
#: a press is the mean over this long (s)
AVERAGE_S = 0.3
#: raw |F| change (N) that marks the contact on the slow descent (the tare removed the tool weight)
CONTACT_N = 1.0
#: free-space hold after the tare (s) whose readings measure the noise; the contact threshold is at least
#: this many noise standard deviations (|F| of pure noise on three channels stays under 6 sigma: chi_3 sf 1e-7)
NOISE_S = 0.2
CONTACT_SIGMAS = 6.0
#: descent speed to the plate (m/s): a touch at it peaks at a few N
DESCENT_SPEED_M_S = 0.002


class CalibrationError(InsertkitError):
    """The routine could not run or the data cannot determine the mounting."""

    exit_code = 1


@dataclass(frozen=True)
class CalibrationSample:
    """One held (or steadily sliding) state: the reading (6,) (N, N*m, sensor frame) and the true
    contact force (3,) (N, peg frame) from the arm's stiffness."""

    wrench: NDArray[np.float64]
    force_n: NDArray[np.float64]


@dataclass(frozen=True)
class CalibrationResult:
    """The estimated mounting and its standard errors (module docstring). JSON: :meth:`as_dict`."""

    sensor_offset_m: NDArray[np.float64]
    sensor_offset_se_m: NDArray[np.float64]
    sensor_tilt_deg: NDArray[np.float64]
    sensor_tilt_se_deg: NDArray[np.float64]
    force_gain: float
    force_gain_se: float
    samples: int
    robot_time_s: float = 0.0
    max_force_n: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """The CAL.json document: each estimate with its standard error (``*_se``)."""
        return {
            "sensor_offset_m": [float(v) for v in self.sensor_offset_m],
            "sensor_offset_se_m": [float(v) for v in self.sensor_offset_se_m],
            "sensor_tilt_deg": [float(v) for v in self.sensor_tilt_deg],
            "sensor_tilt_se_deg": [float(v) for v in self.sensor_tilt_se_deg],
            "force_gain": float(self.force_gain),
            "force_gain_se": float(self.force_gain_se),
            "samples": int(self.samples),
            "robot_time_s": float(self.robot_time_s),
            "max_force_n": float(self.max_force_n),
        }

    def calibration_section(self) -> dict[str, Any]:
        """The ``[calibration]`` section (:class:`~insertkit.config.CalibrationConfig`) it gives."""
        return {
            "sensor_offset_m": [float(v) for v in self.sensor_offset_m],
            "sensor_tilt_deg": [float(v) for v in self.sensor_tilt_deg],
            "force_gain": float(self.force_gain),
        }


def _skew(v: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def estimate(samples: list[CalibrationSample]) -> CalibrationResult:
    """The mounting from samples (module docstring for the equations).

    Raises:
        CalibrationError: fewer than 4 samples, or forces that do not span two directions (no
            slide: the rotation about the press direction is undetermined).
    """
    if len(samples) < 4:
        raise CalibrationError(f"calibration needs at least 4 samples, got {len(samples)}")
    # centred on the samples' mean: a bias common to every sample (what the tare's mean of noisy
    # readings leaves, sigma / sqrt(sensor.tare_samples) per channel) drops out of every equation
    w_raw = np.array([s.wrench for s in samples], dtype=float)
    f_raw = np.array([s.force_n for s in samples], dtype=float)
    w, f = w_raw - w_raw.mean(axis=0), f_raw - f_raw.mean(axis=0)
    n = len(samples) - 1  # independent centred samples
    dirs = f / np.maximum(np.linalg.norm(f, axis=1, keepdims=True), 1e-12)
    if np.linalg.svd(dirs, compute_uv=False)[1] < 0.05:
        raise CalibrationError("the calibration forces all point one way: the sensor's turn about it is undetermined")
    # R: peg <- sensor, a = R b with a the true force (peg frame), b the reading's force (sensor frame)
    rot, _rssd, sens = Rotation.align_vectors(f, w[:, :3], return_sensitivity=True)
    r = rot.as_matrix()
    fr = w[:, :3] @ r.T  # g f
    gain = float(np.sum(fr * f) / np.sum(f * f))
    res_f = fr / gain - f
    dof_f = max(1, 3 * n - 4)
    var_f = float(np.sum(res_f**2) / dof_f)
    gain_se = math.sqrt(var_f / float(np.sum(f * f)))
    # the rotation's covariance (rotation vector of the peg frame), scaled by the residual variance
    cov_rot = var_f * np.asarray(sens)
    # p: m_i = [f_i]_x p, with m_i the reading's moment in the peg frame without the gain and f_i the
    # reading's own force there: the lever comes from what the sensor measured, not from the
    # impedance model's force (an arm whose lateral stiffness or damping differs from the configured
    # one would bias p_z, which only the slides' lateral forces fix)
    m = w[:, 3:] @ r.T / gain
    a = np.vstack([_skew(fi) for fi in fr / gain])  # (3n, 3): f x p = [f]_x p
    b = m.reshape(-1)
    p, *_ = np.linalg.lstsq(a, b, rcond=None)
    dof_m = max(1, 3 * n - 3)
    var_m = float(np.sum((a @ p - b) ** 2) / dof_m)
    ata_inv = np.linalg.pinv(a.T @ a)
    p_se = np.sqrt(np.maximum(np.diag(ata_inv) * var_m, 0.0))
    angles = rot.as_euler("xyz", degrees=True)
    jac = np.zeros((3, 3))
    for k in range(3):  # d(angles) / d(rotation vector of the peg frame), numerically
        d = np.zeros(3)
        d[k] = 1e-6
        jac[:, k] = ((Rotation.from_rotvec(d) * rot).as_euler("xyz", degrees=True) - angles) / 1e-6
    angles_se = np.sqrt(np.maximum(np.diag(jac @ cov_rot @ jac.T), 0.0))
    return CalibrationResult(p, p_se, angles, angles_se, gain, gain_se, n)


def calibration_spot(config: Config) -> NDArray[np.float64]:
    """(2,) where the routine presses (m, base frame): on the plate in +x of the hole, the peg face
    clear of the hole's edge (and chamfer) by a margin and inside the plate's edge."""
    g = config.geometry
    peg_r = max(g.peg_half_size_m)
    hole_r = max(g.hole_half_size_m) + g.hole_chamfer_m
    edge = g.plate_half_width_m - peg_r - SLIDE_LENGTH_M
    near = hole_r + peg_r + SLIDE_LENGTH_M + 0.002
    if near > edge:
        raise ConfigError(
            "geometry.plate_half_width_m: the plate has no spot for the calibration (the peg face plus a 3 mm "
            "slide must fit between the hole and the plate's edge)"
        )
    return np.asarray(g.hole_xy_m, dtype=float) + np.array([0.5 * (near + edge), 0.0])


class _Run:
    """The routine's supervised ticks and its samples."""

    def __init__(self, robot: Robot, config: Config) -> None:
        self.robot = robot
        self.config = config
        self.sup = SafetySupervisor.from_config(config)
        r = config.robot
        self.k = np.asarray(r.stiffness_n_per_m, dtype=float)
        self.d = 2.0 * r.damping_ratio * np.sqrt(self.k * (r.mass_kg + r.tool_mass_kg))
        self.samples: list[CalibrationSample] = []
        self.max_force_n = 0.0
        self.t0 = robot.read().time_s

    def tick(self, target: NDArray[np.float64]) -> None:
        st = self.robot.read()
        self.max_force_n = max(self.max_force_n, float(np.linalg.norm(st.wrench[:3])))
        fault = self.sup.check(st)
        if fault is not None:
            self.robot.stop()
            retract(self.robot, self.config)
            raise CalibrationError(f"calibration stopped: {fault} ({self.sup.fault_detail})")
        self.robot.command(target)

    def hold(self, target: NDArray[np.float64], settle_s: float, average_s: float) -> None:
        period = self.robot.control_period_s
        for _ in range(int(round(settle_s / period))):
            self.tick(target)
        ticks = int(round(average_s / period))
        if ticks > 0:
            self._average(lambda _k: target, ticks)

    def _average(self, path: Any, ticks: int, velocity: NDArray[np.float64] | None = None) -> None:
        acc_w, acc_f = np.zeros(6), np.zeros(3)
        damper = np.zeros(3) if velocity is None else self.d * velocity
        for k in range(ticks):
            self.tick(path(k))
            st = self.robot.read()
            acc_w += st.wrench
            acc_f += self.k * (st.position - st.commanded_position) + damper
        self.samples.append(CalibrationSample(acc_w / ticks, acc_f / ticks))

    def slide(self, start: NDArray[np.float64], direction: NDArray[np.float64]) -> None:
        """Slide ``SLIDE_LENGTH_M`` along ``direction`` at ``SLIDE_SPEED_M_S``; the second half, at a
        steady speed (the friction fully developed), is one sample; then back, unrecorded."""
        period = self.robot.control_period_s
        step = SLIDE_SPEED_M_S * period * direction
        n = int(round(SLIDE_LENGTH_M / SLIDE_SPEED_M_S / period))
        half = n // 2
        for k in range(half):
            self.tick(start + (k + 1) * step)
        self._average(lambda k: start + (half + k + 1) * step, n - half, velocity=SLIDE_SPEED_M_S * direction)
        end = start + n * step
        for k in range(n):
            self.tick(end - (k + 1) * step)


def run_calibration(robot: Robot, config: Config) -> CalibrationResult:
    """Run the routine (module docstring) on ``robot`` and estimate the mounting.

    ``robot`` must read the *raw* sensor (no ``[calibration]`` applied). The peg ends at hover
    height above the calibration spot. Raises :class:`CalibrationError` on a safety fault or
    when no contact is found within 10 mm below the expected plate.
    """
    dc = config.descent
    spot = calibration_spot(config)
    hover = np.array([spot[0], spot[1], dc.hover_height_m])
    mv = move_to(robot, hover, config, speed_m_s=dc.move_speed_m_s)
    if not mv.completed:
        retract(robot, config)
        raise CalibrationError(f"calibration: the move to the calibration spot stopped: {mv.reason}")
    run = _Run(robot, config)
    robot.tare()  # in free space: the tool weight and the bias vanish
    period = robot.control_period_s
    noise = NoiseEstimator()  # the contact threshold scales with the noise measured after the tare
    for _ in range(int(round(NOISE_S / period))):
        run.tick(hover)
        noise.update(robot.read().wrench)
    sigma = noise.sigma()
    contact_n = CONTACT_N if sigma is None else max(CONTACT_N, CONTACT_SIGMAS * float(sigma[:3].max()))
    # slow descent until the raw |F| shows the contact
    z = float(hover[2])
    contact = False
    for _ in range(int(round((dc.hover_height_m + 0.01) / (DESCENT_SPEED_M_S * period)))):
        z -= DESCENT_SPEED_M_S * period
        run.tick(np.array([spot[0], spot[1], z]))
        if float(np.linalg.norm(robot.read().wrench[:3])) > contact_n:
            contact = True
            break
    if not contact:
        retract(robot, config)
        raise CalibrationError("calibration: no contact with the plate within 10 mm below it")
    z_touch = float(robot.read().position[2])
    kz = float(run.k[2])
    for f_target in PRESS_FORCES_N:
        run.hold(np.array([spot[0], spot[1], z_touch - f_target / kz]), SETTLE_S, AVERAGE_S)
    press = np.array([spot[0], spot[1], z_touch - SLIDE_FORCE_N / kz])
    run.hold(press, SETTLE_S, 0.0)  # settle at the slides' force, unrecorded
    for d in ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)):
        run.slide(press, np.array([d[0], d[1], 0.0]))
    retract(robot, config)
    result = estimate(run.samples)
    return CalibrationResult(
        result.sensor_offset_m, result.sensor_offset_se_m, result.sensor_tilt_deg, result.sensor_tilt_se_deg,
        result.force_gain, result.force_gain_se, result.samples,
        robot_time_s=float(robot.read().time_s - run.t0), max_force_n=run.max_force_n,
    )  # fmt: skip
