"""The `stoop` command line: a thin typer + rich layer over the Python API.

Each command lives in its own module and registers itself on `app`; every
`StoopError` becomes a one-line message and exit code 2, an OSError (disk full) one line
and exit code 1, never a traceback.
"""

from __future__ import annotations

import errno
import sys

from rich.markup import escape

# Importing the command modules registers their commands on `app`.
from stoop.cli import analyze, physics, reproduce, sensitivity, sweep  # noqa: F401
from stoop.cli._app import app, console_err
from stoop.errors import StoopError


def main() -> None:
    """Console-script entry point: usage errors exit 2 (typer), as do StoopErrors.

    An OSError (a full disk, a lost mount, a permission taken away mid-run) exits 1: the
    command was fine and may have written finished chunks, so the remedy is to fix the
    machine and rerun, not to change the command (exit 2). Writes are atomic, so nothing
    half-written is left.
    """
    try:
        app()
    except StoopError as exc:
        # escaped: a message may name a TOML table ("[guidance]"), which rich would eat
        console_err.print(f"[bold red]error:[/] {escape(str(exc))}", highlight=False)
        sys.exit(getattr(exc, "exit_code", 2))
    except OSError as exc:
        what = f" {exc.filename}" if exc.filename else ""
        console_err.print(
            f"[bold red]error:[/] cannot write or read{what}: {exc.strerror or exc} "
            f"({errno.errorcode.get(exc.errno or 0, 'OSError')}); nothing half-written is "
            "left and finished results are kept: fix that, then rerun the same command "
            "to resume",
            highlight=False,
        )
        sys.exit(1)
