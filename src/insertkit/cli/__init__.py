"""The ``insertkit`` command line.

Each command group lives in its own module and registers itself on :data:`app`.
:func:`main` turns every :class:`~insertkit.errors.InsertkitError` into one line
on stderr and exit code 2; usage errors (unknown option, non-number) exit 2 too.
"""

from __future__ import annotations

import sys

from insertkit.cli._app import app
from insertkit.errors import InsertkitError

# Command modules register themselves on import (one module per command group).
from insertkit.cli import config_cmd as _config_cmd  # noqa: E402,F401
# --- command modules: add one import line per module below this line ---
from insertkit.cli import collect_cmd as _collect_cmd  # noqa: E402,F401
from insertkit.cli import demo_cmd as _demo_cmd  # noqa: E402,F401
from insertkit.cli import dmp_cmd as _dmp_cmd  # noqa: E402,F401
from insertkit.cli import probe_cmd as _probe_cmd  # noqa: E402,F401
from insertkit.cli import evaluate_cmd as _evaluate_cmd  # noqa: E402,F401


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``insertkit`` script."""
    try:
        app(args=argv, prog_name="insertkit", standalone_mode=True)
    except InsertkitError as exc:
        print(f"insertkit: error: {exc}", file=sys.stderr)
        sys.exit(2)


__all__ = ["app", "main"]
