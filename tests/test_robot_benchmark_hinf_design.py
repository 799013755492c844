"""Tests of flexjoint.robot_benchmark.hinf_design: the H-infinity loop-shaping
benchmark controller is designed, verified and scored (nothing hard-coded)."""

from __future__ import annotations

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import InputError
from flexjoint.robot_benchmark.hinf_design import (
    design_benchmark_controller,
    loop_shaping_plant,
    shaping_weight,
    tool_loop_shaping_plant,
)
from flexjoint.robot_benchmark.scoring import load_model_sets, run_benchmark
from flexjoint.robot_benchmark.simulate import (
    closed_loop_discrete,
    model_from_multipliers,
    nominal_model,
)
from flexjoint.synthesis import closed_loop

TS = 0.5e-3
#: the example PID's total from the independent reference implementation
#: (docs/robot-benchmark.md, "Example PID and independent reference figures")
PID_TOTAL = 182.70
RTOL_W = 1e-9  # same rational function evaluated two ways


@pytest.fixture(scope="module")
def design():
    return design_benchmark_controller()


def test_shaping_weight_is_the_continuous_pid():
    # W1 = KP + KI/(s+eps) + KD s/(tau s + 1), tau = -Ts/ln(0.5) (BENCHMARK.md PID, FF = 0.5)
    tau = -TS / np.log(0.5)
    s = 1j * np.logspace(-1, 4, 7)
    ref = 12.0 + 30.0 / (s + 1e-3) + 1.2 * s / (tau * s + 1)
    W1 = shaping_weight()
    got = np.array([complex(np.squeeze(W1(si))) for si in s])
    assert_allclose(got, ref, rtol=RTOL_W)


def test_loop_shaping_plant_channels_are_the_four_blocks():
    # independent: Fl(P, K) for static K = k on Gs = 1/(s+1) is [K; 1] (1 - Gs K)^-1 [Gs, 1]
    Gs = control.ss(control.tf([1.0], [1.0, 1.0]))
    k = -0.5
    cl = closed_loop(loop_shaping_plant(Gs), control.ss([], [], [], [[k]]))
    s = 2.0j
    g = 1.0 / (s + 1.0)
    ref = np.array([[k * g, k], [g, 1.0]]) / (1.0 - g * k)
    assert_allclose(np.squeeze(cl(s)), ref, rtol=RTOL_W)


def test_tool_loop_shaping_plant_channels_follow_the_model():
    # independent: the open-loop channels from python-control's series/feedback of the
    # four-mass model's own transfer functions (u, v -> qm, z), the weight and the delay
    from flexjoint.models import fourmass_linear, load_parameter_set

    G = fourmass_linear(load_parameter_set("benchmark_nominal"))
    W1 = shaping_weight(1.3)
    num, den = control.pade(0.75e-3, 2)
    Pd = control.ss(control.tf(num, den))
    rho = 0.2
    P = tool_loop_shaping_plant(W1, G, Pd, rho).P
    s = 30.0j
    Gs = complex(np.squeeze((Pd * G[0, 0] * W1)(s)))
    ref = {  # (output, input): [u, y, rho z, y] x [w1, w2, w3, u]
        (1, 0): Gs,
        (1, 1): 1.0,
        (1, 2): complex(np.squeeze((Pd * G[0, 2])(s))),
        (2, 0): rho * complex(np.squeeze((G[1, 0] * W1)(s))),
        (2, 2): rho * complex(np.squeeze(G[1, 2](s))),
        (0, 3): 1.0,
        (3, 3): Gs,
    }
    H = np.asarray(P(s)).reshape(4, 4)
    for (i, j), v in ref.items():
        assert_allclose(H[i, j], v, rtol=RTOL_W * 1e3)  # 1e-6: two realisations of 12 states
    with pytest.raises(InputError, match="^tool_weight"):
        tool_loop_shaping_plant(W1, G, Pd, 0.0)


def test_design_is_verified_discrete_and_of_stated_order(design):
    K, rep = design.controller, design
    assert K.dt == TS
    assert rep.order == K.nstates == 14
    # the central controller is built at relax * gamma_opt (hinfsyn, relax = 1.05)
    assert rep.gamma_opt <= rep.gamma <= 1.05 * rep.gamma_opt * (1 + 1e-6)
    assert rep.nyquist_ratio < 1.0


def test_design_every_benchmark_loop_is_linearly_stable(design):
    # the linearised sampled loops the scoring checks (scoring.stability), all 23 models
    K = design.controller
    sets = load_model_sets()
    models = [
        nominal_model(),
        model_from_multipliers({"Gain": 2.5}),
        model_from_multipliers({"Delay": 4.0}),
    ] + [model_from_multipliers(m) for g in ("set1", "set2") for m in sets[g]]
    for m in models:
        for k in (m.params.k1, m.params.k1_low):
            radius = float(np.max(np.abs(closed_loop_discrete(K, m, k).poles())))
            assert radius < 1.0, (m.name, k, radius)


def test_design_undamped_model_is_not_robust():
    # the reason for damping_factor (module docstring): with the true damping
    # some model-set loop goes unstable
    K = design_benchmark_controller(damping_factor=1.0).controller
    sets = load_model_sets()
    radii = [
        float(np.max(np.abs(closed_loop_discrete(K, model_from_multipliers(m), None).poles())))
        for m in sets["set1"]
    ]
    assert max(radii) > 1.0


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"k1_factor": 0.1}, "k1_factor"),
        ({"damping_factor": 0.5}, "damping_factor"),
        ({"delay": -1e-3}, "delay"),
        ({"pade_order": 0}, "pade_order"),
        ({"method": "euler"}, "method"),
        ({"gain": 0.0}, "gain"),
    ],
)
def test_design_bad_input_raises(kw, field):
    with pytest.raises(InputError, match=field):
        design_benchmark_controller(**kw)


@pytest.mark.slow
def test_design_meets_requirements_and_beats_pid(design):
    K = design.controller
    r = run_benchmark(K)
    worst_ts = {g: max(v.measures[f"Ts{i}"] for i in range(1, 5)) for g, v in r.groups.items()}
    noise = {g: v.measures["torque_noise"] for g, v in r.groups.items()}
    print({g: v.K for g, v in r.groups.items()}, "total", r.total, f"{r.seconds:.1f} s")
    print("worst Ts", worst_ts, "torque noise", noise)
    assert r.passed, r.misses
    assert r.total < PID_TOTAL
