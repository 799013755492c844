"""Tests of fixed-structure H-infinity synthesis (tunable blocks, gradients, the tuner)."""

from __future__ import annotations

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from flexjoint.errors import InputError
from flexjoint.lti import hinf_norm, zpk
from flexjoint.synthesis import GeneralizedPlant, closed_loop, mixsyn_plant
from flexjoint.synthesis.structured import hinfstruct, mixsyn_struct
from flexjoint.synthesis.structured_problem import StructuredProblem
from flexjoint.synthesis.tunable import (
    PI,
    PID,
    FixedBlock,
    LeadLag,
    LowPass,
    Nested,
    Notch,
    Param,
    StateSpaceBlock,
    Structure,
    ZeroPoleGain,
    series,
    standard_form,
)

#: Two evaluations of the same rational function (state space vs formula) agree to round-off.
RESP_RTOL = 1e-10
#: Complex-step derivative (exact) against central differences of step 1e-6 (error ~h²).
FD_RTOL = 1e-5
#: Gradient of the worst-case norm (peak re-found at every point) against central differences.
PEAK_FD_RTOL = 1e-4
#: The tuner's optimum against an analytic optimum (SLSQP tolerance 1e-10, peak search 1e-9).
OPT_RTOL = 1e-6


def _resp(block, theta, s):
    A, B, C, D = block.realize(np.asarray(theta, float))
    n = A.shape[0]
    return (C @ np.linalg.solve(s * np.eye(n) - A, B) + D) if n else D


# -- blocks ---------------------------------------------------------------
@pytest.mark.parametrize(
    ("block", "theta", "formula"),
    [
        (PI(), [2.0, 3.0], lambda s: 2 + 3 / s),
        (PID(), [2.0, 3.0, 0.5, 40.0], lambda s: 2 + 3 / s + 0.5 * s * 40 / (s + 40)),
        (LowPass(), [7.0], lambda s: 7 / (s + 7)),
        (LowPass(order=2), [7.0, 0.3], lambda s: 49 / (s * s + 4.2 * s + 49)),
        (LeadLag(), [2.0, 20.0], lambda s: (s / 2 + 1) / (s / 20 + 1)),
        (
            Notch(),
            [264.6, 0.1, 0.7],
            lambda s: (
                (s * s + 2 * 0.1 * 264.6 * s + 264.6**2) / (s * s + 2 * 0.7 * 264.6 * s + 264.6**2)
            ),
        ),
        (
            ZeroPoleGain(1, 2, integrators=1, fixed_zeros=[-1 + 2j, -1 - 2j], fixed_poles=[-3.0]),
            [5.0, 0.4, 800.0, 0.25],
            lambda s: 5 * (s + 0.4) * (s * s + 2 * s + 5) / (s * (s + 800) * (s + 0.25) * (s + 3)),
        ),
    ],
)
def test_block_realisation_matches_its_formula(block, theta, formula):
    for s in (0.3j, 2.0j, 50j, 1 + 3j):
        # reference: the block's transfer function written out by hand
        assert_allclose(_resp(block, theta, s)[0, 0], formula(s), rtol=RESP_RTOL)


def test_series_is_the_product_and_nested_is_inner_of_outer_minus_speed():
    a, b = PI(), LowPass()
    s = 2.0j
    prod = series(a, b)
    assert_allclose(
        _resp(prod, [2.0, 3.0, 7.0], s),
        _resp(a, [2.0, 3.0], s) * _resp(b, [7.0], s),
        rtol=RESP_RTOL,
    )
    outer = ZeroPoleGain(0, 1, name="pos")
    nb = Nested(outer, PI())
    Kn = _resp(nb, [4.0, 9.0, 2.0, 3.0], s)  # u = inner(outer e_p - v)
    ko, ki = _resp(outer, [4.0, 9.0], s)[0, 0], _resp(PI(), [2.0, 3.0], s)[0, 0]
    assert_allclose(Kn[0], [ki * ko, -ki], rtol=RESP_RTOL)


def test_standard_form_cancels_the_plant():
    G = zpk(73.5, [-29.1 + 115j, -29.1 - 115j], [-0.07, -56.2 + 150j, -56.2 - 150j])
    b = standard_form(G)
    th = [300.0, 0.4, 800.0, 0.2439]
    s = 3.0j
    L = _resp(b, th, s)[0, 0] * complex(G(s))
    # (6.6): K (s + z)/(s (s + p1)(s + p2)) once the plant inverse has cancelled G
    assert_allclose(L, 300 * (s + 0.4) / (s * (s + 800) * (s + 0.2439)), rtol=1e-9)


