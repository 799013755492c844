"""Tests of the machine-checked reproduction of the study, chapters 2–6 (SPEC §2–§9, §12)."""

from __future__ import annotations

import inspect
import json
import math
from html.parser import HTMLParser

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.analysis.loops import LoopBlocks, nested_loop, velocity_loop
from flexjoint.errors import InputError
from flexjoint.factored import parse_factored
from flexjoint.lti import zpk
from flexjoint.models import load_parameter_set, motorlink_ss
from flexjoint.study import chapter2 as reproduce_ch2
from flexjoint.study import chapter5 as reproduce_ch5
from flexjoint.study import report as reproduce_report
from flexjoint.study.chapter4 import implied_kt, plant_claims, short_horizon_metrics
from flexjoint.study.claims import STATUSES, compare, unexplained
from flexjoint.study.printed import printed_claim, printed_tf
from flexjoint.study.reproduce import (
    CHAPTERS,
    ChapterOutput,
    explain,
    metric_claims,
    reduced_factored,
    reproduce,
    spec_claims,
    structure_note,
)

#: Fields of every record of claims.json (the brief / flexjoint.study.claims.Claim).
FIELDS = {
    "eq",
    "quantity",
    "thesis",
    "computed",
    "unit",
    "rel_diff",
    "status",
    "note",
    "tolerance",
    "cause",
}
#: SPEC §5 notes: γ_opt of the chapter-4 velocity problem; the brief asks 1 %.
CH4_GAMMA, GAMMA_RTOL = 0.95356, 0.01
#: The brief: the (2.38) rise time must reproduce within 1 %.
RISE_RTOL = 0.01


# --------------------------------------------------------------------------- fast unit tests


def test_spec_claims_reproduced_to_printed_digits():
    claims = {c.quantity: c for c in spec_claims()}
    for q in (
        "zeta",
        "tp0",
        "tp0_db",
        "sp0",
        "sp0_db",
        "omega_n1",
        "omega_c1",
        "omega_n2",
        "omega_c2",
    ):
        assert claims[q].status == "reproduced", claims[q]
    # SPEC §3: the printed sqrt(1 - 4ζ⁴) does not give 1.79 -> explained by the typo id
    typo = claims["omega_c1_printed_formula"]
    assert typo.status == "explained" and "wc-formula-typo" in typo.note


def test_reduced_factored_cancels_near_pairs_unless_printed_keeps_them():
    sys = zpk(2.0, [-1.0005, -3.0], [-1.0, -5.0, 0.0])
    f = reduced_factored(sys)
    assert_allclose(sorted(-f.zpk.poles.real), [0.0, 5.0], atol=1e-9)
    # a printed doublet (s+1.0005)/(s+1) is kept when the print keeps it
    like = parse_factored("2 (s+1.0005)(s+3) / (s (s+1)(s+5))")
    assert len(reduced_factored(sys, like=like).zpk.poles) == 3


def test_explain_only_touches_differing_claims_and_validates_id():
    ok = compare("2.38", "rise_time", 0.132, 0.1321, "s", 0.01)
    bad = compare("4.3", "pole_real_1", -0.3794, -0.0666, "rad/s", 5e-4)
    out = explain([ok, bad], "4.3-real-pole", "test detail")
    assert [c.status for c in out] == ["reproduced", "explained"]
    assert "4.3-real-pole" in out[1].note and "test detail" in out[1].note
    with pytest.raises(InputError, match="unknown inconsistency"):
        explain([bad], "no-such-id")


def test_structure_note_reports_same_cancellation():
    G = parse_factored("1 (s+2) / ((s+1)(s+3))")
    K = parse_factored("5 (s+1) / (s (s+2))")
    note = structure_note(K, K, G)
    assert "computed [-1], printed [-1] (same)" in note
    assert "plant zeros cancelled by controller poles: computed [-2], printed [-2] (same)" in note


