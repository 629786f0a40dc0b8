"""The shared typer application and consoles."""

from __future__ import annotations

from importlib import metadata

import typer
import typer.core
import typer.rich_utils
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


def _one_line_usage_error(exc: Exception) -> None:
    """Usage errors (unknown option, bad value) as one line, like every other stoop error
    (typer draws a framed box under the usage text)."""
    if exc.__class__.__name__ == "NoArgsIsHelpError":  # the help was printed already
        return
    ctx = getattr(exc, "ctx", None)
    hint = f" (see `{ctx.command_path} --help`)" if ctx is not None else ""
    console_err.print(f"[bold red]error:[/] {exc.format_message()}{hint}",  # type: ignore[attr-defined]
                      highlight=False)


def _flag_type(self: typer.core.TyperOption, ctx: object) -> str | None:
    """No ``<bool>`` beside an on/off flag in the help: it takes no value."""
    return None if self.is_flag else _option_type(self, ctx)


# typer's _main calls rich_utils.rich_format_error on a usage error: make it one line.
typer.rich_utils.rich_format_error = _one_line_usage_error  # type: ignore[assignment]
_option_type = typer.core.TyperOption.display_type_rich
typer.core.TyperOption.display_type_rich = _flag_type  # type: ignore[method-assign]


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
