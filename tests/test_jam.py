"""Jam and wedge detection and the bounded recovery (control/safety/jam.py), decided against scripted robots.

No physics here: a fake robot whose tip stalls in the bore stands in for two-point contact (the
physics is tested against Whitney in test_bore_contact.py and test_wedging.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from insertkit.config import Config
from insertkit.control.motion.descent import PHASE_RECOVER, run_descent
from insertkit.control.safety.jam import JamMonitor, make_jam_monitor
from insertkit.reasons import DESCENT_ENDS, Reason
from insertkit.robot import Robot, RobotState

K_ROT = 5.0
CFG = Config.model_validate({
    "geometry": {"shape": "round", "peg_diameter_m": 0.008, "hole_diameter_m": 0.00804, "hole_chamfer_m": 0.0005},
    "robot": {"rotational_stiffness_nm_per_rad": K_ROT},
    "sensor": {"noise_force_n": 0.0, "noise_torque_nm": 0.0},
    "safety": {"mismatch_tolerance_n": 0.0},
})


def _state(z: float, fz: float, moment: tuple[float, float, float] = (0.0, 0.0, 0.0), t: float = 0.0) -> RobotState:
    w = np.array([0.0, 0.0, fz, *moment])
    return RobotState(t, 0, np.array([0.0, 0.0, z]), np.array([1.0, 0, 0, 0]), w, np.array([0.0, 0.0, z]))


def test_reasons_are_descent_ends_not_faults() -> None:
    assert Reason("jammed") is Reason.JAMMED and Reason("wedged") is Reason.WEDGED
    assert {Reason.JAMMED, Reason.WEDGED} <= DESCENT_ENDS
    assert not Reason.JAMMED.is_fault


def test_disabled_means_no_monitor() -> None:
    assert make_jam_monitor(CFG.with_updates(jam={"enabled": False}), period_s=1 / 280, surface_z_m=0.0) is None


def test_no_stall_above_the_bore_or_while_the_tip_follows() -> None:
    mon = JamMonitor(CFG, period_s=1 / 280, surface_z_m=0.0)
    step = CFG.accommodation.approach_speed_m_s / 280
    for k in range(200):  # on the chamfer (above the bore's top edge): pushing back, not moving
        assert not mon.update(_state(-3e-4, 8.0), -3e-4 - k * step).recovering
    for k in range(200):  # in the bore, following the reference
        z = -2e-3 - k * step
        assert not mon.update(_state(z, 8.0), z - 1e-4).recovering


def test_a_stall_in_the_bore_starts_a_recovery_that_realigns_and_backs_off() -> None:
    mon = JamMonitor(CFG, period_s=1 / 280, surface_z_m=0.0)
    step = CFG.accommodation.approach_speed_m_s / 280
    z_tip, moment = -2e-3, (0.01, 0.0, 0.0)
    act = None
    for k in range(100):
        act = mon.update(_state(z_tip, 3.0 + 0.05 * k, moment), z_tip - k * step)
        if act.recovering:
            break
    assert act is not None and act.recovering and act.stop is None
    assert mon.recoveries == 1
    assert act.orientation is None  # no turn while the peg is in the bore
    # the back-off: the reference rises out of the bore; then, out of it, the turn over a ramp
    refs, turns = [], []
    for _ in range(300):
        a = mon.update(_state(z_tip, 0.5), 0.0)
        refs.append(a.z_ref)
        if a.orientation is not None:  # the realignment's ramp (its last tick switches to redescend)
            turns.append(a.orientation)
        if mon.state == "redescend":
            break
    assert max(r for r in refs if r is not None) == pytest.approx(-CFG.geometry.hole_chamfer_m + CFG.jam.backoff_m)
    assert len(turns) > 5
    # the turn: the wrist's deflection M / K_theta plus two-point contact's tilt (D - d) / depth,
    # about the moment's axis (depth: 1.5 mm below the 0.5 mm chamfer's bottom edge)
    turn = Rotation.from_quat(turns[-1], scalar_first=True).as_rotvec()
    expected = CFG.jam.realign_gain * (0.01 / K_ROT + 4e-5 / 1.5e-3)
    assert turn == pytest.approx([expected, 0.0, 0.0], abs=1e-9)
    first = Rotation.from_quat(turns[0], scalar_first=True).as_rotvec()
    assert 0.0 < first[0] < 0.5 * expected  # ramped, not stepped
    assert mon.recovery_ticks >= len(refs)


def test_the_force_floors_scale_with_the_measured_noise() -> None:
    """A tip lagging its reference with F_z = 3 N is a stall for a quiet sensor (floor 2 N), not for
    one whose F_z noise is 1 N (floor z * sigma, z = 4.75 at a 1e-6 false alarm)."""
    from scipy import stats

    step = CFG.accommodation.approach_speed_m_s / 280

    def stalls(mon: JamMonitor) -> bool:
        return any(mon.update(_state(-2e-3, 3.0), -2e-3 - k * step).recovering for k in range(100))

    assert stalls(JamMonitor(CFG, period_s=1 / 280, surface_z_m=0.0))
    noisy = JamMonitor(CFG, period_s=1 / 280, surface_z_m=0.0)
    noisy.set_noise(np.array([1.0, 1.0, 1.0, 0.01, 0.01, 0.01]))
    z = stats.norm.isf(CFG.safety.noise_false_alarm)
    assert noisy.min_force == pytest.approx(z) and noisy.wedge_pull == pytest.approx(z)
    assert not stalls(noisy)
    noisy.set_noise(np.full(6, 1e-3))  # quieter than the floors: the configured ones
    assert (noisy.min_force, noisy.wedge_pull) == (CFG.jam.min_force_n, CFG.jam.wedge_pull_n)


def _turn_after_a_stall(mon: JamMonitor, free_moment: tuple[float, float], stall_moment: tuple[float, float]) -> np.ndarray:
    """Run ``mon`` through 60 free-space readings above the plate with ``free_moment`` and a stall in
    the bore with ``stall_moment`` (N*m, about the tip, base frame), sensor 60 mm above the tip; the
    realignment's turn (rotation vector, rad) once it is made out of the bore."""
    step = CFG.accommodation.approach_speed_m_s / 280
    lever = np.array([0.0, 0.0, 0.06])

    def st(z: float, fz: float, m: tuple[float, float]) -> RobotState:
        w = np.array([0.0, 0.0, fz, m[0], m[1], 0.0])
        return RobotState(0.0, 0, np.array([0.0, 0.0, z]), np.array([1.0, 0, 0, 0]), w, np.array([0.0, 0.0, z]),
                          sensor_offset=lever)

    for k in range(60):
        mon.update(st(2e-3 - k * step, 0.0, free_moment), 2e-3 - (k + 1) * step)
    for k in range(100):
        if mon.update(st(-2e-3, 3.0 + 0.05 * k, stall_moment), -2e-3 - k * step).recovering:
            break
    assert mon.recoveries == 1
    turn = None
    for _ in range(400):
        a = mon.update(st(-2e-3, 0.5, free_moment), 0.0)
        if a.orientation is not None:
            turn = a.orientation
        if mon.state == "redescend":
            break
    assert turn is not None
    return Rotation.from_quat(turn, scalar_first=True).as_rotvec()


