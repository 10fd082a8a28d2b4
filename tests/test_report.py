"""``reproduce`` end to end with tiny counts: every artefact of REPORT.md exists and is consistent."""

import json
import tomllib

import numpy as np
import pytest
from _figure_capture import capture_saved_figures, data_lines, reference_lines, xdata, ydata

from insertkit.config import Config
from insertkit.evaluation.report import PAPER_TABLE_II, ReproduceCounts, reproduce


@pytest.mark.slow
def test_reproduce_writes_the_report(tmp_path, monkeypatch):
    # the smallest counts every stage still runs with: one trial per Table II cell (the seeded trial is the
    # same each run), 16 active trials (three curve points) beside 40 uniform ones (the held-out set)
    counts = ReproduceCounts(
        exploration_trials=40, moving_hole_trials=1, error_added_trials=1, camera_positions=4, active_trials=16
    )
    with capture_saved_figures(monkeypatch) as figures:
        res = reproduce(tmp_path, Config(), counts=counts, workers=1, seed=1, log=lambda m: None)
    for name in ("REPORT.md", "results.json", "fig3.png", "fig5.png", "fig6.png", "learning_curve.png",
                 "insertion_traces.png", "dmp.png", "skill.json", "data.h5", "model/model.json"):
        assert (tmp_path / name).exists(), name
    doc = json.loads((tmp_path / "results.json").read_text())
    assert doc["table2"].keys() >= {f"{p}/{c}" for p, c in PAPER_TABLE_II}
    assert doc["table2"]["error-added/lfd"]["successes"] == 0
    assert doc["fig3"]["gac_final_fz_n"] == pytest.approx(doc["fig3"]["predicted_force_n"], rel=0.02)
    assert doc["fig3"]["stiffness_reason"] == "force_limit"
    requested = {"moving-hole": counts.moving_hole_trials, "error-added": counts.error_added_trials}
    for key, entry in doc["table2"].items():
        assert entry["trials"] == requested[key.split("/")[0]], key
        assert 0 <= entry["successes"] <= entry["trials"]
    # the corrective loop beats the open-loop skill where the error is known to be there
    assert doc["table2"]["error-added/lfd+sl"]["successes"] > doc["table2"]["error-added/lfd"]["successes"]
    report = (tmp_path / "REPORT.md").read_text()
    assert "Table I" in report
    assert (tmp_path / "exploration_curves.png").exists() and "## Uniform and active exploration" in report
    assert doc["run"]["exploration_curves"]["n_trials"] == [8, 12, 16]
    # Table II shows our counts (from results.json) in the "ours" columns, beside the paper's
    rows = {cells[1]: cells[2:] for line in report.splitlines() if line.startswith("| ")
            for cells in [[c.strip() for c in line.split("|")]]}
    for protocol, name in (("moving-hole", "Moving the hole"), ("error-added", "Error added at known location")):
        ours_sl, paper_sl, ours_lfd, paper_lfd, ours_reg = rows[name][:5]
        for cell, controller in ((ours_sl, "lfd+sl"), (ours_lfd, "lfd"), (ours_reg, "lfd+sl[regression]")):
            e = doc["table2"][f"{protocol}/{controller}"]
            assert cell.startswith(f"{e['successes']}/{e['trials']} ("), (protocol, controller, cell)
        assert (paper_sl, paper_lfd) == tuple("{}/{}".format(*PAPER_TABLE_II[(protocol, c)]) for c in ("lfd+sl", "lfd"))
    # the run's config beside the report, and what was run
    cfg_back = Config.model_validate(tomllib.loads((tmp_path / "config.toml").read_text()))
    assert cfg_back == Config()
    assert doc["run"]["mode"] == "custom" and doc["run"]["seeds"]["master"] == 1
    for name in ("fig3", "fig5", "fig6", "learning_curve", "insertion_traces", "timeline", "dmp"):
        assert (tmp_path / f"{name}.svg").exists(), name
    assert doc["run"]["timeline_trial"]["protocol"] == "error-added"
    # spiral search and the one-shot strategy beside the paper's rows, with time
    assert {"error-added/spiral", "error-added/lfd+sl[oneshot]", "moving-hole/spiral"} <= doc["table2"].keys()
    assert "first contact to inserted" in report and "1200 x 30 s = 10 h" in report
    assert res["exploration"]["trials"] == counts.exploration_trials
    # Fig. 3: both controllers on every panel; the prediction and the force limits on Fz
    fz = figures["fig3.png"].axes[2]
    assert [ln.get_label() for ln in data_lines(fz)][:2] == ["accommodation (GAC)", "stiffness only"]
    stop = [ln for ln in data_lines(fz) if "stopped (force_limit)" in str(ln.get_label())]
    assert len(stop) == 1  # where the force limit ended the stiffness trace
    horizontal = [ln for ln in reference_lines(fz) if tuple(xdata(ln)) == (0.0, 1.0)]
    refs = sorted(float(ydata(ln)[0]) for ln in horizontal)
    vertical = [ln for ln in reference_lines(fz) if ln not in horizontal]
    assert len(vertical) == 1 and xdata(vertical[0])[0] == pytest.approx(xdata(stop[0])[0])  # the stop time
    safety = Config().safety  # the supervisor stops at the soft limit; both limits are drawn
    assert refs == pytest.approx(sorted([doc["fig3"]["predicted_force_n"], safety.soft_force_limit_n, safety.force_limit_n]))
    assert f"{safety.soft_force_limit_n:.4g} N" in report  # the caption names the soft limit that stopped it
    gac_fz = np.asarray(ydata(data_lines(fz)[0]))
    assert gac_fz[-1] == pytest.approx(doc["fig3"]["predicted_force_n"], rel=0.05)
    # the DMP figure: demonstration and the rollout to a goal moved by (+30, -20, 0) mm, per axis
    dmp = figures["dmp.png"].axes
    assert [ax.get_ylabel() for ax in dmp] == ["x [mm]", "y [mm]", "z [mm]"]
    for ax, shift_mm in zip(dmp, (30.0, -20.0, 0.0), strict=True):
        demo, rollout = data_lines(ax)
        assert ydata(rollout)[-1] - ydata(demo)[-1] == pytest.approx(shift_mm, abs=0.5)
    assert len(figures["insertion_traces.png"].axes[0].get_lines()) == 2 + 3 * counts.error_added_trials
    # "Seeing it": the side-by-side clip and the rendered camera (skipped only without offscreen GL)
    seeing = doc["seeing"]
    if not seeing["skipped"]:
        assert (tmp_path / "lfd_vs_lfd_sl.gif").exists() and "## Seeing it" in report
        assert seeing["moving_hole_trials"] == counts.moving_hole_trials and seeing["positions"] == counts.camera_positions
        assert seeing["detector_p95_mm"] < 0.15
    # a second run reuses the demonstration and resumes the (complete) dataset: its first three stages
    # (what a rerun of reproduce does before Table II) leave every file as it was and give the same
    # skill and model bytes, so the same seeded Table II follows
    _rerun_reuses_the_demo_and_resumes_the_data(tmp_path, counts)


