"""The studio app's logic without a browser (the page itself: test_studio_browser)."""

from __future__ import annotations

import json
import re
import time

import numpy as np
import pytest
from numpy.testing import assert_allclose

pytest.importorskip("panel", reason="the studio needs the optional extra flexjoint[studio]")

from flexjoint.studio.app import StudioApp  # noqa: E402
from flexjoint.studio.state import default_state  # noqa: E402


@pytest.fixture
def app(monkeypatch):
    a = StudioApp(default_state().set("view.samples", 8), sync_url=False, start=False)
    submitted: list = []
    monkeypatch.setattr(a, "submit", lambda: submitted.append(a.state))
    a.submitted = submitted
    yield a
    a.worker.shutdown(wait=True)


def _status(app) -> dict:
    return json.loads(re.search(r"data-json='([^']*)'", app.status.object).group(1))


def test_bad_edit_is_shown_and_not_applied(app):
    before = app.state
    app.edit("velocity.specs.settling_time", 0.1)  # below the rise time
    assert app.state == before and not app.submitted
    assert app.message.visible and "velocity.specs.settling_time" in app.message.object


def test_drag_sets_the_corner_frequency(app):
    app._dragged("data", {}, {"x": [6e-4], "y": [1.0], "param": ["omega1"]})
    assert app.state.get("velocity.omega1") == 6e-4 and len(app.submitted) == 1


def test_stale_generation_is_dropped(app):
    app.gen = 2
    app._work(app.state, 1, time.perf_counter())  # generation 1 is stale: nothing computed
    assert app.velocity is None and app.nested is None


@pytest.mark.slow
def test_work_fills_the_plots_status_and_table(app):
    app.gen = 1
    app._work(app.state, 1, time.perf_counter())
    st = _status(app)
    assert st["stage"] == "done" and st["gen"] == 1 and st["envelope_samples"] == 8
    # the figures hold the compute module's data (reference: the LoopView itself)
    assert_allclose(app.sources["S"].data["y"], app.velocity.view.S, rtol=0)
    assert st["gamma"] == app.velocity.view.gamma and st["kc"] == 1.2
    assert len(app.sources["handles_S"].data["x"]) == 1
    assert np.size(app.sources["envelope"].data["Jl"]) == 8
    assert "fj-checks" in app.table.object and "synthesis verified" in app.table.object
    # the server fitted the |S| plot's range to whole decades around |S| and its bounds
    yr, curve = app.figures["S"].object.y_range, app.velocity.view.S
    assert yr.start <= curve[curve > 0].min() and curve.max() <= yr.end
    assert np.log10(yr.start).is_integer() and np.log10(yr.end).is_integer()


@pytest.mark.slow
def test_second_change_shows_the_provisional_envelope_first(app):
    # an unvalidated state (as from the URL or a file): the worker parses it itself
    app.gen = 1
    app._work(app.state, 1, time.perf_counter())
    stages: list = []
    app._status = lambda g, stage, error="", **ms: stages.append((stage, error))
    app.state = app.state.set("velocity.omega1", 5e-4)
    app._validated = None
    app.gen = 2
    app._work(app.state, 2, time.perf_counter())
    assert stages == [("velocity", ""), ("envelope", ""), ("position", ""), ("done", "")]
