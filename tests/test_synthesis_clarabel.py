"""Tests of the Clarabel solves and their retries (flexjoint.synthesis.clarabel)."""

from __future__ import annotations

import pytest

from flexjoint.errors import SynthesisError
from flexjoint.synthesis import clarabel


def test_solve_step_tries_the_settings_in_order_until_one_succeeds(monkeypatch):
    seen: list[dict] = []

    def fake(prob, settings):
        seen.append(settings)
        return ("", "") if settings is clarabel.CLARABEL_ROBUST else ("crash", "failed")

    monkeypatch.setattr(clarabel, "attempt", fake)
    clarabel.solve_step(None, "a step")
    assert seen == [
        {},
        clarabel.CLARABEL_RETRY,
        clarabel.CLARABEL_EQUILIBRATE,
        clarabel.CLARABEL_ROBUST,
    ]


def test_solve_step_stops_at_the_first_success(monkeypatch):
    seen: list[dict] = []

    def fake(prob, settings):
        seen.append(settings)
        return ("", "")

    monkeypatch.setattr(clarabel, "attempt", fake)
    clarabel.solve_step(None, "a step")
    assert seen == [{}]


def test_solve_step_all_failed_names_the_step_and_the_first_failures(monkeypatch):
    monkeypatch.setattr(clarabel, "attempt", lambda prob, settings: ("status", "infeasible"))
    with pytest.raises(SynthesisError, match=r"infeasible or unsolved in the step X \(status"):
        clarabel.solve_step(None, "the step X")
    monkeypatch.setattr(clarabel, "attempt", lambda prob, settings: ("crash", "boom"))
    with pytest.raises(SynthesisError, match="failed in the step X: boom; retried without chordal"):
        clarabel.solve_step(None, "the step X")


def test_attempt_reports_infeasible_status():
    import cvxpy as cp

    x = cp.Variable()
    assert clarabel.attempt(cp.Problem(cp.Minimize(x), [x >= 1, x <= 0]), {})[0] == "status"