def test_structure_names_fixed_bounds_and_round_trip():
    st = Structure(series(PI(), LowPass(), LowPass()), fixed={"lowpass.wc": 100.0})
    assert st.names == ("pi.kp", "pi.ki", "lowpass.wc", "lowpass2.wc")
    assert st.free_names == ("pi.kp", "pi.ki", "lowpass2.wc")
    th = st.theta(st.to_x(np.array([1.5, 2.5, 100.0, 30.0])))
    assert_allclose(th, [1.5, 2.5, 100.0, 30.0], rtol=1e-14)  # exp(log(v)) round trip
    sb = Structure(series(PI(), LowPass()), bounds={"lowpass.wc": (1.0, 800.0)})
    rng = np.random.default_rng(0)
    wc = [sb.values(sb.sample(rng))["lowpass.wc"] for _ in range(50)]
    assert max(wc) <= 800.0 * (1 + 1e-12)


# -- gradients ------------------------------------------------------------
def _problem():
    G = [zpk(1.0, [], [-1.0]), zpk(3.0, [], [-2.0, -20.0])]
    W1 = zpk(0.5, [-1.0], [-1e-3])
    return StructuredProblem([mixsyn_plant(g, W1, 0.05, 0.5) for g in G], series(PI(), LowPass()))


def test_sigma_gradient_matches_finite_differences():
    pr = _problem()
    x = pr.structure.to_x(np.array([0.8, 0.6, 30.0]))
    h = 1e-6
    for i in range(2):
        for w in (0.05, 0.7, 4.0):
            _, g = pr.sigma_gradient(x, i, w)
            fd = [
                (pr.sigma(x + h * e, i, w) - pr.sigma(x - h * e, i, w)) / (2 * h) for e in np.eye(3)
            ]
            assert_allclose(g, fd, rtol=FD_RTOL, atol=1e-9)


def test_worst_case_gradient_matches_finite_differences_of_the_norm():
    pr = _problem()
    x = pr.structure.to_x(np.array([0.8, 0.6, 30.0]))
    pk, g = pr.gradient(x)
    h = 1e-5
    # the peak is re-found at every perturbed point: d||T||/dx at the peak (Danskin)
    fd = [(pr.worst(x + h * e).value - pr.worst(x - h * e).value) / (2 * h) for e in np.eye(3)]
    assert_allclose(g, fd, rtol=PEAK_FD_RTOL, atol=1e-7)
    # and the peak value is the independent H-infinity norm of that closed loop
    K = pr.structure.controller(x)
    ref = hinf_norm(closed_loop(pr.plants[pk.plant], K)).value
    assert_allclose(pk.value, ref, rtol=1e-7)


def test_abscissa_gradient_matches_finite_differences():
    pr = _problem()
    x = pr.structure.to_x(np.array([0.8, 0.6, 30.0]))
    G = pr.abscissa_gradient(x)
    h = 1e-6
    for k, e in enumerate(np.eye(3)):
        fd = (pr.abscissa(x + h * e) - pr.abscissa(x - h * e)) / (2 * h)
        assert_allclose(G[:, k], fd, rtol=FD_RTOL, atol=1e-8)


# -- the tuner --------------------------------------------------------------
def test_known_optimum_pi_on_first_order_plant():
    # [0.5 S; 0.5 T] on 1/(s+1): any proper controller has S(inf) = 1, so gamma >= 0.5;
    # K = k (s+1)/s gives |S|^2 + |T|^2 = 1 at every frequency: the optimum is exactly 0.5.
    r = mixsyn_struct(zpk(1.0, [], [-1.0]), PI(), 0.5, None, 0.5, restarts=2, seed=0)
    assert_allclose(r.gamma, 0.5, rtol=OPT_RTOL)
    assert_allclose(r.gamma_opt[0], 0.5, rtol=1e-5)  # the LMI full-order optimum agrees
    assert r.verifications[0].stable and r.ratio < 1 + 1e-5


