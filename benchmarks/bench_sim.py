"""Speed of the simulated robot: simulated seconds per wall second.

Run: ``python benchmarks/bench_sim.py [--seconds S] [--repeats N]``

Each case resets the peg above the hole at a misalignment, pushes it onto the rim with the
stiffness controller (command 4.5 mm below the surface: ~9 N), and times ``S`` simulated
seconds of ``command`` + ``read`` ticks (what a controller does), on one core. Reported:
the median over repeats of simulated s per wall s (target: >= 10 in sustained
rim contact), and the per-tick cost. Also free space (hovering), a peg inside the hole
(wall contacts), the general foundation paths (a compliant wrist, a chamfered hole), and the
tight fit's two-point bore (a tilted peg in two-point contact).
One row per part file in ``parts/`` (sustained rim contact 0.6 R beyond the clearance and
chamfer). Prints a markdown table and the machine.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from pathlib import Path

from insertkit.config import Config, load_config
from insertkit.sim import MujocoRobot


def _one_core() -> None:
    try:  # keep the measurement on one core, as a data-collection worker runs
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    except (AttributeError, OSError):
        pass


def run_case(cfg: Config, d_mm: tuple[float, float], z_mm: float, seconds: float) -> tuple[float, float]:
    """Simulated seconds per wall second and per CPU second for one case (after a 0.2 s
    settle). The CPU figure is less disturbed by other processes on a shared machine."""
    robot = MujocoRobot(cfg, seed=0)
    target = (d_mm[0] * 1e-3, d_mm[1] * 1e-3, z_mm * 1e-3)
    robot.reset((target[0], target[1], 0.0005))
    robot.tare()
    for _ in range(int(0.2 / robot.control_period_s)):
        robot.command(target)
    n = int(round(seconds / robot.control_period_s))
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(n):
        robot.command(target)
        robot.read()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    sim = n * robot.control_period_s
    return sim / wall, sim / cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=3.0, help="simulated seconds per repeat")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--only-parts", action="store_true", help="only the rows of the part files")
    args = parser.parse_args()
    load0 = os.getloadavg()
    _one_core()
    base = Config()
    cases = [
        ("rim contact, dx = 2 mm", base, (2.0, 0.0), -4.5),
        ("rim contact, dx = 6 mm", base, (6.0, 0.0), -4.5),
        ("rim contact, dx = 14 mm", base, (14.0, 0.0), -4.5),
        ("rim contact, diagonal 10 mm", base, (7.07, 7.07), -4.5),
        ("free space (hover 4 mm)", base, (0.0, 0.0), 4.0),
        ("inside the hole (dx = 0.5 mm)", base, (0.5, 0.0), -7.0),
        ("8 substeps, rim dx = 6 mm", base.with_updates(sim={"substeps": 8}), (6.0, 0.0), -4.5),
        (
            "wrist 500 N*m/rad, rim dx = 6 mm",
            base.with_updates(robot={"rotational_stiffness_nm_per_rad": 500.0}),
            (6.0, 0.0),
            -4.5,
        ),
        ("hole chamfer 1 mm, rim dx = 6 mm", base.with_updates(geometry={"hole_chamfer_m": 0.001}), (6.0, 0.0), -4.5),
    ]
    # the tight fit's cell: the peg tilted 1.5 deg in a compliant grasp, pressed into the 8.04 mm bore
    # in two-point contact (its rim on the wall, the bore's top edge on its side; sim/contact/two_point_bore.py)
    cell = load_config(Path(__file__).resolve().parents[1] / "parts" / "cells" / "round_8mm_c0.02_chamfer0.5_compliant.toml")
    cases.append(("two-point bore, 8.04 mm cell, tilt 1.5 deg, 8 substeps",
                  cell.with_updates(robot={"grasp_tilt_deg": (0.0, 1.5)}), (0.0, 0.0), -3.0))  # fmt: skip
    # one row per shipped part file: sustained rim contact 0.6 R beyond clearance + chamfer
    parts_dir = Path(__file__).resolve().parents[1] / "parts"
    for path in sorted(parts_dir.glob("*.toml")):
        cfg = load_config(path)
        g = cfg.geometry
        m = (g.clearance_m + g.hole_chamfer_m + 0.6 * g.peg_radius_m) * 1e3
        cases.append((f"part {path.stem}, rim {m:.1f} mm", cfg, (m, 0.0), -4.5))
    if args.only_parts:
        cases = [c for c in cases if c[0].startswith("part ")]
    print(f"machine: {platform.platform()}, {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} CPUs (measured on one), python {platform.python_version()}")
    print(f"{args.repeats} repeats of {args.seconds:g} simulated s, 280 Hz, default 4 substeps\n")
    print("| case | sim s / wall s (median) | min | max | sim s / CPU s (median) | us per tick (wall) |")
    print("|---|---:|---:|---:|---:|---:|")
    rows = []
    for name, cfg, d, z in cases:
        seconds = args.seconds
        runs = [run_case(cfg, d, z, seconds) for _ in range(args.repeats)]
        rates = [r[0] for r in runs]
        med = statistics.median(rates)
        cpu = statistics.median(r[1] for r in runs)
        tick_us = 1e6 / (280.0 * med)
        print(
            f"| {name} | {med:.1f} | {min(rates):.1f} | {max(rates):.1f} | {cpu:.1f} | {tick_us:.0f} |",
            flush=True,
        )
        rows.append({"case": name, "sim s / wall s (median)": round(med, 1), "min": round(min(rates), 1),
                     "max": round(max(rates), 1), "sim s / CPU s (median)": round(cpu, 1), "us per tick (wall)": round(tick_us)})
    from _results import write_result

    write_result(
        "sim", rows, title="Simulation speed", load_at_start=load0, targets={"rim contact": "at least 10x real time"},
        notes=[f"{args.repeats} repeats of {args.seconds:g} simulated s per case, one core, 280 Hz, 4 substeps unless named; "
               "on a shared machine compare the CPU column."],
    )


if __name__ == "__main__":
    main()
