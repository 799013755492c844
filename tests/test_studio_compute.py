"""The studio's compute stages agree with the design job and the analysis functions."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.design.job import design_velocity
from flexjoint.errors import InputError
from flexjoint.lti import frequency_response
from flexjoint.studio.compute import OMEGA, Cancelled, compute_nested, compute_velocity
from flexjoint.studio.state import default_state, design_config

#: Same function on the same numbers: the studio's data must equal the job's to round-off.
SAME = 1e-12


@pytest.fixture(scope="module")
def velocity():
    return compute_velocity(default_state())


def test_velocity_stage_is_the_design_jobs_velocity_loop(velocity):
    # reference: flexjoint.design.job.design_velocity on the same config
    ld = design_velocity(design_config(default_state()))
    v = velocity.view
    assert_allclose(v.gamma, ld.synthesis.gamma, rtol=SAME)
    assert v.design.kc == ld.kc == 1.2
    assert_allclose(v.S, np.abs(frequency_response(ld.loop.S, OMEGA)), rtol=SAME)
    assert v.verified and v.design.loop.stable


def test_velocity_bounds_are_the_inverse_weights(velocity):
    cfg = design_config(default_state())
    W1 = np.abs(frequency_response(control.tf(cfg.velocity.W1), OMEGA))
    assert_allclose(velocity.view.bounds["1/|W1|"], 1 / W1, rtol=SAME)
    # |S| stays below gamma/|W1mod| (the synthesis bound, up to the grid)
    b = velocity.view.bounds["gamma/|W1mod|"]
    assert np.all(velocity.view.S <= b * (1 + 1e-6))


def test_handles_sit_on_the_inverse_weights(velocity):
    cfg = design_config(default_state())
    w1, y1 = velocity.view.handles["omega1"]
    assert w1 == 3e-4
    W1 = abs(frequency_response(control.tf(cfg.velocity.W1), np.array([w1]))[0])
    assert_allclose(y1, 1 / W1, rtol=SAME)


def test_nichols_curve_is_the_open_loop(velocity):
    v = velocity.view
    L = frequency_response(v.design.loop.L, OMEGA)
    assert_allclose(10 ** (v.nichols_gain_db / 20), np.abs(L), rtol=1e-12)
    # phase on the chart's branch, congruent to the angle of L modulo 360 deg
    d = np.mod(v.nichols_phase - np.degrees(np.angle(L)) + 180, 360) - 180
    assert_allclose(d, 0, atol=1e-9)
    assert set(v.loci) == {"|T| = 1.049", "|S| = 1.361"}


def test_torque_limit_slows_the_speed_step(velocity):
    lin, sat = velocity.step_linear, velocity.step_saturated
    lim = default_state().get("simulation.torque_limit")
    assert lin.time_in_saturation == 0 and sat.time_in_saturation > 0
    assert np.max(np.abs(sat.torque)) <= lim and np.max(np.abs(lin.torque_command)) > lim
    assert sat.metrics.rise_time > lin.metrics.rise_time
    # the linear run's final value: the loop's DC gain times the step (Gr = 1, type 1)
    assert_allclose(lin.metrics.final_value, lin.amplitude, rtol=1e-9)


def test_linear_run_matches_the_closed_loop_step(velocity):
    # reference: the exact step response of T_v from analysis.metrics (via python-control's
    # forced response on the same grid, independent of the studio's propagation)
    v = velocity.view
    run = velocity.step_linear
    t = run.t[run.t <= 0.3]
    _, y = control.forced_response(v.design.loop.T, t, np.ones_like(t))
    assert_allclose(run.speed[: t.size], run.amplitude * y, rtol=1e-6, atol=1e-6 * run.amplitude)


def test_cancelled_stage_raises():
    with pytest.raises(Cancelled):
        compute_velocity(default_state(), cancelled=lambda: True)


def test_bad_state_is_an_input_error_naming_the_field():
    s = default_state().set("velocity.specs.settling_time", 0.1)  # < rise time
    with pytest.raises(InputError, match="velocity.specs.settling_time"):
        compute_velocity(s)


@pytest.mark.slow
def test_nested_stage_equals_design_nested_and_has_the_envelope(velocity):
    from flexjoint.design.job import design_nested

    s = default_state().set("view.samples", 200)
    n = compute_nested(s, velocity=velocity.view.design)
    d = design_nested(design_config(s))  # reference: the job itself
    for a, b in (
        (n.design.position.controller, d.position.controller),
        (n.design.velocity.controller, d.velocity.controller),
    ):
        assert_allclose(a.gain, b.gain, rtol=SAME)
        assert_allclose(np.sort_complex(a.poles), np.sort_complex(b.poles), rtol=SAME)
    assert n.envelope.n == 200 and n.envelope.stable.all()
    assert n.seconds["envelope"] < 5.0 and math.isfinite(n.envelope.summary()["rise_time_max"])


@pytest.mark.slow
def test_provisional_envelope_only_when_only_the_velocity_loop_changed(velocity):
    from flexjoint.studio.compute import compute_position, provisional_envelope
    from flexjoint.studio.envelope import robustness_envelope

    s = default_state().set("view.samples", 16)
    pos = compute_position(s, velocity=velocity.view.design)
    # the same state: the provisional envelope is the exact one (same controllers, samples)
    same = provisional_envelope(s, design_config(s), velocity.view.design, pos)
    assert_allclose(same.overshoot, pos.envelope.overshoot, rtol=0, atol=0)
    # a velocity-loop change: the new velocity controller with the previous position one
    s2 = s.set("velocity.omega1", 5e-4)
    cfg2 = design_config(s2)
    v2 = compute_velocity(s2, cfg=cfg2).view.design
    env = provisional_envelope(s2, cfg2, v2, pos)
    ref = robustness_envelope(  # reference: the envelope function on those two controllers
        cfg2.params,
        cfg2.blocks,
        v2.controller,
        pos.design.position.controller,
        cfg2.position.requirements,
        samples=16,
    )
    assert_allclose(env.overshoot, ref.overshoot, rtol=0, atol=0)
    assert_allclose(env.values["Jl"], pos.envelope.values["Jl"], rtol=0, atol=0)
    # anything else changed (the position loop, the samples): no provisional envelope
    for other in (s2.set("position.post.kc", 3.0), s2.set("view.samples", 32)):
        assert provisional_envelope(other, design_config(other), v2, pos) is None
