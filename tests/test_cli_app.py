"""Shared CLI pieces: output checks, workers, and `config show`."""

import re
import sys
import tomllib

import pytest
from typer.testing import CliRunner

from insertkit.cli import app, main
from insertkit.cli._app import check_writable, resolve_workers
from insertkit.config import Config, validate_config
from insertkit.errors import ConfigError


def test_check_writable(tmp_path):
    f = tmp_path / "a_file"
    f.write_text("x")
    check_writable(tmp_path / "out.json", "--json")
    with pytest.raises(ConfigError, match="--json: cannot write .*folder .*new/deeper does not exist"):
        check_writable(tmp_path / "new" / "deeper" / "out.json", "--json")  # never created: a typo would scatter results
    assert not (tmp_path / "new").exists()
    with pytest.raises(ConfigError, match="--json.*not a folder"):
        check_writable(f / "out.json", "--json")
    with pytest.raises(ConfigError, match="is a directory"):
        check_writable(tmp_path, "--json")
    with pytest.raises(ConfigError, match="is a file"):
        check_writable(f, "--out", folder=True)


def test_resolve_workers():
    assert resolve_workers(3) == 3 and resolve_workers(None) >= 1
    with pytest.raises(ConfigError, match="--workers"):
        resolve_workers(-2)


def test_config_show_round_trips(tmp_path):
    r = CliRunner().invoke(app, ["config", "show"])
    assert r.exit_code == 0
    assert validate_config(tomllib.loads(r.output)) == Config()
    p = tmp_path / "c.toml"
    p.write_text("[accommodation]\ngamma = 0.6\n")
    r = CliRunner().invoke(app, ["config", "show", "--config", str(p)])
    assert tomllib.loads(r.output)["accommodation"]["gamma"] == 0.6


def test_main_returns_the_exit_code(capsys):
    """``main(argv)`` is callable as a library: it returns the code and never exits."""
    assert main(["config", "show"]) == 0
    assert validate_config(tomllib.loads(capsys.readouterr().out)) == Config()
    assert main(["--help"]) == 0
    assert "Usage" in capsys.readouterr().out
    assert main(["probe", "--bogus"]) == 2
    assert capsys.readouterr().err.strip() == "insertkit: error: No such option: --bogus (try 'insertkit probe --help')"
    assert main(["config", "show", "--config", "/no/such/c.toml"]) == 2  # an InsertkitError: one line too
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("insertkit: error: ") and "c.toml" in err[0]


# --------------------------------------------------------------------------- a command line a reviewer trusts


def _run(argv, capsys):
    """``insertkit ARGV`` in this process: (exit code, stdout, stderr)."""
    from insertkit.cli import main

    try:
        rc = main(argv)
    except SystemExit as exc:  # main() before it returned the code
        rc = exc.code
    out = capsys.readouterr()
    return rc, out.out, out.err


def _all_commands():
    """(path, click command) of every leaf command, through the group's own lookup."""
    import typer

    root = typer.main.get_command(app)
    ctx = root.make_context("insertkit", ["config", "show"], resilient_parsing=True)
    out = []
    for name in root.list_commands(ctx):
        cmd = root.get_command(ctx, name)
        subs = getattr(cmd, "commands", None)
        if isinstance(subs, dict):
            out += [(f"{name} {sub}", c) for sub, c in subs.items()]
        else:
            out.append((name, cmd))
    return root, ctx, out


def test_version(capsys):
    from insertkit import __version__

    rc, out, _ = _run(["--version"], capsys)
    assert rc == 0 and out.strip() == f"insertkit {__version__}"


def test_commands_are_listed_in_the_workflow_order(capsys):
    rc, out, _ = _run(["--help"], capsys)
    assert rc == 0
    order = ["config", "demo", "dmp", "collect", "train", "model-report", "probe", "evaluate", "reproduce"]
    rows = [line.split()[1] for line in out.splitlines() if line.startswith("│ ") and len(line.split()) > 1]
    listed = [r for r in rows if r in order]
    assert listed == order


@pytest.mark.parametrize("argv", [["--help"], ["reproduce", "--help"], ["collect", "--help"], ["config", "show", "--help"]])
def test_boolean_flags_show_no_bool_value(argv, capsys):
    rc, out, _ = _run(argv, capsys)
    assert rc == 0 and "--help" in out
    assert "<bool>" not in out


def test_train_help_prints_the_model_section_name(capsys):
    rc, out, _ = _run(["train", "--help"], capsys)
    assert rc == 0 and "[model]" in out


