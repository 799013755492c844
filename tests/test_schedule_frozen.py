"""Frozen-inertia checks (flexjoint.schedule.frozen) and the stacked-controller batch engine.

References: the per-sample python-control path — flexjoint.analysis.loops.nested_loop
on the physics plant (flexjoint.models.motorlink_ss) with that sample's controller,
flexjoint.analysis.metrics.step_metrics on its closed loops, loop_margins on its open
loops (frozen_check_reference for the scheduled design).
"""

import csv
import io
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.analysis.loops import LoopBlocks, nested_loop
from flexjoint.analysis.metrics import step_metrics
from flexjoint.errors import InputError
from flexjoint.lti import Zpk
from flexjoint.models import load_parameter_set, motorlink_ss
from flexjoint.robustness import UncertainBox, random_samples
from flexjoint.robustness.batch import StackedController, evaluate, nested_matrices
from flexjoint.schedule.frozen import (
    BOX_WITHOUT_JL,
    METRICS,
    frozen_check,
    frozen_check_reference,
)
from flexjoint.study.printed import printed_tf

P = load_parameter_set("comau_axis1")
KT = 1.0536  # implied by (4.15), see the default config
#: The engine against per-sample step_metrics (expm path): measured agreement
#: ~1e-10 relative against the full interconnection, up to 3.6e-9 against the
#: minreal_ss-reduced nominal loops (500 inertias); 1e-8 bounds both.
METRIC_RTOL = 1e-8
#: Overshoots are compared absolutely: a flat peak (overshoot ~1e-7) is located to
#: ~1e-11 by both paths (measured), a monotone response reads 0 or round-off ~1e-14.
OVERSHOOT_ATOL = 1e-10
#: Eigenvalues of two realisations of the same loop agree to rounding.
POLE_RTOL = 1e-8
#: The batched margins (exact response, bisection) against loop_margins
#: (python-control stability_margins): measured ~1e-13 relative.
MARGIN_RTOL = 1e-9
#: The velocity loop K (s - z)/(s (s - p1)(s - p2)) tends to -180 deg without
#: crossing it; python-control reports round-off phase crossovers there with gain
#: margins ~1e14-1e16 (measured), the batched search reports none (inf).
GAIN_MARGIN_INF = 1e12


# --------------------------------------------------------------------------- engine
def _stacked_case(n=8, seed=3):
    box = UncertainBox.from_spec(P, KT, {"Jl": {"rel": 0.5}, "Kr": {"rel": 0.1}, "d": {"rel": 0.3}})
    values = random_samples(box, n, seed=seed).values
    base = Zpk.from_lti(printed_tf("4.13")).canonical()
    rng = np.random.default_rng(seed)
    Ks = [Zpk(base.gain * f, base.zeros, base.poles) for f in rng.uniform(0.6, 1.4, n)]
    return values, Ks, printed_tf("4.23")


def test_stacked_controller_engine_equals_per_sample_nested_loop():
    values, Ks, Kp = _stacked_case()
    res = evaluate(values, StackedController.from_controllers(Ks), Kp, keep_poles=True)
    for i, K in enumerate(Ks):
        q = P.replace(**{k: float(values[k][i]) for k in ("Jm", "Jl", "fm", "f", "K", "Kr", "d")})
        nl = nested_loop(motorlink_ss(q), K.to_ss(), Kp, LoopBlocks(Kt=float(values["Kt"][i])))
        assert nl.stable == bool(res.stable[i] and res.velocity_stable[i]), i
        assert_allclose(
            np.sort_complex(res.poles[i]), np.sort_complex(nl.position.poles), rtol=POLE_RTOL
        )
        m = step_metrics(nl.position.T)
        assert_allclose(res.final_value[i], m.final_value, rtol=METRIC_RTOL)
        assert_allclose(res.overshoot[i], m.overshoot, rtol=METRIC_RTOL, atol=OVERSHOOT_ATOL)
        assert_allclose(res.rise_time[i], m.rise_time, rtol=METRIC_RTOL)
        for b in (0.05, 0.02):
            assert_allclose(res.settling_times[b][i], m.settling_times[b], rtol=METRIC_RTOL)
    assert not res.fallback.any()  # the residues came from the per-sample velocity poles


