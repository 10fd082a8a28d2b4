"""``insertkit config show``: print the full configuration as TOML."""

from __future__ import annotations

import typer

from insertkit.cli._app import ConfigOption, app, get_config, user_errors

config_app = typer.Typer(help="Inspect the configuration.", no_args_is_help=True)
app.add_typer(config_app, name="config")


@config_app.command("show")
@user_errors
def show(config: ConfigOption = None) -> None:
    """Print the full configuration (defaults merged with --config) as TOML."""
    typer.echo(get_config(config).to_toml(), nl=False)
