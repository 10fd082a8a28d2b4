"""The insertion's decisions, phase by phase, on a scripted robot and a scripted motion layer (no MuJoCo).

The phases move the arm only through :mod:`insertkit.control.insertion.moves`; here that door is
replaced by a script (each move, lift, turn and descent returns what the test says and advances the
robot's clock), so every decision of the plans (which phase follows, which reason ends the
insertion, which retract a fault gets) is checked in milliseconds.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest
from numpy.typing import ArrayLike, NDArray

from insertkit.config import Config
from insertkit.control.insertion import moves, phases
from insertkit.control.insertion.attempt import AttemptLog
from insertkit.control.insertion.finishes.local_search import FinishResult, LocalFinish, NoFinish, SearchPlan
from insertkit.control.insertion.loop import insert
from insertkit.control.insertion.methods import METHODS, insertion_method
from insertkit.control.insertion.prediction import Prediction
from insertkit.control.insertion.strategies import Correction, Motion, SignStep
from insertkit.control.motion.descent import PHASE_CONTACT, PHASE_FREE, PHASE_STEADY, DescentResult, Trace
from insertkit.control.motion.free_space import MoveResult
from insertkit.errors import ConfigError
from insertkit.orientation import IDENTITY, tilt_quaternion
from insertkit.reasons import Reason
from insertkit.robot import Robot, RobotState

CFG = Config()
GOAL = (0.004, -0.002, -0.01)
WRENCH = (0.1, -0.2, 5.0, 0.01, -0.02, 0.0)


class ScriptedRobot(Robot):
    """A robot that replays a script: the position follows the command, the wrench is the scripted
    one (the last one holds), and the clock advances a period per command or as the motion script says."""

    def __init__(self, wrenches: list[ArrayLike] | None = None, period_s: float = 0.002) -> None:
        self.period = period_s
        self.t = 0.0
        self.pos = np.array([GOAL[0], GOAL[1], 0.05])
        self.cmd = self.pos.copy()
        self.wrenches = [np.asarray(w, dtype=float) for w in (wrenches or [np.zeros(6)])]
        self.tares = self.stops = 0
        self.log: list[str] = []

    @property
    def control_period_s(self) -> float:
        return self.period

    def read(self) -> RobotState:
        w = self.wrenches[0]
        return RobotState(time_s=self.t, seq=int(self.t / self.period), position=self.pos.copy(),
                          orientation=np.array(IDENTITY), wrench=w.copy(), commanded_position=self.cmd.copy())  # fmt: skip

    def command(self, position: ArrayLike, orientation: ArrayLike | None = None) -> None:
        self.cmd = np.asarray(position, dtype=float).copy()
        self.pos = self.cmd.copy()
        self.t += self.period
        if len(self.wrenches) > 1:
            self.wrenches.pop(0)

    def tare(self) -> None:
        self.tares += 1
        self.log.append("tare")

    def stop(self) -> None:
        self.stops += 1

    def advance(self, seconds: float, to: ArrayLike | None = None) -> None:
        self.t += seconds
        if to is not None:
            self.pos = np.asarray(to, dtype=float).copy()
            self.cmd = self.pos.copy()


def descent(
    reason: Reason = Reason.STEADY, *, wrench: ArrayLike | None = WRENCH, contact_z: float | None = 0.0,
    force: float = 6.0, duration: float = 2.0,
) -> DescentResult:  # fmt: skip
    """A scripted descent: free until half its time, then in contact (below the plate when inserted)."""
    inserted = reason == Reason.INSERTED
    z_end = -0.01 if inserted else 0.0
    t = np.array([0.0, 0.5 * duration, duration])
    pos = np.array([[0.0, 0.0, 0.01], [0.0, 0.0, 0.0], [0.0, 0.0, z_end]])
    tr = Trace(t, pos, pos, np.zeros((3, 6)), np.array([PHASE_FREE, PHASE_CONTACT, PHASE_STEADY], dtype=np.int8))
    w = None if wrench is None or inserted else np.asarray(wrench, dtype=float)
    return DescentResult(inserted, reason, w, None, force, duration, pos[-1], tr, contact_z_m=contact_z)


def done(force: float = 1.0) -> MoveResult:
    return MoveResult(True, "done", "", force, np.zeros(3), 10)


def failed(reason: Reason, force: float = 40.0) -> MoveResult:
    return MoveResult(False, reason.value, "stopped", force, np.zeros(3), 10)


@dataclass
class Script:
    """The motion layer, scripted: what each call returns (in order; success once a list is empty)."""

    robot: ScriptedRobot
    descents: list[DescentResult] = field(default_factory=list)
    moves: list[MoveResult] = field(default_factory=list)
    lifts: list[MoveResult] = field(default_factory=list)
    turns: list[Reason | None] = field(default_factory=list)
    drifts: list[Reason | None] = field(default_factory=list)
    calls: list[tuple[str, dict[str, Any]]] = field(default_factory=list)

    def names(self) -> list[str]:
        return [c[0] for c in self.calls]

    def kwargs(self, name: str) -> list[dict[str, Any]]:
        return [kw for n, kw in self.calls if n == name]

    def move(self, robot: Robot, target: ArrayLike, config: Config, **kw: Any) -> MoveResult:
        self.calls.append(("move", {"target": np.asarray(target, dtype=float), **kw}))
        self.robot.advance(0.25, target)
        return self.moves.pop(0) if self.moves else done()

    def lift(self, robot: Robot, config: Config, **kw: Any) -> MoveResult:
        self.calls.append(("lift", kw))
        self.robot.advance(0.2)
        return self.lifts.pop(0) if self.lifts else done()

    def fault_retract(self, robot: Robot, config: Config, reason: str) -> None:
        self.calls.append(("fault_retract", {"reason": reason}))
        self.robot.advance(0.3)

    def descend(self, robot: Robot, config: Config, **kw: Any) -> DescentResult:
        self.calls.append(("descend", kw))
        res = self.descents.pop(0) if self.descents else descent()
        self.robot.advance(res.duration_s)
        return res

    def drift_check(self, robot: Robot, supervisor: object) -> Reason | None:
        self.calls.append(("drift_check", {}))
        self.robot.advance(0.05)
        return self.drifts.pop(0) if self.drifts else None

    def turn(self, robot: Robot, start: ArrayLike, target: ArrayLike, *, supervisor: object) -> Reason | None:
        self.calls.append(("turn", {"start": np.asarray(start), "target": np.asarray(target)}))
        self.robot.advance(0.4)
        return self.turns.pop(0) if self.turns else None


@pytest.fixture
def script(monkeypatch: pytest.MonkeyPatch) -> Script:
    s = Script(ScriptedRobot())
    for name in ("move", "lift", "fault_retract", "descend", "drift_check", "turn"):
        monkeypatch.setattr(moves, name, getattr(s, name))
    return s


class Model:
    """A model that reads every wrench the same way: d (m), its std, P(d > 0); a familiarity, a tilt."""

    def __init__(self, d: ArrayLike = (0.003, -0.001), p: ArrayLike = (0.9, 0.2), familiarity: float | None = None,
                 tilt: ArrayLike | None = None) -> None:  # fmt: skip
        self.d, self.p = np.asarray(d, dtype=float), np.asarray(p, dtype=float)
        self.fam, self.tilt = familiarity, tilt
        if familiarity is not None:
            self.familiarity = lambda w: self.fam
            self.interval95 = lambda s: 1.96 * np.asarray(s)
        if tilt is not None:
            self.predict_tilt = lambda w: (np.asarray(self.tilt, dtype=float), np.full(2, 1e-3), np.full(2, 0.9))

    def predict(self, wrench: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        return self.d.copy(), np.full(2, 1e-4), self.p.copy()


class Steps(SignStep):
    """Sign steps with a fixed step, turn or motion where a test says."""

    def __init__(self, config: Config, *, step: ArrayLike | None = None, turn: ArrayLike | None = None,
                 motion: Motion | None = None) -> None:  # fmt: skip
        self.step, self.turn, self._motion = step, turn, motion
        super().__init__(config)

    def motion(self) -> Motion:
        return self._motion or super().motion()

    def correct(self, prediction: Prediction, history: list[AttemptLog]) -> Correction:  # type: ignore[override]
        if self.step is None and self.turn is None:
            return super().correct(prediction, history)
        step = np.zeros(2) if self.step is None else np.asarray(self.step, dtype=float)
        q = None if self.turn is None else np.asarray(self.turn, dtype=float)
        return Correction(step, q, None if q is None else np.array(IDENTITY))


class ScriptedFinish(LocalFinish):
    """A finish that plans on the reading it is told to and ends as scripted."""

    name = "scripted"

    def __init__(self, reason: str = "inserted", at: int = 1) -> None:
        self.reason, self.at, self.runs = reason, at, 0

    def plan(self, attempts: Any, next_aim_xy: ArrayLike, *, last: bool) -> SearchPlan | None:
        return SearchPlan((0.001, 0.002), 0.003) if len(attempts) >= self.at else None

    def run(self, robot: Robot, config: Config, *, centre_xy: ArrayLike, **kw: Any) -> FinishResult:
        self.runs += 1
        assert isinstance(robot, ScriptedRobot)
        robot.advance(3.0)
        return FinishResult(self.reason == "inserted", self.reason, 3.0, 4.5, list(np.asarray(centre_xy, dtype=float)))


def run_sl(script: Script, *, model: Any = None, strategy: SignStep | None = None, finish: LocalFinish | None = None,
           config: Config = CFG, skill: Any = None):  # fmt: skip
    return insert(script.robot, config, goal_estimate=GOAL, skill=skill, model=model or Model(), controller="lfd+sl",
                  strategy=strategy, finish=finish or NoFinish())  # fmt: skip


# ---------------------------------------------------------------- LfD alone and the first attempt


def test_lfd_rest_is_not_inserted_after_one_hover_and_descent(script: Script) -> None:
    res = insert(script.robot, CFG, goal_estimate=GOAL, controller="lfd")
    assert (res.success, res.reason, res.n_attempts) == (False, Reason.NOT_INSERTED, 1)
    assert script.names() == ["move", "descend"]
    np.testing.assert_allclose(script.calls[0][1]["target"], [GOAL[0], GOAL[1], CFG.descent.hover_height_m])
    assert script.kwargs("descend")[0]["surface_z_m"] is None
    assert res.attempts[0].steady_wrench == list(WRENCH) and res.attempts[0].prediction is None
    assert list(res.phases_s) == ["approach", "contact", "retract"]  # a descent accounts its retract (none here)
    assert res.robot_time_s == pytest.approx(sum(res.phases_s.values()))


def test_lfd_inserted_and_its_timeout_keeps_the_descents_reason(script: Script) -> None:
    script.descents = [descent(Reason.INSERTED)]
    res = insert(script.robot, CFG, goal_estimate=GOAL, controller="lfd")
    assert res.success and res.reason == Reason.INSERTED and res.contact_to_inserted_s == pytest.approx(1.0)
    s2 = Script(ScriptedRobot())
    s2.descents = [descent(Reason.TIMEOUT, wrench=None)]
    for name in ("move", "descend"):
        setattr(moves, name, getattr(s2, name))  # the fixture restores the module afterwards
    assert insert(s2.robot, CFG, goal_estimate=GOAL, controller="lfd").reason == Reason.TIMEOUT


class Skill:
    goal_ = np.array([0.0, 0.0, -0.01])

    def rollout(self, start: ArrayLike, goal: ArrayLike, *, dt: float | None = None) -> tuple[NDArray, NDArray, NDArray]:
        ref = np.linspace(np.asarray(start, dtype=float), np.asarray(goal, dtype=float), 5)
        return np.arange(5) * (dt or 0.002), ref, np.zeros_like(ref)


def test_the_first_attempt_with_a_skill_follows_its_rollout_without_hovering(script: Script) -> None:
    script.descents = [descent(Reason.INSERTED)]
    res = insert(script.robot, CFG, goal_estimate=GOAL, controller="lfd", skill=Skill())
    assert res.success and script.names() == ["descend"] and script.robot.tares == 1
    ref = script.kwargs("descend")[0]["reference"]
    np.testing.assert_allclose(ref[-1], GOAL)
    assert "target_xy" not in script.kwargs("descend")[0]


def test_an_obstacle_on_the_way_to_hover_stops_and_retracts_from_it(script: Script) -> None:
    script.moves = [failed(Reason.FORCE_LIMIT, force=33.0)]
    res = insert(script.robot, CFG, goal_estimate=GOAL, controller="lfd")
    assert (res.reason, res.n_attempts, res.max_force_n) == (Reason.FORCE_LIMIT, 0, 33.0)
    assert script.names() == ["move", "fault_retract"]
    assert list(res.phases_s) == ["approach", "retract"]


def test_a_descent_that_faulted_is_not_retracted_again(script: Script) -> None:
    script.descents = [descent(Reason.SENSOR_FAULT, wrench=None)]
    res = run_sl(script)
    assert res.reason == Reason.SENSOR_FAULT and script.names() == ["move", "descend"]


# ---------------------------------------------------------------- the reading and its gates


def test_a_reading_is_logged_whole_and_the_sign_step_moves_against_it(script: Script) -> None:
    script.descents = [descent(contact_z=0.0004), descent(Reason.INSERTED)]
    res = run_sl(script)
    assert res.success and res.n_attempts == 2
    first = res.attempts[0]
    assert first.prediction is not None and first.prediction.sign_prob.tolist() == [0.9, 0.2]
    step = -np.array([1.0, -1.0]) * CFG.insertion.step_m  # against the predicted signs
    assert first.step_m == pytest.approx(step.tolist())
    second = script.kwargs("descend")[1]
    np.testing.assert_allclose(second["target_xy"], np.asarray(GOAL[:2]) + step)
    assert second["surface_z_m"] == 0.0004  # the plate height the first contact measured
    assert script.names() == ["move", "descend", "lift", "drift_check", "move", "descend"]
    assert list(res.phases_s) == ["approach", "contact", "retract", "free_space_check", "lateral_move",
                                  "reapproach", "final_descent"]  # fmt: skip
    d = first.as_dict()
    assert list(d)[:12] == ["attempt", "aim_xy_m", "reason", "inserted", "max_force_n", "duration_s", "steady_wrench",
                            "predicted_d_m", "predicted_std_m", "sign_prob", "step_m", "drift"]  # fmt: skip
    assert d["predicted_d_m"] == [0.003, -0.001] and d["familiarity"] is None and "predicted_yaw_rad" not in d


def test_a_timeout_without_settling_ends_the_loop(script: Script) -> None:
    script.descents = [descent(Reason.TIMEOUT, wrench=None)]
    res = run_sl(script)
    assert res.reason == Reason.TIMEOUT and script.names() == ["move", "descend"]


def test_unfamiliar_readings_in_a_row_stop_and_lift_without_their_turn(script: Script) -> None:
    model = Model(familiarity=0.001, tilt=(0.05, 0.0))
    res = run_sl(script, model=model)
    limit = CFG.insertion.unfamiliar_limit
    assert res.reason == Reason.UNFAMILIAR and res.n_attempts == limit
    assert script.names()[-2:] == ["descend", "lift"]
    assert all(a.familiar is False for a in res.attempts)
    assert res.attempts[-1].as_dict()["predicted_tilt_rad"] is None  # the refused reading plans no turn
    assert res.attempts[0].as_dict()["predicted_tilt_rad"] == [0.05, 0.0]


def test_a_familiar_reading_resets_the_unfamiliar_run(script: Script) -> None:
    model = Model(familiarity=0.001)
    strategy = Steps(CFG, step=(0.0, 0.0))  # the same reading at the same aim: consistent with the step

    def familiar_on_second(w: ArrayLike) -> float:
        return 0.5 if len(script.kwargs("descend")) == 2 else 0.001

    model.familiarity = familiar_on_second
    script.descents = [descent()] * 4 + [descent(Reason.INSERTED)]
    res = run_sl(script, model=model, strategy=strategy)
    assert res.success and res.n_attempts == 5  # unfamiliar, familiar, then two unfamiliar: under the limit of 3
    assert [a.familiar for a in res.attempts[:4]] == [False, True, False, False]


def test_a_reading_that_contradicts_the_step_grossly_stops_at_once(script: Script) -> None:
    """A familiar model that reads the same d after a step that should have cancelled it is reading
    another cell: 3 mm off on x, beyond 3x the combined intervals and the 2 mm unit step."""
    model = Model(d=(0.003, -0.001), familiarity=0.5)
    res = run_sl(script, model=model, strategy=Steps(CFG, step=(-0.003, 0.001)))
    assert res.reason == Reason.UNFAMILIAR and res.n_attempts == 2
    assert script.names()[-2:] == ["descend", "lift"]
    assert [a.familiar for a in res.attempts] == [True, False]
    # off: a mild inconsistency only counts towards the run of unfamiliar readings
    script.calls.clear()
    res = run_sl(script, model=model, strategy=Steps(CFG, step=(-0.003, 0.001)),
                 config=CFG.with_updates(insertion={"contradiction_factor": 0.0}))  # fmt: skip
    assert res.reason == Reason.UNFAMILIAR and res.n_attempts == 1 + CFG.insertion.unfamiliar_limit


def test_a_disagreement_under_the_unit_step_is_no_contradiction(script: Script) -> None:
    model = Model(d=(0.003, -0.001), familiarity=0.5)
    script.descents = [descent()] * 2 + [descent(Reason.INSERTED)]
    res = run_sl(script, model=model, strategy=Steps(CFG, step=(-0.0015, 0.0)))  # expected (1.5, -1) mm, read (3, -1)
    assert res.success and res.n_attempts == 3
    assert [a.familiar for a in res.attempts[:2]] == [True, False]  # inconsistent, still acted on


# ---------------------------------------------------------------- faults between attempts


def test_a_retract_stopped_on_the_force_limit_holds_there(script: Script) -> None:
    script.lifts = [failed(Reason.FORCE_LIMIT)]
    res = run_sl(script)
    assert res.reason == Reason.FORCE_LIMIT and script.names()[-1] == "lift" and res.max_force_n == 40.0


def test_a_retract_stopped_by_a_sensor_fault_retracts_from_it(script: Script) -> None:
    script.lifts = [failed(Reason.STALE, force=2.0)]
    res = run_sl(script)
    assert res.reason == Reason.STALE and script.names()[-2:] == ["lift", "fault_retract"]
    assert script.kwargs("fault_retract")[0]["reason"] == "stale"


def test_a_lateral_move_that_meets_something_stops_and_retracts(script: Script) -> None:
    script.moves = [done(), failed(Reason.FORCE_LIMIT)]
    res = run_sl(script)
    assert res.reason == Reason.FORCE_LIMIT and script.names()[-2:] == ["move", "fault_retract"]
    assert res.phases_s["lateral_move"] == pytest.approx(0.25)


def test_a_drifted_sensor_stops_after_the_retract(script: Script) -> None:
    script.drifts = [Reason.DRIFT]
    res = run_sl(script)
    assert res.reason == Reason.DRIFT and res.attempts[0].drift == Reason.DRIFT
    assert script.names()[-1] == "drift_check"


def test_a_turn_runs_in_free_space_and_one_that_faults_retracts(script: Script) -> None:
    q = tilt_quaternion(0.01, 0.0, 0.0)
    script.descents = [descent(), descent(Reason.INSERTED)]
    res = run_sl(script, strategy=Steps(CFG, turn=q))
    assert res.success and script.names()[2:5] == ["lift", "turn", "drift_check"]
    assert res.attempts[0].orientation_command == pytest.approx(list(q))
    s2 = Script(ScriptedRobot(), turns=[Reason.FORCE_LIMIT])
    for name in ("move", "lift", "fault_retract", "descend", "drift_check", "turn"):
        setattr(moves, name, getattr(s2, name))
    res = run_sl(s2, strategy=Steps(CFG, turn=q))
    assert res.reason == Reason.FORCE_LIMIT and s2.names()[-2:] == ["turn", "fault_retract"]


# ---------------------------------------------------------------- the reach and the last attempt


def test_an_aim_beyond_the_reach_gives_up_without_moving_there(script: Script) -> None:
    far = (CFG.divergence_bound_m + 1e-3, 0.0)
    res = run_sl(script, strategy=Steps(CFG, step=far))
    assert res.reason == Reason.DIVERGED and res.n_attempts == 1
    assert script.names() == ["move", "descend", "lift", "drift_check"]  # retracted, checked, not moved


def test_after_the_last_attempt_nothing_moves(script: Script) -> None:
    cfg = CFG.with_updates(insertion={"max_attempts": 2})
    res = run_sl(script, config=cfg)
    assert res.reason == Reason.MAX_ATTEMPTS and res.n_attempts == 2
    assert script.names()[-1] == "descend" and res.attempts[-1].step_m is None


# ---------------------------------------------------------------- the finish


def test_a_planned_finish_runs_from_free_space_instead_of_the_next_step(script: Script) -> None:
    fin = ScriptedFinish("inserted")
    res = run_sl(script, finish=fin)
    assert res.success and res.local_search == "inserted" and fin.runs == 1 and res.n_attempts == 1
    assert script.names() == ["move", "descend", "lift", "drift_check"]
    assert "local_search" in res.phases_s and "lateral_move" not in res.phases_s
    assert res.contact_to_inserted_s is not None and res.max_force_n == 6.0


def test_a_finish_that_misses_steps_on_and_is_not_planned_again(script: Script) -> None:
    fin = ScriptedFinish("radius")
    script.descents = [descent(), descent(), descent(Reason.INSERTED)]
    res = run_sl(script, finish=fin)
    assert res.success and fin.runs == 1 and res.n_attempts == 3 and res.local_search == "radius"
    assert script.names()[2:6] == ["lift", "drift_check", "move", "descend"]


def test_a_finish_that_faults_ends_with_its_reason(script: Script) -> None:
    res = run_sl(script, finish=ScriptedFinish(Reason.FORCE_LIMIT.value))
    assert res.reason == Reason.FORCE_LIMIT and not res.success


def test_a_finish_at_the_last_attempt_that_misses_ends_the_loop(script: Script) -> None:
    cfg = CFG.with_updates(insertion={"max_attempts": 2})
    res = run_sl(script, config=cfg, finish=ScriptedFinish("budget", at=2))
    assert res.reason == Reason.MAX_ATTEMPTS and res.n_attempts == 2 and script.names()[-1] == "drift_check"


# ---------------------------------------------------------------- the slide


def sliding(speed: float = 0.004) -> Motion:
    return Motion(0.001, 0.05, 0.05, 0.0, supervised=True, slide_speed_m_s=speed)


def test_a_sliding_strategy_slides_to_the_next_aim_in_contact(script: Script, monkeypatch: pytest.MonkeyPatch) -> None:
    slides: list[dict[str, Any]] = []

    def slide(robot: ScriptedRobot, config: Config, **kw: Any) -> DescentResult:
        slides.append(kw)
        robot.advance(1.0)
        kw["clock"].mark("slide")
        return descent(Reason.INSERTED)

    monkeypatch.setattr(phases, "slide_attempt", slide)
    res = run_sl(script, strategy=Steps(CFG, step=(0.001, 0.0), motion=sliding()))
    assert res.success and res.n_attempts == 2
    assert script.names() == ["move", "descend"]  # no retract, check or move: the slide keeps its own phases
    np.testing.assert_allclose(slides[0]["aim_xy"], [GOAL[0] + 0.001, GOAL[1]])
    assert slides[0]["speed_m_s"] == 0.004 and slides[0]["surface_z_m"] == 0.0


def test_a_slide_beyond_the_reach_lifts_off_the_plate(script: Script) -> None:
    res = run_sl(script, strategy=Steps(CFG, step=(CFG.divergence_bound_m + 1e-3, 0.0), motion=sliding()))
    assert res.reason == Reason.DIVERGED and script.names() == ["move", "descend", "lift"]


def test_a_turn_hops_even_for_a_sliding_strategy(script: Script) -> None:
    script.descents = [descent(), descent(Reason.INSERTED)]
    res = run_sl(script, strategy=Steps(CFG, turn=tilt_quaternion(0.01, 0.0, 0.0), motion=sliding()))
    assert res.success and "turn" in script.names() and "slide" not in res.phases_s


# ---------------------------------------------------------------- spiral search and the methods


def test_spiral_search_lifts_where_the_budget_ran_out_and_reports_the_searchs_force(script: Script) -> None:
    script.moves = [done(force=9.0)]
    script.descents = [descent(Reason.TIMEOUT, wrench=None, force=7.5)]
    res = insertion_method("spiral").run(script.robot, CFG, np.asarray(GOAL), None, None)
    assert res.reason == Reason.TIMEOUT and script.names() == ["move", "descend", "lift"]
    assert res.max_force_n == 7.5 and res.attempts[0].steady_wrench is None
    assert list(res.phases_s) == ["approach", "search", "retract"]
    assert script.kwargs("descend")[0]["stop_on_steady"] is False


def test_spiral_search_ends_inserted_or_on_a_lift_that_faulted(script: Script) -> None:
    script.descents = [descent(Reason.INSERTED)]
    assert insertion_method("spiral").run(script.robot, CFG, np.asarray(GOAL), Skill(), None).success
    assert script.names() == ["descend"]
    s2 = Script(ScriptedRobot(), descents=[descent(Reason.TIMEOUT)], lifts=[failed(Reason.FORCE_LIMIT)])
    for name in ("move", "lift", "fault_retract", "descend"):
        setattr(moves, name, getattr(s2, name))
    res = insertion_method("spiral").run(s2.robot, CFG, np.asarray(GOAL), None, None)
    assert res.reason == Reason.FORCE_LIMIT and "fault_retract" not in s2.names()


def test_the_methods_registry_derives_the_command_lines_choices_and_help() -> None:
    assert METHODS.choices() == ("lfd", "lfd+sl", "spiral")
    assert METHODS.help() == "lfd (DMP alone), lfd+sl (with the learned correction) or spiral (spiral search)"
    assert METHODS["lfd+sl"].needs_model and not METHODS["spiral"].needs_model
    with pytest.raises(ConfigError, match="allowed: lfd, lfd\\+sl, spiral"):
        insertion_method("nope")
    with pytest.raises(ConfigError, match="needs a model"):
        insert(ScriptedRobot(), CFG, goal_estimate=GOAL, controller="lfd+sl")
