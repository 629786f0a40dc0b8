"""Counter-based random numbers keyed by (seed, engagement index, stream), MODEL §9.

SplitMix64 (Steele, Lea & Flood 2014): draw k of a key is mix(key + (k+1)·γ), so a
stream is a pure function of its key and the draw count. Engagement i sees the same
numbers whatever the thread count, chunking, sharding or resume.
"""

from __future__ import annotations

import numpy as np

from stoop._jit import PHYS, njit

GAMMA = np.uint64(0x9E3779B97F4A7C15)
M1 = np.uint64(0xBF58476D1CE4E5B9)
M2 = np.uint64(0x94D049BB133111EB)
S30 = np.uint64(30)
S27 = np.uint64(27)
S31 = np.uint64(31)
S11 = np.uint64(11)
TWO_M53 = 1.0 / 9007199254740992.0

# Streams: separate so that, e.g., changing the visual error leaves the prey's path alone.
STREAM_STRATEGY = 0
STREAM_PREY_INIT = 1
STREAM_PREY_FORCING = 2
STREAM_VISION = 3
STREAM_CONTROL = 4
STREAM_SAMPLE_PHASE = 5  # guidance.sample_phase = "random": one draw per engagement


@njit(**PHYS)
def mix64(z):
    """SplitMix64 finaliser of a uint64."""
    z = (z ^ (z >> S30)) * M1
    z = (z ^ (z >> S27)) * M2
    return z ^ (z >> S31)


@njit
def stream_key(seed, index, stream):
    """The uint64 state that starts stream `stream` of engagement `index` under `seed`."""
    k = mix64(np.uint64(seed) + GAMMA)
    k = mix64(k ^ np.uint64(index))
    return mix64(k ^ (np.uint64(stream) * GAMMA))


@njit(**PHYS)
def next_uniform(state):
    """(new state, U[0, 1) double with 53 random bits)."""
    state = state + GAMMA
    return state, float(mix64(state) >> S11) * TWO_M53
