"""Tests of flexjoint.robot_benchmark.simulate: exact stepping vs solve_ivp, linear
models vs flexjoint.models, the sampled loop, divergence and bad input."""

from __future__ import annotations

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import InputError
from flexjoint.models import fourmass_linear, gear_torque, load_parameter_set
from flexjoint.robot_benchmark.controllers import example_pid
from flexjoint.robot_benchmark.ivp import simulate_ivp
from flexjoint.robot_benchmark.scenario import make_scenario
from flexjoint.robot_benchmark.simulate import (
    closed_loop_discrete,
    continuous_plant,
    gear_segments,
    model_from_multipliers,
    nominal_model,
    simulate,
)

EXACT = 1e-12  # same piecewise-linear function, different evaluation
IVP_RTOL = 1e-9  # brief: exact integration vs solve_ivp at rtol 1e-9
FREQ_RTOL = 1e-8  # two realisations of the same transfer function


def test_gear_segments_reproduce_gear_torque():
    # reference: flexjoint.models.gear_torque (np.interp on the breakpoint table)
    for mult in ({}, {"k1": 1.3, "k1_low": 0.5, "k1_pos": 1.5}, {"k1_pos": 0.5}):
        p = model_from_multipliers(mult).params
        g = gear_segments(p)
        x = np.linspace(-0.3, 0.3, 2001)
        idx = [g.locate(v) for v in x]
        mine = g.slope[idx] * x + g.offset[idx]
        assert_allclose(mine, gear_torque(x, p), rtol=EXACT, atol=EXACT)
    assert len(gear_segments(load_parameter_set("benchmark_nominal")).lo) == 9


def test_continuous_plant_equals_fourmass_linear_at_k1_and_k1_low():
    # reference: flexjoint.models.fourmass_linear (balanced realisation of SPEC 2.1-2.4)
    p = load_parameter_set("benchmark_nominal")
    m = nominal_model()
    w = np.logspace(0, 3.5, 40)
    for k in (p.k1, p.k1_low):
        mine = continuous_plant(m, k).frequency_response(w).frdata
        ref = fourmass_linear(p, k1=k).frequency_response(w).frdata
        scale = np.abs(ref).max(axis=2, keepdims=True)  # per channel (3 decades of roll-off)
        assert_allclose(mine / scale, ref / scale, rtol=0, atol=FREQ_RTOL)


def test_linear_modes_match_benchmark_frequencies():
    # BENCHMARK.md: modes ~ 12.4, 19.1, 54.7 Hz (k1 high), 8.8, 14.4, 41.6 Hz (k1 low)
    m = nominal_model()
    for k, want in ((100.0, [12.4, 19.1, 54.7]), (100.0 / 6, [8.8, 14.4, 41.6])):
        ev = np.linalg.eigvals(continuous_plant(m, k).A)
        f = np.sort(np.abs(ev[ev.imag > 1e-6])) / (2 * np.pi)
        assert_allclose(f, want, rtol=0.01)  # printed to 3 digits


@pytest.mark.parametrize(
    "mult",
    [{}, {"Delay": 1.1, "k1": 1.15, "k1_low": 0.8, "k1_pos": 1.5, "Gain": 1.1}],
    ids=["nominal", "set1-model1-like"],
)
def test_exact_stepping_matches_solve_ivp_across_breakpoints(mult):
    # independent reference: solve_ivp (DOP853, rtol 1e-12) on the nonlinear model
    # with gear_torque, same ZOH loop; 0.3 s with the 5 N m tool pulse drives the
    # gear deflection through all four breakpoints on one side and back
    K = example_pid()
    m = model_from_multipliers(mult)
    sc = make_scenario(3, duration=0.3)
    mine = simulate(K, m, sc)
    ref = simulate_ivp(K, m, sc, rtol=1e-12, atol=1e-15)
    defl = ref.states[:, 0] - ref.states[:, 1]
    assert defl.min() < -1.05 * m.params.break_point  # crossed every breakpoint
    scale = np.abs(ref.states).max(axis=0)
    assert_allclose(mine.states / scale, ref.states / scale, rtol=0, atol=IVP_RTOL)
    assert_allclose(mine.u, ref.u, rtol=0, atol=IVP_RTOL * np.abs(ref.u).max())
    print("max relative state difference", (np.abs(mine.states - ref.states).max(0) / scale).max())


