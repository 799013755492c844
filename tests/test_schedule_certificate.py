"""Lyapunov certificates of affine LPV loops: properties, not coefficients."""

from __future__ import annotations

import dataclasses
import time

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from flexjoint.errors import InputError
from flexjoint.lti import hinf_norm, is_stable
from flexjoint.models import load_parameter_set
from flexjoint.schedule import (
    AffineLPV,
    from_frozen,
    l2_gain,
    l2_gain_curve,
    max_certified_rate,
    quadratic_stability,
    rate_certificate,
    recheck,
)
from flexjoint.schedule.lmi import STRICT_MARGIN

#: gamma at rate 0 against the frozen H-infinity maximum: the LMIs are strict by
#: STRICT_MARGIN (1e-6 in normalised units), so the optimum sits a few 1e-6 above
#: the exact value; 1e-4 relative leaves room for Clarabel's accuracy.
GAIN_RTOL = 1e-4


def _oscillator(c: float, p_lo: float, p_hi: float, *, channel: bool = False) -> AffineLPV:
    """x'' + c x' + p x = w, z = x: stable for every frozen p > 0."""
    A0, A1 = [[0.0, 1.0], [0.0, -c]], [[0.0, 0.0], [-1.0, 0.0]]
    if not channel:
        return AffineLPV.autonomous(A0, A1, p_lo, p_hi)
    return AffineLPV(
        A0, A1, [[0.0], [1.0]], [[0.0], [0.0]], [[1.0, 0.0]], [[0.0, 0.0]],
        [[0.0]], [[0.0]], p_lo, p_hi,
    )  # fmt: skip


# (a) quadratically stable: certified for any rate -----------------------------


def test_quadratically_stable_system_is_certified_for_any_rate():
    # x'' + 2x' + p x, p in [1, 4] (zeta from 1 to 0.5). NB: with damping 1
    # instead of 2 this family is (just) NOT quadratically stable.
    lpv = _oscillator(2.0, 1.0, 4.0)
    cert = quadratic_stability(lpv)
    assert cert.certified and cert.kind == "common"
    assert cert.recheck.passed and cert.recheck.npoints >= 50
    assert cert.recheck.lmi_max < 0 and cert.recheck.p_min > 0
    assert cert.decay > 0 and cert.cond_P < 1e3
    assert not np.any(cert.P1)
    res = max_certified_rate(lpv)
    assert res.any_rate and res.rate == np.inf
    assert "any rate" in res.summary() and "certified" in cert.summary()


# (b) frozen stable, destabilised by fast variation -----------------------------

ZETA = 0.1  # x'' + 2 zeta x' + p x, p in [1, 9]


def test_stiffness_switching_oscillator_needs_a_rate_bound():
    lpv = _oscillator(2 * ZETA, 1.0, 9.0)
    for p in lpv.grid(20):  # stable at every frozen p
        assert np.all(np.linalg.eigvals(lpv.at(p)[0]).real < 0)
    assert not quadratic_stability(lpv).certified
    # fast variation does destabilise: stiff spring while moving towards the origin
    step = {p: expm(lpv.at(p)[0] * 0.01) for p in (1.0, 9.0)}
    x = np.array([1.0, 0.0])
    for _ in range(2000):
        x = step[9.0 if x[0] * x[1] < 0 else 1.0] @ x
    assert np.linalg.norm(x) > 1e3


@pytest.fixture(scope="module")
def oscillator_rate():
    lpv = _oscillator(2 * ZETA, 1.0, 9.0)
    return lpv, max_certified_rate(lpv, rtol=0.1)


def test_max_certified_rate_is_finite_and_consistent(oscillator_rate):
    lpv, res = oscillator_rate
    assert not res.any_rate and 0 < res.rate < np.inf
    lo, hi = res.bracket
    assert lo == res.rate and hi <= lo * 1.1 + 1e-15
    cert = res.certificate
    assert cert.certified and cert.rate == res.rate and cert.recheck.passed
    # margins on the dense grid, both signs of the rate, and of P(p)
    chk = cert.recheck
    assert chk.lmi_grid.shape == (chk.npoints, 2) and chk.npoints >= 50
    assert np.all(chk.lmi_grid < 0) and np.all(chk.P_grid > 0)
    assert chk.p_grid[0] == lpv.p_lo and chk.p_grid[-1] == lpv.p_hi
    # monotone in the rate: certified below, not at twice the bracket's top
    assert rate_certificate(lpv, 0.5 * res.rate).certified
    assert not rate_certificate(lpv, 2.0 * hi).certified
    # the inertia reading of p = 1/J: |dJ/dt| <= rate * J_min^2 = rate / p_hi^2
    assert_allclose(res.inertia_rate, res.rate / 9.0**2, rtol=1e-15)


