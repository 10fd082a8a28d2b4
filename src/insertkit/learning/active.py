"""Active exploration: choose each next batch of aims where the model is least sure of the direction.

The uniform protocol (:mod:`.exploration`, the paper's) draws every misalignment ``d`` at random in
``[-R, R]^2``. What the corrective loop needs from the model is the sign of ``d`` per axis, and the
uniformly drawn test trials a model gets wrong lie in thin bands around ``d_x = 0`` and ``d_y = 0`` (where the rim
contact turns over and the wrench is small and ambiguous): of 169 wrong calls of 40-trial models
(24 collections, 3 parts), 163 lie within ``0.1 R`` of their axis and none beyond ``0.22 R``, most of
an axis's wrong calls on the same side of it (the fitted sign boundary sits a few per cent of R off
the axis). Active exploration spends the trials on either side of the axes.

A collection of ``exploration.trials`` trials is cut into batches (:func:`active_batches`): the first
``exploration.active_initial_trials`` aims are a scrambled Sobol design over the region (space
filling, :func:`initial_aims`); every later batch of ``exploration.active_batch_trials`` aims is chosen
by :func:`plan_batch` from the trials of the batches before it:

1. the :class:`~insertkit.learning.models.MisalignmentModel` (inverse model, wrench -> P(d_j > 0)) is
   fitted on the contact trials so far as ``insertkit train`` fits it (``config.model``,
   ``random_state = config.seed``), and a forward GP ``d -> w`` (scikit-learn
   ``GaussianProcessRegressor``, ``ConstantKernel * RBF(2 length scales) + WhiteKernel`` on ``d / R``
   and the standardised wrench) predicts the wrench that an aim would read;
2. over ``exploration.active_candidates`` Sobol candidate aims ``c`` (m) the chance that the model reads
   the wrong direction on axis j is

       e_j(c) = 1 - P_j   where c_j > 0,      e_j(c) = P_j   where c_j <= 0,

   ``P_j = P(d_j > 0 | w_hat(c))``, and the score is ``s(c) = max_j e_j(c)`` (dimensionless, 0..1),
   its axis ``j*(c) = argmax_j e_j(c)``;
3. the batch is picked greedily in mirrored pairs: the best candidate ``c`` and its mirror image
   ``c'`` across the axis it is unsure of (``c'_{j*} = -c_{j*}``, the other coordinate kept); then the
   scores near both are damped by ``1 - exp(-|c - c_k|^2 / (2 rho^2))`` (``rho = R / 20``, also around
   every aim already tried), so a batch spreads along the uncertain bands instead of repeating one
   point. Why pairs: a wrong sign call comes from a boundary offset to one side of the axis, and a
   pair at the same distance on either side of it, with the same other coordinate, is a matched
   contrast (the two wrenches differ in the direction-bearing part only) that pins the fitted boundary
   between them, on the axis; a lone aim at the uncertain spot only moves the boundary past itself.
   An odd count leaves the last aim unpaired. One aim in ``EXPLORE_EVERY`` is instead the candidate
   farthest from every aim tried (maximin), since the score is only as good as the forward GP where no
   trial has been.

The estimated direction accuracy per axis (:attr:`ActivePlan.accuracy`, the stop rule's
``exploration.stop_at_accuracy``) is a stratified leave-one-out estimate on the trials themselves, with
no held-out trials and no reliance on the forward GP: each contact trial's sign is predicted by the
classifier conditioned on the other trials (hyperparameters fixed), the trials are grouped by their
distance to the axis ``t = |d_j| / R`` in the strata ``LOO_STRATA``, and

    acc_j = 1 - sum_b m_b * r_{b,j},

with ``r_{b,j}`` the share of the stratum's trials called wrong and ``m_b`` the share of the region
(the uniform candidates) in the stratum; a stratum without trials counts as ``r = 1/2`` (no trial
there: as far as the trials can tell, a sign call there is a coin flip; the bands near the axes are
empty after a few space-filling trials, so a young model is not credited with them). Why stratified: the active trials crowd the
bands, so their plain leave-one-out average is weighted toward the hard aims; the region's own share
of each distance undoes that sampling, and the distance to the axis is what the error rate depends
on. The share of the uniform candidates whose direction the model reads right from the forward GP's
wrench (:attr:`ActivePlan.forward_accuracy`) is kept for comparison; it rests on the forward GP's
noise-free mean and the classifier's calibration.

Determinism: a batch's aims are a function of ``(config, seed, batch)`` and the trials of the earlier
batches only; the fits run on one BLAS thread; so the number of workers, their completion order and a
kill followed by a resume change nothing (a resumed collection replans the interrupted batch from the
same earlier trials and gets the same aims).
"""

from __future__ import annotations

import itertools
import math
import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.stats import qmc
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessClassifier, GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel
from threadpoolctl import threadpool_limits