def test_metric_claims_printed_closed_loop_2_37():
    # the printed (2.37) itself: (2.38) claims ŝ = 0 %, tr = 0.132 s
    claims, m = metric_claims("2.38", printed_tf("2.37"), "", "printed closed loop")
    assert [c.status for c in claims] == ["reproduced", "reproduced"]
    assert_allclose(m.rise_time, 0.132, rtol=RISE_RTOL)


def test_implied_kt_from_printed_gains():
    # SPEC §2.4: (4.15) implies Kt·Gs·Gf ≈ 1.0536 = 10398 / (134.22·73.529)
    assert_allclose(implied_kt(), 10398 / (134.22 * 73.529), rtol=1e-12)


def test_chapter4_plant_claims_real_pole_explained_and_4_26_reproduced():
    claims = plant_claims()
    real = next(c for c in claims if c.eq == "4.3" and c.quantity == "pole_real_1")
    assert real.status == "explained" and "4.3-real-pole" in real.note
    assert_allclose(real.computed, -0.0666, rtol=1e-3)  # SPEC §12 / (4.5)
    assert {c.status for c in claims if c.eq == "4.26"} == {"reproduced"}
    assert next(c for c in claims if c.eq == "4.5").status == "reproduced"


def test_short_horizon_metrics_reproduce_lower_overshoot():
    # SPEC §8: (4.14) has a true overshoot ≈ 3.3 %; against a last sample it reads 2.18 %
    T = printed_tf("4.14")
    th, tr = short_horizon_metrics(T, 0.0218)
    assert 0.2 < th < 5.0
    assert tr > 0.14
    assert np.isnan(short_horizon_metrics(control.tf([1.0], [1.0, 1.0]), 0.01)[0])


def test_reproduce_bad_arguments_raise(tmp_path):
    with pytest.raises(InputError, match="chapters"):
        reproduce(tmp_path, chapters=(7,))
    with pytest.raises(InputError, match="chapters"):
        reproduce(tmp_path, chapters=(5, 5))
    with pytest.raises(InputError, match="progress"):
        reproduce(tmp_path, chapters=(2,), progress="yes")
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(InputError, match="out_dir"):
        reproduce(f)


def test_failure_midway_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.setattr(reproduce_ch2, "chapter2", ChapterOutput)

    def boom(_outputs):
        raise RuntimeError("figure failed")

    monkeypatch.setattr(reproduce_report, "build_figures", boom)
    with pytest.raises(RuntimeError, match="figure failed"):
        reproduce(tmp_path, chapters=(2,))
    assert not (tmp_path / "claims.json").exists()
    assert not (tmp_path / "report.html").exists()


# --------------------------------------------------------------------------- chapter 5

#: Structure claims match within 1 % (flexjoint.study.reproduce.STRUCTURE_RTOL).
STRUCT_RTOL = 0.01
#: Points per Table 5.1 row in the fast chapter-5 run (the CLI uses reproduce_ch5.POINTS).
FAST_POINTS = 2


def test_default_chapters_include_5_and_6():
    assert CHAPTERS == (2, 3, 4, 5, 6)
    assert inspect.signature(reproduce).parameters["chapters"].default == CHAPTERS


def test_chapter5_weight_claims_from_the_specs():
    got = {c.quantity: c for c in reproduce_ch5.weight_claims()}
    # (1.15): ω2 = sqrt(ω1 Sp0 / a) with ω1 = 2e-5, a = 1e-4, Sp0 = 1.3611 (SPEC §3, §6)
    assert_allclose(got["omega_2"].computed, math.sqrt(2e-5 * 1.3611 / 1e-4), rtol=1e-4)
    assert got["omega_2"].thesis == printed_claim("5.5", "omega_2").value
    assert all(c.status == "reproduced" for c in got.values()), [
        c for c in got.values() if c.status != "reproduced"
    ]