def test_slow_variation_decays_along_the_certificate(oscillator_rate):
    lpv, res = oscillator_rate
    cert = res.certificate
    omega = 0.8 * cert.rate / 4.0  # |p'| = 4 omega = 0.8 * certified rate

    def p_of(t):
        return 5.0 + 4.0 * np.sin(omega * t)

    sol = solve_ivp(
        lambda t, x: lpv.at(p_of(t))[0] @ x, (0.0, 200.0), [1.0, 0.0], rtol=1e-9, atol=1e-12,
        dense_output=True,
    )  # fmt: skip
    t = np.linspace(0.0, 200.0, 4001)
    X = sol.sol(t)
    V = np.array([x @ (cert.P0 + p_of(s) * cert.P1) @ x for s, x in zip(t, X.T, strict=True)])
    assert np.all(np.diff(V) < 0)  # the certified Lyapunov function decreases
    assert np.linalg.norm(X[:, -1]) < 1e-3


# (c) an unstable vertex: infeasible, reported not raised ----------------------


def test_unstable_vertex_is_infeasible():
    lpv = _oscillator(1.0, -1.0, 4.0, channel=True)  # p = -1: a saddle
    q = quadratic_stability(lpv)
    assert not q.certified and q.P0 is None and "NOT certified" in q.summary()
    assert not rate_certificate(lpv, 1e-3).certified
    res = max_certified_rate(lpv)
    assert res.rate == 0 and not res.any_rate and res.inertia_rate is None
    g = l2_gain(lpv, 0.0)
    assert not g.certified and g.gamma == np.inf


def test_recheck_refuses_a_wrong_certificate():
    lpv = _oscillator(2.0, 1.0, 4.0)
    good = quadratic_stability(lpv)
    assert recheck(lpv, good.P0, good.P1, 0.0).passed
    # identity is no Lyapunov matrix of x'' + 2x' + p x (A + A^T is indefinite)
    assert not recheck(lpv, np.eye(2), np.zeros((2, 2)), 0.0).passed
    # a P(p) with P1 of the wrong curvature fails even if the vertices pass
    bad = recheck(lpv, good.P0, good.P0, 100.0)
    assert not bad.passed and "FAILED" in bad.summary()


# (d) L2 gain: frozen norms are the lower bound, reached at a vertex -------------


def test_l2_gain_at_rate_zero_matches_the_frozen_worst_case():
    # 1/(s^2 + 2s + p): norm 1/p, worst at the vertex p = 1
    lpv = _oscillator(2.0, 1.0, 4.0, channel=True)
    g = l2_gain(lpv, 0.0)
    assert g.certified and g.recheck.passed
    frozen = max(hinf_norm(lpv.at(p, as_ss=True)).value for p in lpv.grid(25))
    assert_allclose(frozen, 1.0, rtol=1e-6)  # analytic: |1/(jw + 1)^2| peaks at w = 0
    assert g.gamma >= frozen * (1 - STRICT_MARGIN)  # an upper bound
    assert_allclose(g.gamma, frozen, rtol=GAIN_RTOL)


def test_l2_gain_curve_is_non_decreasing_and_above_the_frozen_norms():
    lpv = _oscillator(2.0, 1.0, 4.0, channel=True)
    c = l2_gain_curve(lpv, [10.0, 0.0, 1.0, np.inf], npoints=9)
    assert list(c.rates) == [0.0, 1.0, 10.0, np.inf]
    assert c.monotone and all(x.certified for x in c.certificates)
    assert np.all(c.gammas >= c.frozen_max * (1 - GAIN_RTOL))
    # a common P covers every rate, so the finite-rate bounds cannot exceed it
    assert np.all(c.gammas[:-1] <= c.gammas[-1] * (1 + GAIN_RTOL))
    assert "non-decreasing" in c.summary()


