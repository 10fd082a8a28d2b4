"""Robustness: worlds the model was not trained in x {nominal model; after `calibrate`; retrained there} x {sign, one-shot}.

Every cell runs ``--trials`` error-added trials (the same seeds in every cell). Worlds (one config
change each from the nominal cell, and the nominal cell itself, ``unchanged``: what the guards cost
where nothing changed):

* ``offset2`` / ``offset5`` / ``offset10``: the sensor 2, 5, 10 mm off the peg axis (``sensor.lateral_offset_m``);
* ``tilt3``: the sensor tilted 3 deg about x (``sensor.tilt_deg = [3, 0]``);
* ``turn90``: the sensor turned 90 deg about the tool axis (``sensor.tilt_deg = [0, 0, 90]``);
* ``noise5x`` / ``noise20x``: sensor noise 5x / 20x the default (0.25 / 1 N, 2.5 / 10 mN*m);
* ``gain+10`` / ``gain-10``: the sensor reads 10% high / low (``sensor.force_gain``);
* ``drift10x``: bias drift drawn per trial in 10x the realistic profile's range (configs/realistic.toml);
* ``reading``: the model was trained on early readings and the run asks for the steady reading
  (``reading.mode = "steady"``): the run adopts the model's reading.

Variants: ``nominal``: the models of the nominal cell (the sign row reads them steady, the one-shot
row uses the model trained on early readings); ``calibrated``: the same models, with the world's sensor
calibrated first (``insertkit calibrate``'s routine, :func:`insertkit.evaluation.sensor_calibration.calibrate_sensor`)
and its ``[calibration]`` applied; ``retrained``: models trained on ``--explore-trials`` exploration
trials collected in that world.

Per cell: inserted, reasons, ``unfamiliar`` stops, trials that diverged after a prediction the model
called familiar, the largest sensed |F|, first contact to inserted (median). Per world and variant,
over both strategies' readings: among readings called familiar, the fraction whose calibrated 95%
interval holds the true d on both axes; among readings whose prediction is more than 2 mm off, the
fraction called unfamiliar (true d = aim - hole; no grasp variation in these worlds).

Run (nice, the machine is shared; ``--trials 100`` is the full size):

    nice -n 10 python benchmarks/bench_robustness.py --trials 10 --explore-trials 120 --workers 2

Writes benchmarks/results/bench_robustness.json (``--out``) and prints a Markdown table.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from insertkit.config import Config
from insertkit.evaluation.pipeline import collect_exploration, demonstrate, fit_skill, train_model
from insertkit.evaluation.protocols import run_protocol
from insertkit.evaluation.sensor_calibration import calibrate_sensor

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _machine import cpu_name  # noqa: E402

REALISTIC_DRIFT_N_PER_MIN = 0.0065  # configs/realistic.toml (HBM temperature coefficient, per channel)
REALISTIC_DRIFT_NM_PER_MIN = 0.0005

WORLDS: dict[str, dict[str, Any]] = {
    "unchanged": {},
    "offset2": {"sensor": {"lateral_offset_m": (0.002, 0.0)}},
    "offset5": {"sensor": {"lateral_offset_m": (0.005, 0.0)}},
    "offset10": {"sensor": {"lateral_offset_m": (0.010, 0.0)}},
    "tilt3": {"sensor": {"tilt_deg": (3.0, 0.0)}},
    "turn90": {"sensor": {"tilt_deg": (0.0, 0.0, 90.0)}},
    "noise5x": {"sensor": {"noise_force_n": 0.25, "noise_torque_nm": 0.0025}},
    "noise20x": {"sensor": {"noise_force_n": 1.0, "noise_torque_nm": 0.01}},
    "gain+10": {"sensor": {"force_gain": 1.1}},
    "gain-10": {"sensor": {"force_gain": 0.9}},
    "drift10x": {"variability": {
        "drift_force_n_per_min": (-10 * REALISTIC_DRIFT_N_PER_MIN, 10 * REALISTIC_DRIFT_N_PER_MIN),
        "drift_torque_nm_per_min": (-10 * REALISTIC_DRIFT_NM_PER_MIN, 10 * REALISTIC_DRIFT_NM_PER_MIN),
    }},
    "reading": {"reading": {"mode": "steady"}},
}  # fmt: skip
VARIANTS = ("nominal", "calibrated", "retrained")
STRATEGIES = ("sign", "oneshot")


def _cpu_s() -> float:
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def _commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True,
                              cwd=Path(__file__).resolve().parent).stdout.strip()  # fmt: skip
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def models(cfg: Config, out: Path, *, explore_trials: int, workers: int, seed: int) -> dict[str, Path]:
    """Exploration data of ``cfg``'s world in ``out`` and its two models (steady and early readings)."""
    out.mkdir(parents=True, exist_ok=True)
    data = out / "data.h5"
    collect_exploration(cfg, path=data, trials=explore_trials, workers=workers, seed=seed)
    dirs = {}
    for mode in ("steady", "early"):
        d = out / f"model-{mode}"
        if not (d / "model.json").exists():
            train_model(cfg.with_updates(reading={"mode": mode}), data_path=data, model_dir=d, seed=seed)
        dirs[mode] = d
    return dirs


