"""Claims: which process computes which chunk when several sweeps share one directory.

A process that is about to compute chunk c creates ``_claims/chunk-<c>.claim``
exclusively (``O_CREAT | O_EXCL``: of two processes exactly one succeeds), writing its
host, pid, a random token and the time. It touches the file after every kernel call (a
heartbeat), and removes it once the chunk file is committed, or when it stops. Another
process skips a claimed chunk and comes back to it later; it takes a claim over when its
owner is gone: the same test as for the manifest's temporaries (a pid of this host that no
longer runs), or no heartbeat for `STALE_CLAIM_S` whatever the host.

A claim is a lock between processes, not a scheduler, and it is not what keeps the data
right: a chunk's rows depend only on (config, seed, index) and a chunk file is committed
by an exclusive hard link, so if two processes ever computed the same chunk (a claim
wrongly judged stale) the second would find the first's file and drop its own. Claims
save the compute. ``_claims`` starts with "_", so readers and pyarrow skip it.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import socket
import time
from collections.abc import Callable, Iterable, Iterator
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, TypeVar

CLAIMS_DIR = "_claims"
#: A claim without a heartbeat for this long is taken over whatever its host (a kernel
#: call, and so a heartbeat, comes every few seconds; a first numba compile can take
#: minutes on a loaded machine).
STALE_CLAIM_S = 900.0
#: Seconds between heartbeats (touching the claim file).
HEARTBEAT_S = 5.0

T = TypeVar("T")


def owner_gone(host: str | None, pid: int, age_s: float, stale_s: float,
               this_host: str | None = None) -> bool:
    """Whether the process (`host`, `pid`) behind a file `age_s` old can no longer act.

    Gone: older than `stale_s`, or a pid of this host (or of no recorded host) that no
    longer runs. A live pid of this host, this very process, and any other host's
    process younger than `stale_s` are not gone.
    """
    if age_s > stale_s:
        return True
    if host is not None and host != (this_host or socket.gethostname()):
        return False
    if pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:  # alive, another user's
        return False
    return _zombie(pid)


def _zombie(pid: int) -> bool:
    """A killed process its parent has not reaped yet: it still has a pid, but is dead."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:  # no procfs (macOS) or gone meanwhile
        return False
    return stat.rsplit(")", 1)[-1].split()[0] == "Z"