def test_chapter5_structure_claims_find_the_5_7_mismatch():
    got = {(c.eq, c.quantity): c for c in reproduce_ch5.structure_claims()}
    # independent: T_v of (5.6) on the printed plant (4.3), Kt = 1.0536 (SPEC §6, §7)
    v = velocity_loop(printed_tf("4.3"), printed_tf("5.6"), LoopBlocks(Kt=1.0536))
    slow = min((p for p in v.poles if abs(p.imag) < 1e-9 and abs(p) > 0.5), key=abs)
    c = got[("5.7", "zero_cancels_tv_pole_3")]
    assert c.status == "differs"
    assert_allclose(c.computed, slow.real, rtol=1e-6)  # the uncancelled pole ≈ −0.8697
    assert "denominator of (5.3)" in c.note
    assert got[("5.7", "pole_cancels_tv_zero_1")].status == "differs"
    # (5.3) does cancel its own velocity loop (5.2); the controllers carry an integrator
    for q in ("zero_cancels_tv_pole_1", "zero_cancels_tv_pole_2", "zero_cancels_tv_pole_3"):
        assert got[("5.3", q)].status == "reproduced", q
    for eq in ("5.2", "5.6"):
        assert got[(eq, "n_integrators")].status == "reproduced"
        real = got[(eq, "zero_cancels_plant_pole_real_2_physics_plant")]
        assert real.status == "explained" and "4.3-real-pole" in real.note
    assert_allclose(got[("5.2", "w1mod_pole")].computed, -0.1 * 2.4388, rtol=STRUCT_RTOL)


def test_chapter5_velocity_controller_5_6_is_4_13_with_a_moved_fast_pole():
    # SPEC §6: (4.13) gain 134.22, pole 800; (5.6) gain 151, pole 900; same other roots
    (c,) = reproduce_ch5.derivation_claims()
    assert_allclose(c.computed, 134.22 * 900 / 800, rtol=1e-12)
    assert c.status == "reproduced" and "agree within 0 " in c.note


def test_chapter5_resynthesis_has_the_printed_structure_but_not_the_gain():
    claims, rec = reproduce_ch5.resynthesis_claims()
    got = {(c.eq, c.quantity): c for c in claims}
    # lower bound: T(0) = 1 (integrator), so γ >= |W2mod| = 1/Tp0 = 1/1.0487 (SPEC §3, §5)
    assert rec.ok and rec.gamma_opt >= (1 / 1.0487) * (1 - 1e-6)
    assert_allclose(rec.gamma_opt, 1 / 1.0487, rtol=GAMMA_RTOL)
    # the weights imply the printed cancellations and the W1mod pole −0.1 ωc (1.27)
    for q in ("zero_real_1", "zero_pair_1_wn", "pole_real_2", "pole_pair_1_wn", "pole_pair_1_zeta"):
        assert got[("5.2", f"{q}_resynthesis")].status == "reproduced", q
    assert got[("5.2", "zero_real_2_resynthesis")].status == "differs"  # the free zero
    kc = got[("5.4", "kc")]
    print(f"\n(5.4) Kc implied by (5.2) for the central controller: {kc.computed:.4g}")
    assert kc.thesis == 1.2 and kc.status == "differs" and "not unique" in kc.note
    assert not any(q.startswith("pole_origin") for _, q in got)  # imposed, not claimed


@pytest.fixture(scope="module")
def run5(tmp_path_factory):
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(reproduce_ch5, "POINTS", FAST_POINTS)
        messages: list[str] = []
        r = reproduce(tmp_path_factory.mktemp("repro5"), chapters=(5,), progress=messages.append)
    print(f"\nreproduce(chapters=(5,)): {r.summary}, {r.timings['total']:.1f} s")
    return r, messages