def test_l2_gain_curve_borrows_a_larger_rates_certificate(monkeypatch):
    # a P(p) certified for |p'| <= 10 holds for |p'| <= 1: a failed solve at 1
    # takes the bound of 10 (flagged), and monotonicity compares solved values
    import flexjoint.schedule.certificate as cm

    real = cm.l2_gain

    def flaky(lpv, rate):
        g = real(lpv, rate)
        return dataclasses.replace(g, certified=False) if rate == 1.0 else g

    monkeypatch.setattr(cm, "l2_gain", flaky)
    c = cm.l2_gain_curve(_oscillator(2.0, 1.0, 4.0, channel=True), [0.0, 1.0, 10.0], npoints=5)
    assert list(c.borrowed) == [False, True, False]
    assert c.gammas[1] == c.gammas[2] and c.monotone


# (e) bad input ----------------------------------------------------------------


def test_bad_input_names_the_field():
    lpv = _oscillator(2.0, 1.0, 4.0)
    cases = [
        (lambda: rate_certificate(lpv, -1.0), "rate"),
        (lambda: max_certified_rate(lpv, rtol=0.0), "rtol"),
        (lambda: max_certified_rate(lpv, rate_max=-1.0), "rate_max"),
        (lambda: max_certified_rate(lpv, rate_max=1.0, rate_min=2.0), "rate_min"),
        (lambda: l2_gain(lpv, 0.0), "lpv"),  # no channel w -> z
        (lambda: l2_gain(_oscillator(2.0, 1.0, 4.0, channel=True), float("nan")), "rate"),
    ]
    for call, field in cases:
        with pytest.raises(InputError) as exc:
            call()
        assert exc.value.field == field


# 4. the motor-link loop: five states over ten decades ---------------------------


def _comau_loop(p: float, kpp: float = 10.0, kp: float = 30.0, ki: float = 300.0):
    """(4.1)-(4.2) with a velocity PI on the motor speed and a position P loop.

    States ``[qm, delta = qm/Kr - q, qm', q', integral of the speed error]``;
    ``w`` is the motor position reference, ``z`` the position error; ``p = 1/Jl``.
    """
    m = load_parameter_set("comau_axis1")
    Jm, fm, f, K, Kr, d = m.Jm, m.fm, m.f, m.K, m.Kr, m.d
    A = np.array(
        [
            [0.0, 0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0 / Kr, -1.0, 0.0],
            [-kp * kpp / Jm, -K / (Kr * Jm), -(fm + d / Kr**2 + kp) / Jm, d / (Kr * Jm), ki / Jm],
            [0.0, K * p, d / Kr * p, -(f + d) * p, 0.0],
            [-kpp, 0.0, -1.0, 0.0, 0.0],
        ]
    )
    B = np.array([[0.0], [0.0], [kp * kpp / Jm], [0.0], [kpp]])
    return control.ss(A, B, [[-1.0, 0.0, 0.0, 0.0, 0.0]], [[1.0]])


def _comau_lpv() -> AffineLPV:
    m = load_parameter_set("comau_axis1")
    return from_frozen(
        _comau_loop, 1.0 / m.Jl_max, 1.0 / m.Jl_min,
        state_names=("qm", "delta", "qm_dot", "q_dot", "xi"),
    )  # fmt: skip


def test_comau_loop_is_frozen_stable_but_not_quadratically_stable():
    lpv = _comau_lpv()
    a = np.abs(lpv.at(lpv.p_hi)[0])
    assert a.max() / a[a > 0].min() > 1e8  # entries from 1/Kr ~ 5e-3 to K/(Kr Jm) ~ 2.6e6
    assert all(is_stable(lpv.at(p, as_ss=True)) for p in lpv.grid(25))
    t0 = time.perf_counter()
    q = quadratic_stability(lpv)
    # a 13.5-fold inertia range is too wide for one quadratic V with this PI loop
    assert not q.certified
    cert = rate_certificate(lpv, 1e-3)
    print(f"common P + one rate certificate: {time.perf_counter() - t0:.2f} s")
    assert cert.certified and cert.recheck.passed and cert.recheck.npoints >= 50


