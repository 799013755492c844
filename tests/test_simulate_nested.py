"""Time-domain simulation of the nested motor-link loop with torque saturation."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from flexjoint.analysis.loops import LoopBlocks, nested_loop
from flexjoint.design.config import default_config
from flexjoint.design.job import design_nested
from flexjoint.discrete.discretise import discretize
from flexjoint.errors import InputError
from flexjoint.lti import frequency_response, zpk
from flexjoint.models import load_parameter_set, motor_to_link_ss, motorlink_ss
from flexjoint.simulate.nested import (
    NestedControllers,
    SimulationSettings,
    controllers_from_design,
    linear_loop,
    simulate_nested,
)
from flexjoint.simulate.switched import SaturatedSystem, integrate_saturated
from flexjoint.study.printed import printed_tf

#: Continuous mode against the linear nested loop (exact vs exact): max |diff| / A.
CONT_LINEAR_TOL = 1e-9
#: Discrete mode (Tustin controllers, 2 kHz) against the continuous linear loop:
#: max |diff| / A. The sample-and-hold acts as a ~half-sample delay; measured 0.57 %
#: (motor) and 0.76 % (link) for the default design, 0.40 % / 0.49 % for (4.13)/(4.23).
DISC_2KHZ_TOL = 1.5e-2
#: Discrete mode against an independent python-control sampled-data loop, at the samples.
DISC_SAMPLES_TOL = 1e-9
#: Against solve_ivp (DOP853, rtol 1e-11, atol 1e-13): max |diff| / max |signal|.
IVP_RTOL = 1e-7
#: Switching instants against solve_ivp's event location (s).
IVP_EVENT_ATOL = 1e-7


@pytest.fixture(scope="module")
def design():
    """The built-in default (chapter-4) design (slow tests only: ~5 s of synthesis)."""
    return design_nested(default_config())


@pytest.fixture(scope="module")
def ctrl():
    """The study's printed chapter-4 controllers, Gc_v (4.13) and Gc_p (4.23) of
    SPEC §6, with Kt = 1.0536 (SPEC §2.4) on the physics plant: a fast stand-in for
    a design (peak torque of a unit step 34 N m, so the 25 N m limit acts)."""
    return NestedControllers(
        load_parameter_set("comau_axis1"),
        LoopBlocks(Kt=1.0536),
        printed_tf("4.13"),
        printed_tf("4.23"),
        name="study (4.13)/(4.23)",
    )


@pytest.fixture(scope="module")
def nested(ctrl):
    p = ctrl.params
    return nested_loop(
        motorlink_ss(p), ctrl.velocity, ctrl.position, ctrl.blocks, motor_to_link_ss(p), p.Kr
    )


def _simple() -> NestedControllers:
    return NestedControllers(
        load_parameter_set("comau_axis1"), LoopBlocks(Kt=1.0), zpk(0.5, [-1.0], [0.0]), 20.0
    )


# --------------------------------------------------------------------------- (a) linear
def test_linear_loop_equals_nested_loop_frequency_response(ctrl, nested):
    # reference: flexjoint.analysis.loops.nested_loop (SPEC §7), an independent state-space build
    T = linear_loop(ctrl)
    w = np.logspace(-2, 4, 60)
    assert_allclose(
        frequency_response(T[0, 0], w), frequency_response(nested.position.T, w), rtol=1e-8
    )
    Kr = ctrl.params.Kr
    assert_allclose(
        Kr * frequency_response(T[2, 0], w), frequency_response(nested.link, w), rtol=1e-8
    )


def test_continuous_small_step_equals_linear_nested_loop(ctrl, nested):
    A = 0.01  # peak torque ~0.34 N m: the 25 N m saturation never acts
    res = simulate_nested(ctrl, SimulationSettings(amplitude=A))
    assert res.switching_times == () and res.time_in_saturation == 0.0
    u = A * np.ones_like(res.t)
    y = control.forced_response(nested.position.T, T=res.t, U=u).outputs
    yl = control.forced_response(nested.link, T=res.t, U=u).outputs
    d_m = np.max(np.abs(res.qm - y)) / A
    d_l = np.max(np.abs(ctrl.params.Kr * res.q - yl)) / A
    print(f"continuous vs linear nested_loop: motor {d_m:.3g}, link {d_l:.3g} (x A)")
    assert d_m <= CONT_LINEAR_TOL and d_l <= CONT_LINEAR_TOL
    assert_allclose(res.torque, res.torque_command, rtol=0, atol=0)
    # the refined torque peak against the linear r -> um response on a 1 us grid
    tf = np.linspace(0.0, 0.05, 50001)
    u_fine = control.forced_response(linear_loop(ctrl)[3, 0], T=tf, U=A * np.ones_like(tf))
    assert_allclose(res.max_abs_torque_command, np.max(np.abs(u_fine.outputs)), rtol=1e-8)


@pytest.mark.slow
def test_continuous_small_step_metrics_equal_design_metrics(design):
    # reference: flexjoint.analysis.metrics.step_metrics on the nested loop (exact response)
    res = simulate_nested(controllers_from_design(design), SimulationSettings(amplitude=0.01))
    for sim, lin in (
        (res.motor_metrics, design.position.metrics),
        (res.link_metrics, design.link_metrics),
    ):
        assert_allclose(sim.overshoot, lin.overshoot, rtol=1e-6)
        assert_allclose(sim.rise_time, lin.rise_time, rtol=1e-8)
        assert_allclose(sim.settling_times[0.05], lin.settling_times[0.05], rtol=1e-8)


def test_discrete_2khz_small_step_close_to_linear_loop(ctrl, nested):
    A = 0.01
    res = simulate_nested(ctrl, SimulationSettings(amplitude=A, mode="discrete", fs=2000.0))
    u = A * np.ones_like(res.t)
    y = control.forced_response(nested.position.T, T=res.t, U=u).outputs
    yl = control.forced_response(nested.link, T=res.t, U=u).outputs
    d_m = np.max(np.abs(res.qm - y)) / A
    d_l = np.max(np.abs(ctrl.params.Kr * res.q - yl)) / A
    print(f"discrete 2 kHz (Tustin) vs continuous linear loop: motor {d_m:.3g}, link {d_l:.3g}")
    assert d_m <= DISC_2KHZ_TOL and d_l <= DISC_2KHZ_TOL


def _sampled_data_loop(c: NestedControllers, fs: float) -> control.StateSpace:
    """Independent sampled-data loop with python-control's interconnect:
    ZOH plant (motorlink_ss "all"), Tustin controllers, the nested_loop wiring."""
    dt = 1.0 / fs
    b = c.blocks
    P = control.sample_system(motorlink_ss(c.params, "all")[:2, :], dt, method="zoh")
    P = control.ss(P, inputs="um", outputs=["qm", "qmd"], name="P")
    Kp = control.ss(discretize(c.position, fs), inputs="ep", outputs="rv", name="Kp")
    Kv = control.ss(discretize(c.velocity, fs), inputs="ev", outputs="uc", name="Kv")
    kt = control.ss([], [], [], [[b.Kt]], dt, inputs="uc", outputs="um", name="Kt")
    gf = control.ss([], [], [], [[b.Gs * b.Gf]], dt, inputs="qmd", outputs="qf", name="GsGf")
    s1 = control.summing_junction(["r", "-qm"], "ep", dt=dt, name="s1")
    s2 = control.summing_junction(["rv", "-qf"], "ev", dt=dt, name="s2")
    return control.interconnect([P, Kp, Kv, kt, gf, s1, s2], inputs="r", outputs="qm")


def test_discrete_samples_equal_independent_sampled_data_loop(ctrl):
    A, fs = 0.01, 2000.0
    res = simulate_nested(ctrl, SimulationSettings(amplitude=A, mode="discrete", fs=fs))
    sel = np.arange(0, res.t.size, res.settings.substeps)  # the sample instants
    T = _sampled_data_loop(ctrl, fs)
    n = sel.size
    y = control.forced_response(T, T=np.arange(n) / fs, U=A * np.ones(n)).outputs
    d = np.max(np.abs(res.qm[sel] - y)) / A
    print(f"discrete mode vs python-control sampled-data loop at the samples: {d:.3g} (x A)")
    assert d <= DISC_SAMPLES_TOL


# --------------------------------------------------------------------------- (b) saturated
def _ivp(c: NestedControllers, st: SimulationSettings, t_eval: np.ndarray):
    """Independent reference: the physical equations (4.1)-(4.2) with np.clip in the
    right-hand side (no switching logic), DOP853 at rtol 1e-11, atol 1e-13, and
    solve_ivp's own event location of |Kt u_c| = L."""
    p, b, L = c.params, c.blocks, st.torque_limit
    Kp, Kv = c.position, c.velocity
    npos = Kp.nstates

    def parts(t, x):
        qm, w, q, wl = x[:4]
        r = st.amplitude if st.reference == "step" else st.amplitude * t
        ep = r - qm
        rv = (Kp.C @ x[4 : 4 + npos])[0] + Kp.D[0, 0] * ep
        ev = b.Gr * rv - b.Gs * b.Gf * w
        u = b.Kt * ((Kv.C @ x[4 + npos :])[0] + Kv.D[0, 0] * ev)
        return ep, ev, u

    def rhs(t, x):
        qm, w, q, wl = x[:4]
        ep, ev, u = parts(t, x)
        um = min(max(u, -L), L)
        Tl = p.K * (qm / p.Kr - q) + p.d * (w / p.Kr - wl)
        tau = st.load_step if t >= st.load_time else 0.0
        return np.concatenate(
            [
                [w, (um - p.fm * w - Tl / p.Kr) / p.Jm, wl, (-p.f * wl + Tl + tau) / p.Jl],
                Kp.A @ x[4 : 4 + npos] + Kp.B[:, 0] * ep,
                Kv.A @ x[4 + npos :] + Kv.B[:, 0] * ev,
            ]
        )

    events = [lambda t, x: parts(t, x)[2] - L, lambda t, x: parts(t, x)[2] + L]
    x0 = np.zeros(4 + npos + Kv.nstates)
    t_load = st.load_time if st.load_step else st.duration
    spans = [(0.0, t_load, t_eval <= t_load)]
    if t_load < st.duration:  # restart at the load step (a discontinuity of the RHS)
        spans.append((t_load, st.duration, t_eval > t_load))
    ys, ev_t = [], []
    for t0, t1, sel in spans:
        sol = solve_ivp(
            rhs, (t0, t1), x0, "DOP853", t_eval=t_eval[sel], events=events, rtol=1e-11, atol=1e-13
        )
        assert sol.success
        ys.append(sol.y)
        ev_t += [float(e) for ts in sol.t_events for e in ts]
        x0 = sol.y[:, -1]  # t_eval holds t_load (the simulator puts it on its grid)
    Y = np.hstack(ys)
    u = np.array([parts(t, x)[2] for t, x in zip(t_eval, Y.T, strict=True)])
    return Y, u, sorted(ev_t)