class Claims:
    """This process's claims on the chunks of one scenario directory.

    Parameters
    ----------
    directory : Path or None
        The scenario directory; None gives claims that always succeed (a `MemoryStore`).
    """

    def __init__(self, directory: str | Path | None,
                 on_claim: Callable[[int], list[str]] | None = None) -> None:
        self.dir = None if directory is None else Path(directory) / CLAIMS_DIR
        #: Called with a chunk once claimed: the store removes the chunk's leftover
        #: temporaries (a dead owner's), which nobody else can be writing now.
        self.on_claim = on_claim
        #: What `on_claim` removed (the paths it returned).
        self.removed: list[str] = []
        self.token = secrets.token_hex(8)
        self.host = socket.gethostname()
        self.held: dict[int, float] = {}  # chunk -> monotonic time of the last heartbeat
        #: Chunks found finished by another process while waiting for them.
        self.by_others: list[int] = []
        #: Set when `take` returned because `should_stop` fired.
        self.stopped = False

    def path(self, c: int) -> Path:
        assert self.dir is not None
        return self.dir / f"chunk-{c:06d}.claim"

    def read(self, c: int) -> dict[str, Any] | None:
        """Chunk `c`'s claim (host, pid, token, time, age_s), or None if unclaimed."""
        if self.dir is None:
            return None
        p = self.path(c)
        try:
            text = p.read_text()
            age = time.time() - p.stat().st_mtime
        except FileNotFoundError:
            return None
        try:
            info = json.loads(text)
            info["pid"] = int(info["pid"])
        except (ValueError, KeyError, TypeError):  # cut short by a crash while writing
            info = {"host": None, "pid": -1, "token": None, "time": None}
        info["age_s"] = age
        return info

    def gone(self, info: dict[str, Any]) -> bool:
        """Whether a claim's owner is dead or silent for too long (`owner_gone`)."""
        if info.get("token") is None:  # unreadable: only its age can tell
            return info["age_s"] > 60.0
        return owner_gone(info.get("host"), info["pid"], info["age_s"], STALE_CLAIM_S,
                          self.host)

    def live_elsewhere(self, c: int) -> bool:
        """Whether another live process holds chunk `c` (its temporaries are then in use)."""
        info = self.read(c)
        if info is None or self.gone(info):
            return False
        return not (info.get("host") == self.host and info["pid"] == os.getpid())

    def claim(self, c: int) -> bool:
        """Claim chunk `c`; False when a live process holds it."""
        if self.dir is None:
            self.held[c] = time.monotonic()
            return True
        if c in self.held:
            return True
        self.dir.mkdir(exist_ok=True)
        for _ in range(4):
            try:
                fd = os.open(self.path(c), os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                info = self.read(c)
                if info is not None and not self.gone(info):
                    return False
                if info is not None:
                    self._break(c, info)
                continue
            try:
                with os.fdopen(fd, "w") as f:
                    json.dump({"chunk": c, "host": self.host, "pid": os.getpid(),
                               "token": self.token, "time": datetime.now(
                                   timezone.utc).isoformat(timespec="seconds")}, f)
                    f.flush()
                    os.fsync(f.fileno())
            except BaseException:  # e.g. a full disk: leave no half-written claim
                self.path(c).unlink(missing_ok=True)
                raise
            self.held[c] = time.monotonic()
            if self.on_claim is not None:
                self.removed.extend(self.on_claim(c))
            return True
        return False

    def _break(self, c: int, info: dict[str, Any]) -> None:
        """Remove the dead claim `info` of chunk `c`, and only that one.

        The rename is atomic, so of several processes breaking it one moves it; if what it
        moved is not the claim it judged (a live process took it over meanwhile), the
        claim is put back (an exclusive link: never over a newer one).
        """
        aside = self.dir / f".broken-{c:06d}.{self.token}"  # type: ignore[operator]
        try:
            os.rename(self.path(c), aside)
        except FileNotFoundError:
            return
        try:
            moved = json.loads(aside.read_text()).get("token")
        except (OSError, ValueError):
            moved = None
        if moved != info.get("token"):
            with contextlib.suppress(OSError):  # a newer claim is there: keep it
                os.link(aside, self.path(c))
        aside.unlink(missing_ok=True)

    def beat(self) -> None:
        """Touch the claims held, at most every `HEARTBEAT_S` (so they never go stale)."""
        now = time.monotonic()
        for c, last in list(self.held.items()):
            if self.dir is not None and now - last >= HEARTBEAT_S:
                # gone if broken by someone who judged it stale
                with contextlib.suppress(FileNotFoundError):
                    os.utime(self.path(c))
                self.held[c] = now

    def release(self, c: int) -> None:
        """Drop the claim on chunk `c` (if it is still ours)."""
        if self.held.pop(c, None) is None or self.dir is None:
            return
        info = self.read(c)
        if info is not None and info.get("token") == self.token:
            self.path(c).unlink(missing_ok=True)

    def release_all(self) -> None:
        """Drop every claim held (on any exit of a run)."""
        for c in list(self.held):
            self.release(c)

    def active(self) -> list[dict[str, Any]]:
        """Every claim in the directory, with ``chunk`` and ``gone`` (for `stoop info`)."""
        if self.dir is None or not self.dir.is_dir():
            return []
        out = []
        for name in sorted(os.listdir(self.dir)):
            if name.startswith("chunk-") and name.endswith(".claim"):
                c = int(name[len("chunk-"):-len(".claim")])
                info = self.read(c)
                if info is not None:
                    out.append(dict(info, chunk=c, gone=self.gone(info)))
        return out

    def take(self, chunks: Iterable[T], chunk_id: Callable[[T], int],
             finished: Callable[[int], bool], should_stop: Callable[[], bool] | None = None,
             on_other: Callable[[T], None] | None = None, poll_s: float = 1.0) -> Iterator[T]:
        """Yield each of `chunks` that this process claims and finds unfinished, lowest first.

        A chunk held by a live process is come back to after the others; the generator
        waits (polling every `poll_s`) until each such chunk is finished by its owner
        (`on_other(chunk)` is called, its id recorded in `by_others`) or its owner is gone
        (then it is claimed and yielded). The caller computes a yielded chunk, commits it
        and calls `release`; however the loop ends (exhausted, left, an exception), every
        claim still held is released when the generator is closed.
        """
        try:
            yield from self._take(list(chunks), chunk_id, finished, should_stop, on_other,
                                  poll_s)
        finally:
            self.release_all()

    def _take(self, waiting: list[T], chunk_id: Callable[[T], int],
              finished: Callable[[int], bool], should_stop: Callable[[], bool] | None,
              on_other: Callable[[T], None] | None, poll_s: float) -> Iterator[T]:
        def elsewhere(ch: T, c: int) -> None:
            waiting.remove(ch)
            self.by_others.append(c)
            if on_other is not None:
                on_other(ch)

        while waiting:
            progressed = False
            for ch in list(waiting):
                if should_stop is not None and should_stop():
                    self.stopped = True
                    return
                c = chunk_id(ch)
                if finished(c):
                    elsewhere(ch, c)
                    continue
                if not self.claim(c):
                    continue
                if finished(c):  # its owner committed it just before we claimed it
                    self.release(c)
                    elsewhere(ch, c)
                    continue
                waiting.remove(ch)
                progressed = True
                yield ch
                break  # start again from the lowest chunk still waiting
            if waiting and not progressed:
                self.beat()
                deadline = time.monotonic() + poll_s
                while time.monotonic() < deadline:
                    if should_stop is not None and should_stop():
                        self.stopped = True
                        return
                    time.sleep(min(0.1, poll_s))