def test_every_command_takes_set():
    _, _, commands = _all_commands()
    assert len(commands) >= 10
    for path, cmd in commands:
        opts = {o for p in cmd.params for o in getattr(p, "opts", ())}
        assert "--set" in opts, path


def test_set_overrides_are_applied_and_repeatable(capsys):
    rc, out, err = _run(["config", "show", "--set", "accommodation.gamma=0.6", "--set", "exploration.region=disc",
                         "--set", "robot.stiffness_n_per_mm=[5, 5, 1]", "--set", "sim.contact.friction=0.4"], capsys)
    assert rc == 0, err
    doc = tomllib.loads(out)
    assert doc["accommodation"]["gamma"] == 0.6 and doc["exploration"]["region"] == "disc"
    assert doc["robot"]["stiffness_n_per_mm"] == [5, 5, 1] and doc["sim"]["contact"]["friction"] == 0.4


@pytest.mark.parametrize(
    ("override", "needle"),
    [
        ("robot.stifness=3", "--set robot.stifness: unknown key"),
        ("robt.gamma=3", "unknown section 'robt'"),
        ("accommodation.gamma=7", "invalid --set: accommodation.gamma"),
        ("safety.clear_radius_m=-0.01", "invalid --set: safety.clear_radius_m"),
        ("gamma", "expected section.key=value"),
    ],
)
def test_bad_set_is_one_line_and_exit_2(override, needle, capsys):
    rc, out, err = _run(["config", "show", "--set", override], capsys)
    assert rc == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and lines[0].startswith("insertkit: error: ")


def test_config_show_has_a_unit_and_a_comment_per_key_and_arrays_on_one_line(capsys):
    rc, out, _ = _run(["config", "show"], capsys)
    assert rc == 0
    assert validate_config(tomllib.loads(out)) == Config()
    keys = [line for line in out.splitlines() if line and not line.startswith(("[", "#"))]
    assert len(keys) > 80
    for line in keys:
        assert "  # " in line and line.split("  # ", 1)[1].strip(), line
    assert "stiffness_n_per_mm = [10.0, 10.0, 2.0]  # [N/mm]" in out
    assert "control_rate_hz = 280.0  # [Hz]" in out
    assert "# rotational_stiffness_nm_per_rad = (unset)" in out  # an unset optional key is still documented
    # a unit the key's name carries is said once, not again at the description's start
    assert not re.search(r"# \[([^]]+)\] \1:", out), re.search(r".*# \[([^]]+)\] \1:.*", out)
    assert "hand_stiffness_n_per_m = 800.0  # [N/m] simulation only" in out


def test_implausible_config_warns_and_impossible_is_refused(capsys):
    rc, out, err = _run(["config", "show", "--set", "robot.stiffness_n_per_mm=[10000, 10000, 2000]"], capsys)
    assert rc == 0 and "stiffness_n_per_mm = [10000.0, 10000.0, 2000.0]" in out
    assert "insertkit: warning: robot.stiffness_n_per_mm" in err and "0.1-100 N/mm" in err
    rc, _, err = _run(["config", "show", "--set", "safety.force_limit_n=400"], capsys)
    assert rc == 2 and "sensor.range_force_n" in err
    rc, _, err = _run(["config", "show"], capsys)
    assert rc == 0 and err == ""  # the defaults are plausible


def test_workers_has_one_meaning():
    assert resolve_workers(0) == 0  # 0: in this process, for every command
    with pytest.raises(ConfigError, match=r"Invalid value for '--workers': Input should be greater than or equal to 0 \(got -1\)"):
        resolve_workers(-1)


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["collect", "--out", "{tmp}/c.h5", "--trials", "-5"], "Invalid value for '--trials': Input should be greater than or equal to 1"),
        (["evaluate", "--skill", "{tmp}/s.json", "--trials", "-3"], "Invalid value for '--trials': Input should be greater than or equal to 1"),
        (["collect", "--out", "{tmp}/c.h5", "--workers", "-1"], "Invalid value for '--workers': Input should be greater than or equal to 0"),
        (["evaluate", "--skill", "{tmp}/s.json", "--workers", "-1"], "Invalid value for '--workers': Input should be greater than or equal to 0"),
        (["reproduce", "--out", "{tmp}/r", "--workers", "-1"], "Invalid value for '--workers': Input should be greater than or equal to 0"),
    ],
)
def test_trials_and_workers_errors_read_the_same_in_every_command(argv, needle, tmp_path, capsys):
    rc, _, err = _run([a.replace("{tmp}", str(tmp_path)) for a in argv], capsys)
    assert rc == 2
    assert needle in err and len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_a_png_given_as_a_skill_file_is_named(tmp_path, capsys):
    png = tmp_path / "fig3.png"
    png.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(256)))
    rc, _, err = _run(["evaluate", "--skill", str(png), "--controller", "lfd", "--trials", "1", "--workers", "0"], capsys)
    assert rc == 2
    assert "is not a skill file: a PNG image" in err and "codec" not in err
    rc, _, err = _run(["dmp", "rollout", str(png), "--goal", "0", "0", "0", "--csv", str(tmp_path / "r.csv")], capsys)
    assert rc == 2 and "not a skill file: a PNG image" in err


