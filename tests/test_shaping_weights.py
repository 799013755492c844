"""Tests of flexjoint.shaping.weights (SPEC §4, (1.12)-(1.28), (2.29)-(2.33), (3.12),
(4.6)-(4.9))."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import FlexjointError, InputError
from flexjoint.lti import to_zpk, zpk
from flexjoint.shaping.specs import Specs, constraints
from flexjoint.shaping.weights import (
    check_weight_peaks,
    check_ws_disturbance,
    check_wt_noise,
    np_rs_rp,
    w1mod,
    w2mod,
    weights_from_constraints,
    ws_omega2,
    ws_weight,
    wt_weight,
    wu_weight,
)

SIG4_RTOL = 5e-4  # printed coefficients carry 4 significant digits
EXACT_RTOL = 1e-9
GRID_RTOL = 1e-6  # refined peak vs. brute-force 2e6-point grid


def monic(tf: control.TransferFunction) -> tuple[float, np.ndarray, np.ndarray]:
    """(gain, monic numerator, monic denominator) of a SISO transfer function."""
    num = np.trim_zeros(np.asarray(tf.num[0][0], dtype=float), "f")
    den = np.trim_zeros(np.asarray(tf.den[0][0], dtype=float), "f")
    return num[0] / den[0], num / num[0], den / den[0]


def chapter4_constraints():
    return constraints(Specs(overshoot=0.1, rise_time=0.5, settling_time=1.5, ramp_error=1e-4))


def test_ws_omega2_matches_2_29():
    # (2.29): a = 1e-4, omega1 = 3e-4, Sp0 = 1.3611 -> omega2 = 2.0207
    assert_allclose(ws_omega2(1e-4, 3e-4, 1.3611), 2.0207, rtol=5e-5)


def test_ws_inverse_matches_2_30_coefficientwise():
    # (2.30): WS^-1 = 1.3611 s (s + 0.0003) / (s^2 + 2.857 s + 4.083)
    g, num, den = monic(1 / ws_weight(1e-4, 3e-4, 1.3611))
    assert_allclose(g, 1.3611, rtol=SIG4_RTOL)
    assert_allclose(num, [1.0, 3e-4, 0.0], rtol=SIG4_RTOL, atol=1e-15)
    assert_allclose(den, [1.0, 2.857, 4.083], rtol=SIG4_RTOL)


def test_ws_weight_matches_w1_of_2_33_and_3_12():
    # (2.33): W1 = 0.73472 (s^2 + 0.165 s + 0.01361) / (s (s + 1e-6)): a = 1e-4, omega1 = 1e-6
    g, num, den = monic(ws_weight(1e-4, 1e-6, 1.3611))
    assert_allclose(g, 0.73472, rtol=SIG4_RTOL)
    assert_allclose(num, [1.0, 0.165, 0.01361], rtol=SIG4_RTOL)
    assert_allclose(den, [1.0, 1e-6, 0.0], rtol=SIG4_RTOL)
    # (3.12): W1 = 0.73472 (s^2 + 0.5217 s + 0.1361) / (s (s + 1e-5))
    g, num, den = monic(ws_weight(1e-4, 1e-5, 1.3611))
    assert_allclose(g, 0.73472, rtol=SIG4_RTOL)
    assert_allclose(num, [1.0, 0.5217, 0.1361], rtol=SIG4_RTOL)


def test_ws_weight_exact_butterworth_option():
    WS = ws_weight(1e-4, 3e-4, 1.3611, c=math.sqrt(2.0))
    _, _, den = monic(1 / WS)
    w2 = ws_omega2(1e-4, 3e-4, 1.3611)
    assert_allclose(den, [1.0, math.sqrt(2.0) * w2, w2**2], rtol=EXACT_RTOL)


def test_wt_inverse_matches_2_31_and_4_7():
    # (2.31): WT^-1 = 1.0487 / (s/10 + 1)^2 = 104.87 / (s^2 + 20 s + 100)
    g, num, den = monic(1 / wt_weight(10.0, 1.0487))
    assert_allclose(g, 104.87, rtol=SIG4_RTOL)
    assert_allclose(den, [1.0, 20.0, 100.0], rtol=EXACT_RTOL)
    # (4.7): WT^-1 = 235.95 / (s + 15)^2
    g, _, den = monic(1 / wt_weight(15.0, chapter4_constraints().Tp0))
    assert_allclose(g, 235.95, rtol=SIG4_RTOL)
    assert_allclose(den, [1.0, 30.0, 225.0], rtol=EXACT_RTOL)


def test_wt_weight_form_1_16_has_butterworth_numerator():
    g, num, _ = monic(wt_weight(10.0, 2.0, form="1.16"))
    assert_allclose(g, 1.0 / (2.0 * 100.0), rtol=EXACT_RTOL)
    assert_allclose(num, [1.0, 10.0 * math.sqrt(2.0), 100.0], rtol=EXACT_RTOL)


def test_wu_weight_limits():
    WU = wu_weight(50.0, 0.2, 3.0)
    assert_allclose(abs(WU(0.0)), 0.2, rtol=EXACT_RTOL)
    assert_allclose(abs(WU(1e10j)), 3.0, rtol=1e-6)
    # the magnitude crosses 1 between r0 and rinf near omega0 (within a factor 2)
    w = np.logspace(0, 4, 4001)
    wcross = w[np.argmin(np.abs(np.abs(WU(1j * w)) - 1.0))]
    assert 25.0 < wcross < 100.0


def test_w1mod_matches_4_9():
    # (4.9): W1mod = 0.73472 (s^2 + 2.857 s + 4.083) / ((s + 0.0003)(s + 0.2439)),
    # lambda = 0.1 omega_c = 0.2439 (omega_c = 2.4388 from SPEC §3)
    w = weights_from_constraints(chapter4_constraints(), omega1=3e-4, omega3=15.0)
    assert_allclose(w.lam, 0.2439, rtol=SIG4_RTOL)
    assert w.order == 1
    g, num, den = monic(w.W1mod)
    assert_allclose(g, 0.73472, rtol=SIG4_RTOL)
    assert_allclose(num, [1.0, 2.857, 4.083], rtol=SIG4_RTOL)
    assert_allclose(den, np.poly([-3e-4, -0.2439]), rtol=SIG4_RTOL)
    # W1mod is stable (the integrator was replaced by the pole at -lambda)
    p = to_zpk(w.W1mod).poles
    assert np.all(p.real < 0)
    # W2mod = 1/Tp0 (1.28)
    assert_allclose(w.W2mod(0.0).real, 1 / 1.0487, rtol=SIG4_RTOL)
    assert_allclose(w2mod(1.0487)(5j).real, 1 / 1.0487, rtol=EXACT_RTOL)


def test_w1mod_higher_order_and_no_integrator():
    W1 = zpk(2.0, [-1.0], [0.0, 0.0, -10.0])
    Gz = to_zpk(w1mod(W1, 2, 0.5))
    k, z, p = Gz.gain, Gz.zeros, Gz.poles
    assert_allclose(k, 2.0, rtol=EXACT_RTOL)
    assert_allclose(np.sort(p.real), [-10.0, -0.5, -0.5], rtol=1e-6)
    # no pole at 0: s^k is kept as zeros
    Gz = to_zpk(w1mod(zpk(1.0, [], [-1.0]), 1, 0.5))
    z, p = Gz.zeros, Gz.poles
    assert_allclose(np.abs(z), [0.0], atol=1e-12)


def test_check_weight_peaks_exact_values_and_pass():
    # (1.18) with the chapter-2 weights: peaks equal the bounds (at w -> inf and w = 0)
    chk = check_weight_peaks(ws_weight(1e-4, 3e-4, 1.3611), wt_weight(10.0, 1.0487), 1.3611, 1.0487)
    assert_allclose(chk.ws_inv_peak, 1.3611, rtol=1e-6)
    assert_allclose(chk.wt_inv_peak, 1.0487, rtol=1e-6)
    assert chk.passed


def test_check_weight_peaks_fails_when_bound_violated():
    # WS with Sp0 = 1.6 cannot satisfy a 1.3611 bound; WT with Tp0 = 1.2 cannot satisfy 1.0487
    chk = check_weight_peaks(ws_weight(1e-4, 3e-4, 1.6), wt_weight(10.0, 1.2), 1.3611, 1.0487)
    assert not chk.ws_ok and not chk.wt_ok and not chk.passed
    assert_allclose(chk.ws_inv_peak, 1.6, rtol=1e-5)


def test_check_weight_peaks_bad_weights_raise():
    with pytest.raises(InputError, match="WS.*improper"):
        check_weight_peaks(zpk(1.0, [], [-1.0]), wt_weight(10.0, 1.0), 1.3, 1.0)
    with pytest.raises(InputError, match="WT.*unstable"):
        check_weight_peaks(ws_weight(1e-4, 3e-4, 1.3611), zpk(1.0, [1.0], [-2.0]), 1.3, 1.0)


def test_disturbance_checks_match_brute_force():
    WS = ws_weight(1e-4, 3e-4, 1.3611)
    chk = check_ws_disturbance(WS, rho_p=1e-3, a_p=1.0, omega_p=0.05)
    w = np.linspace(0.0, 0.05, 200001)
    brute = np.max(np.abs(1 / WS(1j * w[1:])))
    assert_allclose(chk.peak, brute, rtol=GRID_RTOL)
    assert chk.passed == (brute <= 1e-3)
    assert not check_ws_disturbance(WS, rho_p=1e-6, a_p=1.0, omega_p=0.05).passed
    WT = wt_weight(10.0, 1.0487)
    chk = check_wt_noise(WT, rho_s=0.05, a_s=2.0, omega_s=60.0)
    # |WT^-1| decreases monotonically: peak at omega_s
    assert_allclose(chk.peak, 1.0487 / (1 + 36.0), rtol=1e-9)
    assert chk.passed == (1.0487 / 37.0 <= 0.025)


def loop_example() -> control.TransferFunction:
    return zpk(50.0, [], [0.0, -10.0])


def brute_force(L, WS, WT, WU):
    # independent: direct transfer-function evaluation on a dense grid
    w = np.logspace(-6, 6, 2_000_001)
    s = 1j * w
    Lv = L(s)
    S, T = 1 / (1 + Lv), Lv / (1 + Lv)
    a = np.abs(WS(s) * S)
    b = np.abs(WT(s) * T)
    c = np.abs(WU(s) * T)
    return a.max(), b.max(), c.max(), (a + c).max()


def test_np_rs_rp_matches_brute_force_grid():
    L = loop_example()
    WS, WT, WU = ws_weight(0.5, 0.01, 1.5), wt_weight(30.0, 1.2), wu_weight(20.0, 0.1, 2.0)
    r = np_rs_rp(L, WS, WT, WU)
    ref = brute_force(L, WS, WT, WU)
    assert_allclose([r.ws_s, r.wt_t, r.wu_t, r.rp], ref, rtol=GRID_RTOL)
    assert r.np_ok and r.rs_ok and (r.rp_ok == (ref[3] < 1))


def test_np_rs_rp_detects_failed_performance():
    # |S*(0)| = 10/50 = 0.2 > a = 0.1: ||WS S|| >= 2 at low frequency
    r = np_rs_rp(loop_example(), ws_weight(0.1, 0.01, 1.5))
    assert r.ws_s > 1.9 and not r.np_ok
    assert r.wt_t is None and r.rs_ok is None and r.rp_ok is None


def test_np_rs_rp_unstable_loop_raises():
    with pytest.raises(FlexjointError, match="unstable"):
        np_rs_rp(zpk(100.0, [], [0.0, -1.0, -2.0]), ws_weight(0.5, 0.01, 1.5))


def test_np_rs_rp_bad_weights_raise():
    L = zpk(10.0, [], [-1.0])  # T has relative degree 1
    with pytest.raises(InputError, match="WT.*improper"):
        np_rs_rp(L, ws_weight(0.5, 0.01, 1.5), WT=wt_weight(30.0, 1.2))
    with pytest.raises(InputError, match="WU.*unstable"):
        np_rs_rp(L, ws_weight(0.5, 0.01, 1.5), WU=zpk(1.0, [], [2.0]))


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: ws_weight(0.0, 1.0, 1.0), "a: must be > 0"),
        (lambda: ws_weight(1.0, -1.0, 1.0), "omega1: must be > 0"),
        (lambda: ws_weight(1.0, 1.0, 0.0), "Sp0: must be > 0"),
        (lambda: wt_weight(0.0, 1.0), "omega3: must be > 0"),
        (lambda: wt_weight(1.0, 1.0, form="1.18"), "form"),
        (lambda: wu_weight(1.0, 0.0, 1.0), "r0: must be > 0"),
        (lambda: w1mod(zpk(1.0, [], [0.0]), -1, 1.0), "order"),
        (lambda: w1mod(zpk(1.0, [], [0.0]), 1, 0.0), "lam: must be > 0"),
        (lambda: w2mod(-1.0), "Tp0: must be > 0"),
        (lambda: weights_from_constraints(object(), 1.0, 1.0), "constraints"),
        (
            lambda: weights_from_constraints(constraints(Specs(0.1, 0.5, 1.5)), 1e-3, 10.0),
            "a: no",
        ),
    ],
)
def test_bad_input_raises(call, match):
    with pytest.raises(InputError, match=match):
        call()
