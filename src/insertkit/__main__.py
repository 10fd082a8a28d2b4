"""``python -m insertkit``: the command line."""

from insertkit.cli import run

run()
