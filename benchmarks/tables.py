"""Regenerate BENCHMARKS.md (and README.md's results table) from ``benchmarks/results/*.json``.

    python benchmarks/tables.py            # rewrite BENCHMARKS.md and README's results block
    python benchmarks/tables.py --check    # exit 1 if either is not what the results files say

Each results file (see ``benchmarks/_results.py``) becomes one section, listed in the contents at the
top: its title, what it measures, the command that reproduces it, the machine (CPU, cores, load
average), the commit and the date, then its tables and notes. A file named in :data:`PARTS` (a share
of a run its parent merged) or :data:`VARIANTS` (a run of the same benchmark in another setting) is
drawn inside its parent's section, with its own command, commit and load; a file in :data:`LEFT_OUT`
(replaced by a later measurement) is only listed, with the reason. ``results`` is drawn as tables by
:func:`render`, never as JSON. README's block between ``<!-- results:start -->`` and
``<!-- results:end -->`` is the ``readme`` table of ``results/reproduce.json`` (the paper's rows),
with the machine and load but no commit.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RESULTS = HERE / "results"
BENCHMARKS_MD = ROOT / "BENCHMARKS.md"
README = ROOT / "README.md"
README_START, README_END = "<!-- results:start -->", "<!-- results:end -->"

#: Sections in this order; results files not named here follow, by name.
ORDER = (
    "reproduce", "reproduce_full", "insertion_time", "parts", "variability", "tilt", "yaw", "bench_tight_fit",
    "bench_wedging", "bench_robustness", "faults", "ur5e", "bench_ur_emulator", "exploration_robot_time",
    "bench_learning", "bench_insert", "bench_record", "bench_ros2", "check_mcap_recording", "sim", "control", "dmp",
    "predict_latency", "render", "startup",
)

#: Results files drawn inside another's section, with the label their rows carry there. A part is one
#: share of a run that its parent merged (its numbers are already in the parent's results); a variant
#: is a run of the same benchmark in another setting, whose rows are drawn beside the parent's.
PARTS = {
    "bench_insert_point_overhead": "bench_insert",
    "bench_insert_ur5e": "bench_insert",
    "bench_insert_success_point": "bench_insert",
    "bench_insert_success_ur5e": "bench_insert",
    "bench_ros2_base": "bench_ros2",
    "bench_ros2_part0": "bench_ros2",
    "bench_ros2_part1": "bench_ros2",
    "bench_ros2_part3": "bench_ros2",
    "bench_ros2_part4": "bench_ros2",
}
VARIANTS = {
    "bench_tight_fit": ("up to 5 recoveries, the moment against its free-space zero, the horizontal command held", {
        "bench_tight_fit_gain0.8": "up to 3 recoveries, realignment gain 0.8 (an earlier commit)",
        "bench_tight_fit_grid": "clearance and chamfer grid, 10 trials (an earlier commit)",
        "bench_tight_fit_loop": "the whole loop on the cell, 40 error-added trials (before the bore's latch let go of "
                                "a rim slid out over the flat top)",
    }),
    "bench_ur_emulator": ("UR-like F/T sensor", {"bench_ur_emulator_ideal_sensor": "ideal F/T sensor"}),
    "bench_learning": ("the benchmark's runs", {"bench_learning_real2000": "2,000 real trials, insertkit train end to end"}),
    "bench_robustness": ("every world and variant, 10 trials per cell", {
        "bench_robustness_guards": "nominal models, 20 trials per cell, the gross stop against every earlier reading, "
                                   "the camera's bound",
        "bench_robustness_guards_last_step": "the same cells with the gross stop on the last step only",
        "bench_robustness_guards_before": "the same cells before any gross stop",
    }),
}

#: Results files kept in benchmarks/results/ but not drawn: a later measurement replaces their numbers.
LEFT_OUT = {
    "table2": "Table II at 500 trials per protocol on the point robot, measured before the obstacle guard and "
              "the clear zone changed the controller; Table II on the current controller is in the two "
              "reproduce sections, and at 500 trials per protocol on the simulated UR5e.",
    "models": "collection, training and prediction times from the earlier notebook; the GP's fit time and "
              "one prediction's latency are re-measured in predict_latency and in bench_learning's scale runs.",
    "bench_tight_fit_axes_z": "1000 tight-fit trials on the bore contact before its edge ramp and the jam "
                              "realignment were changed; bench_tight_fit holds the run on the current contact.",
}

#: A title and one sentence for the benchmarks whose results file carries neither.
TITLES = {
    "bench_insert": "insertkit insert: success and per-call overhead",
    "bench_learning": "Learning from few trials (active exploration) and from many (sparse GP)",
    "bench_record": "demo --record against the scripted teacher",
    "bench_robustness": "Robustness: worlds the model was not trained in",
    "bench_ros2": "The ROS 2 backend against ros2-sim, beside the in-process backend",
    "bench_tight_fit": "Tight fits: friction, wedging and jamming in the bore",
    "bench_ur_emulator": "The real UR client (ur_rtde) against the UR controller emulator",
    "bench_wedging": "The simulated wedging threshold against Whitney's condition",
    "check_mcap_recording": "An evaluation's MCAP recording checked against its JSON",
}
ABOUT = {
    "bench_insert": "`insertkit insert` in the cell at goals with the error-added protocol's camera error: "
                    "success per backend, the CLI's cost per call beyond the insertion, and the cost per goal "
                    "of a batch in one process.",
    "bench_learning": "Held-out direction accuracy and regression error against the number of exploration "
                      "trials, active against uniform collection per part; then exact and inducing-point GPs "
                      "fitted on 2,000 to 100,000 trials (fit time, memory, one prediction's latency).",
    "bench_record": "Two demonstrations from one seed, the scripted teacher's and a hand-guided `demo "
                    "--record`, each fitted to a DMP and run through Table II's LfD+SL protocol.",
    "bench_robustness": "Error-added trials in worlds one sensor or cell change away from the training cell, "
                        "with the nominal model, after `calibrate` and after retraining there, for the sign "
                        "and the one-shot strategies.",
    "bench_ros2": "An error-added LfD+SL evaluation through `robot.backend = \"ros2\"` against `insertkit "
                  "ros2-sim` on loopback, recorded to MCAP, beside the same trials in process and a static "
                  "probe of the contact force.",
    "bench_tight_fit": "The final descent into a tight bore on the compliant-wrist point robot with the "
                       "two-point bore contact: success, time and peak force with and without jam recovery, "
                       "and across clearances and chamfers.",
    "bench_ur_emulator": "The unmodified ur_rtde client through insertkit's ur-rtde backend against `insertkit "
                         "ur-emulator` on loopback (not a UR, not URSim): loop timing, static probes, "
                         "collection, training and an error-added evaluation.",
    "bench_wedging": "The smallest tilt at which the simulated peg wedges, bisected, against Whitney's exact "
                     "planar wedging tilt, for four clearance ratios and three friction coefficients.",
    "check_mcap_recording": "A 20-trial evaluation's MCAP recording against its JSON: one wrench and one pose "
                            "message per control tick, and each attempt's reading recomputed from the "
                            "recorded window.",
}

#: Keys whose values are per-trial records: counted, never drawn.
PER_TRIAL = frozenset({"per_trial", "per_goal", "failures", "attempt_log"})
#: Cells drawn as one "key n, key n" text (counts by outcome).
COUNTS = frozenset({"reasons"})
#: Longest list of objects drawn row by row; longer lists are counted.
MAX_ROWS = 20
#: Document keys that are not results or their provenance, drawn as the section's settings line.
META = frozenset({"benchmark", "title", "command", "machine", "machines", "commit", "date_utc", "date", "results",
                  "readme", "notes", "note", "targets", "description", "transcribed", "source", "notebook_commit",
                  "per_trial", "script", "merged_from", "commands_of_the_shares", "runs", "_file"})

HEADER = """# Benchmarks

