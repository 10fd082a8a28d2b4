"""Parallel, resumable collection: determinism, resume, SIGKILL and Ctrl-C safety."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from insertkit.config import Config
from insertkit.errors import ConfigError, DataError
from insertkit.learning.collection import CollectionInterrupted, collect, trial_rng, trial_seed
from insertkit.learning.dataset import journal_path, read_steady, read_trial

TESTS = Path(__file__).parent
sys.path.insert(0, str(TESTS))
import _collection_helpers as helpers  # noqa: E402

CFG = Config()


def _env(**extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(TESTS), env.get("PYTHONPATH", "")])
    env.update(extra)
    return env


def _assert_matches_trial_fn(path: Path, seed: int, n: int) -> None:
    """Every trial in the file is exactly what the trial function gives for its index."""
    data = read_steady(path)
    assert data.index.tolist() == list(range(n))
    for i in range(n):
        assert read_trial(path, i).same_as(helpers.fake_trial(data.config, seed, i)), i


def test_trial_seed_is_seedsequence_spawn_key() -> None:
    ss = np.random.SeedSequence(5, spawn_key=(3,))
    assert trial_seed(5, 3) == int(ss.generate_state(1, dtype=np.uint64)[0])
    assert len({trial_seed(5, i) for i in range(100)}) == 100
    assert trial_seed(5, 3) != trial_seed(6, 3)
    assert trial_rng(5, 3).random() == np.random.default_rng(trial_seed(5, 3)).random()


def test_worker_count_independence(tmp_path: Path) -> None:
    files = {}
    for w in (0, 1, 3):
        files[w] = tmp_path / f"w{w}.h5"
        res = collect(CFG, out=files[w], trials=14, workers=w, seed=4, trial_fn=helpers.fake_trial, progress=False)
        assert res.added == 14 and res.completed == 14 and res.workers == w
    for i in range(14):
        ref = read_trial(files[0], i)
        assert read_trial(files[1], i).same_as(ref) and read_trial(files[3], i).same_as(ref)
    _assert_matches_trial_fn(files[3], 4, 14)
    data = read_steady(files[3])
    assert data.seed == 4 and data.config.seed == 4 and data.config.exploration.trials == 14


def test_resume_adds_only_missing_trials(tmp_path: Path) -> None:
    p = tmp_path / "d.h5"
    first = collect(CFG, out=p, trials=5, workers=0, seed=2, trial_fn=helpers.fake_trial, progress=False)
    assert first.added == 5
    before = {i: read_trial(p, i) for i in range(5)}
    again = collect(CFG, out=p, trials=5, workers=0, seed=2, trial_fn=helpers.fake_trial, progress=False)
    assert again.added == 0 and again.skipped == 5
    more = collect(CFG, out=p, trials=9, workers=2, seed=2, trial_fn=helpers.fake_trial, progress=False)
    assert more.added == 4 and more.skipped == 5 and more.completed == 9
    assert all(read_trial(p, i).same_as(before[i]) for i in range(5))
    _assert_matches_trial_fn(p, 2, 9)


def test_resume_refuses_other_seed_or_config(tmp_path: Path) -> None:
    p = tmp_path / "d.h5"
    collect(CFG, out=p, trials=3, workers=0, seed=2, trial_fn=helpers.fake_trial, progress=False)
    with pytest.raises(DataError, match="seed 2, not 3"):
        collect(CFG, out=p, trials=3, workers=0, seed=3, trial_fn=helpers.fake_trial, progress=False)
    disc = CFG.with_updates(exploration={"region": "disc"})
    with pytest.raises(DataError, match="exploration.region: file 'square', now 'disc'"):
        collect(disc, out=p, trials=3, workers=0, seed=2, trial_fn=helpers.fake_trial, progress=False)
    res = collect(disc, out=p, trials=3, workers=0, seed=2, trial_fn=helpers.fake_trial, progress=False, overwrite=True)
    assert res.added == 3 and read_steady(p).config.exploration.region == "disc"


@pytest.mark.parametrize(
    "kw, match",
    [({"trials": 0}, "trials must be"), ({"workers": -1}, "workers must be"), ({"seed": -1}, "seed must be")],
)
def test_bad_arguments(tmp_path: Path, kw: dict, match: str) -> None:
    args = {"trials": 2, "workers": 0, "seed": 0, **kw}
    with pytest.raises(ConfigError, match=match):
        collect(CFG, out=tmp_path / "x.h5", trial_fn=helpers.fake_trial, progress=False, **args)
    assert not (tmp_path / "x.h5").exists()


def test_trial_fn_must_be_importable(tmp_path: Path) -> None:
    with pytest.raises(TypeError, match="module-level function"):
        collect(CFG, out=tmp_path / "x.h5", trials=2, workers=1, seed=0, trial_fn=lambda c, s, i: None, progress=False)


def test_failing_trial_keeps_finished_trials(tmp_path: Path) -> None:
    p = tmp_path / "d.h5"
    with pytest.raises(RuntimeError, match="trial 3 exploded"):
        collect(CFG, out=p, trials=6, workers=0, seed=1, trial_fn=helpers.failing_trial, progress=False)
    assert read_steady(p).index.tolist() == [0, 1, 2]
    with pytest.raises(RuntimeError, match="trial 3 exploded"):  # the same from a worker process
        collect(CFG, out=p, trials=6, workers=2, seed=1, trial_fn=helpers.failing_trial, progress=False)
    assert {0, 1, 2} <= set(read_steady(p).index.tolist())
    assert 3 not in read_steady(p).index.tolist()


# --------------------------------------------------------------------------- SIGKILL and Ctrl-C

_DRIVER = """
import sys
from insertkit.config import Config
from insertkit.learning.collection import collect
import _collection_helpers as h
collect(Config(), out=sys.argv[1], trials=int(sys.argv[2]), workers=2, seed=7, trial_fn=h.slow_trial, progress=False)
"""


def _journal_count(p: Path) -> int:
    j = journal_path(p)
    try:
        return sum(1 for q in j.iterdir() if q.name.startswith("trial_") and q.name.endswith(".h5"))
    except FileNotFoundError:
        return 0


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def _wait_dead(pids: list[int], timeout_s: float = 5.0) -> list[int]:
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        alive = [p for p in pids if _alive(p)]
        if not alive:
            return []
        time.sleep(0.05)
    return alive


@pytest.mark.slow
def test_sigkill_mid_run_keeps_finished_trials_and_resumes(tmp_path: Path) -> None:
    """kill -9 the collecting process several times at different moments, then finish."""
    p = tmp_path / "d.h5"
    n = 60
    pid_dir = tmp_path / "pids"
    pid_dir.mkdir()
    env = _env(INSERTKIT_TEST_PIDS=str(pid_dir))
    rng = np.random.default_rng(20260101)  # the kill moments are seeded too
    torn = 0
    for target in (0, 4, 17, 25):  # journal entries on disk before the kill (0: still starting up)
        proc = subprocess.Popen([sys.executable, "-c", _DRIVER, str(p), str(n)], env=env)
        start_count = _journal_count(p)
        t_end = time.monotonic() + 60
        if target == 0:
            time.sleep(0.3 + 0.3 * rng.random())
        else:
            while _journal_count(p) < start_count + target and proc.poll() is None and time.monotonic() < t_end:
                time.sleep(0.002)
            time.sleep(0.03 * rng.random())
        assert proc.poll() is None, "the collection finished before it could be killed"
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        # its workers notice and exit by themselves
        assert _wait_dead([int(q.name) for q in pid_dir.iterdir()]) == []
        if not p.exists():
            assert target == 0
            continue
        try:
            data = read_steady(p)
        except DataError as exc:  # the kill hit an HDF5 flush: the journal repairs it (below)
            assert "run the same `insertkit collect` command again" in str(exc)
            torn += 1
            continue
        on_disk = set(data.index.tolist())
        journal = {int(q.name[6:12]) for q in journal_path(p).glob("trial_*.h5")}
        # every finished trial is intact; at most the one being appended is only in the journal
        assert on_disk <= journal and len(journal - on_disk) <= 1
        for i in sorted(on_disk):
            assert read_trial(p, i).same_as(helpers.fake_trial(data.config, 7, i))
    # A kill inside an HDF5 flush tears the main file (reported, repaired below): with these
    # 40 ms trials the writer is busy ~20% of the time and about 1 in 60 such kills tears it.
    assert torn <= 2, f"{torn} of 4 kills left a torn main file"
    done = subprocess.run([sys.executable, "-c", _DRIVER, str(p), str(n)], env=env, check=False, timeout=120)
    assert done.returncode == 0
    _assert_matches_trial_fn(p, 7, n)  # exactly n trials, no duplicates, each one right
    assert not journal_path(p).exists() and not p.with_name("d.h5.lock").exists()


def test_ctrl_c_stops_cleanly_and_resumes(tmp_path: Path) -> None:
    p = tmp_path / "d.h5"
    driver = _DRIVER.replace(
        "collect(Config()",
        "from insertkit.learning.collection import CollectionInterrupted\ntry:\n    collect(Config()",
    ) + "except CollectionInterrupted as e:\n    print(e.completed, e.planned, str(e)); sys.exit(130)\n"
    proc = subprocess.Popen([sys.executable, "-c", driver, str(p), "80"], env=_env(), stdout=subprocess.PIPE, text=True)
    t_end = time.monotonic() + 60
    while _journal_count(p) < 6 and time.monotonic() < t_end:
        time.sleep(0.005)
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 130
    completed, planned, *_ = out.split()
    assert int(planned) == 80 and "run the same command again to resume" in out
    data = read_steady(p)  # closed cleanly: opens, and the journal is not dirty
    assert len(data) == int(completed) >= 6
    assert not (journal_path(p) / "dirty").exists()
    res = collect(CFG, out=p, trials=80, workers=2, seed=7, trial_fn=helpers.fake_trial, progress=False)
    assert res.skipped == int(completed) and res.completed == 80
    _assert_matches_trial_fn(p, 7, 80)


def test_interrupt_in_process_raises_collection_interrupted(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The flag path of Ctrl-C, in this process: raise SIGINT from inside the third trial."""
    calls = {"n": 0}

    def trial(config: Config, seed: int, index: int):  # noqa: ANN202
        calls["n"] += 1
        if calls["n"] == 3:
            os.kill(os.getpid(), signal.SIGINT)
        return helpers.fake_trial(config, seed, index)

    trial.__qualname__ = "trial"  # pretend to be importable: workers=0 never pickles it
    with pytest.raises(CollectionInterrupted) as info:
        collect(CFG, out=tmp_path / "d.h5", trials=10, workers=0, seed=0, trial_fn=trial, progress=False)
    assert isinstance(info.value, KeyboardInterrupt)
    assert info.value.completed == 3 and info.value.planned == 10
    assert read_steady(tmp_path / "d.h5").index.tolist() == [0, 1, 2]


def test_progress_bar_shows_rate(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    res = collect(CFG, out=tmp_path / "d.h5", trials=5, workers=0, seed=0, trial_fn=helpers.fake_trial, progress=True)
    assert res.added == 5
    err = capsys.readouterr().err
    assert "5/5" in err and "trials/min" in err
