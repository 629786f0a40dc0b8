"""Kernels proven to compute the same results: old kernel hash -> new kernel hash.

The kernel hash (stoop._cache) changes with any edit of a jitted source, including
behaviour-neutral ones, and a results directory is resumable only by the kernel that
wrote it. An entry here says that the old kernel and the new one give bit-identical
engagement results, so a directory of the old one may be resumed, inspected and analysed
by the new one. Each entry is added only together with its evidence:
``tests/data/equivalence-<old>.npz``, the engagement set of tests/equivalence.py as the
old checkout computed it, which tests/test_compat.py requires the current kernel to
reproduce bit for bit.
"""

from __future__ import annotations

#: old kernel hash -> the kernel hash it was proven equivalent to (with its commit).
EQUIVALENT: dict[str, str] = {
    # 30ae13d -> issue #12 (physics moved to physics/flight.py, encounter.py, prey.py;
    # variant codes to stoop/codes.py): no arithmetic changed
    "5d5fbc8fba5c0e29": "dfc8e8d16c577502",
    # issue #14: the range-adaptive step (integration.dt_far, off by default); the fixed
    # step computes time as t_base + (n - n_base) dt with t_base = 0, n_base = 0: same bits
    "dfc8e8d16c577502": "dc440dfd31aeee01",
    # issue #13: the species parameters reach the kernel as tuples, not arrays (no NRT
    # reference counting at the physics calls of the step loop, 1.13x); same arithmetic
    "dc440dfd31aeee01": "97e208d86a2b0499",
    # issue #13: the physics functions take their atan2 / cbrt / sincos as arguments (libm
    # in the scalar kernel, stoop.lanemath in the lanes kernel), aero.max_lift_fraction
    # takes its root unconditionally, run_batch's rows assembled in one place (with
    # stoop.lanes); the same libm calls, the same arithmetic
    "97e208d86a2b0499": "e637f559369a5e3d",
}


def _classes() -> list[set[str]]:
    """The entries as equivalence classes (bit-identical results are symmetric, transitive)."""
    classes: list[set[str]] = []
    for a, b in EQUIVALENT.items():
        hit = [c for c in classes if a in c or b in c]
        merged = {a, b}.union(*hit) if hit else {a, b}
        classes = [c for c in classes if c not in hit] + [merged]
    return classes


def equivalent(a: str, b: str) -> bool:
    """Whether kernels `a` and `b` are the same kernel or proven equivalent."""
    return a == b or any(a in c and b in c for c in _classes())


def current_equivalent(old: str) -> str:
    """The newest kernel reached from `old` by following the entries (old itself if none)."""
    seen = {old}
    while old in EQUIVALENT and EQUIVALENT[old] not in seen:
        old = EQUIVALENT[old]
        seen.add(old)
    return old


def note(found: str, current: str) -> str | None:
    """One line for a directory of kernel `found` read by kernel `current`; None if the same."""
    if found == current or not equivalent(found, current):
        return None
    return (
        f"kernel {found} of these results is proven equivalent to this kernel {current} "
        "(stoop.compat: bit-identical results): accepted"
    )