Current results, one section per benchmark, generated by `python benchmarks/tables.py` from the
results files in `benchmarks/results/` (do not edit this file by hand: re-run the benchmark, then
the command). Each section says what the benchmark measures, the command that reproduces it, and
the machine (CPU, cores, load average while it ran), the commit and the date. Sections transcribed
from the earlier benchmark notebook say so and name the commit their numbers were measured at;
they are kept where no later run has measured the same thing. Per-trial records stay in the
results files. Earlier runs and superseded numbers are in `CHANGELOG.md`. None of these runs in
the test suite.

Timings are medians unless a column says otherwise, on shared machines whose load each section
gives: compare timings only within one table (one machine, one load). CPU columns count this
process's CPU time; wall columns include the time other processes held the cores.
"""


def load_results(folder: Path | None = None) -> list[dict[str, Any]]:
    """Every results file of ``folder`` (default: :data:`RESULTS`), in :data:`ORDER`; SystemExit names a malformed one."""
    folder = RESULTS if folder is None else folder
    docs = []
    for path in sorted(folder.glob("*.json")):
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            raise SystemExit(f"{path}: not readable JSON ({exc})") from None
        missing = [k for k in ("benchmark", "command", "machine", "commit", "results") if k not in doc]
        if missing:
            raise SystemExit(f"{path}: missing keys {missing}")
        doc["_file"] = path.name
        docs.append(doc)
    rank = {n: i for i, n in enumerate(ORDER)}
    return sorted(docs, key=lambda d: (rank.get(d["benchmark"], len(rank)), d["benchmark"]))


def fmt(v: Any) -> str:
    """A cell: a float as written when 6 significant digits hold it, else to 4 (whole above 1000); lists joined by ' / '."""
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        text = format(v, ".6g")
        if float(text) != v:  # a raw measurement: more digits than it has meaning
            text = str(round(v)) if abs(v) >= 1000 else format(v, ".4g")
        return text + ".0" if text.lstrip("-").isdigit() and abs(v) < 1000 else text  # 9.0, not 9: a measured value
    if isinstance(v, list) and all(not isinstance(x, (dict, list)) for x in v):
        return " / ".join(fmt(x) for x in v) if v else "-"
    if isinstance(v, dict) and all(_scalar(x) for x in v.values()):
        return ", ".join(f"{k} {fmt(x)}" for k, x in v.items()) or "-"
    if isinstance(v, (dict, list)):
        raise ValueError("a nested value is drawn as a table, not a cell")
    return str(v).replace("|", "\\|").replace("\n", " ")


def _scalar(v: Any) -> bool:
    return not isinstance(v, (dict, list)) or (isinstance(v, list) and all(not isinstance(x, (dict, list)) for x in v))


def _table(columns: list[str], rows: list[list[Any]]) -> list[str]:
    out = ["| " + " | ".join(fmt(c) for c in columns) + " |", "|" + "---|" * len(columns)]
    out += ["| " + " | ".join(fmt(c) for c in row) + " |" for row in rows]
    return out


def _flat(obj: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """An object's cells (scalars; counts as one cell; where it has scalars, its objects of scalars as 'key.sub') and the rest."""
    cells: dict[str, Any] = {}
    rest: dict[str, Any] = {}
    own = any(_scalar(v) for v in obj.values())  # without scalars of its own, its objects are rows, not columns
    for k, v in obj.items():
        if _scalar(v):
            cells[k] = v
        elif isinstance(v, dict) and k in COUNTS and all(_scalar(x) for x in v.values()):
            cells[k] = v
        elif own and isinstance(v, dict) and v and all(_scalar(x) for x in v.values()):
            cells.update({f"{k}.{sub}": x for sub, x in v.items()})
        else:
            rest[k] = v
    return cells, rest


