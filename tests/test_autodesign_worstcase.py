"""The worst-case search hook (flexjoint.autodesign.worstcase): the per-plant violation
agrees with the scalar rule, joined metrics keep their rows, and a search on a real
design evaluates the box's corners first, never ends below them, and reports a point
whose violation an independent re-evaluation confirms."""

import math
from dataclasses import replace

import numpy as np
import pytest

from flexjoint.autodesign.evaluate import WorstCase, evaluate_controllers, plant_set
from flexjoint.autodesign.search import objective, relative_violation, start_point, synthesize
from flexjoint.autodesign.spec import default_autodesign
from flexjoint.autodesign.worstcase import (
    join_worst_cases,
    plant_violations,
    search_worst_case,
    spec_worst,
    with_search,
)


def _wc(n, rng, **kw):
    a = {k: rng.uniform(0.0, 0.3, n) for k in ("overshoot", "rise_time", "link_overshoot")}
    base = dict(
        labels=tuple(f"p{i}" for i in range(n)),
        stable=np.ones(n, bool),
        slowest_pole=-np.ones(n),
        overshoot=a["overshoot"] / 20,
        rise_time=a["rise_time"],
        link_overshoot=a["link_overshoot"] / 20,
        peak_torque_unit=rng.uniform(10, 300, n),
        ramp_error_unit=rng.uniform(0, 2e-4, n),
        load_peak_motor=rng.uniform(0, 2e-3, n),
        load_peak_link=np.zeros(n),
        load_recovery=rng.uniform(0.1, 2.0, n),
        velocity_pm=rng.uniform(30, 60, n),
        velocity_gm_db=np.where(rng.uniform(size=n) < 0.3, np.inf, rng.uniform(3, 20, n)),
        position_pm=rng.uniform(30, 90, n),
        position_gm_db=rng.uniform(3, 40, n),
        noise_position=rng.uniform(50, 400, n),
        noise_velocity=rng.uniform(5, 200, n),
    )
    base.update(kw)
    return WorstCase(**base)


def test_plant_violations_agree_with_relative_violation_per_plant():
    spec = default_autodesign()
    rng = np.random.default_rng(4)
    wc = _wc(40, rng)
    v = plant_violations(spec, wc)
    for i in range(40):
        one = _wc(1, rng, **{k: np.asarray(getattr(wc, k))[i : i + 1] for k in (
            "overshoot", "rise_time", "link_overshoot", "peak_torque_unit", "ramp_error_unit",
            "load_peak_motor", "load_recovery", "velocity_pm", "velocity_gm_db", "position_pm",
            "position_gm_db", "noise_position", "noise_velocity")})  # fmt: skip
        # the scalar objective of the search on the single plant is the reference
        ref, _b, _w = objective(spec, one)
        np.testing.assert_allclose(v[i], ref, rtol=1e-12, atol=0)
    assert np.isclose(v.max(), objective(spec, wc)[0], rtol=1e-12, atol=0)


def test_plant_violations_unstable_is_nan_and_inf_floor_is_no_violation():
    spec = default_autodesign()
    wc = _wc(2, np.random.default_rng(0), stable=np.array([True, False]))
    v = plant_violations(spec, wc)
    assert not math.isnan(v[0]) and math.isnan(v[1])
    assert relative_violation("velocity_gain_margin", math.inf, 6.0) == -1.0


def test_join_and_with_search_append_rows_and_the_objective_sees_them():
    spec = default_autodesign()
    rng = np.random.default_rng(1)
    check = _wc(3, rng, rise_time=np.array([0.10, 0.12, 0.11]))
    extra = _wc(2, rng, rise_time=np.array([0.13, 0.25]), labels=("search: a", "search: b"))
    j = join_worst_cases(check, extra)
    assert j.labels == check.labels + extra.labels
    np.testing.assert_array_equal(j.rise_time, [0.10, 0.12, 0.11, 0.13, 0.25])
    assert spec_worst(spec, j)["rise_time"] == (0.25, "search: b")
    assert objective(spec, j)[2]["rise_time"] == (0.25, "search: b")


@pytest.fixture(scope="module")
def design():
    spec = default_autodesign()
    v, p, cfg = synthesize(spec, start_point(spec))
    return spec, v.controller.to_ss(), p.controller.to_ss(), cfg.blocks


