"""Automatic design for the four-mass benchmark: specs, start point, verified synthesis,
the requirement violation and the search (slow: the benchmark scorer)."""

import math

import numpy as np
import pytest

from flexjoint.autodesign.benchmark_case import (
    BENCHMARK_PARAMS,
    BenchmarkCandidate,
    _better,
    autodesign_benchmark,
    benchmark_specs,
    benchmark_start_point,
    linear_screen,
    requirement_violation,
    synthesize_benchmark,
)
from flexjoint.errors import InputError
from flexjoint.robot_benchmark.scoring import (
    MEASURES,
    BenchmarkResult,
    GroupResult,
    run_benchmark,
)


def _result(groups, misses=()):
    gs = {
        g: GroupResult(g, {k: 0.0 for k in MEASURES} | m, None, [], []) for g, m in groups.items()
    }
    return BenchmarkResult(gs, {}, None, list(misses), 0.0)


def test_specs_are_the_benchmark_requirements():
    s = benchmark_specs()
    # the benchmark's rules: Ts < 3 s nominal and set 1, < 4 s set 2, noise < 5 N m, +-20 N m
    assert s.settling_time_max == {"nominal": 3.0, "set1": 3.0, "set2": 4.0}
    assert s.settling_band == {"nominal": 0.1, "set1": 0.1, "set2": 0.3}
    assert (s.torque_noise_max, s.torque_limit) == (5.0, 20.0)


def test_specs_bad_input_names_the_field():
    with pytest.raises(InputError, match="seed"):
        benchmark_specs(seed=-1)


def test_start_point_derived_from_plant_and_specs():
    th = benchmark_start_point(benchmark_specs())
    # lowest resonance at k1_low is 8.8 Hz = 55.3 rad/s (the benchmark's modes): wc half of it
    np.testing.assert_allclose(th["wc"], 0.5 * 2 * math.pi * 8.8, rtol=0.01)
    # zi = ln(100) / 3 s; k1 factor sqrt(1/6)
    np.testing.assert_allclose(th["zi"], math.log(100.0) / 3.0, rtol=1e-12)
    np.testing.assert_allclose(th["k1_factor"], math.sqrt(1 / 6), rtol=1e-12)
    assert all(BENCHMARK_PARAMS[k][0] <= v <= BENCHMARK_PARAMS[k][1] for k, v in th.items())


def test_start_point_tighter_settling_faster_integral():
    s = benchmark_specs()
    tight = type(s)({**s.settling_time_max, "nominal": 1.5}, s.settling_band, 5.0)
    assert benchmark_start_point(tight)["zi"] > benchmark_start_point(s)["zi"]


def test_synthesis_norm_remeasured_and_theta_checked():
    th = benchmark_start_point(benchmark_specs())
    K, g, g2 = synthesize_benchmark(th)
    assert K.dt == 5e-4
    # re-measured four-block norm agrees with the synthesis' verified one (1e-4 rel.)
    np.testing.assert_allclose(g2, g, rtol=1e-4)
    with pytest.raises(InputError, match="theta.wc"):
        synthesize_benchmark({**th, "wc": 1e3})


def test_linear_screen_flags_an_unstable_gain():
    from flexjoint.robot_benchmark.controllers import example_pid

    # (the example PID itself passes: the function's doctest)
    r_bad, where = linear_screen(example_pid(KP=12.0 * 60, KD=1.2 * 60))  # far too much gain
    assert r_bad > 1.0 and where


def test_requirement_violation_settling_noise_stability():
    s = benchmark_specs()
    v, b, _ = requirement_violation(s, _result({"set2": {"Ts3": 5.0}}))
    np.testing.assert_allclose(v, 0.25, rtol=1e-12)  # 5 s against set 2's 4 s
    assert b == "settling (set2 Ts3)"
    v, b, _ = requirement_violation(s, _result({"nominal": {"torque_noise": 6.0}}))
    np.testing.assert_allclose(v, 0.2, rtol=1e-12)
    assert b.startswith("torque_noise")
    v, b, _ = requirement_violation(s, _result({"nominal": {}}, ["stability: set1 model 2"]))
    assert v > 1e3 and b.startswith("stability")


def test_better_prefers_met_then_lower_total():
    ok = _result({"nominal": {"Ts1": 1.0}})

    def cand(v, stage, total=None, res=None):
        return BenchmarkCandidate(0, {}, 1.0, 1.0, v, "x", stage, total, result=res)

    met_a, met_b = cand(-0.5, "full", 170.0, ok), cand(-0.2, "full", 160.0, ok)
    assert _better(met_b, met_a)  # both met: the lower total
    assert not _better(cand(-0.9, "nominal"), met_a)  # not fully scored never beats a met one
    assert _better(cand(0.1, "nominal"), cand(0.3, "linear"))


@pytest.mark.slow
def test_autodesign_benchmark_meets_requirements_and_scorer_agrees():
    r = autodesign_benchmark(benchmark_specs(max_runs=4))
    assert r.met, r.statement
    b = r.best
    # the scorer run afresh on the chosen controller gives the same verdict and total
    again = run_benchmark(b.controller)
    assert again.passed
    np.testing.assert_allclose(again.total, b.total, rtol=1e-12)
    assert 1 <= r.runs_to_met <= r.runs <= 4


def test_written_controller_reads_back_for_the_scorer(tmp_path):
    import json

    from flexjoint.autodesign.benchmark_case import BenchmarkAutoResult, write_benchmark_autodesign
    from flexjoint.robot_benchmark.controllers import example_pid, load_controller

    K = example_pid()
    c = BenchmarkCandidate(0, {"wc": 27.0}, 1.4, 1.4, -0.3, "settling (set1 Ts1)", "full", 170.0,
                           controller=K)  # fmt: skip
    r = BenchmarkAutoResult((c,), c, False, "NOT MET", 1, 1.0, 1.0, 0)
    paths = write_benchmark_autodesign(r, tmp_path)
    K2 = load_controller(paths["benchmark_controller.json"])
    # the same matrices (JSON floats round-trip exactly)
    np.testing.assert_allclose(K2.A, K.A, rtol=0, atol=0)
    np.testing.assert_allclose(K2.D, K.D, rtol=0, atol=0)
    rec = json.loads(paths["benchmark_autodesign.json"].read_text())
    assert rec["met"] is False and rec["path"][0]["stage"] == "full"
