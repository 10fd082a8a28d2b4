"""Tight fits as a real arm meets them: friction, wedging and jamming in the bore.

Run: ``nice -n 10 python benchmarks/bench_tight_fit.py [--target-trials 1000] [--grid-trials 40]
[--baseline-trials 200] [--workers 2] [--seed 0] [--json benchmarks/results/bench_tight_fit.json]``

The simulated point robot with a compliant wrist and the two-point bore contact
(``sim.bore_contact = "two_point"``, sim/contact/two_point_bore.py), the final descent of an insertion
(:func:`insertkit.control.motion.descent.run_descent`, the accommodation controller, the safety supervisor,
the jam monitor of control/safety/jam.py) from the hover height above the aim. Each trial draws, from its
own seed (``insertkit.seeding.trial_rng``: results do not depend on the worker count):

* the grasp tilt, uniform in [-T, T] deg about x and about y (``robot.grasp_tilt_deg``);
* the Coulomb friction, uniform in [mu_lo, mu_hi]: steel on steel and steel on aluminium, dry,
  0.16-0.6 (Machinery's Handbook, 30th ed., "Coefficients of friction": steel on steel dry static
  0.74 / sliding 0.57, lubricated 0.16; Marks' Standard Handbook for Mechanical Engineers, 11th ed.,
  Table 3.2.1: hard steel on hard steel 0.42-0.78 dry, 0.029-0.12 greased); the 8.04 mm target's
  range is 0.16-0.47;
* the aim's error after the corrective loop, uniform in a disc: 0.35 mm for a chamfered hole
  (70% of the 0.5 mm lead-in: the chamfer captures it) and the radial clearance for a sharp one
  (the peg must be over the bore to enter it; beyond it the peg rests on the rim, the loop's job);
* the sensor's noise and bias as the config has them (seeded).

Parts: round 8 mm pegs with 0.02, 0.035 and 0.05 mm radial clearance, sharp and with a 0.5 mm
hole chamfer, each with and without the jam recovery (``jam.enabled``). The target: the 8.04 mm
hole (parts/cells/round_8mm_c0.02_chamfer0.5_compliant.toml), grasp tilt +-1.5 deg, friction 0.16-0.47, >= 99.5%
of 1000 trials inserted with no contact force at or over 30 N (the true contact force, every physics
substep, ``track_substep_peak``). Then the tilt at which a straight insertion stops (no recovery,
no lateral error, tilt about y only, bisection to 0.02 deg) against Whitney's wedging tilt
(insertkit.sim.contact.whitney.wedging_tilt) for the target part at mu 0.16, 0.3, 0.47, and the
simulation's speed in the bore (simulated s per CPU s, one core).

What the trials above are not: the learning loop's attempts before the final descent (their camera
error, the reading and the correction steps) are not run there; the aim error stands for what they
leave. ``--loop-trials N`` runs the whole loop instead: the pipeline (demonstration, DMP,
``--loop-exploration-trials`` exploration trials, the GP model) on the target's cell with the grasp
tilt (+-1.5 deg about x and y, redrawn every trial) and the friction (0.16-0.47) drawn per trial by
``[variability]`` (:data:`LOOP_VARIABILITY`), then N LfD+SL trials of the paper's "error-added"
protocol (camera error uniform in [-R, R]^2), each with the true contact force tracked over every
physics substep (``--target-trials 0 --baseline-trials 0 --skip-grid --skip-stopping-tilt
--loop-trials 1000 --json benchmarks/results/bench_tight_fit_loop.json``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from insertkit.config import Config, load_config
from insertkit.evaluation.protocols import wilson_interval
from insertkit.seeding import trial_rng
from insertkit.sim.contact.whitney import clearance_ratio, wedging_tilt

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from _machine import cpu_name  # noqa: E402

TARGET_PART = ROOT / "parts" / "cells" / "round_8mm_c0.02_chamfer0.5_compliant.toml"


def part_config(radial_clearance_m: float, chamfer_m: float, *, jam: bool) -> Config:
    """The target part's cell (its file) with another clearance and chamfer."""
    base = load_config(TARGET_PART)
    return base.with_updates(
        geometry={"hole_diameter_m": base.geometry.peg_diameter_m + 2.0 * radial_clearance_m, "hole_chamfer_m": chamfer_m},
        jam={"enabled": jam},
    )


