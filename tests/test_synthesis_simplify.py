"""Tests of flexjoint.synthesis.simplify (SPEC §5 post-processing; (2.34)-(2.36),
(3.4)-(3.7), (3.13)-(3.15), (4.10)-(4.13), (4.20)-(4.21))."""

from __future__ import annotations

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import InputError, VerificationError
from flexjoint.lti import Zpk, zpk
from flexjoint.synthesis.simplify import (
    integrator_from_lowest_pole,
    remove_low_frequency_pairs,
    replace_fast_pole,
    scale,
    simplify_controller,
)

PRINTED_RTOL = 1e-4  # printed controllers carry 4-5 significant digits
EXACT_RTOL = 1e-12


def q(b: float, c: float) -> list[complex]:
    """Roots of s^2 + b s + c."""
    return list(np.roots([1.0, b, c]))


def sorted_roots(roots) -> np.ndarray:
    r = np.asarray(roots, dtype=complex)
    return r[np.lexsort((r.imag, np.abs(r)))]


def assert_zpk(K: Zpk, gain: float, zeros, poles, rtol: float) -> None:
    assert len(K.zeros) == len(zeros) and len(K.poles) == len(poles)
    assert_allclose(K.gain, gain, rtol=rtol)
    assert_allclose(sorted_roots(K.zeros), sorted_roots(zeros), rtol=rtol, atol=1e-12)
    assert_allclose(sorted_roots(K.poles), sorted_roots(poles), rtol=rtol, atol=1e-12)


# --------------------------------------------------------------------- chapter 4 (4.10)->(4.13)
def k_4_10() -> Zpk:
    # (4.10) solver output
    return Zpk(
        1324.6,
        [-0.8279, -0.3794, *q(112.6, 2.808e4)],
        [-9474.0, -0.2439, -0.0002906, *q(58.18, 1.455e4)],
    )


def g_4_3() -> control.TransferFunction:
    # (4.3) velocity plant times Kt Gs Gf = 1.0536 (SPEC §2.4)
    return zpk(73.529 * 1.0536, q(58.18, 1.455e4), [-0.3794, *q(112.7, 2.808e4)])


def test_chapter4_velocity_controller_4_10_to_4_13():
    r = simplify_controller(
        k_4_10(),
        g_4_3(),
        [
            "integrator_from_lowest_pole",
            ("replace_fast_pole", {"old": 9474, "new": 800}),
            ("scale", {"Kc": 1.2}),
        ],
    )
    # (4.13): 134.22 (s+0.8279)(s+0.3794)(s^2+112.6s+2.808e4)
    #         / (s (s+800)(s+0.2439)(s^2+58.18s+1.455e4))
    assert_zpk(
        r.controller,
        134.22,
        [-0.8279, -0.3794, *q(112.6, 2.808e4)],
        [0.0, -800.0, -0.2439, *q(58.18, 1.455e4)],
        rtol=PRINTED_RTOL,
    )
    print(f"(4.13) reproduced: {r.controller.describe()}")
    assert [s.name for s in r.steps] == [
        "input",
        "integrator_from_lowest_pole",
        "replace_fast_pole",
        "scale",
    ]
    assert all(s.stable for s in r.steps) and r.stable
    assert "gain 1324.6 -> 111.85" in r.steps[2].note


def test_replace_fast_pole_keeps_response_below_new_pole():
    # independent: k/(s+p) ~ k/p for w << p_new, so K is unchanged at low frequency
    K = integrator_from_lowest_pole(k_4_10())
    K2 = replace_fast_pole(K, 9474, 800)
    for w in (1.0, 5.0, 20.0):
        assert_allclose(K2(1j * w), K(1j * w), rtol=0.03 * w / 20 + 1e-3)
    assert_allclose(K2.gain, 1324.6 * 800 / 9474, rtol=EXACT_RTOL)


# --------------------------------------------------------------------- chapter 2 (2.34)->(2.36)
def k_2_34() -> Zpk:
    return Zpk(
        302.26,
        [-268.3, -260.9, -0.9926, -0.03279, -0.0004242],
        [-0.02439, -1.318e-7, *q(178.8, 9192.0), *q(42.69, 5.001e4)],
    )


