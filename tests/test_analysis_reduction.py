"""Model reduction with a stated error: balanced truncation (bounds, the kept
integrator, conditioning) and the study's real-root replacement (chapter 6)."""

from __future__ import annotations

import dataclasses

import control
import numpy as np
import pytest
import scipy.linalg as la
from numpy.testing import assert_allclose

from flexjoint.analysis.loops import LoopBlocks, integrator, velocity_loop
from flexjoint.analysis.reduction import (
    Reduction,
    balanced_truncation,
    real_root_replacement,
)
from flexjoint.errors import InputError
from flexjoint.factored import printed_rtol
from flexjoint.lti import dcgain, frequency_response, zpk, zpk_ss
from flexjoint.models import load_parameter_set, motorlink_ss
from flexjoint.study.printed import printed_tf

# sigma_(r+1) <= ||G - Gr||inf <= 2 sum(sigma_tail) can hold with equality
# (one truncated state; systems with real poles, where the error peaks at
# w = 0), so the comparisons allow the rounding of the gramians and of the
# H-inf measurement (grid refined to 1e-10 in log w, Hamiltonian to 1e-8).
BOUND_RTOL = 1e-7
# Hankel singular values from two independent routes (square-root SVD vs
# eigenvalues of P Q): both rest on the same Lyapunov solves, so they agree
# to the rounding of eigenvalues of a product of gramians.
HSV_RTOL = 1e-7
# ... and eig(P Q) has an absolute error ~ eps ||P|| ||Q||, i.e. an error
# ~ eps sigma_1^2 / sigma_i on a small sigma_i: an absolute floor of the
# comparison relative to the largest value.
HSV_ATOL_REL = 1e-10
# A full-order "reduction" reproduces G to rounding: relative to its peak gain
# (or to sigma_1, a lower bound of the stable part's norm); also the absolute
# slack of the upper bound when the bound is 0.
FULL_ORDER_RTOL = 1e-11
# The measured error of a reduction of G and of the same G given in coordinates
# rescaled over ten decades (without the ssbal step they differ by 8e-5 on the
# 7-state position plant; the 3-state plant is well enough conditioned either way).
RESCALED_ERROR_RTOL = 1e-6
# lim s->0 of s G(s) estimated at s = 1e-7 j: the error is O(1e-7 / slowest pole).
RESIDUE_RTOL = 1e-5

# The study's chapter-6 position plant Gp(1), 7 states with an integrator.
GP1 = printed_tf("§6", "Gp1")


def _random_stable(seed: int, n: int, m: int = 1, p: int = 1) -> control.StateSpace:
    """Stable model with real and complex poles spread over four decades,
    hidden behind a random orthogonal similarity."""
    rng = np.random.default_rng(seed)
    blocks = []
    while sum(b.shape[0] for b in blocks) < n:
        wn = 10.0 ** rng.uniform(-1.0, 3.0)
        if n - sum(b.shape[0] for b in blocks) >= 2 and rng.random() < 0.5:
            zeta = rng.uniform(0.05, 0.9)
            sig, wd = zeta * wn, wn * np.sqrt(1.0 - zeta**2)
            blocks.append(np.array([[-sig, wd], [-wd, -sig]]))
        else:
            blocks.append(np.array([[-wn]]))
    Q, _ = la.qr(rng.standard_normal((n, n)))
    A = Q @ la.block_diag(*blocks) @ Q.T
    return control.ss(
        A, rng.standard_normal((n, m)), rng.standard_normal((p, n)), rng.standard_normal((p, m))
    )


def _independent_hsv(G: control.StateSpace) -> np.ndarray:
    """sqrt(eig(P Q)) straight from SciPy's Lyapunov solver (no factors, no SVD)."""
    P = la.solve_continuous_lyapunov(G.A, -G.B @ G.B.T)
    Q = la.solve_continuous_lyapunov(G.A.T, -G.C.T @ G.C)
    return np.sort(np.sqrt(np.abs(la.eigvals(P @ Q).real)))[::-1]


def _check_bounds(r: Reduction) -> None:
    hsv = r.hankel_singular_values
    kept = r.order_after - (r.order_before - len(hsv))  # stable states kept
    assert r.hinf_error <= r.bound * (1.0 + BOUND_RTOL) + FULL_ORDER_RTOL * hsv[0]
    if kept < len(hsv):
        assert r.hinf_error >= hsv[kept] * (1.0 - BOUND_RTOL)


