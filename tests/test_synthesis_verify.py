"""Tests of the independent verification (closed loop, stability, norm)."""

from __future__ import annotations

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import InputError
from flexjoint.lti import zpk
from flexjoint.synthesis import GeneralizedPlant, closed_loop, mixsyn_plant, verify

#: Two state-space evaluations of the same closed loop agree to round-off.
RESP_RTOL = 1e-9
#: hinf_norm (Hamiltonian bisection, tol 1e-8) against an analytic peak.
NORM_RTOL_TEST = 1e-6


def _random_plant(seed: int, d22: bool) -> GeneralizedPlant:
    rng = np.random.default_rng(seed)
    n, nw, nu, nz, ny = 4, 2, 1, 2, 1
    A = rng.normal(size=(n, n)) - 3 * np.eye(n)
    B = rng.normal(size=(n, nw + nu))
    C = rng.normal(size=(nz + ny, n))
    D = rng.normal(size=(nz + ny, nw + nu)) * 0.3
    if not d22:
        D[nz:, nw:] = 0.0
    return GeneralizedPlant.from_ss(control.ss(A, B, C, D), nmeas=ny, ncon=nu)


@pytest.mark.parametrize("d22", [False, True])
def test_closed_loop_matches_python_control_lft(d22):
    P = _random_plant(1, d22)
    K = control.ss(zpk(0.7, [-3.0], [-5.0]))
    T = closed_loop(P, K)
    ref = P.P.lft(K, nu=1, ny=1)  # python-control's LFT (u = K y), independent code
    w = np.logspace(-2, 2, 30)
    assert_allclose(np.asarray(T(1j * w)), np.asarray(ref(1j * w)), rtol=RESP_RTOL)


def test_verify_known_norm_first_order():
    # x' = -x + w + u, z = x, y = x, K = -1: Tzw = 1/(s+2), ‖.‖∞ = 0.5 at ω = 0
    P = GeneralizedPlant.from_ss(
        control.ss([[-1.0]], [[1.0, 1.0]], [[1.0], [1.0]], [[0.0, 0.0], [0.0, 0.0]]), 1, 1
    )
    v = verify(P, control.ss([], [], [], [[-1.0]]), 0.5)
    assert v.stable and v.passed
    assert_allclose(v.hinf_norm, 0.5, rtol=NORM_RTOL_TEST)
    assert_allclose(v.closed_loop_poles, [-2.0])
    v2 = verify(P, control.ss([], [], [], [[-1.0]]), 0.49)
    assert v2.stable and not v2.passed and "> bound" in v2.message


def test_verify_unstable_loop_fails():
    P = GeneralizedPlant.from_ss(
        control.ss([[-1.0]], [[1.0, 1.0]], [[1.0], [1.0]], [[0.0, 0.0], [0.0, 0.0]]), 1, 1
    )
    v = verify(P, control.ss([], [], [], [[+2.0]]), 10.0)  # closed-loop pole at +1
    assert not v.stable and not v.passed and v.hinf_norm == float("inf")
    assert "NOT internally stable" in v.message


def test_verify_hidden_unstable_mode_detected():
    # controller with an unstable pole cancelled by a zero: invisible in Tzw's
    # transfer function, visible in the closed-loop A-matrix
    G = zpk(1.0, [], [-1.0])
    P = mixsyn_plant(G, zpk(0.5, [-1.0], [-1e-2]), None, 0.5)
    K = control.ss([[1.0]], [[1.0]], [[0.0]], [[1.0]])  # pole at +1, unobservable
    v = verify(P, K, 100.0)
    assert not v.stable and np.max(v.closed_loop_poles.real) > 0.5


def test_verify_non_square_closed_loop_norm():
    # 2 outputs / 1 input (python-control's Hamiltonian needs a square system;
    # verify pads it). Reference: analytic peak of [1/(s+2); 1/(s+2)] = √2/2.
    P = GeneralizedPlant.from_ss(
        control.ss([[-1.0]], [[1.0, 1.0]], [[1.0], [1.0], [1.0]], np.zeros((3, 2))), 1, 1
    )
    v = verify(P, control.ss([], [], [], [[-1.0]]), 1.0)
    assert_allclose(v.hinf_norm, np.sqrt(2) / 2, rtol=NORM_RTOL_TEST)