def test_a_length_typed_in_metres_where_mm_are_expected_warns(capsys):
    from insertkit.cli._app import warn_small_mm

    warn_small_mm(0.004, "--dx")
    err = capsys.readouterr().err
    assert "--dx 0.004 is 4 um" in err and "millimetres" in err and "--dx 4" in err
    for ok in (0.0, 4.0, -2.5, 0.1):
        warn_small_mm(ok, "--dx")
    assert capsys.readouterr().err == ""


def test_probe_warns_on_dx_in_metres(capsys):
    rc, _, err = _run(["probe", "--dx", "0.004", "--seconds", "0.05"], capsys)
    assert rc == 0 and "insertkit: warning: --dx 0.004 is 4 um" in err


def test_start_up_loads_no_numerical_library():
    """`insertkit --help` imports every command module: none may load numpy, pydantic, scipy, ... (lazy imports)."""
    import subprocess
    import sys

    code = ("import sys, insertkit.cli; heavy = [m for m in ('numpy', 'pydantic', 'scipy', 'sklearn', 'mujoco', 'h5py', "
            "'matplotlib', 'insertkit.config') if m in sys.modules]; print(','.join(heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_set_is_recorded_in_the_runs_config(tmp_path, capsys):
    """collect stores the overridden config in the dataset (reproduce: DIR/config.toml, see test_report)."""
    from insertkit.learning.dataset import read_steady

    out = tmp_path / "c.h5"
    rc, _, err = _run(["collect", "--out", str(out), "--trials", "1", "--workers", "0", "--no-progress",
                       "--set", "accommodation.gamma=0.6", "--set", "sensor.noise_force_n=0.02"], capsys)
    assert rc == 0, err
    cfg = read_steady(out).config
    assert cfg.accommodation.gamma == 0.6 and cfg.sensor.noise_force_n == 0.02


def test_no_help_text_loses_a_bracket_to_rich_markup():
    """Rich reads ``[word]`` in a help text as a style tag and drops it ("write the  section"):
    every literal bracket in an option's help or a command's docstring must be escaped."""
    from typer.main import get_command

    tag = re.compile(r"(?<!\\)\[[a-z#/@][^\[]*?\]")
    found = []

    def walk(command, path):
        for p in getattr(command, "params", []):
            if tag.search(getattr(p, "help", None) or ""):
                found.append(f"{path} {p.name}")
        if tag.search(command.help or ""):
            found.append(path)
        for name, sub in getattr(command, "commands", {}).items():
            walk(sub, f"{path} {name}")

    walk(get_command(app), "insertkit")
    assert not found
    result = CliRunner().invoke(app, ["calibrate", "--help"], terminal_width=200)
    assert "the [calibration] section" in result.output


def test_the_program_ends_without_destructors_only_after_an_abandoned_ur_call(monkeypatch):
    """insertkit.cli.run: sys.exit with main's code; os._exit (no interpreter shutdown, no C++ static
    destructors under a ur_rtde thread still blocked) where the ur-rtde backend abandoned an interface."""
    import types

    import insertkit.cli as cli

    monkeypatch.setattr(cli, "main", lambda: 2)
    exits: list[int] = []

    def fake_exit(code: int) -> None:
        exits.append(code)
        raise SystemExit(f"os._exit({code})")

    monkeypatch.setattr(cli.os, "_exit", fake_exit)
    fake = types.SimpleNamespace(abandoned_interfaces=lambda: 0)
    monkeypatch.setitem(sys.modules, "insertkit.hardware.ur_rtde", fake)
    with pytest.raises(SystemExit) as info:
        cli.run()
    assert info.value.code == 2 and exits == []
    fake.abandoned_interfaces = lambda: 1
    with pytest.raises(SystemExit):
        cli.run()
    assert exits == [2]
