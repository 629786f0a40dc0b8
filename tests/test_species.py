"""stoop.species: Table 4 packed for the kernel; derived constants against hand values.

Hand values (MODEL §3, Eq 23, 88; Table 4 falcon: m 0.528 kg, m_w 0.032 kg, J 2501.3e-6,
b_max 0.873 m, l_w 0.284 m, f 5.1 Hz, θ 0.4π; g 9.81, ρ 1.2):
L0 = 1.7·0.528·9.81 = 8.805456 N; b_min = 0.873 − 2·0.284 = 0.305 m;
¼·0.098²·0.528^0.70·0.032 = 4.91344e-5; 0.098·0.528^0.35·2501.3e-6 = 1.96026e-4;
T = π³/16·1.2·0.873²·sin²(0.2π)·5.1²·0.284² = 1.284558 N.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from stoop import species as sp
from stoop.codes import FRICTION_BLASIUS, FRICTION_CONSTANT
from stoop.errors import ConfigError
from stoop.species import FALCON, STARLING, Atmosphere, pack_species


def test_falcon_derived_constants() -> None:
    p = pack_species(FALCON)
    assert p.shape == (sp.N_SPECIES_PARAMS,) and p.dtype == np.float64
    assert p[sp.S_L0] == pytest.approx(8.805456, rel=1e-12)
    assert p[sp.S_BMIN] == pytest.approx(0.305, rel=1e-12)
    assert p[sp.S_DB] == pytest.approx(0.568, rel=1e-12)
    assert p[sp.S_ICONST] == pytest.approx(4.91344e-5, rel=1e-5)
    assert p[sp.S_IJ] == pytest.approx(1.96026e-4, rel=1e-5)
    assert p[sp.S_THRUST] == pytest.approx(1.284558, rel=1e-6)
    assert p[sp.S_M] == 0.528 and p[sp.S_SW] == 89.7e-3 and p[sp.S_G] == 9.81
    assert p[sp.S_FRICTION] == FRICTION_CONSTANT
    assert math.isinf(p[sp.S_LCAP]) and math.isinf(p[sp.S_RCAP])


def test_starling_and_overrides() -> None:
    p = pack_species(STARLING)
    assert p[sp.S_L0] == pytest.approx(1.7 * 0.070 * 9.81, rel=1e-12)
    assert p[sp.S_BMIN] == pytest.approx(0.020, abs=1e-12)
    q = pack_species(FALCON.with_overrides(b_min=0.4, load_factor_cap=2.0, friction="blasius"),
                     Atmosphere(g=10.0))
    assert q[sp.S_BMIN] == 0.4 and q[sp.S_DB] == pytest.approx(0.473, rel=1e-12)
    assert q[sp.S_LCAP] == pytest.approx(2.0 * 0.528 * 10.0, rel=1e-12)
    assert q[sp.S_L0] == pytest.approx(1.7 * 0.528 * 10.0, rel=1e-12)
    assert q[sp.S_FRICTION] == FRICTION_BLASIUS


def test_indices_are_distinct_and_dense() -> None:
    idx = [v for k, v in vars(sp).items() if k.startswith("S_") and isinstance(v, int)]
    assert sorted(idx) == list(range(sp.N_SPECIES_PARAMS))


def test_bad_values_name_the_key() -> None:
    with pytest.raises(ConfigError, match=r"species\.falcon\.b_min"):
        FALCON.with_overrides(b_min=1.0)
    with pytest.raises(ConfigError, match=r"species\.falcon\.friction"):
        FALCON.with_overrides(friction="laminar")