def test_discrete_plant_equals_zoh_sampling_with_one_sample_delay():
    # reference: control.sample_system (ZOH) of u -> qm times z^-1 (0.5 ms = 1 sample)
    m = nominal_model()
    G = continuous_plant(m)[0, 0]
    ref = control.sample_system(G, 0.5e-3, method="zoh") * control.tf([1], [1, 0], 0.5e-3)
    K = example_pid()
    cl_ref = control.feedback(control.series(K, ref), 1)
    cl = closed_loop_discrete(K, m)
    w = np.logspace(0, 3.5, 30)
    assert_allclose(cl.frequency_response(w).frdata, cl_ref.frequency_response(w).frdata, rtol=1e-7)


def test_simulation_is_deterministic_and_pid_is_stable_linearised():
    K = example_pid()
    sc = make_scenario(5, duration=2.0)
    a, b = simulate(K, nominal_model(), sc), simulate(K, nominal_model(), sc)
    assert np.array_equal(a.states, b.states) and np.array_equal(a.u, b.u)
    for k in (100.0, 100.0 / 6):
        assert np.abs(closed_loop_discrete(K, nominal_model(), k).poles()).max() < 1


def test_destabilising_controller_diverges_without_exception():
    # positive feedback with a large gain and no saturation: exponential runaway
    K = control.ss([], [], [], [[-50.0]], 0.5e-3)
    r = simulate(K, nominal_model(), make_scenario(0, duration=2.0), torque_limit=1e9)
    assert r.diverged
    assert np.isnan(r.z[-1])


def test_bad_input_names_the_field():
    sc = make_scenario(0, duration=0.01)
    with pytest.raises(InputError, match="^controller.dt:"):
        simulate(control.ss([], [], [], [[1.0]], 1e-3), nominal_model(), sc)
    with pytest.raises(InputError, match="^controller:"):
        simulate(control.ss([], [], [], [[1.0, 2.0]], 0.5e-3), nominal_model(), sc)
    with pytest.raises(InputError, match="^multipliers.kk:"):
        model_from_multipliers({"kk": 1.0})
    with pytest.raises(InputError, match="^multipliers.Jm:"):
        model_from_multipliers({"Jm": -1.0})


def test_physical_coordinate_fallback_matches_solve_ivp(monkeypatch):
    # force the ill-conditioned-basis fallback (identity basis, full 8x8 transition)
    import flexjoint.robot_benchmark.simulate as sim

    monkeypatch.setattr(sim, "_modal_basis", lambda A: (np.eye(8), [(0, 8)]))
    K, m = example_pid(), nominal_model()
    sc = make_scenario(1, duration=0.2)
    mine, ref = simulate(K, m, sc), simulate_ivp(K, m, sc, rtol=1e-12, atol=1e-15)
    scale = np.abs(ref.states).max(axis=0)
    assert_allclose(mine.states / scale, ref.states / scale, rtol=0, atol=IVP_RTOL)


# --- block stepping (flexjoint.robot_benchmark.blocksim) against the per-step loop ---

BLOCK_RTOL = 1e-9  # brief: same run, two evaluation orders of the same recursion


def _max_rel(a, b):
    """max |a - b| over the run relative to max |b| (NaN-free runs)."""
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.fixture(scope="module")
def hinf_controller():
    from flexjoint.robot_benchmark.hinf_design import design_benchmark_controller

    K = design_benchmark_controller().controller
    assert K.nstates == 14
    return K


@pytest.mark.parametrize(
    ("case", "duration", "limit"),
    [("pid", 12.0, 20.0), ("hinf", 8.0, 20.0), ("pid", 12.0, 6.0), ("hinf", 8.0, 5.0)],
    ids=["nominal-pid", "nominal-hinf-14-states", "pid-saturating", "hinf-saturating"],
)
def test_block_stepping_equals_per_step_loop(case, duration, limit, request):
    # reference: the per-step loop (method="step", the stepper before block
    # stepping, bitwise unchanged); 8-12 s cover the pulses and steps with
    # breakpoint crossings (and the first chirp) and, with limit < 20,
    # saturated stretches
    K = example_pid() if case == "pid" else request.getfixturevalue("hinf_controller")
    sc = make_scenario(0, duration=duration)
    ref = simulate(K, nominal_model(), sc, method="step", torque_limit=limit)
    got = simulate(K, nominal_model(), sc, method="block", torque_limit=limit)
    assert got.info["block_steps"] > 0.8 * sc.n_steps  # mostly blocks
    if limit < 20.0:
        assert np.sum(np.abs(ref.u) == limit) > 100  # the torque does saturate
    dz, du = _max_rel(got.z, ref.z), _max_rel(got.u, ref.u)
    print(case, limit, "max rel dz", dz, "du", du, got.info)
    assert dz < BLOCK_RTOL and du < 10 * BLOCK_RTOL  # u: noise-driven, 1e3 gain on qm
    scale = np.abs(ref.states).max(axis=0)
    assert_allclose(got.states / scale, ref.states / scale, rtol=0, atol=BLOCK_RTOL)


