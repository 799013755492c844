"""The velocity loop's time responses, linear and under the torque limit."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_equal

from flexjoint.analysis.loops import LoopBlocks, velocity_loop
from flexjoint.errors import InputError
from flexjoint.lti import zpk
from flexjoint.models import load_parameter_set, motorlink_ss
from flexjoint.studio.timeresp import velocity_run

P = load_parameter_set("comau_axis1")
B = LoopBlocks(Kt=1.0536)
K = control.ss(zpk(2.0, [-1.0], [0.0]))


def test_linear_run_is_the_closed_loop_step():
    # reference: python-control's forced response of T_v formed by analysis.loops
    # on the 3-state motor-speed plant (independent of the studio's coordinates)
    run = velocity_run(P, B, K, amplitude=2.0, duration=1.0)
    T = velocity_loop(motorlink_ss(P), K, B).T
    _, y = control.forced_response(T, run.t, np.ones_like(run.t))
    assert_allclose(run.speed, 2.0 * y, rtol=1e-7, atol=1e-9)
    assert run.time_in_saturation == 0.0


def test_load_run_is_the_disturbance_response():
    # reference: the same loop with the load entering the link, from the 4-state
    # physics plant via python-control (load -> motor speed under the controller)
    from flexjoint.simulate.loop import plant_with_load

    run = velocity_run(P, B, K, amplitude=0.0, load=5.0, duration=1.0)
    Pl = plant_with_load(P)
    G_u, G_tau = Pl[1, 0], Pl[1, 1]  # qm' from um and from the load
    S = control.feedback(control.ss([], [], [], 1.0), G_u * (B.Kt * B.Gs * B.Gf) * K)
    _, y = control.forced_response(S * G_tau, run.t, 5.0 * np.ones_like(run.t))
    assert_allclose(run.speed, y, rtol=1e-6, atol=1e-9)


def test_saturated_run_respects_the_limit_and_is_slower():
    lin = velocity_run(P, B, K, amplitude=50.0, duration=2.0)
    sat = velocity_run(P, B, K, amplitude=50.0, duration=2.0, torque_limit=1.0)
    assert np.max(np.abs(lin.torque_command)) > 1.0
    assert np.max(np.abs(sat.torque)) <= 1.0 and sat.time_in_saturation > 0
    assert sat.metrics.rise_time > lin.metrics.rise_time


def test_a_limit_never_reached_gives_the_linear_run():
    lin = velocity_run(P, B, K, amplitude=1.0)
    big = velocity_run(P, B, K, amplitude=1.0, torque_limit=1e6)
    assert_allclose(big.speed, lin.speed, rtol=0, atol=0)
    assert math.isinf(lin.torque_limit)


def test_bad_limit_is_an_input_error():
    with pytest.raises(InputError, match="torque_limit: must be > 0"):
        velocity_run(P, B, K, torque_limit=0.0)


def test_step_pair_is_the_two_single_runs_bit_for_bit():
    # reference: two velocity_run calls (the pair shares the loop and the linear pass)
    from flexjoint.studio.timeresp import velocity_step_runs

    for limit in (1.0, 1e6):  # saturating, and a limit never reached
        lin, sat = velocity_step_runs(P, B, K, amplitude=50.0, torque_limit=limit, duration=1.0)
        lin1 = velocity_run(P, B, K, amplitude=50.0, duration=1.0)
        sat1 = velocity_run(P, B, K, amplitude=50.0, torque_limit=limit, duration=1.0)
        for a, b in ((lin, lin1), (sat, sat1)):
            assert_allclose(a.speed, b.speed, rtol=0, atol=0)
            assert_allclose(a.torque, b.torque, rtol=0, atol=0)
            assert_equal(vars(a.metrics), vars(b.metrics))  # NaN fields compare equal here
            assert a.time_in_saturation == b.time_in_saturation
