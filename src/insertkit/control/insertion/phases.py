"""The phases of an insertion: small objects whose ``run(episode)`` returns None or a :class:`Stop`.

Each phase moves the arm through :mod:`insertkit.control.insertion.moves`, marks its robot time on
the episode's clock under its phase name (:mod:`insertkit.control.insertion.result`) when it ends,
and either lets the plan go on (None) or ends the insertion: a
:class:`~insertkit.control.insertion.episode.Stop` with the reason and how the arm leaves the plate,
which :func:`~insertkit.control.insertion.episode.conclude` carries out. The plans
(:mod:`insertkit.control.insertion.plans`) put them in order.

* :class:`Hover`: first attempt without a skill: the move above the estimate, at hover height;
* :class:`Touchdown`: an approach (the DMP rollout, or straight down) or a re-approach, to contact;
* :class:`Slide`: the in-contact slide to the next aim (:mod:`insertkit.control.insertion.slide`);
* :class:`Search`: spiral search, one descent under the spiral law from the estimate;
* :class:`Verdict`: LfD alone, or the end of spiral search: the attempt's reason ends it;
* :class:`Reading`: the model's prediction of the steady wrench, and the familiarity gate;
* :class:`Correct`: the strategy's step (and turn), or the finish, after a reading;
* :class:`Retract`: the vertical retract after a reading (or after the search);
* :class:`Turn`: the turn of the peg in free space that the correction asks for;
* :class:`FreeSpaceCheck`: the sensor's drift check in free space;
* :class:`DivergenceCheck`: the aim has left the loop's reach: give up;
* :class:`Finish`: the bounded local search that finishes a fit tighter than the loop's steps;
* :class:`LateralMove`: the move to the new aim at retract height.

Frames: xy in the robot base frame (m); d = peg - hole; the wrench in the sensor frame (N, N*m).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from insertkit.control.insertion import moves
from insertkit.control.insertion.episode import Episode, Exit, Stop
from insertkit.control.insertion.finishes.local_search import LocalFinish
from insertkit.control.insertion.interfaces import MisalignmentPredictor, Skill
from insertkit.control.insertion.prediction import Prediction
from insertkit.control.insertion.slide import slide_attempt
from insertkit.control.insertion.strategies.base import (
    CorrectionStrategy,
    Motion,
    consistent_with_camera,
    consistent_with_last_step,
    contradicts_last_step,
)
from insertkit.control.laws.spiral import SpiralController
from insertkit.orientation import IDENTITY
from insertkit.reasons import FAULT_REASONS, Reason

__all__ = [
    "Correct",
    "DivergenceCheck",
    "Finish",
    "FreeSpaceCheck",
    "Hover",
    "LateralMove",
    "Reading",
    "Retract",
    "Search",
    "Slide",
    "Touchdown",
    "Turn",
    "Verdict",
]


def _ended(ep: Episode) -> tuple[moves.DescentResult, Stop | None]:
    """The attempt's descent, and the stop it ends the insertion with: inserted, or a fault (the
    descent stopped and retracted); None where it rests on the plate or timed out."""
    res = ep.descent
    assert res is not None
    if res.inserted:
        return res, Stop(Reason.INSERTED)
    if res.faulted:
        return res, Stop(res.reason)
    return res, None


@dataclass
class Hover:
    """The move above the estimate at ``descent.hover_height_m``, supervised: an obstacle on the way
    stops the insertion (its time is the approach's). Begins the first attempt unless told not to."""

    starts_attempt: bool = True

    def run(self, ep: Episode) -> Stop | None:
        dc = ep.config.descent
        mv = moves.move(ep.robot, [ep.aim[0], ep.aim[1], dc.hover_height_m], ep.config, speed_m_s=dc.move_speed_m_s,
                        clear_zone=ep.zone)  # fmt: skip
        ep.note_force(mv.max_force_n)
        if not mv.completed:
            ep.clock.mark("approach")
            return Stop.after_fault(mv.reason)
        return None


@dataclass
class Touchdown:
    """A descent to contact at the aim: the approach (along ``skill``'s rollout to the goal when given,
    else straight down) or a re-approach (the plate height known from the earlier contacts). The
    sensor is tared in free space right before it. Its time: ``name`` until contact, then ``contact``
    (or ``final_descent`` when it inserted). A sensor whose zero moves with the pose is tared again
    at hover height on the way down the rollout (:func:`~insertkit.control.insertion.moves.approach`)."""

    name: str = "reapproach"
    skill: Skill | None = None
    goal: np.ndarray | None = None
    starts_attempt: bool = True

    def run(self, ep: Episode) -> Stop | None:
        robot, config = ep.robot, ep.config
        if self.skill is not None:
            assert self.goal is not None
            start = robot.read().position
            robot.tare()
            _, ref, _ = self.skill.rollout(start, self.goal, dt=robot.control_period_s)
            ref, mv = moves.approach(robot, config, ref, supervisor=ep.supervisor)  # tared near the contact
            if mv is not None:
                ep.note_force(mv.max_force_n)
                if not mv.completed:
                    ep.clock.mark(self.name)
                    return Stop.after_fault(mv.reason)
            ep.clock.mark(self.name)
            res = moves.descend(robot, config, reference=ref, supervisor=ep.supervisor, hole_xy_m=ep.first_aim)
        else:
            robot.tare()
            ep.clock.mark(self.name)
            res = moves.descend(robot, config, target_xy=ep.aim, supervisor=ep.supervisor, surface_z_m=ep.surface_z_m,
                                hole_xy_m=ep.first_aim)  # fmt: skip
        ep.clock.descent(res, before=self.name, after="final_descent" if res.inserted else "contact")
        ep.record(res)
        return None


@dataclass
class Slide:
    """The peg rests on the plate after a reading: it slides to the new aim in contact at the
    strategy's slide speed (:func:`~insertkit.control.insertion.slide.slide_attempt`, which keeps
    its own phases: ``slide``, then ``final_descent`` or a fresh reading at the aim)."""

    motion: Motion
    starts_attempt = True

    def run(self, ep: Episode) -> Stop | None:
        assert self.motion.slide_speed_m_s is not None
        res = slide_attempt(ep.robot, ep.config, aim_xy=ep.aim, speed_m_s=self.motion.slide_speed_m_s,
                            supervisor=ep.supervisor, clock=ep.clock, surface_z_m=ep.surface_z_m,
                            hole_xy_m=ep.first_aim, retract_height_m=self.motion.retract_height_m)  # fmt: skip
        ep.record(res)
        return None


@dataclass
class Search:
    """Spiral search: one descent from the estimate (along ``skill``'s rollout when given) that goes on
    under the :class:`~insertkit.control.laws.spiral.SpiralController` from the first contact until
    the peg is in, a fault, or ``spiral.budget_s`` after the approach. Its time: ``approach`` until
    contact, then ``search``. The method's largest force is the search's (the moves about it are not
    counted), and its attempt keeps no reading (the search never reads one)."""

    skill: Skill | None
    goal: np.ndarray
    starts_attempt = False

    def run(self, ep: Episode) -> Stop | None:
        robot, config = ep.robot, ep.config
        law = SpiralController(config)
        robot.tare()
        if self.skill is not None:
            _, ref, _ = self.skill.rollout(robot.read().position, self.goal, dt=robot.control_period_s)
            ref, mv = moves.approach(robot, config, ref, supervisor=ep.supervisor)  # tared near the contact
            if mv is not None and not mv.completed:
                ep.clock.mark("approach")
                return Stop.after_fault(mv.reason)
            ep.clock.mark("approach")
            res = moves.descend(robot, config, reference=ref, law=law, supervisor=ep.supervisor, stop_on_steady=False,
                                max_duration_s=ref.shape[0] * robot.control_period_s + config.spiral.budget_s,
                                hole_xy_m=ep.first_aim)  # fmt: skip
        else:
            ep.clock.mark("approach")
            res = moves.descend(robot, config, target_xy=ep.first_aim, law=law, supervisor=ep.supervisor,
                                stop_on_steady=False, max_duration_s=config.spiral.budget_s, hole_xy_m=ep.first_aim)  # fmt: skip
        ep.clock.descent(res, before="approach", after="search")
        ep.record(res, keep_reading=False)
        ep.result.max_force_n = float(res.max_force_n)
        return _ended(ep)[1]


class Verdict:
    """The insertion ends with its attempt: inserted, the descent's fault, or (``on_rest``, LfD alone)
    ``not_inserted`` for a peg that came to rest on the plate; else the descent's own reason."""

    starts_attempt = False

    def __init__(self, on_rest: Reason | None = None) -> None:
        self.on_rest = on_rest

    def run(self, ep: Episode) -> Stop | None:
        res, end = _ended(ep)
        if end is not None:
            return end
        if self.on_rest is not None and res.reason == Reason.STEADY:
            return Stop(self.on_rest)
        return Stop(res.reason)


class Reading:
    """The learned model's reading of the attempt's steady wrench, logged whole (:class:`Prediction`).

    Ends the insertion where the attempt inserted or faulted, where it timed out without settling
    (nothing to learn from), and where ``insertion.unfamiliar_limit`` readings in a row were unfamiliar:
    unlike the training readings (``insertion.familiarity_min``), at odds with the earlier readings and
    the steps taken since (:func:`~insertkit.control.insertion.strategies.base.consistent_with_last_step`),
    or putting the hole beyond the camera's configured error of the first aim
    (:func:`~insertkit.control.insertion.strategies.base.consistent_with_camera`),
    and at once where a reading contradicts the step grossly (``insertion.contradiction_factor``,
    :func:`~insertkit.control.insertion.strategies.base.contradicts_last_step`: the model reads another
    cell, and each further step on its word would walk the peg away from the hole); then the arm lifts
    off the plate and the turn such a reading would ask for is neither planned nor logged.
    """

    starts_attempt = False

    def __init__(self, model: MisalignmentPredictor) -> None:
        self.model = model
        self.unfamiliar_run = 0  # unfamiliar readings in a row

    def run(self, ep: Episode) -> Stop | None:
        res, end = _ended(ep)
        if end is not None:
            return end
        if res.steady_wrench is None:
            return Stop(res.reason)
        pred = Prediction.from_model(self.model, res.steady_wrench)
        ins, radius, region = ep.config.insertion, ep.config.exploration_radius_m, ep.config.exploration.region
        familiar = (
            pred.familiar(ep.config)
            and consistent_with_last_step(pred, ep.attempts, radius, region)
            and consistent_with_camera(pred, ep.attempts, ep.config.camera_error_m)
        )
        if pred.familiarity is not None:
            ep.log.familiar = familiar
        self.unfamiliar_run = 0 if familiar else self.unfamiliar_run + 1
        contradicted = contradicts_last_step(
            pred, ep.attempts, radius, region, factor=ins.contradiction_factor, floor_m=ins.step_m
        )
        if contradicted or self.unfamiliar_run >= ins.unfamiliar_limit:
            ep.log.prediction = pred.without_orientation()
            return Stop(Reason.UNFAMILIAR, "lift")
        ep.log.prediction = pred
        return None


class Correct:
    """After a reading: the strategy's correction (the lateral step, and a turn), or the finish.

    The finish (once per insertion) is asked where it would search now; at the last attempt without
    one the insertion ends (``max_attempts``): no step, retract or move after the last attempt.
    Otherwise the step is logged and the aim moves by it.
    """

    starts_attempt = False

    def __init__(self, strategy: CorrectionStrategy, finish: LocalFinish) -> None:
        self.strategy, self.finish = strategy, finish

    def run(self, ep: Episode) -> Stop | None:
        log = ep.log
        assert log.prediction is not None
        corr = self.strategy.correct(log.prediction, ep.attempts)
        last = ep.last_attempt
        plan = None if ep.result.local_search else self.finish.plan(ep.attempts, ep.aim + corr.step_m, last=last)
        if last and plan is None:
            return Stop(Reason.MAX_ATTEMPTS)
        log.step_m = [float(v) for v in corr.step_m]
        ep.aim = ep.aim + corr.step_m
        ep.correction, ep.finish_plan = corr, plan
        return None


@dataclass
class Retract:
    """The vertical retract to ``motion``'s height at its speed (None: the ``[descent]`` section's),
    supervised. A retract that stops on the force limit holds there (pulling on would load it
    again); one stopped by a sensor or link fault retracts from it. ``counts_force``: its |F| is the
    insertion's."""

    motion: Motion | None = None
    counts_force: bool = True
    starts_attempt = False

    def run(self, ep: Episode) -> Stop | None:
        m = self.motion
        if m is None:
            mv = moves.lift(ep.robot, ep.config)
        else:
            mv = moves.lift(ep.robot, ep.config, height_m=m.retract_height_m, speed_m_s=m.retract_speed_m_s,
                            settle_s=m.settle_s)  # fmt: skip
        ep.clock.mark("retract")
        if self.counts_force:
            ep.note_force(mv.max_force_n)
        if not mv.completed:
            exit_: Exit = "hold" if mv.reason == Reason.FORCE_LIMIT else "fault_retract"
            return Stop(Reason(mv.reason), exit_)
        return None


class Turn:
    """Turn the peg in free space to the correction's orientation (part of the retract's time)."""

    starts_attempt = False

    def run(self, ep: Episode) -> Stop | None:
        corr = ep.correction
        assert corr is not None and corr.orientation is not None
        ep.log.orientation_command = [float(v) for v in corr.orientation]
        start = corr.orientation_from if corr.orientation_from is not None else IDENTITY
        fault = moves.turn(ep.robot, start, corr.orientation, supervisor=ep.supervisor)
        ep.clock.mark("retract")
        return None if fault is None else Stop.after_fault(fault)


class FreeSpaceCheck:
    """The sensor's drift check in free space after the retract: a drifted sensor ends the insertion."""

    starts_attempt = False

    def run(self, ep: Episode) -> Stop | None:
        ep.log.drift = moves.drift_check(ep.robot, ep.supervisor)
        ep.clock.mark("free_space_check")
        return None if ep.log.drift is None else Stop(Reason.DRIFT)


@dataclass
class DivergenceCheck:
    """The new aim is farther from the first estimate than the loop's reach: give up (``diverged``),
    leaving the plate as ``exit`` says (a peg still resting on it lifts)."""

    exit: Exit = "hold"
    starts_attempt = False

    def run(self, ep: Episode) -> Stop | None:
        return Stop(Reason.DIVERGED, self.exit) if ep.diverged() else None


class Finish:
    """The bounded local search of the finish's plan, from free space (tared right before its contact).
    It ends the insertion inserted, on a fault or off the plate; a miss has retracted, and the loop
    steps on unless this was its last attempt (``max_attempts``). Its time: ``local_search``; its own
    ending in ``result.local_search``."""

    starts_attempt = False

    def __init__(self, finish: LocalFinish) -> None:
        self.finish = finish

    def run(self, ep: Episode) -> Stop | None:
        plan = ep.finish_plan
        assert plan is not None
        ep.robot.tare()
        res = self.finish.run(ep.robot, ep.config, centre_xy=plan.centre_xy, supervisor=ep.supervisor,
                              radius_m=plan.radius_m, clear_zone=ep.zone)  # fmt: skip
        ep.clock.mark("local_search")
        ep.result.local_search = res.reason
        ep.note_force(res.max_force_n)
        if res.success:
            ep.clock.inserted_s = ep.clock.now()
            return Stop(Reason.INSERTED)
        if res.reason in {r.value for r in FAULT_REASONS} or res.reason == Reason.OFF_PLATE:
            return Stop(Reason(res.reason))
        return Stop(Reason.MAX_ATTEMPTS) if ep.last_attempt else None


@dataclass
class LateralMove:
    """The move to the new aim at ``motion``'s retract height and speed, supervised (by the loop's own
    supervisor where ``motion.supervised``): one that meets something stops and retracts."""

    motion: Motion
    starts_attempt = False

    def run(self, ep: Episode) -> Stop | None:
        m = self.motion
        mv = moves.move(ep.robot, [ep.aim[0], ep.aim[1], m.retract_height_m], ep.config, speed_m_s=m.move_speed_m_s,
                        settle_s=m.settle_s, supervisor=ep.supervisor if m.supervised else None, clear_zone=ep.zone)  # fmt: skip
        ep.clock.mark("lateral_move")
        ep.note_force(mv.max_force_n)
        return None if mv.completed else Stop.after_fault(mv.reason)