def test_block_stepping_fractional_delay_model_agrees_with_both_references(monkeypatch):
    # set 1 model 1: delay 0.55 ms (fractional), k1_pos 1.5. Two references:
    # the per-step loop in modal coordinates (the default reference) and the
    # same loop in physical coordinates (identity basis, independent rounding).
    # Over seconds the modal basis accumulates ~1e-9 (its rigid-body columns
    # are nearly parallel); the two physical-coordinate computations agree to
    # 1e-10.
    import flexjoint.robot_benchmark.simulate as sim
    from flexjoint.robot_benchmark.scoring import load_model_sets

    K = example_pid()
    m = model_from_multipliers(load_model_sets()["set1"][0])
    sc = make_scenario(0, duration=10.0)
    got = simulate(K, m, sc)
    assert got.info["delay_fraction_instant"] > 0
    modal = simulate(K, m, sc, method="step")
    monkeypatch.setattr(sim, "_modal_basis", lambda A: (np.eye(8), [(0, 8)]))
    sim._loop_function.cache_clear()
    phys = simulate(K, m, sc, method="step")
    sim._loop_function.cache_clear()
    d_phys, d_modal = _max_rel(got.z, phys.z), _max_rel(got.z, modal.z)
    print("max rel dz vs physical-step", d_phys, "vs modal-step", d_modal)
    assert d_phys < BLOCK_RTOL
    assert d_modal < 10 * BLOCK_RTOL
    assert _max_rel(modal.z, phys.z) < 10 * BLOCK_RTOL


def test_block_states_equal_direct_recursion():
    # independent: s_{k+1} = A s_k + F^T Z_k stepped one by one
    from flexjoint.robot_benchmark.blocksim import CHUNK, _chunk_constants, _SegLoop, block_states

    rng = np.random.default_rng(4)
    ns = 7
    A = rng.standard_normal((ns, ns))
    A *= 0.98 / np.abs(np.linalg.eigvals(A)).max()
    F = rng.standard_normal((6, ns))
    L = _SegLoop(-1.0, 1.0, *_chunk_constants(A, F), np.zeros((ns, 3)), np.zeros(6))
    for w in (CHUNK, 5 * CHUNK, 64 * CHUNK):
        Z = rng.standard_normal((w, 6))
        s0 = rng.standard_normal(ns)
        want, s = [], s0
        for k in range(w):
            s = A @ s + Z[k] @ F
            want.append(s)
        want = np.array(want)
        assert_allclose(block_states(L, s0, Z), want, rtol=0, atol=1e-12 * np.abs(want).max())


def test_block_stepping_is_deterministic_with_fractional_delay_and_saturation(hinf_controller):
    m = model_from_multipliers({"Delay": 1.1, "k1_pos": 0.5})
    sc = make_scenario(2, duration=3.0)
    a = simulate(hinf_controller, m, sc, torque_limit=5.0)
    b = simulate(hinf_controller, m, sc, torque_limit=5.0)
    assert np.sum(np.abs(a.u) == 5.0) > 0
    assert np.array_equal(a.states, b.states) and np.array_equal(a.u, b.u)


@pytest.mark.parametrize(
    ("controller", "mult", "duration"),
    [
        ("pid", {"Delay": 0.0}, 3.0),  # no delay: the noise enters u directly
        ("pid", {"Delay": 2.5, "Gain": 1.5}, 3.0),  # 2.5 samples: fractional, 3-sample line
        ("static", {}, 3.0),  # controller without states
        ("static", {"Delay": 0.0}, 1.0),
        ("pid", {}, 0.0065),  # 13 steps: shorter than one block, not whole chunks
    ],
    ids=["delay-0", "delay-2.5-samples", "static-gain", "static-gain-delay-0", "13-steps"],
)
def test_block_stepping_equals_per_step_loop_in_corner_cases(controller, mult, duration):
    # reference: the per-step loop (method="step")
    K = example_pid() if controller == "pid" else control.ss([], [], [], [[5.0]], 0.5e-3)
    m = model_from_multipliers(mult)
    sc = make_scenario(1, duration=duration)
    ref = simulate(K, m, sc, method="step")
    got = simulate(K, m, sc)
    assert not got.diverged and got.info["block_steps"] + got.info["loop_steps"] == sc.n_steps
    assert _max_rel(got.z, ref.z) < BLOCK_RTOL
    assert _max_rel(got.u, ref.u) < 10 * BLOCK_RTOL


