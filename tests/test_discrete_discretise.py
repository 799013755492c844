"""Tests of flexjoint.discrete.discretise (SPEC §11: Tustin with prewarping, ZOH, discrete
loop checked against the continuous one)."""

from __future__ import annotations

import math
import warnings

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.discrete.discretise import (
    DiscretisationWarning,
    compare_discrete,
    discrete_loop_check,
    discrete_step,
    discretize,
    nyquist_ratio,
)
from flexjoint.errors import InputError
from flexjoint.lti import frequency_response, zpk, zpk_ss
from flexjoint.models import load_parameter_set, motorlink_ss

ANALYTIC_RTOL = 1e-12  # closed-form discrete equivalents, evaluated in float64
FORMULA_RTOL = 1e-9  # state-space path vs root-by-root formulas near roots close to z = 1
FS = 2000.0  # the drive's sample rate used throughout (Hz)
KT = 1.0536  # Kt implied by the study's loop (4.15) (README, SPEC §2)

# (4.13): 134.22 (s+0.8279)(s+0.3794)(s^2+112.6s+2.808e4) /
#         (s (s+800)(s+0.2439)(s^2+58.18s+1.455e4))
K413_GAIN = 134.22
K413_ZEROS = np.array([-0.8279, -0.3794, *np.roots([1.0, 112.6, 2.808e4])])
K413_POLES = np.array([0.0, -800.0, -0.2439, *np.roots([1.0, 58.18, 1.455e4])])


def k413() -> control.StateSpace:
    return zpk_ss(K413_GAIN, K413_ZEROS, K413_POLES)


def k413_at(s: np.ndarray) -> np.ndarray:
    """(4.13) evaluated root by root (independent of any realisation)."""
    s = np.asarray(s, dtype=complex)
    num = np.prod([s - z for z in K413_ZEROS], axis=0)
    den = np.prod([s - p for p in K413_POLES], axis=0)
    return K413_GAIN * num / den


def k413_zoh_at(z: np.ndarray) -> np.ndarray:
    """Exact ZOH equivalent of (4.13) from its partial fractions:
    r/(s-p) -> (r/p)(e^{pT}-1)/(z-e^{pT}), and the integrator r/s -> r T/(z-1)."""
    T = 1.0 / FS
    out = np.zeros_like(np.asarray(z, dtype=complex))
    for i, p in enumerate(K413_POLES):
        r = K413_GAIN * np.prod(p - K413_ZEROS) / np.prod(p - np.delete(K413_POLES, i))
        if p == 0:
            out += r * T / (z - 1.0)
        else:
            out += r / p * (np.exp(p * T) - 1.0) / (z - np.exp(p * T))
    return out


def velocity_plant() -> control.StateSpace:
    """Kt Gp Gs Gf of the COMAU axis-1 velocity loop (Gs Gf = 1), from physics."""
    return KT * motorlink_ss(load_parameter_set("comau_axis1"))


# --------------------------------------------------------------------------- analytic cases
def test_discretize_zoh_first_order_lag_analytic():
    a, T = 30.0, 1.0 / FS
    Kd = discretize(zpk(a, [], [-a]), FS, method="zoh")
    w = np.array([0.1, 10.0, 300.0, 3000.0])
    z = np.exp(1j * w * T)
    # analytic ZOH equivalent of a/(s+a): (1 - e^{-aT}) / (z - e^{-aT})
    ref = (1.0 - math.exp(-a * T)) / (z - math.exp(-a * T))
    assert float(Kd.dt) == T
    assert_allclose(frequency_response(Kd, w), ref, rtol=ANALYTIC_RTOL)


def test_discretize_tustin_first_order_lag_is_bilinear_substitution():
    a, T = 30.0, 1.0 / FS
    Kd = discretize(zpk(a, [], [-a]), FS, method="tustin")
    w = np.array([0.1, 10.0, 300.0, 3000.0])
    z = np.exp(1j * w * T)
    s = 2.0 / T * (z - 1.0) / (z + 1.0)  # analytic Tustin map
    assert_allclose(frequency_response(Kd, w), a / (s + a), rtol=ANALYTIC_RTOL)