from insertkit.config import Config
from insertkit.errors import DataError
from insertkit.learning.contact_filter import contact_trials
from insertkit.learning.models import MIN_TRAIN_POINTS, MisalignmentModel
from insertkit.learning.models.inputs import model_inputs

__all__ = [
    "ACTIVE_KEY",
    "ActivePlan",
    "active_batches",
    "initial_aims",
    "loo_sign_correct",
    "plan_batch",
    "sobol_aims",
    "stratified_accuracy",
]

#: separates the active planner's draws (Sobol scrambles, model seeds) from every trial's stream
ACTIVE_KEY = 0xAC71
#: the damping radius of the batch selection, as a fraction of R: small enough that two aims 0.4 mm apart on
#: either side of an axis (where the direction turns over) both stay worth trying (R = 10 mm: rho = 0.5 mm)
REPULSION_FRACTION = 0.05
#: one aim in this many of each batch goes where no trial has been (the candidate farthest from every aim
#: tried), so a region that the forward GP gets wrong, and the score therefore misses, is still visited
EXPLORE_EVERY = 4
#: lower edges of the strata of the distance to the axis, |d_j| / R, of the accuracy estimate: finest where the
#: error rate changes (163 of 169 wrong calls of 40-trial models lie below 0.1 R), one stratum for the easy rest
LOO_STRATA = (0.0, 0.02, 0.05, 0.1, 0.2, 0.4)
#: the error rate of a stratum without trials: a coin flip, since no trial there tells the sign call from a guess
EMPTY_STRATUM_ERROR = 0.5


@dataclass(frozen=True)
class ActivePlan:
    """One planned batch.

    Attributes:
        aims: (k, 2) the misalignments d to introduce (m), in trial-index order.
        accuracy: (2,) the estimated direction accuracy per axis, over the uniform region, of the model
            fitted on the earlier trials: the stratified leave-one-out estimate (module docstring,
            :func:`stratified_accuracy`), or None (space-filling batch: too few contact trials for a model).
        n_model: contact trials the planning model was fitted on (0: none).
        expected_accuracy: (2,) ``1 - mean e_j`` over the uniform candidates: the classifiers' own
            probability of the right sign at the forward GP's wrench (lower: a young GP classifier's
            probabilities are far from 0 and 1).
        forward_accuracy: (2,) the share of the uniform candidates whose direction the model reads right
            from the forward GP's wrench (``P_j > 1/2`` where ``c_j > 0``).
    """

    aims: NDArray[np.float64]
    accuracy: NDArray[np.float64] | None
    n_model: int
    expected_accuracy: NDArray[np.float64] | None = None
    forward_accuracy: NDArray[np.float64] | None = None


def active_batches(n_trials: int, initial: int, batch: int) -> list[range]:
    """The trial-index ranges of an active collection of ``n_trials``: ``[0, initial)``, then
    ``batch`` at a time (the last one shorter). A batch's aims are planned from the ones before it."""
    if n_trials < 1 or initial < 1 or batch < 1:
        raise ValueError("n_trials, initial and batch must be >= 1")
    out = [range(0, min(initial, n_trials))]
    lo = out[0].stop
    while lo < n_trials:
        out.append(range(lo, min(lo + batch, n_trials)))
        lo = out[-1].stop
    return out


def _stream(seed: int, *key: int) -> np.random.SeedSequence:
    return np.random.SeedSequence(int(seed), spawn_key=(ACTIVE_KEY, *map(int, key)))


def sobol_aims(n: int, radius_m: float, region: str, seq: np.random.SeedSequence) -> NDArray[np.float64]:
    """``n`` scrambled-Sobol aims (n, 2) (m) in the square ``[-R, R]^2`` or, uniformly in area, the disc
    ``|d| <= R`` (``d = R sqrt(u) (cos 2 pi v, sin 2 pi v)``)."""
    m = max(1, math.ceil(math.log2(max(n, 1))))
    u = qmc.Sobol(d=2, scramble=True, seed=np.random.default_rng(seq)).random_base2(m)[:n]
    if region == "disc":
        r, t = radius_m * np.sqrt(u[:, 0]), 2.0 * np.pi * u[:, 1]
        return np.column_stack([r * np.cos(t), r * np.sin(t)])
    return radius_m * (2.0 * u - 1.0)


def initial_aims(config: Config, seed: int, n: int) -> NDArray[np.float64]:
    """The first batch (n, 2) (m): a scrambled Sobol design over the exploration region."""
    return sobol_aims(n, config.exploration_radius_m, config.exploration.region, _stream(seed, 0))


