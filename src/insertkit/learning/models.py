"""Gaussian-process models of the misalignment from the quasi-static contact wrench.

Paper, sections IV and VI-C. The input is the quasi-steady contact wrench on the peg
``w = [Fx, Fy, Fz, Mx, My, Mz]`` (N, N*m; sensor frame, about the sensor origin;
pressing on the rim gives Fz > 0), the target the misalignment ``d = (dx, dy)`` (m),
the peg position minus the true hole position in the base frame.

:class:`MisalignmentModel` holds four estimators on standardised inputs
``z = (w - mean) / scale`` (per component):

* a :class:`~sklearn.gaussian_process.GaussianProcessRegressor` per axis on the
  standardised target ``(d_j - mu_j) / sigma_j`` with the kernel

      k(z, z') = c * exp(-1/2 * sum_i ((z_i - z'_i) / l_i)^2) + s * [z == z']

  (``ConstantKernel * RBF + WhiteKernel``; one length scale per wrench component by
  default, ``ModelConfig.anisotropic``), and
* a binary :class:`~sklearn.gaussian_process.GaussianProcessClassifier` (Laplace) per
  axis for ``d_j > 0`` with a kernel of the same form.

The paper's point (section IV) is that the inverse map wrench -> d is a function only
for ``|d| <= R``; what the corrective controller needs is the sign per axis, which the
classifiers give as ``P(d_j > 0)``.

Hyperparameters are fitted by maximising the log marginal likelihood on a seeded
subsample of at most ``ModelConfig.hyperopt_points`` trials (the cost is cubic in the
number of points, and 400 points pin the few hyperparameters down); the estimators
are then refitted with those hyperparameters fixed (``optimizer=None``) on all
training trials (at most ``ModelConfig.max_train_points``, a seeded subsample beyond).

Prediction of one wrench does not go through scikit-learn's ``predict`` (its input
checks cost more than the algebra): the posterior is evaluated from arrays stored at
fit time, equal to scikit-learn's to rounding (tested):

* regression (GPML alg. 2.1): ``f* = k*^T alpha``, ``var = k** - |L^-1 k*|^2``;
* classification (GPML alg. 3.2): ``f* = k*^T (y - pi)``,
  ``var = k** - |L_B^-1 W^1/2 k*|^2`` with ``B = I + W^1/2 K W^1/2``, and
  ``P(d_j > 0) = 1/2 + 1/2 sum_i c_i erf(lambda_i f* / sqrt(1 + 2 lambda_i^2 var))``,
  the 5-erf approximation of the logistic-Gaussian integral that scikit-learn uses.

Persistence is JSON + ``.npz``, never pickle: see :meth:`MisalignmentModel.save`.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
import time
import warnings
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import ValidationError
from scipy.linalg import blas as _blas
from scipy.linalg import lapack as _lapack
from scipy.special import erf
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessClassifier, GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, Kernel, WhiteKernel
from threadpoolctl import ThreadpoolController, threadpool_limits

from insertkit import __version__
from insertkit.config import ModelConfig
from insertkit.errors import DataError, ModelError

__all__ = [
    "AXES",
    "FEATURES",
    "FEATURE_UNITS",
    "FORMAT",
    "FORMAT_VERSION",
    "MIN_TRAIN_POINTS",
    "MisalignmentModel",
    "Standardizer",
    "check_training_data",
    "check_wrench",
]

FORMAT = "insertkit.model"
FORMAT_VERSION = 1
FEATURES: tuple[str, ...] = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
FEATURE_UNITS: tuple[str, ...] = ("N", "N", "N", "N*m", "N*m", "N*m")
AXES: tuple[str, ...] = ("x", "y")
MIN_TRAIN_POINTS = 10
MODEL_JSON = "model.json"
ARRAYS_NPZ = "arrays.npz"

# Hyperparameter bounds on standardised inputs/targets. On nearly separable data the
# classifiers' marginal likelihood keeps growing with the latent amplitude c; with
# c up to 1e5 scikit-learn's Newton iteration for the Laplace mode (no line search)
# stopped at a wrong mode (training accuracy 0.76 on synthetic data), so c <= 1e3
# (latent std <= 32, probabilities still saturate).
CONSTANT_BOUNDS = (1e-3, 1e3)
LENGTH_SCALE_BOUNDS = (1e-2, 1e3)
NOISE_BOUNDS = (1e-6, 1e1)
REGRESSOR_JITTER = 1e-10  # GaussianProcessRegressor's alpha: added to the diagonal of K
N_REFERENCE = 8  # stored inputs whose predictions a loaded model must reproduce
_REFERENCE_RTOL = 1e-6
_REFERENCE_ATOL = 1e-9  # m for d_mean/d_std, probability for sign_prob

# Williams & Barber's approximation of the logistic sigmoid by 5 error functions,
# the constants scikit-learn's GaussianProcessClassifier uses (sklearn/gaussian_process/_gpc.py).
_LAMBDAS = np.array([0.41, 0.4, 0.37, 0.44, 0.39])
_COEFS = np.array([-1854.8214151, 3516.89893646, 221.29346712, 128.12323805, -2010.49422654])

_ARRAY_SHAPES: dict[str, tuple[int | None, ...]] = {
    "wrench": (None, 6),
    "d": (None, 2),
    "reference_wrench": (None, 6),
    "reference_d_mean": (None, 2),
    "reference_d_std": (None, 2),
    "reference_sign_prob": (None, 2),
}


# --------------------------------------------------------------------------- inputs


def check_wrench(wrench: ArrayLike, name: str = "wrench") -> NDArray[np.float64]:
    """Validate wrenches: (6,) or (M, 6) finite floats [Fx, Fy, Fz, Mx, My, Mz] (N, N*m).

    Returns a float64 array of the same shape. Raises :class:`DataError` (a ValueError)
    naming ``name`` and the problem.
    """
    try:
        arr = np.asarray(wrench, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise DataError(f"{name} must be numbers [Fx, Fy, Fz, Mx, My, Mz]: {exc}") from None
    if arr.shape[-1:] != (6,) or arr.ndim not in (1, 2):
        raise DataError(f"{name} must have shape (6,) or (M, 6) [Fx, Fy, Fz, Mx, My, Mz], got {arr.shape}")
    if not np.isfinite(arr).all():
        bad = np.argwhere(~np.isfinite(np.atleast_2d(arr)))
        row, col = (int(v) for v in bad[0])
        where = f"[{row}, {col}]" if arr.ndim == 2 else f"[{col}]"
        raise DataError(
            f"{name} contains {len(bad)} non-finite value(s) (NaN or inf), first at {where} ({FEATURES[col]})"
        )
    return arr


def check_training_data(wrench: ArrayLike, d: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Validate a training set: wrench (N, 6) (N, N*m) and d (N, 2) (m), finite, N >= MIN_TRAIN_POINTS."""
    x = check_wrench(wrench)
    if x.ndim != 2:
        raise DataError(f"wrench must have shape (N, 6) for training, got {x.shape}")
    try:
        y = np.asarray(d, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise DataError(f"d must be numbers (dx, dy) in m: {exc}") from None
    if y.ndim != 2 or y.shape[1] != 2:
        raise DataError(f"d must have shape (N, 2) (dx, dy in m), got {y.shape}")
    if len(y) != len(x):
        raise DataError(f"wrench and d must have the same number of rows, got {len(x)} and {len(y)}")
    if not np.isfinite(y).all():
        raise DataError(f"d contains {int((~np.isfinite(y)).sum())} non-finite value(s) (NaN or inf)")
    if len(x) < MIN_TRAIN_POINTS:
        raise DataError(f"too few training trials: {len(x)}; at least {MIN_TRAIN_POINTS} non-inserted trials are needed")
    return x, y


@dataclass(frozen=True)
class Standardizer:
    """Per-column affine standardisation ``z = (x - mean) / scale`` (like sklearn's StandardScaler).

    ``mean`` and ``scale`` have shape (F,) and the units of the columns; a column with
    zero spread gets scale 1 (so that it maps to 0 instead of dividing by zero).
    """

    mean: NDArray[np.float64]
    scale: NDArray[np.float64]

    @classmethod
    def fit(cls, x: NDArray[np.float64]) -> Standardizer:
        """Mean and population standard deviation of each column of ``x`` (N, F)."""
        mean = x.mean(axis=0)
        std = x.std(axis=0)
        # Same rule as sklearn's _handle_zeros_in_scale: a (numerically) constant column keeps scale 1.
        tiny = 10 * np.finfo(np.float64).eps * np.maximum(np.abs(mean), 1.0)
        scale = np.where(std < tiny, 1.0, std)
        return cls(mean=mean, scale=scale)

    def transform(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        return (x - self.mean) / self.scale

    def to_json(self) -> dict[str, list[float]]:
        return {"mean": [float(v) for v in self.mean], "scale": [float(v) for v in self.scale]}


# --------------------------------------------------------------------------- kernels


def _initial_kernel(config: ModelConfig, *, n_features: int = 6) -> Kernel:
    """``ConstantKernel(1) * RBF(l0) + WhiteKernel(s0)`` with the config's initial values."""
    ls: float | NDArray[np.float64] = (
        np.full(n_features, config.length_scale) if config.anisotropic else config.length_scale
    )
    return ConstantKernel(1.0, CONSTANT_BOUNDS) * RBF(ls, LENGTH_SCALE_BOUNDS) + WhiteKernel(
        config.noise_level, NOISE_BOUNDS
    )


def kernel_to_spec(kernel: Kernel) -> dict[str, Any]:
    """JSON-ready description of a ``ConstantKernel * RBF + WhiteKernel`` and its values."""
    try:
        const, rbf, white = kernel.k1.k1, kernel.k1.k2, kernel.k2
    except AttributeError:
        raise ModelError(f"unsupported kernel {kernel}") from None
    ls = np.atleast_1d(np.asarray(rbf.length_scale, dtype=float))
    return {
        "type": "ConstantKernel*RBF+WhiteKernel",
        "constant_value": float(const.constant_value),
        "length_scale": [float(v) for v in ls] if rbf.anisotropic else float(ls[0]),
        "noise_level": float(white.noise_level),
        "bounds": {
            "constant_value": [float(v) for v in np.ravel(const.constant_value_bounds)],
            "length_scale": [float(v) for v in np.ravel(rbf.length_scale_bounds)[:2]],
            "noise_level": [float(v) for v in np.ravel(white.noise_level_bounds)],
        },
        "repr": str(kernel),
    }


def kernel_from_spec(spec: Any, where: str) -> Kernel:
    """Rebuild a kernel from :func:`kernel_to_spec`'s dict; ModelError if malformed."""
    try:
        if spec["type"] != "ConstantKernel*RBF+WhiteKernel":
            raise ModelError(f"model.json: {where}.kernel.type {spec['type']!r} is not supported")
        c = _positive(spec["constant_value"], f"{where}.kernel.constant_value")
        raw_ls = spec["length_scale"]
        if isinstance(raw_ls, list):
            if len(raw_ls) != 6:
                raise ModelError(f"model.json: {where}.kernel.length_scale must have 6 values")
            ls: float | NDArray[np.float64] = np.array(
                [_positive(v, f"{where}.kernel.length_scale") for v in raw_ls]
            )
        else:
            ls = _positive(raw_ls, f"{where}.kernel.length_scale")
        s = _positive(spec["noise_level"], f"{where}.kernel.noise_level")
        b = spec["bounds"]
        return ConstantKernel(c, tuple(b["constant_value"])) * RBF(ls, tuple(b["length_scale"])) + WhiteKernel(
            s, tuple(b["noise_level"])
        )
    except (KeyError, TypeError, ValueError) as exc:
        if isinstance(exc, ModelError):
            raise
        raise ModelError(f"model.json: malformed kernel for {where}: {exc!r}") from None


def _positive(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise ModelError(f"model.json: {where} must be a positive finite number, got {value!r}")
    return float(value)


# --------------------------------------------------------------------------- fast posterior


@dataclass(frozen=True)
class _Posterior:
    """Arrays of one fitted estimator for the numpy predictive path.

    ``x_scaled`` (n, 6): training inputs divided by the length scales; ``inv_scale``
    (6,): 1 / length scales; ``amplitude`` c; ``prior_var`` c + s (the kernel's diagonal,
    white noise included, as scikit-learn's ``kernel_.diag``); ``weights`` (n,): alpha
    (regression) or y - pi (classification); ``tri`` (n, n) lower triangular,
    Fortran-ordered: L^-1 (regression) or L_B^-1 diag(W^1/2) (classification), so that
    ``var = prior_var - |tri @ k*|^2``.
    """

    x_scaled: NDArray[np.float64]
    inv_scale: NDArray[np.float64]
    amplitude: float
    prior_var: float
    weights: NDArray[np.float64]
    tri: NDArray[np.float64]

    @classmethod
    def from_kernel(cls, kernel: Kernel, x_train: NDArray, weights: NDArray, tri: NDArray) -> _Posterior:
        const, rbf, white = kernel.k1.k1, kernel.k1.k2, kernel.k2
        inv = 1.0 / np.broadcast_to(np.asarray(rbf.length_scale, dtype=float), (x_train.shape[1],))
        return cls(
            x_scaled=np.ascontiguousarray(x_train * inv),
            inv_scale=np.array(inv),
            amplitude=float(const.constant_value),
            prior_var=float(const.constant_value) + float(white.noise_level),
            weights=np.ascontiguousarray(weights, dtype=np.float64),
            tri=np.asfortranarray(tri),
        )

    def kernel_vectors(self, z: NDArray[np.float64]) -> NDArray[np.float64]:
        """k(X_train, z) (M, n) for standardised inputs z (M, 6); the white term is 0 off the training set."""
        diff = self.x_scaled[None, :, :] - (z * self.inv_scale)[:, None, :]
        return self.amplitude * np.exp(-0.5 * np.einsum("mnk,mnk->mn", diff, diff))

    def mean_var(self, z: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Latent posterior mean and variance (M,) at standardised inputs z (M, 6)."""
        k = self.kernel_vectors(z)
        mean = k @ self.weights
        if len(z) == 1:
            v = _blas.dtrmv(self.tri, k[0], lower=1)  # triangular mat-vec: half the memory traffic
            var = np.array([self.prior_var - v @ v])
        else:
            v = self.tri @ k.T
            var = self.prior_var - np.einsum("nm,nm->m", v, v)
        return mean, var


def _sign_probability(f: NDArray[np.float64], var: NDArray[np.float64]) -> NDArray[np.float64]:
    """P(y = 1) = int sigmoid(t) N(t | f, var) dt by the 5-erf approximation (GPML eq. 3.25 ff.).

    scikit-learn writes the same sum as sqrt(pi/alpha) erf(.) / (2 sqrt(2 pi var)) with
    alpha = 1/(2 var); the prefactor is exactly 1/2.
    """
    var = np.maximum(var, 0.0)
    g = _LAMBDAS[:, None] * f[None, :] / np.sqrt(1.0 + 2.0 * _LAMBDAS[:, None] ** 2 * var[None, :])
    return 0.5 * (_COEFS[:, None] * erf(g)).sum(axis=0) + 0.5 * _COEFS.sum()


# --------------------------------------------------------------------------- the model


class MisalignmentModel:
    """GP regression of d = (dx, dy) and GP classification of sign(d) from the 6-D steady wrench.

    scikit-learn style: ``__init__`` stores the parameters, :meth:`fit` returns self and
    sets the fitted attributes (ending in ``_``).

    Args:
        config: kernel initial values, optimiser restarts and subsample sizes
            (:class:`~insertkit.config.ModelConfig`); None: the defaults.
        random_state: seed of every random draw in :meth:`fit` (subsamples, optimiser
            restarts).

    Fitted attributes:
        scaler_: :class:`Standardizer` of the wrench (6 columns; N and N*m).
        target_mean_, target_scale_: (2,) standardisation of d (m).
        regressors_: (GaussianProcessRegressor for dx, ... for dy), on standardised data.
        classifiers_: (GaussianProcessClassifier for dx > 0, ... for dy > 0).
        kernels_: {"regressor_x", "regressor_y", "classifier_x", "classifier_y"} -> kernel spec.
        training_wrench_ (n, 6), training_d_ (n, 2): the data the estimators hold (SI).
        n_train_: n. fit_time_s_: wall time of :meth:`fit` (s).
        fit_warnings_: optimiser warnings (e.g. a length scale at its bound: an irrelevant input).
    """

    #: BLAS threads during :meth:`predict` (None: leave the process's setting). One thread:
    #: on the shared 2-core machine two threads halved the median but put the p99 at
    #: 5-30 ms (a thread waiting for a core); a 280 Hz loop needs the predictable latency.
    predict_blas_threads: int | None = 1

    def __init__(self, config: ModelConfig | None = None, *, random_state: int = 0) -> None:
        self.config = config
        self.random_state = random_state

    # ----------------------------------------------------------------- fitting

    def fit(self, wrench: ArrayLike, d: ArrayLike) -> MisalignmentModel:
        """Fit the four GPs on steady wrenches (N, 6) (N, N*m) and misalignments d (N, 2) (m).

        Pass only trials that rested on the rim (an inserted trial has no contact wrench).
        Raises DataError on non-finite values, wrong shapes, fewer than
        MIN_TRAIN_POINTS trials, or an axis whose labels all have the same sign.
        """
        t0 = time.perf_counter()
        # One BLAS thread: on the shared 2-core machine a 300-point fit took 7 s with one
        # thread and 100 s with two (oversubscription), and one thread makes it bit-reproducible.
        with threadpool_limits(limits=1, user_api="blas"):
            self._fit(wrench, d)
        self.fit_time_s_ = time.perf_counter() - t0
        return self

    def _fit(self, wrench: ArrayLike, d: ArrayLike) -> None:
        cfg = self.config if self.config is not None else ModelConfig()
        x, y = check_training_data(wrench, d)
        rng = np.random.default_rng(self.random_state)
        if len(x) > cfg.max_train_points:
            keep = np.sort(rng.choice(len(x), cfg.max_train_points, replace=False))
            x, y = x[keep], y[keep]
        labels = (y > 0).astype(np.int64)
        for j, axis in enumerate(AXES):
            if labels[:, j].min() == labels[:, j].max():
                side = "positive" if labels[0, j] else "negative or zero"
                raise DataError(
                    f"all {len(y)} training trials have d{axis} {side}: the sign classifier for d{axis} "
                    "needs trials on both sides of the hole"
                )
        hyper_idx = _hyperopt_subsample(labels, cfg.hyperopt_points, rng)
        scaler = Standardizer.fit(x)
        target_mean, target_scale = _target_scaling(y)
        z = scaler.transform(x)
        y_std = (y - target_mean) / target_scale
        kernels: dict[str, Kernel] = {}
        notes: list[str] = []
        for j, axis in enumerate(AXES):
            seeds = rng.integers(0, 2**31 - 1, size=2)
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", ConvergenceWarning)
                gpr = GaussianProcessRegressor(
                    _initial_kernel(cfg),
                    alpha=REGRESSOR_JITTER,
                    n_restarts_optimizer=cfg.n_restarts_optimizer,
                    random_state=int(seeds[0]),
                ).fit(z[hyper_idx], y_std[hyper_idx, j])
                gpc_kernel = _fit_classifier_kernel(
                    z[hyper_idx], labels[hyper_idx, j], cfg, np.random.default_rng(seeds[1])
                )
            for w in caught:
                if issubclass(w.category, ConvergenceWarning):
                    notes.append(f"d{axis}: {w.message}")
                else:  # not ours to swallow
                    warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
            kernels[f"regressor_{axis}"] = gpr.kernel_
            kernels[f"classifier_{axis}"] = gpc_kernel
        self._set_fitted(x, y, scaler, target_mean, target_scale, kernels)
        for axis, clf in zip(AXES, self.classifiers_):
            residual = _laplace_mode_residual(clf)
            if residual > 1e-6:
                notes.append(f"d{axis}: the classifier's Laplace mode did not converge (relative residual {residual:.2g})")
        self.fit_warnings_ = notes

    def _set_fitted(
        self,
        x: NDArray[np.float64],
        y: NDArray[np.float64],
        scaler: Standardizer,
        target_mean: NDArray[np.float64],
        target_scale: NDArray[np.float64],
        kernels: dict[str, Kernel],
    ) -> None:
        """Refit every estimator with fixed hyperparameters (deterministic) and store the fast arrays."""
        z = scaler.transform(x)
        y_std = (y - target_mean) / target_scale
        labels = (y > 0).astype(np.int64)
        regressors, classifiers, posteriors = [], [], []
        for j, axis in enumerate(AXES):
            gpr = GaussianProcessRegressor(
                kernels[f"regressor_{axis}"], alpha=REGRESSOR_JITTER, optimizer=None
            ).fit(z, y_std[:, j])
            regressors.append(gpr)
            posteriors.append(_Posterior.from_kernel(gpr.kernel_, z, gpr.alpha_, _inverse_lower(gpr.L_)))
        for j, axis in enumerate(AXES):
            gpc = GaussianProcessClassifier(kernels[f"classifier_{axis}"], optimizer=None).fit(z, labels[:, j])
            b = gpc.base_estimator_
            tri = _inverse_lower(b.L_) * b.W_sr_[None, :]
            classifiers.append(gpc)
            posteriors.append(_Posterior.from_kernel(b.kernel_, z, b.y_train_ - b.pi_, tri))
        self.scaler_ = scaler
        self.target_mean_ = target_mean
        self.target_scale_ = target_scale
        self.regressors_ = tuple(regressors)
        self.classifiers_ = tuple(classifiers)
        self.kernels_ = {
            **{f"regressor_{a}": kernel_to_spec(r.kernel_) for a, r in zip(AXES, regressors)},
            **{f"classifier_{a}": kernel_to_spec(c.base_estimator_.kernel_) for a, c in zip(AXES, classifiers)},
        }
        self.training_wrench_ = x
        self.training_d_ = y
        self.n_train_ = len(x)
        self._posteriors = tuple(posteriors)

    # ----------------------------------------------------------------- prediction

    def predict(
        self, wrench: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Predict the misalignment from steady wrenches.

        Args:
            wrench: (6,) or (M, 6) [Fx, Fy, Fz, Mx, My, Mz] (N, N*m), sensor frame, about
                the sensor origin, contact wrench on the peg.

        Returns:
            ``(d_mean, d_std, sign_prob)``, each (2,) for one wrench or (M, 2): the GP
            regressors' predictive mean and standard deviation of (dx, dy) (m; the std
            includes the fitted white noise, as scikit-learn's ``return_std``), and the
            classifiers' P(d_x > 0), P(d_y > 0).

        Raises:
            DataError: wrong shape, or a NaN/inf in ``wrench``.
            ModelError: the model is not fitted.
        """
        posteriors = self._require_fitted()
        w = check_wrench(wrench)
        if self.predict_blas_threads is None:
            return self._predict(posteriors, w)
        with _blas_controller().limit(limits=self.predict_blas_threads, user_api="blas"):
            return self._predict(posteriors, w)

    def _predict(
        self, posteriors: tuple[_Posterior, ...], w: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        z = np.atleast_2d(self.scaler_.transform(w))
        out_mean = np.empty((len(z), 2))
        out_std = np.empty((len(z), 2))
        out_prob = np.empty((len(z), 2))
        for j in range(2):
            f, var = posteriors[j].mean_var(z)
            out_mean[:, j] = self.target_mean_[j] + self.target_scale_[j] * f
            out_std[:, j] = self.target_scale_[j] * np.sqrt(np.maximum(var, 0.0))
            f, var = posteriors[2 + j].mean_var(z)
            out_prob[:, j] = _sign_probability(f, var)
        if w.ndim == 1:
            return out_mean[0], out_std[0], out_prob[0]
        return out_mean, out_std, out_prob

    def predict_sklearn(
        self, wrench: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """:meth:`predict` computed through scikit-learn's own predict/predict_proba (slower; a reference)."""
        self._require_fitted()
        w = check_wrench(wrench)
        z = np.atleast_2d(self.scaler_.transform(w))
        mean = np.empty((len(z), 2))
        std = np.empty((len(z), 2))
        prob = np.empty((len(z), 2))
        for j in range(2):
            m, s = self.regressors_[j].predict(z, return_std=True)
            mean[:, j] = self.target_mean_[j] + self.target_scale_[j] * m
            std[:, j] = self.target_scale_[j] * s
            clf = self.classifiers_[j]
            prob[:, j] = clf.predict_proba(z)[:, list(clf.classes_).index(1)]
        if w.ndim == 1:
            return mean[0], std[0], prob[0]
        return mean, std, prob

    def _require_fitted(self) -> tuple[_Posterior, ...]:
        try:
            return self._posteriors
        except AttributeError:
            raise ModelError("MisalignmentModel is not fitted: call fit() or MisalignmentModel.load()") from None

    # ----------------------------------------------------------------- persistence

    def save(self, model_dir: str | os.PathLike[str]) -> Path:
        """Write ``model_dir/model.json`` and ``model_dir/arrays.npz`` (no pickle); returns the directory.

        ``arrays.npz`` (``np.savez``, float64 arrays only): ``wrench`` (n, 6) and ``d``
        (n, 2), the training data in SI units, and ``reference_*``: a few inputs and the
        predictions (d_mean, d_std, sign_prob) this model gave for them.

        ``model.json``: format "insertkit.model", version 1, the library version, the
        feature definition (names, units, frame), the target definition, n_train, the
        ModelConfig, the scalers, each estimator's kernel spec with its fitted
        hyperparameters, the sha256 of arrays.npz, and ``content_sha256``: the sha256 of
        the canonical JSON (sorted keys, no spaces) of everything else. The hashes make
        an edited, truncated or swapped file detectable; they are not a signature.

        The .npz is written first and the .json last, each through a temporary file and
        a rename, so an interrupted save leaves a directory that :meth:`load` rejects.
        """
        self._require_fitted()
        cfg = self.config if self.config is not None else ModelConfig()
        out = Path(model_dir)
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ModelError(f"cannot create model directory {out}: {exc}") from None
        ref_idx = np.unique(np.linspace(0, self.n_train_ - 1, N_REFERENCE).round().astype(int))
        ref_w = self.training_wrench_[ref_idx]
        ref_mean, ref_std, ref_prob = self.predict(ref_w)
        arrays = {
            "wrench": self.training_wrench_,
            "d": self.training_d_,
            "reference_wrench": ref_w,
            "reference_d_mean": ref_mean,
            "reference_d_std": ref_std,
            "reference_sign_prob": ref_prob,
        }
        buf = io.BytesIO()
        np.savez(buf, **{k: np.ascontiguousarray(v, dtype=np.float64) for k, v in arrays.items()})
        npz_bytes = buf.getvalue()
        estimators: dict[str, Any] = {}
        for j, axis in enumerate(AXES):
            gpr = self.regressors_[j]
            estimators[f"regressor_{axis}"] = {
                "class": "sklearn.gaussian_process.GaussianProcessRegressor",
                "target": f"(d{axis} - target_scaler.mean[{j}]) / target_scaler.scale[{j}]",
                "alpha": REGRESSOR_JITTER,
                "normalize_y": False,
                "kernel": self.kernels_[f"regressor_{axis}"],
                "log_marginal_likelihood": _finite_or_none(gpr.log_marginal_likelihood_value_),
            }
        for j, axis in enumerate(AXES):
            clf = self.classifiers_[j]
            estimators[f"classifier_{axis}"] = {
                "class": "sklearn.gaussian_process.GaussianProcessClassifier",
                "target": f"d{axis} > 0 (label 1)",
                "approximation": "laplace",
                "max_iter_predict": int(clf.max_iter_predict),
                "kernel": self.kernels_[f"classifier_{axis}"],
                "log_marginal_likelihood": _finite_or_none(clf.log_marginal_likelihood_value_),
            }
        meta: dict[str, Any] = {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "library_version": __version__,
            "features": {
                "names": list(FEATURES),
                "units": list(FEATURE_UNITS),
                "frame": "sensor",
                "definition": "quasi-steady contact wrench on the peg, in the F/T sensor frame, "
                "about the sensor origin, tared (pressing on the rim gives Fz > 0)",
            },
            "targets": {
                "names": ["dx", "dy"],
                "units": ["m", "m"],
                "definition": "peg position minus true hole position, base frame",
            },
            "n_train": int(self.n_train_),
            "random_state": int(self.random_state),
            "config": cfg.model_dump(mode="json"),
            "input_scaler": self.scaler_.to_json(),
            "target_scaler": {
                "mean": [float(v) for v in self.target_mean_],
                "scale": [float(v) for v in self.target_scale_],
            },
            "estimators": estimators,
            "arrays": {
                "file": ARRAYS_NPZ,
                "sha256": hashlib.sha256(npz_bytes).hexdigest(),
                "shapes": {k: list(np.shape(v)) for k, v in arrays.items()},
            },
        }
        meta["content_sha256"] = _content_hash(meta)
        _atomic_write(out / ARRAYS_NPZ, npz_bytes)
        _atomic_write(out / MODEL_JSON, (json.dumps(meta, indent=2, sort_keys=True, allow_nan=False) + "\n").encode())
        return out

    @classmethod
    def load(cls, model_dir: str | os.PathLike[str]) -> MisalignmentModel:
        """Load a model written by :meth:`save`, verifying it before use.

        Order: read model.json as JSON (never executable), check format and version,
        check ``content_sha256``, read arrays.npz and check its sha256, parse it with
        ``allow_pickle=False``, validate every field; then rebuild the estimators with
        the stored hyperparameters (``optimizer=None`` refit on the stored data, which is
        deterministic) and check that they reproduce the stored reference predictions.

        Raises:
            ModelError: missing directory or file, invalid JSON, foreign format, wrong
                version, a hash mismatch (edited or truncated file), an object array,
                malformed fields, or predictions that do not reproduce.
        """
        root = Path(model_dir)
        if not root.is_dir():
            raise ModelError(f"model directory not found: {root}")
        meta = _read_meta(root / MODEL_JSON)
        npz_path = root / ARRAYS_NPZ
        try:
            npz_bytes = npz_path.read_bytes()
        except FileNotFoundError:
            raise ModelError(f"model file missing: {npz_path}") from None
        except OSError as exc:
            raise ModelError(f"cannot read {npz_path}: {exc}") from None
        want = _get(meta, "arrays", "sha256")
        if hashlib.sha256(npz_bytes).hexdigest() != want:
            raise ModelError(
                f"{npz_path} does not match the sha256 recorded in model.json "
                "(the file was modified, truncated or replaced)"
            )
        arrays = _read_arrays(npz_path, npz_bytes)
        try:
            config = ModelConfig.model_validate(_get(meta, "config"))
        except ValidationError as exc:
            raise ModelError(f"model.json: invalid config: {exc.errors()[0]['msg']}") from None
        n = len(arrays["wrench"])
        if len(arrays["d"]) != n or _get(meta, "n_train") != n:
            raise ModelError(f"model.json: n_train {_get(meta, 'n_train')} does not match arrays.npz ({n} rows)")
        if _get(meta, "features", "names") != list(FEATURES):
            raise ModelError(f"model.json: features must be {list(FEATURES)}")
        scaler = Standardizer(
            mean=_float_vector(_get(meta, "input_scaler", "mean"), 6, "input_scaler.mean"),
            scale=_float_vector(_get(meta, "input_scaler", "scale"), 6, "input_scaler.scale", positive=True),
        )
        t_mean = _float_vector(_get(meta, "target_scaler", "mean"), 2, "target_scaler.mean")
        t_scale = _float_vector(_get(meta, "target_scaler", "scale"), 2, "target_scaler.scale", positive=True)
        kernels = {
            name: kernel_from_spec(_get(meta, "estimators", name, "kernel"), f"estimators.{name}")
            for name in ("regressor_x", "regressor_y", "classifier_x", "classifier_y")
        }
        random_state = _get(meta, "random_state")
        model = cls(config, random_state=int(random_state) if isinstance(random_state, int) else 0)
        try:
            with threadpool_limits(limits=1, user_api="blas"):  # as in fit: the same arithmetic
                model._set_fitted(arrays["wrench"], arrays["d"], scaler, t_mean, t_scale, kernels)
        except (ValueError, np.linalg.LinAlgError) as exc:
            raise ModelError(f"cannot rebuild the model from {root}: {exc}") from None
        model.fit_warnings_ = []
        model.fit_time_s_ = float("nan")
        got = model.predict(arrays["reference_wrench"])
        names = ("reference_d_mean", "reference_d_std", "reference_sign_prob")
        for name, value in zip(names, got):
            ref = arrays[name]
            if ref.shape != value.shape or not np.allclose(value, ref, rtol=_REFERENCE_RTOL, atol=_REFERENCE_ATOL):
                dev = float(np.max(np.abs(value - ref))) if ref.shape == value.shape else float("nan")
                raise ModelError(
                    f"the model rebuilt from {root} does not reproduce its stored {name} "
                    f"(max deviation {dev:.3g}): the model directory is inconsistent"
                )
        return model

    # ----------------------------------------------------------------- summary

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary: n_train, fit time, each estimator's fitted kernel."""
        self._require_fitted()
        return {
            "n_train": int(self.n_train_),
            "fit_time_s": _finite_or_none(getattr(self, "fit_time_s_", float("nan"))),
            "kernels": {name: spec["repr"] for name, spec in self.kernels_.items()},
        }


# --------------------------------------------------------------------------- helpers


_CONTROLLER: ThreadpoolController | None = None


def _blas_controller() -> ThreadpoolController:
    """The process's BLAS libraries, inspected once (the inspection takes milliseconds)."""
    global _CONTROLLER
    if _CONTROLLER is None:
        _CONTROLLER = ThreadpoolController()
    return _CONTROLLER


def _hyperopt_subsample(labels: NDArray[np.int64], size: int, rng: np.random.Generator) -> NDArray[np.intp]:
    """Sorted indices of a seeded subsample of at most ``size`` rows with both labels on each axis."""
    n = len(labels)
    if n <= size:
        return np.arange(n)
    idx = rng.choice(n, size, replace=False)
    for j in range(labels.shape[1]):
        for cls_ in (0, 1):
            if not (labels[idx, j] == cls_).any():
                # A class missing from the subsample (a rare side): swap in one of its trials.
                candidates = np.flatnonzero(labels[:, j] == cls_)
                idx[rng.integers(len(idx))] = rng.choice(candidates)
    return np.sort(np.unique(idx))


def _fit_classifier_kernel(
    z: NDArray[np.float64], labels: NDArray[np.int64], cfg: ModelConfig, rng: np.random.Generator
) -> Kernel:
    """Hyperparameters of a binary Laplace GPC: the best log marginal likelihood over the
    config's initial kernel and ``n_restarts_optimizer`` starts drawn log-uniformly in the bounds.

    The restarts are drawn here because scikit-learn 1.9's GaussianProcessClassifier draws
    them as exp(uniform(log bounds)) and uses that as log-parameters, so they land on the
    bounds instead of inside them.
    """
    start = _initial_kernel(cfg)
    best: GaussianProcessClassifier | None = None
    for k in range(1 + cfg.n_restarts_optimizer):
        kernel = start if k == 0 else start.clone_with_theta(rng.uniform(start.bounds[:, 0], start.bounds[:, 1]))
        gpc = GaussianProcessClassifier(kernel).fit(z, labels)
        if best is None or gpc.log_marginal_likelihood_value_ > best.log_marginal_likelihood_value_:
            best = gpc
    assert best is not None
    return best.base_estimator_.kernel_


def _laplace_mode_residual(clf: GaussianProcessClassifier) -> float:
    """|f - K (y - pi(f))| / max(|f|, 1) at the stored Laplace mode f (0 when converged)."""
    b = clf.base_estimator_
    f = b.f_cached
    k = b.kernel_(b.X_train_)
    return float(np.linalg.norm(f - k @ (b.y_train_ - b.pi_)) / max(np.linalg.norm(f), 1.0))


def _target_scaling(y: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    mean = y.mean(axis=0)
    std = y.std(axis=0)
    return mean, np.where(std > 0, std, 1.0)


def _inverse_lower(lower: NDArray[np.float64]) -> NDArray[np.float64]:
    """Inverse of a lower-triangular Cholesky factor (LAPACK dtrtri)."""
    inv, info = _lapack.dtrtri(lower, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"singular Cholesky factor (dtrtri info {info})")
    return np.tril(inv)


def _finite_or_none(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def _content_hash(meta: dict[str, Any]) -> str:
    body = {k: v for k, v in meta.items() if k != "content_sha256"}
    canonical = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)
    return hashlib.sha256(canonical.encode("ascii")).hexdigest()


def _atomic_write(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_bytes(data)
        os.replace(tmp, path)
    except OSError as exc:
        raise ModelError(f"cannot write {path}: {exc}") from None


def _read_meta(path: Path) -> dict[str, Any]:
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ModelError(f"model file missing: {path}") from None
    except OSError as exc:
        raise ModelError(f"cannot read {path}: {exc}") from None
    try:
        meta = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ModelError(f"{path} is not valid JSON (truncated or edited?): {exc}") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        fmt = meta.get("format") if isinstance(meta, dict) else None
        raise ModelError(f"{path} is not an insertkit model (format {fmt!r}, expected {FORMAT!r})")
    version = meta.get("version")
    if version != FORMAT_VERSION or isinstance(version, bool):
        raise ModelError(
            f"{path}: unsupported model format version {version!r}; this insertkit reads version {FORMAT_VERSION}"
        )
    stored = meta.get("content_sha256")
    if not isinstance(stored, str) or stored != _content_hash(meta):
        raise ModelError(f"{path} was modified after it was written (content_sha256 does not match its content)")
    return meta


def _read_arrays(path: Path, data: bytes) -> dict[str, NDArray[np.float64]]:
    out: dict[str, NDArray[np.float64]] = {}
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            missing = sorted(set(_ARRAY_SHAPES) - set(npz.files))
            if missing:
                raise ModelError(f"{path} lacks the array(s) {missing}")
            for key, shape in _ARRAY_SHAPES.items():
                try:
                    arr = npz[key]
                except ValueError as exc:  # an object array needs pickle: refused
                    raise ModelError(f"{path}: array {key!r} cannot be loaded without pickle ({exc}); refusing it") from None
                if arr.dtype != np.float64 or arr.ndim != len(shape) or any(
                    s is not None and s != a for s, a in zip(shape, arr.shape)
                ):
                    raise ModelError(
                        f"{path}: array {key!r} must be float64 with shape {shape}, got {arr.dtype} {arr.shape}"
                    )
                if not np.isfinite(arr).all():
                    raise ModelError(f"{path}: array {key!r} holds non-finite values")
                out[key] = arr
    except ModelError:
        raise
    except (zipfile.BadZipFile, OSError, EOFError, ValueError) as exc:
        raise ModelError(f"{path} is not a readable .npz file: {exc}") from None
    return out


def _get(meta: dict[str, Any], *keys: str) -> Any:
    cur: Any = meta
    for k in keys:
        if not isinstance(cur, dict) or k not in cur:
            raise ModelError(f"model.json: missing field {'.'.join(keys)}")
        cur = cur[k]
    return cur


def _float_vector(value: Any, n: int, where: str, *, positive: bool = False) -> NDArray[np.float64]:
    if not isinstance(value, list) or len(value) != n:
        raise ModelError(f"model.json: {where} must be a list of {n} numbers")
    if positive:
        return np.array([_positive(v, where) for v in value])
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value):
        raise ModelError(f"model.json: {where} must hold finite numbers")
    return np.array(value, dtype=np.float64)
