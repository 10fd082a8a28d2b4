"""Table II at scale: LfD+SL success rate over many trials per protocol, with Wilson intervals.

Uses the skill and model of a finished ``insertkit reproduce`` run:

    insertkit reproduce --out runs/full                      # 1200 exploration trials
    python benchmarks/bench_table2.py --run runs/full --trials 500 [--strategy sign regression]

Trial seeds are disjoint from reproduce's (a different master seed), so these are
new camera errors and hole positions.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import time
from pathlib import Path

from insertkit.config import Config
from insertkit.evaluation.protocols import run_protocol


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", type=Path, required=True, help="output folder of `insertkit reproduce`")
    ap.add_argument("--trials", type=int, default=500)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--strategy", nargs="+", default=["sign"], choices=["sign", "regression"])
    ap.add_argument("--protocol", nargs="+", default=["error-added", "moving-hole"])
    args = ap.parse_args()
    rows = []
    t_all = time.perf_counter()
    for protocol in args.protocol:
        for strategy in args.strategy:
            cfg = Config().with_updates(insertion={"strategy": strategy})
            t = time.perf_counter()
            doc = run_protocol(cfg, model_dir=args.run / "model", skill_path=args.run / "skill.json", protocol=protocol,
                               controller="lfd+sl", trials=args.trials, seed=args.seed, workers=args.workers)
            lo, hi = doc["success_rate_ci95"]
            rows.append((protocol, strategy, doc, lo, hi, time.perf_counter() - t))
            print(f"{protocol} {strategy}: {doc['successes']}/{doc['trials']} ({time.perf_counter() - t:.0f} s)", flush=True)
    print(f"\ncommand: python benchmarks/bench_table2.py --run {args.run} --trials {args.trials} --workers {args.workers} "
          f"--seed {args.seed} --strategy {' '.join(args.strategy)}")
    print(f"machine: {platform.platform()}, {os.cpu_count()} cores, Python {platform.python_version()}; "
          f"{datetime.date.today()}; total {(time.perf_counter() - t_all) / 60:.1f} min\n")
    print("| protocol | LfD+SL step | successes | 95% Wilson CI | attempts mean / max | robot time s median / max | max \\|F\\| N | failures | wall s |")
    print("|---|---|---|---|---|---|---|---|---|")
    for protocol, strategy, doc, lo, hi, wall in rows:
        fails = ", ".join(f"{k} {v}" for k, v in doc["reasons"].items() if k != "inserted") or "none"
        print(f"| {protocol} | {strategy} | {doc['successes']}/{doc['trials']} | {100 * lo:.1f}-{100 * hi:.1f}% | "
              f"{doc['attempts']['mean']:.2f} / {doc['attempts']['max']} | {doc['robot_time_s']['median']:.1f} / "
              f"{doc['robot_time_s']['max']:.1f} | {doc['max_force_n']:.1f} | {fails} | {wall:.0f} |")


if __name__ == "__main__":
    main()
