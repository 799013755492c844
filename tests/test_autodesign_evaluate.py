"""Tests of flexjoint.autodesign.evaluate against closed forms and python-control."""

import control
import numpy as np
from numpy.testing import assert_allclose

from flexjoint.analysis.loops import LoopBlocks
from flexjoint.autodesign.evaluate import evaluate_controllers, plant_set
from flexjoint.lti import zpk
from flexjoint.models import load_parameter_set
from flexjoint.simulate.loop import NestedControllers, linear_loop

P = load_parameter_set("comau_axis1")
KV = zpk(0.5, [-1.0], [0.0])
KP = control.ss([], [], [], [[20.0]])


def test_plant_set_corners_and_labels():
    ps = plant_set(P, 1.0, [200.0, 400.0], {"Kr": (170.0, 210.0), "Kt": (0.9, 1.1)})
    assert len(ps) == 8
    assert_allclose(sorted(set(ps.kt)), [0.9, 1.1], rtol=0, atol=0)
    assert {p.Kr for p in ps.params} == {170.0, 210.0}


def test_ramp_error_is_one_over_kv():
    ps = plant_set(P, 1.0, [463.2])
    wc = evaluate_controllers(ps, KV, KP, LoopBlocks(Kt=1.0), ramp_speed=2.0)
    # type-1 position loop with a static Gc_p = 20: e_ss = R0 / Kv = 2/20 (closed form)
    assert_allclose(wc.ramp_error_unit[0], 0.1, rtol=1e-9)


def test_step_and_load_match_python_control():
    ps = plant_set(P, 1.0, [463.2])
    wc = evaluate_controllers(ps, KV, KP, LoopBlocks(Kt=1.0))
    T = linear_loop(NestedControllers(P.replace(Jl=463.2), LoopBlocks(Kt=1.0), KV, KP))
    t = np.linspace(0.0, 30.0, 30001)
    y = control.forced_response(T[0, 0], t, np.ones_like(t)).outputs
    yl = control.forced_response(T[0, 1], t, np.ones_like(t)).outputs
    # independent fine-grid simulation (python-control): overshoot and load peak to 1e-3 rel.
    assert_allclose(wc.overshoot[0], max(y.max() - 1.0, 0.0), rtol=1e-3, atol=1e-6)
    assert_allclose(wc.load_peak_motor[0], np.abs(yl).max(), rtol=1e-3)
    i = np.flatnonzero(np.abs(yl) > 0.02 * np.abs(yl).max())[-1]
    assert_allclose(wc.load_recovery[0], t[i], rtol=2e-2)


def test_unstable_loop_flagged():
    ps = plant_set(P, 1.0, [463.2])
    wc = evaluate_controllers(ps, zpk(-0.5, [-1.0], [0.0]), KP, LoopBlocks(Kt=1.0))
    assert not wc.stable[0] and np.isinf(wc.overshoot[0])


def test_expm_batch_matches_scipy_on_stiff_stacks():
    import scipy.linalg as la

    from flexjoint.autodesign.evaluate import expm_batch

    rng = np.random.default_rng(1)
    # stable stacks with time scales from 1e-3 to 1e4 rad/s x h (norms far above theta13)
    M = rng.standard_normal((6, 9, 9)) * np.array([1e-3, 0.1, 1.0, 10.0, 300.0, 3e3])[:, None, None]
    M -= 2.0 * np.abs(M).sum(axis=-1).max(axis=-1)[:, None, None] * np.eye(9)
    ref = np.array([la.expm(m) for m in M])  # scipy, one matrix at a time
    # both are scaling-and-squaring Pade [13/13]: agreement to round-off x squarings
    np.testing.assert_allclose(expm_batch(M), ref, rtol=1e-9, atol=1e-12 * np.abs(ref).max())


def test_coarse_steps_are_powers_of_the_fine_step():
    from flexjoint.autodesign.evaluate import _power, expm_batch

    M = np.array([[[0.0, 1.0, 0.0], [-50.0, -3.0, 1.0], [0.0, 0.0, 0.0]]]) * 2e-3
    # E(k h) = E(h)^k for the zero-order-hold augmented matrix (exact semigroup property)
    for k in (1, 5, 25, 137):
        np.testing.assert_allclose(_power(expm_batch(M), k), expm_batch(k * M), rtol=1e-11,
                                   atol=1e-13)  # fmt: skip


def test_evaluation_carries_the_margins_of_every_stable_plant():
    from flexjoint.autodesign.margins import loop_margin_set

    ps = plant_set(P, 1.0, [200.0, 1600.0])
    wc = evaluate_controllers(ps, KV, KP, LoopBlocks(Kt=1.0))
    m = loop_margin_set(ps.params, ps.kt, KV, KP, LoopBlocks(Kt=1.0))
    assert wc.stable.all()
    # the same computation, so equal to round-off
    assert_allclose(wc.velocity_pm, m.velocity_pm, rtol=1e-12)
    assert_allclose(wc.noise_position, m.noise_position, rtol=1e-12)
