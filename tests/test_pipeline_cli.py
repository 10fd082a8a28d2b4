"""End to end through the command line, as a user runs it (the small pipeline test).

demo -> dmp fit -> collect -> train -> evaluate (LfD and LfD+SL) on the simulated robot,
with a small dataset and a few trials: LfD+SL must insert where LfD does not.
"""

import json
import subprocess
import sys

import pytest


def ik(*args, cwd):
    p = subprocess.run([sys.executable, "-m", "insertkit", *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=600)
    assert p.returncode == 0, f"insertkit {' '.join(map(str, args))}\n{p.stdout}\n{p.stderr}"
    return p


@pytest.mark.slow
def test_whole_pipeline_through_the_cli(tmp_path):
    ik("demo", "--out", "demo.csv", cwd=tmp_path)
    ik("dmp", "fit", "demo.csv", "--out", "skill.json", cwd=tmp_path)
    ik("collect", "--trials", 40, "--workers", 2, "--seed", 3, "--out", "data.h5", cwd=tmp_path)
    ik("train", "data.h5", "--out", "model", cwd=tmp_path)
    common = ["--model", "model", "--skill", "skill.json", "--protocol", "error-added", "--trials", 4, "--seed", 9,
              "--workers", 1]  # 4 trials: a worker pool would cost more to start than it saves
    ik("evaluate", *common, "--controller", "lfd", "--json", "lfd.json", cwd=tmp_path)
    ik("evaluate", *common, "--controller", "lfd+sl", "--json", "sl.json", cwd=tmp_path)
    lfd = json.loads((tmp_path / "lfd.json").read_text())
    sl = json.loads((tmp_path / "sl.json").read_text())
    assert lfd["successes"] == 0 and sl["successes"] == 4
    # same camera errors in both runs (same seed), so the comparison is paired
    assert [t["estimate_error_m"] for t in lfd["per_trial"]] == [t["estimate_error_m"] for t in sl["per_trial"]]
    assert max(lfd["max_force_n"], sl["max_force_n"]) < 30.0
