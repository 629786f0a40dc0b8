"""The chunk plan: how the engagement index space [0, n) is cut and shared out.

Chunk c holds engagements [c·K, min((c+1)·K, n)); shard I of M runs the chunks with
c ≡ I (mod M), so the M shards of a SLURM array together cover every chunk once.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from stoop.errors import ConfigError


@dataclass(frozen=True)
class Chunk:
    """One chunk of the index space."""

    id: int
    start: int
    stop: int

    @property
    def size(self) -> int:
        """Number of engagements."""
        return self.stop - self.start


@dataclass(frozen=True)
class Shard:
    """Shard `index` of `count` (0-based, as SLURM_ARRAY_TASK_ID with --array=0-(M-1))."""

    index: int = 0
    count: int = 1

    def __post_init__(self) -> None:
        if not (
            isinstance(self.index, int) and isinstance(self.count, int)
            and self.count >= 1 and 0 <= self.index < self.count
        ):
            raise ConfigError("--shard", f"{self.index}/{self.count}", "I/M with 0 <= I < M")

    @classmethod
    def parse(cls, text: str) -> Shard:
        """Parse ``"I/M"``."""
        m = re.fullmatch(r"\s*(\d+)\s*/\s*(\d+)\s*", text or "")
        if not m:
            raise ConfigError("--shard", text, "I/M with integers 0 <= I < M, e.g. 0/4")
        return cls(int(m.group(1)), int(m.group(2)))

    def __str__(self) -> str:
        return f"{self.index}/{self.count}"


def n_chunks(n: int, chunk: int) -> int:
    """Number of chunks of [0, n) with `chunk` engagements each (the last may be short)."""
    return -(-n // chunk)


def chunk_of(c: int, n: int, chunk: int) -> Chunk:
    """Chunk number `c`."""
    if not 0 <= c < n_chunks(n, chunk):
        raise ValueError(f"chunk {c} outside [0, {n_chunks(n, chunk)})")
    return Chunk(c, c * chunk, min((c + 1) * chunk, n))


def plan(n: int, chunk: int, shard: Shard | None = None) -> list[Chunk]:
    """All chunks of a shard, in order."""
    shard = shard or Shard()
    return [chunk_of(c, n, chunk) for c in range(shard.index, n_chunks(n, chunk), shard.count)]


def ranges_text(ids: list[int] | set[int]) -> str:
    """Compact text of chunk numbers: ``0-4, 7, 9-10``."""
    ids = sorted(ids)
    parts: list[str] = []
    i = 0
    while i < len(ids):
        j = i
        while j + 1 < len(ids) and ids[j + 1] == ids[j] + 1:
            j += 1
        parts.append(str(ids[i]) if i == j else f"{ids[i]}-{ids[j]}")
        i = j + 1
    return ", ".join(parts) if parts else "none"
