"""Uncertain parameters and sample sets (flexjoint.robustness.uncertain / .sweep)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import InputError
from flexjoint.models import load_parameter_set
from flexjoint.robustness import (
    UncertainBox,
    UncertainParameter,
    corners,
    grid,
    latin_hypercube,
    random_samples,
    table_rows,
    worst_case,
)

P = load_parameter_set("comau_axis1")
KT = 1.0536
EXACT = 1e-12  # pure arithmetic on the inputs


def _box(spec):
    return UncertainBox.from_spec(P, KT, spec)


def test_relative_range_kr_matches_table51_bounds():
    # SPEC §6 chapter 5: Kr ± 10 % is 172.215 <= Kr <= 210.485
    box = _box({"Kr": {"rel": 0.10}})
    assert_allclose([box.lows[0], box.highs[0]], [172.215, 210.485], rtol=EXACT)


def test_absolute_range_f_nominal_outside_is_allowed():
    box = _box({"f": {"low": 0.05, "high": 0.1}})
    assert box.parameters[0].nominal == 0.0
    assert_allclose(box.lows, [0.05], rtol=EXACT)


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ({"Jx": {"rel": 0.1}}, r"uncertainty: unknown uncertain parameter 'Jx'"),
        ({"Jm": {"rel": 1.2}}, r"uncertainty\.Jm\.rel: must lie in \(0, 1\)"),
        ({"Jm": {"rel": 0.0}}, r"uncertainty\.Jm\.rel: must lie in \(0, 1\)"),
        ({"f": {"rel": 0.1}}, r"uncertainty\.f\.rel: a relative range around a nominal value of 0"),
        ({"Kr": {"low": 200.0, "high": 180.0}}, r"uncertainty\.Kr\.high: the range is empty"),
        ({"Kr": {"low": 200.0, "high": 200.0}}, r"uncertainty\.Kr\.high: the range is empty"),
        ({"Jl": {"low": -1.0, "high": 5.0}}, r"uncertainty\.Jl\.low: must be > 0"),
        ({"K": {"low": 0.0, "high": 5.0}}, r"uncertainty\.K\.low: must be > 0"),
        ({"Kt": {"low": -0.1, "high": 5.0}}, r"uncertainty\.Kt\.low: must be > 0"),
        ({"f": {"low": -0.01, "high": 0.1}}, r"uncertainty\.f\.low: must be >= 0"),
        ({"d": {"low": 1.0}}, r"uncertainty\.d\.high: missing"),
        ({"d": {"rel": 0.1, "low": 1.0}}, r"uncertainty\.d: give either rel or low/high"),
        ({"d": {"rel": 0.1, "dist": "x"}}, r"uncertainty\.d\.dist: unknown key"),
        ({"d": {"rel": 0.1, "distribution": "beta"}}, r"uncertainty\.d\.distribution: must be"),
        ({"d": {"rel": 0.1, "sigma": 3.0}}, r"uncertainty\.d\.sigma: only meaningful"),
        ({}, r"uncertainty: declares no uncertain parameter"),
    ],
)
def test_bad_uncertainty_raises_naming_field(spec, match):
    with pytest.raises(InputError, match=match):
        _box(spec)


def test_truncated_normal_stays_in_range_and_centres():
    p = UncertainParameter("Jl", 400.0, 500.0, 463.2, "normal", sigma=10.0)
    u = np.random.default_rng(0).random(20000)
    v = p.from_unit(u)
    assert v.min() >= 400.0 and v.max() <= 500.0
    # mean of a symmetric truncated normal = centre; 20000 draws, sd 10 -> se ~0.07
    assert_allclose(v.mean(), 450.0, atol=0.3)


def test_corners_count_and_values():
    box = _box(
        {
            "Kt": {"rel": 0.3},
            "Kr": {"rel": 0.1},
            "fm": {"rel": 0.1},
            "f": {"low": 0.05, "high": 0.1},
        }
    )
    c = corners(box)
    assert c.n == 16
    got = {tuple(np.round([c.values[n][i] for n in box.names], 9)) for i in range(c.n)}
    assert len(got) == 16  # all distinct corners
    assert_allclose(np.unique(c.values["f"]), [0.05, 0.1], rtol=EXACT)
    sub = corners(box, ("Kt", "Kr"))
    assert sub.n == 4 and np.all(sub.values["f"] == 0.0)  # others nominal


def test_grid_rows_vary_one_parameter():
    box = _box({"Jm": {"rel": 0.05}, "d": {"rel": 0.3}})
    rows = table_rows(box, points=5)
    assert [r.label.split()[0] for r in rows] == ["Jm", "d"]
    assert np.all(rows[0].values["d"] == P.d)
    assert_allclose(rows[1].values["d"][[0, -1]], [0.7 * P.d, 1.3 * P.d], rtol=EXACT)
    with pytest.raises(InputError, match="name: 'Kr' is not uncertain"):
        grid(box, "Kr")


def test_random_and_lhs_seeded_and_in_box():
    box = _box({"Jm": {"rel": 0.05}, "Jl": {"rel": 0.05}, "Kr": {"rel": 0.1}})
    a, b = random_samples(box, 50, seed=7), random_samples(box, 50, seed=7)
    assert np.array_equal(a.values["Jl"], b.values["Jl"])
    lhs = latin_hypercube(box, 40, seed=2)
    for j in range(3):  # one point in each of the 40 strata of every axis
        assert sorted(np.floor(lhs.unit[:, j] * 40).astype(int)) == list(range(40))
    for n in box.names:
        j = box.names.index(n)
        assert lhs.values[n].min() >= box.lows[j] and lhs.values[n].max() <= box.highs[j]
    with pytest.raises(InputError, match="samples: must be an integer >= 1"):
        random_samples(box, 0)


def test_worst_case_finds_interior_and_corner_optimum():
    box = _box({"Jm": {"rel": 0.05}, "Kr": {"rel": 0.1}})
    # a smooth metric with an interior maximum at Kr = 200 and a corner maximum in Jm
    wc = worst_case(box, lambda v: -((v["Kr"] - 200.0) ** 2) + 1e4 * v["Jm"])
    assert_allclose(wc.point["Kr"], 200.0, atol=0.05)  # search tol 1e-3 of the 38.27 range
    assert_allclose(wc.point["Jm"], 1.05 * P.Jm, rtol=1e-9)
    assert wc.corner_values.size == 4 and not wc.unstable


def test_worst_case_nan_counts_as_unstable():
    box = _box({"Kr": {"rel": 0.1}})
    wc = worst_case(box, lambda v: np.where(v["Kr"] > 205.0, np.nan, v["Kr"]))
    assert wc.unstable and np.isnan(wc.value) and wc.point["Kr"] > 205.0
