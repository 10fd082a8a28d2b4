"""Test doubles for collection and dataset tests: cheap, deterministic trial functions.

These are not the product (that is insertkit.learning.exploration.run_exploration_trial):
each one is a pure function of (config, seed, index), importable by spawned workers.
"""

from __future__ import annotations

import os
import time

import numpy as np

from insertkit.config import Config
from insertkit.learning.collection import trial_rng, trial_seed
from insertkit.learning.dataset import TrialRecord

REASONS = ("steady", "steady", "steady", "inserted", "timeout", "force_limit")


def fake_trial(config: Config, seed: int, index: int) -> TrialRecord:
    """A deterministic stand-in for an exploration trial (a few hundred ticks of fake data)."""
    rng = trial_rng(seed, index)
    r = config.exploration_radius_m
    d = rng.uniform(-r, r, 2)
    n = int(rng.integers(50, 400))
    t = np.arange(n) / config.robot.control_rate_hz
    reason = REASONS[int(rng.integers(len(REASONS)))]
    settled = reason == "steady"
    wrench = rng.normal(0.0, 1.0, (n, 6))
    wrench[:, 2] += 8.9
    return TrialRecord(
        index=index,
        seed=trial_seed(seed, index),
        d=d,
        steady_wrench=wrench[-20:].mean(axis=0) if settled else np.full(6, np.nan),
        inserted=reason == "inserted",
        settle_time_s=float(t[-1]) if settled else float("nan"),
        reason=reason,
        max_force_n=float(np.abs(wrench[:, :3]).max()),
        timeseries={
            "time_s": t,
            "commanded_position": rng.normal(0.0, 0.01, (n, 3)),
            "measured_position": rng.normal(0.0, 0.01, (n, 3)),
            "wrench": wrench,
            "phase": (np.arange(n) * 3 // max(n, 1)).astype(np.int8),
        },
    )


def slow_trial(config: Config, seed: int, index: int) -> TrialRecord:
    """fake_trial that takes about 40 ms and records the worker's pid in $INSERTKIT_TEST_PIDS."""
    pid_dir = os.environ.get("INSERTKIT_TEST_PIDS")
    if pid_dir:
        open(os.path.join(pid_dir, str(os.getpid())), "w").close()
    time.sleep(0.04)
    return fake_trial(config, seed, index)


def failing_trial(config: Config, seed: int, index: int) -> TrialRecord:
    """fake_trial that raises on trial 3 (a bug in a trial function)."""
    if index == 3:
        raise RuntimeError("trial 3 exploded")
    return fake_trial(config, seed, index)
