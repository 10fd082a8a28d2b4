"""A short, bounded local search that finishes an insertion the learned estimate cannot.

Why: the corrective loop's sign steps end at ``insertion.min_step_m`` (0.5 mm by default); a
part whose clearance is below half of that (a 0.25 mm fit and tighter) is a target the loop's
aims jump over, so it cycles between two aims and succeeds only by luck (measured:
16 of 40 with a 20.5 mm hole). The finish presses the peg on the plate at the loop's last aim
with a modest force and slides it along an Archimedean spiral

    r(theta) = p theta / (2 pi),     |d(xy)/dt| = v

whose pitch ``p`` is at most twice the capture width (radial clearance plus chamfer), so
every point within ``radius_m`` of the aim comes within the capture width of the path: the
peg drops in wherever the hole is in that disc. Success: the tip below the surface by
``descent.insert_depth_m``. Bounded: ``radius_m``, ``budget_s``, and the safety supervisor
(the hard force limit) every tick. Its time is robot time like any attempt's.

In the loop: a :class:`LocalFinish` chosen by ``insertion.finish``
(:func:`make_finish`; ``auto`` picks :class:`PosteriorSpiralFinish` where the world draws an
unknown tilt, else :class:`SpiralFinish` where :meth:`SpiralFinish.needed`,
:class:`NoFinish` elsewhere) is asked after every failed attempt where it would search
(:meth:`LocalFinish.plan`). The spiral's centre comes from the model's own sign predictions:
on each axis the hole lies between the nearest aim the model put on its + side and the nearest
on its - side (d = peg - hole, P(d > 0) > 1/2: the hole is below that aim), give or take the
signs' own blind band near the hole (``margin_m``). Once that bracket is narrow enough for
the spiral's largest radius (or at the loop's last attempt), the loop hands over to the
finish at the bracket's centre, out to the bracket's corner, instead of stepping again, once per insertion; where
the search misses (the model's signs were wrong) it retracts and the loop steps on. Its time
is the phase ``local_search`` of the robot-time accounting (:class:`~insertkit.control.insertion.phases.Finish`).

It sees only the :class:`~insertkit.robot.Robot` interface (no simulator). The pressing force
comes from the robot's own stiffness controller: the command sits ``force_n / K_z`` below the
height where contact was first felt (``robot.stiffness_n_per_mm``).
"""

from __future__ import annotations

import dataclasses
import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from insertkit.config import Config
from insertkit.control.insertion import moves
from insertkit.control.insertion.attempt import AttemptLog
from insertkit.control.insertion.moves import ClearZone
from insertkit.control.laws.press_track import SpiralSearchLaw
from insertkit.control.safety.speed_policy import SpeedPolicy
from insertkit.control.safety.supervisor import SafetySupervisor
from insertkit.orientation import angles_of, entry_yaw, tilt_quaternion
from insertkit.registry import Registry
from insertkit.robot import Robot

__all__ = [
    "FINISHES",
    "FinishResult",
    "LocalFinish",
    "NoFinish",
    "PosteriorSpiralFinish",
    "SearchPlan",
    "SpiralFinish",
    "YawSweepFinish",
    "make_finish",
    "sign_bracket",
]

#: the tip this far below where contact began (the resting sink is 9-18 um at 4-9 N): the
#: peg is dropping into the hole (m)
DROP_M = 4e-5
#: bound on the tracking correction (m): against a wall it would otherwise wind up
TRACKING_LIMIT_M = 3e-4


@dataclass
class FinishResult:
    """Outcome of one local search (SI units, base frame)."""

    success: bool
    reason: str  # "inserted", "no_contact", "radius", "budget" or a safety fault reason
    duration_s: float
    max_force_n: float
    final_xy_m: list[float]


def sign_bracket(
    attempts: Sequence[AttemptLog], confidence: float = 0.5
) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """Where the model's sign predictions put the hole: ``(centre (2,), half_width (2,))`` (m).

    Per axis j, ``U`` = the smallest aim the model put on the hole's + side (P(d_j > 0) > 1/2,
    d = peg - hole: the hole is below it) and ``L`` = the largest on its - side; the hole is in
    [L, U]: centre (L + U) / 2, half width |U - L| / 2 (U < L only where the model's signs
    disagree near the hole, within its error: the hole is then near both). None until both
    sides have been seen on both axes. Attempts without a prediction are skipped.

    ``confidence``: only signs the model is that sure of count (P(d_j > 0) > c for the
    + side, < 1 - c for the - side); the default 1/2 counts every sign.
    """
    centre, half = np.zeros(2), np.zeros(2)
    for j in (0, 1):
        signed = [(a.aim_xy_m[j], float(a.prediction.sign_prob[j])) for a in attempts if a.prediction is not None]
        above = [x for x, p in signed if p > confidence]
        below = [x for x, p in signed if p < 1.0 - confidence]
        if not above or not below:
            return None
        u, lo = min(above), max(below)
        centre[j], half[j] = 0.5 * (u + lo), 0.5 * abs(u - lo)
    return centre, half


