"""Slycot-free LTI helpers: realisations, minimality, stability, H-inf norm."""

from __future__ import annotations

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import InputError
from flexjoint.lti import (
    dcgain,
    frequency_response,
    hinf_norm,
    is_stable,
    minreal_ss,
    to_zpk,
    zpk,
    zpk_ss,
)

# Roots spanning nine decades, as in the study's controllers ((4.20): 4e-5 ... 1.2e4).
STIFF_Z = [-0.3299, -0.8697, -12.58, -786.8, -5e-4]
STIFF_P = [-4.28e-5, -0.2439, -0.8279, -136.9, -510.1, -1.19e4]


def _direct(gain, zeros, poles, w):
    s = 1j * w
    return gain * np.prod([s - z for z in zeros], axis=0) / np.prod([s - p for p in poles], axis=0)


def test_zpk_ss_matches_factored_response_on_stiff_controller():
    w = np.logspace(-6, 6, 400)
    G = zpk_ss(1.079e6, STIFF_Z, STIFF_P)
    # reference: the product of factors evaluated directly (no realisation at all)
    assert_allclose(frequency_response(G, w), _direct(1.079e6, STIFF_Z, STIFF_P, w), rtol=1e-9)


def test_to_zpk_recovers_gain_and_roots_of_stiff_state_space():
    k, z, p = to_zpk(zpk_ss(1.079e6, STIFF_Z, STIFF_P))
    assert_allclose(k, 1.079e6, rtol=1e-8)  # gain from the response, not Markov parameters
    assert_allclose(np.sort(z.real), np.sort(STIFF_Z), rtol=1e-7)
    assert_allclose(np.sort(p.real), np.sort(STIFF_P), rtol=1e-7)


def test_zpk_ss_rejects_improper():
    with pytest.raises(InputError, match="zeros: improper model"):
        zpk_ss(1.0, [-1.0, -2.0], [-3.0])


def test_minreal_removes_cancelled_mode_siso_and_mimo():
    G = control.series(control.ss(zpk(1.0, [-1.0], [-5.0])), control.ss(zpk(2.0, [], [-1.0])))
    assert G.nstates == 2
    assert minreal_ss(G).nstates == 1
    # MIMO: an uncontrollable state appended to a 1-state system
    A = np.diag([-1.0, -2.0])
    B = np.array([[1.0, 0.0], [0.0, 0.0]])
    C = np.array([[1.0, 1.0], [0.0, 1.0]])
    M = minreal_ss(control.ss(A, B, C, np.zeros((2, 2))))
    assert M.nstates == 1


def test_is_stable_sees_hidden_unstable_mode():
    # (s-1)/(s-1) * 1/(s+1): input-output stable, internally unstable
    G = control.series(control.ss(zpk(1.0, [1.0], [-2.0])), control.ss(zpk(1.0, [], [1.0])))
    assert not is_stable(G)
    assert is_stable(minreal_ss(G))


def test_hinf_norm_second_order_peak_is_analytic():
    zeta, wn = 0.1, 3.0
    G = control.ss(control.tf([wn**2], [1.0, 2 * zeta * wn, wn**2]))
    n, w = hinf_norm(G)
    # analytic resonance peak 1/(2 zeta sqrt(1-zeta^2)) at wn sqrt(1-2 zeta^2)
    assert_allclose(n, 1 / (2 * zeta * np.sqrt(1 - zeta**2)), rtol=1e-8)
    assert_allclose(w, wn * np.sqrt(1 - 2 * zeta**2), rtol=1e-4)


def test_hinf_norm_non_square_and_unstable():
    # outputs 1/(s+1) and 2/(s+2) of one input, built in state space (a MIMO
    # transfer-function conversion would need Slycot)
    G = control.ss(np.diag([-1.0, -2.0]), [[1.0], [1.0]], np.diag([1.0, 2.0]), [[0.0], [0.0]])
    assert_allclose(hinf_norm(G)[0], np.sqrt(2.0), rtol=1e-9)  # both channels peak at DC: 1, 1
    assert hinf_norm(control.ss(zpk(1.0, [], [1.0])))[0] == np.inf


def test_dcgain_of_stiff_model():
    # reference: k prod(-z) / prod(-p), the factored form at s = 0
    assert_allclose(
        dcgain(zpk_ss(1.079e6, STIFF_Z, STIFF_P)),
        1.079e6 * np.prod(np.negative(STIFF_Z)) / np.prod(np.negative(STIFF_P)),
        rtol=1e-8,
    )
