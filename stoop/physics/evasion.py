"""The prey's evasion: stoop's own rule, not the paper's (docs/model.md §7, docs/evasion.md).

The paper's prey never reacts to the falcon. Under `prey.evasion` = "break", "dive" or
"gambit" it does: it detects the falcon once they are closer than `detection_distance`,
and from `evasion_delay` later (for the gambit: once the falcon is also within
`gambit_distance`) it flies an evasive command instead of its forcing, for the rest of the
engagement. The command asks for the prey's whole lift limit in the tactic's direction;
the prey's own flight step (lift controller, bang-bang roll, forces) flies it, as it flies
the forcing.

Stages, shared by both kernels: `start` (the state before detection), `track`
(detection, onset, the side of the turn fixed at onset) and `evasive_command` (a*);
`evasive_step` is the prey's flight step under that command, for the scalar kernel (the
lanes kernel hands the command to its own vector flight step). The kernels call `track`
only when `prey.evasion` is not "none", so that baseline runs are untouched.
"""

from __future__ import annotations

import math

from stoop._jit import INLINE, PHYS, njit
from stoop.codes import EVASION_DIVE, EVASION_GAMBIT
from stoop.physics import libm
from stoop.physics.aero import max_lift
from stoop.physics.flight import bird_step, carry_frame
from stoop.physics.vec import any_perpendicular, cross, dot, norm, reject, scale, sub, unit
from stoop.species import S_G, S_M


@njit(**INLINE)
def start():
    """(t_detect, t_evade, side) at t = 0: not detected, no onset, no side chosen."""
    return (math.inf, math.inf, 0.0)


@njit(**PHYS)
def break_side(r1, vfh, vph):
    """±1: the sense of the turn along u × e_x' (u the line of sight to the falcon, e_x'
    the prey's heading) that runs against the falcon's motion across the line of sight,
    so that the line of sight turns faster. Chosen once, at onset: while the falcon's
    guidance nulls that motion its sign is noise, and a sense re-chosen every step would
    make the prey's roll chatter between two banks."""
    lateral = cross(r1, unit(vph))
    return -1.0 if dot(lateral, sub(vfh, vph)) > 0.0 else 1.0


@njit(**INLINE)
def track(s, state, t, h, r1, vfh, vph):
    """Detection and onset in the step ending at t (docs/model.md §7).

    The prey detects the falcon at the first step end with |r| < detection_distance; it
    evades from t_detect + evasion_delay on (the gambit: from the first step end after
    detection with |r| < gambit_distance, but not before t_detect + evasion_delay).
    `state` is (t_detect, t_evade, side). Returns (state, evading).
    """
    t_det, t_ev, side = state
    d = norm(r1)
    if t_det == math.inf and d < s.detect_d:
        t_det = t
    if t_ev == math.inf and t_det < math.inf:
        if s.evasion != EVASION_GAMBIT:
            t_ev = t_det + s.evade_delay
        elif d < s.gambit_d:
            t_ev = max(t_det + s.evade_delay, t)
    evading = t >= t_ev - 1e-9 * h  # step ends are sums of steps: exact to rounding
    if evading and side == 0.0:
        side = break_side(r1, vfh, vph)
    return (t_det, t_ev, side), evading


@njit(**PHYS)
def evasive_direction(tactic, side, r1, vfh, ex):
    """The unit direction of the evasive acceleration, normal to the prey's heading e_x'.

    break: side · u × e_x', perpendicular to the line of sight u; dive: down and away
    from the falcon, -(u + e_z) without its e_x' part; gambit: towards the falcon's flight
    path (the line through the falcon along its velocity), the nearest point of it seen
    from the prey, without its e_x' part. A dive or gambit with no such direction (the
    prey exactly on the falcon's path, say) breaks instead.
    """
    d = (0.0, 0.0, 0.0)
    if tactic == EVASION_DIVE:
        u = unit(r1)
        d = reject((-u[0], -u[1], -u[2] - 1.0), ex)
    elif tactic == EVASION_GAMBIT:
        d = reject(reject(r1, unit(vfh)), ex)
    n = norm(d)
    if n > 1e-9:
        return scale(d, 1.0 / n)
    lateral = cross(r1, ex)
    nl = norm(lateral)
    if nl < 1e-12 * norm(r1):  # guard: the falcon exactly on the line of the prey's heading
        return scale(any_perpendicular(ex), side)  # guard: as above, any normal will do
    return scale(lateral, side / nl)


@njit(**PHYS)
def at_lift_limit(pp, mode_rule, speed, ex, d):
    """a* = α d (d a unit vector normal to e_x'), α ≥ 0 such that the lift it demands,
    m |a* + g e_z| without the e_x' part (Eq 17-18), is the lift limit L_max (MODEL §4.2,
    §7): the turn at maximum load factor in direction d, gravity included."""
    lm = max_lift(pp, speed, mode_rule) / pp[S_M]
    gp = reject((0.0, 0.0, pp[S_G]), ex)
    b = dot(d, gp)
    alpha = math.sqrt(max(0.0, b * b - dot(gp, gp) + lm * lm)) - b
    return scale(d, max(0.0, alpha))


@njit(**PHYS)
def evasive_command(pp, mode_rule, tactic, side, r1, vfh, vph):
    """The evasive a* (docs/model.md §7): the tactic's direction at the prey's lift limit.
    `r1` = x_falcon - x_prey, `vfh`, `vph` the birds' half-step velocities."""
    speed = norm(vph)
    ex = scale(vph, 1.0 / speed)
    d = evasive_direction(tactic, side, r1, vfh, ex)
    return at_lift_limit(pp, mode_rule, speed, ex, d)


@njit(**INLINE)
def evasive_step(pp, s, side, r1, vfh, vph, ezp, wp, h, st_ctl):
    """The prey's forces, roll and second half kick under its evasive command (Eq 4-8):
    engagement.prey_step with the evasive a* for the forcing's. Returns (v, a, e_z', ω,
    ω̇, L, mode, a*)."""
    speed = norm(vph)
    exp_ = scale(vph, 1.0 / speed)
    ezp = carry_frame(ezp, exp_)
    acmd = evasive_command(pp, s.mode_rule, s.evasion, side, r1, vfh, vph)
    vp, ap, ezp, wp, accp, lp, mp, _, _ = bird_step(
        pp, acmd, vph, speed, exp_, ezp, wp, s.mode_rule, s.fwd, h, 0.0, 0.0, st_ctl,
        libm.atan2, libm.cbrt, libm.sincos,
    )
    return vp, ap, ezp, wp, accp, lp, mp, acmd