def test_multi_plant_worst_case_is_the_max_over_plants():
    W1 = zpk(0.5, [-1.0], [-1e-3])
    G = [zpk(1.0, [], [-1.0]), zpk(1.0, [], [-1.0, -10.0])]
    kw = {"restarts": 1, "seed": 0, "compare": False}
    r = mixsyn_struct(G, PI(), W1, 0.1, 0.5, **kw)
    per = [hinf_norm(closed_loop(P, r.controller)).value for P in r.plants]
    assert_allclose(r.gammas, per, rtol=1e-9)  # re-measured independently
    assert_allclose(r.gamma, max(per), rtol=1e-12)
    # the common controller cannot beat either single-plant design on its own plant, and is
    # no worse on both plants than either single-plant design judged on both
    single = [mixsyn_struct(g, PI(), W1, 0.1, 0.5, **kw) for g in G]
    assert r.gamma >= max(s.gamma for s in single) * (1 - OPT_RTOL)
    cross = [max(hinf_norm(closed_loop(P, s.controller)).value for P in r.plants) for s in single]
    assert r.gamma <= min(cross) * (1 + OPT_RTOL)
    assert max(cross) > 1.5 * r.gamma  # the first plant's design is poor on the second


def test_stability_enforced_from_an_unstable_start(monkeypatch):
    # 1/(s-1) with a PI: characteristic polynomial s^2 + (kp - 1) s + ki, stable iff kp > 1
    G = zpk(1.0, [], [1.0])
    x0 = {"pi.kp": 0.8, "pi.ki": 1.0}
    r = mixsyn_struct(G, PI(), 0.2, None, 0.2, restarts=1, seed=3, x0=x0, compare=False)
    assert r.restarts[0].draws >= 2  # x0 itself was rejected
    assert r.values["pi.kp"] > 1.0 and r.verifications[0].stable
    poles = np.linalg.eigvals(closed_loop(r.plants[0], r.controller).A)
    assert np.all(poles.real < 0)
    # with no random draws left, the spectral abscissa is minimised from x0 instead
    import flexjoint.synthesis.structured as mod

    monkeypatch.setattr(mod, "STABLE_DRAWS", 1)
    r2 = mixsyn_struct(G, PI(), 0.2, None, 0.2, restarts=1, seed=3, x0=x0, compare=False)
    assert r2.restarts[0].start["pi.kp"] > 1.0 and r2.verifications[0].stable


def test_same_seed_same_result_other_seed_other_starts():
    G = [zpk(1.0, [], [-1.0]), zpk(1.0, [], [-3.0])]
    kw = {"restarts": 2, "compare": False}
    a = mixsyn_struct(G, PI(), 0.5, None, 0.5, seed=7, **kw)
    b = mixsyn_struct(G, PI(), 0.5, None, 0.5, seed=7, **kw)
    c = mixsyn_struct(G, PI(), 0.5, None, 0.5, seed=8, **kw)
    assert_array_equal(a.x, b.x)
    assert [r.start for r in a.restarts] == [r.start for r in b.restarts]
    assert a.restarts[1].start != c.restarts[1].start


def test_x0_and_spread_start_around_the_given_point():
    G = zpk(1.0, [], [-1.0])
    r = mixsyn_struct(
        G, PI(), 0.5, None, 0.5, restarts=3, seed=0, x0={"pi.kp": 2.0}, spread=1.5, compare=False
    )
    assert r.restarts[0].start["pi.kp"] == 2.0
    assert all(0.05 < rr.start["pi.kp"] < 80 for rr in r.restarts)  # e^(±~7 sigma of log 1.5)


def test_fixed_order_state_space_reaches_the_full_order_optimum():
    # a 2-state generalised plant: the full-order optimum has a 2-state controller; the order-1
    # state space already reaches it (the LMI's gamma_opt, accurate to ~1e-6)
    P = mixsyn_plant(zpk(1.0, [], [-1.0]), zpk(0.5, [-1.0], [-1e-3]), 0.1, 0.5)
    r = hinfstruct(P, StateSpaceBlock(1), restarts=1, seed=0)
    assert_allclose(r.gamma, r.gamma_opt[0], rtol=1e-4)


# -- bad input ----------------------------------------------------------------
@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"restarts": 0}, "restarts"),
        ({"restarts": 2.5}, "restarts"),
        ({"seed": -1}, "seed"),
        ({"x0": {"pi.kq": 1.0}}, "x0.pi.kq"),
        ({"x0": {"pi.kp": -1.0}}, "x0.pi.kp"),
        ({"spread": 1.0}, "spread"),
        ({"stability_margin": 1.0}, "stability_margin"),
        ({"compare_solver": "magic"}, "compare_solver"),
    ],
)
def test_bad_tuner_arguments_name_the_field(kw, field):
    P = mixsyn_plant(zpk(1.0, [], [-1.0]), 0.5, None, 0.5)
    with pytest.raises(InputError, match=f"^{field}: "):
        hinfstruct(P, PI(), **kw)