@dataclass(frozen=True)
class SearchPlan:
    """Where a local search runs: its centre (2,) and the radius it must cover (m), base frame."""

    centre_xy: tuple[float, float]
    radius_m: float


class LocalFinish(ABC):
    """The loop's last step: where to search, and the search itself."""

    #: the ``insertion.finish`` name
    name: str = ""
    #: one line for help text
    summary: str = ""

    @classmethod
    def from_config(cls, config: Config) -> LocalFinish:
        """The finish with its parameters for ``config`` (default: none to read)."""
        del config
        return cls()

    @abstractmethod
    def plan(self, attempts: Sequence[AttemptLog], next_aim_xy: ArrayLike, *, last: bool) -> SearchPlan | None:
        """After a failed attempt (its prediction logged): the search to finish with now, or
        None to let the loop step on to ``next_aim_xy``. ``last``: the loop has no attempt left."""

    @abstractmethod
    def run(
        self,
        robot: Robot,
        config: Config,
        *,
        centre_xy: ArrayLike,
        supervisor: SafetySupervisor | None = None,
        radius_m: float | None = None,
        clear_zone: ClearZone | None = None,
    ) -> FinishResult:
        """Search around ``centre_xy`` out to ``radius_m`` from free space above the plate (tared).
        ``clear_zone``: the disc about the hole estimate that holds nothing but the plate
        (:mod:`insertkit.control.safety.clear_zone`; None: the zone of ``safety.clear_radius_m`` about
        ``centre_xy``); beyond it a search slides no faster than ``safety.contact_safe_speed_m_s``."""


class NoFinish(LocalFinish):
    """No local search: the loop as in the paper."""

    name = "none"
    summary = "the loop as in the paper"

    def plan(self, attempts: Sequence[AttemptLog], next_aim_xy: ArrayLike, *, last: bool) -> SearchPlan | None:
        return None

    def run(
        self,
        robot: Robot,
        config: Config,
        *,
        centre_xy: ArrayLike,
        supervisor: SafetySupervisor | None = None,
        radius_m: float | None = None,
        clear_zone: ClearZone | None = None,
    ) -> FinishResult:
        raise RuntimeError("NoFinish never searches")  # plan() is always None


