"""Tests of insertkit.evaluation.exploration_curves: uniform and active curves on the same held-out trials."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from insertkit.config import Config
from insertkit.evaluation.exploration_curves import compare_exploration
from insertkit.evaluation.figures import exploration_curves_figure
from insertkit.learning.collection import collect
from insertkit.learning.dataset import read_steady


@pytest.mark.slow
def test_curves_share_the_held_out_trials_beyond_the_active_collection(tmp_path: Path) -> None:
    cfg = Config().with_updates(model={"n_restarts_optimizer": 0, "hyperopt_points": 40})
    uniform = tmp_path / "u.h5"
    collect(cfg, out=uniform, trials=34, workers=0, seed=3, progress=False)
    doc = compare_exploration(cfg, uniform, active_path=tmp_path / "a.h5", trials=12, seed=3)
    assert doc["n_trials"] == [8, 12]
    u = read_steady(uniform)
    assert doc["n_test"] == int(((u.index >= 12) & ~u.inserted & np.isfinite(u.wrench).all(axis=1)).sum())
    for name in ("uniform", "active"):
        assert doc[name]["accuracy_x"][0] is None  # 8 trials: fewer than a model needs
        assert 0.5 <= doc[name]["accuracy_x"][1] <= 1.0 and 0.5 <= doc[name]["accuracy_y"][1] <= 1.0
    assert doc["active"]["robot_time_s"] > 0 and doc["uniform"]["robot_time_s"] is None  # 34 held, not a prefix
    assert read_steady(tmp_path / "a.h5").config.exploration.strategy == "active"
    fig = exploration_curves_figure(doc)
    assert len(fig.axes) == 2 and len(fig.axes[0].lines) == 3  # uniform, active, the 0.99 line