def test_the_realignment_reads_the_moment_against_the_approach_in_free_space() -> None:
    """A bias common to every reading (the tare's force error times the sensor's lever) drops out:
    the turn follows the stall's moment less the free-space moment, not the reading itself."""
    sigma = np.array([0.05, 0.05, 0.05, 5e-4, 5e-4, 5e-4])  # the default sensor's noise
    bias, true = (0.004, -0.003), (-0.01, 0.0)
    mon = JamMonitor(CFG, period_s=1 / 280, surface_z_m=0.0)
    mon.set_noise(sigma)
    turn = _turn_after_a_stall(mon, bias, (bias[0] + true[0], bias[1] + true[1]))
    expected = CFG.jam.realign_gain * (0.01 / K_ROT + 4e-5 / 1.5e-3)
    assert turn == pytest.approx([-expected, 0.0, 0.0], abs=1e-9)


def test_a_moment_within_its_noise_turns_by_the_wrist_deflection_only() -> None:
    """With the default sensor's noise on a 60 mm lever (3 N*mm a reading, ~0.6 N*mm on the
    window's mean less the approach's), a 1 N*mm moment gives no direction: the turn is M / K_theta,
    without the two-point tilt (D - d) / depth in that direction; a quiet sensor takes both."""
    small = (0.001, 0.0)
    noisy = JamMonitor(CFG, period_s=1 / 280, surface_z_m=0.0)
    noisy.set_noise(np.array([0.05, 0.05, 0.05, 5e-4, 5e-4, 5e-4]))
    assert _turn_after_a_stall(noisy, (0.0, 0.0), small) == pytest.approx([0.001 / K_ROT, 0.0, 0.0], abs=1e-12)
    quiet = JamMonitor(CFG, period_s=1 / 280, surface_z_m=0.0)
    quiet.set_noise(np.full(6, 1e-6))
    expected = CFG.jam.realign_gain * (0.001 / K_ROT + 4e-5 / 1.5e-3)
    assert _turn_after_a_stall(quiet, (0.0, 0.0), small) == pytest.approx([expected, 0.0, 0.0], abs=1e-9)