def strategy_config(world: Config, strategy: str) -> Config:
    return world.with_updates(insertion={"strategy": strategy})


def cell_model(dirs: dict[str, Path], strategy: str, world_name: str) -> Path:
    """Sign steps read the steady model; the one-shot the early one; the reading world the early one for both."""
    if world_name == "reading":
        return dirs["early"]
    return dirs["steady"] if strategy == "sign" else dirs["early"]


def reading_stats(docs: list[dict[str, Any]]) -> dict[str, Any]:
    """The familiarity / interval calibration over every reading of ``docs``' trials."""
    fam_total = fam_in = off_total = off_unfam = 0
    for doc in docs:
        for t in doc["per_trial"]:
            hole = np.asarray(t["hole_xy_m"])
            for a in t["attempt_log"]:
                if a.get("predicted_d_m") is None or a.get("familiar") is None:
                    continue
                d_true = np.asarray(a["aim_xy_m"]) - hole
                err = np.abs(np.asarray(a["predicted_d_m"]) - d_true)
                if a["familiar"]:
                    fam_total += 1
                    fam_in += bool(np.all(err <= np.asarray(a["interval95_m"])))
                if float(np.hypot(*err)) > 0.002:
                    off_total += 1
                    off_unfam += not a["familiar"]
    return {
        "familiar_readings": fam_total,
        "familiar_interval95_coverage": fam_in / fam_total if fam_total else None,
        "readings_off_by_2mm": off_total,
        "off_by_2mm_called_unfamiliar": off_unfam / off_total if off_total else None,
    }


