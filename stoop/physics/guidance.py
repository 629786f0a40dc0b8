"""Guidance laws: commanded acceleration from the line-of-sight rate (Eq 12, MODEL §6)."""

from __future__ import annotations

from stoop._jit import njit
from stoop.codes import LAW_PPN, LAW_PURSUIT, LAW_TPN
from stoop.physics.vec import add, cross, dot, norm, reject, scale


@njit
def ppn_command(n_gain, lam, v):
    """Pure proportional navigation a* = N λ × v (Eq 12)."""
    return scale(cross(lam, v), n_gain)


@njit
def tpn_command(n_gain, lam, r_d, v_d):
    """True PN: a* = N V_c λ × l̂, normal to the line of sight, l̂ = -r_d/|r_d|."""
    r = norm(r_d)
    if r == 0.0:
        return (0.0, 0.0, 0.0)  # guard: the falcon on the prey is a catch before this
    los = scale(r_d, -1.0 / r)
    v_c = -dot(r_d, v_d) / r  # closing speed
    return scale(cross(lam, los), n_gain * v_c)


@njit
def pursuit_command(gain, r_d, v):
    """Pure pursuit: turn the velocity towards the target at rate gain·sin(angle)."""
    r = norm(r_d)
    s = norm(v)
    if r == 0.0 or s == 0.0:
        return (0.0, 0.0, 0.0)  # guard: on the prey (a catch first), or at rest (v > 0)
    los = scale(r_d, -1.0 / r)
    return scale(reject(los, scale(v, 1.0 / s)), gain * s)


@njit
def guidance_command(law, n_gain, pursuit_gain, lam, r_d, v_d, v):
    """The commanded acceleration of the configured law (MODEL §6 [variant])."""
    if law == LAW_PPN:
        return ppn_command(n_gain, lam, v)
    if law == LAW_TPN:
        return tpn_command(n_gain, lam, r_d, v_d)
    if law == LAW_PURSUIT:
        return pursuit_command(pursuit_gain, r_d, v)
    return add(ppn_command(n_gain, lam, v), pursuit_command(pursuit_gain, r_d, v))
