"""Bad input on the command line: every command rejects it cleanly.

Each case runs ``insertkit ...`` with one bad input (a
missing file, a non-number, a value out of range, an unknown option, a corrupt
.h5/.json/.csv, a malformed or invalid ``--config``) and requires

* exit code 2,
* exactly one line on stderr, ``insertkit: error: ...``, that names what is wrong
  (the case's keywords), and no traceback anywhere,
* nothing on stdout and no output file: bad input is rejected before work starts.

The other arguments of a case are valid and would start real work (a descent, a
collection, a whole reproduction) if the bad input slipped through, so a case that
is not rejected shows up as output, a file or the per-case timeout.

How: most cases call the CLI's ``main(argv)`` in this process, with stdout and
stderr captured, the same environment (``COLUMNS``, ``NO_COLOR``, ``TERM``) and the
case's folder as the working directory; a traceback in there is caught and counted
as stderr. A handful (:data:`SUBPROCESS`: every command's start-up path, the top
level and a missing file) still run ``python -m insertkit`` as real processes, on a
small thread pool started with the first case, so the console-script path (import,
exit status, stderr) is covered as well. ``train`` and ``model-report`` cases are
skipped while ``insertkit --help`` does not list those commands.

Cases marked xfail(strict=True) are bugs in other modules' commands, reported to
their owners; the reason says what happens today. When one is fixed the case XPASSes
and fails the suite: drop its mark then (eight such marks went when the probe,
evaluate and reproduce checks were fixed).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import traceback
from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

# one pytest-xdist worker runs the whole module: the subprocess_outcomes fixture starts the subprocess cases of
# every selected test of the session at once, which under several workers would start them on each of them
pytestmark = pytest.mark.xdist_group("cli_bad_input")

TIMEOUT_S = 120.0  # a rejected input takes about a second; this is the "it started working" alarm
IN_PROCESS_TIMEOUT_S = 60.0  # the same alarm for a case run in this process (no interpreter start-up)
ENV = {"COLUMNS": "200", "NO_COLOR": "1", "TERM": "dumb", "MPLBACKEND": "Agg"}
ONE_LINE = re.compile(r"^insertkit: error: \S.*$")


@dataclass(frozen=True)
class Case:
    """One bad invocation.

    Attributes:
        id: test id.
        argv: arguments after ``insertkit``; ``{name}`` refers to a file of the
            ``inputs`` fixture, ``{work}`` to an empty folder of this case alone.
        keywords: substrings the error line must contain (case-insensitive).
        absent: paths (templates) that must not exist afterwards (outputs not written).
        copy: (input name, file name) pairs copied into ``{work}`` first (for inputs a
            command may touch, such as a dataset it would lock).
        bug: if set, the case is a known bug elsewhere: xfail(strict=True) with this reason.
    """

    id: str
    argv: tuple[str, ...]
    keywords: tuple[str, ...]
    absent: tuple[str, ...] = ()
    copy: tuple[tuple[str, str], ...] = ()
    bug: str | None = None

    @property
    def command(self) -> str:
        """The command name ("dmp fit", "probe", ...) or "" for the top level."""
        if not self.argv or self.argv[0].startswith("-"):
            return ""
        if self.argv[0] in ("config", "dmp") and len(self.argv) > 1:
            return f"{self.argv[0]} {self.argv[1]}"
        return self.argv[0]


def C(  # noqa: N802
    id: str, argv: str | list[str], *keywords: str,  # noqa: A002
    absent: tuple[str, ...] = (), copy: tuple = (), bug: str | None = None,
) -> Case:
    args = tuple(argv.split()) if isinstance(argv, str) else tuple(argv)
    return Case(id, args, tuple(keywords), absent, tuple(copy), bug)


# Valid invocations that start real work: a bad --config or an unknown option on them
# must be rejected before that work. (command, argv, outputs that must not appear)
WORKING: dict[str, tuple[str, tuple[str, ...]]] = {
    "config show": ("config show", ()),
    "probe": ("probe --seconds 0.5", ()),
    "demo": ("demo --out {work}/demo.csv", ("{work}/demo.csv",)),
    "dmp fit": ("dmp fit {demo_csv} --out {work}/skill.json", ("{work}/skill.json",)),
    "dmp rollout": ("dmp rollout {skill} --goal 0 0 -0.008 --csv {work}/r.csv", ("{work}/r.csv",)),
    "collect": ("collect --out {work}/c.h5 --trials 1 --workers 0 --no-progress", ("{work}/c.h5",)),
    "train": ("train {dataset} --out {work}/model", ("{work}/model",)),
    "model-report": ("model-report {dataset} --out {work}/report --json {work}/report.json", ("{work}/report.json",)),
    "evaluate": ("evaluate --skill {skill} --controller lfd --trials 1 --workers 1 --json {work}/e.json", ("{work}/e.json",)),
    "reproduce": ("reproduce --out {work}/repro --quick --workers 1", ("{work}/repro",)),
    "render": ("render --out {work}/v.gif --size 32x32 --fps 1", ("{work}/v.gif",)),
    "view": ("view --dx 0.5", ()),
    "predict": ("predict --model {model} --data {dataset} --json {work}/p.json", ("{work}/p.json",)),
    "ur-emulator": ("ur-emulator --host 127.23.0.9 --duration 1 --priority none --set robot.rtde.plate_origin_m=[-0.5,-0.13,0]", ()),
}

CASES: list[Case] = [
    # ---------------------------------------------------------------- top level
    C("top-unknown-option", "--bogus", "--bogus"),
    C("top-unknown-command", "fly", "fly"),
    # ---------------------------------------------------------------- config show and --config files
    C("config-missing-file", "config show --config {missing}/c.toml", "not found", "c.toml"),
    C("config-malformed-toml", "config show --config {malformed_toml}", "malformed TOML", "malformed.toml"),
    C("config-unknown-key", "config show --config {unknown_toml}", "bogus_key", "unknown key"),
    C("config-unknown-nested-key", "config show --config {unknown_nested_toml}", "accommodation.gama", "unknown key"),
    C("config-gamma-above-range", "config show --config {gamma_toml}", "accommodation.gamma", "less than 1"),
    C("config-gamma-zero", "config show --config {gamma0_toml}", "accommodation.gamma", "greater than 0"),
    C("config-gamma-not-number", "config show --config {gamma_str_toml}", "accommodation.gamma", "number"),
    C("config-peg-not-smaller-than-hole", "config show --config {peg_toml}", "peg_diameter_m", "hole_diameter_m"),
    C("config-negative-stiffness", "config show --config {stiffness_toml}", "robot.stiffness_n_per_mm", "greater than 0"),
    C("config-binary-file", "config show --config {binary_toml}", "cannot read config", "binary.toml"),
    C("config-is-a-directory", "config show --config {dir}", "cannot read config"),
    # ---------------------------------------------------------------- probe
    C("probe-dx-not-number", "probe --dx abc", "--dx"),
    C("probe-dx-nan", "probe --dx nan", "--dx", "finite"),
    C("probe-dx-out-of-range", "probe --dx 100", "--dx", "50 mm"),
    C("probe-seconds-negative", "probe --seconds -1", "--seconds"),
    C("probe-seconds-not-number", "probe --seconds abc", "--seconds"),
    C("probe-controller-unknown", "probe --controller pid", "--controller", "gac"),
    C("probe-json-under-a-file", "probe --seconds 0.2 --json {a_file}/p.json", "a_file"),
    C("probe-plot-under-a-file", "probe --seconds 0.2 --plot {a_file}/p.png", "a_file"),
    # ---------------------------------------------------------------- demo
    C("demo-missing-out", "demo", "--out"),
    C("demo-out-folder-missing", "demo --out {missing}/d.csv", "does not exist", absent=("{missing}/d.csv",)),
    C("demo-out-is-a-directory", "demo --out {work}", "directory"),
    C("demo-seed-negative", "demo --out {work}/d.csv --seed -1", "--seed", absent=("{work}/d.csv",)),
    C("demo-seed-not-number", "demo --out {work}/d.csv --seed abc", "--seed", absent=("{work}/d.csv",)),
    C("demo-plot-folder-missing", "demo --out {work}/d.csv --plot {missing}/p.png", "does not exist", absent=("{work}/d.csv",)),
    # ---------------------------------------------------------------- dmp fit
    C("dmp-fit-no-demos", "dmp fit --out {work}/s.json", "demos"),
    C("dmp-fit-missing-out", "dmp fit {demo_csv}", "--out"),
    C("dmp-fit-missing-file", "dmp fit {missing}/d.csv --out {work}/s.json", "not found", "d.csv", absent=("{work}/s.json",)),
    C("dmp-fit-garbage-csv", "dmp fit {garbage_csv} --out {work}/s.json", "garbage.csv", absent=("{work}/s.json",)),
    C("dmp-fit-nan-in-csv", "dmp fit {nan_csv} --out {work}/s.json", "nan.csv", "finite", absent=("{work}/s.json",)),
    C("dmp-fit-one-row-csv", "dmp fit {one_row_csv} --out {work}/s.json", "one_row.csv", absent=("{work}/s.json",)),
    C("dmp-fit-missing-column", "dmp fit {no_z_csv} --out {work}/s.json", "no_z.csv", absent=("{work}/s.json",)),
    C("dmp-fit-h5-given-as-csv", "dmp fit {garbage_h5} --out {work}/s.json", "garbage.h5", absent=("{work}/s.json",)),
    C("dmp-fit-demo-is-a-directory", "dmp fit {dir} --out {work}/s.json", "directory", absent=("{work}/s.json",)),
    C(
        "dmp-fit-n-basis-out-of-range", "dmp fit {demo_csv} --out {work}/s.json --n-basis 0",
        "--n-basis", absent=("{work}/s.json",),
    ),
    C(
        "dmp-fit-n-basis-not-number", "dmp fit {demo_csv} --out {work}/s.json --n-basis abc",
        "--n-basis", absent=("{work}/s.json",),
    ),
    C("dmp-fit-out-folder-missing", "dmp fit {demo_csv} --out {missing}/s.json", "does not exist"),
    # ---------------------------------------------------------------- dmp rollout
    C(
        "dmp-rollout-missing-skill", "dmp rollout {missing}/s.json --goal 0 0 0 --csv {work}/r.csv",
        "not found", absent=("{work}/r.csv",),
    ),
    C(
        "dmp-rollout-skill-is-a-folder", "dmp rollout {work} --goal 0 0 0 --csv {work}/r.csv",
        "is a folder", absent=("{work}/r.csv",),
    ),
    C(
        "dmp-rollout-garbage-json", "dmp rollout {garbage_json} --goal 0 0 0 --csv {work}/r.csv",
        "garbage.json", absent=("{work}/r.csv",),
    ),
    C(
        "dmp-rollout-foreign-json", "dmp rollout {empty_json} --goal 0 0 0 --csv {work}/r.csv",
        "empty.json", "format", absent=("{work}/r.csv",),
    ),
    C(
        "dmp-rollout-wrong-version", "dmp rollout {skill_v99} --goal 0 0 0 --csv {work}/r.csv",
        "version", absent=("{work}/r.csv",),
    ),
    C("dmp-rollout-missing-goal", "dmp rollout {skill} --csv {work}/r.csv", "--goal"),
    C("dmp-rollout-goal-two-numbers", "dmp rollout {skill} --csv {work}/r.csv --goal 0 0", "--goal", absent=("{work}/r.csv",)),
    C("dmp-rollout-goal-not-number", "dmp rollout {skill} --goal a b c --csv {work}/r.csv", "--goal", absent=("{work}/r.csv",)),
    C(
        "dmp-rollout-goal-nan", "dmp rollout {skill} --goal nan 0 0 --csv {work}/r.csv",
        "goal", "finite", absent=("{work}/r.csv",),
    ),
    C(
        "dmp-rollout-goal-absurd", "dmp rollout {skill} --goal 1e300 0 0 --csv {work}/r.csv", "goal", absent=("{work}/r.csv",),
    ),
    C(
        "dmp-rollout-tau-negative", "dmp rollout {skill} --goal 0 0 0 --csv {work}/r.csv --tau -1",
        "--tau", absent=("{work}/r.csv",),
    ),
    C(
        "dmp-rollout-tau-not-number", "dmp rollout {skill} --goal 0 0 0 --csv {work}/r.csv --tau abc",
        "--tau", absent=("{work}/r.csv",),
    ),
    C(
        "dmp-rollout-tau-absurd", "dmp rollout {skill} --goal 0 0 0 --csv {work}/r.csv --tau 1e9",
        "--tau", absent=("{work}/r.csv",),
    ),
    C("dmp-rollout-csv-folder-missing", "dmp rollout {skill} --goal 0 0 0 --csv {missing}/r.csv", "does not exist"),
    # ---------------------------------------------------------------- collect
    C("collect-missing-out", "collect --trials 1", "--out"),
    C("collect-trials-negative", "collect --out {work}/c.h5 --trials -5", "--trials", absent=("{work}/c.h5",)),
    C("collect-trials-not-number", "collect --out {work}/c.h5 --trials abc", "--trials", absent=("{work}/c.h5",)),
    C("collect-workers-negative", "collect --out {work}/c.h5 --trials 1 --workers -1", "--workers", absent=("{work}/c.h5",)),
    C("collect-seed-negative", "collect --out {work}/c.h5 --trials 1 --seed -1", "--seed", absent=("{work}/c.h5",)),
    C(
        "collect-seed-too-large", "collect --out {work}/c.h5 --trials 1 --workers 0 --seed 18446744073709551616",
        "seed", absent=("{work}/c.h5",),
    ),
    C("collect-region-unknown", "collect --out {work}/c.h5 --trials 1 --region circle", "--region", absent=("{work}/c.h5",)),
    C(
        "collect-out-garbage-h5", "collect --out {work}/garbage.h5 --trials 1 --workers 0 --no-progress", "garbage.h5", "HDF5",
        copy=(("garbage_h5", "garbage.h5"),),
    ),
    C(
        "collect-out-foreign-h5", "collect --out {work}/foreign.h5 --trials 1 --workers 0 --no-progress",
        "foreign.h5", "not an insertkit dataset",
        copy=(("foreign_h5", "foreign.h5"),),
    ),
    C("collect-out-folder-missing", "collect --out {missing}/c.h5 --trials 1 --workers 0", "does not exist"),
    C("collect-out-is-a-directory", "collect --out {work} --trials 1 --workers 0", "directory"),
    C(
        "collect-config-trials-zero", "collect --out {work}/c.h5 --workers 0 --config {trials0_toml}",
        "exploration.trials", absent=("{work}/c.h5",),
    ),
    # ---------------------------------------------------------------- train (skipped until registered)
    C("train-missing-dataset", "train {missing}/d.h5 --out {work}/model", "d.h5", absent=("{work}/model",)),
    C("train-garbage-h5", "train {garbage_h5} --out {work}/model", "garbage.h5", absent=("{work}/model",)),
    C("train-foreign-h5", "train {foreign_h5} --out {work}/model", "foreign.h5", absent=("{work}/model",)),
    C("train-csv-as-dataset", "train {demo_csv} --out {work}/model", "demo.csv", absent=("{work}/model",)),
    C("train-missing-out", "train {garbage_h5}", "--out"),
    # ---------------------------------------------------------------- model-report (skipped until registered)
    C(
        "model-report-missing-dataset", "model-report {missing}/d.h5 --out {work}/rep --json {work}/rep.json",
        "d.h5", absent=("{work}/rep.json",),
    ),
    C(
        "model-report-garbage-h5", "model-report {garbage_h5} --out {work}/rep --json {work}/rep.json",
        "garbage.h5", absent=("{work}/rep.json",),
    ),
    C(
        "model-report-foreign-h5", "model-report {foreign_h5} --out {work}/rep --json {work}/rep.json",
        "foreign.h5", absent=("{work}/rep.json",),
    ),
    # ---------------------------------------------------------------- evaluate
    C("evaluate-missing-skill-option", "evaluate --controller lfd", "--skill"),
    C("evaluate-skill-not-found", "evaluate --skill {missing}/s.json --controller lfd", "not found", "s.json"),
    C("evaluate-skill-garbage-json", "evaluate --skill {garbage_json} --controller lfd --trials 1 --workers 1", "garbage.json"),
    C("evaluate-skill-wrong-version", "evaluate --skill {skill_v99} --controller lfd --trials 1 --workers 1", "version"),
    C("evaluate-lfd-sl-without-model", "evaluate --skill {skill} --controller lfd+sl --trials 1 --workers 1", "--model"),
    C(
        "evaluate-model-not-found", "evaluate --skill {skill} --model {missing}/model --trials 1 --workers 1",
        "model", "not found",
    ),
    C("evaluate-model-garbage-json", "evaluate --skill {skill} --model {model_garbage} --trials 1 --workers 1", "model.json"),
    C(
        "evaluate-model-edited-json", "evaluate --skill {skill} --model {model_edited} --trials 1 --workers 1",
        "model.json", "modified",
    ),
    C("evaluate-model-edited-npz", "evaluate --skill {skill} --model {model_npz_edited} --trials 1 --workers 1", "arrays.npz"),
    C("evaluate-model-is-a-file", "evaluate --skill {skill} --model {a_file} --trials 1 --workers 1", "model", "a_file"),
    C("evaluate-trials-negative", "evaluate --skill {skill} --controller lfd --trials -1", "--trials"),
    C("evaluate-trials-not-number", "evaluate --skill {skill} --controller lfd --trials abc", "--trials"),
    C("evaluate-workers-negative", "evaluate --skill {skill} --controller lfd --trials 1 --workers -1", "--workers"),
    # --workers 0 means "in this process" for every command: the missing skill file is the error
    C("evaluate-workers-zero-is-in-process", "evaluate --skill {missing}/s.json --controller lfd --trials 1 --workers 0",
      "s.json", "not found"),
    C("evaluate-workers-not-number", "evaluate --skill {skill} --controller lfd --workers two", "--workers"),
    C("evaluate-protocol-unknown", "evaluate --skill {skill} --controller lfd --protocol random", "--protocol"),
    C("evaluate-controller-unknown", "evaluate --skill {skill} --controller pid", "--controller"),
    # the allowed values are named
    C("evaluate-controller-unknown-names-spiral", "evaluate --skill {skill} --controller spiralx --trials 1 --workers 1",
      "--controller", "lfd+sl", "spiral"),
    C("evaluate-strategy-unknown", "evaluate --skill {skill} --controller lfd --trials 1 --workers 1 --strategy fast --json {work}/e.json",
      "--strategy", "sign", "regression", "oneshot", absent=("{work}/e.json",)),
    C("collect-json-under-a-file", "collect --out {work}/c.h5 --trials 1 --workers 0 --no-progress --json {a_file}/c.json",
      "a_file", absent=("{work}/c.h5",)),
    C(
        "evaluate-seed-negative",
        "evaluate --skill {skill} --controller lfd --trials 1 --workers 1 --seed -1 --json {work}/e.json",
        "--seed", absent=("{work}/e.json",),
    ),
    C(
        "evaluate-json-under-a-file", "evaluate --skill {skill} --controller lfd --trials 1 --workers 1 --json {a_file}/e.json",
        "a_file",
    ),
    # ---------------------------------------------------------------- reproduce
    C("reproduce-missing-out", "reproduce --quick", "--out"),
    C("reproduce-out-is-a-file", "reproduce --out {a_file} --quick --workers 1", "--out", "a_file"),
    C("reproduce-out-under-a-file", "reproduce --out {a_file}/sub --quick --workers 1", "a_file"),
    C("reproduce-workers-negative", "reproduce --out {work}/r --quick --workers -1", "--workers", absent=("{work}/r",)),
    C("reproduce-workers-not-number", "reproduce --out {work}/r --quick --workers abc", "--workers", absent=("{work}/r",)),
    # --workers 0 runs in this process (as in collect and evaluate): --out being a file is the error
    C("reproduce-workers-zero-is-in-process", "reproduce --out {a_file} --quick --workers 0", "--out", "a_file"),
    C("reproduce-seed-not-number", "reproduce --out {work}/r --quick --seed abc", "--seed", absent=("{work}/r",)),
    C("reproduce-seed-negative", "reproduce --out {work}/r --quick --workers 1 --seed -1", "--seed", absent=("{work}/r",)),
    C(
        "reproduce-garbage-demo-in-out", "reproduce --out {work} --quick --workers 1", "demo.csv",
        copy=(("garbage_csv", "demo.csv"),),
    ),
    # ---------------------------------------------------------------- export
    C("export-missing-out", "export {dataset}", "--out"),
    C("export-unknown-option", "export {dataset} --out {work}/t.csv --bogus", "--bogus", absent=("{work}/t.csv",)),
    C("export-bad-suffix", "export {dataset} --out {work}/t.xlsx", "--out", ".csv or .parquet", absent=("{work}/t.xlsx",)),
    C("export-unknown-set-key", "export {dataset} --out {work}/t.csv --set bogus.key=1", "bogus", absent=("{work}/t.csv",)),
    C("export-out-folder-missing", "export {dataset} --out {missing}/t.csv", "--out", "does not exist"),
    C("export-out-exists", "export {dataset} --out {work}/t.csv", "--out", "--overwrite", copy=(("demo_csv", "t.csv"),)),
    C("export-missing-dataset", "export {missing}/d.h5 --out {work}/t.csv", "d.h5", "not found", absent=("{work}/t.csv",)),
    C("export-garbage-h5", "export {garbage_h5} --out {work}/t.csv", "garbage.h5", absent=("{work}/t.csv",)),
    C("export-foreign-h5", "export {foreign_h5} --out {work}/t.csv", "foreign.h5", absent=("{work}/t.csv",)),
    # ---------------------------------------------------------------- calibrate
    C("calibrate-no-json", "calibrate", "--json"),
    C("calibrate-json-missing-folder", "calibrate --json {missing}/c.json", "--json", "does not exist",
      absent=("{missing}/c.json",)),
    C("calibrate-toml-missing-folder", "calibrate --json {work}/c.json --toml {missing}/c.toml", "--toml",
      "does not exist", absent=("{work}/c.json",)),
    # ---------------------------------------------------------------- insert
    C("insert-no-goal", "insert --model {model} --skill {skill}", "--goal"),
    C("insert-goal-two-numbers", "insert --model {model} --skill {skill} --goal 0 0", "--goal"),
    C("insert-skill-is-a-folder", "insert --model {model} --skill {work} --goal 0 0 -0.008", "is a folder"),
    C("insert-skill-not-found", "insert --model {model} --skill {missing}/s.json --goal 0 0 -0.008", "skill",
      "not found"),
    C("insert-json-missing-folder", "insert --model {model} --skill {skill} --goal 0 0 -0.008 --json {missing}/i.json",
      "--json", absent=("{missing}/i.json",)),
    # ---------------------------------------------------------------- predict
    C("predict-neither-input", "predict --model {model}", "--wrench", "--data"),
    C("predict-both-inputs", "predict --model {model} --wrench 0 0 9 0 0 0 --data {dataset}", "exactly one"),
    C("predict-wrench-three-numbers", "predict --model {model} --wrench 1 2 3", "--wrench"),
    C("predict-wrench-not-number", "predict --model {model} --wrench a b c d e f", "--wrench"),
    C("predict-wrench-nan", "predict --model {model} --wrench 0 0 nan 0 0 0", "--wrench", "finite"),
    C("predict-model-not-found", "predict --model {missing}/m --wrench 0 0 9 0 0 0", "model", "not found"),
    C("predict-model-edited", "predict --model {model_edited} --wrench 0 0 9 0 0 0", "model.json", "modified"),
    C("predict-data-garbage-h5", "predict --model {model} --data {garbage_h5} --json {work}/p.json", "garbage.h5",
      absent=("{work}/p.json",)),
    C("predict-json-folder-missing", "predict --model {model} --wrench 0 0 9 0 0 0 --json {missing}/p.json",
      "--json", "does not exist"),
    # ---------------------------------------------------------------- render, view, --executor
    C("render-missing-out", "render", "--out"),
    C("render-bad-suffix", "render --out {work}/v.avi", "--out", ".mp4 or .gif", absent=("{work}/v.avi",)),
    C("render-fps-zero", "render --out {work}/v.mp4 --fps 0", "--fps", absent=("{work}/v.mp4",)),
    C("render-size-odd-mp4", "render --out {work}/v.mp4 --size 641x480", "--size", "even", absent=("{work}/v.mp4",)),
    C("render-size-malformed", "render --out {work}/v.mp4 --size big", "--size", absent=("{work}/v.mp4",)),
    C("render-out-under-a-file", "render --out {a_file}/v.mp4", "--out", "a_file"),
    C("render-controller-unknown", "render --out {work}/v.mp4 --controller pid", "--controller", "lfd", absent=("{work}/v.mp4",)),
    C("render-lfd-sl-without-model", "render --out {work}/v.mp4 --controller lfd+sl", "--model", absent=("{work}/v.mp4",)),
    C("render-dx-nan", "render --out {work}/v.mp4 --dx nan", "--dx", "finite", absent=("{work}/v.mp4",)),
    C("view-dx-nan", "view --dx nan", "--dx", "finite"),
    C("view-controller-unknown", "view --controller pid", "--controller"),
    C("ur-emulator-host-not-loopback", "ur-emulator --host 0.0.0.0 --duration 1", "--host", "loopback"),
    C("ur-emulator-host-not-an-address", "ur-emulator --host robot.example --duration 1", "--host", "loopback"),
    C("ur-emulator-duration-negative", "ur-emulator --host 127.23.0.9 --duration -1", "--duration"),
    C("ur-emulator-fault-unknown", "ur-emulator --host 127.23.0.9 --duration 1 --fault melt@1", "--fault", "drop"),
    C("ur-emulator-fault-no-time", "ur-emulator --host 127.23.0.9 --duration 1 --fault drop", "--fault"),
    C("ur-emulator-priority-unknown", "ur-emulator --host 127.23.0.9 --duration 1 --priority max", "--priority"),
    C("ur-emulator-plate-out-of-reach", "ur-emulator --host 127.23.0.9 --duration 1", "plate_origin_m", "reach"),
    C("collect-executor-unknown", "collect --out {work}/c.h5 --trials 1 --executor dask", "--executor", "ray",
      absent=("{work}/c.h5",)),
    C("collect-ray-address-without-ray", "collect --out {work}/c.h5 --trials 1 --ray-address auto", "--ray-address",
      absent=("{work}/c.h5",)),
    C("evaluate-executor-unknown", "evaluate --skill {skill} --controller lfd --trials 1 --executor dask", "--executor"),
    C("reproduce-executor-unknown", "reproduce --out {work}/r --quick --executor dask", "--executor", absent=("{work}/r",)),
    # ---------------------------------------------------------------- outputs: checked before any work, never created
    C("probe-json-folder-missing", "probe --seconds 0.5 --json {missing}/p.json", "--json", "does not exist",
      absent=("{missing}",)),
    C("probe-json-unwritable", "probe --seconds 0.5 --json {unwritable}/p.json", "--json", "cannot write"),
    C("collect-out-unwritable", "collect --out {unwritable}/c.h5 --trials 1 --workers 0 --no-progress", "--out",
      "cannot write"),
    C("collect-json-folder-missing", "collect --out {work}/c.h5 --trials 1 --workers 0 --no-progress --json "
      "{missing}/c.json", "--json", "does not exist", absent=("{work}/c.h5", "{missing}")),
    C("train-out-is-an-existing-file", "train {dataset} --out {a_file}", "--out", "a_file", "not a folder"),
    C("train-out-unwritable", "train {dataset} --out {unwritable}/model", "--out", "cannot write"),
    C("model-report-out-unwritable", "model-report {dataset} --out {unwritable}/rep", "--out", "cannot write"),
    C("model-report-json-folder-missing", "model-report {dataset} --out {work}/rep --json {missing}/r.json",
      "--json", "does not exist", absent=("{work}/rep", "{missing}")),
    C("evaluate-json-folder-missing", "evaluate --skill {skill} --controller lfd --trials 1 --workers 1 --json "
      "{missing}/e.json", "--json", "does not exist", absent=("{missing}",)),
    C("render-out-folder-missing", "render --out {missing}/v.gif --size 32x32 --fps 1", "--out", "does not exist",
      absent=("{missing}",)),
    C("reproduce-out-parent-missing", "reproduce --out {missing}/r --quick --workers 1", "--out", "does not exist",
      absent=("{missing}",)),
    # ---------------------------------------------------------------- unit slips: every length key against its scale
    C("probe-slip-exploration-radius", "probe --seconds 0.5 --set exploration.radius_m=10", "exploration.radius_m",
      "metres", "did you mean 0.01?"),
    C("probe-slip-hover-height", "probe --seconds 0.5 --set descent.hover_height_m=20", "descent.hover_height_m",
      "did you mean 0.02?"),
    C("probe-slip-hole-xy", "probe --seconds 0.5 --set geometry.hole_xy_m=[5,0]", "geometry.hole_xy_m",
      "did you mean [0.005, 0.0]?"),
    C("probe-slip-sensor-offset", "probe --seconds 0.5 --set sensor.offset_m=60", "sensor.offset_m", "did you mean 0.06?"),
    C("probe-slip-max-divergence", "probe --seconds 0.5 --set insertion.max_divergence_m=15",
      "insertion.max_divergence_m", "did you mean 0.015?"),
    C("probe-slip-small-part-key", "probe --seconds 0.5 --set insertion.min_step_m=0.5", "insertion.min_step_m",
      "part's size"),  # 0.5 m: under the cell's 2 m, but 23x the 22 mm hole
    C("collect-slip-in-config-file", "collect --out {work}/c.h5 --trials 1 --workers 0 --no-progress --config "
      "{hover_mm_toml}", "descent.hover_height_m", "did you mean 0.004?", absent=("{work}/c.h5",)),
    # ---------------------------------------------------------------- eq. (1)'s steady force over the hard limit
    C("probe-steady-force-over-the-limit", "probe --seconds 0.5 --set accommodation.approach_speed_m_s=0.05",
      "steady contact force", "44.6 N", "safety.force_limit_n (30 N)"),
    C("probe-approach-speed-in-mm-s", "probe --seconds 0.5 --set accommodation.approach_speed_m_s=10",
      "accommodation.approach_speed_m_s", "8,928.6 N", "safety.force_limit_n"),
    # ---------------------------------------------------------------- did you mean; several --config files
    C("config-section-typo", "config show --config {section_typo_toml}", "acommodation", "did you mean [accommodation]?"),
    C("config-key-typo-did-you-mean", "config show --config {unknown_nested_toml}", "did you mean accommodation.gamma?"),
    C("config-key-in-the-wrong-section", "config show --config {toplevel_gamma_toml}", "gamma",
      "did you mean accommodation.gamma?"),
    C("probe-set-section-typo", "probe --seconds 0.5 --set acommodation.gamma=0.4", "acommodation",
      "did you mean [accommodation]?"),
    C("probe-set-key-typo", "probe --seconds 0.5 --set descent.hover_hieght_m=0.004", "hover_hieght_m",
      "did you mean descent.hover_height_m?"),
    C("collect-second-config-is-checked", "collect --out {work}/c.h5 --trials 1 --workers 0 --no-progress "
      "--config {unknown_nested_toml} --config {gamma_toml}", "gama", absent=("{work}/c.h5",)),
    C("collect-second-config-gamma", "collect --out {work}/c.h5 --trials 1 --workers 0 --no-progress "
      "--config {hover_ok_toml} --config {gamma_toml}", "accommodation.gamma", absent=("{work}/c.h5",)),
    # ---------------------------------------------------------------- inputs of the wrong kind
    C("probe-config-is-an-h5", "probe --seconds 0.5 --config {garbage_h5}", "garbage.h5", "HDF5 file", "not a TOML"),
    C("evaluate-skill-is-a-folder", "evaluate --skill {dir} --controller lfd --trials 1 --workers 1", "--skill",
      "is a folder", "dmp fit"),
    C("render-skill-is-a-folder", "render --out {work}/v.gif --size 32x32 --fps 1 --skill {dir}", "--skill",
      "is a folder", absent=("{work}/v.gif",)),
]

# Every command: an unknown option, a malformed --config and an unknown key in it.
for _cmd, (_argv, _outs) in WORKING.items():
    _slug = _cmd.replace(" ", "-")
    CASES.append(C(f"{_slug}-unknown-option", f"{_argv} --bogus", "--bogus", absent=_outs))
    CASES.append(C(f"{_slug}-config-malformed", f"{_argv} --config {{malformed_toml}}", "malformed TOML", absent=_outs))
    CASES.append(C(f"{_slug}-config-unknown-key", f"{_argv} --config {{unknown_toml}}", "bogus_key", "unknown key", absent=_outs))
# gamma outside (0, 1) on the commands that would run the controller
for _cmd in ("probe", "collect", "evaluate", "reproduce"):
    _argv, _outs = WORKING[_cmd]
    CASES.append(C(f"{_cmd}-config-gamma-out-of-range", f"{_argv} --config {{gamma_toml}}", "accommodation.gamma", absent=_outs))

assert len({c.id for c in CASES}) == len(CASES), "duplicate case ids"

#: cases run as real ``python -m insertkit`` processes: one per command's start-up path
#: (an unknown option on a valid invocation), the top level, and a missing file
SUBPROCESS: frozenset[str] = frozenset(
    {f"{cmd.replace(' ', '-')}-unknown-option" for cmd in WORKING}
    | {"top-unknown-option", "top-unknown-command", "config-missing-file", "dmp-fit-missing-file"}
)
assert SUBPROCESS <= {c.id for c in CASES}, "SUBPROCESS names a case that does not exist"


# --------------------------------------------------------------------------- inputs


def _write(path: Path, data: bytes | str) -> Path:
    path.write_bytes(data if isinstance(data, bytes) else data.encode())
    return path


def _make_skill_and_demo(root: Path) -> tuple[Path, Path]:
    """A valid demonstration CSV and skill file from the teacher's plan (no simulation)."""
    from insertkit.config import Config
    from insertkit.learning.demonstration import Demonstration, teacher_plan
    from insertkit.skills.dmp import CartesianDMP

    cfg = Config()
    dt = cfg.robot.control_period_s
    start = np.asarray(cfg.demo.start_position_m, dtype=float)
    pos = np.vstack([start, teacher_plan(cfg, start, seed=0, dt=dt)])
    demo = Demonstration(t=np.asarray(np.arange(len(pos)) * dt, dtype=np.float64), positions=pos, source="test")
    demo_csv = root / "demo.csv"
    demo.to_csv(demo_csv)
    skill = root / "skill.json"
    CartesianDMP.from_config(cfg.dmp).fit(demo).save(skill)
    return demo_csv, skill