def test_discretize_zoh_study_controller_matches_partial_fractions():
    Kd = discretize(k413(), FS, method="zoh")
    w = np.logspace(-3, np.log10(0.9 * math.pi * FS), 60)
    # independent: partial-fraction ZOH formula (docstring of k413_zoh_at)
    assert_allclose(frequency_response(Kd, w), k413_zoh_at(np.exp(1j * w / FS)), rtol=FORMULA_RTOL)


@pytest.mark.parametrize("w_p", [12.0, 120.6, 800.0, 3000.0])
def test_discretize_tustin_prewarp_exact_at_prewarp_frequency(w_p):
    K = k413()
    Kd = discretize(K, FS, method="tustin", prewarp=w_p)
    got = frequency_response(Kd, np.array([w_p]))[0]
    # the prewarped map s = (w_p / tan(w_p T/2)) (z-1)/(z+1) sends z = e^{j w_p T} to s = j w_p
    assert_allclose(got, k413_at(1j * w_p), rtol=ANALYTIC_RTOL)
    plain = frequency_response(discretize(K, FS, method="tustin"), np.array([w_p]))[0]
    if w_p >= 800.0:  # without prewarping the match is visibly off (warping)
        assert abs(plain / k413_at(1j * w_p) - 1.0) > 1e-3


def test_nyquist_ratio_study_controller():
    # fastest pole of (4.13): 800 rad/s; Nyquist at 2 kHz: pi * 2000 rad/s
    assert_allclose(nyquist_ratio(k413(), FS), 800.0 / (math.pi * FS), rtol=1e-12)


# --------------------------------------------------------------------------- frequency comparison
def test_compare_discrete_study_controller_tustin_within_stated_tolerance():
    K = k413()
    Kd = discretize(K, FS, method="tustin")
    for fraction, tol in ((0.1, 0.005), (0.2, 0.03)):  # stated tolerances
        c = compare_discrete(K, Kd, fraction)
        print(f"Tustin (4.13) at 2 kHz, up to {fraction} Nyquist: {c.max_rel_diff:.4g}")
        assert c.max_rel_diff <= tol
        assert_allclose(c.omega_max, fraction * math.pi * FS, rtol=1e-15)
        # independent: Tustin gives K_d(e^{jwT}) = K_c(j (2/T) tan(wT/2)) exactly
        w = c.omega_at_max
        ref = abs(k413_at(2j * FS * math.tan(w / (2 * FS))) / k413_at(1j * w) - 1.0)
        assert_allclose(c.max_rel_diff, ref, rtol=1e-6)


def test_compare_discrete_zoh_worse_than_tustin_half_sample_delay():
    K = k413()
    c_t = compare_discrete(K, discretize(K, FS, method="tustin"), 0.2)
    c_z = compare_discrete(K, discretize(K, FS, method="zoh"), 0.2)
    w = 0.2 * math.pi * FS
    # ZOH behaves like K e^{-j w T/2} at high frequency: |e^{-j w T/2} - 1| ~ w T / 2
    assert c_z.max_rel_diff > 5 * c_t.max_rel_diff
    assert_allclose(c_z.max_rel_diff, 2 * math.sin(w / (4 * FS)), rtol=0.1)


# --------------------------------------------------------------------------- discrete loop
def test_discrete_step_matches_plain_recursion():
    Kd = discretize(k413(), FS, method="tustin")
    T_d = control.feedback(control.series(Kd, discretize(velocity_plant(), FS, "zoh")), 1)
    y = discrete_step(T_d, 1500)
    # independent: the plain one-sample recursion
    A, B, C, D = T_d.A, T_d.B[:, 0], T_d.C[0], T_d.D[0, 0]
    x, ref = np.zeros(A.shape[0]), []
    for _ in range(1500):
        ref.append(C @ x + D)
        x = A @ x + B
    assert_allclose(y, ref, rtol=0, atol=1e-12 * np.max(np.abs(ref)))


@pytest.mark.parametrize("method", ["tustin", "zoh"])
def test_discrete_loop_check_study_velocity_loop_at_2khz(method):
    c = discrete_loop_check(velocity_plant(), k413(), FS, method=method)
    print(
        f"{method}: overshoot {c.overshoot_c:.5f} -> {c.overshoot_d:.5f}, rise time "
        f"{c.rise_time_c:.5f} -> {c.rise_time_d:.5f} s, |T_d - T_c| / max|T_c| = "
        f"{c.freq_max_diff:.3g} at {c.freq_omega_at_max:.4g} rad/s"
    )
    assert c.stable and c.passed
    # the controller's integrator: both loops have unit DC gain
    assert_allclose([c.final_value_c, c.final_value_d], 1.0, rtol=1e-9)
    assert abs(c.overshoot_d - c.overshoot_c) <= c.tolerances["overshoot_atol"]
    assert abs(c.rise_time_d - c.rise_time_c) <= c.tolerances["rise_time_rtol"] * c.rise_time_c
    assert c.freq_max_diff <= c.tolerances["freq_tol"]
    assert c.to_dict()["passed"] is True


