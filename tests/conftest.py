"""Shared fixtures: a small but real trained pipeline (demonstration, DMP, data, GP model)."""

from __future__ import annotations

import fcntl
import os
import shutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

os.environ.setdefault("MPLBACKEND", "Agg")


def _shared_demo_and_data(tmp_path_factory, cfg) -> Path:
    """The demonstration and the 120 exploration trials of :func:`pipeline`, recorded once per run: the
    pytest-xdist workers of one run share a temporary folder, and the first worker to get there
    records them while the others wait on the lock."""
    from insertkit.evaluation.pipeline import collect_exploration, demonstrate

    base = tmp_path_factory.getbasetemp()
    root = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    shared = root / "pipeline-demo-and-data"
    with open(root / "pipeline-demo-and-data.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (shared / "complete").exists():
            shared.mkdir(exist_ok=True)
            demonstrate(cfg, path=shared / "demo.csv", seed=0)
            collect_exploration(cfg, path=shared / "data.h5", trials=120, workers=2, seed=0)
            (shared / "complete").touch()
    return shared


@pytest.fixture(scope="session")
def pipeline(tmp_path_factory):
    """Scripted demo -> DMP -> 120 exploration trials -> GP model, on the simulated robot.

    The recorded demonstration and trials are copied from :func:`_shared_demo_and_data`; build_pipeline
    reads the demonstration, finds the dataset complete and fits the skill and the model in this
    worker's own folder (no worker rewrites a file another one reads)."""
    from insertkit.config import Config
    from insertkit.evaluation.pipeline import build_pipeline

    cfg = Config()
    shared = _shared_demo_and_data(tmp_path_factory, cfg)
    d = tmp_path_factory.mktemp("pipeline")
    for name in ("demo.csv", "data.h5"):
        shutil.copy2(shared / name, d / name)
    art = build_pipeline(cfg, out_dir=d, exploration_trials=120, workers=2, seed=0)
    return SimpleNamespace(
        config=cfg, dir=d, demo=art.demo, skill=art.skill, skill_path=art.skill_path,
        data_path=art.data_path, model=art.model, model_dir=art.model_dir, rng=np.random.default_rng(0),
    )


def pytest_collection_modifyitems(config, items):
    """The tests marked ``slow`` run first (in their collected order, the rest after them in theirs): under
    pytest-xdist a long test handed out last keeps one worker busy while the other has nothing left to do."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
