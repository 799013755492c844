"""Tests of flexjoint.study.invariants: the invariant claims of a printed solver output."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.study.common import reduced_factored
from flexjoint.study.invariants import (
    INVARIANT_FREQ_ATOL,
    loop_responses,
    solver_output_invariants,
)
from flexjoint.synthesis import mixsyn
from flexjoint.zpk import zpk

#: A toy mixed-sensitivity problem: a lag with an integrating W1 and a constant W2.
G = zpk(2.0, [], [-4.0])
W1 = zpk(0.5, [-1.0], [-1e-3])
W2 = 0.5


@pytest.fixture(scope="module")
def res():
    return mixsyn(G, W1, None, W2, solver="central")


def _by_q(claims):
    return {c.quantity: c for c in claims}


def test_loop_responses_of_a_static_gain():
    # 1/(s+1) with K = 4: T(0) = 4/5 (hand computation), stable
    r = loop_responses(zpk(1.0, [], [-1.0]), zpk(4.0, [], []))
    assert r["stable"]
    assert_allclose(abs(r["T_jw"][0]), 0.8, rtol=1e-5)  # ω = 1e-3 ≈ DC
    assert_allclose(r["S"] + r["T_jw"], 1.0, rtol=0, atol=1e-12)  # S + T = 1


def test_printed_equal_to_flexjoint_controller_reproduces_every_invariant(res):
    K = reduced_factored(res.controller)
    cl = _by_q(solver_output_invariants("toy", res, K, G, (0, "none"), "toy", 0.5))
    assert set(cl) == {
        "gamma_printed_controller",
        "cancellation_mismatch",
        "overshoot_loop",
        "rise_time_loop",
        "max_abs_diff_s",
        "max_abs_diff_t",
    }
    assert {c.status for c in cl.values()} == {"reproduced"}
    # the same controller: γ re-measured equals the solver's (verification's 1e-5)
    assert_allclose(cl["gamma_printed_controller"].thesis, res.gamma, rtol=1e-5)
    assert cl["max_abs_diff_t"].computed <= 1e-6  # round-off of the factored form


def test_a_different_controller_differs_with_a_cause(res):
    K = reduced_factored(res.controller * 5.0)
    cl = _by_q(solver_output_invariants("toy", res, K, G, (1, "cancelled: [-4]"), "toy", 0.5))
    assert cl["max_abs_diff_t"].status == "differs"
    assert cl["max_abs_diff_t"].computed > INVARIANT_FREQ_ATOL
    assert cl["cancellation_mismatch"].status == "differs"
    assert cl["cancellation_mismatch"].cause.startswith("cancelled: [-4]")
    for c in cl.values():
        if c.status == "differs":
            assert "solver-output-not-unique" in c.cause and "γ_opt" in c.cause
    assert np.isfinite(cl["gamma_printed_controller"].thesis)
