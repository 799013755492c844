"""Tests of flexjoint.study.resynthesis: solver order, cancellation structure, failures."""

from __future__ import annotations

from flexjoint.factored import parse_factored
from flexjoint.study.common import reduced_factored
from flexjoint.study.resynthesis import SOLVER_ORDER, cancellation_mismatch, run_synthesis
from flexjoint.zpk import zpk

PLANT = parse_factored("1 (s+2) / ((s+1)(s+3))")


def test_central_solver_is_the_fallback_after_the_lmi():
    # without Slycot a failing LMI must not leave a claim "not finite"
    assert SOLVER_ORDER == ("lmi", "central")


def test_cancellation_mismatch_counts_roots_cancelled_by_one_controller_only():
    same = parse_factored("5 (s+1) / (s (s+2))")
    assert cancellation_mismatch(same, same, PLANT)[0] == 0
    other = parse_factored("5 (s+3) / (s (s+2))")
    n, text = cancellation_mismatch(same, other, PLANT)
    assert n == 2 and "[-3]" in text and "[-1]" in text


def test_run_synthesis_claims_are_invariants_and_info():
    G = zpk(2.0, [], [0.0, -4.0])
    printed = parse_factored("2 (s+4) / (s+10)")
    claims, rec = run_synthesis(
        "toy",
        G,
        zpk(0.5, [-1.0], [-1e-3]),
        [("0.1", 0.1)],
        "toy plant",
        printed,
        reduced_factored(G),
        riccati=False,
    )
    assert rec.ok
    q = {c.quantity: c for c in claims}
    assert "gamma_printed_controller" in q and "cancellation_mismatch" in q
    assert q["gain"].status == "info"  # roots of a solver output are information
    assert all(c.cause for c in claims if c.status in ("differs", "info"))
