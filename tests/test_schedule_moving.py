"""The scheduled nested loop in the time domain with the link inertia moving."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import InputError
from flexjoint.schedule.closed_loop import demo_schedule, scheduled_loop
from flexjoint.schedule.design import JL_STUDY
from flexjoint.schedule.moving import JlProfile, ramp_profile, simulate_moving
from flexjoint.simulate.loop import NestedControllers
from flexjoint.simulate.nested import SimulationSettings, simulate_nested

JMIN, JMAX = JL_STUDY[0], JL_STUDY[-1]
#: The moving run (DOP853, rtol 1e-10, events at the switchings) and the exact
#: piecewise-LTI simulation (matrix exponentials, switchings to round-off) agree
#: to the integration tolerance: measured 1e-9 rad on qm (peak 2 rad) and ~1e-9 s
#: on the switching instants.
ANGLE_ATOL = 1e-7
#: The torque is the velocity controller's high-gain output (U x with entries
#: ~1e4 on cancelling states): measured 2.8e-5 N m at Jl,min, of a 25 N m limit.
TORQUE_ATOL = 1e-4
SWITCH_ATOL = 1e-8  # s


@pytest.fixture(scope="module")
def toy():
    return demo_schedule()


@pytest.fixture(scope="module")
def loop(toy):
    return scheduled_loop(toy)


def test_ramp_profile():
    prof = ramp_profile(100.0, 300.0, 400.0, 0.1, back=True, hold=0.2)
    assert prof.breakpoints == (0.1, 0.6, 0.8, 1.3)
    vals = [prof.fn(t) for t in (0.0, 0.35, 0.7, 1.05, 5.0)]
    assert_allclose(vals, [100.0, 200.0, 300.0, 200.0, 100.0], rtol=1e-14)
    assert prof.max_rate == 400.0
    down = ramp_profile(300.0, 100.0, 100.0)
    assert down.fn(1.0) == pytest.approx(200.0) and down.fn(10.0) == 100.0
    for kw in ({"rate": 0.0}, {"jl_from": -1.0}, {"t0": -1.0}):
        args = {"jl_from": 100.0, "jl_to": 200.0, "rate": 1.0, **kw}
        with pytest.raises(InputError):
            ramp_profile(**args)


@pytest.mark.parametrize("Jl", [JMIN, 500.0, JMAX])
def test_held_inertia_equals_the_saturated_lti_simulation(toy, loop, Jl):
    st = SimulationSettings(amplitude=2.0, duration=0.6)
    c = NestedControllers(
        toy.params_at(Jl),
        toy.config.blocks,
        toy.velocity_controller(Jl).to_ss(),
        toy.position.controller.to_ss(),
    )
    ref = simulate_nested(c, st)
    assert ref.time_in_saturation > 0  # a 2 rad step saturates the torque at every Jl
    run = simulate_moving(toy, Jl, amplitude=2.0, duration=0.6, t_eval=ref.t, loop=loop)
    idx = np.searchsorted(run.t, ref.t)
    assert_allclose(run.t[idx], ref.t, rtol=0, atol=0)
    assert_allclose(run.qm[idx], ref.qm, rtol=0, atol=ANGLE_ATOL)
    assert_allclose(run.link[idx], ref.q * toy.config.params.Kr, rtol=0, atol=ANGLE_ATOL)
    assert_allclose(run.torque[idx], ref.torque, rtol=0, atol=TORQUE_ATOL)
    assert_allclose(run.switchings, ref.switching_times, rtol=0, atol=SWITCH_ATOL)
    assert_allclose(run.time_in_saturation, ref.time_in_saturation, rtol=0, atol=2 * SWITCH_ATOL)
    for a, b in ((run.motor_metrics, ref.motor_metrics), (run.link_metrics, ref.link_metrics)):
        assert_allclose(a.overshoot, b.overshoot, rtol=0, atol=1e-7)
        assert_allclose(a.rise_time, b.rise_time, rtol=0, atol=1e-7)
    assert run.stable and run.peak_torque == pytest.approx(25.0)


def test_moving_inertia_run_with_saturation(toy, loop):
    prof = ramp_profile(JMIN, JMAX, 3000.0, 0.05, back=True)
    run = simulate_moving(toy, prof, duration=1.5, loop=loop)
    assert run.stable and run.peak_torque <= 25.0 + 1e-12
    assert np.all(np.abs(run.torque) <= 25.0 + 1e-12)
    assert run.jl.min() == pytest.approx(JMIN) and run.jl.max() == pytest.approx(JMAX)
    # |p'| = |dJl/dt| / Jl^2 is largest at Jl,min
    assert_allclose(run.max_p_rate, 3000.0 / JMIN**2, rtol=1e-3)
    assert run.motor_metrics.final_value == pytest.approx(1.0, rel=1e-9)


def test_ramp_reference_without_saturation(toy, loop):
    run = simulate_moving(
        toy, lambda t: JMIN + (JMAX - JMIN) * min(t, 1.0), reference="ramp", amplitude=0.5,
        duration=2.0, torque_limit=math.inf, loop=loop,
    )  # fmt: skip
    assert run.switchings == () and run.time_in_saturation == 0.0
    assert run.stable and run.motor_metrics is None
    assert run.ramp["error_max"] >= abs(run.ramp["error_end"])


def test_bad_inputs(toy, loop):
    with pytest.raises(InputError, match="jl_profile"):
        simulate_moving(toy, lambda t: 100.0, loop=loop)  # below Jl,min
    with pytest.raises(InputError, match="jl_profile"):
        simulate_moving(toy, "fast", loop=loop)
    with pytest.raises(InputError, match="reference"):
        simulate_moving(toy, JMAX, reference="sine", loop=loop)
    with pytest.raises(InputError, match="torque_limit"):
        simulate_moving(toy, JMAX, torque_limit=-1.0, loop=loop)
    assert JlProfile(lambda t: 1.0).description == ""


#: The certified |p'| of the default design's schedule (certify_schedule, measured
#: 0.001064 1/(kg m^2 s), bracket 0.001064..0.001154).
CERTIFIED_P_RATE = 0.001064


@pytest.mark.slow
def test_run_at_the_certified_rate_with_saturation(toy, loop):
    plo, phi = loop.p_range
    Tp = (phi - plo) / CERTIFIED_P_RATE  # ~7.1 s from Jl,max to Jl,min

    def jl(t):  # Jl,max -> Jl,min -> Jl,max with p linear at the certified rate
        p = plo + CERTIFIED_P_RATE * (t if t <= Tp else max(0.0, 2 * Tp - t))
        return 1.0 / min(p, phi)

    prof = JlProfile(jl, (Tp, 2 * Tp), CERTIFIED_P_RATE * JMAX**2, "certified rate")
    run = simulate_moving(toy, prof, amplitude=2.0, duration=2 * Tp + 1.0, loop=loop)
    assert run.stable and run.time_in_saturation > 0
    assert np.all(np.abs(run.torque) <= 25.0 + 1e-12)
    assert run.max_p_rate <= CERTIFIED_P_RATE * 1.01  # the grid's secant estimate
    assert run.motor_metrics.overshoot < 0.01 and run.link_metrics.overshoot < 0.01
