"""Tests of flexjoint.robot_benchmark.scoring on synthetic signals with known answers,
and the example PID on the benchmark (BENCHMARK.md "Scoring")."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import InputError
from flexjoint.robot_benchmark.controllers import example_pid
from flexjoint.robot_benchmark.scenario import make_scenario
from flexjoint.robot_benchmark.scoring import (
    MEASURES,
    criterion,
    load_model_sets,
    measures,
    requirement_misses,
    run_benchmark,
    stability,
)
from flexjoint.robot_benchmark.simulate import nominal_model, simulate

TS = 0.5e-3
T = np.arange(110_001) * TS
EXACT = 1e-12  # closed-form values of the synthetic signals

# Independent reference for the example PID (a separate implementation: RK4 at
# 50 us sub-steps, exact delay, its own noise generator), docs/robot-benchmark.md
# "Example PID and independent reference figures".
REF_E = (9.752, 5.517, 3.803, 2.470, 9.092, 6.267, 2.866, 2.092)  # mm
REF_TS = (1.217, 1.10, 1.198, 1.17)  # s
REF_K = {"nominal": 85.57, "set1": 100.41, "set2": 103.16}
REF_TOTAL = 182.70
# Tolerances: the reference prints e to 1e-3 mm and Ts to 1e-2 s; measurement noise
# moves e by up to 2e-3 mm and Ts by up to 7e-3 s between seeds (seeds 0-7, nominal
# run). The indices hold the noise-driven torque measures (torque noise, max torque):
# K_nom varies by sigma = 0.5 (0.6 %) between seeds 0-7, so the indices are compared
# at 3 % (about 5 sigma).
E_ATOL = 3e-3
TS_ATOL = 1.2e-2
K_RTOL = 0.03
BENCHMARK_BRIEF = Path(__file__).resolve().parents[2] / "shared" / "BENCHMARK.md"


def _measures(z, u=None, adj=None, tol=0.1):
    u = np.zeros(110_000) if u is None else u
    adj = np.zeros(110_000) if adj is None else adj
    return measures(T, z, u, adj, tolerance=tol, ts=TS)


def test_peak_to_peak_windows():
    # a distinct known peak-to-peak in each window e1..e8 (values placed at
    # window centres; windows from BENCHMARK.md)
    centres = [2.5, 7.0, 13.0, 20.0, 29.5, 34.5, 40.0, 49.0]
    z = np.zeros_like(T)
    for i, c in enumerate(centres, start=1):
        z[int(round(c / TS))] = float(i)
    m = _measures(z)
    assert_allclose([m[f"e{i}"] for i in range(1, 9)], range(1, 9), rtol=EXACT)


def test_settling_time_of_an_exponential_decay():
    # z = 2 exp(-(t - 0.5)/0.2) after 0.5 s: leaves the 0.1 mm band for good at
    # t* = 0.5 + 0.2 ln(20); Ts1 = first sample after t* minus the window start,
    # which is the last sample before 0.5 s (CheckPerformance.m indices)
    z = np.where(T >= 0.5, 2.0 * np.exp(-(T - 0.5) / 0.2), 0.0)
    t_star = 0.5 + 0.2 * math.log(20.0)
    want = math.ceil(t_star / TS) * TS - (0.5 - TS)
    m = _measures(z)
    assert_allclose(m["Ts1"], want, rtol=EXACT)
    assert m["Ts2"] == 0.0
    assert_allclose(m["e1"], 2.0, rtol=EXACT)


def test_settling_times_3_and_4_are_relative_to_the_final_position():
    # constant offset -5 mm from 25 s on (the static error of the -7 N m tool step):
    # inside the band around z_final, so Ts3 = Ts4 = 0; a 1 mm bump ending at 30 s
    # gives Ts3 = 30 - (27.5 - Ts)
    z = np.where(T >= 25.0, -5.0, 0.0)
    assert _measures(z)["Ts3"] == 0.0
    z[(T >= 28.0) & (T < 30.0)] += 1.0
    m = _measures(z)
    assert_allclose(m["Ts3"], 30.0 - (27.5 - TS), rtol=EXACT)
    assert m["Ts4"] == 0.0
    assert _measures(z, tol=2.0)["Ts3"] == 0.0  # set 2 would use 0.3; wide band


def test_torque_measures():
    tu = T[:-1]
    u = np.where((tu >= 24.0) & (tu < 25.0), 1.5 * np.sin(2 * np.pi * 10 * tu), 0.0)
    u[(tu >= 54.2) & (tu < 54.3)] = -4.0  # ptp 4 in the last window
    u[int(round(3.0 / TS))] = 9.0
    adj = np.where((tu >= 6.0) & (tu < 25.0), 3.5, 0.0)
    m = _measures(np.zeros_like(T), u, adj)
    assert_allclose(m["torque_noise"], 4.0, rtol=EXACT)
    assert m["max_torque"] == 9.0
    # rms: int (u + adj)^2 dt / 55, u held per step -> exact sum
    want = math.sqrt(float(np.sum((u + adj) ** 2)) * TS / 55.0)
    assert_allclose(m["rms_torque"], want, rtol=EXACT)
    # u = -adj cancels the adjustment exactly
    assert _measures(np.zeros_like(T), -adj, adj)["rms_torque"] == 0.0


def test_criterion_and_requirements():
    ones = {k: 1.0 for k in MEASURES}
    # 0.702 * sum(alpha) with alpha = [1 2 2 4 1 2 2 4 | 4 4 4 4 | 2 2 5] (sum 43)
    assert_allclose(criterion(ones), 0.702 * 43, rtol=EXACT)
    assert requirement_misses(ones, "nominal") == []
    bad = ones | {"Ts3": 3.0, "torque_noise": 5.2}
    miss = requirement_misses(bad, "set1")
    assert len(miss) == 2 and "Ts3" in miss[0] and "torque noise" in miss[1]
    assert requirement_misses(ones | {"Ts1": 3.5}, "set2") == []
    with pytest.raises(InputError, match="^group:"):
        requirement_misses(ones, "set3")


def test_measures_need_the_whole_scenario():
    t = np.arange(2001) * TS
    with pytest.raises(InputError, match="^t:"):
        measures(t, np.zeros(2001), np.zeros(2000), np.zeros(2000), tolerance=0.1, ts=TS)
    with pytest.raises(InputError, match="^measures:"):
        measures(T, np.zeros(5), np.zeros(110_000), np.zeros(110_000), tolerance=0.1, ts=TS)


def test_model_sets_data():
    s = load_model_sets()
    assert len(s["set1"]) == len(s["set2"]) == 10
    # BENCHMARK.md table, spot checks (set 2 model 6 Ja1 1.5; set 1 model 4 k3 0.6325)
    assert s["set2"][5]["Ja1"] == 1.5 and s["set1"][3]["k3"] == 0.6325
    assert all(r["Delay"] == 1.1 for g in s.values() for r in g)


def test_pid_nominal_run_meets_requirements():
    K = example_pid()
    m0 = nominal_model()
    r = simulate(K, m0, make_scenario(0))
    m = measures(r.t, r.z, r.u, r.rms_adjust, tolerance=0.1, ts=r.ts)
    print({k: round(v, 4) for k, v in m.items()}, "K_nom =", round(criterion(m), 3))
    assert all(math.isfinite(v) for v in m.values())
    assert requirement_misses(m, "nominal") == []
    assert stability(K, m0, r)["stable"]
    # sanity bounds of a working regulator: mm-level tool errors, torque below the limit
    assert 0.5 < m["e1"] < 50 and m["max_torque"] < 20


def test_pid_nominal_measures_match_the_independent_reference():
    r = simulate(example_pid(), nominal_model(), make_scenario(0))
    m = measures(r.t, r.z, r.u, r.rms_adjust, tolerance=0.1, ts=r.ts)
    assert_allclose([m[f"e{i}"] for i in range(1, 9)], REF_E, rtol=0, atol=E_ATOL)
    assert_allclose([m[f"Ts{i}"] for i in range(1, 5)], REF_TS, rtol=0, atol=TS_ATOL)
    assert_allclose(criterion(m), REF_K["nominal"], rtol=K_RTOL)


@pytest.mark.skipif(not BENCHMARK_BRIEF.exists(), reason="benchmark task brief not beside the repo")
def test_pid_reference_figures_are_the_briefs():
    # the constants above are the benchmark brief's own figures, not flexjoint output
    text = " ".join(BENCHMARK_BRIEF.read_text(encoding="utf-8").split())
    nums = lambda pat: [float(x) for x in re.findall(r"\d+\.\d+", re.search(pat, text)[1])]  # noqa: E731
    assert nums(r"nominal e1\.\.e8 = ([\d., ]+) mm") == list(REF_E)
    assert nums(r"Ts1\.\.Ts4 ≈ ([\d., ]+) s") == list(REF_TS)
    assert nums(r"(K_nom = [^;]*total \d+\.\d+)") == [*REF_K.values(), REF_TOTAL]


@pytest.mark.slow
def test_pid_whole_benchmark_scores():
    r = run_benchmark(example_pid())
    for name, g in r.groups.items():
        print(name, "K =", round(g.K, 3))
    print("total =", round(r.total, 3), "in", round(r.seconds, 1), "s")
    assert r.passed and r.misses == []
    assert all(math.isfinite(g.K) for g in r.groups.values())
    want = sum(w * r.groups[g].K for g, w in (("nominal", 0.6), ("set1", 1.0), ("set2", 0.3)))
    assert_allclose(r.total, want, rtol=EXACT)
    # a model set scores its worst model: K_set >= every model's own criterion
    for g in ("set1", "set2"):
        assert r.groups[g].K >= max(criterion(pm["measures"]) for pm in r.groups[g].models)
    # against the independent reference (noise-driven indices: within their spread)
    for g, ref in REF_K.items():
        assert_allclose(r.groups[g].K, ref, rtol=K_RTOL)
    assert_allclose(r.total, REF_TOTAL, rtol=K_RTOL)


def test_benchmark_on_workers_equals_serial():
    # the runs are independent and deterministic: two worker processes give
    # bitwise the same summary as one process (nominal group: 3 runs)
    K = example_pid()
    a = run_benchmark(K, groups=("nominal",), workers=1).to_dict()
    b = run_benchmark(K, groups=("nominal",), workers=2).to_dict()
    a.pop("seconds")
    b.pop("seconds")
    assert a == b
    assert set(a["stability_checks"]) == {"gain_x2.5", "delay_x4"}


def test_benchmark_workers_bad_input():
    with pytest.raises(InputError, match="^workers:"):
        run_benchmark(example_pid(), groups=("nominal",), workers=0)


def test_bad_controller_in_worker_processes_is_an_input_error():
    # with workers=2 the runs are on worker processes: the InputError (field named)
    # must come back as such, not as a broken process pool
    import control

    from flexjoint.errors import InputError
    from flexjoint.robot_benchmark.scoring import run_benchmark

    with pytest.raises(InputError, match="controller.dt"):
        run_benchmark(control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]]), workers=2)


def test_run_benchmark_refuses_a_controller_limit_above_the_plants():
    with pytest.raises(InputError, match=r"^torque_limit: must lie in \(0, 20\]"):
        run_benchmark(example_pid(), groups=("nominal",), torque_limit=25.0)