def records(value: Any, path: tuple[str, ...] = (), *, in_list: bool = False,
            ) -> tuple[list[tuple[tuple[str, ...], dict[str, Any]]], list[str]]:
    """The rows a results value holds, each (its path, its cells), and a line per list left out.

    Left out, by count: per-trial lists (:data:`PER_TRIAL`), lists longer than :data:`MAX_ROWS`, and
    the lists inside a row of a list (a breakdown of one row, which its own columns summarise).
    """
    rows: list[tuple[tuple[str, ...], dict[str, Any]]] = []
    skipped: list[str] = []
    if isinstance(value, dict):
        cells, rest = _flat(value)
        if cells:
            rows.append((path, cells))
        for k, v in rest.items():
            if k in PER_TRIAL or (isinstance(v, list) and (len(v) > MAX_ROWS or in_list)):
                skipped.append(f"{' / '.join((*path, k))} ({len(v)}{' per row' if in_list else ''})")
                continue
            sub, sk = records(v, (*path, k), in_list=in_list)
            rows += sub
            skipped += sk
    elif isinstance(value, list):
        for item in value:
            if isinstance(item, dict):
                sub, sk = records(item, path, in_list=True)
                rows += sub
                skipped += [x for x in sk if x not in skipped]
            else:
                rows.append((path, {"value": item}))
    else:
        rows.append((path, {"value": value}))
    return rows, skipped