@dataclass(frozen=True)
class SpiralFinish(LocalFinish):
    """The spiral finish (see the module docstring).

    Args:
        pitch_m: distance between turns (m).
        radius_m: the largest radius a search may cover (m); a plan's own radius is at most this.
        margin_m: how far (m) the model's signs may be wrong about an aim near the hole: its
            blind band (a rectangular face within the hole's opening along an axis gives no
            moment about the other: clearance plus chamfers) and noise within about the same;
            the bracket is widened by it on each axis.
        speed_m_s: speed along the path (m/s).
        force_n: pressing force (N).
        budget_s: cap on the whole search (s), approach included.
        tracking_gain: lateral position feedback on the stiffness controller's command,
            ``x_c = x_d + g (x_d - x)``: friction (mu F / K_xy = 0.12 mm at 4 N) and the
            servo lag (2 v / omega = 0.1 mm at 5 mm/s) would otherwise shrink a spiral
            whose turns are a fraction of a millimetre (measured: it missed a hole 0.54 mm
            from its centre at 8 N, 10 mm/s, g = 0); g = 2 divides both by 3.
        drop_m: the tip this far (m) below where contact began means the peg is going in (it
            stops sliding and pushes down); :data:`DROP_M` for an untilted peg.
    """

    pitch_m: float
    radius_m: float
    speed_m_s: float = 0.005
    force_n: float = 4.0
    budget_s: float = 15.0
    tracking_gain: float = 2.0
    margin_m: float = 0.0
    #: the sign confidence the bracket counts (:func:`sign_bracket`; 1/2: every sign)
    sign_confidence: float = 0.5
    drop_m: float = DROP_M
    name = "spiral"
    summary = "a spiral about the sign bracket, for fits tighter than the loop's steps"

    @classmethod
    def from_config(cls, config: Config) -> SpiralFinish:
        """Pitch 1.6 x (clearance + hole chamfer) (under the 2x that leaves no gap), capped at
        2 mm; margin: clearance + both chamfers; largest radius 2.5 x ``insertion.min_step_m``
        (a bracket the sign steps narrowed to one minimum step per axis, widened by the
        margin: measured, a 0.75 mm cap with no margin missed 2 of 200 on the 16 x 8 mm part,
        where a sign 0.2 mm off the hole was wrong)."""
        g = config.geometry
        pitch = min(1.6 * (g.clearance_m + g.hole_chamfer_m), 0.002)
        margin = g.clearance_m + g.hole_chamfer_m + g.peg_chamfer_m
        return cls(pitch_m=pitch, radius_m=2.5 * config.insertion.min_step_m, margin_m=margin)

    @staticmethod
    def needed(config: Config) -> bool:
        """True where the loop's resolution cannot hit the hole. The loop's last aims cycle
        ``s = insertion.min_step_m`` apart on each axis, so the nearest one can be s/2 off per
        axis: a rectangular hole captures it only if clearance + hole chamfer >= s/2, a round
        one if it >= s/sqrt(2) (the diagonal). Below that the loop inserts by luck (16 of 40,
        measured).

        And every rectangular part: along an axis on which its face lies within the hole's
        opening (|d_j| up to clearance + chamfers, the capture on that axis) the wrench has no
        sign of d_j (the contact law's blind band, ``sim.contact_region.sign_blind_band_m``), and
        the loop, stepping both axes at once, can cycle between two diagonal aims that each
        have one axis in that band and the other just outside (measured: the 12 mm square with
        a 0.1 mm fit and a 0.5 mm chamfer, 193/200, all 7 failures such a cycle)."""
        g = config.geometry
        capture = g.clearance_m + g.hole_chamfer_m
        s = config.insertion.min_step_m
        if g.shape == "rectangular":
            return True
        return capture < s / math.sqrt(2.0)

    def plan(self, attempts: Sequence[AttemptLog], next_aim_xy: ArrayLike, *, last: bool) -> SearchPlan | None:
        """The bracket (:func:`sign_bracket`) widened by ``margin_m`` per axis: its centre, and
        a radius to its corner plus half a pitch (so the last turn passes within the capture
        width of every point of it), once that is within ``radius_m``; at the last attempt the
        bracket's, or with none ``next_aim_xy``, capped at ``radius_m``."""
        b = sign_bracket(attempts, self.sign_confidence)
        if b is not None:
            reach = float(np.hypot(*(b[1] + self.margin_m)))
            if last or reach <= self.radius_m:
                c = b[0]
                return SearchPlan((float(c[0]), float(c[1])), min(reach + 0.5 * self.pitch_m, self.radius_m))
        if last:
            c = np.asarray(next_aim_xy, dtype=float).reshape(2)
            return SearchPlan((float(c[0]), float(c[1])), self.radius_m)
        return None

    def path_duration_s(self, radius_m: float | None = None) -> float:
        """Time (s) to run the whole spiral out to ``radius_m`` (default ``self.radius_m``):
        its length ~ pi R^2 / p over the speed."""
        r = self.radius_m if radius_m is None else radius_m
        return math.pi * r**2 / (self.pitch_m * self.speed_m_s)

    def run(
        self,
        robot: Robot,
        config: Config,
        *,
        centre_xy: ArrayLike,
        supervisor: SafetySupervisor | None = None,
        radius_m: float | None = None,
        clear_zone: ClearZone | None = None,
    ) -> FinishResult:
        """Search around ``centre_xy`` (2,) (m) out to ``radius_m`` (default ``self.radius_m``):
        approach, press, spiral out; retract on failure.

        The robot should be in free space above the plate and tared (the loop's state after
        a retract).
        """
        sup = supervisor or SafetySupervisor.from_config(config)
        zone = moves.clear_zone(config, centre_xy) if clear_zone is None else clear_zone
        period = robot.control_period_s
        cx, cy = (float(v) for v in np.asarray(centre_xy, dtype=float).reshape(2))
        t0 = robot.read().time_s
        st = robot.read()
        # supervised by its own supervisor, so that after an obstacle the retract below runs
        mv = moves.move(robot, (cx, cy, max(st.position[2], config.descent.hover_height_m)), config,
                     speed_m_s=config.descent.move_speed_m_s, clear_zone=zone)  # fmt: skip
        law = SpiralSearchLaw(
            centre_xy=(cx, cy), pitch_m=self.pitch_m, speed_m_s=self.speed_m_s, force_n=self.force_n,
            drop_m=self.drop_m, tracking_gain=self.tracking_gain,
            radius_m=self.radius_m if radius_m is None else radius_m, config=config,
            policy=SpeedPolicy.with_zone(config, zone), period_s=period,
            z_cmd=robot.read().commanded_position[2], budget_ticks=float(int(self.budget_s / period) if mv.completed else 0),
        )  # fmt: skip
        reason, f_max = moves.track(robot, sup, law, exhausted="budget" if mv.completed else str(mv.reason),
                                        max_force_n=mv.max_force_n)  # fmt: skip
        st = robot.read()
        success = reason == "inserted"
        if not success and sup.allows_motion:
            back = moves.move(
                robot,
                (st.commanded_position[0], st.commanded_position[1], config.descent.retract_height_m),
                config,
                speed_m_s=config.descent.retract_speed_m_s,
                start=(st.commanded_position[0], st.commanded_position[1], st.position[2]),
            )  # supervised by its own supervisor: it starts at the pressing load
            if not back.completed:
                reason = str(back.reason)
        elif not success:
            robot.stop()
        return FinishResult(
            success=success,
            reason=reason,
            duration_s=robot.read().time_s - t0,
            max_force_n=f_max,
            final_xy_m=[float(st.position[0]), float(st.position[1])],
        )