def test_a_recovery_moves_the_horizontal_reference_to_where_the_bore_held_the_tip() -> None:
    """The stall's action shifts the descent's horizontal reference by tip - command (the contact's
    lateral push and the accommodation had moved the command off the bore); no other tick shifts it."""
    mon = JamMonitor(CFG, period_s=1 / 280, surface_z_m=0.0)
    step = CFG.accommodation.approach_speed_m_s / 280
    tip, cmd = np.array([3e-5, -1e-5, -2e-3]), np.array([-1e-5, 2.5e-5, -2.4e-3])
    shifts = []
    for k in range(100):
        st = RobotState(0.0, 0, tip.copy(), np.array([1.0, 0, 0, 0]), np.array([0.0, 0.0, 3.0 + 0.05 * k, 0, 0, 0]), cmd.copy())
        act = mon.update(st, -2e-3 - k * step)
        if act.xy_shift is not None:
            shifts.append(act.xy_shift)
        if act.recovering:
            break
    assert len(shifts) == 1
    np.testing.assert_allclose(shifts[0], (tip - cmd)[:2])
    for _ in range(50):  # the back-off: no further shift
        assert mon.update(_state(-2e-3, 0.5), 0.0).xy_shift is None


def test_the_force_limit_fraction_is_a_stall_at_once() -> None:
    mon = JamMonitor(CFG, period_s=1 / 280, surface_z_m=0.0)
    act = mon.update(_state(-2e-3, 0.6 * CFG.safety.force_limit_n), -2.1e-3)
    assert act.recovering