def _alike(a: list[str], b: set[str]) -> bool:
    sa = set(a)
    return len(sa & b) >= 0.5 * len(sa | b)


def render(results: Any, level: int = 3) -> list[str]:
    """Markdown tables for a ``results`` value.

    An explicit ``{"columns": [...], "rows": [[...], ...]}`` is drawn as given. Anything else becomes rows:
    every object with scalar members is one row, labelled by its path of keys, with its objects of scalars
    flattened into 'key.sub' columns; a list of objects is a row per object. Rows with mostly the same
    columns share a table (under a heading of the path they share), so that the same quantities of
    different runs stand side by side. A table of at most three rows and more than eight columns is
    drawn transposed (a row per quantity, a column per run). Per-trial lists are counted, not drawn.
    """
    if isinstance(results, dict) and set(results) >= {"columns", "rows"}:
        return _table(list(results["columns"]), [list(r) for r in results["rows"]])
    rows, skipped = records(results)
    groups: list[tuple[list[str], list[tuple[tuple[str, ...], dict[str, Any]]]]] = []
    for path, cells in rows:
        for cols, members in groups:
            if members[-1][0] == path or (len(members[0][0]) == len(path) and _alike(cols, set(cells))):  # a list's rows stay together
                cols += [c for c in cells if c not in cols]
                members.append((path, cells))
                break
        else:
            groups.append((list(cells), [(path, cells)]))
    lines: list[str] = []
    for cols, members in groups:
        paths = [p for p, _ in members]
        common = 0
        while all(len(p) > common for p in paths) and len({p[common] for p in paths}) == 1:
            common += 1
        tail = 0  # a shared last key (the same quantity of different runs) joins the heading too
        if len(members) > 1:
            while all(len(p) > common + tail for p in paths) and len({p[-1 - tail] for p in paths}) == 1:
                tail += 1
        labels = [" / ".join(p[common:len(p) - tail]) for p in paths]
        shared = " / ".join((*paths[0][:common], *paths[0][len(paths[0]) - tail:]))
        if shared and (len(members) > 1 or not labels[0]):
            lines += ["", f"{'#' * level} {shared}", ""]
        elif lines:
            lines.append("")
        if len(members) == 1 and not labels[0]:
            lines += _table(["quantity", "value"], [[c, members[0][1].get(c)] for c in cols])
        elif len(members) <= 3 and len(cols) > 8:
            lines += _table(["", *labels], [[c, *(m.get(c) for _, m in members)] for c in cols])
        elif any(labels):
            lines += _table(["", *cols], [[lab, *(m.get(c) for c in cols)] for lab, (_, m) in zip(labels, members, strict=True)])
        else:
            lines += _table(cols, [[m.get(c) for c in cols] for _, m in members])
    if skipped:
        lines += ["", "In the results file, not drawn here (count): " + "; ".join(skipped) + "."]
    return lines[1:] if lines and lines[0] == "" else lines


def _load(m: Any) -> str:
    if not isinstance(m, dict):
        return str(m)
    load, start = m.get("load_average"), m.get("load_average_start")
    parts = [str(m.get("cpu", "unknown CPU")), f"{m['cores']} cores" if m.get("cores") else None]
    if load is not None:
        parts.append(f"load average {fmt(start)} at the start, {fmt(load)} at the end" if start is not None
                     else f"load average {fmt(load)}")
    return ", ".join(p for p in parts if p)


