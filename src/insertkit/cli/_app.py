"""The typer application object and options shared by every command."""

from __future__ import annotations

import functools
import sys
from pathlib import Path
from typing import Annotated, Any, Callable, TypeVar

import typer

from insertkit.config import Config, load_config
from insertkit.errors import InsertkitError

app = typer.Typer(
    name="insertkit",
    help="Teach a robot a peg-in-hole insertion from one demonstration and correct it by force.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

ConfigOption = Annotated[
    Path | None,
    typer.Option("--config", help="TOML config file (see `insertkit config show`).", show_default=False),
]

F = TypeVar("F", bound=Callable[..., Any])


def user_errors(func: F) -> F:
    """Decorate a command: an InsertkitError becomes one line on stderr and exit code 2."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except InsertkitError as exc:
            print(f"insertkit: error: {exc}", file=sys.stderr)
            raise typer.Exit(code=2) from None

    return wrapper  # type: ignore[return-value]


def get_config(path: Path | None) -> Config:
    """Load the config named by ``--config`` (defaults when None)."""
    return load_config(path)
