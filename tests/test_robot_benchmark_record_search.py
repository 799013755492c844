"""Tests of flexjoint.robot_benchmark.record_search: the coordinate search, the
active model set and the subset total."""

from __future__ import annotations

import math

import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import InputError
from flexjoint.robot_benchmark.controllers import example_pid
from flexjoint.robot_benchmark.record_search import (
    active_models,
    checks_linearly_stable,
    coordinate_search,
    search_design,
    subset_total,
)
from flexjoint.robot_benchmark.scoring import MEASURES, BenchmarkResult, GroupResult, run_benchmark


def _quadratic(p):
    return (math.log(p["a"]) - 1.0) ** 2 + 3.0 * (math.log(p["b"]) + 0.5) ** 2


def test_coordinate_search_finds_a_separable_minimum():
    bounds = {"a": (0.1, 10.0), "b": (0.1, 10.0)}
    r = coordinate_search(
        _quadratic, {"a": 1.0, "b": 1.0}, bounds=bounds, budget=300, min_step=1e-4 + 1
    )
    # reference: the minimum log a = 1, log b = -0.5 by construction; the last step
    # factor is below 1.0001, so the logarithms are within 1e-4
    assert_allclose([math.log(r.x["a"]), math.log(r.x["b"])], [1.0, -0.5], rtol=0, atol=1e-4)
    assert r.evals == len(r.history) <= 300


def test_coordinate_search_is_deterministic_and_respects_budget_and_bounds():
    bounds = {"a": (0.5, 2.0), "b": (0.1, 10.0)}  # the minimum in a lies beyond 2 (log 2 < 1)
    r1 = coordinate_search(_quadratic, {"a": 1.0, "b": 1.0}, bounds=bounds, budget=25)
    r2 = coordinate_search(_quadratic, {"a": 1.0, "b": 1.0}, bounds=bounds, budget=25)
    assert r1.x == r2.x and r1.history == r2.history
    assert r1.evals <= 25
    assert all(0.5 <= x["a"] <= 2.0 for x, _ in r1.history)
    assert r1.x["a"] == pytest.approx(2.0, rel=0, abs=1e-12)  # pressed against its bound


def test_coordinate_search_treats_inf_as_infeasible():
    def f(p):
        return math.inf if p["a"] > 1.5 else (p["a"] - 3.0) ** 2

    r = coordinate_search(f, {"a": 1.0}, bounds={"a": (0.1, 10.0)}, budget=60, min_step=1.001)
    assert r.x["a"] <= 1.5 and r.x["a"] > 1.45  # the best feasible point, to the step


def test_coordinate_search_rejects_bad_input():
    with pytest.raises(InputError, match="^budget"):
        coordinate_search(
            _quadratic, {"a": 1.0, "b": 1.0}, bounds={"a": (1, 2), "b": (1, 2)}, budget=0
        )
    with pytest.raises(InputError, match="^x0.a"):
        coordinate_search(_quadratic, {"a": 5.0, "b": 1.0}, bounds={"a": (1, 2), "b": (1, 2)})


def _synthetic(values_per_model):
    models = [
        {"measures": {k: v for k in MEASURES}, "stability": {"stable": True}}
        for v in values_per_model
    ]
    worst = {k: max(values_per_model) for k in MEASURES}
    g = GroupResult("g", worst, None, [], models)
    return BenchmarkResult({"nominal": g, "set1": g, "set2": g}, {}, None, [], 0.0)


def test_active_models_greedy_keeps_the_models_that_set_the_criterion():
    r = _synthetic([0.1, 0.2, 0.9, 1.0, 0.3])
    # one model (index 3) holds every worst measure: within 1 % alone; with rel = 0.2
    # also alone; with rel = 0 still alone (exactly equal)
    assert active_models(r) == {"set1": [3], "set2": [3]}
    with pytest.raises(InputError, match="^rel"):
        active_models(r, rel=1.0)


def test_subset_total_matches_the_criterion_of_the_chosen_models():
    r = _synthetic([0.1, 0.2, 0.9, 1.0, 0.3])
    # reference: K = 0.702 * 43 * (worst value) per group (every measure equal, alpha sums to 43)
    want = 0.6 * 0.702 * 43 * 1.0 + 1.0 * 0.702 * 43 * 0.9 + 0.3 * 0.702 * 43 * 0.2
    got = subset_total(r, {"set1": [2, 0], "set2": [1]})
    assert_allclose(got, want, rtol=1e-12, atol=0)


def test_run_benchmark_rejects_a_bad_subset():
    with pytest.raises(InputError, match="^subset.set1"):
        run_benchmark(example_pid(), subset={"set1": [10]})
    with pytest.raises(InputError, match="^subset: unknown set"):
        run_benchmark(example_pid(), subset={"set3": [0]})


def test_checks_linearly_stable_agrees_with_the_scorers_checks():
    # reference: the spectral radii of the scorer's stability criterion (scoring.stability)
    # on its two checks, the nominal model with loop gain x 2.5 and with delay x 4
    from flexjoint.robot_benchmark.model import model_from_multipliers
    from flexjoint.robot_benchmark.scenario import make_scenario
    from flexjoint.robot_benchmark.scoring import stability
    from flexjoint.robot_benchmark.simulate import simulate

    sc = make_scenario(0, duration=0.05)  # the radii do not depend on the run's length
    for K in (example_pid(), 2.5 * example_pid()):  # the second: stable, its x 2.5 check not
        radii = []
        for mult in ({"Gain": 2.5}, {"Delay": 4.0}):
            m = model_from_multipliers(mult)
            radii += stability(K, m, simulate(K, m, sc))["spectral_radius"].values()
        assert checks_linearly_stable(K) == all(v < 1.0 for v in radii)
    assert not checks_linearly_stable(2.5 * example_pid())  # the case must be a failing one


def test_search_design_rejects_an_unbounded_start():
    with pytest.raises(InputError, match="^start.KI"):
        search_design(lambda p: (example_pid(), None, 20.0), {"KI": 30.0}, bounds={})


@pytest.mark.slow
def test_subset_total_agrees_with_a_subset_run():
    # reference: run_benchmark with subset= simulates only the chosen models; the
    # same models picked out of a larger run's per-model measures give the same total
    # (deterministic runs, same seed), to rounding
    big = run_benchmark(example_pid(), subset={"set1": [0, 1], "set2": [0, 1]}, checks=False)
    small = run_benchmark(example_pid(), subset={"set1": [1], "set2": [1]}, checks=False)
    assert big.total is not None and small.total is not None
    assert_allclose(subset_total(big, {"set1": [1], "set2": [1]}), small.total, rtol=1e-12, atol=0)
    assert len(small.stability_checks) == 0
