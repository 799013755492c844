"""Tests of the reproduction of the study's chapter 6 (flexjoint.study.chapter6)."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.study import chapter6 as ch6
from flexjoint.study.claims import STATUSES, claims_summary
from flexjoint.study.printed import inconsistency

#: Print-consistent motor friction (docs/inconsistencies.md#4.3-real-pole: fm ≈ 0.00996).
FM_PRINT = 0.00996
#: Its printed digits: 3 significant ones.
FM_RTOL = 5e-4


def _by_key(claims):
    return {(c.eq, c.quantity): c for c in claims}


def test_print_consistent_fm_reproduces_the_three_printed_real_poles():
    assert_allclose(ch6.print_consistent_fm(), FM_PRINT, rtol=FM_RTOL)
    cl = _by_key(ch6.plant_claims())
    for tag in ("jlmin", "jlmed", "jlmax"):
        assert cl[("6.7–6.9", f"pole_real_{tag}")].status == "explained"
        assert "4.3-real-pole" in cl[("6.7–6.9", f"pole_real_{tag}")].note
        assert cl[("6.7–6.9", f"pole_real_{tag}_fm_fitted")].status == "reproduced"
    # physics with the listed fm: the roots list of docs/inconsistencies.md#4.3-real-pole
    assert_allclose(cl[("6.9", "pole_real_1")].computed, -0.029831, rtol=1e-4)
    assert_allclose(cl[("6.7", "pole_real_1")].computed, -0.10323, rtol=1e-4)


def test_plants_with_fitted_friction_are_reproduced_and_quadratics_explained():
    cl = ch6.plant_claims()
    fitted = [c for c in cl if c.quantity.endswith("_fm_fitted")]
    assert fitted and {c.status for c in fitted} == {"reproduced"}
    quad = [c for c in cl if c.quantity == "pole_pair_1_zeta"]
    assert len(quad) == 3
    assert {c.status for c in quad} == {"explained"}
    assert all("4.3-quadratic" in c.note for c in quad)
    assert all("6.7-repeated-factor" in c.note for c in cl if c.eq == "6.7")


def test_printed_controllers_have_the_standard_form():
    s = ch6.printed_structure()
    # (6.6): z near -0.4, poles -800, -0.2439 and the integrator (printed to 4 digits)
    for tag, z in (("jlmin", -0.396), ("jlmed", -0.3969), ("jlmax", -0.4015)):
        assert_allclose(s[tag]["zero"], z, rtol=1e-9)
        assert_allclose(s[tag]["poles"], [-800.0, -0.2439, 0.0], atol=1e-9)
        assert s[tag]["mismatch"] < 1e-9  # the printed plants are rebuilt from (6.2)-(6.4)
        assert s[tag]["mismatch_physics"] < 5e-4  # fm = 0.00996 physics, 4 printed digits
        assert s[tag]["mismatch_nominal"] > 1.0  # the listed fm: the real pole differs
    assert [s[t]["K"] for t in ("jlmin", "jlmed", "jlmax")] == [475.5, 474.2, 474.91]


def test_real_root_velocity_controllers_state_their_error_and_are_stable():
    rr = ch6._real_root_velocity()
    for r in rr.values():
        assert np.isfinite(r.hinf_error) and r.hinf_error > 0
        assert r.order_after == r.order_before - 1  # the pole pair -> one real pole
    cl = ch6._velocity_claims(rr)
    assert len(cl) == 6 and {c.status for c in cl} == {"reproduced"}
    assert all("||Gc - Gc,rr||inf" in c.note for c in cl)


def test_gp_app1_reproduced_from_the_printed_gp1():
    rr = ch6._real_root_velocity()
    Gpos = ch6._position_plants(rr)
    cl, red_p, _ = ch6._gp1_claims(Gpos["jlmin"])
    app = [c for c in cl if c.quantity.endswith("_gp_app1")]
    assert app and {c.status for c in app} == {"reproduced"}
    assert red_p.hinf_error < 1e-2
    gp1 = _by_key(cl)
    # the computed Gp(1) has the printed gain, fast pole and pair (closed-loop tolerance)
    for q in ("gain_gp1", "pole_real_1_gp1", "pole_pair_1_wn_gp1", "n_poles_gp1"):
        assert gp1[("§6", q)].status == "reproduced", q
    assert gp1[("§6", "zero_real_1_gp1")].status == "explained"  # cause: 6-gp1-controller
    assert "6-gp1-controller" in gp1[("§6", "zero_real_1_gp1")].note


def test_new_inconsistency_ids_are_known():
    for iid in ("6.6-fixed-zero", "6-gp1-controller"):
        assert inconsistency(iid).text


# --------------------------------------------------------------------------- whole chapter


@pytest.fixture(scope="module")
def out6():
    return ch6.chapter6()


@pytest.mark.slow
def test_chapter6_claims_unique_and_statuses(out6):
    keys = Counter((c.eq, c.quantity) for c in out6.claims)
    assert max(keys.values()) == 1
    s = claims_summary(out6.claims)
    assert s["total"] == len(out6.claims) > 100
    assert {c.status for c in out6.claims} <= set(STATUSES)
    for c in out6.claims:
        if c.status == "explained":
            assert "docs/inconsistencies.md#" in c.note


@pytest.mark.slow
def test_chapter6_flexjoint_designs_share_the_form_with_another_zero(out6):
    cl = _by_key(out6.claims)
    assert cl[("6.6", "p1_fix_flexjoint")].status == "reproduced"
    assert cl[("6.6", "p2_fix_flexjoint")].status == "reproduced"
    z = cl[("6.6", "z_fix_flexjoint")]
    # measured by the schedule module on the default config: -0.689438
    assert_allclose(z.computed, -0.689438, rtol=1e-5)
    assert z.status == "explained" and "6.6-fixed-zero" in z.note


@pytest.mark.slow
def test_chapter6_position_designs_verified_on_the_original_plants(out6):
    cl = _by_key(out6.claims)
    for tag in ("jlmin", "jlmed", "jlmax"):
        assert cl[("§6", f"nested_loop_stable_{tag}")].status == "reproduced"
        assert cl[("§6", f"overshoot_{tag}")].status == "reproduced"
        assert cl[("§6", f"rise_time_within_target_{tag}")].status == "reproduced"
        assert cl[("§6", f"nested_loop_stable_{tag}_physics")].status == "reproduced"
    recs = [r for r in out6.syntheses if r.eq == "6.10"]
    assert len(recs) == 3 and all(r.ok for r in recs)
    # the LMI designs pose 1 first; it fails, or its controller admits no Kc under
    # the rule, and the central solver designs that pose (the study's own order)
    assert any("LMI" in a and ("failed" in a or "no Kc" in a) for a in recs[0].attempts)
    assert recs[0].solver == "central"
    blocks = out6.systems["chapter6_section"]
    assert blocks[0][0] == "heading" and "Chapter 6" in blocks[0][1]
    assert len(out6.systems["chapter6_position_steps"]) == 3


@pytest.mark.slow
def test_chapter6_has_no_unexplained_difference(out6):
    # every chapter-6 claim is reproduced, or explained with a cited cause
    bad = [(c.eq, c.quantity) for c in out6.claims if c.status == "differs"]
    assert not bad
    for c in out6.claims:
        if c.status == "explained":
            assert "docs/inconsistencies.md#" in c.note or "explained" in c.note
