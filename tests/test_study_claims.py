"""Tests of flexjoint.study.claims: comparisons, tolerances and JSON output."""

from __future__ import annotations

import dataclasses
import json
import math

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import InputError
from flexjoint.factored import STUDY_MIN_DIGITS, parse_factored
from flexjoint.lti import zpk
from flexjoint.study.claims import (
    STATUSES,
    Claim,
    as_info,
    claims_summary,
    claims_to_records,
    compare,
    compare_printed,
    compare_tf,
    printed_rtol,
    unexplained,
    with_cause,
    write_claims_json,
)
from flexjoint.study.printed import printed_claim, printed_factored

FIELDS = [
    "eq",
    "quantity",
    "thesis",
    "computed",
    "unit",
    "rel_diff",
    "status",
    "tolerance",
    "note",
    "cause",
]
#: exact arithmetic of the difference itself
DIFF_RTOL = 1e-12


def test_claim_has_exactly_the_specified_fields():
    assert [f.name for f in dataclasses.fields(Claim)] == FIELDS


def test_compare_reproduced_within_tolerance():
    c = compare("2.38", "rise_time", 0.132, 0.1324, "s", rtol=printed_rtol("0.132"))
    assert c.status == "reproduced"
    assert_allclose(c.rel_diff, 0.0004 / 0.132, rtol=1e-9)
    assert c.tolerance == printed_rtol("0.132")
    assert c.note.startswith("relative difference")


def test_compare_differs_outside_tolerance():
    c = compare("2.38", "rise_time", 0.132, 0.1326, "s", rtol=printed_rtol("0.132"))
    assert c.status == "differs" and c.rel_diff > c.tolerance


def test_compare_explained_names_the_cause():
    c = compare("4.3", "pole_real_1", -0.3794, -0.0666, "rad/s", 5e-4, explanation="4.3-real-pole")
    assert c.status == "explained"
    assert "4.3-real-pole" in c.note
    # an explanation does not hide a reproduced value
    ok = compare("4.3", "pole_real_1", -0.3794, -0.3794, "rad/s", 5e-4, explanation="x")
    assert ok.status == "reproduced"


def test_compare_thesis_zero_uses_absolute_difference():
    c = compare("2.38", "overshoot", 0.0, 0.004, "%", rtol=0.01, atol=0.01)
    assert c.status == "reproduced" and c.rel_diff == 0.004 and c.tolerance == 0.01
    assert "absolute difference" in c.note
    assert compare("2.38", "overshoot", 0.0, 0.02, "%", rtol=0.01, atol=0.01).status == "differs"


def test_compare_atol_adds_to_relative_tolerance():
    c = compare("x.1", "gain", 2.0, 2.3, "", rtol=0.1, atol=0.2)
    # |diff| = 0.3 <= 0.2 + 0.1 * 2; tolerance stated relative: 0.1 + 0.2 / 2
    assert c.status == "reproduced"
    assert_allclose(c.tolerance, 0.2, rtol=DIFF_RTOL)


def test_compare_non_finite_computed_differs():
    c = compare("4.16", "overshoot", 2.18, float("nan"), "%", 0.01)
    assert c.status == "differs" and math.isnan(c.rel_diff) and "not finite" in c.note
    e = compare("4.16", "overshoot", 2.18, float("inf"), "%", 0.01, explanation="diverged")
    assert e.status == "explained"


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"quantity": "Rise time"}, "quantity"),
        ({"eq": ""}, "eq"),
        ({"thesis": float("nan")}, "thesis"),
        ({"rtol": -1.0}, "rtol"),
        ({"atol": -1.0}, "atol"),
        ({"computed": "1"}, "computed"),
        ({"explanation": ""}, "explanation"),
        ({"unit": None}, "unit"),
    ],
)
def test_compare_rejects_bad_input(kwargs, field):
    args = {
        "eq": "2.38",
        "quantity": "rise_time",
        "thesis": 0.132,
        "computed": 0.13,
        "unit": "s",
        "rtol": 0.01,
    }
    args.update(kwargs)
    with pytest.raises(InputError, match=f"^{field}: "):
        compare(**args)