def _rerun_reuses_the_demo_and_resumes_the_data(out, counts: ReproduceCounts) -> None:
    from insertkit.evaluation.pipeline import collect_exploration, demonstrate, fit_skill, train_model

    before = {p: (p.stat().st_mtime_ns, p.read_bytes()) for p in (out / "demo.csv", out / "data.h5")}
    demo = demonstrate(Config(), path=out / "demo.csv", seed=1)
    fit_skill(Config(), demo, path=out / "skill-again.json")
    assert (out / "skill-again.json").read_bytes() == (out / "skill.json").read_bytes()
    collect_exploration(Config(), path=out / "data.h5", trials=counts.exploration_trials, workers=1, seed=1)
    assert {p: (p.stat().st_mtime_ns, p.read_bytes()) for p in before} == before  # nothing re-run, nothing rewritten
    train_model(Config(), data_path=out / "data.h5", model_dir=out / "model-again", seed=1)
    for name in ("model.json", "arrays.npz"):
        assert (out / "model-again" / name).read_bytes() == (out / "model" / name).read_bytes(), name


# --------------------------------------------------------------------------- say what was run


def _report_doc() -> dict:
    from test_results import _doc

    doc = _doc()
    doc["model_report"].update(
        sign_accuracy_ci95={"x": [0.85, 0.97], "y": [0.89, 0.99]},
        table1={"n_train": 40, "n_test": 14, "test_fraction": 0.25, "n_model_points": 40, "sign_correct": {"x": 13, "y": 13}},
        counts={"n_trials": 60, "n_inserted": 4, "n_not_settled": 2, "n_contact": 54},
        rmse_mm_by_bin={"edges_mm": [0, 5, 10], "x": [0.3, 0.1], "y": [0.4, 0.1], "n_models": 3, "n_test_per_bin": [3, 9],
                        "n_test_beyond_r": 2, "trend": {a: {"spearman": -1.0, "first_mm": 0.3, "last_mm": 0.1, "grows": False}
                                                        for a in "xy"}},
    )
    doc["run"] = {
        "mode": "quick", "counts": doc["counts"], "seeds": {"master": 3, "teacher_stream": [3, 1000], "config_seed": 0},
        "command": "insertkit reproduce --out r --quick", "git": {"commit": "0123456789abcdef", "dirty": True},
        "versions": {"insertkit": "0.0.test", "numpy": "2.0"}, "config_file": "config.toml",
        "timeline_trial": {"protocol": "error-added", "trial": 4, "attempts": 3, "success": True},
    }
    return doc