def test_chapter5_claims_json(run5):
    r, messages = run5
    assert any("chapter 5" in m for m in messages)
    records = json.loads(r.paths["claims_json"].read_text(encoding="utf-8"))
    ch5 = [x for x in records if x["eq"].startswith(("5.", "Table 5.1"))]
    assert len(ch5) > 40
    for rec in ch5:
        assert set(rec) == FIELDS and rec["status"] in STATUSES
        if rec["status"] != "reproduced":
            assert rec["note"]
    keys = [(x["eq"], x["quantity"]) for x in records]
    assert len(keys) == len(set(keys))  # (eq, quantity) identifies a claim
    # Solution II: unstable, with the closed-loop poles (independent nested loop)
    p = load_parameter_set("comau_axis1")
    nl = nested_loop(motorlink_ss(p), printed_tf("5.6"), printed_tf("5.7"), LoopBlocks(Kt=1.0536))
    bad = nl.position.poles[nl.position.poles.real >= 0]
    rec = next(x for x in records if (x["eq"], x["quantity"]) == ("5.7", "nested_loop_stable"))
    assert rec["status"] == "differs" and rec["computed"] == 0.0
    assert f"{bad[0].real:.6g}" in rec["note"] and f"{abs(bad[0].imag):.6g}" in rec["note"]
    rob = next(x for x in records if (x["eq"], x["quantity"]) == ("5.2–5.3", "robust_in_overshoot"))
    assert rob["status"] == "reproduced" and "criterion" in rob["note"]


def test_chapter5_report_section(run5):
    r, _ = run5
    text = r.paths["report_html"].read_text(encoding="utf-8")
    assert "Chapter 5: robustness of the printed controller pairs" in text
    for caption in ("chapter 4 (4.13)/(4.23)", "solution I (5.2)/(5.3)", "solution II (5.6)/(5.7)"):
        assert f"{caption}: Table 5.1 rows and corners" in text
    assert "nominal nested loop NOT STABLE" in text
    assert "does not stabilise the loop it is meant for" in text
    assert len(r.figures) == 1 and "Table 5.1" in r.figures[0]
    assert [x.eq for x in r.syntheses] == ["5.2"]
    p = _Counter()
    p.feed(text)
    p.close()
    assert p.tags.get("figure", 0) == 1


# --------------------------------------------------------------------------- full run (slow)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    messages: list[str] = []
    r = reproduce(tmp_path_factory.mktemp("repro"), progress=messages.append)
    print(f"\nreproduce: {r.summary}, {r.timings['total']:.1f} s")
    return r, messages


def _claim(r, eq, quantity):
    hits = [c for c in r.claims if c.eq == eq and c.quantity == quantity]
    assert len(hits) == 1, (eq, quantity, len(hits))
    return hits[0]


@pytest.mark.slow
def test_claims_json_records_have_all_fields(run):
    r, messages = run
    records = json.loads(r.paths["claims_json"].read_text(encoding="utf-8"))
    assert len(records) == r.summary["total"] == len(r.claims) > 100
    for rec in records:
        assert set(rec) == FIELDS
        assert rec["status"] in STATUSES
    assert any("chapter 4" in m for m in messages)
    assert any("chapter 5" in m for m in messages)


@pytest.mark.slow
def test_headline_claims(run):
    r, _ = run
    assert {c.status for c in r.claims if c.eq == "2.19"} == {"reproduced"}
    assert {c.status for c in r.claims if c.eq == "4.26"} == {"reproduced"}
    real = _claim(r, "4.3", "pole_real_1")
    assert real.status == "explained" and "4.3-real-pole" in real.note
    rise = _claim(r, "2.38", "rise_time")
    assert rise.status == "reproduced"
    assert_allclose(rise.computed, 0.132, rtol=RISE_RTOL)  # (2.38), the brief's 1 %
    g = _claim(r, "4.10", "gamma_opt")
    assert_allclose(g.computed, CH4_GAMMA, rtol=GAMMA_RTOL)  # SPEC §5 notes
    kt = _claim(r, "4.15", "kt_gs_gf")
    assert kt.status == "explained" and "kt-unknown" in kt.note
    for q in ("zeta", "tp0", "sp0", "omega_n1", "omega_c1", "omega_n2", "omega_c2"):
        assert next(c for c in r.claims if c.quantity == q and c.eq in ("§3", "1.11")).status == (
            "reproduced"
        )
    ov = _claim(r, "4.16", "overshoot")
    assert ov.status == "explained" and "4.16-short-horizon-overshoot" in ov.note
    # finding: (4.22) and the (4.24) poles follow if Kt·Gs·Gf enters the position loop twice
    hyp = _claim(r, "4.22", "rise_time_kt_twice")
    assert hyp.status == "reproduced" and "HYPOTHESIS" in hyp.note
    assert _claim(r, "4.24", "pole_real_3_kt_twice").status == "reproduced"
    p3 = _claim(r, "4.24", "pole_real_3")
    assert p3.status == "explained" and "4.24-kt-counted-twice" in p3.cause