def test_stacked_controller_velocity_loop_is_per_sample():
    values, Ks, Kp = _stacked_case(n=4)
    M = nested_matrices(values, StackedController.from_controllers(Ks), Kp)
    for i, K in enumerate(Ks):
        Mi = nested_matrices({k: v[i : i + 1] for k, v in values.items()}, K, Kp, scale=M.scale)
        # same entries as the fixed path, up to the order of two additions
        assert_allclose(M.A[i], Mi.A[0], rtol=1e-14, atol=1e-14 * np.abs(Mi.A[0]).max())
        assert_allclose(M.Av[i], Mi.Av[0], rtol=1e-14, atol=1e-14 * np.abs(Mi.Av[0]).max())
        assert_allclose(M.B[i], Mi.B[0], rtol=1e-14)


def test_stacked_controller_chunks_take_their_own_controllers():
    values, Ks, Kp = _stacked_case(n=7)
    K = StackedController.from_controllers(Ks)
    a = evaluate(values, K, Kp)
    b = evaluate(values, K, Kp, chunk=3, threads=2)
    c = evaluate(values, K, Kp, chunk=3)
    for key in ("stable", "overshoot", "rise_time", "settling_time"):
        np.testing.assert_array_equal(getattr(b, key), getattr(c, key))  # same chunks
    # each chunk took its own controllers; only the common time grid differs
    np.testing.assert_array_equal(a.stable, b.stable)
    assert_allclose(b.rise_time, a.rise_time, rtol=1e-10)
    assert_allclose(b.overshoot, a.overshoot, rtol=1e-8, atol=1e-13)
    assert_allclose(b.settling_time, a.settling_time, rtol=1e-10)


def test_stacked_controller_bad_inputs_name_the_field():
    values, Ks, Kp = _stacked_case(n=3)
    K = StackedController.from_controllers(Ks)
    with pytest.raises(InputError) as e:
        evaluate({k: v[:2] for k, v in values.items()}, K, Kp)
    assert e.value.field == "Gc_v"
    with pytest.raises(InputError) as e:
        nested_matrices({k: v[:2] for k, v in values.items()}, K, Kp)
    assert e.value.field == "Gc_v"
    with pytest.raises(InputError) as e:
        StackedController(K.A, K.B[:, :-1], K.C, K.D)
    assert e.value.field == "Gc_v.B"
    with pytest.raises(InputError) as e:
        StackedController(K.A[0], K.B, K.C, K.D)
    assert e.value.field == "Gc_v.A"
    bad = K.D.copy()
    bad[1] = math.nan
    with pytest.raises(InputError) as e:
        StackedController(K.A, K.B, K.C, bad)
    assert e.value.field == "Gc_v.D"
    with pytest.raises(InputError) as e:
        StackedController.from_controllers([Ks[0], Zpk(1.0, [], [-1.0])])
    assert e.value.field == "Gc_v[1]"
    with pytest.raises(InputError) as e:
        StackedController.from_controllers([])
    assert e.value.field == "Gc_v"


def test_frozen_check_needs_a_scheduled_design():
    with pytest.raises(InputError) as e:
        frozen_check(object())
    assert e.value.field == "sched"
    with pytest.raises(InputError) as e:
        frozen_check_reference(object(), [300.0])
    assert e.value.field == "sched"


# --------------------------------------------------------------------------- schedule
@pytest.fixture(scope="module")
def sched():
    from flexjoint.schedule.design import design_schedule

    return design_schedule(None)


