"""The report's curves (flexjoint.autodesign.report_data) against independent
computations: S, T and K S of both loops from a python-control interconnection of the
motor-link model (4.1)-(4.2) written out here, the load-step recovery against the
engine that judged the design, the saturated step's torque against the limit."""

import math
from dataclasses import replace

import control
import numpy as np
import pytest

from flexjoint.autodesign import job
from flexjoint.autodesign.evaluate import evaluate_controllers
from flexjoint.autodesign.report_data import FIGURE_OMEGA, loop_responses, report_data
from flexjoint.autodesign.search import Candidate, SearchResult, objective, start_point, synthesize
from flexjoint.autodesign.spec import default_autodesign


def _result(spec, n_check=3):
    theta = start_point(spec)
    v, p, cfg = synthesize(spec, theta)
    full = job.check_set(spec, n_check)
    Kv, Kp = v.controller.to_ss(), p.controller.to_ss()
    wc = evaluate_controllers(full, Kv, Kp, cfg.blocks)
    viol, binding, worst = objective(spec, wc)
    c = Candidate(0, theta, v.synthesis.gamma, p.synthesis.gamma, worst, viol, binding)
    res = SearchResult((c,), c, v, p, cfg, 1, 0.0, 0, "test", extra={"cpu_seconds": 0.0})
    d = job._nested(spec, res)
    return job.AutodesignResult(res, d, wc, viol, binding, worst, {}, "test", None, full)


@pytest.fixture(scope="module")
def result():
    full = default_autodesign()
    # two box rows (4 corners) keep the fixture fast; the curves' code paths are the same
    spec = replace(full, box={k: full.box[k] for k in ("Kt", "Kr")})
    r = _result(spec)
    return spec, r, report_data(spec, r)


def _independent_loops(p, kt, Kv, Kp, w):
    """S_v, S_p, T_p, Kp S_p at w: (4.1)-(4.2) by hand, loops by control.feedback."""
    Jm, Jl, fm, f, K, Kr, d = p.Jm, p.Jl, p.fm, p.f, p.K, p.Kr, p.d
    A = [
        [0, 1, 0, 0],
        [-K / (Kr**2 * Jm), -(fm + d / Kr**2) / Jm, K / (Kr * Jm), d / (Kr * Jm)],
        [0, 0, 0, 1],
        [K / (Kr * Jl), d / (Kr * Jl), -K / Jl, -(f + d) / Jl],
    ]
    Gw = control.ss(A, [[0], [1 / Jm], [0], [0]], [[0, 1, 0, 0]], 0)  # torque -> qm'
    one = control.ss([], [], [], [[1.0]])
    Lv = control.series(control.ss(Kv), control.ss([], [], [], [[kt]]), Gw)  # Gs Gf = 1 (Kd = 1)
    Sv = control.feedback(one, Lv)
    Tv_ref = control.feedback(Lv, 1)  # speed reference -> qm' (Gr = 1)
    Lp = control.series(control.ss(Kp), Tv_ref, control.tf([1], [1, 0]))
    Sp = control.feedback(one, Lp)
    Tp = control.feedback(Lp, 1)
    KSp = control.series(Sp, control.ss(Kp))
    return {k: complex(np.asarray(s(1j * w)).reshape(-1)[0])
            for k, s in (("S_velocity", Sv), ("S_position", Sp), ("T_position", Tp),
                         ("KS_position", KSp))}  # fmt: skip


def test_loop_curves_agree_with_python_control_at_one_frequency(result):
    spec, r, data = result
    k = int(np.argmin(np.abs(FIGURE_OMEGA - 10.0)))  # near the position crossover
    w = float(FIGURE_OMEGA[k])
    Kv, Kp = r.design.velocity.controller.to_ss(), r.design.position.controller.to_ss()
    ref = _independent_loops(spec.params, spec.kt, Kv, Kp, w)
    # python-control evaluates the state-space loops; the data come from closed forms:
    # both exact up to rounding
    cases = (("velocity", "S", "S_velocity"), ("position", "S", "S_position"),
             ("position", "T", "T_position"), ("position", "KS", "KS_position"))  # fmt: skip
    for loop, key, name in cases:
        got = data.loops[loop]["curves"][key]["nominal"][k]
        np.testing.assert_allclose(got, abs(ref[name]), rtol=1e-7, atol=0)


def test_worst_plant_has_the_largest_sensitivity_peak(result):
    spec, r, data = result
    for loop in ("velocity", "position"):
        lp = data.loops[loop]
        env = lp["curves"]["S"][next(k for k in lp["curves"]["S"] if k.startswith("envelope"))]
        np.testing.assert_allclose(lp["peaks"][lp["worst"]], env.max(), rtol=1e-12)
        # the weights' bounds: |W2|^-1 = Tp0 on T (a constant weight)
        b = lp["bounds"]["T"]["|W2|^-1"]
        np.testing.assert_allclose(b, b[0], rtol=1e-12)


def test_load_curves_match_the_engine_that_judged_them(result):
    spec, r, data = result
    i = int(np.argmax(r.check.load_recovery))
    lab = next(k for k in data.load if "load recovery" in k)
    assert r.check.labels[i] in lab
    # same engine and grids: the recovery and the peak agree to rounding
    np.testing.assert_allclose(data.load[lab]["recovery"], r.check.load_recovery[i], rtol=1e-9)
    np.testing.assert_allclose(data.load[lab]["peak"], r.check.load_peak_motor[i], rtol=1e-9)


def test_rated_steps_respect_the_torque_limit(result):
    spec, r, data = result
    assert data.steps
    for s in data.steps.values():
        assert s["max_abs_torque"] <= spec.torque_limit * (1 + 1e-12)
        # the sampled torque peaks at (or just below) the exact peak between samples
        assert 0.99 * s["max_abs_torque"] <= np.abs(s["torque"]).max() <= s["max_abs_torque"]
        assert s["qm"][-1] == pytest.approx(1.0, abs=0.05)  # the step is reached


def test_loop_responses_complementary():
    spec = default_autodesign()
    ps = job.check_set(spec, 2)
    r = loop_responses(ps, control.tf([0.5, 5.0], [1.0, 0.0]), control.tf(20.0, 1.0),
                       job.LoopBlocks(Kt=1.0), FIGURE_OMEGA[::40])  # fmt: skip
    for loop in ("velocity", "position"):
        np.testing.assert_allclose(r[f"S_{loop}"] + r[f"T_{loop}"], 1.0, rtol=0, atol=1e-9)
    assert math.isfinite(float(np.abs(r["Lp"]).max()))
