"""The `stoop` command line: a thin typer + rich layer over the Python API.

Each command lives in its own module and registers itself on `app`; every
`StoopError` becomes a one-line message and exit code 2, never a traceback.
"""

from __future__ import annotations

import sys

# Importing the command modules registers their commands on `app`.
from stoop.cli import physics as _physics  # noqa: F401,E402
from stoop.cli._app import app, console_err
from stoop.errors import StoopError

try:  # commands owned by other pipeline stages; absent until they land
    from stoop.cli import sweep as _sweep  # noqa: F401
except ImportError:  # pragma: no cover
    pass
try:
    from stoop.cli import analyze as _analyze  # noqa: F401
except ImportError:  # pragma: no cover
    pass


def main() -> None:
    """Console-script entry point."""
    try:
        app(standalone_mode=False)
    except StoopError as exc:
        console_err.print(f"[bold red]error:[/] {exc}", highlight=False)
        sys.exit(2)
    except SystemExit:
        raise
    except Exception as exc:  # click usage errors arrive here in non-standalone mode
        import click

        if isinstance(exc, click.exceptions.ClickException):
            exc.show()
            sys.exit(2)
        if isinstance(exc, click.exceptions.Abort):
            console_err.print("aborted")
            sys.exit(130)
        raise
