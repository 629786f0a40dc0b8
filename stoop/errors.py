"""Errors that the CLI turns into a message and exit code 2 (openmc/checkvalue.py style)."""

from __future__ import annotations

from typing import Any


class StoopError(Exception):
    """Base class for every error stoop reports to a user without a traceback."""


class ConfigError(StoopError):
    """A configuration value is invalid: names the key, the value and what is allowed."""

    def __init__(self, key: str, value: Any, allowed: str) -> None:
        self.key = key
        self.value = value
        self.allowed = allowed
        super().__init__(f"{key} = {value!r}: {allowed}")


class DataError(StoopError):
    """A results directory or dataset cannot be used as asked."""


class RunError(StoopError):
    """A run that was right to start failed on the way (a lost Dask scheduler): exit 1.

    Exit 2 says "change the command"; exit 1 says "fix the machine, rerun the same one".
    """

    exit_code = 1
