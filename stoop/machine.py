"""What machine a figure was measured on: the CPU model as lscpu names it, its widest SIMD
register, its cores. Every benchmark and report that prints a time names these."""

from __future__ import annotations

import os
import platform
import subprocess
from pathlib import Path


def lscpu() -> dict[str, str]:
    """lscpu's fields (Linux); {} where it is missing."""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return {}
    return {k.strip(): v.strip() for k, _, v in (ln.partition(":") for ln in out.splitlines())}


def _cpuinfo(field: str) -> str | None:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith(field):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return None


def cpu_model() -> str:
    """The CPU model as lscpu names it ("Model name", read from /proc/cpuinfo), else
    platform.processor(), else "unknown"."""
    return _cpuinfo("model name") or platform.processor() or "unknown"


def vector_width() -> int:
    """Widest SIMD register in bits: 512 with AVX-512F, 256 with AVX2, else 128."""
    flags = set((lscpu().get("Flags") or _cpuinfo("flags") or "").split())
    return 512 if "avx512f" in flags else 256 if "avx2" in flags else 128


def vector_text(bits: int | None = None) -> str:
    """The vector width in words, e.g. "AVX-512 (zmm, 8 doubles)"."""
    bits = vector_width() if bits is None else bits
    return {512: "AVX-512 (zmm, 8 doubles)", 256: "AVX2 (ymm, 4 doubles)"}.get(bits, "no AVX2")


def describe() -> str:
    """One line: CPU model, vector width, cores, platform."""
    return (f"{cpu_model()}, {vector_text()}, {os.cpu_count()} cores, "
            f"{platform.platform()}")


__all__ = ["cpu_model", "describe", "lscpu", "vector_text", "vector_width"]
