"""Tests of the mixed-sensitivity generalised plant and the PD-weight helper."""

from __future__ import annotations

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import InputError
from flexjoint.lti import zpk
from flexjoint.synthesis import check_stabilizable, closed_loop, mixsyn_plant, pd_weight

#: Frequency responses of two state-space realisations of the same loop. The
#: 9-state loop has eigenvalues from 3e-4 to 1e3 rad/s (cond(A) ~ 1e9), so the
#: evaluation itself loses ~6 digits at low frequency; a wrong interconnection
#: would differ by O(1).
RESP_RTOL = 1e-4


def test_mixsyn_plant_ch4_dimensions_singular(ch4_problem):
    G, W1, W2 = ch4_problem
    P = mixsyn_plant(G, W1, None, W2)
    b = P.partition()
    # 3 plant states + 2 W1 states, W2 constant (SPEC §5 notes: 5 states, D12 = 0)
    assert P.nstates == 5
    assert P.z_names == ("w1 S", "w3 T")  # python-control slots: w3 weights T
    assert not np.any(b["D12"])
    assert_allclose(b["D11"], [[0.73472], [0.0]], rtol=1e-12)  # W1mod(∞) = 0.73472
    assert_allclose(b["D21"], [[1.0]])


def test_mixsyn_plant_closed_loop_is_weighted_s_ks_t(ch4_problem):
    G, W1, W2 = ch4_problem
    W3 = zpk(0.1, [-10.0], [-1000.0])
    P = mixsyn_plant(G, W1, W3, W2)
    K = control.ss(zpk(5.0, [-1.0], [-100.0]))
    T = closed_loop(P, K)
    # independent reference: S, T, KS formed with control.feedback in state space
    L = control.series(K, control.ss(G))
    S = control.feedback(control.ss([], [], [], [[1.0]]), L)
    Tc = control.feedback(L, control.ss([], [], [], [[1.0]]))
    KS = control.series(S, K)
    # outputs in python-control's augw order: [w1 S; w2 KS; w3 T]
    ref = [
        control.series(S, control.ss(W1)),
        control.series(KS, control.ss(W3)),
        control.series(Tc, control.ss(control.tf(W2, 1))),
    ]
    w = np.logspace(-4, 4, 50)
    got = np.asarray(T(1j * w)).reshape(3, 1, -1)
    for k in range(3):
        assert_allclose(got[k, 0], np.asarray(ref[k](1j * w)).ravel(), rtol=RESP_RTOL)


def test_mixsyn_plant_improper_weight_raises(ch4_problem):
    G, W1, _ = ch4_problem
    W2 = control.tf([1.0, 64.0, 1024.0], [1.0487])  # (s+32)²/1.0487, (2.33)
    with pytest.raises(
        InputError, match=r"w3: improper weight \(numerator degree 2 > denominator degree 0\)"
    ):
        mixsyn_plant(G, W1, None, W2)


def test_mixsyn_plant_weight_pole_at_zero_raises(ch4_problem):
    G, _, W2 = ch4_problem
    W1 = 0.73472 * control.tf([1.0, 2.857, 4.083], [1.0, 0.0003, 0.0])  # pole at s = 0
    with pytest.raises(InputError, match=r"w1: weight pole at .* open left half-plane"):
        mixsyn_plant(G, W1, None, W2)


def test_mixsyn_plant_bad_inputs_raise(ch4_problem):
    G, W1, _ = ch4_problem
    with pytest.raises(InputError, match="w3: a constant weight"):
        mixsyn_plant(G, W1, None, 0.0)
    with pytest.raises(InputError, match="G: must be SISO"):
        mixsyn_plant(control.ss(np.eye(2) * -1, np.eye(2), np.eye(2), np.zeros((2, 2))), W1)
    with pytest.raises(InputError, match="w1: must be a TransferFunction"):
        mixsyn_plant(G, "W1")


def test_pd_weight_values_and_properness(ch4_problem):
    w2 = 1 / 1.0487
    W = pd_weight(w2, [32.0, 32.0], 1e4)
    # DC gain equals w2mod; at the PD corner each factor has |1 + j| = √2 (the fast
    # poles at 1e4 rad/s change that by < 1e-5)
    assert_allclose(abs(complex(W(0.0))), w2, rtol=1e-12)
    assert_allclose(abs(complex(W(32j))), 2.0 * w2, rtol=1e-4)
    # proper (equal degrees) and accepted by mixsyn_plant on a relative-degree-1 plant
    assert len(W.num[0][0]) == len(W.den[0][0])
    G, W1, _ = ch4_problem
    assert mixsyn_plant(G, W1, None, W).nstates == 7


def test_pd_weight_fast_pole_too_slow_raises():
    with pytest.raises(InputError, match=r"fast_pole: must be > 10 x every PD zero"):
        pd_weight(1.0, [32.0], 300.0)
    with pytest.raises(InputError, match=r"pd_zeros\[0\]"):
        pd_weight(1.0, [-1.0], 300.0)


def test_mixsyn_plant_ch2_integrator_is_stabilisable():
    # plant (2.28) with its pole at 0; W1mod = W1(2.33)·s/(s+λ), λ = 0.01·1.79
    G = zpk(200.0, np.roots([1.0, 40.5, 5e4]), [0.0, -1.0, -260.9, -268.3])
    W1 = 0.73472 * control.tf([1.0, 0.165, 0.01361], np.polymul([1.0, 0.0179], [1.0, 1e-6]))
    P = mixsyn_plant(G, W1, None, 1 / 1.0487)
    ev = np.linalg.eigvals(P.P.A)
    assert np.min(np.abs(ev)) < 1e-9  # the marginal mode of the plant is in P
    check_stabilizable(P)  # PBH: controllable from u, observable from y
