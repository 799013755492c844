"""The batched gain search (design.kc_batch) against the one-gain-at-a-time path."""

from __future__ import annotations

from dataclasses import replace

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.analysis.loops import LoopBlocks, integrator, nested_loop
from flexjoint.design import job
from flexjoint.design.config import default_config
from flexjoint.design.kc_batch import GUARDS, GainBatch
from flexjoint.lti import Zpk, minreal_ss, zpk
from flexjoint.synthesis import mixsyn
from flexjoint.synthesis.simplify import simplify_controller


@pytest.fixture(scope="module")
def position_problem():
    """The default's post-processed position controller (before Kc) and its loop."""
    cfg = default_config()
    v = job.design_velocity(cfg)
    Gpos = control.series(minreal_ss(v.loop.T), integrator())
    spec = cfg.position
    res = mixsyn(Gpos, spec.w1mod(), spec.W3, spec.W2, solver=cfg.solver, relax=cfg.relax)
    K0 = Zpk.from_lti(res.controller).canonical()
    K = simplify_controller(K0, Gpos, job._steps(spec.post, K0)).controller
    return cfg, v, K


def test_batched_values_match_the_exact_path_within_their_guards(position_problem):
    cfg, v, K = position_problem
    Gp, b, Gpl, sc = cfg.velocity_plant(), cfg.blocks, cfg.link_plant(), cfg.link_gain()
    link = control.series(control.ss(Gpl), control.ss([], [], [], [[sc]]))
    gains = [0.1, 1.0, 3.3, 6.8]  # grid ends, the chosen region, a ringing link
    batch = GainBatch(control.series(v.loop.T, integrator()), K, link=link)
    for kc, got in zip(gains, batch.evaluate(gains), strict=True):
        Kk = Zpk(K.gain * kc, K.zeros, K.poles)
        nl = nested_loop(Gp, v.controller.to_ss(), Kk.to_ss(), b, Gpl=Gpl, link_scale=sc)
        ev = job._evaluate_pair(nl.position, nl.link)  # the search's exact evaluation
        assert got.stable and got.certain
        pairs = [
            ("overshoot", got.metrics.overshoot, ev.metrics.overshoot),
            ("rise_time", got.metrics.rise_time, ev.metrics.rise_time),
            ("settling_time", got.metrics.settling_time, ev.metrics.settling_time),
            ("phase_margin", got.margins.phase_margin, ev.margins.phase_margin),
            ("gain_margin", got.margins.gain_margin, ev.margins.gain_margin),
            ("overshoot", got.link.overshoot, ev.link.overshoot),
            ("rise_time", got.link.rise_time, ev.link.rise_time),
        ]
        for name, a, e in pairs:
            rtol, atol = GUARDS[name]
            # the guards must be wider than the batched-vs-exact difference, with a
            # factor 10 to spare (measured: 50x to 5000x, kc_batch.GUARDS)
            assert_allclose(a, e, rtol=rtol / 10, atol=atol / 10, err_msg=f"{name} at {kc}")


def test_unstable_gain_is_reported_unstable():
    # kc / (s (s+1) (s+2)): unstable for kc > 6 (Routh: s^3 + 3 s^2 + 2 s + kc)
    P = control.ss(zpk(1.0, [], [0.0, -1.0, -2.0]))
    b = GainBatch(P, Zpk(1.0, [], []))
    lo, hi = b.evaluate([1.0, 10.0])
    assert lo.stable and lo.certain and not hi.stable and hi.certain
    assert_allclose(lo.margins.gain_margin, 6.0, rtol=1e-9)  # Routh: kc_max / kc = 6


@pytest.mark.slow  # two searches, the exact one ~3 s on a quiet machine
def test_search_with_batch_equals_exact_search(position_problem):
    # the same gain and the same log lines, one batched call for the grid
    cfg, v, K = position_problem
    Gp, b, Gpl, sc = cfg.velocity_plant(), cfg.blocks, cfg.link_plant(), cfg.link_gain()
    link = control.series(control.ss(Gpl), control.ss([], [], [], [[sc]]))
    Kv = v.controller.to_ss()
    s = replace(cfg.position.post.kc_search, lo=1.0, points=9)  # short grid: fast exact search
    spec = replace(cfg.position, post=replace(cfg.position.post, kc_search=s))

    def full_loop(Kk):
        nl = nested_loop(Gp, Kv, Kk.to_ss(), b, Gpl=Gpl, link_scale=sc)
        return nl.position, nl.link if nl.stable else None

    batch = GainBatch(control.series(v.loop.T, integrator()), K, link=link)
    log_b, log_e = [], []
    kc_b, _ = job._search_kc(full_loop, K, spec, log_b, "position", batch)
    kc_e, _ = job._search_kc(full_loop, K, spec, log_e, "position")
    assert kc_b == kc_e  # bitwise: every decision the same
    assert log_b == log_e
    assert np.isfinite(kc_b)


def test_batch_rejects_a_plant_with_feedthrough():
    from flexjoint.errors import InputError

    with pytest.raises(InputError, match="plant"):
        GainBatch(control.ss([[-1.0]], [[1.0]], [[1.0]], [[1.0]]), Zpk(1.0, [], []))
    assert LoopBlocks(Kt=1.0).Kt == 1.0