def _residue(G: control.LTI) -> complex:
    s = 1e-7j
    return complex(s * frequency_response(G, np.array([1e-7]))[0])


def _comau_position_plant() -> control.StateSpace:
    """7-state position plant T_v/s: the 3-state COMAU speed plant in a velocity
    loop with the (4.13) controller without its notch (3 states)."""
    Gp = motorlink_ss(load_parameter_set("comau_axis1"))
    Gc = zpk(134.22, [-0.8279, -0.3794], [0.0, -800.0, -0.2439])
    loop = velocity_loop(Gp, Gc, LoopBlocks(Kt=1.0536))
    assert loop.stable
    return control.series(loop.T, integrator())


# --------------------------------------------------------- balanced truncation


@pytest.mark.parametrize(
    ("seed", "n", "m", "p"), [(0, 5, 1, 1), (1, 6, 1, 1), (2, 7, 1, 1), (3, 5, 2, 2), (4, 6, 2, 3)]
)
def test_error_lies_between_the_hankel_bounds_on_random_stable_systems(seed, n, m, p):
    G = _random_stable(seed, n, m, p)
    for order in range(n):
        r = balanced_truncation(G, order=order)
        assert r.order_after == order
        _check_bounds(r)
    assert_allclose(r.bound, 2.0 * r.hankel_singular_values[-1], rtol=1e-12)


@pytest.mark.parametrize("seed", [0, 3, 4])
def test_hankel_singular_values_match_eigenvalues_of_the_gramian_product(seed):
    G = _random_stable(seed, 6, 1 + seed % 2, 1 + seed % 3)
    r = balanced_truncation(G, order=3)
    # reference: sqrt(eig(P Q)) from scipy.linalg.solve_continuous_lyapunov
    ref = _independent_hsv(G)
    assert_allclose(r.hankel_singular_values, ref, rtol=HSV_RTOL, atol=HSV_ATOL_REL * ref[0])


@pytest.mark.parametrize(
    "plant", [GP1, printed_tf("4.17–4.18")], ids=["Gp1_chapter6", "Gp_4.17-4.18"]
)
def test_study_position_plants_keep_the_integrator_and_respect_the_bounds(plant):
    n = control.ss(plant).nstates
    for order in range(1, n):
        r = balanced_truncation(plant, order=order)
        _check_bounds(r)
        assert len(r.hankel_singular_values) == n - 1  # the integrator is not truncated
        # s G at s -> 0 is kept: the integrator and its gain stay exactly
        assert_allclose(_residue(r.reduced), _residue(plant), rtol=RESIDUE_RTOL)
        assert any("unstable parts (1 and 1 states) are equal" in note for note in r.notes)


def test_chapter6_plant_residue_matches_the_printed_factors():
    r = balanced_truncation(GP1, order=3)
    # lim s G(s) from the printed factors of Gp(1): gain * prod(zeros) / prod(poles != 0)
    res = 36832 * 272.2 * 0.4 * 5.519e4 / (750.6 * 234.7 * 44.71 * 0.4015 * 6.998e4)
    assert_allclose(_residue(r.reduced).real, res, rtol=RESIDUE_RTOL)


def test_full_order_and_order_zero_edge_cases():
    G = _random_stable(5, 4)
    full = balanced_truncation(G, order=4)
    peak = float(np.max(np.abs(frequency_response(G, np.logspace(-3, 5, 400)))))
    assert full.order_after == 4 and full.bound == 0.0
    assert full.hinf_error <= FULL_ORDER_RTOL * peak
    zero = balanced_truncation(G, order=0)
    assert zero.reduced.nstates == 0
    assert_allclose(zero.reduced.D, G.D, rtol=0, atol=0)  # balanced truncation keeps D
    _check_bounds(zero)
    # with an integrator the smallest order is 1: Gr = residue/s + D
    only_unstable = balanced_truncation(GP1, order=1)
    assert only_unstable.order_after == 1
    assert_allclose(_residue(only_unstable.reduced), _residue(GP1), rtol=RESIDUE_RTOL)
    _check_bounds(only_unstable)
    full = balanced_truncation(GP1, order=7)  # sigma_1 <= ||stable part||inf sets the scale
    assert full.hinf_error <= FULL_ORDER_RTOL * full.hankel_singular_values[0]


