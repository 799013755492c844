"""End-to-end test of the autodesign job, checked from the written files by an
independent computation (python-control interconnection and simulation; no
autodesign code), and determinism of the search."""

import json
import math
from dataclasses import replace

import control
import numpy as np
import pytest

from flexjoint.autodesign.job import autodesign, check_set, write_autodesign
from flexjoint.autodesign.search import objective
from flexjoint.autodesign.spec import default_autodesign
from flexjoint.controller_file import read_controller_file


def _independent_step(p, kt, Kv, Kp):
    """Motor-angle step overshoot and 10-90 % rise time of the nested loop, built
    from (4.1)-(4.2) here."""
    Jm, Jl, fm, f, K, Kr, d = p.Jm, p.Jl, p.fm, p.f, p.K, p.Kr, p.d
    A = [
        [0, 1, 0, 0],
        [-K / (Kr**2 * Jm), -(fm + d / Kr**2) / Jm, K / (Kr * Jm), d / (Kr * Jm)],
        [0, 0, 0, 1],
        [K / (Kr * Jl), d / (Kr * Jl), -K / Jl, -(f + d) / Jl],
    ]
    G = control.ss(A, [[0], [1 / Jm], [0], [0]], [[1, 0, 0, 0], [0, 1, 0, 0]], 0,
                   inputs="u", outputs=["qm", "w"], name="G")  # fmt: skip
    cv = control.ss(Kv, inputs="ev", outputs="uc", name="Kv")
    cp = control.ss(Kp, inputs="ep", outputs="rv", name="Kp")
    act = control.ss([], [], [], [[kt]], inputs="uc", outputs="u", name="Kt")
    s1 = control.summing_junction(["r", "-qm"], "ep", name="s1")
    s2 = control.summing_junction(["rv", "-w"], "ev", name="s2")
    T = control.interconnect([G, cv, cp, act, s1, s2], inplist="r", outlist="qm")
    if np.linalg.eigvals(T.A).real.max() >= 0:
        return math.inf, math.inf
    # python-control's own simulation: 1 ms to 3 s, then 0.2 s steps to 300 s (slow tails)
    t1 = np.linspace(0.0, 3.0, 3001)
    r1 = control.forced_response(T, t1, np.ones_like(t1), return_x=True)
    t2 = np.linspace(3.0, 300.0, 1486)
    r2 = control.forced_response(T, t2, np.ones_like(t2), X0=r1.states[:, -1])
    y = np.concatenate([r1.outputs, r2.outputs])
    tr = np.interp(0.9, y[:3001], t1) - np.interp(0.1, y[:3001], t1)  # monotone start
    return max(float(y.max()) - 1.0, 0.0), float(tr)


@pytest.mark.slow
def test_written_controller_checked_independently(tmp_path):
    spec = default_autodesign()  # the built-in problem
    r = autodesign(spec, seed=0)
    write_autodesign(spec, r, tmp_path)
    rec = json.loads((tmp_path / "autodesign.json").read_text())
    cf = read_controller_file(tmp_path / "controller.json")
    Kv, Kp = cf.velocity.zpk.to_ss(), cf.position.zpk.to_ss()
    ps = check_set(spec)  # every box corner at 3 inertias + 200 log-spaced inertias
    assert len(ps) >= 200 + 3 * 64
    res = [_independent_step(p, kt, Kv, Kp) for p, kt in zip(ps.params, ps.kt, strict=True)]
    worst = max(r[0] for r in res)
    worst_tr = max(r[1] for r in res)
    # the job's claim must agree with the independent simulation (2 % rel.: both grids)
    np.testing.assert_allclose(rec["worst"]["overshoot"]["value"], worst, rtol=2e-2, atol=2e-5)
    np.testing.assert_allclose(rec["worst"]["rise_time"]["value"], worst_tr, rtol=1e-2)
    independent_met = worst <= spec.overshoot_max and worst_tr <= spec.rise_time_max
    assert not (rec["met"] and not independent_met)
    if not rec["met"]:
        assert rec["statement"].startswith("INFEASIBLE") and rec["binding"]


@pytest.mark.slow
def test_same_seed_same_controller_bytes(tmp_path):
    spec = replace(default_autodesign(), max_runs=1)
    out = []
    for k in range(2):
        r = autodesign(spec, seed=3)
        write_autodesign(spec, r, tmp_path / str(k))
        out.append((tmp_path / str(k) / "controller.json").read_bytes())
    assert out[0] == out[1]


def test_objective_names_binding_spec():
    from flexjoint.autodesign.evaluate import WorstCase

    a = np.array([0.1])
    z = 0 * a
    wc = WorstCase(("p",), np.array([True]), -a, 0.02 + z, a, z, a, z, 1e-4 + z, 1e-4 + z, a)
    v, binding, worst = objective(default_autodesign(), wc)
    # overshoot 2 % against 0.5 %: (0.02 - 0.005) / 0.005 = 3
    assert binding == "overshoot"
    np.testing.assert_allclose(v, 3.0, rtol=1e-12)


def test_statement_of_a_torque_infeasible_rise_time_names_spec_and_torque():
    from flexjoint.autodesign.job import _statement
    from flexjoint.autodesign.spec import load_autodesign

    spec = load_autodesign(None, ["position.requirements.rise_time_max=0.005"])
    text = _statement(spec, 15.0, "rise_time", {"rise_time": (0.08, "Jl=939")})
    assert text.startswith("INFEASIBLE: binding spec rise_time")
    assert "needs about 341 N m" in text and "the limit is 25 N m" in text
    # a feasible bound is still quoted, as the fastest rise time the limit allows
    ok = _statement(default_autodesign(), 0.5, "overshoot", {"overshoot": (0.0075, "Jl=1")})
    assert "binding spec of the closest result" in ok and "about 0.0185 s" in ok


def test_objective_judges_margins_as_floors():
    from flexjoint.autodesign.evaluate import WorstCase

    a = np.array([0.1, 0.1])
    z = 0 * a
    wc = WorstCase(
        ("p", "q"), np.array([True, True]), -a, z, a, z, a, z, 1e-4 + z, 1e-4 + z, a,
        velocity_pm=np.array([60.0, 50.0]), velocity_gm_db=np.array([20.0, np.inf]),
        position_pm=np.array([60.0, 30.0]), position_gm_db=20 + z,
        noise_position=100 + z, noise_velocity=50 + z,
    )  # fmt: skip
    v, binding, worst = objective(default_autodesign(), wc)
    # position phase margin 30 deg against a 45 deg floor: (45 - 30) / 45 = 1/3, at plant q
    assert binding == "position_phase_margin" and worst[binding] == (30.0, "q")
    np.testing.assert_allclose(v, 1.0 / 3.0, rtol=1e-12)
    assert worst["velocity_gain_margin"] == (20.0, "p")  # inf: no phase crossover at q