def _compare(b, r, idx=slice(None)):
    np.testing.assert_array_equal(b.stable[idx], r.stable)
    np.testing.assert_array_equal(b.velocity_stable[idx], r.velocity_stable)
    for name in METRICS:
        x, y = getattr(b, name)[idx], getattr(r, name)
        if "overshoot" in name:
            assert_allclose(x, y, rtol=METRIC_RTOL, atol=OVERSHOOT_ATOL, err_msg=name)
        elif "margin" in name:
            if "gain" in name:  # a crossover at round-off level reads as no crossover
                y = np.where(y > GAIN_MARGIN_INF, np.inf, y)
            assert_allclose(x, y, rtol=MARGIN_RTOL, err_msg=name)
        else:
            assert_allclose(x, y, rtol=METRIC_RTOL, err_msg=name)


@pytest.mark.slow
def test_frozen_check_equals_per_point_reference(sched):
    lo, hi = sched.settings.range
    jl = np.concatenate([np.geomspace(lo, hi, 27), sched.settings.grid])
    b = frozen_check(sched, jl)
    r = frozen_check_reference(sched, jl)
    assert b.n == 30 and b.stable.all()
    _compare(b, r)
    assert b.passed() and r.passed()


@pytest.mark.slow
def test_frozen_check_box_rows_equal_reference(sched):
    box = UncertainBox.from_spec(sched.config.params, sched.config.blocks.Kt, BOX_WITHOUT_JL)
    b = frozen_check(sched, box=box, box_jl_points=3)
    assert b.n == 3 * 2**6 and b.box_names == tuple(BOX_WITHOUT_JL)
    # the controller follows Jl only: rows of one inertia share it
    assert_allclose(np.unique(b.jl), np.geomspace(*sched.settings.range, 3))
    idx = np.arange(0, b.n, 23)
    r = frozen_check_reference(sched, values={k: v[idx] for k, v in b.values.items()})
    _compare(b, r, idx)
    w = b.worst()["link_overshoot"]
    assert w.value == np.nanmax(b.link_overshoot)
    assert set(w.params) == set(BOX_WITHOUT_JL)


@pytest.mark.slow
def test_frozen_check_default_points_pass_and_report(sched):
    chk = frozen_check(sched)
    assert chk.n == sched.settings.check_points
    assert chk.passed(), chk.failures()
    rows = list(csv.DictReader(io.StringIO(chk.table_csv())))
    assert len(rows) == chk.n and float(rows[-1]["Jl"]) == pytest.approx(chk.jl[-1], rel=1e-15)
    text = "\n".join(chk.summary())
    assert "requirements met" in text and "worst link_overshoot" in text
    assert set(chk.timings) >= {"engine", "link", "margins", "total"}


@pytest.mark.slow
def test_frozen_check_bad_inputs_name_the_field(sched):
    lo, hi = sched.settings.range
    for jl in ([0.5 * lo], [2 * hi], [], [math.nan], "x"):
        with pytest.raises(InputError) as e:
            frozen_check(sched, jl)
        assert e.value.field == "jl", jl
    p, kt = sched.config.params, sched.config.blocks.Kt
    with pytest.raises(InputError) as e:
        frozen_check(sched, box=UncertainBox.from_spec(p, kt, {"Jl": {"rel": 0.1}}))
    assert e.value.field == "box"
    with pytest.raises(InputError) as e:
        frozen_check(sched, box={"Jm": {"rel": 0.1}})
    assert e.value.field == "box"
    with pytest.raises(InputError) as e:
        frozen_check(
            sched, box=UncertainBox.from_spec(p, kt, {"Jm": {"rel": 0.1}}), box_jl_points=1
        )
    assert e.value.field == "box_jl_points"
    with pytest.raises(InputError) as e:
        frozen_check(sched, [300.0], box=UncertainBox.from_spec(p, kt, {"Jm": {"rel": 0.1}}))
    assert e.value.field == "jl"
