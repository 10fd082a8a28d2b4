"""``insertkit reproduce``: the whole paper on the simulated robot, with a report."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from insertkit.cli._app import ConfigOption, app, get_config, user_errors
from insertkit.errors import ConfigError


@app.command("reproduce")
@user_errors
def reproduce(
    out: Annotated[Path, typer.Option(help="output folder (REPORT.md, results.json, figures, data, models)")],
    quick: Annotated[bool, typer.Option("--quick", help="small counts: finishes in a few minutes")] = False,
    workers: Annotated[int | None, typer.Option(help="worker processes (default: all cores)")] = None,
    seed: Annotated[int | None, typer.Option(help="master seed (default: config seed)")] = None,
    config: ConfigOption = None,
) -> None:
    """Demonstrate, fit the DMP, explore, train the GPs and run Table II; write DIR/REPORT.md."""
    from insertkit.evaluation.report import ReproduceCounts
    from insertkit.evaluation.report import reproduce as run

    cfg = get_config(config)
    w = workers or os.cpu_count() or 1
    if w < 1:
        raise ConfigError(f"--workers must be >= 1 (got {w})")
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out must be a folder (got the file {out})")
    counts = ReproduceCounts.quick() if quick else ReproduceCounts()
    results = run(out, cfg, counts=counts, workers=w, seed=seed, log=lambda m: typer.echo(m))
    typer.echo(f"wrote {out / 'REPORT.md'} and {out / 'results.json'} in {results['timings']['total_s'] / 60:.1f} min")