@dataclass(frozen=True)
class YawSweepFinish(LocalFinish):
    """The spiral finish, then the same spiral at each yaw of a grid (a rectangular peg).

    Why: the steady wrench of a flat rectangular face is the uniform pressure's force and centroid,
    two numbers (the moments) for three unknowns (dx, dy and the yaw psi), so one reading cannot
    tell a yaw from a lateral offset (``sim.contact_region``; measured: a yaw GP on it is right about
    the sign about half the time). A face turned past the opening's allowance
    (:func:`insertkit.orientation.entry_yaw`: 1.44 deg for the 16 x 8 mm part's 0.2 mm fit) rests on
    its corners wherever it is, so the lateral spiral alone cannot find the hole. This finish runs
    the spiral at the loop's yaw; where it misses it turns the peg in free space
    (:func:`~insertkit.control.insertion.moves.turn`, supervised) to each commanded yaw of ``yaws_rad``
    in turn (nearest the loop's first) and spirals again, then turns back to the loop's yaw on a
    miss. Bounded: ``len(yaws_rad) + 1`` spirals, each bounded as :class:`SpiralFinish`.

    Args:
        spiral: the lateral search run at each yaw.
        yaws_rad: the grid of commanded yaws (rad, about the peg axis) tried after the first spiral.
        window_rad: the half-width of the yaw window one spiral catches (grid points within it of the
            loop's yaw are skipped).
    """

    spiral: SpiralFinish
    yaws_rad: tuple[float, ...]
    window_rad: float
    name = "yaw_sweep"
    summary = "the spiral, then the spiral at each yaw of a grid"

    @classmethod
    def from_config(cls, config: Config) -> YawSweepFinish:
        """The spiral of :meth:`SpiralFinish.from_config` with its pitch at most the clearance (so its
        path passes within c/2 of the hole's centre), the yaw window the fit allows at that offset
        (``entry_yaw`` with each hole half side less pitch/2), and a grid over
        ``[-insertion.yaw_search_deg, +yaw_search_deg]`` spaced 1.8 windows (10% overlap). Its bracket
        counts only the signs the model is 3:1 sure of (:func:`sign_bracket`): a yaw blurs the lateral
        signs too (measured: direction accuracy x 0.935 under 5 deg), and one unsure sign (P = 0.49,
        0.56) put the bracket beside the hole in both failures of 200."""
        g = config.geometry
        base = SpiralFinish.from_config(config)
        spiral = dataclasses.replace(base, pitch_m=min(base.pitch_m, g.clearance_m), sign_confidence=0.75)
        hh = g.hole_half_size_m
        off = 0.5 * spiral.pitch_m
        w = entry_yaw(g.peg_half_size_m, (hh[0] - off, hh[1] - off))
        y_max = math.radians(config.insertion.yaw_search_deg)
        if w <= 0.0 or y_max <= 0.0:
            return cls(spiral, (), w)
        n = max(1, math.ceil(2.0 * y_max / (1.8 * w)))
        yaws = tuple(float(v) for v in np.linspace(-y_max, y_max, n + 1))
        return cls(spiral, yaws, w)

    def plan(self, attempts: Sequence[AttemptLog], next_aim_xy: ArrayLike, *, last: bool) -> SearchPlan | None:
        return self.spiral.plan(attempts, next_aim_xy, last=last)

    def run(
        self,
        robot: Robot,
        config: Config,
        *,
        centre_xy: ArrayLike,
        supervisor: SafetySupervisor | None = None,
        radius_m: float | None = None,
        clear_zone: ClearZone | None = None,
    ) -> FinishResult:
        t0 = robot.read().time_s
        q0 = np.asarray(robot.read().orientation, dtype=float)
        yaw0 = float(angles_of(q0)[2])
        res = self.spiral.run(robot, config, centre_xy=centre_xy, supervisor=supervisor, radius_m=radius_m,
                              clear_zone=clear_zone)  # fmt: skip
        f_max = res.max_force_n
        q_now = q0
        for yaw in sorted(self.yaws_rad, key=lambda v: abs(v - yaw0)):
            if res.reason not in ("radius", "budget", "no_contact"):
                break  # inserted, or a fault: the finish ends here
            if abs(yaw - yaw0) < self.window_rad:
                continue  # the first spiral covered it
            q = tilt_quaternion(0.0, 0.0, yaw)
            fault = moves.turn(robot, q_now, q, supervisor=supervisor)  # in free space at retract height
            q_now = q
            if fault is not None:
                res = dataclasses.replace(res, reason=str(fault))
                break
            robot.tare()  # in free space, right before the next contact (as the loop does before a finish)
            res = self.spiral.run(robot, config, centre_xy=centre_xy, supervisor=supervisor, radius_m=radius_m,
                                  clear_zone=clear_zone)  # fmt: skip
            f_max = max(f_max, res.max_force_n)
        if not res.success and res.reason in ("radius", "budget", "no_contact") and q_now is not q0:
            fault = moves.turn(robot, q_now, q0, supervisor=supervisor)  # back to the loop's yaw
            if fault is not None:
                res = dataclasses.replace(res, reason=str(fault))
        return dataclasses.replace(res, duration_s=robot.read().time_s - t0, max_force_n=f_max)