def one_trial(job: tuple[Config, int, int, float, tuple[float, float]]) -> dict[str, Any]:
    """One final descent (see the module docstring); returns its outcome."""
    from insertkit.control.motion.descent import run_descent
    from insertkit.sim.mujoco_robot import MujocoRobot

    cfg, seed, index, tilt_deg, mu_range = job
    rng = trial_rng(seed, index)
    tilt = rng.uniform(-tilt_deg, tilt_deg, size=2)
    mu = float(rng.uniform(*mu_range))
    g = cfg.geometry
    radius = 0.35e-3 if g.hole_chamfer_m > 0 else g.clearance_m
    r, phi = radius * math.sqrt(rng.uniform()), rng.uniform(0, 2 * math.pi)
    aim = np.array(g.hole_xy_m) + r * np.array([math.cos(phi), math.sin(phi)])
    c = cfg.with_updates(robot={"grasp_tilt_deg": (float(tilt[0]), float(tilt[1]))}, sim={"contact": {**cfg.sim.contact.model_dump(), "friction": mu}})
    robot = MujocoRobot(c, seed=int(rng.integers(2**31)))
    robot.reset((aim[0], aim[1], c.descent.hover_height_m))
    robot.tare()
    robot.track_substep_peak()
    c0 = time.process_time()
    res = run_descent(robot, c, target_xy=aim)
    cpu = time.process_time() - c0
    return {
        "index": index, "tilt_deg": [float(v) for v in tilt], "mu": mu, "aim_error_mm": r * 1e3,
        "inserted": bool(res.inserted), "reason": str(res.reason), "time_s": float(res.duration_s),
        "peak_force_n": float(robot.substep_peak_force_n), "max_sensor_force_n": float(res.max_force_n),
        "recoveries": int(res.recoveries), "recovery_s": float(res.recovery_s), "cpu_s": cpu,
    }  # fmt: skip