class _ForwardModel:
    """The wrench an aim would read: one GP per wrench component of d / R (its own kernel
    ``ConstantKernel * RBF(2 length scales) + WhiteKernel``, hyperparameters by the marginal likelihood,
    normalised target), since Fz, the moments and the lateral forces vary on different scales."""

    def __init__(self, d: NDArray[np.float64], w: NDArray[np.float64], radius: float, seed: int) -> None:
        self.radius = radius
        self.gps: list[GaussianProcessRegressor] = []
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)  # a length scale at a bound is not an error here
            for i in range(w.shape[1]):
                kernel = ConstantKernel(1.0, (1e-3, 1e3)) * RBF([0.3, 0.3], (1e-2, 1e2)) + WhiteKernel(1e-2, (1e-6, 1e1))
                gp = GaussianProcessRegressor(kernel, normalize_y=True, n_restarts_optimizer=1, random_state=seed + i)
                self.gps.append(gp.fit(d / radius, w[:, i]))

    def predict(self, d: NDArray[np.float64]) -> NDArray[np.float64]:
        """The predicted mean wrench (M, 6) (N, N*m) at aims d (M, 2) (m)."""
        return np.column_stack([gp.predict(d / self.radius) for gp in self.gps])


def plan_batch(
    config: Config,
    seed: int,
    batch: int,
    k: int,
    d: ArrayLike,
    wrench: ArrayLike,
    inserted: ArrayLike,
) -> ActivePlan:
    """The aims of batch number ``batch`` (>= 1) of ``k`` trials, from the earlier trials.

    Args:
        config: the collection's config (exploration region and radius, ``exploration.active_candidates``,
            the model settings).
        seed: the collection's master seed.
        batch: the batch number (its Sobol scramble and model seed derive from it).
        k: the number of aims.
        d: (N, 2) the earlier trials' misalignments (m).
        wrench: (N, 6) their readings (N, N*m; NaN where none), the features ``train`` fits.
        inserted: (N,) bool.

    Returns:
        the :class:`ActivePlan`. With fewer than MIN_TRAIN_POINTS contact trials, or an axis with
        trials on one side only, the batch continues the space-filling design (no model).
    """
    radius = config.exploration_radius_m
    region = config.exploration.region
    cand = sobol_aims(config.exploration.active_candidates, radius, region, _stream(seed, 1, batch))
    d_arr = np.asarray(d, dtype=float).reshape(-1, 2)
    w_arr = np.asarray(wrench, dtype=float).reshape(-1, 6)
    mask, _ = contact_trials(w_arr, d_arr, np.asarray(inserted, dtype=bool))
    dc, wc = d_arr[mask], w_arr[mask]
    both_sides = len(dc) > 0 and all((dc[:, j] > 0).any() and (dc[:, j] <= 0).any() for j in range(2))
    if len(dc) < MIN_TRAIN_POINTS or not both_sides:
        return ActivePlan(_select(np.zeros(len(cand)) + 1.0, cand, d_arr, k, radius), None, 0)
    model_seed = int(np.random.default_rng(_stream(seed, 2, batch)).integers(2**31 - 1))
    try:
        with threadpool_limits(limits=1, user_api="blas"):  # bit-reproducible, as the model's own fit
            # the model `insertkit train` would fit on these trials: the estimate is of the model delivered
            model = MisalignmentModel(config.model, random_state=config.seed).fit(wc, dc)
            w_hat = _ForwardModel(dc, wc, radius, model_seed).predict(cand)
            _, _, prob = model.predict(w_hat)
            ok = loo_sign_correct(model, wc, dc)
    except DataError:  # e.g. a degenerate wrench set: keep filling space
        return ActivePlan(_select(np.ones(len(cand)), cand, d_arr, k, radius), None, len(dc))
    wrong = np.where(cand > 0, 1.0 - prob, prob)
    n_explore = k // EXPLORE_EVERY
    aims = _select(wrong.max(axis=1), cand, d_arr, k - n_explore, radius, mirror_axis=wrong.argmax(axis=1))
    aims = np.vstack([aims, _farthest(cand, np.vstack([d_arr, aims]), n_explore)])
    return ActivePlan(
        aims,
        stratified_accuracy(ok, dc, cand, radius),
        len(dc),
        expected_accuracy=1.0 - wrong.mean(axis=0),
        forward_accuracy=((prob > 0.5) == (cand > 0)).mean(axis=0),
    )