def test_verify_bad_inputs_raise():
    P = _random_plant(2, False)
    with pytest.raises(InputError, match="gamma_bound: must be a finite number > 0"):
        verify(P, control.ss([], [], [], [[0.0]]), -1.0)
    with pytest.raises(InputError, match=r"K: must have 1 input\(s\) and 1 output\(s\)"):
        verify(P, control.ss([], [], [], np.zeros((2, 1))), 1.0)


def test_stability_verdict_defective_pole_near_axis_uses_extended_precision():
    # a defective double pole at d = -1e-5 with a strong coupling, in rotated
    # coordinates (balancing cannot undo it), as the central solver's shifted
    # double integrator: double precision cannot sign its real part.  Reference:
    # the rounding splits the pair into a complex pair whose real part is
    # trace/2 = d exactly (the trace of Q J Q' is 2d up to round-off)
    from flexjoint.synthesis.verify import stability_verdict

    Q = np.array([[3.0, 4.0], [-4.0, 3.0]]) / 5.0
    for d, expected in ((-1e-5, True), (1e-5, False)):
        A = Q @ np.array([[d, 100.0], [0.0, d]]) @ Q.T
        ok, how = stability_verdict(A)
        assert ok is expected and "50-digit" in how


def test_stability_verdict_refuses_a_pole_whose_sign_round_off_sets():
    # the same defective pair with a coupling of 1e4: rounding the entries once
    # (relative 1.1e-16 of ‖A‖ = 1e4) splits it by sqrt(1e4 · 1.1e-12) ≈ 1e-4,
    # ten times its distance to the axis, so no precision of the eigensolver can
    # sign it: the verdict is "not robustly stable" for either sign of d (fuzz
    # problem 352 of seed 0: the central controller's loop, stable in one 50-digit
    # computation and unstable in the independent checker's)
    from flexjoint.synthesis.verify import stability_verdict

    Q = np.array([[3.0, 4.0], [-4.0, 3.0]]) / 5.0
    for d in (-1e-5, 1e-5):
        ok, how = stability_verdict(Q @ np.array([[d, 1e4], [0.0, d]]) @ Q.T)
        assert ok is False and "set by round-off: not robustly stable" in how
    # a pole far from the axis is unaffected by the same coupling
    ok, how = stability_verdict(Q @ np.array([[-1.0, 1e4], [0.0, -2.0]]) @ Q.T)
    assert ok is True and how.startswith("eigenvalues")


def test_verify_tiny_loop_below_zero_rtol_reports_its_norm_not_zero():
    # Tzw = 1/(s+1) - 1/(s+1+d) with d = 1e-13: its Markov parameters are below
    # ZERO_RTOL relative to |C||B|, yet the norm is d/(1+d) (at w = 0), not 0.
    # Reporting 0 would be a bound below the true norm (fuzz problem 815: a
    # 1e17 controller gain on a biproper plant, norm 3.7e-13).  Reference:
    # the analytic DC gain of the stored matrices.
    A = np.diag([-1.0, -1.0 - 1e-13])
    d = -A[1, 1] - 1.0
    P = GeneralizedPlant.from_ss(
        control.ss(A, [[1.0, 0.0], [-1.0, 0.0]], [[1.0, 1.0], [0.0, 0.0]], np.zeros((2, 2))), 1, 1
    )
    v = verify(P, control.ss([], [], [], [[0.0]]), 1.0)
    # the difference of two unit-size numbers carries u = 1e-16 absolute error
    assert_allclose(v.hinf_norm, d / (1.0 + d), rtol=1e-2)
    assert v.hinf_norm > 0
    assert not verify(P, control.ss([], [], [], [[0.0]]), 0.5 * d).passed


def test_verify_exactly_zero_loop_reports_zero():
    # perfect rejection: z = x, x' = -x + w + u, y = w, K = -1 gives Tzw = 0
    P = GeneralizedPlant.from_ss(
        control.ss([[-1.0]], [[1.0, 1.0]], [[1.0], [1.0]], [[0.0, 0.0], [1.0, 0.0]]), 1, 1
    )
    v = verify(P, control.ss([], [], [], [[-1.0]]), 1e-3)
    assert v.hinf_norm == 0.0 and v.passed