def _commit(doc: dict[str, Any]) -> str:
    c = doc.get("commit") or doc.get("notebook_commit")
    return str(c)[:7] if c and len(str(c)) == 40 else str(c) if c else "unknown"


def footer(doc: dict[str, Any], *, with_commit: bool = True) -> str:
    """One line: the machine and its load, the commit, the date; for a transcribed file, where it came from."""
    bits = [f"machine: {_load(doc['machine'])}"]
    if with_commit:
        if doc.get("transcribed"):
            bits.append(f"measured at commit {_commit(doc)}" if doc.get("commit") else
                        f"recorded in the notebook at commit {_commit(doc)}")
        else:
            bits.append(f"commit {_commit(doc)}")
    date = doc.get("date_utc") or doc.get("date")
    if isinstance(date, list):
        bits.append("runs of " + ", ".join(map(str, date)))
    elif date:
        bits.append(f"{date} UTC" if "+" not in str(date) else str(date))
    if isinstance(doc.get("machines"), list) and len(doc["machines"]) > 1:
        bits.append("load averages of its runs: " + "; ".join(fmt(m.get("load_average")) for m in doc["machines"]))
    if doc.get("transcribed"):
        bits.append(f"transcribed from {doc.get('source', 'the earlier notebook')}")
    return "*" + "; ".join(bits) + "*"


def title(doc: dict[str, Any]) -> str:
    return doc.get("title") or TITLES.get(doc["benchmark"]) or doc["benchmark"]


def slug(text: str) -> str:
    """The anchor of a heading, as both GitHub and Python-Markdown's toc make it for these titles."""
    text = re.sub(r"[^\w\s-]", "", text.strip().lower())
    return re.sub(r"\s", "-", text)


def _command(command: str) -> list[str]:
    """The command that reproduces a section: inline, or a shell block when it is several commands."""
    steps = [c.strip() for line in command.splitlines() for c in line.split(" ; ")]
    return [f"`{command}`"] if len(steps) == 1 else ["```bash", *steps, "```"]


def _settings(doc: dict[str, Any]) -> list[str]:
    extra = {k: v for k, v in doc.items() if k not in META and _scalar(v)}
    return ["Settings: " + "; ".join(f"{k} {fmt(v)}" for k, v in extra.items()) + "."] if extra else []


def _runs_table(docs: list[dict[str, Any]], role: dict[str, str]) -> list[str]:
    rows = [[f"`{d['_file']}`", role.get(d["benchmark"], ""), f"`{d['command']}`", _commit(d), _load(d["machine"]),
             d.get("date_utc") or d.get("date")] for d in docs]
    return _table(["results file", "in this section", "command", "commit", "machine", "date"], rows)


def section(doc: dict[str, Any], parts: list[dict[str, Any]] | None = None,
            variants: list[tuple[str, dict[str, Any]]] | None = None) -> list[str]:
    """A benchmark's section: title, what it measures, command, machine and commit, its tables, its notes.

    ``parts`` (shares its results merged) are listed with their command, commit and load; ``variants``
    (label, file) have their rows drawn beside the parent's, each row labelled by its run.
    """
    lines = [f"## {title(doc)}", ""]
    about = doc.get("description") or ABOUT.get(doc["benchmark"])
    if about:
        lines += [about, ""]
    if doc.get("transcribed"):
        at = (f"measured at commit {_commit(doc)}" if doc.get("commit") else
              f"recorded in the notebook at commit {_commit(doc)}")
        lines += [f"**Transcribed** from the earlier notebook, not re-run: the latest measurement of these "
                  f"quantities, {at}.", ""]
    lines += [*_command(doc["command"]), "", footer(doc), ""]
    lines += [*_settings(doc)] + ([""] if _settings(doc) else [])
    if variants:
        label = VARIANTS[doc["benchmark"]][0]
        results = {label: doc["results"], **{lab: d["results"] for lab, d in variants}}
    else:
        results = doc["results"]
    lines += render(results)
    if doc.get("targets"):
        lines += ["", "Targets: " + "; ".join(f"{k}: {fmt(v)}" for k, v in doc["targets"].items()) + "."]
    for note in [*doc.get("notes", []), *([doc["note"]] if isinstance(doc.get("note"), str) else [])]:
        lines += ["", note]
    if parts or variants:
        role = {doc["benchmark"]: "merges the shares below"}
        role.update({d["benchmark"]: "a share, merged above" for d in parts or []})
        role.update({d["benchmark"]: f"rows '{lab}'" for lab, d in variants or []})
        if variants:
            role[doc["benchmark"]] = f"rows '{VARIANTS[doc['benchmark']][0]}'"
        lines += ["", "The runs of this section:", "",
                  *_runs_table([doc, *(parts or []), *(d for _, d in variants or [])], role)]
    return [*lines, ""]