@dataclass(frozen=True)
class PosteriorSpiralFinish(SpiralFinish):
    """The spiral finish planned from the model's posterior, for a peg that may be tilted.

    Why: a flat face tilted by more than about 0.05 deg against the hole axis rests on its low
    edge; the wrench then carries the tilt but the lateral offset only where the hole cuts that
    edge. The learned tilt is good (direction 0.97-0.99, RMSE 0.12 deg) and the loop turns it out
    (:meth:`~insertkit.control.insertion.strategies.CorrectionStrategy.correct`), but the lateral reading is
    not, before the turn or after it (measured, 400 exploration trials, tilt in [-3, 3] deg:
    lateral RMSE 4.4 mm against the camera's 5.8 mm, sign right 77-80%; at tilts within 0.3 deg
    the same), so sign steps and a sign bracket wander (101/200 inserted). A 1 mm clearance takes
    the residual tilt (20 mm x sin 0.15 deg = 0.05 mm), so after the first reading (the turn, if
    any, runs before the search) this finish searches at once, most likely places first:

        centre  c = sum_i w_i (aim_i - d_mean_i) / sum_i w_i,   w_i = 1 / d_std_i^2   (per axis)
        radius  r = min(|c - aim_1| + bound_m + pitch / 2, radius_m)

    over the attempts with a reading (the GP's posterior estimates of the hole, fused by their
    predictive variance). The radius covers every point within ``bound_m`` (the loop's
    ``insertion.max_divergence_m``: a hole farther from the first aim ``aim_1`` is one the loop
    gives up on) of the first aim, whatever the GP said: a radius from its std alone (3.72 std,
    P = 0.001 for a Gaussian) missed 1 of 200 error-added trials, where the GP's mean pointed
    3.9 std the wrong way. The spiral stops where the peg drops, so its time is
    pi |c - hole|^2 / (pitch v), not the radius's. A tilted face's low edge dips into the hole
    where the hole cuts under it, the face's centre by up to its diameter times sin(tilt):
    ``drop_m`` is that at twice ``insertion.tilt_tolerance_deg`` plus :data:`DROP_M`, so such a
    dip is not taken for the peg going in (measured: at 0.4 deg the 40 um threshold held a peg
    2.6 mm off the hole until the budget ran out). Chosen by ``insertion.finish = posterior``,
    and by ``auto`` wherever the world draws an unknown tilt (:meth:`needed`).
    """

    bound_m: float = 0.015
    name = "posterior"
    summary = "a spiral about the model's fused posterior, for a peg that may be tilted"

    @classmethod
    def from_config(cls, config: Config) -> PosteriorSpiralFinish:
        """The spiral's pitch and margin (:meth:`SpiralFinish.from_config`), 10 mm/s along the
        path (the industry spiral's speed, ``spiral.speed_m_s``'s default), ``bound_m`` =
        ``insertion.max_divergence_m``, the largest radius twice that, the budget the whole path
        out to it plus 5 s for the approach (a cap: the spiral stops at the hole), and the tilted
        face's ``drop_m`` (see the class docstring)."""
        base = SpiralFinish.from_config(config)
        g = config.geometry
        speed, bound = 0.01, config.insertion.max_divergence_m
        tilt = math.radians(2.0 * config.insertion.tilt_tolerance_deg)
        drop = DROP_M + 2.0 * max(g.peg_half_size_m) * math.sin(tilt)
        budget = math.pi * (2.0 * bound) ** 2 / (base.pitch_m * speed) + 5.0
        return cls(pitch_m=base.pitch_m, radius_m=2.0 * bound, speed_m_s=speed, budget_s=budget,
                   margin_m=base.margin_m, drop_m=drop, bound_m=bound)  # fmt: skip

    @staticmethod
    def needed(config: Config) -> bool:
        """True where the world has an unknown tilt of the peg against the hole axis: the
        protocols' ``camera.tilt_error_deg`` or a grasp tilt (``variability.grasp_tilt_deg``)."""
        return config.camera.tilt_error_deg > 0.0 or any(v != 0.0 for v in config.variability.grasp_tilt_deg)

    def plan(self, attempts: Sequence[AttemptLog], next_aim_xy: ArrayLike, *, last: bool) -> SearchPlan | None:
        """The search about the fused posterior estimate of the hole (class docstring) as soon
        as an attempt has a reading; None before (an attempt without a prediction)."""
        read = [(a.aim_xy_m, a.prediction) for a in attempts if a.prediction is not None]
        if not read:
            return None
        h = np.array([np.asarray(aim) - np.asarray(p.d_mean_m, dtype=float) for aim, p in read])
        w = np.array([1.0 / np.maximum(np.asarray(p.d_std_m, dtype=float), 1e-6) ** 2 for _, p in read])
        centre = (w * h).sum(axis=0) / w.sum(axis=0)
        shift = float(np.hypot(*(centre - np.asarray(attempts[0].aim_xy_m))))
        radius = min(shift + self.bound_m + 0.5 * self.pitch_m, self.radius_m)
        return SearchPlan((float(centre[0]), float(centre[1])), radius)


#: ``insertion.finish`` name -> class (``auto`` is resolved by :func:`make_finish`). Names are public.
FINISHES: Registry[type[LocalFinish]] = Registry("insertion.finish")
for _cls in (NoFinish, SpiralFinish, YawSweepFinish, PosteriorSpiralFinish):
    FINISHES.add(_cls.name, _cls, _cls.summary)


def make_finish(config: Config) -> LocalFinish:
    """The finish named by ``config.insertion.finish``; ``auto``: the yaw sweep where
    ``insertion.yaw_search_deg`` > 0 (a rectangular peg whose yaw the cell allows), else the posterior
    spiral where the world draws an unknown tilt (:meth:`PosteriorSpiralFinish.needed`),
    else the spiral where :meth:`SpiralFinish.needed`, none elsewhere (the paper's part keeps its loop)."""
    name = config.insertion.finish
    if name == "auto":
        if config.insertion.yaw_search_deg > 0.0:
            name = "yaw_sweep"
        elif PosteriorSpiralFinish.needed(config):
            name = "posterior"
        else:
            name = "spiral" if SpiralFinish.needed(config) else "none"
    return FINISHES[name].from_config(config)
