"""Tests of flexjoint.discrete.sections: real second-order sections of a discrete
controller and the reference DF2T filter (checked against SciPy and the state-space
recursion)."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import scipy.signal as sg
from numpy.testing import assert_allclose

from flexjoint.discrete.discretise import discretize
from flexjoint.discrete.sections import INTEGRATOR_TOL, SOS, sos_filter, to_sos
from flexjoint.errors import InputError
from flexjoint.lti import frequency_response, zpk_ss

FS = 2000.0  # drive sample rate (Hz)
SAME_COEFF_RTOL = 1e-12  # same coefficients, same DF2T recursion (scipy.signal.sosfilt)
SS_TUSTIN_RTOL = 1e-12  # SOS vs the state-space recursion of the Tustin model, normwise
# ZOH: the invariant zeros near z = 1 (1 - z ~ 2e-4) carry ~1e-15 absolute error,
# amplified by the integrator over 2000 samples; measured 3.7e-12 (normwise)
SS_ZOH_RTOL = 2e-11
N_SAMPLES = 2000

# (4.13): 134.22 (s+0.8279)(s+0.3794)(s^2+112.6s+2.808e4) /
#         (s (s+800)(s+0.2439)(s^2+58.18s+1.455e4))
K413 = (
    134.22,
    [-0.8279, -0.3794, *np.roots([1.0, 112.6, 2.808e4])],
    [0.0, -800.0, -0.2439, *np.roots([1.0, 58.18, 1.455e4])],
)
# (4.23): 1.4659e5 (s+786.8)(s+12.58)(s+0.8697)(s+0.3299) /
#         ((s+510.1)(s+900)(s+136.9)(s+0.8279)(s+0.2439))
K423 = (1.4659e5, [-786.8, -12.58, -0.8697, -0.3299], [-510.1, -900.0, -136.9, -0.8279, -0.2439])


def k413d(method: str = "tustin") -> control.StateSpace:
    return discretize(zpk_ss(*K413), FS, method=method)


def inputs() -> np.ndarray:
    """Deterministic test input: seeded Gaussian noise plus a 1-500 Hz chirp."""
    t = np.arange(N_SAMPLES) / FS
    noise = np.random.default_rng(20261214).standard_normal(N_SAMPLES)
    return noise + sg.chirp(t, f0=1.0, t1=t[-1], f1=500.0)


def ss_recursion(Kd: control.StateSpace, u: np.ndarray) -> np.ndarray:
    A, B, C, D = Kd.A, Kd.B[:, 0], Kd.C[0], Kd.D[0, 0]
    x, y = np.zeros(A.shape[0]), np.empty(u.size)
    for n, un in enumerate(u):
        y[n] = C @ x + D * un
        x = A @ x + B * un
    return y


# --------------------------------------------------------------------------- sections
@pytest.mark.parametrize("method", ["tustin", "zoh"])
def test_to_sos_real_sections_reproduce_the_model(method):
    Kd = k413d(method)
    sos = to_sos(Kd)
    assert sos.sections.dtype == np.float64 and sos.sections.shape == (3, 6)
    assert np.all(np.isfinite(sos.sections)) and np.all(sos.sections[:, 3] == 1.0)
    # the integrator keeps a1 = -1, a2 = 0 exactly (its own first-order section)
    assert [1.0, -1.0, 0.0] in sos.sections[:, 3:].tolist()
    # independent evaluation: scipy.signal.sosfreqz of the coefficients
    w = np.linspace(5.0, 0.95 * math.pi * FS, 300)
    _, h = sg.sosfreqz(np.array(sos.sections), worN=w / FS, fs=2 * math.pi)
    ref = frequency_response(Kd, w)
    assert_allclose(h, ref, rtol=1e-9)


def test_to_sos_pairs_complex_conjugates_and_orders_by_pole_radius():
    sos = to_sos(k413d())
    radii = [max(abs(np.roots(row[3:]))) for row in sos.sections]
    assert radii == sorted(radii)  # poles closest to the unit circle last
    # the complex pole pair of (4.13) sits in one section with real coefficients
    cplx = [np.roots(row[3:]) for row in sos.sections if np.any(np.iscomplex(np.roots(row[3:])))]
    assert len(cplx) == 1
    assert_allclose(cplx[0][0], np.conj(cplx[0][1]), rtol=1e-15)


def test_to_sos_integrator_snapped_only_within_tolerance():
    dt = 1.0 / FS
    near = control.ss([[1.0 - INTEGRATOR_TOL / 10]], [[1.0]], [[1.0]], [[0.0]], dt)
    far = control.ss([[1.0 - 1e-6]], [[1.0]], [[1.0]], [[0.0]], dt)
    assert to_sos(near).sections[0, 4] == -1.0
    assert_allclose(to_sos(far).sections[0, 4], -(1.0 - 1e-6), rtol=1e-15)


def test_sos_filter_matches_scipy_sosfilt():
    sos, u = to_sos(k413d()), inputs()
    y = sos_filter(sos, u)
    ref = sg.sosfilt(np.array(sos.sections), u)  # independent DF2T implementation
    print(f"sos_filter vs sosfilt: max rel diff {np.max(np.abs(y - ref)) / np.max(np.abs(y)):.3g}")
    assert_allclose(y, ref, rtol=SAME_COEFF_RTOL, atol=0)


@pytest.mark.parametrize(("method", "rtol"), [("tustin", SS_TUSTIN_RTOL), ("zoh", SS_ZOH_RTOL)])
def test_sos_filter_matches_state_space_recursion(method, rtol):
    Kd, u = k413d(method), inputs()
    y = sos_filter(to_sos(Kd), u)
    ref = ss_recursion(Kd, u)  # the discrete state-space model, sample by sample
    err = float(np.max(np.abs(y - ref)) / np.max(np.abs(ref)))
    print(f"{method}: sos_filter vs state-space recursion, max |diff| / max |y| = {err:.3g}")
    assert_allclose(y, ref, rtol=0, atol=rtol * np.max(np.abs(ref)))


def test_sections_bad_inputs_name_the_field():
    sos = to_sos(k413d())
    with pytest.raises(InputError, match="^sections: a0"):
        SOS(np.array([[1.0, 0.0, 0.0, 2.0, 0.0, 0.0]]), 0.001)
    with pytest.raises(InputError, match="^sections: must contain finite"):
        SOS(np.array([[np.nan, 0.0, 0.0, 1.0, 0.0, 0.0]]), 0.001)
    with pytest.raises(InputError, match="^dt: "):
        SOS(np.array([[1.0, 0.0, 0.0, 1.0, 0.0, 0.0]]), 0.0)
    with pytest.raises(InputError, match="^Kd: must be a discrete"):
        to_sos(zpk_ss(*K413))
    with pytest.raises(InputError, match="^u: must contain finite"):
        sos_filter(sos, [1.0, math.inf])
