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
from insertkit.learning.active import _farthest, active_batches, initial_aims, plan_batch, sobol_aims
from insertkit.learning.collection import collect
from insertkit.learning.dataset import read_steady
from insertkit.learning.exploration import _collection_tour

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
