"""The shared typer application and consoles."""

from __future__ import annotations

from importlib import metadata

import typer
from rich.console import Console, ConsoleDimensions

app = typer.Typer(
    name="stoop",
    help="Monte Carlo engine for aerial pursuit (Mills et al. 2018, PLoS Comput Biol).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

#: Width when the output is a file or a pipe: wide enough that rich never wraps a line or
#: cuts a path with "…" (logs and `grep` want whole lines); tables stay as wide as their
#: content.
UNWRAPPED = 10_000


class _Console(Console):
    """A rich Console that wraps only on a terminal (or at an explicit COLUMNS / width)."""

    @property
    def size(self) -> ConsoleDimensions:
        size = Console.size.fget(self)  # type: ignore[attr-defined]
        if self._width is None and not self.is_terminal:
            return ConsoleDimensions(UNWRAPPED, size.height)
        return size

    @size.setter
    def size(self, new_size: tuple[int, int]) -> None:
        Console.size.fset(self, new_size)  # type: ignore[attr-defined]


console = _Console()
console_err = _Console(stderr=True)


def version() -> str:
    """The installed distribution's version; stoop.__version__ when run from a clone that
    was never installed (PYTHONPATH=/path/to/clone)."""
    try:
        return metadata.version("stoop")
    except metadata.PackageNotFoundError:
        import stoop

        return stoop.__version__


def _print_version(value: bool) -> None:
    if value:
        console.print(f"stoop {version()}", highlight=False)
        raise typer.Exit()


@app.callback()
def _root(
    show_version: bool = typer.Option(
        False, "--version", is_eager=True, callback=_print_version,
        help="Print the version and exit.",
    ),
) -> None:
    # A callback gives the app its own options; the commands register themselves.
    pass
