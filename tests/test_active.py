"""Tests of insertkit.learning.active: batch layout, the space-filling design, the planner's choices
(on the synthetic crescent wrenches of tests/test_models.py, no physics), and a tiny active collection
on the simulator that resumes after an interruption to the same trials."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_models import crescent_dataset

from insertkit.config import Config
from insertkit.learning import collection as collection_mod
from insertkit.learning.active import (
    _farthest,
    active_batches,
    initial_aims,
    loo_sign_correct,
    plan_batch,
    sobol_aims,
    stratified_accuracy,
)
from insertkit.learning.collection import collect
from insertkit.learning.dataset import read_steady
from insertkit.learning.exploration import _collection_tour
from insertkit.learning.models import MisalignmentModel

R = 0.010


def _config(**exploration: object) -> Config:
    return Config().with_updates(
        exploration={"strategy": "active", **exploration},
        model={"n_restarts_optimizer": 0, "hyperopt_points": 40},
    )


def test_batches_cover_every_index_once() -> None:
    got = active_batches(23, 8, 4)
    assert [(r.start, r.stop) for r in got] == [(0, 8), (8, 12), (12, 16), (16, 20), (20, 23)]
    assert [(r.start, r.stop) for r in active_batches(5, 8, 4)] == [(0, 5)]
    with pytest.raises(ValueError):
        active_batches(10, 0, 4)


@pytest.mark.parametrize("region", ["square", "disc"])
def test_initial_design_is_seeded_and_inside_the_region(region: str) -> None:
    cfg = _config(region=region)
    a, b, c = initial_aims(cfg, 7, 8), initial_aims(cfg, 7, 8), initial_aims(cfg, 8, 8)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    r = cfg.exploration_radius_m
    assert (np.abs(a) <= r).all() if region == "square" else (np.linalg.norm(a, axis=1) <= r + 1e-12).all()
    # space filling: every quadrant holds two of the eight (a scrambled Sobol net of 2^3 points)
    quad = (a[:, 0] > 0).astype(int) * 2 + (a[:, 1] > 0)
    assert sorted(np.bincount(quad, minlength=4)) == [2, 2, 2, 2] if region == "square" else len(set(quad)) == 4


def test_farthest_is_maximin() -> None:
    cand = np.array([[0.0, 0.0], [1.0, 0.0], [5.0, 5.0], [4.0, 4.0]])
    got = _farthest(cand, np.array([[0.0, 0.1]]), 2)
    assert np.array_equal(got, [[5.0, 5.0], [4.0, 4.0]])  # (4, 4) is 1.4 from (5, 5), (1, 0) 1.0 from the tried aim


def test_the_planner_aims_at_the_axes_where_the_direction_turns_over() -> None:
    """With a model of 30 uniform trials the exploiting aims lie near d_x = 0 or d_y = 0 (where a sign
    call can go wrong), far more often than uniform aims would."""
    w, d, ins = crescent_dataset(30, seed=2)
    cfg = _config(active_candidates=512)
    plan = plan_batch(cfg, 3, 1, 8, d, w, ins)
    again = plan_batch(cfg, 3, 1, 8, d, w, ins)
    assert np.array_equal(plan.aims, again.aims)  # a function of (config, seed, batch, earlier trials)
    assert plan.accuracy is not None and plan.n_model == int((~ins).sum())
    assert np.all((plan.accuracy > 0.5) & (plan.accuracy <= 1.0))
    exploit = plan.aims[:6]  # the last 8 // 4 = 2 aims are the maximin ones
    near_axis = np.min(np.abs(exploit), axis=1) < 0.15 * R
    assert near_axis.mean() >= 0.5  # uniform aims: 1 - 0.85^2 = 28% of them
    assert (np.abs(plan.aims) <= R).all()
    tried = np.min(np.linalg.norm(plan.aims[:, None, :] - d[None, :, :], axis=2), axis=1)
    assert tried.min() > 0.0  # no aim repeats a trial


def test_the_planner_aims_in_mirrored_pairs_across_the_uncertain_axis() -> None:
    """Each exploiting pick is followed by its mirror image across one axis (that coordinate negated, the
    other kept): a matched contrast on either side of the sign boundary, close to the axis. No two picks
    of a batch coincide."""
    w, d, ins = crescent_dataset(30, seed=2)
    plan = plan_batch(_config(active_candidates=512), 3, 1, 8, d, w, ins)
    exploit = plan.aims[:6]
    gaps = []
    for a, b in zip(exploit[0::2], exploit[1::2], strict=True):
        same = np.isclose(a, b, rtol=0.0, atol=1e-15)
        flipped = np.isclose(a, -b, rtol=0.0, atol=1e-15) & (a != 0.0)
        assert (same[0] and flipped[1]) or (flipped[0] and same[1]), (a, b)
        gaps.append(abs(a[int(flipped[1])]))
    assert np.median(gaps) < 0.15 * R  # straddling the axis near it, where the sign call is uncertain
    assert len(np.unique(plan.aims, axis=0)) == len(plan.aims)
    odd = plan_batch(_config(active_candidates=512), 3, 1, 3, d, w, ins)  # 1 in 4 maximin: none; one pair + one
    assert odd.aims.shape == (3, 2) and np.isclose(np.abs(odd.aims[0]), np.abs(odd.aims[1])).all()


def test_the_estimate_is_stratified_by_the_distance_to_the_axis() -> None:
    """Trials wrong only within 0.02 R of the x axis, half of them: the estimate is 1 - 0.5 * (the region's
    share within 0.02 R), however many trials crowd that band; the y axis, all right, estimates 1."""
    cand = sobol_aims(4096, R, "square", np.random.SeedSequence(3))
    rng = np.random.default_rng(0)
    mag = np.array([0.01, 0.03, 0.04, 0.07, 0.08, 0.12, 0.15, 0.25, 0.3, *np.linspace(0.45, 1.0, 12)]) * R
    far = np.column_stack([mag[1:], mag[:-1]]) * rng.choice([-1, 1], (len(mag) - 1, 2))  # every stratum of y filled
    for n_band in (4, 40):  # the active trials crowd the band: the estimate does not move
        band = np.column_stack([rng.uniform(-0.02 * R, 0.02 * R, n_band), rng.uniform(-R, R, n_band)])
        d = np.vstack([far, band])
        ok = np.ones(d.shape, dtype=bool)
        ok[len(far) :: 2, 0] = False
        acc = stratified_accuracy(ok, d, cand, R)
        share = np.mean(np.abs(cand[:, 0]) < 0.02 * R)
        wrong_share = (~ok[len(far) :, 0]).mean()
        assert acc[0] == pytest.approx(1.0 - wrong_share * share, abs=1e-12) and acc[1] == 1.0
        assert 0.985 < acc[0] < 0.995
    # a stratum without trials counts as a coin flip: trials at 0.03 R (wrong) and 0.5 R (right) only, so
    # [0, 0.02), [0.05, 0.1), [0.1, 0.2) and [0.2, 0.4) R are at rate 1/2 and [0.02, 0.05) at 1
    d = np.array([[0.03 * R, 0.5 * R], [-0.03 * R, -0.5 * R], [0.5 * R, 0.5 * R], [-0.5 * R, 0.5 * R]])
    ok = np.array([[False, True], [False, True], [True, True], [True, True]])
    acc = stratified_accuracy(ok, d, cand, R)
    t = np.abs(cand[:, 0]) / R
    wrong = 0.5 * np.mean(t < 0.4) + 0.5 * np.mean((t >= 0.02) & (t < 0.05))
    assert acc[0] == pytest.approx(1.0 - wrong, abs=1e-12)
    # a space-filling start with no trial near the axes is not credited with the bands: below 0.99
    d = rng.uniform(0.3 * R, R, (12, 2)) * rng.choice([-1, 1], (12, 2))
    assert (stratified_accuracy(np.ones(d.shape, dtype=bool), d, cand, R) < 0.95).all()


def test_leave_one_out_calls_a_mislabelled_trial_wrong() -> None:
    """A trial whose label contradicts its wrench (its d_x sign flipped) is read wrong when it is left out,
    its well-labelled neighbours right."""
    w, d, ins = crescent_dataset(60, seed=5)
    w, d = w[~ins], d[~ins].copy()
    i = int(np.argmax(np.abs(d[:, 0])))  # far from the axis: its wrench says the sign clearly
    d[i, 0] = -d[i, 0]
    model = MisalignmentModel(_config().model, random_state=0).fit(w, d)
    ok = loo_sign_correct(model, w, d)
    assert not ok[i, 0]
    far = np.abs(d[:, 0]) > 0.3 * R
    far[i] = False
    assert ok[far, 0].mean() > 0.9


def test_too_few_contact_trials_fill_space_instead() -> None:
    w, d, ins = crescent_dataset(6, seed=4)
    plan = plan_batch(_config(), 3, 1, 4, d, w, ins)
    assert plan.accuracy is None and plan.n_model == 0 and plan.aims.shape == (4, 2)


def test_sobol_disc_aims_are_uniform_in_area() -> None:
    a = sobol_aims(4096, R, "disc", np.random.SeedSequence(1))
    r = np.linalg.norm(a, axis=1)
    assert abs(np.mean(r <= R / np.sqrt(2)) - 0.5) < 0.01  # half the area lies inside R / sqrt(2)


def test_robot_time_tour_runs_batch_after_batch() -> None:
    class Rec:
        def __init__(self, i: int, d: tuple[float, float]) -> None:
            self.index, self.d = i, np.array(d)

    cfg = _config(trials=6, active_initial_trials=3, active_batch_trials=3)
    recs = [Rec(i, (x, 0.0)) for i, x in enumerate([0.0, 9.0, 1.0, 0.5, 8.0, 2.0])]
    order = _collection_tour(cfg, recs)  # type: ignore[arg-type]
    assert sorted(order[:3]) == [0, 1, 2] and sorted(order[3:]) == [3, 4, 5]
    assert order[:3] == [0, 2, 1]  # the nearest-neighbour tour inside the first batch


@pytest.mark.slow
def test_tiny_active_collection_resumes_to_the_same_trials(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """14 simulated trials: 8 Sobol, 4 space-filling (too few for a model), 2 planned by the model; an
    interruption after 10 trials and a resume give the uninterrupted collection's aims and readings,
    the resume in a pool of two workers (the plan and the readings do not depend on the worker count)."""
    cfg = _config(trials=14)
    full = tmp_path / "full.h5"
    res = collect(cfg, out=full, workers=0, seed=5, progress=False)
    assert res.completed == 14 and res.estimated_accuracy is not None and res.stopped_at_accuracy is None
    a = read_steady(full)
    assert a.config.exploration.strategy == "active"
    assert np.allclose(a.d[:8], initial_aims(a.config, 5, 8))

    part = tmp_path / "part.h5"
    real_append = collection_mod.DatasetWriter.append
    calls = {"n": 0}

    def failing_append(self: object, rec: object) -> None:
        if calls["n"] == 10:
            raise RuntimeError("power cut")
        calls["n"] += 1
        real_append(self, rec)  # type: ignore[arg-type]

    monkeypatch.setattr(collection_mod.DatasetWriter, "append", failing_append)
    with pytest.raises(RuntimeError, match="power cut"):
        collect(cfg, out=part, workers=0, seed=5, progress=False)
    monkeypatch.setattr(collection_mod.DatasetWriter, "append", real_append)
    assert len(read_steady(part)) == 10
    again = collect(cfg, out=part, workers=2, seed=5, progress=False)
    assert again.added == 4 and again.skipped == 10
    b = read_steady(part)
    assert np.array_equal(a.d, b.d) and np.array_equal(a.wrench, b.wrench, equal_nan=True)


def test_stop_at_accuracy_stops_before_the_next_batch(tmp_path: Path) -> None:
    cfg = _config(trials=14, stop_at_accuracy=0.51)
    res = collect(cfg, out=tmp_path / "s.h5", workers=0, seed=5, progress=False)
    assert res.stopped_at_accuracy is not None and min(res.stopped_at_accuracy) >= 0.51
    assert res.completed == 12  # the first model (on 12 trials) already estimates >= 0.51
