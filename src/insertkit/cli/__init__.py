"""The ``insertkit`` command line.

Each command group lives in its own module and registers itself on :data:`app`.
:func:`main` turns every :class:`~insertkit.errors.InsertkitError` into one line
on stderr and exit code 2; usage errors (unknown option, non-number) exit 2 too.
"""

from __future__ import annotations

import os
import sys

from insertkit.cli._app import app
from insertkit.errors import InsertkitError

# Command modules register themselves on import (one module per command group);
# the order below is kept as written (one line per module, easy to merge).
# isort: off
from insertkit.cli import config_cmd as _config_cmd  # noqa: E402,F401
# --- command modules: add one import line per module below this line ---
from insertkit.cli import train_cmd as _train_cmd  # noqa: E402,F401
from insertkit.cli import model_report_cmd as _model_report_cmd  # noqa: E402,F401
from insertkit.cli import collect_cmd as _collect_cmd  # noqa: E402,F401
from insertkit.cli import demo_cmd as _demo_cmd  # noqa: E402,F401
from insertkit.cli import dmp_cmd as _dmp_cmd  # noqa: E402,F401
from insertkit.cli import probe_cmd as _probe_cmd  # noqa: E402,F401
from insertkit.cli import evaluate_cmd as _evaluate_cmd  # noqa: E402,F401
from insertkit.cli import reproduce_cmd as _reproduce_cmd  # noqa: E402,F401
from insertkit.cli import render_cmd as _render_cmd  # noqa: E402,F401
from insertkit.cli import view_cmd as _view_cmd  # noqa: E402,F401
from insertkit.cli import calibrate_cmd as _calibrate_cmd  # noqa: E402,F401
from insertkit.cli import insert_cmd as _insert_cmd  # noqa: E402,F401
from insertkit.cli import export_cmd as _export_cmd  # noqa: E402,F401
from insertkit.cli import predict_cmd as _predict_cmd  # noqa: E402,F401
from insertkit.cli import ros2_sim_cmd as _ros2_sim_cmd  # noqa: E402,F401
from insertkit.cli import ur_emulator_cmd as _ur_emulator_cmd  # noqa: E402,F401
# isort: on


def main(argv: list[str] | None = None) -> int:
    """Run the ``insertkit`` command line and return its exit code.

    ``argv`` are the arguments after ``insertkit`` (None: ``sys.argv[1:]``). Usage errors
    (unknown option, a non-number) and user errors print one line,
    ``insertkit: error: ...``, on stderr and return 2. Nothing calls ``sys.exit``, so a
    library caller (or a test) gets the code back; the console script and
    ``python -m insertkit`` pass it to ``sys.exit``.
    """
    import typer

    command = typer.main.get_command(app)
    try:
        rc = command.main(args=argv, prog_name="insertkit", standalone_mode=False)
    except InsertkitError as exc:
        print(f"insertkit: error: {exc.cli_message()}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("insertkit: interrupted", file=sys.stderr)
        return 130
    except SystemExit as exc:  # a command that exits itself: its code, not the caller's exit
        code = exc.code
        return code if isinstance(code, int) else (0 if code is None else 1)
    except Exception as exc:
        # click's (or typer's vendored click's) UsageError / ClickException: one line.
        exit_code = getattr(exc, "exit_code", None)
        if hasattr(exc, "format_message") and isinstance(exit_code, int):
            ctx = getattr(exc, "ctx", None)
            where = f" (try '{ctx.command_path} --help')" if ctx is not None else ""
            if exc.format_message():  # empty for "no arguments: show the help"
                print(f"insertkit: error: {exc.format_message()}{where}", file=sys.stderr)
            return exit_code
        if type(exc).__name__ == "Abort":
            print("insertkit: aborted", file=sys.stderr)
            return 130
        raise
    return rc if isinstance(rc, int) else 0


def run() -> None:
    """The ``insertkit`` program: :func:`main`, then the process's exit with its code.

    Where a lost UR link left a ur_rtde call blocked in the library's own C++ thread
    (:func:`insertkit.hardware.ur_rtde.abandoned_interfaces`), the process ends with ``os._exit``
    after flushing its output: the interpreter's shutdown and the C++ library's static destructors
    would otherwise free what that thread still uses, and the process could die of a segmentation
    fault after it had reported the lost link (exit code -11 instead of 2). Every file is closed by
    then: the commands close their datasets and results before they return."""
    rc = main()
    ur = sys.modules.get("insertkit.hardware.ur_rtde")
    if ur is not None and ur.abandoned_interfaces():
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(rc)
    sys.exit(rc)


__all__ = ["app", "main", "run"]