def test_tol_picks_the_smallest_order_whose_bound_meets_it():
    for tol in (1e-2, 1e-4, 1e-6):
        r = balanced_truncation(GP1, tol=tol)
        assert r.bound <= tol
        if r.order_after > 1:
            assert balanced_truncation(GP1, order=r.order_after - 1).bound > tol
        _check_bounds(r)


def test_non_minimal_states_are_removed_and_said_so():
    G = _random_stable(6, 3)
    padded = control.ss(
        la.block_diag(G.A, [[-5.0]]), np.vstack([G.B, [[0.0]]]), np.hstack([G.C, [[0.0]]]), G.D
    )
    r = balanced_truncation(padded, order=4)
    assert r.order_after == 3
    assert any("non-minimal" in note for note in r.notes)
    assert r.hinf_error <= FULL_ORDER_RTOL * r.hankel_singular_values[0]


def test_summary_and_frozen_result():
    r = balanced_truncation(GP1, order=4)
    line = r.summary()
    assert line.startswith("balanced truncation 7 -> 4 states: ||G - Gr||inf = ")
    assert "(bound " in line
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.order_after = 3  # type: ignore[misc]


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"order": 0}, "order"),  # below the one unstable state
        ({"order": 8}, "order"),
        ({"order": 2.0}, "order"),
        ({"order": True}, "order"),
        ({}, "order"),
        ({"order": 3, "tol": 1e-3}, "order"),
        ({"tol": -1.0}, "tol"),
        ({"tol": float("nan")}, "tol"),
    ],
)
def test_balanced_truncation_rejects_bad_orders(kwargs, field):
    with pytest.raises(InputError) as info:
        balanced_truncation(GP1, **kwargs)
    assert info.value.field == field


@pytest.mark.parametrize(
    "bad",
    [
        control.tf([1.0], [1.0, 1.0], 0.01),
        "G",
        control.ss([[np.nan]], [[1.0]], [[1.0]], [[0.0]]),
        control.tf([1.0, 0.0, 0.0], [1.0, 1.0]),
    ],
    ids=["discrete", "not_lti", "nan", "improper"],
)
def test_both_functions_reject_bad_systems(bad):
    for call in (lambda s: balanced_truncation(s, order=0), real_root_replacement):
        with pytest.raises(InputError) as info:
            call(bad)
        assert info.value.field == "sys"


# ---------------------------------------------------- ten-decade conditioning


def _rescaled(G: control.StateSpace, decades: float) -> control.StateSpace:
    """The same model in badly scaled coordinates x = T x', T spanning ``decades``."""
    t = np.logspace(-decades / 2, decades / 2, G.nstates)
    return control.ss(G.A * t[None, :] / t[:, None], G.B / t[:, None], G.C * t[None, :], G.D)


@pytest.mark.parametrize("which", ["velocity", "position"])
def test_ten_decade_comau_plants_do_not_lose_accuracy(which):
    G = motorlink_ss(load_parameter_set("comau_axis1")) if which == "velocity" else None
    G = G if G is not None else _comau_position_plant()
    n = G.nstates
    assert n == (3 if which == "velocity" else 7)
    bad = _rescaled(G, 10.0)
    nu = 1 if which == "position" else 0
    ref = _independent_hsv(balanced_truncation(G, order=n).original) if not nu else None
    for order in range(max(nu, 1), n + 1):
        r, rb = balanced_truncation(G, order=order), balanced_truncation(bad, order=order)
        # the result does not depend on the coordinates it is given in
        assert_allclose(rb.hankel_singular_values, r.hankel_singular_values, rtol=HSV_RTOL)
        if order < n:
            # same measured error: the H-inf measurement agrees to ~1e-8, the two
            # reduced models to the rounding of a ten-decade realisation
            assert_allclose(rb.hinf_error, r.hinf_error, rtol=RESCALED_ERROR_RTOL)
            _check_bounds(r)
            _check_bounds(rb)
        else:
            peak = float(np.max(np.abs(frequency_response(G, np.logspace(-2, 4, 600)))))
            assert rb.hinf_error <= FULL_ORDER_RTOL * peak
        if nu:
            assert_allclose(_residue(rb.reduced), _residue(G), rtol=RESIDUE_RTOL)
    if ref is not None:
        assert_allclose(r.hankel_singular_values, ref, rtol=HSV_RTOL, atol=HSV_ATOL_REL * ref[0])


# ---------------------------------------------------------------- with Slycot