def test_compare_printed_uses_printed_digits():
    p = printed_claim("3.17", "rise_time")  # 0.0848 s -> half unit 5e-5 s
    assert compare_printed(p, 0.08484).status == "reproduced"
    assert compare_printed(p, 0.08486).status == "differs"
    with pytest.raises(InputError, match="printed"):
        compare_printed(0.0848, 0.0848)  # type: ignore[arg-type]


def test_claims_summary_counts_statuses():
    claims = [
        compare("a.1", "x", 1.0, 1.0, "", 0.0),
        compare("a.1", "y", 1.0, 2.0, "", 0.0),
        compare("a.1", "z", 1.0, 2.0, "", 0.0, explanation="known"),
        compare("a.1", "w", 1.0, 1.0, "", 0.0),
    ]
    assert claims_summary(claims) == {
        "reproduced": 2,
        "differs": 1,
        "explained": 1,
        "info": 0,
        "total": 4,
    }
    assert set(STATUSES) == {"reproduced", "differs", "explained", "info"}


def test_write_claims_json_is_valid_json_without_nan(tmp_path):
    claims = [
        compare("2.38", "rise_time", 0.132, 0.1318, "s", 0.004),
        compare("4.16", "overshoot", 2.18, float("nan"), "%", 0.01),
        compare("2.38", "overshoot", 0.0, float("inf"), "%", 0.0, atol=0.01),
    ]
    path = write_claims_json(claims, tmp_path / "claims.json")
    text = path.read_text(encoding="utf-8")
    for token in ("NaN", "Infinity"):
        assert token not in text
    data = json.loads(text)
    assert isinstance(data, list) and len(data) == 3
    for rec in data:
        assert list(rec) == FIELDS
    assert data[0]["computed"] == 0.1318 and isinstance(data[0]["rel_diff"], float)
    assert data[1]["computed"] is None and data[1]["rel_diff"] is None
    assert "computed=nan" in data[1]["note"] and "written as null" in data[1]["note"]
    assert data[2]["computed"] is None
    # atomic: no temporary file left, and a second write replaces the first
    write_claims_json(claims[:1], path)
    assert len(json.loads(path.read_text())) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["claims.json"]


def test_write_claims_json_rejects_missing_directory_and_bad_items(tmp_path):
    with pytest.raises(InputError, match="path: directory"):
        write_claims_json([], tmp_path / "nope" / "c.json")
    with pytest.raises(InputError, match="claims"):
        claims_to_records([{"eq": "1.1"}])  # type: ignore[list-item]


def test_compare_tf_printed_against_its_own_roots_reproduces_everything():
    thesis = printed_factored("4.10")
    computed = thesis.zpk.to_tf()
    claims = compare_tf("4.10", thesis, computed)
    names = [c.quantity for c in claims]
    assert names[:3] == ["gain", "n_zeros", "n_poles"]
    assert "pole_real_1" in names and "pole_pair_1_wn" in names and "zero_pair_1_zeta" in names
    assert claims_summary(claims)["reproduced"] == len(claims)
    # default tolerance of a real root: the printed digits of its coefficient
    p2439 = next(c for c in claims if c.quantity.startswith("pole_real") and c.thesis == -0.2439)
    assert_allclose(p2439.tolerance, printed_rtol("0.2439", STUDY_MIN_DIGITS), rtol=DIFF_RTOL)


def test_compare_tf_pairs_roots_by_assignment_not_order():
    thesis = parse_factored("10 (s+2) / ((s+1)(s+100)(s^2+2s+101))")
    # computed roots in a scrambled order, one pole off by 1 %
    computed = zpk(10.0, [-2.0], [-101.0, -1 + 10j, -1.0, -1 - 10j])
    claims = {c.quantity: c for c in compare_tf("t.1", thesis, computed, rtol=1e-3)}
    assert claims["pole_real_1"].thesis == -1.0 and claims["pole_real_1"].status == "reproduced"
    assert claims["pole_real_2"].thesis == -100.0 and claims["pole_real_2"].status == "differs"
    assert_allclose(claims["pole_real_2"].rel_diff, 0.01, rtol=1e-9)
    assert claims["pole_pair_1_wn"].status == "reproduced"
    assert_allclose(claims["pole_pair_1_wn"].thesis, math.sqrt(101.0), rtol=DIFF_RTOL)