@pytest.mark.parametrize(
    "kw",
    [
        {"amplitude": 1.0},
        {"amplitude": 5.0, "load_step": -2000.0, "load_time": 0.3},
        {"amplitude": 60.0, "reference": "ramp", "duration": 0.3},
    ],
    ids=["step1", "step5-load", "ramp60"],
)
def test_saturated_response_matches_solve_ivp(ctrl, kw):
    st = SimulationSettings(**kw)
    res = simulate_nested(ctrl, st)
    L = st.torque_limit
    assert np.max(np.abs(res.torque)) <= L * (1 + 1e-12)
    assert res.max_abs_torque_command > L and len(res.switching_times) >= 2
    Y, u, ev = _ivp(ctrl, st, res.t)
    dq = np.max(np.abs(res.qm - Y[0])) / np.max(np.abs(res.qm))
    dl = np.max(np.abs(res.q - Y[2])) / np.max(np.abs(res.q))
    du = np.max(np.abs(res.torque_command - u)) / np.max(np.abs(u))
    print(
        f"{kw}: vs solve_ivp qm {dq:.2g}, q {dl:.2g}, torque command {du:.2g}; "
        f"max |command| {res.max_abs_torque_command:.4g} N m, {len(ev)} switchings, "
        f"{1000 * res.time_in_saturation:.4g} ms saturated"
    )
    assert dq <= IVP_RTOL and dl <= IVP_RTOL and du <= IVP_RTOL
    assert len(ev) == len(res.switching_times)
    assert_allclose(res.switching_times, ev, rtol=0, atol=IVP_EVENT_ATOL)