def test_report_says_what_was_run(tmp_path):
    from insertkit.evaluation.report import write_report

    write_report(tmp_path / "REPORT.md", _report_doc(), Config())
    text = (tmp_path / "REPORT.md").read_text()
    assert "## What was run" in text and "`--quick`" in text
    assert "60 exploration trials, 9 moving-hole and 9 error-added" in text
    assert "master seed 3" in text and "(3, 1000)" in text and "config seed 0 overridden by --seed" in text
    assert "`0123456789ab` (with uncommitted changes)" in text and "numpy 2.0" in text
    assert "[`config.toml`](config.toml)" in text and "`insertkit reproduce --out r --quick`" in text
    # Table I: counts that add up, n_test and an interval per axis
    assert "| X | 0.931 | 0.850-0.970 | 14 | 0.97 |" in text
    assert "split 40 for training and 14 held out" in text and "4 inserted and 2 ended without a steady wrench" in text
    assert "trained on 300" not in text.lower()


def test_every_figure_has_a_caption_under_it_and_a_vector_copy(tmp_path):
    from insertkit.evaluation.report import write_report

    write_report(tmp_path / "REPORT.md", _report_doc(), Config())
    lines = (tmp_path / "REPORT.md").read_text().splitlines()
    images = [i for i, line in enumerate(lines) if line.startswith("![")]
    names = [lines[i].split("(")[1].rstrip(")") for i in images]
    assert {"fig3.png", "fig5.png", "fig6.png", "learning_curve.png", "insertion_traces.png", "timeline.png", "dmp.png"} <= set(names)
    for i, name in zip(images, names, strict=True):
        caption = lines[i + 2]
        assert caption.startswith("*") and len(caption) > 80, name
        assert name.replace(".png", ".svg") in caption


def test_fig6_text_compares_the_trend_with_the_papers(tmp_path):
    from insertkit.evaluation.report import write_report

    doc = _report_doc()
    write_report(tmp_path / "a.md", doc, Config())
    text = (tmp_path / "a.md").read_text()
    assert "The paper's Fig. 6 shows the RMSE growing with |d|" in text and "does not grow with |d|" in text
    for a in "xy":
        doc["model_report"]["rmse_mm_by_bin"]["trend"][a] = {"spearman": 0.9, "first_mm": 0.1, "last_mm": 0.4, "grows": True}
    write_report(tmp_path / "b.md", doc, Config())
    assert "grows with |d| as well" in (tmp_path / "b.md").read_text()


def test_run_manifest_names_mode_counts_seeds_commit_and_versions():
    from insertkit.evaluation.report import ReproduceCounts, run_manifest

    m = run_manifest(Config(), counts=ReproduceCounts.quick(), seed=5, workers=1, command="insertkit reproduce --quick")
    assert m["mode"] == "quick" and m["counts"]["exploration_trials"] == 300
    assert ReproduceCounts().mode == "full" and ReproduceCounts(10, 1, 1).mode == "custom"
    assert m["seeds"]["master"] == 5 and m["config_file"] == "config.toml"
    assert m["versions"]["numpy"] and m["versions"]["scipy"] and m["versions"]["mujoco"]
    assert m["git"] is None or len(m["git"]["commit"]) == 40

def test_the_report_names_the_world_variability_of_the_realistic_profile():
    from pathlib import Path

    from insertkit.config import Config, load_config
    from insertkit.evaluation.report import _variability_lines

    assert _variability_lines(Config()) == []
    cfg = load_config(Path(__file__).resolve().parents[1] / "configs" / "realistic.toml")
    text = "\n".join(_variability_lines(cfg))
    assert "## World variability" in text and "`friction` | (0.16, 0.47)" in text and "stiction" in text