@pytest.mark.slow
def test_comau_certificate_pipeline():
    lpv = _comau_lpv()
    t0 = time.perf_counter()
    res = max_certified_rate(lpv, rtol=0.05)
    t1 = time.perf_counter()
    assert 0 < res.rate < np.inf and res.certificate.recheck.passed
    m = load_parameter_set("comau_axis1")
    assert_allclose(res.inertia_rate, res.rate * m.Jl_min**2, rtol=1e-12)
    curve = l2_gain_curve(lpv, [0.0, 0.1 * res.rate, res.rate], npoints=15)
    t2 = time.perf_counter()
    assert curve.monotone and all(c.certified for c in curve.certificates)
    assert np.all(curve.gammas >= curve.frozen_max * (1 - GAIN_RTOL))
    print(res.summary(), curve.summary(), f"rate {t1 - t0:.2f} s, gain curve {t2 - t1:.2f} s")


def _comau_loop_14(p: float) -> control.StateSpace:
    """The loop of :func:`_comau_loop` with a 4th-order speed-sensor filter
    (12000 rad/s), a 2nd-order torque filter (6000 rad/s) and a 3rd-order
    reference prefilter (20 rad/s): 14 states, realised by ``control.interconnect``
    (companion forms: entries over twenty decades before balancing)."""
    m = load_parameter_set("comau_axis1")
    Jm, fm, f, K, Kr, d = m.Jm, m.fm, m.f, m.K, m.Kr, m.d
    A = [
        [0, 0, 1, 0],
        [0, 0, 1 / Kr, -1],
        [0, -K / (Kr * Jm), -(fm + d / Kr**2) / Jm, d / (Kr * Jm)],
        [0, K * p, d / Kr * p, -(f + d) * p],
    ]
    G = control.ss(A, [[0], [0], [1 / Jm], [0]], [[1, 0, 0, 0], [0, 0, 1, 0]], np.zeros((2, 1)))
    G = control.ss(G, inputs=["u"], outputs=["qm", "w"])
    wf, wn, tr = 12000.0, 6000.0, 0.05
    bw4 = [1, 2.6131 * wf, 3.4142 * wf**2, 2.6131 * wf**3, wf**4]
    blocks = [
        G,
        control.ss(control.tf([wf**4], bw4), inputs=["w"], outputs=["wf"]),
        control.ss(control.tf([wn**2], [1, 1.4 * wn, wn**2]), inputs=["v"], outputs=["u"]),
        control.ss(control.tf([1.0], [tr**3, 3 * tr**2, 3 * tr, 1]), inputs=["r"], outputs=["rf"]),
        control.ss(control.tf([30.0, 300.0], [1, 0]), inputs=["ev"], outputs=["v"]),
        control.ss([], [], [], [[10.0]], inputs=["ep"], outputs=["wr"]),
        control.summing_junction(inputs=["rf", "-qm"], output="ep"),
        control.summing_junction(inputs=["wr", "-wf"], output="ev"),
        control.summing_junction(inputs=["r", "-qm"], output="z"),
    ]
    return control.interconnect(blocks, inputs=["r"], outputs=["z"])


@pytest.mark.slow
def test_fourteen_state_loop_stability_certificate():
    m = load_parameter_set("comau_axis1")
    lpv = from_frozen(_comau_loop_14, 1.0 / m.Jl_max, 1.0 / m.Jl_min)
    assert lpv.nstates == 14
    assert all(is_stable(lpv.at(p, as_ss=True)) for p in lpv.grid(9))
    t0 = time.perf_counter()
    cert = rate_certificate(lpv, 1e-3)
    print(f"14 states, one rate certificate: {time.perf_counter() - t0:.2f} s; {cert.summary()}")
    assert cert.certified and cert.recheck.passed
    t0 = time.perf_counter()
    g = l2_gain(lpv, 1e-3)
    frozen = max(hinf_norm(lpv.at(p, as_ss=True)).value for p in lpv.grid(9))
    print(
        f"14 states, L2 gain: {time.perf_counter() - t0:.2f} s; {g.summary()}; frozen {frozen:.4g}"
    )
    assert g.certified and g.gamma >= frozen * (1 - GAIN_RTOL)