def test_discrete_saturated_torque_within_limit_and_near_continuous(ctrl):
    cont = simulate_nested(ctrl, SimulationSettings(amplitude=1.0))
    disc = simulate_nested(ctrl, SimulationSettings(amplitude=1.0, mode="discrete", fs=10000.0))
    assert np.max(np.abs(disc.torque)) <= 25.0
    assert_allclose(disc.time_in_saturation, cont.time_in_saturation, atol=2 / 10000.0)
    y = np.interp(disc.t, cont.t, cont.q)
    assert np.max(np.abs(disc.q - y)) <= 5e-3 * np.max(np.abs(cont.q))  # ~1/fs convergence


def test_switched_integrator_locates_analytic_switching():
    # x' = -x + u, u = sat(2 - 2x) at +-1, x(0) = 0: saturated until x = 1 - e^-t = 0.5
    M0 = np.array([[-3.0, 2.0], [0.0, 0.0]])
    M1 = np.array([[-1.0, 1.0], [0.0, 0.0]])
    M2 = np.array([[-1.0, -1.0], [0.0, 0.0]])
    sys = SaturatedSystem((M0, M1, M2), np.array([-2.0, 2.0]), 1.0)
    run = integrate_saturated(sys, np.array([0.0, 1.0]), np.linspace(0, 2, 101), np.eye(2))
    tr, ev, t_sat = run.trajectory, run.switchings, run.time_saturated
    assert_allclose(ev, [math.log(2.0)], rtol=1e-14)  # analytic: t = ln 2
    assert_allclose(t_sat, math.log(2.0), rtol=1e-14)
    t = tr.t[tr.t > ev[0]]
    exact = 2.0 / 3.0 - (2.0 / 3.0 - 0.5) * np.exp(-3.0 * (t - math.log(2.0)))
    assert_allclose(tr.outputs()[tr.t > ev[0], 0], exact, rtol=1e-13)