@pytest.mark.slycot
def test_hankel_singular_values_and_balred_match_python_control():
    G = _random_stable(7, 6)
    r = balanced_truncation(G, order=3)
    assert_allclose(r.hankel_singular_values, control.hsvd(G), rtol=HSV_RTOL)
    ref = control.balred(G, 3, method="truncate")
    w = np.logspace(-2, 4, 300)
    assert_allclose(
        frequency_response(r.reduced, w), frequency_response(ref, w), rtol=1e-6, atol=1e-9
    )


# ----------------------------------------------------- real-root replacement


@pytest.mark.parametrize("form", ["single", "double"])
@pytest.mark.parametrize("which", ["both", "poles", "zeros"])
def test_real_root_replacement_keeps_dc_gain_and_natural_frequencies(form, which):
    zeros = [-2.0 + 30.0j, -2.0 - 30.0j, -50.0]
    poles = [-1.0, -3.0 + 4.0j, -3.0 - 4.0j, -10.0 + 200.0j, -10.0 - 200.0j, -700.0]
    G = zpk(7e5, zeros, poles)
    r = real_root_replacement(G, which=which, form=form)
    # the exact DC gain of the factored model
    assert_allclose(dcgain(r.reduced), dcgain(G), rtol=1e-10)
    per_pair = 2 if form == "double" else 1
    p = np.sort(r.reduced.poles())
    z = np.sort(control.zeros(r.reduced))
    if which in ("both", "poles"):
        assert np.all(np.abs(p.imag) < 1e-6 * np.abs(p))
        for wn in (5.0, abs(-10.0 + 200.0j)):
            assert np.sum(np.isclose(p.real, -wn, rtol=1e-6)) == per_pair
    if which in ("both", "zeros"):
        assert np.all(np.abs(z.imag) < 1e-6 * np.abs(z))
        assert np.sum(np.isclose(z.real, -abs(-2.0 + 30.0j), rtol=1e-6)) == per_pair
    dropped = 2 if form == "single" and which != "zeros" else 0  # one state a pole pair
    assert r.order_after == 6 - dropped
    assert r.bound is None and r.hankel_singular_values == ()
    assert r.hinf_error > 0


def test_chapter6_print_is_reproduced_by_one_real_root_keeping_the_low_frequency_gain():
    r = real_root_replacement(GP1, form="single", keep="low")
    Gr = r.reduced
    # printed Gp,app(1) = 32709 (s+272.2)(s+234.9)(s+0.4) /
    #                     (s (s+750.6)(s+264.5)(s+234.7)(s+44.71)(s+0.4015))
    zeros = np.sort(-control.zeros(Gr).real)
    zeros = zeros[np.abs(zeros) < 1e8]  # drop an infinite zero reported as ~1e19
    poles = np.sort(-Gr.poles().real)
    printed_z = {"272.2": 272.2, "234.9": 234.9, "0.4": 0.4}
    printed_p = {"0": 0.0, "750.6": 750.6, "264.5": 264.5, "234.7": 234.7, "44.71": 44.71}
    printed_p["0.4015"] = 0.4015
    for text, value in printed_z.items():  # every printed digit (half a unit of the last)
        assert np.min(np.abs(zeros - value)) <= printed_rtol(text) * value
    for text, value in printed_p.items():
        assert np.min(np.abs(poles - value)) <= printed_rtol(text) * value + 1e-12
    s0 = 100.0 + 300.0j  # root-locus gain of Gr from its response away from every root
    k = complex(control.evalfr(Gr, s0)) * np.prod(s0 + poles) / np.prod(s0 + zeros)
    assert_allclose(k.real, 32709, rtol=printed_rtol("32709"))  # the printed gain, 5 digits
    # it is 36832 sqrt(5.519e4 / 6.998e4): the gain scaled by wn(zeros) / wn(poles)
    assert_allclose(k.real, 36832 * np.sqrt(5.519e4 / 6.998e4), rtol=1e-9)
    assert r.order_before == 7 and r.order_after == 6
    # the integrator's gain is kept, so the error is finite and measured
    assert any("are equal and cancel" in note for note in r.notes)
    assert 0 < r.hinf_error < 1e-3


