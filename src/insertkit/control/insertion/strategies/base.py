"""The seam of the corrective insertion loop: how the next aim follows from a prediction.

After an attempt that rested on the plate, the loop (:func:`insertkit.control.insertion.loop.
insert`) reads the quasi-steady wrench, asks the learned model for a :class:`Prediction`
of the misalignment ``d = peg - hole`` and asks its :class:`CorrectionStrategy` for the
lateral step; the next aim is ``aim + step``. A strategy is a small stateful object: one
instance per insertion, :meth:`~CorrectionStrategy.reset` before the first attempt, one
:meth:`~CorrectionStrategy.next_step` per failed attempt with a reading.

Frames and units: xy in the robot base frame, metres.

Orientation: when the model also reads the tilt (a
:class:`~insertkit.control.insertion.interfaces.TiltPredictor` with a tilt model), the prediction carries
it and :meth:`CorrectionStrategy.correct` adds an orientation to the step: the peg's orientation
is estimated as ``q(t_hat)`` (:mod:`insertkit.orientation`), and where the estimate exceeds
``insertion.tilt_tolerance_deg`` about x or y the next command is

    q_next = q(t_hat)^-1 * q_now,

which turns the peg onto the hole axis whatever rotation the grasp put between the command and
the peg (``actual = q_now * error``, so ``q_next * error = q(t_hat)^-1 * actual ~ 1``). On the first
turn of an insertion the lateral step is skipped (a tilted face reads the lateral offset badly:
its wrench is dominated by the edge that touches), so the next attempt reads d untilted. Without
a tilt model nothing changes: the step is :meth:`CorrectionStrategy.next_step`'s alone.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from insertkit.config import MAX_TILT_DEG, MAX_YAW_DEG, Config
from insertkit.control.insertion.attempt import AttemptLog
from insertkit.control.insertion.prediction import Prediction
from insertkit.orientation import IDENTITY, angles_of, quat_conj, quat_mul, tilt_quaternion

__all__ = [
    "Correction",
    "CorrectionStrategy",
    "Motion",
    "Prediction",
    "consistent_with_camera",
    "consistent_with_last_step",
    "contradicts_last_step",
    "in_training_region",
    "step_discrepancy",
]


@dataclass(frozen=True)
class Motion:
    """How the loop moves between two attempts (free space, base frame).

    Attributes:
        retract_height_m: tip height above the plate (z = 0) after the vertical retract (m).
        retract_speed_m_s: mean speed of the retract (m/s).
        move_speed_m_s: mean speed of the lateral move to the new aim (m/s).
        settle_s: hold after each move (s).
        supervised: the lateral move runs under the loop's own safety supervisor (its fault
            latches for the rest of the insertion). Either way every move of the loop is
            supervised (:mod:`insertkit.control.motion.free_space`): without this flag the move
            has a fresh supervisor of its own; a move that meets an unexpected contact stops on
            the force limit like a descent.
        slide_speed_m_s: None (default): the "hop" above (retract, free-space check, lateral move,
            re-approach). A speed (m/s): after a reading on the plate the peg slides to the new aim
            in contact instead, pressed by the accommodation controller, at this speed
            (:mod:`insertkit.control.insertion.slide`); no retract, no lift, no free-space move near the
            plate. The loop hops anyway where the correction also turns the peg (the turn is in
            free space) or where a local search finishes (it starts from free space).
    """

    retract_height_m: float
    retract_speed_m_s: float
    move_speed_m_s: float
    settle_s: float
    supervised: bool = False
    slide_speed_m_s: float | None = None


@dataclass(frozen=True)
class Correction:
    """What the loop does after a failed attempt.

    Attributes:
        step_m: (2,) the lateral step added to the aim (m, base frame).
        orientation: (4,) the orientation (w, x, y, z) to command for the next attempt; None keeps it.
        orientation_from: (4,) the orientation commanded until now (where a turn starts).
    """

    step_m: NDArray[np.float64]
    orientation: NDArray[np.float64] | None = None
    orientation_from: NDArray[np.float64] | None = None


def in_training_region(d: ArrayLike, radius_m: float, region: str = "disc") -> bool:
    """``d`` (2,) (m) lies where the exploration drew its misalignments: the square
    ``|d_x|, |d_y| <= R`` or the disc ``|d| <= R`` (``exploration.region``)."""
    v = np.abs(np.asarray(d, dtype=float))
    return bool(float(np.max(v)) <= radius_m if region == "square" else float(np.hypot(*v)) <= radius_m)


def step_discrepancy(
    prediction: Prediction, history: Sequence[AttemptLog], radius_m: float, region: str = "disc", *, every: bool = False
) -> NDArray[np.float64] | None:
    """How far this reading is from what the previous reading (``every``: each earlier reading of the
    insertion) and the steps taken since predict.

    The peg moved by the aims' difference ``a_k - a_j`` in free space, so a model that reads this
    cell right predicts ``d_k = d_j + a_k - a_j`` to within the two calibrated 95% half-widths
    combined, ``tol = sqrt(i_j^2 + i_k^2)`` per axis: the readings agree on where the hole is. Each
    earlier reading ``j`` judged is a pair; the one that disagrees most (the largest ``gap / tol`` on an
    axis) is returned: (2,) ``|d_k - d_j - (a_k - a_j)|`` (m) and ``tol`` stacked as (2, 2) rows
    ``[gap, tol]``, or None where no pair can be judged: no earlier reading with an interval, or the
    earlier reading or the position it predicts now outside the region the exploration drew
    (:func:`in_training_region`, ``R = radius_m``: beyond it the regression is not a function of the
    wrench, so there is nothing to expect). This reading may lie outside it: a model that read the
    cell right put the peg inside, and a reading that says it is farther is itself the disagreement.
    A model that reads another cell can agree with each last step within its widening intervals while
    its hole runs away a step at a time; the first reading, the most precise, shows it (``every``).
    Every pair is another chance for a right model's interval to miss, so the familiarity call judges
    the last step only and the gross contradiction every pair. ``history[-1]`` is this reading's attempt.
    """
    if len(history) < 2 or prediction.interval95_m is None:
        return None
    now = np.asarray(prediction.d_mean_m, dtype=float)
    i_now = np.asarray(prediction.interval95_m, dtype=float)
    aim_now = np.asarray(history[-1].aim_xy_m, dtype=float)
    worst: NDArray[np.float64] | None = None
    worst_ratio = -1.0
    for prev in history[:-1] if every else history[-2:-1]:
        before = prev.prediction
        if before is None or before.familiarity is None or before.interval95_m is None:
            continue
        expected = np.asarray(before.d_mean_m, dtype=float) + aim_now - np.asarray(prev.aim_xy_m, dtype=float)
        if not (in_training_region(before.d_mean_m, radius_m, region) and in_training_region(expected, radius_m, region)):
            continue
        tol = np.hypot(np.asarray(before.interval95_m, dtype=float), i_now)
        gap = np.abs(now - expected)
        ratio = float(np.max(gap / np.maximum(tol, 1e-12)))
        if ratio > worst_ratio:
            worst, worst_ratio = np.vstack([gap, tol]), ratio
    return worst


def consistent_with_camera(prediction: Prediction, history: Sequence[AttemptLog], error_radius_m: float) -> bool:
    """Does the hole this reading implies, ``h = a_k - d_k``, lie within the camera's configured error
    of the first aim (the camera's estimate), ``|h - a_1| <= R`` on each axis give or take the
    reading's 95% half-width? A reading that puts the hole beyond it disagrees with the camera, which
    the cell was configured to trust that far; True without an interval."""
    if not history or prediction.interval95_m is None:
        return True
    h = np.asarray(history[-1].aim_xy_m, dtype=float) - np.asarray(prediction.d_mean_m, dtype=float)
    off = np.abs(h - np.asarray(history[0].aim_xy_m, dtype=float)) - np.asarray(prediction.interval95_m, dtype=float)
    return bool(np.all(off <= error_radius_m))


def consistent_with_last_step(
    prediction: Prediction, history: Sequence[AttemptLog], radius_m: float, region: str = "disc"
) -> bool:
    """Does this reading agree with the previous one and the step taken since
    (:func:`step_discrepancy` within the combined 95% half-widths on both axes)? A reading that does
    not is one the model misreads (another mounting, another reading) even where it looks familiar;
    True where it cannot be judged."""
    gap = step_discrepancy(prediction, history, radius_m, region)
    return gap is None or bool(np.all(gap[0] <= gap[1]))


def contradicts_last_step(
    prediction: Prediction,
    history: Sequence[AttemptLog],
    radius_m: float,
    region: str = "disc",
    *,
    factor: float,
    floor_m: float,
) -> bool:
    """The reading and an earlier one with the steps since disagree grossly (:func:`step_discrepancy`
    over every earlier reading): on some axis by more than ``factor`` times the combined 95% half-width
    and more than ``floor_m`` (m). A model that reads this cell right lands
    there with a chance far below the 95% interval's 5% (at ``factor = 3``, about 6 sigma of a
    calibrated Gaussian interval), so the model reads another cell than the one it was trained in
    (a sensor turned or moved on its mount) and acting on it would walk the peg away from the hole.
    ``factor = 0``: never."""
    if factor <= 0.0:
        return False
    gap = step_discrepancy(prediction, history, radius_m, region, every=True)
    return gap is not None and bool(np.any((gap[0] > factor * gap[1]) & (gap[0] > floor_m)))


def commanded_orientation(history: Sequence[AttemptLog]) -> NDArray[np.float64]:
    """(4,) the orientation in force: the last ``orientation_command`` in ``history``, else the identity."""
    for h in reversed(history):
        if h.orientation_command is not None:
            return np.asarray(h.orientation_command, dtype=float)
    return np.array(IDENTITY)


class CorrectionStrategy(ABC):
    """A rule for the lateral step after a failed attempt (one instance per insertion).

    Subclasses set :attr:`name` (the value of ``config.insertion.strategy`` that selects
    them; see :data:`insertkit.control.insertion.strategies.STRATEGIES`), read their parameters
    from ``config`` (``config.insertion`` and, for bounds, ``config.geometry``) and keep
    whatever state they need across attempts, cleared by :meth:`reset`.

    Args:
        config: the whole configuration (read-only).
    """

    name: ClassVar[str]
    #: one line for the command line's help
    summary: ClassVar[str] = ""

    def __init__(self, config: Config) -> None:
        self.config = config
        self.reset()

    def motion(self) -> Motion:
        """The retract and lateral move between attempts; default: the ``[descent]`` section's."""
        dc = self.config.descent
        return Motion(dc.retract_height_m, dc.retract_speed_m_s, dc.move_speed_m_s, 0.1)

    @abstractmethod
    def reset(self) -> None:
        """Forget the attempts of a previous insertion (called by ``__init__``)."""

    @abstractmethod
    def next_step(self, prediction: Prediction, history: Sequence[AttemptLog]) -> NDArray[np.float64]:
        """The lateral step (2,) in m to add to the current aim.

        Args:
            prediction: the model's reading of the attempt that just failed.
            history: every attempt so far, oldest first; ``history[-1]`` is the one that
                just failed (its ``aim_xy_m``, wrench and prediction are filled in).
        """

    def next_orientation(self, prediction: Prediction, history: Sequence[AttemptLog]) -> NDArray[np.float64] | None:
        """The orientation (4,) to command for the next attempt, or None to keep the current one.

        Default (see the module docstring): ``q(t_hat)^-1 * q_now`` when the predicted tilt exceeds
        ``insertion.tilt_tolerance_deg`` about x or y, its angles clipped to the contact model's
        ``MAX_TILT_DEG``; None without a tilt prediction (a model without a tilt model).
        """
        if prediction.tilt_mean_rad is None and prediction.yaw_mean_rad is None:
            return None
        ic = self.config.insertion
        t_hat = np.zeros(2) if prediction.tilt_mean_rad is None else np.asarray(prediction.tilt_mean_rad, dtype=float)
        # a yaw model's reading turns the peg about its axis too, by the same rule
        y_hat = 0.0 if prediction.yaw_mean_rad is None else float(np.asarray(prediction.yaw_mean_rad).reshape(-1)[0])
        tilt_off = np.max(np.abs(t_hat)) >= math.radians(ic.tilt_tolerance_deg)
        # a yaw is turned only where the GP is sure of it (|mean| above its std): one flat face's
        # wrench barely tells a yaw from a lateral offset, and a turn on noise adds yaw error
        y_std = 0.0 if prediction.yaw_std_rad is None else float(np.asarray(prediction.yaw_std_rad).reshape(-1)[0])
        yaw_off = abs(y_hat) >= max(math.radians(ic.yaw_tolerance_deg), y_std)
        if not (tilt_off or yaw_off):
            return None
        if not yaw_off:
            y_hat = 0.0
        if not tilt_off:
            t_hat = np.zeros(2)
        now = commanded_orientation(history[:-1])
        nxt = quat_mul(quat_conj(tilt_quaternion(float(t_hat[0]), float(t_hat[1]), y_hat)), now)
        ang = angles_of(nxt)
        lim = math.radians(MAX_TILT_DEG)
        if prediction.yaw_mean_rad is not None:  # a yaw command within the range the contact model takes
            ang[2] = float(np.clip(ang[2], -math.radians(MAX_YAW_DEG), math.radians(MAX_YAW_DEG)))
        return tilt_quaternion(float(np.clip(ang[0], -lim, lim)), float(np.clip(ang[1], -lim, lim)), float(ang[2]))

    def correct(self, prediction: Prediction, history: Sequence[AttemptLog]) -> Correction:
        """The lateral step and the orientation after the failed attempt ``history[-1]``.

        The orientation from :meth:`next_orientation`; the lateral step from :meth:`next_step`,
        except on the first turn of the insertion, where it is zero (the tilted reading is not
        used for d, and the strategy's state is left as it was).
        """
        q = self.next_orientation(prediction, history)
        # (a yaw-only model's turn keeps the step: a turned flat face reads d as an aligned one does)
        if (
            q is not None
            and prediction.tilt_mean_rad is not None
            and not any(h.orientation_command is not None for h in history[:-1])
        ):
            return Correction(np.zeros(2), q, commanded_orientation(history[:-1]))
        step = np.asarray(self.next_step(prediction, history), dtype=float)
        return Correction(step, q, None if q is None else commanded_orientation(history[:-1]))