# --------------------------------------------------------------------------- (c) default design
@pytest.mark.slow
def test_default_design_link_settles_without_overshoot(design):
    # SPEC §6 (Fig. 4.20) claims: link output settles in ~0.06 s without overshoot.
    ctrl = controllers_from_design(design)
    small = simulate_nested(ctrl, SimulationSettings(amplitude=0.01))
    unit = simulate_nested(ctrl, SimulationSettings(amplitude=1.0))
    for label, r in (("0.01 rad (linear)", small), ("1 rad, 25 N m limit", unit)):
        m = r.link_metrics
        print(
            f"default design, step {label}: link overshoot {100 * m.overshoot:.3f} %, "
            f"rise {m.rise_time:.4g} s, settling 5 % {m.settling_times[0.05]:.4g} s, "
            f"2 % {m.settling_times[0.02]:.4g} s; max |um| {r.max_abs_torque:.4g} N m "
            f"(command {r.max_abs_torque_command:.4g})"
        )
    # linear: the design's link requirement (overshoot <= 1 %), settling well under 0.1 s
    assert small.link_metrics.overshoot <= 0.01
    assert small.link_metrics.settling_times[0.05] <= 0.1
    # unit step with the study's 25 N m: saturated, slower, still settles (stated bounds)
    assert unit.time_in_saturation > 0
    assert unit.link_metrics.overshoot <= 0.05
    assert unit.link_metrics.settling_times[0.05] <= 0.2


# --------------------------------------------------------------------------- (d) bad input
@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"torque_limit": -1.0}, r"simulation\.torque_limit: must be > 0"),
        ({"torque_limit": float("nan")}, r"simulation\.torque_limit"),
        ({"amplitude": float("nan")}, r"simulation\.amplitude: must be a number"),
        ({"amplitude": 0.0}, r"simulation\.amplitude: must be non-zero"),
        ({"mode": "hybrid"}, r"simulation\.mode: must be one of continuous, discrete"),
        ({"reference": "sine"}, r"simulation\.reference: must be one of step, ramp"),
        ({"method": "foh"}, r"simulation\.method: must be one of tustin, zoh"),
        ({"fs": 0.0}, r"simulation\.fs: must lie in \(0, 1e\+07\]"),
        ({"duration": -1.0}, r"simulation\.duration: must lie in \(0, 1000\]"),
        ({"load_time": 0.5}, r"simulation\.load_time: must lie in \[0, 0\.5\)"),
        ({"substeps": 0}, r"simulation\.substeps: must be an integer in \[1, 100\]"),
        ({"mode": "discrete", "fs": 1e6, "duration": 100.0}, r"simulation\.duration"),
    ],
)
def test_settings_bad_input(kw, match):
    with pytest.raises(InputError, match=match):
        SimulationSettings(**kw)


def test_fs_below_nyquist_of_controller_is_input_error(ctrl):
    with pytest.raises(
        InputError, match=r"simulation\.fs: position controller: 100 Hz is too slow"
    ):
        simulate_nested(ctrl, SimulationSettings(mode="discrete", fs=100.0))


def test_fs_too_low_for_the_sampled_loop_is_input_error():
    # the controllers pass the Nyquist guard (poles at 0) but the sampled loop is unstable
    st = SimulationSettings(amplitude=0.01, mode="discrete", fs=10.0, duration=3.0)
    with pytest.raises(InputError, match=r"simulation\.fs: 10 Hz is too low for the loop"):
        simulate_nested(_simple(), st)


def test_unstable_linear_loop_is_input_error():
    c = NestedControllers(
        load_parameter_set("comau_axis1"), LoopBlocks(Kt=1.0), zpk(0.5, [-1.0], [0.0]), -20.0
    )
    with pytest.raises(InputError, match="controllers: the linear nested loop is not internally"):
        simulate_nested(c)


def test_controller_must_be_continuous():
    with pytest.raises(InputError, match="Gc_v: must be a continuous-time"):
        NestedControllers(
            load_parameter_set("comau_axis1"),
            LoopBlocks(Kt=1.0),
            control.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], 0.001),
            20.0,
        )


def test_no_saturation_with_infinite_limit_is_linear(ctrl, nested):
    res = simulate_nested(ctrl, SimulationSettings(amplitude=1.0, torque_limit=math.inf))
    y = control.forced_response(nested.position.T, T=res.t, U=np.ones_like(res.t)).outputs
    assert np.max(np.abs(res.qm - y)) <= CONT_LINEAR_TOL
    assert res.time_in_saturation == 0.0 and res.max_abs_torque > 25.0