def _arrange(docs: list[dict[str, Any]]) -> list[tuple[dict[str, Any], list[dict[str, Any]], list[tuple[str, dict[str, Any]]]]]:
    """The sections: each top-level file with its parts and variants, in :data:`ORDER`."""
    by_name = {d["benchmark"]: d for d in docs}
    inner = set(PARTS) | {n for _, vs in VARIANTS.values() for n in vs}
    out = []
    for d in docs:
        name = d["benchmark"]
        if name in inner or name in LEFT_OUT:
            continue
        parts = [by_name[n] for n, parent in PARTS.items() if parent == name and n in by_name]
        variants = [(lab, by_name[n]) for n, lab in VARIANTS.get(name, ("", {}))[1].items() if n in by_name]
        out.append((d, parts, variants))
    return out


def benchmarks_md(docs: list[dict[str, Any]]) -> str:
    lines = [HEADER]
    if not docs:
        lines.append("No results files yet: run a benchmark in `benchmarks/`.\n")
        return "\n".join(lines).rstrip() + "\n"
    sections = _arrange(docs)
    left = [d for d in docs if d["benchmark"] in LEFT_OUT]
    lines += ["## Contents", ""]
    lines += [f"* [{title(d)}](#{slug(title(d))})" for d, _, _ in sections]
    if left:
        lines.append(f"* [Results files not drawn here](#{slug('Results files not drawn here')})")
    lines.append("")
    for d, parts, variants in sections:
        lines += section(d, parts, variants)
    if left:
        lines += ["## Results files not drawn here", "",
                  "Kept in `benchmarks/results/`; a later measurement replaces their numbers.", ""]
        lines += [f"* `{d['_file']}` ({_commit(d)}): {LEFT_OUT[d['benchmark']]}" for d in left]
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def readme_block(docs: list[dict[str, Any]]) -> str | None:
    """README's results table: the ``readme`` rows of results/reproduce.json, and their machine."""
    doc = next((d for d in docs if d["benchmark"] == "reproduce"), None)
    if doc is None or "readme" not in doc:
        return None
    lines = render(doc["readme"])
    lines += ["", footer(doc, with_commit=False).replace("*machine:", "*Measured on", 1)]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only check that the files are up to date (exit 1 if not)")
    args = ap.parse_args(argv)
    docs = load_results()
    want = {BENCHMARKS_MD: benchmarks_md(docs)}
    block = readme_block(docs)
    if block is not None:
        text = README.read_text(encoding="utf-8")
        if README_START in text and README_END in text:
            head, rest = text.split(README_START, 1)
            want[README] = head + README_START + "\n" + block + "\n" + README_END + rest.split(README_END, 1)[1]
    stale = [p for p, t in want.items() if not p.exists() or p.read_text(encoding="utf-8") != t]
    if args.check:
        for p in stale:
            print(f"{p.name} is stale: run python benchmarks/tables.py", file=sys.stderr)
        return 1 if stale else 0
    for p in stale:
        p.write_text(want[p], encoding="utf-8")
    print(f"{len(docs)} results files; " + (", ".join(f"rewrote {p.name}" for p in stale) or "nothing changed"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
