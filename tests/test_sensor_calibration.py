"""``insertkit calibrate`` end to end: CAL.json's keys, CAL.toml's [calibration] section, bad input."""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib

import numpy as np
import pytest

from insertkit.config import load_config


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "insertkit", "calibrate", *args], capture_output=True, text=True)


def test_calibrate_writes_the_estimate_and_a_section_every_command_reads(tmp_path):
    cell = tmp_path / "cell.toml"
    cell.write_text("[sensor]\nlateral_offset_m = [0.004, -0.002]\ntilt_deg = [0.0, 2.0, 45.0]\nforce_gain = 1.05\n")
    out = _run("--config", str(cell), "--json", str(tmp_path / "CAL.json"), "--toml", str(tmp_path / "CAL.toml"))
    assert out.returncode == 0, out.stderr
    doc = json.loads((tmp_path / "CAL.json").read_text())
    for key in ("sensor_offset_m", "sensor_tilt_deg", "force_gain"):
        assert key in doc and key.replace("_m", "_se_m").replace("_deg", "_se_deg") in doc or f"{key}_se" in doc
    # the target's 0.3 mm on every axis, the height above the tip included (sensor.offset_m, 60 mm),
    # and the truth within 4 of the stated standard errors (an honest error bar, not only a small one)
    truth = np.array([0.004, -0.002, load_config(cell).sensor.offset_m])
    est, se = np.array(doc["sensor_offset_m"]), np.array(doc["sensor_offset_se_m"])
    assert np.all(np.abs(est - truth) <= 3e-4), est - truth
    assert np.all(np.abs(est - truth) <= 4.0 * se + 2e-5), (est - truth, se)
    assert doc["sensor_tilt_deg"][2] == pytest.approx(45.0, abs=0.3) and doc["force_gain"] == pytest.approx(1.05, rel=0.01)
    section = tomllib.loads((tmp_path / "CAL.toml").read_text())
    assert set(section) == {"calibration"}
    merged = tmp_path / "calibrated.toml"
    merged.write_text(cell.read_text() + (tmp_path / "CAL.toml").read_text())
    assert load_config(merged).calibration.active


def test_bad_input_is_one_line_exit_2_before_any_move(tmp_path):
    small = tmp_path / "small.toml"
    small.write_text("[geometry]\nplate_half_width_m = 0.03\n")
    out = _run("--config", str(small), "--json", str(tmp_path / "CAL.json"))
    assert out.returncode == 2 and "plate_half_width_m" in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "CAL.json").exists()
    out = _run("--json", str(tmp_path / "CAL.json"), "--toml", str(tmp_path))  # a folder, not a file
    assert out.returncode == 2 and "--toml" in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "CAL.json").exists()