def cell_summary(doc: dict[str, Any], wall_s: float, cpu_s: float) -> dict[str, Any]:
    diverged_familiar = sum(
        1 for t in doc["per_trial"]
        if t["reason"] == "diverged" and any(a.get("familiar") for a in t["attempt_log"])
    )  # fmt: skip
    return {
        "successes": doc["successes"],
        "trials": doc["trials"],
        "reasons": {str(k): int(v) for k, v in doc["reasons"].items()},
        "unfamiliar": doc.get("unfamiliar", 0),
        "unfamiliar_readings": doc.get("unfamiliar_readings", 0),
        "diverged_after_familiar": diverged_familiar,
        "max_force_n": doc["max_force_n"],
        "contact_to_inserted_median_s": doc["contact_to_inserted_s"]["median"],
        "attempts_mean": doc["attempts"]["mean"],
        "wall_s": wall_s,
        "cpu_s": cpu_s,
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trials", type=int, default=100, help="error-added trials per cell (full size: 100)")
    ap.add_argument("--explore-trials", type=int, default=200, help="exploration trials of each (re)trained model")
    ap.add_argument("--worlds", default=",".join(WORLDS), help="comma-separated subset of " + ", ".join(WORLDS))
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--work", type=Path, default=Path("bench-robustness"), help="data and models (reused)")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results" / "bench_robustness.json")
    a = ap.parse_args(argv)
    worlds = [w for w in a.worlds.split(",") if w]
    variants = [v for v in a.variants.split(",") if v]
    if bad := [w for w in worlds if w not in WORLDS] + [v for v in variants if v not in VARIANTS]:
        ap.error(f"unknown worlds/variants {bad}")
    if a.trials < 1 or a.explore_trials < 20:
        ap.error("--trials >= 1 and --explore-trials >= 20")
    from insertkit.progress import trial_progress

    base = Config()
    a.work.mkdir(parents=True, exist_ok=True)
    demo = demonstrate(base, path=a.work / "demo.csv", seed=a.seed)  # an earlier run's is reused
    skill = a.work / "skill.json"
    fit_skill(base, demo, path=skill)
    nominal = models(base, a.work / "nominal", explore_trials=a.explore_trials, workers=a.workers, seed=a.seed)
    results: dict[str, Any] = {}
    n_cells = len(worlds) * len(variants) * len(STRATEGIES)
    with trial_progress() as bar:
        task = bar.add_task("robustness cells", total=n_cells * a.trials, status="")
        for wname in worlds:
            world = base.with_updates(**WORLDS[wname])
            results[wname] = {}
            for variant in variants:
                cfg, dirs, extra = world, nominal, {}
                if variant == "calibrated":
                    cal = calibrate_sensor(world, seed=a.seed)
                    extra = {"calibration": cal.as_dict()}
                    cfg = world.with_updates(calibration=cal.calibration_section())
                elif variant == "retrained":
                    t0, c0 = time.perf_counter(), _cpu_s()
                    dirs = models(world, a.work / wname, explore_trials=a.explore_trials, workers=a.workers, seed=a.seed)
                    extra = {"retrain_wall_s": time.perf_counter() - t0, "retrain_cpu_s": _cpu_s() - c0}
                cells: dict[str, Any] = {}
                docs = []
                for strategy in STRATEGIES:
                    scfg = strategy_config(cfg, strategy)
                    label = f"{wname}/{variant}/{strategy}"
                    bar.update(task, status=label)
                    t0, c0 = time.perf_counter(), _cpu_s()
                    try:
                        doc = run_protocol(
                            scfg, model_dir=cell_model(dirs, strategy, wname), skill_path=skill, protocol="error-added",
                            controller="lfd+sl", trials=a.trials, seed=a.seed, workers=a.workers,
                            progress=lambda _o: bar.update(task, advance=1),
                        )  # fmt: skip
                    except Exception as exc:  # a refusal (ModelError naming the key) is a result of the cell
                        cells[strategy] = {"refused": str(exc).splitlines()[0]}
                        bar.update(task, advance=a.trials)
                        continue
                    cells[strategy] = cell_summary(doc, time.perf_counter() - t0, _cpu_s() - c0)
                    docs.append(doc)
                    s = cells[strategy]
                    print(f"{label}: {s['successes']}/{s['trials']} {dict(s['reasons'])} max |F| {s['max_force_n']:.1f} N",
                          flush=True)  # fmt: skip
                results[wname][variant] = {**cells, "readings": reading_stats(docs), **extra}
                write(a, argv, results, complete=False)  # a partial result survives an interrupted run
    write(a, argv, results, complete=True)
    print(table(results, a.trials))
    print(f"wrote {a.out}")


def write(a: argparse.Namespace, argv: list[str] | None, results: dict[str, Any], *, complete: bool) -> None:
    """The results document (``complete`` False: the cells so far of a run still going)."""
    doc_out = {
        "benchmark": a.out.stem,  # the results file names the section (a subset run writes its own file)
        "command": "nice -n 10 python benchmarks/bench_robustness.py " + " ".join(argv if argv is not None else sys.argv[1:]),
        "machine": {"cpu": cpu_name(), "cores": os.cpu_count(), "load_average": list(os.getloadavg())},
        "commit": os.environ.get("INSERTKIT_COMMIT") or _commit(),
        "complete": complete,
        "trials_per_cell": a.trials,
        "explore_trials": a.explore_trials,
        "seed": a.seed,
        "results": results,
    }
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(doc_out, indent=2) + "\n")


def table(results: dict[str, Any], trials: int) -> str:
    lines = [f"| world | variant | sign ({trials}) | one-shot ({trials}) | familiar 95% coverage | >2 mm off called unfamiliar |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for wname, per in results.items():
        for variant, cell in per.items():
            cols = []
            for s in STRATEGIES:
                c = cell.get(s, {})
                if "refused" in c:
                    cols.append("refused")
                    continue
                fails = {k: v for k, v in c.get("reasons", {}).items() if k != "inserted"}
                cols.append(f"{c.get('successes', 0)}/{c.get('trials', 0)}" + (f" ({fails})" if fails else ""))
            r = cell["readings"]
            cov = "-" if r["familiar_interval95_coverage"] is None else f"{100 * r['familiar_interval95_coverage']:.0f}% of {r['familiar_readings']}"
            unf = "-" if r["off_by_2mm_called_unfamiliar"] is None else f"{100 * r['off_by_2mm_called_unfamiliar']:.0f}% of {r['readings_off_by_2mm']}"
            lines.append(f"| {wname} | {variant} | {cols[0]} | {cols[1]} | {cov} | {unf} |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
