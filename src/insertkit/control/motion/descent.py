"""One insertion attempt: descend onto the hole under supervision, and the moves around it.

An attempt (:func:`run_descent`) follows a reference that either comes from a DMP
rollout (then continues past its end at the constant approach speed ``v`` along
-z) or, for a straight descent, starts at the current pose and advances at ``v``
along -z above ``target_xy``. The reference goes through the accommodation
controller (eq. 1) or, for comparison, a plain stiffness controller (x_c = x_r).
Every tick the safety supervisor sees the state first; the attempt ends when

* the tip is ``insert_depth_m`` below the plate surface (z = 0): ``"inserted"``, or
  ``"off_plate"`` where its centre is beyond the finite plate's edge (it fell off): which of the
  two is the depth judge's call (``judge``), by default the plate about the caller's hole estimate;
* the contact wrench has settled (steady-state detector): ``"steady"``; or, with
  ``reading.mode = "early"``, the early reading was taken (control/sensing/early_reading.py): ``"read"``;
* ``max_duration_s`` has passed: ``"timeout"``;
* the supervisor latched a fault: its reason code (``"force_limit"``, ``"nan"``, ...),
  and the arm retracts vertically at once.

Each tick is one step of :class:`_Descent`: sense (the supervisor, then the contact state of
:class:`~insertkit.control.sensing.contact_state.ContactTracker`: free, contact, supported), record,
end (a fault, a stuck peg, the depth) or read (the steady state or the early reading), then the next
reference (the slow zone, the bore) and the law's command.

All positions are TCP (peg tip) positions in the robot base frame (m); the wrench
is the tared contact wrench on the peg in the sensor frame (N, N*m).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from insertkit.config import Config
from insertkit.control.laws.descent_law import DescentController, make_descent_controller
from insertkit.control.motion.free_space import command_only_retract, fault_retract, unwatched_move
from insertkit.control.motion.profile import min_jerk_ticks, settle_ticks
from insertkit.control.safety.jam import JamAction, make_jam_monitor
from insertkit.control.safety.speed_policy import SpeedPolicy, expected_surface_z_m
from insertkit.control.safety.supervisor import SafetySupervisor
from insertkit.control.sensing.contact_state import ContactTracker, ContactView
from insertkit.control.sensing.early_reading import EarlyReader, SupportDetector, make_wrench_reader
from insertkit.reasons import DESCENT_ENDS, Reason
from insertkit.robot import Robot, RobotState

__all__ = [
    "PHASE_CONTACT",
    "PHASE_FREE",
    "PHASE_RECOVER",
    "PHASE_RETRACT",
    "PHASE_STEADY",
    "DepthJudge",
    "DescentResult",
    "free_space_drift",
    "Trace",
    "approach_plan",
    "estimate_judge",
    "move_duration_s",
    "move_to",
    "retract",
    "limit_descent_speed",
    "run_descent",
    "touchdown_speed_m_s",
    "expected_surface_z_m",
]

PHASE_FREE, PHASE_CONTACT, PHASE_STEADY, PHASE_RETRACT = 0, 1, 2, 3
#: a tick of a jam recovery in the bore (control/safety/jam.py)
PHASE_RECOVER = 4

# The built-in names; any key of control.controllers.DESCENT_CONTROLLERS is accepted.
ControllerName = Literal["gac", "stiffness"]


@dataclass(frozen=True)
class Trace:
    """Time series of one attempt, one row per control tick.

    Attributes:
        time_s: (N,) time since the attempt started (s).
        commanded_position: (N, 3) commanded TCP position, base frame (m).
        measured_position: (N, 3) measured TCP position, base frame (m).
        wrench: (N, 6) contact wrench on the peg, sensor frame (N, N*m).
        phase: (N,) int8, PHASE_FREE / PHASE_CONTACT / PHASE_STEADY / PHASE_RETRACT.
    """

    time_s: NDArray[np.float64]
    commanded_position: NDArray[np.float64]
    measured_position: NDArray[np.float64]
    wrench: NDArray[np.float64]
    phase: NDArray[np.int8]

    def as_dict(self) -> dict[str, NDArray]:
        return {
            "time_s": self.time_s,
            "commanded_position": self.commanded_position,
            "measured_position": self.measured_position,
            "wrench": self.wrench,
            "phase": self.phase,
        }


@dataclass(frozen=True)
class DescentResult:
    """Outcome of one attempt (see module docstring for ``reason``)."""

    inserted: bool
    reason: Reason
    steady_wrench: NDArray[np.float64] | None
    settle_time_s: float | None
    max_force_n: float
    duration_s: float
    final_position: NDArray[np.float64]
    trace: Trace = field(repr=False)
    fault_detail: str = ""
    #: tip height (m, base frame) when the contact first carried the peg (in contact, tip still
    #: for 5 ticks), None if it never did or sank more than 0.05 mm from the first touch to
    #: there: the plate's surface to within the sink at that force (<= 0.01 mm measured at
    #: 1 N: rim, edge and face contacts, nominal and realistic worlds)
    contact_z_m: float | None = None
    #: robot time (s) spent in jam recoveries in the bore (control/safety/jam.py), and how many ran
    recovery_s: float = 0.0
    recoveries: int = 0

    @property
    def faulted(self) -> bool:
        return self.reason not in DESCENT_ENDS


class _Recorder:
    """Preallocated trace buffer (no allocation per tick beyond the row copy)."""

    def __init__(self, capacity: int) -> None:
        self.n = 0
        self.t = np.empty(capacity)
        self.xc = np.empty((capacity, 3))
        self.x = np.empty((capacity, 3))
        self.w = np.empty((capacity, 6))
        self.ph = np.empty(capacity, dtype=np.int8)

    def add(self, t: float, xc: NDArray, x: NDArray, w: NDArray, ph: int) -> None:
        i = self.n
        if i == self.t.shape[0]:
            return  # capacity is the attempt's tick cap; never reached in practice
        self.t[i], self.xc[i], self.x[i], self.w[i], self.ph[i] = t, xc, x, w, ph
        self.n += 1

    def trace(self) -> Trace:
        n = self.n
        return Trace(self.t[:n].copy(), self.xc[:n].copy(), self.x[:n].copy(), self.w[:n].copy(), self.ph[:n].copy())


def move_to(
    robot: Robot,
    target: ArrayLike,
    *,
    speed_m_s: float,
    settle_s: float = 0.1,
    start: ArrayLike | None = None,
    supervisor: SafetySupervisor | None = None,
) -> Reason | None:
    """Free-space straight-line move of the TCP to ``target`` (3,) with a minimum-jerk profile.

    The duration is 1.875 * distance / speed (the peak speed of a minimum-jerk move is
    1.875x its mean), then ``settle_s`` of holding the target. Without a ``supervisor`` it
    uses only commands, never the wrench, so it is the safe action even when the sensor
    has failed. With one, every tick's state is checked first and on a fault (an unexpected
    contact over the force limit, ...) the robot stops where it is and the fault's reason is
    returned (the caller retracts); otherwise None. Not guarded by height: see
    :func:`insertkit.control.motion.free_space.move_to` for the guarded move.
    """
    return unwatched_move(robot, target, speed_m_s=speed_m_s, settle_s=settle_s, start=start, supervisor=supervisor)


def move_duration_s(distance_m: float, *, speed_m_s: float, control_period_s: float, settle_s: float = 0.1) -> float:
    """Robot time that :func:`move_to` takes for a straight move of ``distance_m`` (s).

    ``ceil(1.875 d / speed / T)`` ticks of motion plus ``round(settle_s / T)`` of holding.
    """
    n = min_jerk_ticks(distance_m, speed_m_s, control_period_s)
    return (n + settle_ticks(settle_s, control_period_s)) * control_period_s


def retract(
    robot: Robot,
    config: Config,
    *,
    height_m: float | None = None,
    speed_m_s: float | None = None,
    settle_s: float = 0.1,
) -> None:
    """Retract vertically to ``height_m`` above the plate (default descent.retract_height_m), by
    commands only (:func:`insertkit.control.motion.free_space.command_only_retract`).

    ``speed_m_s`` defaults to descent.retract_speed_m_s; ``settle_s`` as in :func:`move_to`.
    """
    command_only_retract(robot, config, height_m=height_m, speed_m_s=speed_m_s, settle_s=settle_s)


#: longest the free-space check waits for a reading that stopped changing (s): a sensor whose
#: packets lag (100 ms in bench_faults) still shows the contact after the one-shot's 0.04 s retract
_FREE_SPACE_MAX_WAIT_S = 0.5


def free_space_drift(robot: Robot, supervisor: SafetySupervisor, *, ticks: int = 14) -> Reason | None:
    """After a retract: the supervisor's drift check on the mean wrench of ``ticks`` ticks held in
    free space (:meth:`~insertkit.control.safety.supervisor.SafetySupervisor.check_drift`).

    The tolerances are the supervisor's, scaled to the noise measured after the tare
    (:meth:`~insertkit.control.safety.supervisor.SafetySupervisor.drift_tolerances`). A window within them passes
    at once (the nominal case: ``ticks`` ticks). One that is not is judged only once the reading has stopped changing (two
    consecutive windows within half the tolerance of each other: a drifted or stepped bias is a
    constant offset) or after ``_FREE_SPACE_MAX_WAIT_S``: a lagging sensor still reads the
    contact that the retract has left, and that reading decays to zero. A non-finite window is
    judged at once. Returns the check's reason (latched in ``supervisor``) or None.
    """
    tol_f, tol_m = supervisor.drift_tolerances(ticks)  # scaled to the noise measured after the tare
    cmd = robot.read().commanded_position
    n_max = max(1, int(np.ceil(_FREE_SPACE_MAX_WAIT_S / robot.control_period_s / ticks)))
    prev: NDArray[np.float64] | None = None
    mean = np.zeros(6)
    for _ in range(n_max):
        acc = np.zeros(6)
        for _ in range(ticks):
            robot.command(cmd)
            acc += robot.read().wrench
        mean = acc / ticks
        if not np.all(np.isfinite(mean)):
            break
        if np.linalg.norm(mean[:3]) <= tol_f and np.linalg.norm(mean[3:]) <= tol_m:
            break
        if prev is not None:
            dw = mean - prev
            if np.linalg.norm(dw[:3]) < 0.5 * tol_f and np.linalg.norm(dw[3:]) < 0.5 * tol_m:
                break  # a constant offset: the tare drifted
        prev = mean
    return supervisor.check_drift(mean, window_ticks=ticks)


def limit_descent_speed(reference: NDArray[np.float64], *, max_step_m: float, below_z_m: float) -> NDArray[np.float64]:
    """Slow a reference (M, 3) to at most ``max_step_m`` per row downwards once below ``below_z_m``.

    A DMP replays the demonstrator's speed all the way into the hole; if the peg meets the
    rim at that speed the contact force overshoots before the accommodation settles it (a
    30 mm/s approach peaked at 42 N). Near the plate the reference therefore descends at
    no more than the GAC's approach speed v (``max_step_m = v*T``), so the bound of
    eq. (1), v*T*(1-gamma)/K_a, holds from the first contact. x and y are unchanged; the
    slowed rows end higher than the DMP, and the constant-speed continuation takes over.
    """
    out = reference.copy()
    z = out[0, 2]
    for j in range(1, out.shape[0]):
        dz = reference[j, 2] - reference[j - 1, 2]
        if z < below_z_m and dz < -max_step_m:
            dz = -max_step_m
        z += dz
        out[j, 2] = z
    return out


#: depth below the plate's top (m) past which a tip that met no face contact is in the bore:
#: the foundation layer (1 mm) plus a margin
_BORE_ENTRY_M = 1.5e-3

#: Known surface (a re-approach after a contact): the slow zone starts v times this above
#: the measured surface, for the tip's lag behind a reference that slows from v to the touchdown
#: speed. Measured (whole face from 1 mm, true substep peak until 0.1 s after the touch, 12 noise
#: seeds, max / median): no margin 12.8 / 7.8 N; 0.1 mm 10.8 / 6.4 N; 0.2 mm (this) 8.2 / 3.7 N;
#: 0.35 mm 8.0 / 6.1 N; the 1 mm band 8.0 / 6.0 N (the rest is the GAC's rise after the support).
_KNOWN_SURFACE_LAG_S = 0.02
#: Known surface: a tip this far below it that has touched nothing is in the bore (a rim, edge or
#: face contact is detected within 0.01 mm of the surface: 20x that)
_BORE_BELOW_KNOWN_M = 0.2e-3


#: a contact that sank more than this from the first touch to the rest (a crescent pressing into
#: the foundation layer, or a first "touch" that was noise) does not measure the surface
_SURFACE_SINK_M = 0.05e-3


def _measured_surface(z_felt: float | None, z_rest: float | None) -> float | None:
    """The surface height a descent measured (m): where the tip came to rest, if it rested
    within :data:`_SURFACE_SINK_M` of where it first felt the contact; else None (unknown)."""
    if z_felt is None or z_rest is None or z_felt - z_rest > _SURFACE_SINK_M:
        return None
    return z_rest


def _surface_allowance_m(config: Config) -> float:
    """How much the contact height at one aim may differ from that at another on the same flat
    plate (m): a chamfer contact is up to the chamfer widths (45 deg) below the top, and a peg
    tilted by theta in the gripper touches with a different face point, up to 2 r sin(theta)."""
    g = config.geometry
    tilt = 0.0
    var = getattr(config, "variability", None)
    if var is not None:
        tilt = max(abs(float(a)) for a in var.grasp_tilt_deg)
    r = math.hypot(*g.peg_half_size_m)
    return g.hole_chamfer_m + g.peg_chamfer_m + 2.0 * r * math.sin(math.radians(tilt))


def approach_plan(config: Config, *, z_start_m: float, surface_z_m: float | None = None) -> tuple[float, float]:
    """Where a straight descent's slow zone starts and how fast its reference runs above it.

    Returns ``(z_slow, V)``: the height (m) below which the reference runs at the touchdown speed
    ``v_td`` (:func:`touchdown_speed_m_s`) until the support, and the speed ``V`` (m/s) above it,
    where no contact can come. The tip lags a reference that slows from ``V`` by about
    ``V * L`` (``L`` = 0.02 s, measured: see ``_KNOWN_SURFACE_LAG_S``), so the slow zone must
    reach ``V * L`` above the highest surface ``z_top`` a contact can come from:

    * surface unknown: ``z_top`` is the highest expected surface (:func:`expected_surface_z_m`),
      the slow zone starts ``descent.touchdown_band_m`` above it, and ``V = band / L`` (50 mm/s
      for the 1 mm band), or ``v`` where the band is narrower than ``v L``;
    * surface measured by an earlier contact (``surface_z_m``, plus the chamfer and tilt
      allowance of the contact height): ``V`` minimises the time to the surface from
      ``z_start_m``, ``(D - V L) / V + V L / v_td``, i.e. ``V = sqrt(D v_td / L)``, and the
      slow zone starts ``V L`` above ``z_top``;

    ``V`` within [``v``, the fastest free-space speed of the config, the exploration's move between
    trials at hover height (``exploration.transfer_speed_m_s``) or ``descent.move_speed_m_s``].
    Without a slow zone (``descent.touchdown_force_n = None``): ``V = v``.
    """
    v = config.accommodation.approach_speed_m_s
    v_td = touchdown_speed_m_s(config)
    band = config.descent.touchdown_band_m
    z_top = expected_surface_z_m(config)
    if v_td >= v:
        return z_top + band, v
    cap = max(v, config.descent.move_speed_m_s, config.exploration.transfer_speed_m_s)
    lag = _KNOWN_SURFACE_LAG_S
    if surface_z_m is None:
        return z_top + band, (v if band < v * lag else min(cap, band / lag))
    z_top = surface_z_m + _surface_allowance_m(config)
    speed = min(cap, max(v, math.sqrt(max(0.0, z_start_m - z_top) * v_td / lag)))
    return z_top + speed * lag, speed


def touchdown_speed_m_s(config: Config) -> float:
    """The reference speed (m/s) near the expected contact height.

    A mass ``m`` (the arm's effective mass plus the tool) arriving at speed ``v`` on the
    plate's elastic foundation (modulus ``k``, damping ``c`` per unit area) under the whole
    peg face (area ``A``, the stiffest case) peaks at about

        F_peak = v * (sqrt(k A m) + c A)

    (undamped impact ``v sqrt(k_c m)`` plus the damper's ``c_c v``). Measured on the whole
    face at 4 substeps without slowing: 15.6-29.7 N true (substep) peak at 10 mm/s over 6
    noise seeds, the peg bouncing on the plate (the explicit foundation force near its
    integration limit returns energy); the per-tick sensor reading showed 9-15 N. The
    touchdown speed is the approach speed ``v`` capped so that ``F_peak <=
    descent.touchdown_force_n`` (6 N: 2.4 mm/s), with which the peak is the steady force
    (8.9 N at 10 mm/s, 17.8 N at 20 mm/s, 12 seeds each). The steady contact force of
    eq. (1) is unchanged because the reference returns to ``v`` once in contact.
    On a real cell the plate's stiffness would be measured; here it is the simulation's
    (``sim.contact``).
    """
    v = config.accommodation.approach_speed_m_s
    target = config.descent.touchdown_force_n
    if target is None:
        return v
    c = config.sim.contact
    area = math.pi * config.geometry.peg_radius_m**2
    mass = config.robot.mass_kg + config.robot.tool_mass_kg
    per_speed = math.sqrt(c.foundation_modulus_n_per_m3 * area * mass) + c.foundation_damping_n_s_per_m3 * area
    return min(v, target / per_speed)


#: a tip at the insertion depth at (x, y) (m, base frame): True where it went into the hole,
#: False where it fell past the plate's edge
DepthJudge = Callable[[NDArray[np.float64]], bool]


def estimate_judge(config: Config, hole_xy_m: ArrayLike | None = None) -> DepthJudge:
    """The judgement a real cell can make: over the plate (:meth:`GeometryConfig.over_plate`) about
    the hole estimate ``hole_xy_m`` (2,) (m; default the nominal ``geometry.hole_xy_m``)."""
    centre = None if hole_xy_m is None else _xy(hole_xy_m)
    return lambda xy: config.geometry.over_plate(xy, centre)


def _xy(v: ArrayLike) -> tuple[float, float]:
    a = np.asarray(v, dtype=float).reshape(-1)
    return float(a[0]), float(a[1])


@dataclass(frozen=True)
class _Plan:
    """The reference of one descent, fixed before its first tick (heights in m, steps in m per tick)."""

    ref: NDArray[np.float64]  # (M, 3) the given rows (one row: a straight descent from the start)
    z_slow: float  # below it, until the support, the reference runs at the touchdown speed
    step_free: float  # above z_slow, after the rows
    step_z: float  # the approach speed v times T
    step_td: float  # the touchdown speed times T
    z_in_bore: float  # below it a tip that has felt the plate is in the bore
    z_in_bore_untouched: float  # likewise for a tip that has touched nothing


def _plan(
    config: Config,
    start: NDArray[np.float64],
    period: float,
    *,
    target_xy: ArrayLike | None,
    reference: ArrayLike | None,
    surface_z_m: float | None,
    hole_xy_m: ArrayLike | None,
) -> _Plan:
    """The descent's reference and speeds (see :func:`run_descent`)."""
    step_z = config.accommodation.approach_speed_m_s * period
    z_slow, v_free = approach_plan(config, z_start_m=float(start[2]), surface_z_m=surface_z_m)
    aim_xy = start[:2] if target_xy is None else np.asarray(target_xy, dtype=float).reshape(2)
    if reference is None:
        # outside the clear disc about the hole estimate an obstacle may stand above the plate: the
        # free part runs at the obstacle guard's speed (control/safety/speed_policy.py)
        v_free = SpeedPolicy.for_trial(config, hole_xy_m).at(aim_xy, v_free)
        ref = np.array([[aim_xy[0], aim_xy[1], start[2]]])
    else:  # the slow zone is applied online: it ends with the support
        ref = limit_descent_speed(
            np.asarray(reference, dtype=float).reshape(-1, 3), max_step_m=step_z, below_z_m=config.descent.hover_height_m
        )
    # Below the foundation layer and the wall's top with no face contact the tip is in the bore:
    # no plate contact is coming, so the rest of the insertion depth runs at v (at the touchdown
    # speed the last 3.5 mm of every insertion cost 1.5 s). With the surface known, a tip 0.2 mm
    # below it that has touched nothing is already in the bore.
    z_in_bore = expected_surface_z_m(config) - _BORE_ENTRY_M
    untouched = z_in_bore
    if surface_z_m is not None:
        untouched = max(z_in_bore, surface_z_m - _surface_allowance_m(config) - _BORE_BELOW_KNOWN_M)
    step_td = touchdown_speed_m_s(config) * period
    return _Plan(ref, z_slow, v_free * period, step_z, step_td, z_in_bore, untouched)


def _support_cap_n(ctrl: DescentController, step_td: float, period: float) -> float:
    """The most force the support's contact test may ask for (N): half the accommodation's
    steady force at the touchdown speed (eq. 1; 2.1 N by default). A noise threshold of 5 sigma
    above it (sensor noise >= 0.45 N, or a stiff servo's free-space ringing) never saw the support,
    so the reference stayed slow and the contact settled at 2.1 N instead of 8.9 N; the support also
    needs the tip still for a few ticks, which a tip in free space (moving with the reference) never is."""
    f_td = getattr(ctrl, "predicted_force", None)
    return math.inf if f_td is None else 0.5 * float(f_td(step_td / period, period))


class _Descent:
    """The state of one running descent; :func:`run_descent` steps it tick by tick."""

    def __init__(self, robot: Robot, config: Config, plan: _Plan, ctrl: DescentController, sup: SafetySupervisor,
                 judge: DepthJudge, n_max: int) -> None:  # fmt: skip
        period = robot.control_period_s
        self.robot, self.config, self.plan, self.ctrl, self.sup, self.judge = robot, config, plan, ctrl, sup, judge
        self.reader = make_wrench_reader(config, period)  # the steady-state detector, or the early reader
        self.read_during_reference = bool(getattr(self.reader, "reads_during_reference", False))
        # the reference leaves the touchdown speed only once the contact carries the peg: a small
        # crescent lets the peg sink through the foundation layer onto the hole wall's top, which it
        # must meet slowly too (a 37 N spike at |d| = 1.1 mm when the speed returned to v at the touch)
        support = SupportDetector(0.25 * plan.step_td, supported=plan.step_td >= plan.step_z)
        self.contact = ContactTracker(config.steady_state, support, support_cap_n=_support_cap_n(ctrl, plan.step_td, period),
                                      on_touch=self.reader.set_noise, on_noise=self._set_noise)  # fmt: skip
        self.jam = make_jam_monitor(config, period_s=period, surface_z_m=expected_surface_z_m(config))
        self.jam_act: JamAction | None = None
        self.rec = _Recorder(n_max + 1)
        self.max_force = 0.0
        self.inserted = False
        self.z_ref = float(plan.ref[0, 2])
        self.xr6 = np.zeros(6)
        self.xr6[:3] = plan.ref[0]
        self.xy_shift = np.zeros(2)  # the jam recoveries' shifts of the horizontal reference (m)

    def _set_noise(self, sigma: NDArray[np.float64]) -> None:
        """The noise measured in free space scales the supervisor's and the jam monitor's thresholds."""
        self.sup.set_noise(sigma)
        if self.jam is not None:
            self.jam.set_noise(sigma)

    def _phase(self, st: RobotState, view: ContactView | None, fault: Reason | None) -> int:
        """The tick's trace phase; a jam monitor's recovery is decided here too (it needs a clean tick)."""
        phase = PHASE_STEADY if self.reader.settled else (PHASE_CONTACT if view is not None and view.in_contact else PHASE_FREE)
        if self.jam is not None and fault is None:  # a stall in the bore: realign, back off, re-descend
            self.jam_act = self.jam.update(st, self.z_ref)
            if self.jam_act.recovering:
                phase = PHASE_RECOVER
        return phase

    def _end(self, st: RobotState, fault: Reason | None) -> Reason | None:
        """A fault, a stuck peg, or the depth (the judge tells in the hole from off the plate)."""
        if fault is not None:
            return fault
        if self.jam_act is not None and self.jam_act.stop is not None:
            return self.jam_act.stop
        if st.position[2] < -self.config.descent.insert_depth_m:
            self.inserted = self.judge(st.position[:2])
            return Reason.INSERTED if self.inserted else Reason.OFF_PLATE
        return None

    def _read(self, k: int, t: float, st: RobotState, fz_b: float, supported: bool) -> bool:
        """Feed the reader; True when it fired. The quasi-static wrench is only meaningful once the
        reference advances at the constant speed v (paper, section V-B), after a DMP reference ends
        (the early reader reads during it, from the support), and never during a jam recovery."""
        if not (self.read_during_reference or k >= self.plan.ref.shape[0] - 1):
            return False
        if self.jam is not None and self.jam.in_bore:
            return False
        if isinstance(self.reader, EarlyReader):
            return self.reader.update(t, st.wrench, fz_b, supported=supported)
        return self.reader.update(t, st.wrench, fz_b)

    def _advance(self, k: int, z: float, supported: bool) -> None:
        """The reference for the next tick: the given rows, then constant speed down. In the slow zone
        (below z_slow, until the support, out of the bore) a row descends no faster than the touchdown
        speed, the slowed rows ending higher than the DMP; after the support the rows run at their own."""
        p, j = self.plan, k + 1
        in_bore = z < (p.z_in_bore if self.contact.felt else p.z_in_bore_untouched)
        slow = not supported and self.z_ref < p.z_slow and not in_bore
        if j < p.ref.shape[0]:
            dz = float(p.ref[j, 2] - p.ref[j - 1, 2])
            self.z_ref += max(dz, -p.step_td) if slow else dz
            self.xr6[:2] = p.ref[j, :2]
        else:
            self.z_ref -= p.step_td if slow else (p.step_free if self.z_ref >= p.z_slow else p.step_z)
            self.xr6[:2] = p.ref[-1, :2]
        if self.jam_act is not None:
            if self.jam_act.xy_shift is not None:
                self.xy_shift += self.jam_act.xy_shift
            if self.jam_act.z_ref is not None:
                self.z_ref = self.jam_act.z_ref
        self.xr6[:2] += self.xy_shift

    def _command(self, wb: NDArray[np.float64]) -> None:
        """The law's command for the reference; a jam realignment turns the peg by the measured moment."""
        self.xr6[2] = self.z_ref
        if self.jam_act is not None and self.jam_act.recovering:
            # a recovery holds the horizontal command where the bore held the tip (the stall's shift):
            # out of the bore the tared reading carries the turned tool's weight (m g times the turn),
            # which the lateral accommodation would integrate into a drift off the bore
            wb = wb.copy()
            wb[0:2] = 0.0
            wb[3:6] = 0.0
        target = self.ctrl.update(self.xr6, wb)[:3]
        if self.jam_act is not None and self.jam_act.orientation is not None:
            self.robot.command(target, self.jam_act.orientation)
        else:
            self.robot.command(target)

    def tick(self, k: int, t0: float, stop_on_steady: bool) -> Reason | None:
        """One control tick: sense, record, end or read, then command. Returns the end's reason."""
        st = self.robot.read()
        t, w = st.time_s - t0, st.wrench
        f = float(np.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]))
        if f == f:  # the tick that trips the limit counts too; a NaN reading does not
            self.max_force = max(self.max_force, f)
        fault = self.sup.check(st)
        wb = st.wrench_in_base()  # every decision is on the base-frame force
        z = float(st.position[2])
        view = self.contact.update(wb, z, faulted=fault is not None)
        self.rec.add(t, st.commanded_position, st.position, w, self._phase(st, view, fault))
        end = self._end(st, fault)
        if end is not None:
            return end
        if self._read(k, t, st, float(wb[2]), view.supported) and stop_on_steady:
            return getattr(self.reader, "reason", Reason.STEADY)
        self._advance(k, z, view.supported)
        self._command(wb)
        return None

    def result(self, reason: Reason, t0: float) -> DescentResult:
        """The outcome; after a fault or a stuck peg the arm has stopped and retracted."""
        duration = self.robot.read().time_s - t0
        final = self.robot.read().position.copy()
        if self.sup.fault is not None or reason in (Reason.JAMMED, Reason.WEDGED):
            fault_retract(self.robot, self.config)
        det, jam, period = self.reader, self.jam, self.robot.control_period_s
        return DescentResult(
            inserted=self.inserted,
            reason=reason,
            steady_wrench=None if det.steady_wrench is None else det.steady_wrench.copy(),
            settle_time_s=det.settle_time_s,
            max_force_n=self.max_force,
            duration_s=duration,
            final_position=final,
            trace=self.rec.trace(),
            fault_detail=self.sup.fault_detail,
            contact_z_m=_measured_surface(self.contact.felt_z_m, self.contact.support.rest_z_m),
            recovery_s=0.0 if jam is None else jam.recovery_ticks * period,
            recoveries=0 if jam is None else jam.recoveries,
        )