def _synthetic_steady(n: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """(wrench (n, 6), d (n, 2)): a plausible rim contact, Fz ~ 9 N and moments ~ Fz * offset."""
    rng = np.random.default_rng(0)
    d = rng.uniform(-0.01, 0.01, (n, 2))
    wrench = np.column_stack([
        0.3 * d[:, 0] / 0.01, 0.3 * d[:, 1] / 0.01, 9.0 + 0.1 * rng.standard_normal(n),
        9.0 * d[:, 1], -9.0 * d[:, 0], 0.001 * rng.standard_normal(n),
    ]) + 0.01 * rng.standard_normal((n, 6))
    return wrench, d


def _make_dataset(path: Path) -> Path:
    """A small valid dataset through the real writer (2-row series: only the steady table matters)."""
    from insertkit.config import Config
    from insertkit.learning.dataset import DatasetWriter, TrialRecord

    wrench, d = _synthetic_steady()
    ts = {
        "time_s": np.array([0.0, 0.1]),
        "commanded_position": np.zeros((2, 3), np.float32),
        "measured_position": np.zeros((2, 3), np.float32),
        "wrench": np.zeros((2, 6), np.float32),
        "phase": np.zeros(2, np.int8),
    }
    with DatasetWriter(path, config=Config(), seed=0, planned_trials=len(d)) as writer:
        for i in range(len(d)):
            writer.append(TrialRecord(index=i, seed=i, d=d[i], steady_wrench=wrench[i], inserted=False,
                                      settle_time_s=1.5, reason="steady", max_force_n=9.0, timeseries=ts))
    return path


def _make_models(root: Path) -> dict[str, Path]:
    """A valid model directory (synthetic data) and three corrupted copies of it."""
    from insertkit.config import ModelConfig
    from insertkit.learning.models import MisalignmentModel

    wrench, d = _synthetic_steady()
    good = root / "model"
    cfg = ModelConfig(n_restarts_optimizer=0, hyperopt_points=24)
    MisalignmentModel(cfg, random_state=0).fit(wrench, d).save(good)
    out = {"model": good}
    edited = root / "model_edited"
    shutil.copytree(good, edited)
    text = (edited / "model.json").read_text()
    (edited / "model.json").write_text(text.replace('"n_train": 24', '"n_train": 23', 1))
    assert (edited / "model.json").read_text() != text
    out["model_edited"] = edited
    npz = root / "model_npz_edited"
    shutil.copytree(good, npz)
    raw = bytearray((npz / "arrays.npz").read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    (npz / "arrays.npz").write_bytes(bytes(raw))
    out["model_npz_edited"] = npz
    garbage = root / "model_garbage"
    shutil.copytree(good, garbage)
    _write(garbage / "model.json", b"\xff\x00{garbage")
    out["model_garbage"] = garbage
    return out


def _unwritable_folder(root: Path) -> Path | None:
    """A folder that refuses new files: a read-only one (not for root, who writes anywhere), else /proc."""
    import tempfile

    ro = root / "read_only"
    ro.mkdir()
    ro.chmod(0o555)
    for cand in (ro, Path("/proc")):
        if not cand.is_dir():
            continue
        try:
            with tempfile.TemporaryFile(dir=cand):
                pass
        except OSError:
            return cand
    return None


@pytest.fixture(scope="module")
def registered() -> set[str]:
    """Command names that ``insertkit --help`` lists (groups and plain commands)."""
    env = dict(os.environ, COLUMNS="200", NO_COLOR="1", TERM="dumb")
    r = subprocess.run([sys.executable, "-m", "insertkit", "--help"], capture_output=True, text=True, env=env, timeout=TIMEOUT_S)
    assert r.returncode == 0, r.stderr
    names = set(re.findall(r"^\W*([a-z][a-z-]+)\s{2,}", r.stdout, flags=re.M))
    assert {"probe", "collect", "evaluate"} <= names, f"could not parse `insertkit --help`:\n{r.stdout}"
    return names


#: commands that may not be registered in every install: their cases skip until they are
PENDING = frozenset({"train", "model-report"})


def _needed(case: Case, registered: set[str]) -> bool:
    top = case.command.split(" ")[0]
    return top not in PENDING or top in registered


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory, registered: set[str]) -> dict[str, str]:
    """Every input file the cases refer to, by name."""
    root = tmp_path_factory.mktemp("bad_input")
    f: dict[str, Path] = {"dir": root / "a_dir", "missing": root / "no_such_folder"}
    f["dir"].mkdir()
    f["a_file"] = _write(root / "a_file", "just a file\n")
    f["garbage_h5"] = _write(root / "garbage.h5", b"\x89HDF\r\n\x1a\n" + bytes(range(256)) * 4)
    f["garbage_json"] = _write(root / "garbage.json", b"\xff\xfe\x00{{{ not json")
    f["garbage_csv"] = _write(root / "garbage.csv", b"\x00\x01\x02,,\xff\n\x80garbage")
    f["empty_json"] = _write(root / "empty.json", "{}\n")
    f["nan_csv"] = _write(root / "nan.csv", "t,x,y,z\n0,0,0,0.1\n0.1,nan,0,0.09\n0.2,0,0,0.08\n0.3,0,0,0.07\n")
    f["one_row_csv"] = _write(root / "one_row.csv", "t,x,y,z\n0,0,0,0.1\n")
    f["no_z_csv"] = _write(root / "no_z.csv", "t,x,y\n0,0,0\n0.1,0,0\n0.2,0,0\n0.3,0,0\n")
    import h5py

    with h5py.File(root / "foreign.h5", "w") as h:
        h["x"] = np.arange(3.0)
        h.attrs["made_by"] = "someone else"
    f["foreign_h5"] = root / "foreign.h5"
    f["malformed_toml"] = _write(root / "malformed.toml", "seed = [[[\n")
    f["unknown_toml"] = _write(root / "unknown.toml", "bogus_key = 1\n")
    f["unknown_nested_toml"] = _write(root / "unknown_nested.toml", "[accommodation]\ngama = 0.5\n")
    f["gamma_toml"] = _write(root / "gamma.toml", "[accommodation]\ngamma = 1.5\n")
    f["gamma0_toml"] = _write(root / "gamma0.toml", "[accommodation]\ngamma = 0.0\n")
    f["gamma_str_toml"] = _write(root / "gamma_str.toml", '[accommodation]\ngamma = "abc"\n')
    f["peg_toml"] = _write(root / "peg.toml", "[geometry]\npeg_diameter_m = 0.022\n")
    f["stiffness_toml"] = _write(root / "stiffness.toml", "[robot]\nstiffness_n_per_mm = [-1.0, 10.0, 2.0]\n")
    f["trials0_toml"] = _write(root / "trials0.toml", "[exploration]\ntrials = 0\n")
    f["hover_mm_toml"] = _write(root / "hover_mm.toml", "[descent]\nhover_height_m = 4\n")  # 4 mm typed as 4 m
    f["hover_ok_toml"] = _write(root / "hover_ok.toml", "[descent]\nhover_height_m = 0.005\n")
    f["section_typo_toml"] = _write(root / "section_typo.toml", "[acommodation]\ngamma = 0.6\n")
    f["toplevel_gamma_toml"] = _write(root / "toplevel_gamma.toml", "gamma = 0.6\n")
    unwritable = _unwritable_folder(root)
    if unwritable is not None:
        f["unwritable"] = unwritable
    f["binary_toml"] = _write(root / "binary.toml", bytes(range(128, 256)))
    f["demo_csv"], f["skill"] = _make_skill_and_demo(root)
    data = json.loads(f["skill"].read_text())
    data["version"] = 99
    f["skill_v99"] = _write(root / "skill_v99.json", json.dumps(data))
    try:
        f.update(_make_models(root))
    except ImportError:  # the model module has not landed: those cases skip
        pass
    if {"train", "model-report"} & registered:  # a valid dataset, so that only the bad argument is wrong
        f["dataset"] = _make_dataset(root / "dataset.h5")
    return {k: str(v) for k, v in f.items()}


# --------------------------------------------------------------------------- running


@dataclass
class Outcome:
    returncode: int | None
    stdout: str
    stderr: str
    argv: list[str]
    missing_outputs: list[str] = field(default_factory=list)  # absent paths that exist
    how: str = "in-process"


class _Timeout(BaseException):
    """Raised by the alarm in a case run in this process: the command started working."""


@contextlib.contextmanager
def _alarm(seconds: float) -> Iterator[None]:
    """Raise :class:`_Timeout` in the main thread after ``seconds`` (SIGALRM; none where unsupported)."""
    if not hasattr(signal, "SIGALRM"):
        yield
        return

    def _ring(signum: int, frame: object) -> None:
        raise _Timeout

    old = signal.signal(signal.SIGALRM, _ring)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def _prepare(case: Case, inputs: dict[str, str], work_root: Path) -> tuple[Path, dict[str, str], list[str]]:
    """The case's own folder (with its copies), the template names and the argv."""
    work = work_root / case.id
    work.mkdir(parents=True)
    names = dict(inputs, work=str(work))
    for src, dst in case.copy:
        shutil.copy(inputs[src], work / dst)
    return work, names, [a.format(**names) for a in case.argv]


def _absent_but_there(case: Case, names: dict[str, str]) -> list[str]:
    return [p.format(**names) for p in case.absent if Path(p.format(**names)).exists()]


def _run_subprocess(case: Case, inputs: dict[str, str], work_root: Path) -> Outcome:
    work, names, argv = _prepare(case, inputs, work_root)
    env = dict(os.environ, **ENV)
    try:
        r = subprocess.run(
            [sys.executable, "-m", "insertkit", *argv], capture_output=True, text=True, env=env,
            timeout=TIMEOUT_S, cwd=work, stdin=subprocess.DEVNULL,
        )
        out = Outcome(r.returncode, r.stdout, r.stderr, argv, how="subprocess")
    except subprocess.TimeoutExpired as exc:
        why = f"TIMEOUT after {TIMEOUT_S} s: the command started working"
        out = Outcome(None, str(exc.stdout or ""), why, argv, how="subprocess")
    out.missing_outputs = _absent_but_there(case, names)
    return out


def _run_in_process(case: Case, inputs: dict[str, str], work_root: Path) -> Outcome:
    """``main(argv)`` here, as the console script would run it, with its output captured."""
    from unittest import mock

    from insertkit.cli import main

    work, names, argv = _prepare(case, inputs, work_root)
    stdout, stderr = io.StringIO(), io.StringIO()
    rc: int | None = None
    here = Path.cwd()
    os.chdir(work)
    try:
        with mock.patch.dict(os.environ, ENV), contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
            try:
                with _alarm(IN_PROCESS_TIMEOUT_S):
                    rc = main(argv)
            except _Timeout:
                stderr.write(f"TIMEOUT after {IN_PROCESS_TIMEOUT_S} s: the command started working\n")
            except BaseException:  # noqa: BLE001 - an escaped exception (even SystemExit) is the failure shown
                stderr.write(traceback.format_exc())
    finally:
        os.chdir(here)
    out = Outcome(rc, stdout.getvalue(), stderr.getvalue(), argv)
    out.missing_outputs = _absent_but_there(case, names)
    return out


def _runnable(case: Case, inputs: dict[str, str], registered: set[str]) -> bool:
    """Registered, and every input file it names could be made here."""
    return _needed(case, registered) and all(
        m.group(1) in inputs for a in case.argv for m in re.finditer(r"\{(\w+)\}", a) if m.group(1) != "work"
    )


@pytest.fixture(scope="module")
def work_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("bad_input_runs")


@pytest.fixture(scope="module")
def subprocess_outcomes(
    request: pytest.FixtureRequest, inputs: dict[str, str], registered: set[str], work_root: Path,
) -> Iterator[dict[str, Future[Outcome]]]:
    """Start the selected :data:`SUBPROCESS` cases at once (one process per core); futures by case id.

    They run in the background while the in-process cases run in the main thread.
    """
    specs = [getattr(item, "callspec", None) for item in request.session.items]
    selected = {s.params["case"].id for s in specs if s is not None and isinstance(s.params.get("case"), Case)}
    todo = [c for c in CASES if c.id in SUBPROCESS and c.id in selected and _runnable(c, inputs, registered)]
    with ThreadPoolExecutor(max_workers=max(1, os.cpu_count() or 1)) as pool:
        yield {c.id: pool.submit(_run_subprocess, c, inputs, work_root) for c in todo}


def _param(case: Case):  # noqa: ANN202
    marks = [pytest.mark.xfail(strict=True, reason=case.bug)] if case.bug else []
    return pytest.param(case, id=case.id, marks=marks)


@pytest.mark.parametrize("case", [_param(c) for c in CASES])
def test_bad_input_exits_2_with_one_clear_line(
    case: Case, subprocess_outcomes: dict[str, Future[Outcome]], registered: set[str], inputs: dict[str, str], work_root: Path,
) -> None:
    if not _needed(case, registered):
        pytest.skip(f"`insertkit {case.command}` is not registered yet (not in `insertkit --help`)")
    if not _runnable(case, inputs, registered):
        pytest.skip("an input this case needs could not be made here (insertkit.learning.models missing?)")
    if case.id in SUBPROCESS:
        r = subprocess_outcomes[case.id].result()
    else:
        r = _run_in_process(case, inputs, work_root)
    shown = f"$ insertkit {' '.join(r.argv)}  ({r.how})\nexit {r.returncode}\n--- stdout:\n{r.stdout}\n--- stderr:\n{r.stderr}"
    assert "Traceback" not in r.stderr and "Traceback" not in r.stdout, shown
    assert r.returncode == 2, shown
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and ONE_LINE.match(lines[0]), "expected exactly one 'insertkit: error: ...' line on stderr\n" + shown
    missing = [k for k in case.keywords if k.lower() not in lines[0].lower()]
    assert not missing, f"the error line does not name {missing}\n" + shown
    assert r.stdout.strip() == "", "bad input must be rejected before any work (something was printed)\n" + shown
    assert not r.missing_outputs, f"outputs were written despite the bad input: {r.missing_outputs}\n" + shown


def test_every_listed_command_has_bad_input_cases(registered: set[str]) -> None:
    """A command added to `insertkit --help` without cases here fails this test."""
    covered = {c.command.split(" ")[0] for c in CASES if c.command}
    assert registered - {"help", "version"} <= covered, f"no bad-input cases for: {sorted(registered - covered)}"  # options, not commands
