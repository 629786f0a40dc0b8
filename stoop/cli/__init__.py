"""The `stoop` command line: a thin typer + rich layer over the Python API.

Each command lives in its own module and registers itself on `app`; every
`StoopError` becomes a one-line message and exit code 2, never a traceback.
"""

from __future__ import annotations

import sys

# Importing the command modules registers their commands on `app`.
from stoop.cli import analyze, physics, reproduce, sweep  # noqa: F401
from stoop.cli._app import app, console_err
from stoop.errors import StoopError


def main() -> None:
    """Console-script entry point: usage errors exit 2 (typer), as do StoopErrors."""
    try:
        app()
    except StoopError as exc:
        console_err.print(f"[bold red]error:[/] {exc}", highlight=False)
        sys.exit(2)
