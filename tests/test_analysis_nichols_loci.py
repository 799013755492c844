"""Constant-|T| / constant-|S| loci: every returned point must satisfy the
defining equation when plugged back into L = r exp(j phi) (independent check:
direct evaluation of |L/(1+L)| and |1/(1+L)|, not the quadratic)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.analysis.nichols_loci import s_locus, s_locus_curve, t_locus, t_locus_curve
from flexjoint.errors import InputError

RTOL_LOCUS = 1e-9  # brief: points plugged back must satisfy |T| = M, |S| = M to 1e-9
ATOL_CLOSE = 1e-9  # closed curve: first and last point coincide (same circle point)
PHASES = np.linspace(-720.0, 360.0, 4321)
# values from SPEC (1.11): Tp0 = 1.0487, Sp0 = 1.3611; plus generic ones
M_VALUES = [0.3, 0.7, 1.0, 1.0487, 1.3611, 2.0, 5.0]


def _L(phase_deg, g_db):
    return 10.0 ** (np.asarray(g_db) / 20.0) * np.exp(1j * np.deg2rad(phase_deg))


def _T(L):
    return np.abs(L / (1.0 + L))


def _S(L):
    return np.abs(1.0 / (1.0 + L))


@pytest.mark.parametrize("M", M_VALUES)
def test_t_locus_points_satisfy_abs_t_equals_m(M):
    br = t_locus(M, PHASES)
    for g in (br.upper, br.lower):
        ok = np.isfinite(g)
        assert_allclose(_T(_L(PHASES[ok], g[ok])), M, rtol=RTOL_LOCUS)
    assert np.any(np.isfinite(br.upper))


@pytest.mark.parametrize("M", M_VALUES)
def test_s_locus_points_satisfy_abs_s_equals_m(M):
    br = s_locus(M, PHASES)
    for g in (br.upper, br.lower):
        ok = np.isfinite(g)
        assert_allclose(_S(_L(PHASES[ok], g[ok])), M, rtol=RTOL_LOCUS)
    assert np.any(np.isfinite(br.upper))


@pytest.mark.parametrize("fn", [t_locus, s_locus])
def test_locus_below_one_has_single_branch_at_every_phase(fn):
    # M < 1: the quadratic's roots have opposite signs, one positive root everywhere
    br = fn(0.5, PHASES)
    assert np.all(np.isfinite(br.upper))
    assert np.all(np.isnan(br.lower))


@pytest.mark.parametrize("fn", [t_locus, s_locus])
def test_locus_above_one_two_branches_only_near_critical_phase(fn):
    M = 2.0
    br = fn(M, PHASES)
    # analytic domain: cos(phi) <= -sqrt(1 - 1/M^2), i.e. |phi + 180 (mod 360)| <= asin(1/M)
    half = np.rad2deg(np.arcsin(1.0 / M))
    dist = np.abs((PHASES + 180.0 + 180.0) % 360.0 - 180.0)
    inside = dist < half - 1e-6
    outside = dist > half + 1e-6
    assert np.all(np.isfinite(br.upper[inside]) & np.isfinite(br.lower[inside]))
    assert np.all(br.upper[inside] >= br.lower[inside])
    assert np.all(np.isnan(br.upper[outside]) & np.isnan(br.lower[outside]))


def test_t_locus_m_equal_one_is_the_half_line():
    # |T| = 1 <=> Re L = -1/2 (Nyquist plane), defined where cos(phi) < 0
    br = t_locus(1.0, PHASES)
    ok = np.isfinite(br.upper)
    assert_allclose(_L(PHASES[ok], br.upper[ok]).real, -0.5, rtol=RTOL_LOCUS)
    assert np.all(np.cos(np.deg2rad(PHASES[ok])) < 0)
    assert np.all(np.isnan(br.lower))


def test_t_locus_near_one_is_stable_numerically():
    # M = 1 + 1e-12: the quadratic's leading coefficient is ~1e-12
    M = 1.0 + 1e-12
    br = t_locus(M, [-170.0, -180.0, -190.0])
    assert_allclose(_T(_L([-170.0, -180.0, -190.0], br.lower)), M, rtol=RTOL_LOCUS)


@pytest.mark.parametrize("curve,mag", [(t_locus_curve, _T), (s_locus_curve, _S)])
@pytest.mark.parametrize("M", [1.0487, 1.3611, 3.0])
def test_closed_curve_is_closed_and_on_locus(curve, mag, M):
    ph, g = curve(M, n=500)
    assert ph.shape == g.shape == (500,)
    assert_allclose(mag(_L(ph, g)), M, rtol=RTOL_LOCUS)
    assert_allclose([ph[0], g[0]], [ph[-1], g[-1]], atol=ATOL_CLOSE)
    assert np.all((ph > -360.0) & (ph < 0.0))
    # the curve surrounds the critical point (-180 deg, 0 dB)
    assert ph.min() < -180.0 < ph.max() and g.min() < 0.0 < g.max()


@pytest.mark.parametrize("curve,mag", [(t_locus_curve, _T), (s_locus_curve, _S)])
@pytest.mark.parametrize("M", [0.5, 1.0])
def test_open_curve_spans_phase_range(curve, mag, M):
    ph, g = curve(M, n=361)
    assert_allclose([ph[0], ph[-1]], [-360.0, 0.0], rtol=0, atol=0)
    ok = np.isfinite(g)
    assert_allclose(mag(_L(ph[ok], g[ok])), M, rtol=RTOL_LOCUS)


@pytest.mark.parametrize("fn", [t_locus, s_locus, t_locus_curve, s_locus_curve])
@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_locus_bad_m_raises(fn, bad):
    args = (bad, [0.0]) if fn in (t_locus, s_locus) else (bad,)
    with pytest.raises(InputError, match="M"):
        fn(*args)


def test_locus_bad_phase_and_points_raise():
    with pytest.raises(InputError, match="phase_deg"):
        t_locus(2.0, [np.nan])
    with pytest.raises(InputError, match="n: must be an integer >= 16"):
        s_locus_curve(2.0, n=3)