def run_set(cfg: Config, n: int, *, seed: int, tilt_deg: float, mu_range: tuple[float, float], workers: int,
            label: str) -> dict[str, Any]:
    """``n`` trials; the summary (success with its Wilson interval, times, forces, outcomes)."""
    jobs = [(cfg, seed, i, tilt_deg, mu_range) for i in range(n)]
    t0 = time.perf_counter()
    rows: list[dict[str, Any]] = []
    with ProcessPoolExecutor(max_workers=workers) as ex:
        for k, row in enumerate(ex.map(one_trial, jobs, chunksize=4)):
            rows.append(row)
            if (k + 1) % max(1, n // 10) == 0:
                el = time.perf_counter() - t0
                print(f"  {label}: {k + 1}/{n} ({el:.0f} s, ETA {el / (k + 1) * (n - k - 1):.0f} s)", flush=True)
    ok = sum(r["inserted"] for r in rows)
    lo, hi = wilson_interval(ok, n)
    reasons: dict[str, int] = {}
    for r in rows:
        reasons[r["reason"]] = reasons.get(r["reason"], 0) + 1
    times = [r["time_s"] for r in rows if r["inserted"]]
    sim_s = sum(r["time_s"] for r in rows)
    cpu_s = sum(r["cpu_s"] for r in rows)
    return {
        "label": label, "trials": n, "inserted": ok, "wilson95": [lo, hi], "reasons": reasons,
        "time_median_s": statistics.median(times) if times else None, "time_max_s": max(times) if times else None,
        "peak_force_max_n": max(r["peak_force_n"] for r in rows),
        "peak_force_median_n": statistics.median(r["peak_force_n"] for r in rows),
        "trials_at_or_over_30n": sum(r["peak_force_n"] >= 30.0 for r in rows),
        "recoveries_mean": statistics.fmean(r["recoveries"] for r in rows),
        "recovery_s_median_of_recovered": statistics.median([r["recovery_s"] for r in rows if r["recoveries"]] or [0.0]),
        "sim_s_per_cpu_s": sim_s / cpu_s if cpu_s > 0 else None,
        "inserted_by_mu": _by_mu(rows, mu_range),
        "failures": [r for r in rows if not r["inserted"]][:20],
        # every trial, compactly: what another setting's run is compared with trial by trial
        "per_trial": [[r["index"], r["reason"], r["recoveries"], round(r["peak_force_n"], 2)] for r in rows],
    }  # fmt: skip


def _by_mu(rows: list[dict[str, Any]], mu_range: tuple[float, float]) -> list[dict[str, Any]]:
    """Success in three equal bands of the friction range: friction changes the outcome."""
    edges = np.linspace(mu_range[0], mu_range[1], 4)
    out = []
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        band = [r for r in rows if lo <= r["mu"] < hi or (hi == edges[-1] and r["mu"] == hi)]
        out.append({"mu": [float(lo), float(hi)], "trials": len(band), "inserted": sum(r["inserted"] for r in band),
                    "recoveries_mean": statistics.fmean(r["recoveries"] for r in band) if band else None})
    return out


def _stops(job: tuple[Config, float, float]) -> bool:
    """A straight insertion (no recovery, no lateral error) with the grasp tilted ``tilt`` deg about y stops."""
    from insertkit.control.motion.descent import run_descent
    from insertkit.sim.mujoco_robot import MujocoRobot

    cfg, tilt, mu = job
    c = cfg.with_updates(robot={"grasp_tilt_deg": (0.0, tilt)}, jam={"enabled": False},
                         sim={"contact": {**cfg.sim.contact.model_dump(), "friction": mu}},
                         sensor={"noise_force_n": 0.0, "noise_torque_nm": 0.0})
    robot = MujocoRobot(c, seed=0)
    robot.reset((0.0, 0.0, c.descent.hover_height_m))
    robot.tare()
    return not run_descent(robot, c, target_xy=(0.0, 0.0), max_duration_s=6.0).inserted


def stopping_tilt(cfg: Config, mu: float, *, lo: float = 0.05, hi: float = 4.0, tol: float = 0.02) -> float | None:
    """Bisection for the smallest tilt (deg) at which the straight insertion stops; None if it
    never stops below ``hi``."""
    if not _stops((cfg, hi, mu)):
        return None
    if _stops((cfg, lo, mu)):
        return lo
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if _stops((cfg, mid, mu)):
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def bore_speed(cfg: Config) -> float:
    """Simulated s per CPU s with the peg in two-point contact (one core), median of three."""
    from insertkit.sim.mujoco_robot import MujocoRobot

    c = cfg.with_updates(robot={"grasp_tilt_deg": (0.0, 1.5)})
    out = []
    for _ in range(3):
        robot = MujocoRobot(c, seed=0)
        robot.reset((0.0, 0.0, -1e-3))
        z, n = -1e-3, 560
        c0 = time.process_time()
        for _ in range(n):
            z -= 0.002 * robot.control_period_s
            robot.command((0.0, 0.0, z))
            robot.read()
        out.append(n * robot.control_period_s / (time.process_time() - c0))
    return statistics.median(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--target-trials", type=int, default=1000)
    parser.add_argument("--baseline-trials", type=int, default=200, help="the target without the recovery")
    parser.add_argument("--grid-trials", type=int, default=40, help="per tight part, with and without the recovery")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-recoveries", type=int, default=None, help="jam.max_recoveries (default: the config's)")
    parser.add_argument("--skip-grid", action="store_true")
    parser.add_argument("--skip-stopping-tilt", action="store_true")
    parser.add_argument("--loop-trials", type=int, default=0, help="the whole loop, error-added trials (0: not run)")
    parser.add_argument("--loop-exploration-trials", type=int, default=200)
    parser.add_argument("--loop-work", type=Path, default=None, help="the loop's pipeline files (default: a temporary dir)")
    parser.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "bench_tight_fit.json")
    args = parser.parse_args()
    t0, c0 = time.perf_counter(), os.times()
    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=ROOT).stdout.strip()
    out: dict[str, Any] = {
        "benchmark": "bench_tight_fit",
        "command": "nice -n 10 python " + " ".join([str(Path(sys.argv[0]))] + sys.argv[1:]),
        "machine": {"cpu": cpu_name(), "cores": os.cpu_count(), "load_average": list(os.getloadavg())},
        "commit": commit,
        "results": {},
    }
    res = out["results"]
    print(f"machine: {cpu_name()}; load {os.getloadavg()[0]:.1f}; {args.workers} workers; seed {args.seed}", flush=True)
    target = load_config(TARGET_PART)
    if args.max_recoveries is not None:
        target = target.with_updates(jam={"max_recoveries": args.max_recoveries})
    res["bore_speed_sim_s_per_cpu_s"] = bore_speed(target)
    print(f"bore speed (two-point contact, one core): {res['bore_speed_sim_s_per_cpu_s']:.1f} sim s per CPU s", flush=True)


    def save() -> None:  # after every set, so that a cut-short run keeps what it measured
        c1 = os.times()
        out["wall_s"] = time.perf_counter() - t0
        out["cpu_s"] = (c1.user + c1.system + c1.children_user + c1.children_system) - (
            c0.user + c0.system + c0.children_user + c0.children_system)
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=2) + "\n")

    if args.target_trials:
        res["target"] = run_set(target, args.target_trials, seed=args.seed, tilt_deg=1.5, mu_range=(0.16, 0.47),
                                workers=args.workers, label="8.04 mm, recovery")
        _print(res["target"])
        save()
    if args.baseline_trials:
        res["target_no_recovery"] = run_set(target.with_updates(jam={"enabled": False}), args.baseline_trials,
                                            seed=args.seed, tilt_deg=1.5, mu_range=(0.16, 0.47), workers=args.workers,
                                            label="8.04 mm, no recovery")
        _print(res["target_no_recovery"])
        save()
    g = target.geometry
    c = clearance_ratio(g.hole_diameter_m, g.peg_diameter_m)
    res["stopping_tilt"] = []
    for mu in () if args.skip_stopping_tilt else (0.16, 0.3, 0.47):
        tw = wedging_tilt(c, mu)
        st = stopping_tilt(target, mu)
        row = {"mu": mu, "clearance_ratio": c, "whitney_wedging_tilt_deg": None if tw is None else math.degrees(tw),
               "small_angle_c_over_mu_deg": math.degrees(c / mu), "straight_insertion_stops_from_deg": st}
        res["stopping_tilt"].append(row)
        print(f"mu {mu}: a straight insertion stops from {st} deg; Whitney's wedging tilt "
              f"{row['whitney_wedging_tilt_deg']:.3f} deg (c/mu {row['small_angle_c_over_mu_deg']:.3f})", flush=True)
    save()
    if args.loop_trials:
        import tempfile

        with tempfile.TemporaryDirectory(prefix="tight_loop_") as tmp:
            work = args.loop_work if args.loop_work is not None else Path(tmp)
            res["loop"] = run_loop(args.loop_trials, exploration_trials=args.loop_exploration_trials, seed=args.seed,
                                   workers=args.workers, work_dir=work)
        r = res["loop"]
        print(f"{r['label']}: {r['inserted']}/{r['trials']} (Wilson {r['wilson95'][0]:.3f}-{r['wilson95'][1]:.3f}); "
              f"{r['reasons']}; attempts mean {r['attempts_mean']:.2f}; robot time median {r['robot_time_median_s']:.2f} s; "
              f"jam recoveries in {r['trials_with_jam_recovery']} trials; true peak |F| median/max "
              f"{r['peak_force_median_n']:.2f}/{r['peak_force_max_n']:.2f} N, >= 30 N: {r['trials_at_or_over_30n']}",
              flush=True)
        save()
    if not args.skip_grid and args.grid_trials:
        res["grid"] = []
        for clearance in (0.02e-3, 0.035e-3, 0.05e-3):
            for chamfer in (0.0, 0.5e-3):
                for jam in (True, False):
                    label = f"{clearance * 1e3:.3f} mm, {'chamfer' if chamfer else 'sharp'}, {'recovery' if jam else 'none'}"
                    r = run_set(part_config(clearance, chamfer, jam=jam).with_updates(jam={"max_recoveries": target.jam.max_recoveries}),
                                args.grid_trials, seed=args.seed + 1,
                                tilt_deg=1.5, mu_range=(0.16, 0.6), workers=args.workers, label=label)
                    r.update(radial_clearance_m=clearance, hole_chamfer_m=chamfer, recovery=jam)
                    r.pop("failures")
                    res["grid"].append(r)
                    _print(r)
                    save()
    save()
    print(f"wall {out['wall_s']:.0f} s, CPU {out['cpu_s']:.0f} s; load {os.getloadavg()[0]:.1f}")
    print(f"wrote {args.json}")


