"""The shared typer application and consoles."""

from __future__ import annotations

import typer
from rich.console import Console

app = typer.Typer(
    name="stoop",
    help="Monte Carlo engine for aerial pursuit (Mills et al. 2018, PLoS Comput Biol).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
console = Console()
console_err = Console(stderr=True)