class _BoreFake(Robot):
    """A scripted peg in a bore: it follows the command with a first-order lag, but below
    ``z_stall`` it does not go deeper while the commanded orientation is not turned by at least
    ``free_turn_rad`` (a tilted peg in two-point contact); pressing on the stall it reads
    ``F_z = k (z - z_cmd)`` and the wrist's moment ``moment``. ``wedged``: while stalled it also does
    not rise, and the arm's pull reads as a negative F_z."""

    def __init__(self, *, z_stall: float, free_turn_rad: float, moment: tuple[float, float, float],
                 wedged: bool = False) -> None:
        self.p = np.array([0.0, 0.0, 0.004])
        self.cmd = self.p.copy()
        self.t, self.seq = 0.0, 0
        self.z_stall, self.free_turn, self.moment, self.wedged = z_stall, free_turn_rad, moment, wedged
        self.turn = 0.0
        self.k = 2000.0

    @property
    def control_period_s(self) -> float:
        return 1.0 / 280.0

    @property
    def stalled(self) -> bool:
        return self.turn < self.free_turn and self.p[2] <= self.z_stall + 1e-9

    def read(self) -> RobotState:
        fz, m = 0.0, (0.0, 0.0, 0.0)
        if self.stalled:
            fz = self.k * (self.p[2] - self.cmd[2])
            if not self.wedged:
                fz = max(fz, 0.0)
            m = self.moment
        return RobotState(self.t, self.seq, self.p.copy(), np.array([1.0, 0, 0, 0]),
                          np.array([0.0, 0.0, fz, *m]), self.cmd.copy())

    def command(self, position: ArrayLike, orientation: ArrayLike | None = None) -> None:
        self.cmd = np.asarray(position, dtype=float).copy()
        if orientation is not None:
            self.turn = float(np.linalg.norm(Rotation.from_quat(np.asarray(orientation), scalar_first=True).as_rotvec()))
        nxt = self.p + 0.3 * (self.cmd - self.p)
        if self.stalled and self.wedged:
            nxt[2] = self.p[2]  # held by the bore both ways
        elif self.turn < self.free_turn and self.p[2] >= self.z_stall:
            nxt[2] = max(nxt[2], self.z_stall)
        self.p = nxt
        self.t, self.seq = self.t + self.control_period_s, self.seq + 1

    def tare(self) -> None:
        pass

    def stop(self) -> None:
        self.cmd = self.p.copy()


def test_a_recovery_that_realigns_frees_the_peg_and_is_its_own_phase() -> None:
    robot = _BoreFake(z_stall=-2e-3, free_turn_rad=0.02, moment=(0.01, 0.0, 0.0))
    res = run_descent(robot, CFG, target_xy=(0.0, 0.0))
    assert res.inserted and res.reason is Reason.INSERTED
    assert res.recoveries == 1
    assert res.recovery_s == pytest.approx(float((res.trace.phase == PHASE_RECOVER).sum()) / 280.0, abs=1e-9)
    assert res.recovery_s > 0.05
    assert res.max_force_n < CFG.jam.force_fraction * CFG.safety.force_limit_n


def test_a_jam_that_does_not_free_ends_jammed_after_the_bounded_recoveries() -> None:
    robot = _BoreFake(z_stall=-2e-3, free_turn_rad=math.inf, moment=(0.01, 0.0, 0.0))
    res = run_descent(robot, CFG, target_xy=(0.0, 0.0))
    assert res.reason is Reason.JAMMED and not res.inserted and not res.faulted
    assert res.recoveries == CFG.jam.max_recoveries
    assert res.max_force_n < CFG.safety.force_limit_n
    assert robot.read().position[2] > 0.0  # retracted out of the bore


def test_a_peg_the_bore_holds_against_the_pull_ends_wedged() -> None:
    robot = _BoreFake(z_stall=-2e-3, free_turn_rad=math.inf, moment=(0.01, 0.0, 0.0), wedged=True)
    res = run_descent(robot, CFG, target_xy=(0.0, 0.0))
    assert res.reason is Reason.WEDGED
    assert res.max_force_n < CFG.safety.force_limit_n


def test_recovery_time_is_a_phase_of_its_own() -> None:
    from insertkit.control.insertion.result import PHASES, PhaseClock

    assert "jam_recovery" in PHASES
    robot = _BoreFake(z_stall=-2e-3, free_turn_rad=0.02, moment=(0.01, 0.0, 0.0))
    clock = PhaseClock(robot)
    res = run_descent(robot, CFG, target_xy=(0.0, 0.0))
    clock.descent(res, before="approach", after="final_descent")
    assert clock.phases_s["jam_recovery"] == pytest.approx(res.recovery_s)
    assert sum(clock.phases_s.values()) == pytest.approx(robot.read().time_s)
