"""Tests of flexjoint.robot_benchmark.record: the record's design, its start rules,
its controller file, and an independent re-simulation of the written file."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import InputError
from flexjoint.models import fourmass_linear, load_parameter_set
from flexjoint.robot_benchmark.controllers import antiwindup_from_dict, controller_from_dict
from flexjoint.robot_benchmark.record import (
    BOUNDS,
    design_record,
    overdamping_factor,
    record_controller_dict,
    start_point,
)
from flexjoint.robot_benchmark.scenario import make_scenario
from flexjoint.robot_benchmark.simulate import nominal_model, simulate
from flexjoint.simulate.antiwindup import stable_matrix

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import benchmark_record_check as indep  # noqa: E402  (numpy/scipy only, no flexjoint)

# solve_ivp (RK45, rtol 1e-9) on the smooth equations vs the exact piecewise-linear
# stepping: the tool position agrees to ~1e-6 mm; 1e-4 of its peak leaves room for
# a breakpoint crossing located slightly differently
Z_ATOL_REL = 1e-4
U_ATOL = 1e-3  # N m, the same reason (the torque follows the measured angle)


@pytest.fixture(scope="module")
def record():
    return design_record()


def test_record_design_is_stable_with_its_antiwindup(record):
    K = record.controller
    assert K.dt == 0.0005 and record.torque_limit == start_point()["torque_limit"]
    # saturated, the controller runs as A - L C: it must be stable (conditioning's condition)
    A = np.asarray(K.A) - np.outer(record.antiwindup.gain, np.asarray(K.C)[0])
    assert stable_matrix(A, dt=float(K.dt))


def test_record_file_round_trips(record, tmp_path):
    data = record_controller_dict(record, score={"total": 1.0})
    path = tmp_path / "benchmark_controller.json"
    path.write_text(json.dumps(data))
    back = json.loads(path.read_text())
    K = controller_from_dict(back)
    spec = antiwindup_from_dict(back, K.nstates)
    assert_allclose(np.asarray(K.A), np.asarray(record.controller.A), rtol=0, atol=0)
    assert_allclose(spec.gain, record.antiwindup.gain, rtol=0, atol=0)
    assert spec.torque_limit == record.torque_limit
    assert back["provenance"]["score"] == {"total": 1.0}


def test_start_point_follows_its_rules():
    p = start_point()
    assert set(p) == set(BOUNDS)
    assert all(BOUNDS[k][0] <= v <= BOUNDS[k][1] for k, v in p.items())
    # rules: the example PID's shape; sqrt(k1_low k1) with k1_low = k1/6; 7 N m step + 1.5 N m chirp
    assert (p["gain"], p["kp_scale"], p["ki_scale"], p["kd_scale"]) == (1.0, 1.0, 1.0, 1.0)
    assert_allclose(p["k1_factor"], 6.0**-0.5, rtol=1e-15, atol=0)
    assert p["torque_limit"] == 8.5
    assert p["damping_factor"] == overdamping_factor(p["k1_factor"])
    # the tool position in motor radians: a rigid rotation q moves the tool (20+600+1530)/220 q mm
    assert_allclose(p["tool_weight"], 220.0 / 2150.0, rtol=1e-15, atol=0)


def _oscillation(factor, k1_factor):
    """Largest |Im p| / |p| over the moving poles (0: every mode overdamped)."""
    import control

    m = load_parameter_set("benchmark_nominal")
    md = m.replace(d1=m.d1 * factor, d2=m.d2 * factor, d3=m.d3 * factor)
    poles = control.ss(fourmass_linear(md, k1=m.k1 * k1_factor)[0, 0]).poles()
    poles = poles[np.abs(poles) > 1e-6]
    return float(np.max(np.abs(poles.imag) / np.abs(poles)))


def test_overdamping_factor_is_the_threshold():
    # reference: the damping ratios of the design model's poles, computed here directly
    f = overdamping_factor(0.5, tol=1e-4)
    assert _oscillation(f, 0.5) <= 1e-6  # overdamped at the factor (the stated tolerance)
    assert _oscillation(f / (1 + 2e-4), 0.5) > 1e-6  # an oscillating mode just below it
    with pytest.raises(InputError, match="^k1_factor"):
        overdamping_factor(2.0)


def test_record_rejects_unknown_or_bad_settings():
    with pytest.raises(InputError, match="^record.bogus: unknown"):
        design_record(bogus=1.0)
    with pytest.raises(InputError, match="^record.antiwindup: must be one of"):
        design_record(antiwindup="magic")


@pytest.mark.slow
def test_written_record_resimulated_independently_matches_the_scorer(tmp_path):
    # independent reference: benchmarks/benchmark_record_check.py reads the written file
    # with json and integrates the published four-mass equations with solve_ivp; the
    # design is the recipe's start with its own limit lowered to 4.5 N m, so that the
    # limit surely acts during the 5 N m tool pulse (the search's result is checked the
    # same way on the file `flexjoint benchmark --best` writes: docs/robot-benchmark.md#record)
    record = design_record(torque_limit=4.5)
    path = tmp_path / "benchmark_controller.json"
    path.write_text(json.dumps(record_controller_dict(record)))
    until = 10.5  # the first two windows: the 5 N m tool pulse, the motor pulse and step
    ref = indep.simulate(indep.load(path), until=until)
    sc = make_scenario(None, duration=until)  # noise off in both
    mine = simulate(
        record.controller,
        nominal_model(),
        sc,
        torque_limit=record.torque_limit,
        antiwindup=record.antiwindup.gain,
    )
    # the torque limit is active in this stretch, so the anti-windup term acts
    assert np.max(np.abs(mine.u)) == pytest.approx(record.torque_limit, rel=0, abs=1e-12)
    assert np.mean(np.abs(mine.u) >= record.torque_limit - 1e-9) > 0.001
    zmax = float(np.max(np.abs(ref["z"])))
    assert_allclose(mine.z, ref["z"], rtol=0, atol=Z_ATOL_REL * zmax)
    assert_allclose(mine.u, ref["u"], rtol=0, atol=U_ATOL)
    m = indep.measures(ref)
    print(f"independent: {m}")
    assert m["e1"] > 0 and m["max_torque"] == pytest.approx(4.5, rel=0, abs=1e-12)