def test_chapter6_print_is_not_the_other_readings():
    hf = real_root_replacement(GP1, form="single", keep="high")
    # keeping the high-frequency gain leaves 36832: 12.6 % off the printed 32709
    assert abs(_residue(hf.reduced).real / _residue(GP1).real - 1.0) > 0.1
    assert any("unstable parts of G and Gr differ" in note for note in hf.notes)
    double = real_root_replacement(GP1, form="double")
    assert double.order_after == 7  # squared factors: the print has single ones
    assert_allclose(_residue(double.reduced), _residue(GP1), rtol=RESIDUE_RTOL)


@pytest.mark.parametrize(
    ("sys", "kwargs", "field"),
    [
        (zpk(1.0, [], [-1.0]), {"which": "all"}, "which"),
        (zpk(1.0, [], [-1.0]), {"form": "triple"}, "form"),
        (zpk(1.0, [], [-1.0]), {"keep": "mid"}, "keep"),
        (zpk(1.0, [-1 + 1j, -1 - 1j], [-2 + 3j, -2 - 3j]), {"which": "poles"}, "which"),
        (zpk(1.0, [1 + 1j, 1 - 1j], [-2.0, -3.0]), {}, "sys"),
        (zpk_ss(1.0, [], [-1.0, -2.0]).append(zpk_ss(1.0, [], [-3.0])), {}, "sys"),
    ],
    ids=["which", "form", "keep", "improper", "rhp_pair", "mimo"],
)
def test_real_root_replacement_rejects_bad_input(sys, kwargs, field):
    with pytest.raises(InputError) as info:
        real_root_replacement(sys, **kwargs)
    assert info.value.field == field


def test_right_half_plane_pole_is_kept_exactly_and_mimo_integrator_too():
    G = zpk(10.0, [-3.0], [2.0, -1.0, -10.0, -30.0])
    r = balanced_truncation(G, order=2)
    assert np.sum(r.reduced.poles().real > 0) == 1
    assert_allclose(np.max(r.reduced.poles().real), 2.0, rtol=1e-10)  # the pole itself
    _check_bounds(r)
    # 2x2 with an integrator on one channel, a random stable rest
    S = _random_stable(8, 4, 2, 2)
    A = la.block_diag(S.A, [[0.0]])
    B = np.vstack([S.B, [[1.0, 0.5]]])
    C = np.hstack([S.C, [[2.0], [0.0]]])
    M = control.ss(A, B, C, S.D)
    for order in (1, 2, 3, 4):
        rm = balanced_truncation(M, order=order)
        _check_bounds(rm)
        assert any("unstable parts (1 and 1 states) are equal" in note for note in rm.notes)
        assert_allclose(  # s Gr(s) -> the residue [[2, 1], [0, 0]] at s -> 0
            1e-7j * control.evalfr(rm.reduced, 1e-7j),
            [[2.0, 1.0], [0.0, 0.0]],
            atol=RESIDUE_RTOL * 2.0,
        )


def test_relative_error_is_undefined_with_a_zero_on_the_imaginary_axis():
    for zeros in ([0.0, -3.0], [1j, -1j]):
        r = balanced_truncation(zpk(10.0, zeros, [-1.0, -10.0, -30.0]), order=2)
        assert r.relative_error is None
        assert any("zeros on the imaginary axis" in note for note in r.notes)
    nonsquare = balanced_truncation(_random_stable(9, 4, 2, 3), order=2)
    assert nonsquare.relative_error is None


def test_relative_error_of_the_chapter6_replacement_on_a_grid():
    r = real_root_replacement(GP1)
    w = np.logspace(-3, 5, 4000)
    G, Gr = frequency_response(GP1, w), frequency_response(r.reduced, w)
    # an independent grid: the stated maximum is at least what it sees (to grid resolution)
    assert r.relative_error >= np.max(np.abs((G - Gr) / G)) * (1.0 - 1e-3)
    assert r.relative_error <= np.max(np.abs((G - Gr) / G)) * (1.0 + 1e-2)


def test_chapter6_replacement_matches_the_printed_reduced_plant_on_the_jw_axis():
    r = real_root_replacement(GP1)
    w = np.logspace(-3, 5, 2000)
    ratio = frequency_response(r.reduced, w) / frequency_response(printed_tf("§6", "Gp_app1"), w)
    # the printed Gp,app(1) rounds gain and roots to 4-5 digits: half a unit of the
    # last digit of 234.9 and 264.5 is ~2e-4 each, of 32709 ~1.5e-5
    assert np.max(np.abs(ratio - 1.0)) < 5e-4
