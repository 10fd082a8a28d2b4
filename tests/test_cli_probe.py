"""The probe command as a user runs it, and bad input on the command line."""

import json
import subprocess
import sys

import pytest
from typer.testing import CliRunner

from insertkit.cli import app

runner = CliRunner()


def test_probe_rim_json_and_plot(tmp_path):
    out, png = tmp_path / "p.json", tmp_path / "fig3.png"
    r = runner.invoke(app, ["probe", "--dx", "5", "--dy", "-3", "--json", str(out), "--plot", str(png)])
    assert r.exit_code == 0, r.output
    doc = json.loads(out.read_text())
    assert doc["inserted"] is False and doc["reason"] == "steady"
    assert len(doc["steady_wrench"]) == 6
    assert doc["steady_wrench"][2] == pytest.approx(doc["predicted_force_n"], rel=0.03)
    assert doc["steady_wrench"][4] < 0 < doc["steady_wrench"][3] * -1 + 1  # dx>0 -> My<0
    assert doc["settle_time_s"] > 0 and doc["max_force_n"] < 30
    assert png.stat().st_size > 10_000


def test_probe_inserts_when_aligned(tmp_path):
    out = tmp_path / "p.json"
    r = runner.invoke(app, ["probe", "--dx", "0.3", "--json", str(out)])
    assert r.exit_code == 0, r.output
    doc = json.loads(out.read_text())
    assert doc["inserted"] is True and doc["settle_time_s"] is None
    assert doc["settled"] is False and len(doc["steady_wrench"]) == 6
    assert abs(doc["steady_wrench"][2]) < 1.0  # in the hole: no contact force


def test_stiffness_probe_hits_force_limit(tmp_path):
    out = tmp_path / "p.json"
    r = runner.invoke(app, ["probe", "--dx", "5", "--controller", "stiffness", "--seconds", "5", "--json", str(out)])
    assert r.exit_code == 0, r.output
    doc = json.loads(out.read_text())
    assert doc["reason"] == "force_limit"


@pytest.mark.parametrize(
    "args,needle",
    [
        (["probe", "--dx", "abc"], "--dx"),
        (["probe", "--controller", "pid"], "--controller"),
        (["probe", "--seconds", "-1"], "--seconds"),
        (["probe", "--dx", "nan"], "--dx"),
        (["probe", "--bogus"], "bogus"),
        (["probe", "--config", "/nonexistent.toml"], "not found"),
    ],
)
def test_bad_input_exit_code_2_without_traceback(args, needle):
    p = subprocess.run([sys.executable, "-m", "insertkit", *args], capture_output=True, text=True)
    assert p.returncode == 2, p.stderr
    assert needle in p.stderr
    assert "Traceback" not in p.stderr


def test_bad_config_value(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[accommodation]\ngamma = 0\n")
    p = subprocess.run([sys.executable, "-m", "insertkit", "probe", "--config", str(cfg)], capture_output=True, text=True)
    assert p.returncode == 2
    assert "accommodation.gamma" in p.stderr and len(p.stderr.strip().splitlines()) == 1