def test_search_starts_at_the_corners_and_its_point_is_confirmed(design):
    spec, Kv, Kp, blocks = design
    r = search_worst_case(spec, Kv, Kp, blocks, starts=1, max_iter=2)
    k = len(spec.box) + 1  # the box and the inertia
    assert r.corners == 2**k and r.evaluations == len(r.plants) == len(r.metrics.labels)
    v = plant_violations(spec, r.metrics)
    # the compass search only moves to worse points: its end is not below the corners'
    assert r.value >= np.nanmax(v[: r.corners]) - 1e-12
    np.testing.assert_allclose(r.value, np.nanmax(v), rtol=1e-12)
    assert spec.jl_min - 1e-9 <= r.point["Jl"] <= spec.jl_max + 1e-9
    # independent re-evaluation at the reported point (a fresh plant set, no search)
    p = spec.params.replace(**{n: r.point[n] for n in ("Jm", "Kr", "d", "fm", "f", "Jl")})
    ps = plant_set(p, r.point["Kt"], [r.point["Jl"]])
    again = plant_violations(spec, evaluate_controllers(ps, Kv, Kp, blocks))
    np.testing.assert_allclose(again[0], r.value, rtol=1e-9, atol=1e-12)  # same engine
    summary = r.summary(spec)
    assert summary["evaluations"] == r.evaluations and set(summary["worst"]) == set(spec.limits())


def test_search_inertia_coordinate_is_logarithmic(design):
    spec, Kv, Kp, blocks = design
    small = replace(spec, box={})
    r = search_worst_case(small, Kv, Kp, blocks, starts=1, max_iter=1)
    jl = np.array([p.Jl for p in r.plants.params])
    # corners at the ends, the centre at the geometric (not arithmetic) middle
    mid = math.sqrt(spec.jl_min * spec.jl_max)
    np.testing.assert_allclose(jl[:3], [spec.jl_min, spec.jl_max, mid], rtol=1e-12)


def test_with_search_none_is_the_check_set():
    wc = _wc(1, np.random.default_rng(0))
    assert with_search(None, wc, None) == (None, wc)


def _independent_rise_time(p, kt, Kv, Kp):
    """10-90 % rise time of the motor-angle step, (4.1)-(4.2) written out here and
    closed with python-control's interconnect (no flexjoint code)."""
    import control

    Jm, Jl, fm, f, K, Kr, d = p.Jm, p.Jl, p.fm, p.f, p.K, p.Kr, p.d
    A = [
        [0, 1, 0, 0],
        [-K / (Kr**2 * Jm), -(fm + d / Kr**2) / Jm, K / (Kr * Jm), d / (Kr * Jm)],
        [0, 0, 0, 1],
        [K / (Kr * Jl), d / (Kr * Jl), -K / Jl, -(f + d) / Jl],
    ]
    G = control.ss(A, [[0], [1 / Jm], [0], [0]], [[1, 0, 0, 0], [0, 1, 0, 0]], 0,
                   inputs="u", outputs=["qm", "w"], name="G")  # fmt: skip
    parts = [
        G,
        control.ss(Kv, inputs="ev", outputs="uc", name="Kv"),
        control.ss(Kp, inputs="ep", outputs="rv", name="Kp"),
        control.ss([], [], [], [[kt]], inputs="uc", outputs="u", name="Kt"),
        control.summing_junction(["r", "-qm"], "ep", name="s1"),
        control.summing_junction(["rv", "-w"], "ev", name="s2"),
    ]
    T = control.interconnect(parts, inplist="r", outlist="qm")
    t = np.linspace(0.0, 1.0, 20001)
    y = control.forced_response(T, t, np.ones_like(t)).outputs
    return float(np.interp(0.9, y, t) - np.interp(0.1, y, t))  # monotone start


@pytest.mark.slow
def test_job_checks_the_search_plants_and_an_independent_simulation_agrees():
    from flexjoint.autodesign.job import autodesign, check_set

    spec = replace(default_autodesign(), max_runs=1)
    r = autodesign(spec, seed=0)
    n = len(check_set(spec))
    ws = r.worst_case_search
    assert ws is not None and len(r.check.labels) == len(r.checked) == n + ws.evaluations
    assert r.check.labels[n:] == ws.plants.labels
    # the verdict is the objective over check set and search together
    np.testing.assert_allclose(r.violation, np.nanmax(plant_violations(spec, r.check)),
                               rtol=1e-12)  # fmt: skip
    v, where = r.worst["rise_time"]
    i = r.check.labels.index(where)
    Kv, Kp = r.design.velocity.controller.to_ss(), r.design.position.controller.to_ss()
    tr = _independent_rise_time(r.checked.params[i], float(r.checked.kt[i]), Kv, Kp)
    # 2 ms grid of the engine against python-control's 50 us grid: 1 % (interpolated crossings)
    np.testing.assert_allclose(v, tr, rtol=1e-2)