def test_discrete_loop_check_fails_at_a_slow_sample_rate():
    with pytest.warns(DiscretisationWarning, match="x Nyquist"):
        c = discrete_loop_check(velocity_plant(), k413(), 300.0)
    # 300 Hz: the 800 rad/s pole at 0.85 x Nyquist; the rise time moves by > 2 %
    assert c.stable and not c.passed
    assert abs(c.rise_time_d - c.rise_time_c) > 0.02 * c.rise_time_c


def test_discretize_refuses_poles_beyond_nyquist_unless_allowed():
    with pytest.raises(InputError, match=r"fs: .*1\.27 x the Nyquist"):
        discretize(k413(), 200.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DiscretisationWarning)
        Kd = discretize(k413(), 200.0, allow_fast_poles=True)
    assert Kd.nstates == 5


# --------------------------------------------------------------------------- bad inputs
@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"fs": 0.0}, "fs"),
        ({"fs": -5.0}, "fs"),
        ({"fs": math.inf}, "fs"),
        ({"fs": math.nan}, "fs"),
        ({"fs": "2000"}, "fs"),
        ({"method": "euler"}, "method"),
        ({"prewarp": 0.0}, "prewarp"),
        ({"prewarp": math.pi * FS}, "prewarp"),
        ({"prewarp": -1.0}, "prewarp"),
        ({"method": "zoh", "prewarp": 100.0}, "prewarp"),
    ],
)
def test_discretize_bad_input_names_the_field(kwargs, field):
    args = {"fs": FS, **kwargs}
    with pytest.raises(InputError, match=f"^{field}: "):
        discretize(k413(), **args)


def test_discretize_bad_systems():
    with pytest.raises(InputError, match="^K: must be a continuous"):
        discretize(control.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], 0.01), FS)
    with pytest.raises(InputError, match="^K: must be SISO"):
        discretize(control.ss(-np.eye(2), np.eye(2), np.eye(2), np.zeros((2, 2))), FS)
    with pytest.raises(InputError, match="^K: is improper"):
        discretize(control.tf([1.0, 1.0], [1.0]), FS)
    with pytest.raises(InputError, match="^K: must be a python-control"):
        discretize([1.0, 2.0], FS)


def test_compare_and_loop_check_bad_input():
    K = k413()
    Kd = discretize(K, FS)
    with pytest.raises(InputError, match="^max_fraction: "):
        compare_discrete(K, Kd, 1.0)
    with pytest.raises(InputError, match="^K_d: must be a discrete"):
        compare_discrete(K, K)
    with pytest.raises(InputError, match="^n_points: "):
        compare_discrete(K, Kd, n_points=3)
    with pytest.raises(InputError, match="^freq_tol: "):
        discrete_loop_check(velocity_plant(), K, FS, freq_tol=-0.1)
    with pytest.raises(InputError, match="^n_samples: "):
        discrete_step(Kd, 0)


def test_discretize_refuses_a_sample_rate_that_puts_every_pole_at_one():
    from flexjoint.discrete.discretise import MAX_FS, MIN_NYQUIST_RATIO

    K = zpk(800.0, [], [-800.0])
    hi = 800.0 / (math.pi * MIN_NYQUIST_RATIO)  # 2.546e6 Hz: the fastest pole at 1e-4 x Nyquist
    discretize(K, hi * 0.999)  # accepted just below
    with pytest.raises(
        InputError, match=r"^fs: .* too fast .* allowed fs in \(254\.6, 2\.546e\+06\] Hz"
    ):
        discretize(K, hi * 1.01)
    with pytest.raises(InputError, match=r"^fs: must lie in \(0, 1e\+09\] Hz, got 1e\+300"):
        discretize(K, 1e300)
    assert MAX_FS == 1e9
    discretize(zpk(2.0, [], []), 1e8)  # a static gain has no pole to bound fs
