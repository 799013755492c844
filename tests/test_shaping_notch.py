"""Tests of flexjoint.shaping.notch (SPEC §2.3, (2.25)-(2.28), §12)."""

from __future__ import annotations

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import InputError
from flexjoint.lti import zpk
from flexjoint.shaping.notch import (
    notch_for_plant,
    notch_from_pole_pair,
    resonant_pair,
    zeta_from_real_poles,
)

PRINTED_RTOL = 1e-4  # printed numbers carry 4-5 significant digits
EXACT_RTOL = 1e-9


def two_mass_plant() -> control.TransferFunction:
    # (2.19): 200 (s^2 + 40.5 s + 5e4) / (s (s + 1)(s^2 + 56.7 s + 7e4))
    num = 200.0 * np.array([1.0, 40.5, 5e4])
    den = np.polymul([1.0, 1.0, 0.0], [1.0, 56.7, 7e4])
    return control.tf(num, den)


def test_notch_from_pole_pair_numerator_matches_2_27():
    # (2.25)-(2.27): omega_n = 264.5751, zeta1 = 0.1072 -> s^2 + 56.72 s + 7e4
    GN = notch_from_pole_pair(264.5751, 0.1072)
    assert_allclose(GN.num[0][0], [1.0, 56.72, 7e4], rtol=PRINTED_RTOL)
    assert_allclose(GN.den[0][0], [1.0, 2 * 264.5751, 264.5751**2], rtol=EXACT_RTOL)


def test_notch_unit_gain_at_dc_and_high_frequency():
    GN = notch_from_pole_pair(100.0, 0.05, 0.8)
    assert_allclose(abs(GN(0.0)), 1.0, rtol=EXACT_RTOL)
    assert_allclose(abs(GN(1j * 1e8)), 1.0, rtol=1e-5)
    # at the notch frequency the gain is zeta1/zeta2
    assert_allclose(abs(GN(1j * 100.0)), 0.05 / 0.8, rtol=EXACT_RTOL)


def test_resonant_pair_of_two_mass_plant_matches_2_24():
    # (2.20)-(2.24): poles -28.35 +- 263.05j, zeta = 0.1072, omega_n = 264.5751
    pr = resonant_pair(two_mass_plant())
    assert_allclose(pr.omega_n, 264.5751, rtol=PRINTED_RTOL)
    assert_allclose(pr.zeta, 0.1072, rtol=1e-3)  # 0.10715 printed as 0.1072
    assert_allclose([pr.pole.real, pr.pole.imag], [-28.35, 263.05], rtol=PRINTED_RTOL)


def test_notch_for_plant_cancels_resonant_pair():
    G = two_mass_plant()
    GN = notch_for_plant(G)
    # zeros of the notch are exactly the plant's resonant denominator
    assert_allclose(GN.num[0][0], [1.0, 56.7, 7e4], rtol=1e-8)
    # (2.28): G GN = 200 (s^2+40.5s+5e4) / (s (s+1)(s+wn)^2) with zeta2 = 1
    wn = np.sqrt(7e4)
    Gp = zpk(200.0, np.roots([1.0, 40.5, 5e4]), [0.0, -1.0, -wn, -wn])
    w = np.array([0.3, 3.0, 30.0, 264.0, 3000.0])
    assert_allclose(G(1j * w) * GN(1j * w), Gp(1j * w), rtol=1e-8)


def test_zeta_from_real_poles_recovers_zeta2_of_2_27():
    # §12: the printed (s+268.3)(s+260.9) corresponds to zeta2 = 1.0001, not 1.001
    z2, wn = zeta_from_real_poles(268.3, 260.9)
    assert_allclose(z2, 1.0001, atol=5e-5)
    assert abs(z2 - 1.001) > 5e-4
    assert_allclose(wn, 264.5751, rtol=PRINTED_RTOL)


def test_notch_with_zeta2_1_0001_reproduces_printed_poles():
    # independent direction: zeta2 = 1.0001 gives poles 268.3 and 260.9 to 4 digits
    poles = np.sort(-np.roots(notch_from_pole_pair(264.5751, 0.1072, 1.0001).den[0][0]).real)
    assert_allclose(poles, [260.9, 268.3], rtol=2e-4)
    poles_1001 = np.sort(-np.roots(notch_from_pole_pair(264.5751, 0.1072, 1.001).den[0][0]).real)
    assert not np.allclose(poles_1001, [260.9, 268.3], rtol=1e-2)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"omega_n": 0.0, "zeta1": 0.1}, "omega_n"),
        ({"omega_n": -1.0, "zeta1": 0.1}, "omega_n"),
        ({"omega_n": 10.0, "zeta1": 0.0}, "zeta1"),
        ({"omega_n": 10.0, "zeta1": 0.1, "zeta2": -1.0}, "zeta2"),
        ({"omega_n": 10.0, "zeta1": 0.1, "zeta2": float("inf")}, "zeta2"),
        ({"omega_n": float("nan"), "zeta1": 0.1}, "omega_n"),
    ],
)
def test_notch_from_pole_pair_bad_input_raises(kwargs, field):
    with pytest.raises(InputError, match=field):
        notch_from_pole_pair(**kwargs)


def test_notch_for_plant_without_complex_poles_raises():
    with pytest.raises(InputError, match="no complex"):
        notch_for_plant(zpk(1.0, [], [-1.0, -2.0]))


def test_zeta_from_real_poles_bad_input_raises():
    with pytest.raises(InputError, match="p2"):
        zeta_from_real_poles(1.0, 0.0)
