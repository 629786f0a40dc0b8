"""Every name -> integer code that the kernel compiles in, defined once.

The model's [variant] fields (stoop.model) are strings in configs and results; the
kernel branches on these integers (inside jitted code a variant is an int code, never a
string), and it returns outcome codes, which stoop.schema maps back to names. Physics
modules compare against the named constants, config checks and CLI choices list the dict
keys, and `stoop.kernels.contract.pack_model` looks the codes up here, so a new variant is
added in one place.

This file is hashed with the jitted sources (stoop._cache): numba freezes the
constants into the compiled kernel.
"""

from __future__ import annotations

# -- outcomes of one engagement (MODEL §8); stoop.schema.OUTCOMES names them in this order
CATCH, NEAR_MISS, TIMEOUT, ERROR = 0, 1, 2, 3
OUTCOME_CODES = {"catch": CATCH, "near_miss": NEAR_MISS, "timeout": TIMEOUT, "error": ERROR}

# -- prey.motion (MODEL §7)
MOTION_STRAIGHT, MOTION_SMOOTH, MOTION_JINKING = 0, 1, 2
MOTION_CODES = {"straight": MOTION_STRAIGHT, "smooth": MOTION_SMOOTH, "jinking": MOTION_JINKING}

# -- prey.evasion (stoop's own, not the paper: docs/model.md §7)
EVASION_NONE, EVASION_BREAK, EVASION_DIVE, EVASION_GAMBIT = 0, 1, 2, 3
EVASION_CODES = {
    "none": EVASION_NONE,
    "break": EVASION_BREAK,
    "dive": EVASION_DIVE,
    "gambit": EVASION_GAMBIT,
}

# -- guidance.law (MODEL §6)
LAW_PPN, LAW_TPN, LAW_PURSUIT, LAW_PPN_PURSUIT = 0, 1, 2, 3
LAW_CODES = {"ppn": LAW_PPN, "tpn": LAW_TPN, "pursuit": LAW_PURSUIT, "ppn_pursuit": LAW_PPN_PURSUIT}

# -- guidance.delay (MODEL §6)
DELAY_SAMPLE_HOLD, DELAY_CONTINUOUS = 0, 1
DELAY_CODES = {"sample_hold": DELAY_SAMPLE_HOLD, "continuous": DELAY_CONTINUOUS}

# -- guidance.vision_noise (docs/model.md §6)
NOISE_RATE_BOUNDED, NOISE_PER_SAMPLE, NOISE_DIRECTION_ONLY, NOISE_OWN_VELOCITY = 0, 1, 2, 3
NOISE_CODES = {
    "rate_bounded": NOISE_RATE_BOUNDED,
    "per_sample": NOISE_PER_SAMPLE,
    "direction_only": NOISE_DIRECTION_ONLY,
    "own_velocity": NOISE_OWN_VELOCITY,
}

# -- termination.rule (MODEL §8)
NEAR_MISS_CONE, NEAR_MISS_ORIGINAL = 0, 1
NEAR_MISS_CODES = {"cone": NEAR_MISS_CONE, "original": NEAR_MISS_ORIGINAL}

# -- flight.mode_rule (docs/model.md §4.4)
MODE_RULE_CODE, MODE_RULE_PAPER_TEXT = 0, 1
MODE_RULE_CODES = {"code": MODE_RULE_CODE, "paper_text": MODE_RULE_PAPER_TEXT}

# -- flight.roll_moment (docs/model.md §5): packed into the species as the moment arm's
# b0 + b1 φ (stoop.species.pack_species), so the kernels compute either without a branch
ROLL_MOMENT_SPAN, ROLL_MOMENT_EQ89 = 0, 1
ROLL_MOMENT_CODES = {"span": ROLL_MOMENT_SPAN, "eq89": ROLL_MOMENT_EQ89}

# -- guidance.sample_phase (docs/model.md §6)
PHASE_ALIGNED, PHASE_RANDOM = 0, 1
SAMPLE_PHASE_CODES = {"aligned": PHASE_ALIGNED, "random": PHASE_RANDOM}

# -- model.dynamics and model.target (closed-form checks, issue #2)
DYNAMICS_FULL, DYNAMICS_IDEAL = 0, 1
DYNAMICS_CODES = {"full": DYNAMICS_FULL, "ideal": DYNAMICS_IDEAL}
TARGET_PREY, TARGET_STATIONARY, TARGET_CONSTANT_VELOCITY = 0, 1, 2
TARGET_CODES = {
    "prey": TARGET_PREY,
    "stationary": TARGET_STATIONARY,
    "constant_velocity": TARGET_CONSTANT_VELOCITY,
}

# -- species.<bird>.friction (MODEL §3)
FRICTION_CONSTANT, FRICTION_BLASIUS = 0, 1
FRICTION_CODES = {"constant": FRICTION_CONSTANT, "blasius": FRICTION_BLASIUS}

#: config key -> its codes (stoop.model checks the choices against these).
VARIANTS = {
    "prey.motion": MOTION_CODES,
    "prey.evasion": EVASION_CODES,
    "guidance.law": LAW_CODES,
    "guidance.delay": DELAY_CODES,
    "guidance.vision_noise": NOISE_CODES,
    "termination.rule": NEAR_MISS_CODES,
    "flight.mode_rule": MODE_RULE_CODES,
    "flight.roll_moment": ROLL_MOMENT_CODES,
    "guidance.sample_phase": SAMPLE_PHASE_CODES,
    "model.dynamics": DYNAMICS_CODES,
    "model.target": TARGET_CODES,
    "species.friction": FRICTION_CODES,
}