def run_descent(
    robot: Robot,
    config: Config,
    *,
    target_xy: ArrayLike | None = None,
    reference: ArrayLike | None = None,
    controller: ControllerName | str | DescentController = "gac",
    supervisor: SafetySupervisor | None = None,
    stop_on_steady: bool = True,
    max_duration_s: float | None = None,
    surface_z_m: float | None = None,
    hole_xy_m: ArrayLike | None = None,
    judge: DepthJudge | None = None,
) -> DescentResult:
    """Run one supervised descent attempt and return its result and trace.

    Args:
        robot: any :class:`~insertkit.robot.Robot`, tared in free space by the caller.
        config: the configuration (accommodation, steady state, descent, safety).
        target_xy: (2,) where a straight descent aims (m); default: the current command's x, y.
        reference: (M, 3) reference positions at the control period (e.g. a DMP rollout)
            whose first row is the start; after its end the reference continues at
            ``accommodation.approach_speed_m_s`` along -z. The steady-state detector
            is armed only in that constant-speed phase.
        controller: a registered name, "gac" (eq. 1 on the configured axes) or "stiffness"
            (x_c = x_r) (see :data:`~insertkit.control.laws.descent_law.DESCENT_CONTROLLERS`),
            or a :class:`~insertkit.control.laws.descent_law.DescentController` instance.
        supervisor: the safety supervisor (a fresh one from config.safety by default).
        stop_on_steady: end the attempt when the contact settles.
        max_duration_s: cap (default descent.max_duration_s).
        surface_z_m: the plate's surface height that an earlier contact of this insertion
            measured (its :attr:`DescentResult.contact_z_m`, m), or None. Known, it replaces the
            expected surface and its band for the slow zone (:func:`approach_plan`), and the
            reference leaves the touchdown speed again once the tip is 0.2 mm below it without
            having touched anything (in the bore). The touchdown itself (from the first touch
            until the contact carries the peg) is as slow as without it.
        hole_xy_m: (2,) where the caller believes the hole is (m, base frame: the camera's
            estimate); default the nominal ``geometry.hole_xy_m``. It is the centre of the plate for
            the depth test's "over the plate" judgement (:func:`estimate_judge`; a moved hole moves its
            plate: the nominal centre would call a peg in a hole 6 cm away "off the plate"), and the
            centre of the clear zone (``safety.clear_radius_m``, :mod:`insertkit.control.safety.speed_policy`):
            a straight descent aimed outside it runs its free part no faster than
            ``safety.contact_safe_speed_m_s``.
        judge: whether a tip at the insertion depth at (x, y) went into the hole or fell off the
            plate; default :func:`estimate_judge` about ``hole_xy_m``. An evaluation that knows where
            the plate truly is passes its own (:func:`insertkit.trial_setup.depth_judge`).
    """
    period = robot.control_period_s
    sup = supervisor or SafetySupervisor.from_config(config)
    ctrl = make_descent_controller(controller, config) if isinstance(controller, str) else controller
    cap = config.descent.max_duration_s if max_duration_s is None else max_duration_s
    n_max = int(np.ceil(cap / period))
    st0 = robot.read()
    start = st0.commanded_position.copy()
    plan = _plan(config, start, period, target_xy=target_xy, reference=reference, surface_z_m=surface_z_m,
                 hole_xy_m=hole_xy_m)  # fmt: skip
    d = _Descent(robot, config, plan, ctrl, sup, judge or estimate_judge(config, hole_xy_m), n_max)
    ctrl.reset(d.xr6, np.concatenate([start, np.zeros(3)]))
    t0 = st0.time_s
    for k in range(n_max):
        reason = d.tick(k, t0, stop_on_steady)
        if reason is not None:
            return d.result(reason, t0)
    return d.result(Reason.TIMEOUT, t0)
