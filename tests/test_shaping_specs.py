"""Tests of flexjoint.shaping.specs (SPEC §3)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import InputError
from flexjoint.shaping.specs import (
    Specs,
    complementary_peak,
    constraints,
    crossover_from_natural,
    damping_from_overshoot,
    sensitivity_peak,
)

SIG3_RTOL = 5e-3  # omega_c1 = 1.79 is printed with 3 significant digits
EXACT_RTOL = 1e-9
GRID_RTOL = 1e-6  # dense-grid peak search vs. closed form


def reference_constraints():
    return constraints(Specs(overshoot=0.1, rise_time=0.5, settling_time=1.5, ramp_error=1e-4))


def assert_printed(value: float, printed: str) -> None:
    """``value`` rounds to the printed decimal string (half a unit of its last digit)."""
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    assert_allclose(value, float(printed), rtol=0, atol=0.5 * 10.0**-decimals * (1 + 1e-9))


def test_constraints_match_spec_section_3_numbers():
    # SPEC §3 reference numbers (s = 0.1, tr = 0.5, ts = 1.5 at 5 %, e_r = 1e-4),
    # each must round to the printed digits (4 significant digits; 1.79 has 3)
    c = reference_constraints()
    assert_printed(c.zeta, "0.5912")
    assert_printed(c.Tp0, "1.0487")
    assert_printed(c.Tp0_dB, "0.4127")
    assert_printed(c.Sp0, "1.3611")
    assert_printed(c.Sp0_dB, "2.6775")
    assert_printed(c.omega_n1, "2.4797")
    assert_printed(c.omega_c1, "1.79")
    assert_printed(c.omega_n2, "3.3784")
    assert_printed(c.omega_c2, "2.4388")
    assert c.omega_n == c.omega_n2 and c.omega_c == c.omega_c2
    assert c.system_type == 1
    assert_allclose(c.S0_bound, 1e-4, rtol=EXACT_RTOL)


def test_printed_crossover_formula_is_a_typo():
    # SPEC §12: sqrt(1 - 4 zeta^4) does not give 1.79; sqrt(1 + 4 zeta^4) does
    c = reference_constraints()
    z = c.zeta
    typo = c.omega_n1 * math.sqrt(math.sqrt(1 - 4 * z**4) - 2 * z**2)
    assert abs(typo - 1.79) / 1.79 > 0.05
    assert_allclose(c.omega_c1, 1.79, rtol=SIG3_RTOL)


def test_damping_reproduces_overshoot_of_prototype():
    # independent: the prototype's overshoot is exp(-pi zeta / sqrt(1 - zeta^2))
    for s in (0.001, 0.05, 0.1, 0.3, 0.9):
        z = damping_from_overshoot(s)
        assert_allclose(math.exp(-math.pi * z / math.sqrt(1 - z * z)), s, rtol=EXACT_RTOL)


def test_crossover_formula_gives_unit_loop_gain():
    # independent: |wn^2 / (jw (jw + 2 zeta wn))| = 1 at wc
    for wn, z in ((2.4797, 0.5912), (10.0, 0.2), (1.0, 0.9)):
        wc = crossover_from_natural(wn, z)
        L = wn**2 / (1j * wc * (1j * wc + 2 * z * wn))
        assert_allclose(abs(L), 1.0, rtol=EXACT_RTOL)


def test_peaks_match_dense_grid_of_prototype():
    # independent: max |T| and max |S| of the prototype on a dense grid
    z, wn = 0.5912, 1.0
    w = np.linspace(1e-4, 10.0, 2_000_001)
    s = 1j * w
    den = s**2 + 2 * z * wn * s + wn**2
    assert_allclose(np.max(np.abs(wn**2 / den)), complementary_peak(z), rtol=GRID_RTOL)
    assert_allclose(np.max(np.abs(s * (s + 2 * z * wn) / den)), sensitivity_peak(z), rtol=GRID_RTOL)


def test_complementary_peak_is_one_without_resonance():
    assert complementary_peak(0.8) == 1.0


def test_specs_is_frozen():
    s = Specs(0.1, 0.5, 1.5)
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.overshoot = 0.2  # type: ignore[misc]


def test_system_type_defaults_and_override():
    assert Specs(0.1, 0.5, 1.5).system_type == 0
    assert Specs(0.1, 0.5, 1.5, ramp_error=1e-3).system_type == 1
    c = constraints(Specs(0.1, 0.5, 1.5, ramp_error=1e-3, type=2))
    assert c.system_type == 2 and c.S0_bound is None


def test_s0_bound_scales_with_kd_and_r0():
    # |e_r| = Kd |S*(0)| R0  ->  |S*(0)| <= e_r / (Kd R0)
    c = constraints(Specs(0.1, 0.5, 1.5, ramp_error=1e-3, Kd=2.0, R0=5.0))
    assert_allclose(c.S0_bound, 1e-4, rtol=EXACT_RTOL)


def test_settling_band_changes_omega_n2():
    c2 = constraints(Specs(0.1, 0.5, 1.5, settling_band=0.02))
    assert_allclose(c2.omega_n2, -math.log(0.02) / (1.5 * c2.zeta), rtol=EXACT_RTOL)


def test_zero_overshoot_raises_with_advice():
    with pytest.raises(InputError, match=r"overshoot.*0\.001"):
        Specs(overshoot=0.0, rise_time=0.2, settling_time=0.5)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"overshoot": 1.0}, r"overshoot: must lie in \(0, 1\)"),
        ({"overshoot": -0.1}, r"overshoot: must lie in \(0, 1\)"),
        ({"rise_time": 0.0}, r"rise_time: must be > 0"),
        ({"settling_time": -1.0}, r"settling_time: must be > 0"),
        ({"settling_time": 0.4}, r"settling_time: must be >= rise_time"),
        ({"settling_band": 0.5}, r"settling_band: must lie in \(0, 0.5\)"),
        ({"settling_band": 0.0}, r"settling_band: must lie in \(0, 0.5\)"),
        ({"ramp_error": 0.0}, r"ramp_error: must be > 0"),
        ({"Kd": 0.0}, r"Kd: must be > 0"),
        ({"R0": -1.0}, r"R0: must be > 0"),
        ({"type": 4}, r"type: must be an integer"),
        ({"type": 1.0}, r"type: must be an integer"),
        ({"type": 0, "ramp_error": 1e-3}, r"type: type 0 has an infinite ramp error"),
        ({"overshoot": float("nan")}, r"overshoot"),
    ],
)
def test_specs_bad_input_raises(kwargs, match):
    base = {"overshoot": 0.1, "rise_time": 0.5, "settling_time": 1.5}
    base.update(kwargs)
    with pytest.raises(InputError, match=match):
        Specs(**base)


def test_settling_time_equal_rise_time_is_allowed():
    assert Specs(0.1, 0.5, 0.5).settling_time == 0.5


def test_constraints_rejects_non_specs():
    with pytest.raises(InputError, match="specs"):
        constraints({"overshoot": 0.1})  # type: ignore[arg-type]