def g_2_28() -> control.TransferFunction:
    # (2.28): 200 (s^2+40.5s+5e4) / (s (s+1)(s+260.9)(s+268.3))
    return zpk(200.0, q(40.5, 5e4), [0.0, -1.0, -260.9, -268.3])


def test_chapter2_controller_2_34_to_2_36():
    r = simplify_controller(
        k_2_34(),
        g_2_28(),
        [("remove_low_frequency_pairs", {"omega_max": 1e-2}), ("scale", {"Kc": 1.88})],
    )
    K = r.controller
    print(f"(2.36) reproduced: {K.describe()}; printed gain 568.25")
    # (2.36) gain 568.25 = 302.26 * 1.88 (to ~0.1 %)
    assert_allclose(K.gain, 568.25, rtol=1e-3)
    # the pair zero 0.0004242 / pole 1.318e-7 is gone, everything else kept from (2.34)
    assert_zpk(
        K,
        302.26 * 1.88,
        [-268.3, -260.9, -0.9926, -0.03279],
        [-0.02439, *q(178.8, 9192.0), *q(42.69, 5.001e4)],
        rtol=EXACT_RTOL * 1e3,
    )
    # (2.36) prints s^2+178.9s+9204 for (2.34)'s s^2+178.8s+9192: agree to 0.2 %
    assert_allclose(
        sorted_roots(K.poles),
        sorted_roots([-0.02439, *q(178.9, 9204.0), *q(42.69, 5.001e4)]),
        rtol=2e-3,
    )
    assert all(s.stable for s in r.steps)


def test_remove_low_frequency_pairs_with_rtol_requires_near_cancellation():
    # with rtol the (2.34) pair (ratio ~3200) is not a near cancellation: kept
    K = remove_low_frequency_pairs(k_2_34(), 1e-2, rtol=0.1)
    assert len(K.zeros) == 5 and len(K.poles) == 6
    K2 = remove_low_frequency_pairs(Zpk(1.0, [-1.0e-3], [-1.05e-3, -10.0]), 1e-2, rtol=0.1)
    assert tuple(K2.zeros) == () and tuple(K2.poles) == (complex(-10.0),)


# --------------------------------------------------------------------- chapter 3
def test_chapter3_velocity_controller_3_4_to_3_7():
    # (3.4) -> (3.7): pole 0.0002641 moved to the origin, Kc = 35 (gain 1.729 * 35 = 60.515)
    K = Zpk(
        1.729,
        [-268.4, -260.8, -0.9986, -0.6345],
        [-216.6, -0.02435, -0.0002641, *q(40.5, 5e4)],
    )
    G = zpk(200.0, q(40.5, 5e4), [-1.0, -260.9, -268.3])  # (3.2)
    r = simplify_controller(K, G, ["integrator_from_lowest_pole", ("scale", {"Kc": 35})])
    assert_zpk(
        r.controller,
        60.514,
        [-268.4, -260.8, -0.9986, -0.6345],
        [0.0, -216.6, -0.02435, *q(40.5, 5e4)],
        rtol=PRINTED_RTOL,
    )
    assert r.stable


def test_chapter3_position_controller_3_13_to_3_15():
    # (3.13) -> (3.15): pair zero 2.634e-5 / pole 8.895e-6 removed, Kc = 2.2
    K = Zpk(
        4959.1,
        [-0.6415, -0.3756, -2.634e-5, *q(216.0, 1.197e4)],
        [-1142.0, -0.6345, -0.3658, -8.895e-6, *q(144.3, 7129.0)],
    )
    G = zpk(12103.0, [-0.6345], [0.0, -0.6415, *q(216.0, 1.197e4)])  # (3.11)
    r = simplify_controller(
        K, G, [("remove_low_frequency_pairs", {"omega_max": 1e-3}), ("scale", {"Kc": 2.2})]
    )
    assert_zpk(
        r.controller,
        10910.0,
        [-0.6415, -0.3756, *q(216.0, 1.197e4)],
        [-1142.0, -0.6345, -0.3658, *q(144.3, 7129.0)],
        rtol=PRINTED_RTOL,
    )
    assert r.stable


