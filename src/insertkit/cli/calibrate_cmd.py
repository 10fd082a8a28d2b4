"""``insertkit calibrate``: measure the wrist F/T sensor's mounting on the plate."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from insertkit.cli._app import ConfigOption, app, check_writable, get_config, user_errors


@app.command("calibrate")
@user_errors
def calibrate(
    json_path: Annotated[Path, typer.Option("--json", help="write the estimate and its standard errors here")],
    toml_path: Annotated[
        Path | None, typer.Option("--toml", help="write the \\[calibration] section here (add it to your config)")
    ] = None,
    seed: Annotated[int | None, typer.Option(min=0, help="seed of a simulated sensor's noise (default: config seed)")] = None,
    config: ConfigOption = None,
) -> None:
    """Estimate the sensor frame relative to the peg tip (offset, tilt about x, y, z) and its gain from
    free-space and pressed/sliding contacts on the plate away from the hole (about 20 s of robot time)."""
    check_writable(json_path, "--json")
    check_writable(toml_path, "--toml")
    cfg = get_config(config)
    from insertkit.robots import check_trial_robot

    check_trial_robot(cfg)  # a real arm: no [variability], ur_rtde installed, the host answers
    from insertkit.control.calibration.routine import calibration_spot
    from insertkit.evaluation.sensor_calibration import calibrate_sensor, calibration_toml

    calibration_spot(cfg)  # the plate has room for the routine: checked before any move
    res = calibrate_sensor(cfg, seed=cfg.seed if seed is None else seed)
    doc = res.as_dict()
    p, p_se = doc["sensor_offset_m"], doc["sensor_offset_se_m"]
    t, t_se = doc["sensor_tilt_deg"], doc["sensor_tilt_se_deg"]
    typer.echo(
        "sensor offset [mm]: " + ", ".join(f"{1e3 * v:.3f} +- {1e3 * s:.3f}" for v, s in zip(p, p_se, strict=True))
    )
    typer.echo("sensor tilt [deg]: " + ", ".join(f"{v:.3f} +- {s:.3f}" for v, s in zip(t, t_se, strict=True)))
    typer.echo(f"force gain: {doc['force_gain']:.4f} +- {doc['force_gain_se']:.4f}")
    typer.echo(f"{doc['samples']} samples, robot time {doc['robot_time_s']:.1f} s, max |F| {doc['max_force_n']:.1f} N")
    json_path.parent.mkdir(parents=True, exist_ok=True)
    json_path.write_text(json.dumps(doc, indent=2) + "\n")
    typer.echo(f"wrote {json_path}")
    if toml_path is not None:
        toml_path.parent.mkdir(parents=True, exist_ok=True)
        toml_path.write_text(calibration_toml(res))
        typer.echo(f"wrote {toml_path}")
