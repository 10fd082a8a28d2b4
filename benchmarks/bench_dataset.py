"""Benchmark: dataset write/read speed, and a SIGKILL stress test of crash safety.

    .venv/bin/python benchmarks/bench_dataset.py                    # speed + 50 kills
    .venv/bin/python benchmarks/bench_dataset.py --kills 200 --trial-ms 0

Speed: append time per trial (journal + main file + flush) and read_steady of 1200 trials.

Kill stress: a collection (2 workers, the cheap test-double trial of tests/_collection_helpers.py
sleeping ``--trial-ms``) is started and killed with SIGKILL at a random moment, ``--kills``
times in a row on the same file. After each kill it records whether the main file opened with
every finished trial intact ("clean"), or was reported torn (a kill inside an HDF5 flush), and
checks each readable trial against the trial function. At the end the collection is rerun to
completion and must hold exactly N trials, each bit-for-bit what the trial function gives.
With ``--trial-ms 0`` the writer is busy most of the time: the worst case for tearing.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from _collection_helpers import fake_trial  # noqa: E402

from insertkit.config import Config  # noqa: E402
from insertkit.errors import DataError  # noqa: E402
from insertkit.learning.dataset import DatasetWriter, TrialRecord, journal_path, read_steady, read_trial  # noqa: E402

DRIVER = """
import os, sys, time
import _collection_helpers as h
from insertkit.config import Config
from insertkit.learning.collection import collect
collect(Config(), out=sys.argv[1], trials=int(sys.argv[2]), workers=2, seed=7, trial_fn=h.{fn}, progress=False)
"""


def bench_speed(tmp: Path) -> None:
    cfg = Config()
    base = fake_trial(cfg, 0, 0)
    n_rows = 800  # about 2.9 s at 280 Hz, a typical exploration trial
    ts = {k: np.resize(v, (n_rows, *v.shape[1:])) for k, v in base.timeseries.items()}
    for journal in (True, False):
        p = tmp / f"speed_{journal}.h5"
        times = []
        with DatasetWriter(p, config=cfg, seed=0, planned_trials=1200, journal=journal) as w:
            for i in range(1200):
                rec = TrialRecord(i, i, base.d, base.steady_wrench, False, 1.0, "steady", 9.0, ts)
                t0 = time.perf_counter()
                w.append(rec)
                times.append(time.perf_counter() - t0)
        print(
            f"append ({'with' if journal else 'without'} journal, {n_rows} rows): median {1e3 * np.median(times):.2f} ms, "
            f"p99 {1e3 * np.percentile(times, 99):.2f} ms; file {p.stat().st_size / 1e6:.1f} MB"
        )
    reads = []
    for _ in range(5):
        t0 = time.perf_counter()
        data = read_steady(p)
        reads.append(time.perf_counter() - t0)
    print(f"read_steady of {len(data)} trials: median {1e3 * np.median(reads):.1f} ms (5 repeats)")


def _journal_count(p: Path) -> int:
    try:
        return sum(1 for q in journal_path(p).iterdir() if q.name.startswith("trial_") and q.name.endswith(".h5"))
    except FileNotFoundError:
        return 0


def kill_stress(tmp: Path, kills: int, trial_ms: float, n: int, seed: int, max_delay_s: float) -> None:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "tests"), str(tmp), os.environ.get("PYTHONPATH", "")]))
    fn = "fake_trial"
    if trial_ms > 0:
        (tmp / "_bench_slow.py").write_text(
            "import time\nfrom _collection_helpers import fake_trial\n"
            f"def slow(c, s, i):\n    time.sleep({trial_ms / 1000.0})\n    return fake_trial(c, s, i)\n"
        )
        driver = DRIVER.replace("import _collection_helpers as h", "import _bench_slow as h").format(fn="slow")
    else:
        driver = DRIVER.format(fn=fn)
    p = tmp / "stress.h5"
    rng = np.random.default_rng(seed)
    clean = torn = missing = finished = 0
    checked: set[int] = set()
    cfg = Config().with_updates(seed=7, exploration={"trials": n})
    t_start = time.perf_counter()
    for k in range(kills):
        # stderr to a file: after each kill the orphaned resource tracker warns about the
        # semaphores it cleans up, which is expected
        with open(tmp / "driver.err", "w") as err:
            proc = subprocess.Popen([sys.executable, "-c", driver, str(p), str(n)], env=env, stderr=err)
            # kill at a random moment after the first new trial reached the journal
            count0, t_end = _journal_count(p), time.monotonic() + 30
            while _journal_count(p) == count0 and proc.poll() is None and time.monotonic() < t_end:
                time.sleep(0.002)
            time.sleep(rng.random() * max_delay_s)
        if proc.poll() is not None:
            finished += 1
            print((tmp / "driver.err").read_text()[-2000:])
            break
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        if not p.exists():
            missing += 1
            continue
        try:
            data = read_steady(p)
        except DataError as exc:
            torn += 1
            print(f"kill {k + 1}: torn: {str(exc)[:150]}")
            continue
        # read_steady checked every trial's structure (the journal is dirty); the new ones in full
        for i in sorted(set(data.index.tolist()) - checked):
            assert read_trial(p, i).same_as(fake_trial(cfg, 7, i)), f"trial {i} differs after kill {k + 1}"
        checked |= set(data.index.tolist())
        clean += 1
    time.sleep(0.5)  # orphaned workers exit within 0.2 s
    # Resume to a count just past the highest index on disk (gaps are trials killed in flight).
    with DatasetWriter(p, config=cfg, seed=7, planned_trials=n) as w:  # repairs a torn file
        n = max(w.completed_indices(), default=0) + 11
    cfg = Config().with_updates(seed=7, exploration={"trials": n})
    done = subprocess.run([sys.executable, "-c", driver, str(p), str(n)], env=env, check=True)
    data = read_steady(p)
    assert done.returncode == 0 and data.index.tolist() == list(range(n)), "not exactly N trials after resume"
    for i in range(n):
        assert read_trial(p, i).same_as(fake_trial(cfg, 7, i)), f"trial {i} differs after the final resume"
    assert not journal_path(p).exists()
    print(
        f"kill stress ({trial_ms:g} ms trials): {kills} kills in {time.perf_counter() - t_start:.0f} s: "
        f"{clean} left a clean file with every finished trial intact, {torn} a torn file (reported, then "
        f"repaired), {missing} no file yet, {finished} finished before the kill; final resume: exactly {n} "
        "trials, all bit-for-bit equal to the trial function"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kills", type=int, default=50)
    ap.add_argument("--trial-ms", type=float, default=40.0, help="sleep per test-double trial (0: writer-bound)")
    ap.add_argument("--trials", type=int, default=1_000_000, help="N of the killed runs (large: they never finish)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--max-delay", type=float, default=1.0, help="kill up to this long after the first new trial (s)")
    ap.add_argument("--no-speed", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        if not args.no_speed:
            bench_speed(Path(tmp))
        if args.kills:
            kill_stress(Path(tmp), args.kills, args.trial_ms, args.trials, args.seed, args.max_delay)


if __name__ == "__main__":
    main()