def test_compare_tf_missing_root_is_reported():
    thesis = parse_factored("1 / (s (s+1)(s+5))")
    computed = control.tf([1.0], [1.0, 1.0, 0.0])  # 1 / (s (s+1)): the pole at -5 is missing
    claims = {c.quantity: c for c in compare_tf("t.2", thesis, computed, rtol=1e-6)}
    assert claims["n_poles"].status == "differs"
    assert (
        claims["pole_origin_1"].status == "reproduced"
        and "absolute" in claims["pole_origin_1"].note
    )
    missing = claims["pole_real_1"]  # printed order: (s+1) first
    assert missing.status == "reproduced"
    assert claims["pole_real_2"].status == "differs" and math.isnan(claims["pole_real_2"].computed)


def test_compare_tf_needs_rtol_without_printed_digits():
    G = control.tf([1.0], [1.0, 1.0])
    with pytest.raises(InputError, match="rtol"):
        compare_tf("t.3", G, G)
    claims = compare_tf("t.3", G, G, rtol=1e-9)
    assert claims_summary(claims)["reproduced"] == len(claims)
    with pytest.raises(InputError, match="thesis_tf"):
        compare_tf("t.3", "1/(s+1)", G, rtol=1e-9)  # type: ignore[arg-type]


def test_compare_tf_recomputed_closed_loop_against_printed_414():
    # independent computation: close the printed loop (4.15) in state space, T = L/(1+L),
    # and check it against the printed (4.14); the study rounds to 4-5 digits (SPEC §12)
    L = control.ss(printed_factored("4.15").tf())
    T = control.feedback(L, 1)
    claims = compare_tf("4.14", printed_factored("4.14"), T, rtol=2e-3)
    bad = [c for c in claims if c.status != "reproduced"]
    assert not bad, bad
    poles = np.sort(np.asarray(T.poles()).real)
    assert_allclose(poles, [-786.8, -12.58, -0.8697], rtol=2e-3)


def test_cause_keeps_differs_and_explanation_sets_cause():
    d = compare("5.7", "stable", 1.0, 0.0, "", 0.0, cause="closed-loop poles 116.6 ± 206.3j")
    assert d.status == "differs" and d.cause == "closed-loop poles 116.6 ± 206.3j"
    e = compare("4.3", "pole_real_1", -0.3794, -0.0666, "rad/s", 5e-4, explanation="4.3-real-pole")
    assert e.status == "explained" and e.cause == "4.3-real-pole"
    # a reproduced value carries no cause, whatever is passed
    assert compare("a.1", "x", 1.0, 1.0, "", 0.0, cause="irrelevant").cause == ""
    with pytest.raises(InputError, match="cause"):
        compare("a.1", "x", 1.0, 2.0, "", 0.0, cause=3)  # type: ignore[arg-type]


def test_unexplained_lists_only_differing_claims_without_cause():
    a = compare("a.1", "x", 1.0, 2.0, "", 0.0)
    b = with_cause([compare("a.1", "y", 1.0, 2.0, "", 0.0)], "a different plant")[0]
    c = compare("a.1", "z", 1.0, 1.0, "", 0.0)
    assert [x.quantity for x in unexplained([a, b, c])] == ["x"]
    assert b.status == "differs" and b.cause == "a different plant"
    # with_cause does not overwrite an existing cause, nor touch other statuses
    assert with_cause([b], "other")[0].cause == "a different plant"
    assert with_cause([c], "other")[0].cause == ""
    with pytest.raises(InputError, match="cause"):
        with_cause([a], " ")


def test_as_info_keeps_numbers_and_says_whether_within_tolerance():
    ok = compare("2.34", "pole_real_1", -1.0, -1.0, "rad/s", 1e-3)
    bad = compare("2.34", "pole_real_2", -1.0, -3.0, "rad/s", 1e-3)
    i_ok, i_bad = as_info([ok, bad], "solver outputs are not unique")
    assert i_ok.status == i_bad.status == "info"
    assert i_ok.note.startswith("within tolerance") and i_bad.note.startswith("outside")
    assert i_bad.computed == -3.0 and i_bad.cause == "solver outputs are not unique"
    assert unexplained([i_bad]) == []
    assert claims_summary([i_ok, i_bad])["info"] == 2