def test_chapter4_position_controller_4_20_to_4_21():
    # (4.20) -> (4.21): remove pair 0.0005211 / 4.28e-5, pole 1.19e4 -> 900.
    # printed 81438; 1.079e6 * 900 / 1.19e4 = 81605 (the printed pole 1.19e4 is rounded)
    K = Zpk(
        1.079e6,
        [-786.8, -12.58, -0.8697, -0.3299, -0.0005211],
        [-1.19e4, -510.1, -136.9, -0.8279, -0.2439, -4.28e-5],
    )
    K = remove_low_frequency_pairs(K, 1e-2)
    K = replace_fast_pole(K, 1.19e4, 900)
    print(f"(4.21) reproduced gain {K.gain:.6g} vs printed 81438")
    assert_allclose(K.gain, 1.079e6 * 900 / 1.19e4, rtol=EXACT_RTOL)
    assert_allclose(K.gain, 81438.0, rtol=3e-3)
    assert_allclose(
        sorted_roots(K.poles),
        sorted_roots([-510.1, -900.0, -136.9, -0.8279, -0.2439]),
        rtol=EXACT_RTOL,
    )


# --------------------------------------------------------------------- verification / errors
def test_simplify_detects_destabilising_step():
    G = zpk(1.0, [], [0.0, -1.0])
    K = Zpk(1.0, [], [-100.0])
    with pytest.raises(VerificationError, match="scale"):
        simplify_controller(K, G, [("scale", {"Kc": 1e5})])
    r = simplify_controller(K, G, [("scale", {"Kc": 1e5})], on_unstable="record")
    assert r.steps[0].stable and not r.steps[1].stable and not r.stable
    assert "UNSTABLE" in r.steps[1].note


def test_zpk_realisations_agree():
    K = integrator_from_lowest_pole(k_4_10())
    w = np.array([0.01, 1.0, 100.0, 1e4])
    tfv = np.asarray(K.to_tf()(1j * w)).reshape(-1)
    ssv = np.asarray(K.to_ss()(1j * w)).reshape(-1)
    direct = np.array([K(1j * x) for x in w])
    assert_allclose(ssv, direct, rtol=1e-9)
    assert_allclose(tfv, direct, rtol=1e-6)
    assert_zpk(Zpk.from_lti(zpk(2.0, [-1.0], [-3.0, -4.0])), 2.0, [-1.0], [-3.0, -4.0], 1e-12)


def test_integrator_from_lowest_pole_edge_cases():
    K = Zpk(1.0, [], [0.0, -1.0])
    assert integrator_from_lowest_pole(K) is K
    with pytest.raises(InputError, match="complex"):
        integrator_from_lowest_pole(Zpk(1.0, [], q(0.2, 0.01) + [-10.0]))
    with pytest.raises(InputError, match="unstable"):
        integrator_from_lowest_pole(Zpk(1.0, [], [1e-3, -10.0]))


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: replace_fast_pole(k_4_10(), 5000, 800), "old: no real pole"),
        (lambda: replace_fast_pole(k_4_10(), 9474, 0), "new: must be > 0"),
        (lambda: scale(k_4_10(), -1.0), "Kc: must be > 0"),
        (lambda: remove_low_frequency_pairs(k_4_10(), 0.0), "omega_max"),
        (lambda: scale(Zpk(1.0, [-1.0, -2.0], [-3.0]), 1.0), "improper"),
        (lambda: simplify_controller(k_4_10(), g_4_3(), ["bogus"]), "unknown step"),
        (lambda: simplify_controller(k_4_10(), g_4_3(), on_unstable="x"), "on_unstable"),
    ],
)
def test_bad_input_raises(call, match):
    with pytest.raises(InputError, match=match):
        call()