def loo_sign_correct(model: MisalignmentModel, wrench: NDArray[np.float64], d: NDArray[np.float64]) -> NDArray[np.bool_]:
    """(N, 2) bool: whether each training trial's sign per axis is read right by the model's classifier
    conditioned on the other N - 1 trials (the fitted hyperparameters kept; exact Laplace GPC, N fits of
    O(N^3) per axis). A trial whose removal leaves one side of an axis empty counts as wrong (the model
    would have no evidence for that side).

    Args:
        model: a fitted exact-GP :class:`MisalignmentModel` (at most ``model.max_train_points`` trials).
        wrench: (N, 6) the trials it was fitted on (N, N*m). d: (N, 2) their misalignments (m).
    """
    est = model.lateral_
    if est.is_sparse:
        raise DataError("the leave-one-out estimate needs the exact GP (an active collection's few trials)")
    z = est.scaler_.transform(model_inputs(np.asarray(wrench, dtype=float), est.moment_transform))
    labels = (np.asarray(d) > 0).astype(np.int64)
    ok = np.zeros(labels.shape, dtype=bool)
    everyone = np.arange(len(z))
    for j in range(labels.shape[1]):
        kernel = est.classifiers_[j].base_estimator_.kernel_
        for i in everyone:
            keep = everyone != i
            if labels[keep, j].min() == labels[keep, j].max():
                continue
            clf = GaussianProcessClassifier(kernel, optimizer=None).fit(z[keep], labels[keep, j])
            p = clf.predict_proba(z[i : i + 1])[0, list(clf.classes_).index(1)]
            ok[i, j] = (p > 0.5) == bool(labels[i, j])
    return ok


def stratified_accuracy(
    correct: ArrayLike, d: ArrayLike, cand: ArrayLike, radius: float, strata: tuple[float, ...] = LOO_STRATA
) -> NDArray[np.float64]:
    """(2,) direction accuracy per axis over the region from per-trial calls, stratified by the distance
    to the axis (module docstring): ``1 - sum_b m_b r_{b,j}``.

    Args:
        correct: (N, 2) bool, whether each trial's sign was read right (:func:`loo_sign_correct`).
        d: (N, 2) the trials' misalignments (m). cand: (M, 2) uniform aims over the region (m), whose
            shares of each stratum are the weights ``m_b``. radius: R (m).
        strata: the strata's lower edges of ``|d_j| / R`` (the last one open above).
    """
    ok = np.asarray(correct, dtype=bool)
    t_all, tc_all = np.abs(np.asarray(d, dtype=float)) / radius, np.abs(np.asarray(cand, dtype=float)) / radius
    edges = np.array([*strata, np.inf])
    acc = np.ones(t_all.shape[1])
    for j in range(t_all.shape[1]):
        t, tc = t_all[:, j], tc_all[:, j]
        rates: list[float | None] = []
        for lo, hi in itertools.pairwise(edges):
            inside = (t >= lo) & (t < hi)
            rates.append(float((~ok[inside, j]).mean()) if inside.any() else None)
        filled = np.array([EMPTY_STRATUM_ERROR if r is None else r for r in rates])
        share = np.array([np.mean((tc >= lo) & (tc < hi)) for lo, hi in itertools.pairwise(edges)])
        acc[j] = 1.0 - float(share @ filled)
    return acc


def _farthest(cand: NDArray[np.float64], tried: NDArray[np.float64], k: int) -> NDArray[np.float64]:
    """k candidates chosen one by one, each the farthest from every aim tried and chosen (maximin)."""
    out = np.empty((k, 2))
    gap = np.full(len(cand), np.inf)
    for p in tried:
        gap = np.minimum(gap, ((cand - p) ** 2).sum(axis=1))
    for i in range(k):
        j = int(np.argmax(gap))
        out[i] = cand[j]
        gap = np.minimum(gap, ((cand - cand[j]) ** 2).sum(axis=1))
    return out


def _select(
    score: NDArray[np.float64],
    cand: NDArray[np.float64],
    tried: NDArray[np.float64],
    k: int,
    radius: float,
    mirror_axis: NDArray[np.intp] | None = None,
) -> NDArray[np.float64]:
    """Greedy batch: the best-scoring candidate, then damp the scores near it (and near every aim tried).

    With ``mirror_axis`` (M,) (each candidate's axis j*), each pick is followed by its mirror image across
    that axis (``c_{j*} -> -c_{j*}``) while two aims are left to choose; the scores near both are damped.
    """
    rho2 = 2.0 * (REPULSION_FRACTION * radius) ** 2
    s = np.array(score, dtype=float)
    for p in tried:
        s *= 1.0 - np.exp(-((cand - p) ** 2).sum(axis=1) / rho2)
    out: list[NDArray[np.float64]] = []
    while len(out) < k:
        j = int(np.argmax(s))  # ties: the lowest index
        picked = [cand[j].copy()]
        if mirror_axis is not None and len(out) + 2 <= k:
            twin = cand[j].copy()
            twin[mirror_axis[j]] = -twin[mirror_axis[j]]
            picked.append(twin)
        for p in picked:
            out.append(p)
            s *= 1.0 - np.exp(-((cand - p) ** 2).sum(axis=1) / rho2)
        s[j] = -np.inf
    return np.array(out).reshape(k, 2)
