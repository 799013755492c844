"""python-control's own robust-synthesis cases, run against flexjoint.

The plants are those of python-control's ``control/tests/robust_test.py``
(``TestMixsyn.testSiso`` and ``TestHinf.testHinfsyn``); they pin the calling
conventions ``mixsyn(g, w1, w2, w3)`` (``w1`` on S, ``w2`` on KS, ``w3`` on T)
and ``hinfsyn(P, nmeas, ncon)``.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import InputError
from flexjoint.synthesis import GeneralizedPlant, closed_loop, hinfsyn, mixsyn, mixsyn_plant

#: Skogestad & Postlethwaite, Multivariable Feedback Control, Example 2.11:
#: γ_opt ≈ 1.37 (the book; python-control asserts it to atol 1e-2).
SP_GAMMA = 1.37
SP_GAMMA_RTOL = 0.01
#: Frequency responses of two realisations of the same system (state-space
#: evaluation round-off; a wrong weight slot differs by O(1)).
RESP_RTOL = 1e-6
#: The LMI controller of the one-state plant is built at relax·γ_opt with
#: γ_opt ≈ 2e-7 (the exact optimum is 0), so it differs from -1/(s+3) by a
#: feed-through of that order.
ONE_STATE_ATOL = 1e-5
W = np.logspace(-3, 3, 61)

SOLVERS = [
    "central",
    "lmi",
    "lmi-central",
    pytest.param("riccati", marks=pytest.mark.slycot),
]


def sp_example():
    """Plant and weights of S&P Example 2.11 exactly as in python-control's test."""
    s = control.tf([1, 0], 1)
    g = 200 / (10 * s + 1) / (0.05 * s + 1) ** 2
    M, wb, A = 1.5, 10, 1e-4
    w1 = (s / M + wb) / (s + wb * A)
    w2 = control.tf(1, 1)
    return g, w1, w2


def one_state_plant() -> control.StateSpace:
    """python-control's ``hinfsyn`` test plant (from Octave, SB10AD):
    ``x' = -x + w + u``, ``z = x + u``, ``y = x + w``."""
    return control.ss(-1, [[1, 1]], [[1], [1]], [[0, 1], [1, 0]])


def _resp(sys, w=W):
    return np.asarray(control.ss(sys)(1j * w)).reshape(sys.noutputs, sys.ninputs, -1)


@pytest.mark.parametrize("solver", SOLVERS)
def test_mixsyn_sp_example_s_ks_gamma(solver):
    g, w1, w2 = sp_example()
    r = mixsyn(g, w1, w2, solver=solver)
    assert_allclose(r.gamma_opt, SP_GAMMA, rtol=SP_GAMMA_RTOL)  # S&P Example 2.11
    assert r.verification.passed
    assert r.plant.z_names == ("w1 S", "w2 KS")


def test_mixsyn_weights_are_positional_as_in_python_control():
    # [w1 S; w2 KS; w3 T]: every channel against S, KS, T formed independently
    g, w1, w2 = sp_example()
    w3 = control.tf([0.5, 1.0], [0.01, 1.0])
    P = mixsyn_plant(g, w1, w2, w3)
    assert P.z_names == ("w1 S", "w2 KS", "w3 T")
    K = control.ss(control.tf([0.5, 1.0], [1.0, 0.1]))
    L = control.series(K, control.ss(g))
    one = control.ss([], [], [], [[1.0]])
    S = control.feedback(one, L)
    T = control.feedback(L, one)
    KS = control.series(S, K)
    refs = [control.series(S, control.ss(w1)), control.series(KS, control.ss(w2))]
    refs.append(control.series(T, control.ss(w3)))
    got = _resp(closed_loop(P, K))
    for k, ref in enumerate(refs):
        assert_allclose(got[k, 0], _resp(ref)[0, 0], rtol=RESP_RTOL)


@pytest.mark.parametrize("solver", ["central", "lmi", "lmi-central"])
def test_mixsyn_public_name_s_t_form(solver):
    # the S/T form through the public name: w3 weights T (here |T| ≤ 2γ)
    g, w1, _ = sp_example()
    r = mixsyn(g, w1, None, 0.5, solver=solver)
    assert r.plant.z_names == ("w1 S", "w3 T")
    assert r.verification.passed
    one = control.ss([], [], [], [[1.0]])
    L = control.series(r.controller, control.ss(g))
    got = _resp(r.closed_loop)
    assert_allclose(got[1, 0], 0.5 * _resp(control.feedback(L, one))[0, 0], rtol=RESP_RTOL)
    assert_allclose(
        got[0, 0], _resp(control.series(control.feedback(one, L), w1))[0, 0], rtol=RESP_RTOL
    )


@pytest.mark.parametrize("solver", ["lmi", "central", "lmi-central"])
def test_hinfsyn_one_state_plant_python_control_call(solver):
    # python-control: k, cl, gam, rcond = hinfsyn(p, 1, 1) gives K = ss(-3, 1, -1, 0)
    r = hinfsyn(one_state_plant(), 1, 1, solver=solver)
    ref = control.ss(-3.0, 1.0, -1.0, 0.0)  # -1/(s + 3), python-control's test
    assert_allclose(_resp(r.controller)[0, 0], _resp(ref)[0, 0], atol=ONE_STATE_ATOL)
    assert r.verification.stable and r.verification.passed
    assert r.gamma < ONE_STATE_ATOL  # that controller rejects w exactly: Tzw = 0
    assert r.plant.nmeas == 1 and r.plant.ncon == 1


def test_hinfsyn_call_conventions():
    p = one_state_plant()
    P = GeneralizedPlant.from_ss(p, nmeas=1, ncon=1)
    assert hinfsyn(P).verification.passed  # flexjoint's GeneralizedPlant still works
    assert hinfsyn(P, 1, 1).verification.passed  # matching nmeas, ncon are accepted
    with pytest.raises(InputError, match="nmeas: must be a positive integer.*keyword-only"):
        hinfsyn(P, "lmi")
    with pytest.raises(InputError, match=r"ncon: must match the GeneralizedPlant \(1\)"):
        hinfsyn(P, 1, 2)
    with pytest.raises(InputError, match="P: must be a GeneralizedPlant, or a control.StateSpace"):
        hinfsyn(p)


@pytest.mark.slycot
def test_against_python_control_mixsyn_and_hinfsyn():
    g, w1, w2 = sp_example()
    _, _, info = control.mixsyn(g, w1, w2)
    gam_pc = float(info[0])
    for solver in ("lmi", "central", "riccati"):
        r = mixsyn(g, w1, w2, solver=solver)
        assert_allclose(r.gamma_opt, gam_pc, rtol=SP_GAMMA_RTOL)  # python-control + SB10AD
    k, _, _, _ = control.hinfsyn(one_state_plant(), 1, 1)
    r = hinfsyn(one_state_plant(), 1, 1, solver="riccati")
    assert_allclose(_resp(r.controller)[0, 0], _resp(k)[0, 0], atol=ONE_STATE_ATOL)
