"""Tests of flexjoint.simulate.antiwindup: the static anti-windup gains."""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.linalg as la
from numpy.testing import assert_allclose

from flexjoint.errors import InputError
from flexjoint.simulate.antiwindup import (
    AntiWindup,
    back_calculation_gain,
    conditioning_gain,
    integrator_modes,
    observer_gain,
    stable_matrix,
)

RTOL = 1e-12  # closed-form references (textbook PI formulas), round-off only

# PI 2 + 4/s in the usual form x' = e, u = 4 x + 2 e (Kp = 2, Ki = 4, Ti = 0.5 s)
PI = ([[0.0]], [[1.0]], [[4.0]], [[2.0]])


def test_back_calculation_of_a_pi_is_the_textbook_gain():
    # reference: x_I' = Ki e + (u_a - u) / Tt with x_I = 4 x: x' gets (u_a - u) / (4 Tt)
    g, Tt = back_calculation_gain(*PI)
    assert_allclose(Tt, 0.5, rtol=RTOL)  # default Tt = Ti = Kp / Ki
    assert_allclose(g, [1.0 / (4.0 * 0.5)], rtol=RTOL)
    g2, _ = back_calculation_gain(*PI, tracking_time=0.1)
    assert_allclose(g2, [1.0 / (4.0 * 0.1)], rtol=RTOL)


def test_back_calculation_in_discrete_time_scales_with_dt():
    dt = 1e-3
    A, B, C, D = [[1.0]], [[dt]], [[4.0]], [[2.0]]  # forward-Euler PI
    g, Tt = back_calculation_gain(A, B, C, D, tracking_time=0.5, dt=dt)
    assert_allclose(g, [dt / (4.0 * 0.5)], rtol=RTOL)
    assert integrator_modes(A, dt).tolist() == [0]


def test_back_calculation_needs_an_integrator():
    with pytest.raises(InputError, match="^antiwindup.scheme: back-calculation needs"):
        back_calculation_gain([[-1.0]], [[1.0]], [[1.0]])


def test_conditioning_inverts_the_controller_channel():
    # reference: Hanus, A - B C / D = -Ki / Kp = -2 for the PI
    g, d = conditioning_gain(*PI, delta=1e-3)
    assert d == 2.0
    assert_allclose(np.asarray(PI[0]) - np.outer(g, PI[2][0]), [[-2.0]], rtol=RTOL)


def test_conditioning_regularises_a_strictly_proper_controller():
    # K = 10 (s + 1) / (s (s + 20)): D = 0; the zero at -1 is minimum phase
    K = control.ss(control.tf([10.0, 10.0], [1.0, 20.0, 0.0]))
    g, d = conditioning_gain(K.A, K.B, K.C, K.D)
    assert d > 0
    Ar = np.asarray(K.A) - np.outer(g, np.asarray(K.C)[0])
    assert stable_matrix(Ar)
    # the default regularisation keeps the conditioned controller at most 2x as fast
    assert np.max(np.abs(la.eigvals(Ar))) <= 2.0 * 20.0 * (1 + 1e-12)


def test_conditioning_refuses_a_non_minimum_phase_channel():
    K = control.ss(control.tf([-1.0, 1.0], [1.0, 2.0]))  # zero at +1, D = -1
    with pytest.raises(InputError, match="^antiwindup.conditioning: the conditioned"):
        conditioning_gain(K.A, K.B, K.C, K.D, delta=1e-3)


@pytest.mark.parametrize("dt", [0.0, 5e-4])
def test_observer_gain_stabilises_a_controller_with_an_integrator(dt):
    K = control.ss(control.tf([10.0, 10.0], [1.0, 20.0, 0.0]))
    if dt:
        K = control.c2d(K, dt, "tustin")
    g, poles = observer_gain(K.A, K.B, K.C, rho=1e-2, dt=dt)
    A = np.asarray(K.A) - np.outer(g, np.asarray(K.C)[0])
    assert stable_matrix(A, dt)
    assert_allclose(np.sort_complex(poles), np.sort_complex(la.eigvals(A)), rtol=1e-9)


def test_apply_is_the_two_input_controller():
    aw = AntiWindup("back-calculation", np.array([0.5]), 0.0, "PI")
    Kaw = aw.apply(control.ss(*PI))
    # reference: x' = e + 0.5 (u_a - 4 x - 2 e) = -2 x + 0 e + 0.5 u_a
    assert_allclose(Kaw.A, [[-2.0]], rtol=RTOL)
    assert_allclose(Kaw.B, [[0.0, 0.5]], rtol=RTOL, atol=1e-15)
    assert_allclose(Kaw.D, [[2.0, 0.0]], rtol=RTOL)
    assert aw.active and not AntiWindup("none", np.zeros(1), 0.0, "").active
    with pytest.raises(InputError, match="^antiwindup.gain: has 2 entries"):
        AntiWindup("observer", np.zeros(2), 0.0, "").apply(control.ss(*PI))
    with pytest.raises(InputError, match="^antiwindup.scheme"):
        AntiWindup("auto", np.zeros(1), 0.0, "")