def test_bad_plants_and_structures_name_the_field():
    P = mixsyn_plant(zpk(1.0, [], [-1.0]), 0.5, None, 0.5)
    with pytest.raises(InputError, match=r"^plants\[0\]: must be a GeneralizedPlant"):
        hinfstruct([control.ss(zpk(1.0, [], [-1.0]))], PI())
    with pytest.raises(InputError, match=r"^plants\[0\]: has 1 measurement"):
        hinfstruct(P, Nested(ZeroPoleGain(0, 1), PI()))
    with pytest.raises(InputError, match="^structure: "):
        hinfstruct(P, "pi")
    with pytest.raises(InputError, match=r"^fixed\.pi\.kq: unknown parameter"):
        Structure(PI(), fixed={"pi.kq": 1.0})
    with pytest.raises(InputError, match=r"^fixed: every parameter is fixed"):
        Structure(PI(), fixed={"pi.kp": 1.0, "pi.ki": 1.0})
    with pytest.raises(InputError, match=r"^bounds\.pi\.kp: must be \(lo, hi\)"):
        Structure(PI(), bounds={"pi.kp": (2.0, 1.0)})
    with pytest.raises(InputError, match=r"^lowpass\.order: must be 1 or 2"):
        LowPass(order=3)
    with pytest.raises(InputError, match="^kp.init: must be > 0"):
        Param("kp", (-1.0, 1.0))
    with pytest.raises(InputError, match="^zpk: improper"):
        ZeroPoleGain(2, 1)
    with pytest.raises(InputError, match=r"^G\[1\]: "):
        mixsyn_struct([zpk(1.0, [], [-1.0]), "G"], PI(), 0.5, None, 0.5)
    with pytest.raises(InputError, match="^blocks: "):
        series(Nested(ZeroPoleGain(0, 1), PI()), FixedBlock(control.ss([], [], [], [[1.0, 1.0]])))


@pytest.mark.slow
def test_acceptance_pi_lowpass_on_three_inertias_within_125_percent_of_full_order():
    # issue 11: the chapter-4 velocity weights (4.9) at the three inertias of chapter 6,
    # one PI x low-pass tuned on all three, 10 seeded restarts: gamma <= 1.25 max gamma_opt,i
    from flexjoint.design.config import default_config
    from flexjoint.design.structure import velocity_plants

    cfg = default_config()
    jl, G, _ = velocity_plants(cfg)
    assert len(jl) == 3
    v = cfg.velocity
    r = mixsyn_struct(G, series(PI(), LowPass()), v.w1mod(), v.W3, v.W2, restarts=10, seed=0)
    assert all(x.stable for x in r.verifications)
    assert r.gamma <= 1.25 * max(r.gamma_opt)
    assert r.solve_cpu_time < 20.0  # CPU seconds (the wall time depends on the machine's load)


def test_nested_position_velocity_structure_on_a_two_measurement_plant():
    # u -> speed v = u/(s+1), position q = v/s; w = r; z = [0.05 r-q filtered by 1/(s+0.01);
    # 0.5 q; 0.05 u]; y = [r - q, v]; controller u = PI(P e_p - v)
    A = np.array([[-1.0, 0, 0], [1.0, 0, 0], [0, -1.0, -0.01]])
    B = np.array([[0.0, 1.0], [0, 0], [1.0, 0]])
    C = np.array([[0, 0, 0.05], [0, 0.5, 0], [0, 0, 0], [0, -1.0, 0], [1.0, 0, 0]])
    D = np.array([[0, 0], [0, 0], [0, 0.05], [1.0, 0], [0, 0]])
    P = GeneralizedPlant.from_ss(control.ss(A, B, C, D), nmeas=2, ncon=1)
    r = hinfstruct(P, Nested(ZeroPoleGain(0, 0, name="pos"), PI()), restarts=1, seed=0)
    assert r.structure.names == ("pos.k", "pi.kp", "pi.ki")
    assert r.verifications[0].stable
    assert_allclose(r.gamma, hinf_norm(closed_loop(P, r.controller)).value, rtol=1e-9)
    assert r.ratio >= 1 - 1e-5  # no structured controller beats the full-order optimum