#: the whole loop's per-trial draws on the target's cell (``--loop-trials``): the target's grasp tilt and friction
LOOP_VARIABILITY: dict[str, Any] = {"grasp_tilt_deg": (-1.5, 1.5), "friction": (0.16, 0.47)}

def run_loop(trials: int, *, exploration_trials: int, seed: int, workers: int, work_dir: Path) -> dict[str, Any]:
    """The whole learning loop on the target's cell (see the module docstring): its summary."""
    from insertkit.evaluation.pipeline import build_pipeline
    from insertkit.executors import ProcessExecutor

    cfg = load_config(TARGET_PART).with_updates(variability=LOOP_VARIABILITY)
    t0, c0 = time.perf_counter(), time.process_time()
    art = build_pipeline(cfg, out_dir=work_dir, exploration_trials=exploration_trials, workers=workers, seed=seed)
    print(f"  pipeline: {art.training_trials} training trials, {time.perf_counter() - t0:.0f} s wall", flush=True)
    got: list[tuple[dict[str, Any], float]] = []
    t1 = time.perf_counter()
    # bench_variability's trial: the LfD+SL trial of ``insertkit evaluate``, the true force over every substep
    from bench_variability import _tilt_init, _tilt_trial

    init = (cfg.to_toml(), str(art.model_dir), str(art.skill_path))
    runner = ProcessExecutor(max(1, workers))
    jobs = [("error-added", seed, i) for i in range(trials)]
    for k, (_, o, peak) in enumerate(runner.map_unordered(_tilt_trial, jobs, initializer=_tilt_init, initargs=init)):
        got.append((o, peak))
        if (k + 1) % max(1, trials // 10) == 0:
            el = time.perf_counter() - t1
            print(f"  loop: {k + 1}/{trials} ({el:.0f} s, ETA {el / (k + 1) * (trials - k - 1):.0f} s)", flush=True)
    got.sort(key=lambda g: g[0]["trial"])
    per, peaks = [g[0] for g in got], [g[1] for g in got]
    ok = sum(o["success"] for o in per)
    lo, hi = wilson_interval(ok, len(per))
    reasons: dict[str, int] = {}
    for o in per:
        reasons[o["reason"]] = reasons.get(o["reason"], 0) + 1
    c2i = [o["contact_to_inserted_s"] for o in per if o["contact_to_inserted_s"] is not None]
    rec = [o["phases_s"].get("jam_recovery", 0.0) for o in per]
    return {
        "label": "8.04 mm, whole loop, error-added", "trials": len(per), "inserted": ok, "wilson95": [lo, hi],
        "reasons": reasons, "exploration_trials": exploration_trials, "training_trials": art.training_trials,
        "variability": {k: list(v) for k, v in LOOP_VARIABILITY.items()},
        "attempts_mean": statistics.fmean(o["attempts"] for o in per),
        "robot_time_median_s": statistics.median(o["robot_time_s"] for o in per),
        "contact_to_inserted_median_s": statistics.median(c2i) if c2i else None,
        "trials_with_jam_recovery": sum(r > 0.0 for r in rec),
        "jam_recovery_s_median_of_recovered": statistics.median([r for r in rec if r > 0.0] or [0.0]),
        "max_sensed_force_n": max(o["max_force_n"] for o in per),
        "peak_force_max_n": float(np.nanmax(peaks)), "peak_force_median_n": float(np.nanmedian(peaks)),
        "trials_at_or_over_30n": int(sum(p >= 30.0 for p in peaks)),
        "failures": [{"trial": o["trial"], "reason": o["reason"], "attempts": o["attempts"],
                      "estimate_error_m": o["estimate_error_m"]} for o in per if not o["success"]][:20],
        "wall_s": time.perf_counter() - t0, "pipeline_cpu_s_this_process": time.process_time() - c0,
    }  # fmt: skip


def _print(r: dict[str, Any]) -> None:
    print(f"{r['label']}: {r['inserted']}/{r['trials']} inserted (Wilson {r['wilson95'][0]:.3f}-{r['wilson95'][1]:.3f}); "
          f"{r['reasons']}; time median/max {r['time_median_s']}/{r['time_max_s']} s; peak |F| median/max "
          f"{r['peak_force_median_n']:.2f}/{r['peak_force_max_n']:.2f} N, >= 30 N: {r['trials_at_or_over_30n']}; "
          f"recoveries mean {r['recoveries_mean']:.2f}; sim {r['sim_s_per_cpu_s']:.1f} s per CPU s; by mu "
          + ", ".join(f"{b['mu'][0]:.2f}-{b['mu'][1]:.2f}: {b['inserted']}/{b['trials']}" for b in r["inserted_by_mu"]),
          flush=True)


if __name__ == "__main__":
    main()