def test_block_stepping_diverges_at_the_same_step_as_the_per_step_loop():
    # positive feedback, no saturation (as above): both engines cut the run at
    # the step whose deflection crosses 1e3 rad
    K = control.ss([], [], [], [[-50.0]], 0.5e-3)
    sc = make_scenario(0, duration=0.5)
    ref = simulate(K, nominal_model(), sc, torque_limit=1e9, method="step")
    got = simulate(K, nominal_model(), sc, torque_limit=1e9)
    assert ref.diverged and got.diverged
    cut = np.flatnonzero(np.isnan(ref.z))[0]
    assert np.flatnonzero(np.isnan(got.z))[0] == cut
    assert _max_rel(got.z[:cut], ref.z[:cut]) < BLOCK_RTOL


def test_unknown_method_names_the_field():
    with pytest.raises(InputError, match="^method:"):
        simulate(example_pid(), nominal_model(), make_scenario(0, duration=0.01), method="rk4")


@pytest.mark.slow
@pytest.mark.parametrize("case", ["pid", "hinf"])
def test_block_stepping_equals_per_step_loop_over_the_whole_scenario(case, request):
    # the whole 55 s run of the benchmark's nominal model (reference: per-step loop)
    K = example_pid() if case == "pid" else request.getfixturevalue("hinf_controller")
    sc = make_scenario(0)
    ref = simulate(K, nominal_model(), sc, method="step")
    got = simulate(K, nominal_model(), sc)
    dz, du = _max_rel(got.z, ref.z), _max_rel(got.u, ref.u)
    print(case, "55 s: max rel dz", dz, "du", du, got.info)
    assert dz < BLOCK_RTOL and du < 10 * BLOCK_RTOL


def test_single_blas_thread_restores_the_thread_counts():
    from flexjoint.robot_benchmark._threads import _controls, single_blas_thread

    if not _controls():
        pytest.skip("no bundled OpenBLAS found: nothing to set")
    before = [get() for get, _ in _controls()]
    with single_blas_thread():
        assert all(get() == 1 for get, _ in _controls())
    assert [get() for get, _ in _controls()] == before


def test_single_blas_thread_from_overlapping_threads_restores_the_counts():
    # two threads whose bodies overlap: the first exit must not restore while the
    # other still runs, the last exit restores the original counts (review)
    import threading

    from flexjoint.robot_benchmark._threads import _controls, single_blas_thread

    if not _controls():
        pytest.skip("no bundled OpenBLAS found: nothing to set")
    before = [get() for get, _ in _controls()]
    inside, release, seen = threading.Barrier(2), threading.Event(), []

    def first():
        with single_blas_thread():
            inside.wait()
            release.wait()

    def second():
        with single_blas_thread():
            inside.wait()
        seen.append([get() for get, _ in _controls()])  # first still inside
        release.set()

    ts = [threading.Thread(target=f) for f in (first, second)]
    for t in ts:
        t.start()
    for t in ts:
        t.join(10)
    assert seen and all(n == 1 for n in seen[0])
    assert [get() for get, _ in _controls()] == before


# --------------------------------------------------------------------------- anti-windup
def test_antiwindup_engines_agree_and_act_only_when_saturated():
    from flexjoint.simulate.antiwindup import back_calculation_gain

    K = example_pid()
    g, _ = back_calculation_gain(K.A, K.B, K.C, K.D, tracking_time=0.05, dt=float(K.dt))
    sc = make_scenario(0, duration=2.0)
    m = nominal_model()
    plain20 = simulate(K, m, sc)
    aw20 = simulate(K, m, sc, antiwindup=g)
    assert np.max(np.abs(plain20.u)) < 20.0  # never saturated: identical runs
    assert_allclose(aw20.z, plain20.z, rtol=0, atol=0)
    limit = 4.0  # the 5 N m tool pulse saturates this
    block = simulate(K, m, sc, torque_limit=limit, antiwindup=g)
    # reference: the per-step loop (the simulator's reference engine) with the same gain
    step = simulate(K, m, sc, torque_limit=limit, method="step", antiwindup=g)
    plain = simulate(K, m, sc, torque_limit=limit)
    assert np.mean(np.abs(block.u) >= limit) > 0.01
    # block engine vs per-step loop with the gain: round-off over the run
    assert_allclose(block.z, step.z, rtol=0, atol=1e-8 * np.max(np.abs(step.z)))
    assert np.max(np.abs(block.z - plain.z)) > 1e-3  # the gain acts while saturated
    with pytest.raises(InputError, match="^antiwindup: must be 2 finite numbers"):
        simulate(K, m, sc, antiwindup=np.zeros(3))