@pytest.mark.slow
def test_statuses_allowed_and_explained_have_notes(run):
    r, _ = run
    for c in r.claims:
        assert c.status in STATUSES
        if c.status == "explained":
            assert "explained:" in c.note
    assert set(r.summary) == {*STATUSES, "total"}
    assert sum(r.summary[s] for s in STATUSES) == r.summary["total"]


@pytest.mark.slow
def test_physics_and_printed_plants_are_separate_claims(run):
    r, _ = run
    a = _claim(r, "4.16", "rise_time")
    b = _claim(r, "4.16", "rise_time_physics_plant")
    assert "printed plant (4.3)" in a.note and "physics plant" in b.note
    c = _claim(r, "2.38", "rise_time_on_printed_plant")
    assert "printed plant (2.28)" in c.note


class _Counter(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.tags: dict[str, int] = {}
        self.classes: set[str] = set()

    def handle_starttag(self, tag, attrs):
        self.tags[tag] = self.tags.get(tag, 0) + 1
        for k, v in attrs:
            if k == "class" and v:
                self.classes.update(v.split())


@pytest.mark.slow
def test_report_html_has_claims_table_and_figures(run):
    r, _ = run
    text = r.paths["report_html"].read_text(encoding="utf-8")
    p = _Counter()
    p.feed(text)
    p.close()
    assert "claims" in p.classes
    assert p.tags.get("figure", 0) == len(r.figures) >= 5
    assert p.tags.get("svg", 0) >= len(r.figures)
    assert p.tags.get("tr", 0) > r.summary["total"]
    assert "4.3-real-pole" in text


@pytest.mark.slow
def test_central_controller_has_the_printed_structure(run):
    # (4.10): the central controller cancels the plant's resonant pair and zeros like the print
    r, _ = run
    for q in (
        "zero_pair_1_wn_lmi_central",
        "pole_pair_1_wn_lmi_central",
        "pole_real_2_lmi_central",
    ):
        c = _claim(r, "4.10", q)  # root comparisons of a solver output are information
        assert c.status == "info" and c.note.startswith("within tolerance"), q
    rec = next(s for s in r.syntheses if s.eq == "4.10")
    assert "plant zeros cancelled by controller poles: computed [pair" in rec.structure
    # its invariants: the printed cancellations and γ within 5 % (docs: solver-output-not-unique)
    assert _claim(r, "4.10", "cancellation_mismatch_lmi_central").status == "reproduced"
    assert _claim(r, "4.10", "gamma_printed_controller_lmi_central").status == "reproduced"


@pytest.mark.slow
def test_synthesis_records(run):
    r, _ = run
    eqs = {s.eq for s in r.syntheses}
    assert {"2.34", "2.32", "3.4", "3.13", "4.10", "4.20"} <= eqs
    for s in r.syntheses:
        assert s.attempts  # what was tried is always recorded
        if s.ok:
            assert s.gamma >= s.gamma_opt * (1 - 1e-6)


@pytest.mark.slow
def test_whole_reproduction_has_no_differing_claim_without_cause(run):
    # the acceptance of issue 13 item 6, over every chapter
    r, _ = run
    bad = [(c.eq, c.quantity) for c in unexplained(r.claims)]
    assert bad == []
    for c in r.claims:
        if c.status in ("explained", "differs", "info"):
            assert c.cause.strip(), (c.eq, c.quantity)
    records = json.loads(r.paths["claims_json"].read_text(encoding="utf-8"))
    assert all(x["cause"] for x in records if x["status"] == "differs")
    text = r.paths["report_html"].read_text(encoding="utf-8")
    assert "differs, no known cause" in text and "root-by-root comparison" in text


@pytest.mark.slow
def test_named_claims_of_issue_13_are_resolved(run):
    r, _ = run
    # (2.32): with the study's PD-weighted WT the overshoot is near the print's, but the
    # controller is not printed and depends on the solver (12.3 % LMI, 13.05 % central)
    ov = _claim(r, "2.32", "overshoot")
    assert ov.status in ("reproduced", "differs")
    assert ov.status == "reproduced" or "not unique" in ov.cause
    assert_allclose(ov.computed, 13.1, rtol=0.1)  # printed 13.1 %; solver spread measured ~6 %
    tr = _claim(r, "2.32", "rise_time")
    assert tr.status == "explained" and "rise-time-definition" in tr.cause
    # (3.10): the printed rise time is the 0 -> 100 % one
    tr = _claim(r, "3.10", "rise_time")
    assert tr.status == "explained" and "rise-time-definition" in tr.cause
    assert_allclose(tr.computed, 0.0291, rtol=0.01)  # 10-90 %, inconsistencies.md table
    # (3.4), (3.13): solved (by the LMI since its retry of issue 13, else the central
    # fallback), invariants finite
    for eq in ("3.4", "3.13"):
        rec = next(s for s in r.syntheses if s.eq == eq)
        assert rec.ok and rec.solver in ("lmi", "central"), rec.attempts
        g = _claim(r, eq, "gamma_printed_controller")
        assert np.isfinite(g.computed) and np.isfinite(g.thesis)
        assert g.computed <= rec.gamma * (1 + 1e-9)
        assert not any(c.eq == eq and c.quantity == "gain" and c.status != "info" for c in r.claims)
    # (3.13) has the printed cancellation structure
    # (the central controller at the LMI's γ reproduces it; the LMI controller, which
    # solves (3.13) since the LMI fixes of issue 13, need not: the problem is
    # degenerate, its optimum fixes no loop shape away from DC, and the claim says so)
    assert _claim(r, "3.13", "cancellation_mismatch_lmi_central").status == "reproduced"
    main = _claim(r, "3.13", "cancellation_mismatch")
    assert main.status == "reproduced" or "solver-output-not-unique" in main.cause


def _fake_reproduction(claims):
    from flexjoint.study.claims import claims_summary
    from flexjoint.study.reproduce import Reproduction

    return Reproduction(claims, claims_summary(claims), {}, [], [], {})


@pytest.mark.parametrize(
    ("cause", "rc"), [("a known cause", 0), ("", 1)], ids=["with-cause", "without-cause"]
)
def test_cli_reproduce_exit_status_follows_unexplained_claims(
    tmp_path, monkeypatch, capsys, cause, rc
):
    from flexjoint.cli.main import main
    from flexjoint.study import reproduce as reproduce_mod

    claims = [
        compare("2.38", "rise_time", 0.132, 0.1321, "s", 0.01),
        compare("5.7", "nested_loop_stable", 1.0, 0.0, "", 0.0, cause=cause),
    ]
    monkeypatch.setattr(reproduce_mod, "reproduce", lambda *a, **k: _fake_reproduction(claims))
    assert main(["reproduce", "--out", str(tmp_path / "r"), "--quiet"]) == rc
    out = capsys.readouterr().out
    assert "2 claims: 1 reproduced, 1 differs" in out
    assert ("without a known cause: (5.7) nested_loop_stable" in out) == (rc == 1)
