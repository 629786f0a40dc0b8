"""CLI pieces every command shares, declared once (pyani_plus/public_cli_args.py).

The prey choices come from the kernel's codes (stoop.codes), so a new motion shows up
in every command; the output and thread options read the same everywhere; `StopSignal`
is the one SIGINT/SIGTERM handler of the long-running commands.
"""

from __future__ import annotations

import signal
from enum import Enum
from pathlib import Path
from typing import Annotated, Any

import typer

from stoop.cli._app import console_err
from stoop.codes import MOTION_CODES
from stoop.kernels.scope import KERNELS

#: Prey motion, one of stoop.codes.MOTION_CODES.
Prey = Enum("Prey", {m: m for m in MOTION_CODES}, type=str)  # type: ignore[misc]
#: A prey motion or all of them.
PreyOrAll = Enum("PreyOrAll", {**{m: m for m in MOTION_CODES}, "all": "all"}, type=str)  # type: ignore[misc]

#: The batch kernel, one of stoop.kernels.scope.KERNELS (`[run] kernel`).
Kernel = Enum("Kernel", {k: k for k in KERNELS}, type=str)  # type: ignore[misc]

PreyOpt = Annotated[Prey, typer.Option(help="Prey motion.")]
OutOpt = Annotated[Path | None, typer.Option(help="Results directory (overrides `out`).")]
ThreadsOpt = Annotated[
    int | None,
    typer.Option(help="Numba threads per kernel call (default all; results do not depend on it)."),
]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print JSON only.")]


class StopSignal:
    """SIGINT/SIGTERM -> stop after the current kernel call; a second SIGINT raises at once.

    A context manager that installs the handler and restores the old ones; calling it
    says whether a stop was asked (pass it as `should_stop`). `exit_code` is the shell's
    128 + signal number convention.
    """

    def __init__(self) -> None:
        self.signal: int | None = None
        self._old: dict[int, Any] = {}

    def __enter__(self) -> StopSignal:
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._old[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)

    def _handle(self, signum: int, frame: object) -> None:
        if self.signal is not None and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.signal = signum
        console_err.print(
            f"\n{signal.Signals(signum).name}: stopping after the current kernel call...",
            highlight=False,
        )

    def __call__(self) -> bool:
        return self.signal is not None

    @property
    def name(self) -> str:
        """The signal's name (SIGINT, SIGTERM), or "" when none came."""
        return signal.Signals(self.signal).name if self.signal is not None else ""

    @property
    def exit_code(self) -> int:
        """143 after SIGTERM, 130 after SIGINT, 0 when not stopped."""
        if self.signal is None:
            return 0
        return 143 if self.signal == signal.SIGTERM else 130
