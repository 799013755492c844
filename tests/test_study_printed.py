"""Tests of flexjoint.study.printed: the study's printed data and its loader."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import InputError
from flexjoint.factored import STUDY_MIN_DIGITS, _normalise, printed_rtol
from flexjoint.study import printed
from flexjoint.study.claims import ORIGIN_ATOL, claims_summary, compare_printed
from flexjoint.study.printed import (
    CHAPTERS,
    inconsistency,
    load_chapter,
    load_common,
    printed_claim,
    printed_claims,
    printed_entry,
    printed_factored,
    printed_tf,
)

#: roots from python-control's polynomial vs the factor-by-factor roots: the
#: printed polynomials span 1e-7 .. 1e9, so compare relative to the largest root
POLY_ROOT_RTOL = 1e-6
ALL_TFS = [t for n in CHAPTERS for t in load_chapter(n).tfs]
SPEC_PATH = Path(__file__).resolve().parents[2] / "shared" / "SPEC.md"


@pytest.mark.parametrize("entry", ALL_TFS, ids=lambda t: t.key)
def test_every_printed_tf_parses_and_builds_a_transfer_function(entry):
    f = entry.factored
    G = entry.tf()
    # the TF's poles (np.roots of its denominator) are the factors' roots
    scale = max(1.0, float(np.max(np.abs(f.zpk.poles), initial=1.0)))
    got = np.sort_complex(np.asarray(G.poles(), complex))
    want = np.sort_complex(f.zpk.poles)
    assert got.size == want.size
    for w in want:
        assert np.min(np.abs(got - w)) <= POLY_ROOT_RTOL * scale
    assert_allclose(float(G.num[0][0][0]) / float(G.den[0][0][0]), f.gain, rtol=1e-12)


@pytest.mark.parametrize("entry", ALL_TFS, ids=lambda t: t.key)
def test_properness_where_it_should_be(entry):
    # plants, controllers, solver outputs, loops and synthesis weights are proper;
    # only the W2 weights (with the zeros of WT) are improper (SPEC §4, §5)
    if entry.role == "weight" and entry.name == "W2":
        assert entry.factored.relative_degree < 0
    else:
        assert entry.factored.relative_degree >= 0


@pytest.mark.skipif(not SPEC_PATH.exists(), reason="SPEC.md not available")
@pytest.mark.parametrize("entry", [t for t in ALL_TFS if not t.reconstructed], ids=lambda t: t.key)
def test_transcription_appears_verbatim_in_spec(entry):
    # second pass of the transcription: every expression (not marked
    # reconstructed) occurs in SPEC.md once "·10⁴" -> "e4", "²" -> "^2" and blanks are removed
    spec = _normalise(SPEC_PATH.read_text(encoding="utf-8"))[0].replace(" ", "").replace("`", "")
    expr = _normalise(entry.expr)[0].replace(" ", "")
    assert expr in spec


def test_reconstructed_entries_are_the_ones_spec_states_in_words():
    # (3.1), (3.5), (4.17–4.18) are described in words, (6.7–6.9) by their factors
    keys = {t.key for t in ALL_TFS if t.reconstructed}
    assert keys == {
        "3.1/Gv",
        "3.5/Gc_v0",
        "4.17–4.18/Gp",
        "6.7/Gp_Jlmin",
        "6.8/Gp_Jlmed",
        "6.9/Gp_Jlmax",
    }


@pytest.mark.skipif(not SPEC_PATH.exists(), reason="SPEC.md not available")
def test_claim_values_and_labels_appear_in_spec():
    spec = SPEC_PATH.read_text(encoding="utf-8")
    for c in printed_claims():
        assert c.text.lstrip("-") in spec, c
        assert c.eq.startswith("§") or c.eq in spec, c


def test_219_printed_roots_match_roots_of_printed_219():
    # consistency of the study with itself: the roots (2.20–2.24) listed for (2.19)
    # are the roots of the printed (2.19), to the printed digits
    f = printed_factored("2.19")
    zeros, poles = f.zpk.zeros, f.zpk.poles
    zu = zeros[np.argmax(zeros.imag)]
    pu = poles[np.argmax(poles.imag)]
    computed = {
        "zero_pair_real": zu.real,
        "zero_pair_imag": zu.imag,
        "pole_origin": float(np.min(np.abs(poles))),
        "pole_real_1": float(poles[np.argmin(np.abs(poles + 1.0))].real),
        "pole_pair_real": pu.real,
        "pole_pair_imag": pu.imag,
        "zeta": -pu.real / abs(pu),
        "omega_n": abs(pu),
    }
    claims = []
    for q, v in computed.items():
        p = printed_claim("2.20–2.24", q)
        # to the printed digits, counting at least 4 significant digits ("-1" as -1.000)
        rtol = printed_rtol(p.text, STUDY_MIN_DIGITS)
        claims.append(compare_printed(p, v, rtol=rtol, atol=ORIGIN_ATOL if p.value == 0 else 0.0))
    for c in claims:
        assert c.tolerance <= 0.5e-3 or c.thesis == 0.0
    assert claims_summary(claims)["reproduced"] == len(computed), [
        c for c in claims if c.status != "reproduced"
    ]


def test_printed_gain_ratios_equal_printed_kc():
    # consistency checks between printed numbers (SPEC §6): Gc = Kc · (post-processed solver output)
    rt = 2e-3  # 4-5 printed digits on both gains
    assert_allclose(printed_factored("3.7").gain / printed_factored("3.5").gain, 35.0, rtol=rt)
    assert_allclose(printed_factored("4.23").gain / printed_factored("4.21").gain, 1.8, rtol=rt)
    assert_allclose(printed_factored("2.36").gain / printed_factored("2.34").gain, 1.88, rtol=rt)
    # (4.13): the fast pole 9474 replaced by 800 at equal high-frequency gain, then Kc = 1.2
    assert_allclose(
        printed_factored("4.10").gain * 800 / 9474 * 1.2, printed_factored("4.13").gain, rtol=rt
    )


def test_kc_per_chapter_as_printed_in_spec():
    # SPEC §6: Kc = 1.88 (2.36), 35 (3.7), 2.2 (3.15), 1.2 (4.13), 1.8 (4.23), 1.2/0.4 (5.2/5.3)
    assert load_chapter(2).kc == {"2.36": 1.88}
    assert load_chapter(3).kc == {"3.7": 35.0, "3.15": 2.2}
    assert load_chapter(4).kc == {"4.13": 1.2, "4.23": 1.8}
    assert load_chapter(5).kc == {"5.2": 1.2, "5.3": 0.4}
    assert load_chapter(6).kc == {}


def test_lookup_by_eq_name_and_dash_spelling():
    assert printed_entry("3.3", "W1").name == "W1"
    assert printed_entry("3.3/W2").name == "W2"
    assert printed_entry("(4.10)").eq == "4.10"
    assert printed_entry("2.29-2.30").eq == "2.29–2.30"
    assert printed_claim("2.20-2.24", "zeta").value == 0.1072
    assert load_chapter(4).tf("4.9", "W2mod").dcgain() == pytest.approx(1 / 1.0487, rel=1e-12)


def test_unknown_eq_raises_with_close_matches():
    with pytest.raises(
        InputError, match="eq: no printed transfer function '4.01'.*close matches: 4.2"
    ):
        printed_tf("4.01")
    with pytest.raises(InputError, match="close matches"):
        load_chapter(3).entry("3.77")
    with pytest.raises(InputError, match="no printed claim"):
        printed_claim("2.38", "risetime")


def test_ambiguous_eq_requires_name():
    with pytest.raises(InputError, match=r"name: .*several transfer functions \(W1, W2\)"):
        printed_tf("3.3")


def test_load_chapter_rejects_unknown_chapter():
    with pytest.raises(InputError, match=r"chapter: must be one of \[2, 3, 4, 5, 6\]"):
        load_chapter(7)


def test_common_specs_and_inconsistencies():
    c = load_common()
    # SPEC §3: ramp error <= 1e-4, overshoot <= 0.1, tr <= 0.5 s, ts,5% <= 1.5 s;
    # position loops tr <= 0.2 s
    assert c.specs["ramp_error_max"].value == 1e-4
    assert c.specs["overshoot_max"].value == 0.1
    assert c.specs["rise_time_max"].value == 0.5
    assert c.specs["settling_time_max"].value == 1.5
    assert c.specs_position["rise_time_max"].value == 0.2
    for iid in (
        "4.3-real-pole",
        "6.7-repeated-factor",
        "wc-formula-typo",
        "2.27-zeta2",
        "kt-unknown",
    ):
        assert inconsistency(iid).text
    with pytest.raises(InputError, match="unknown inconsistency"):
        inconsistency("4.3-real")


def test_printed_claims_are_well_formed():
    claims = printed_claims()
    keys = [(c.eq, c.quantity) for c in claims]
    assert len(keys) == len(set(keys))
    for c in claims:
        assert math.isfinite(c.value) and float(c.text) == c.value
        assert c.unit in {"", "%", "s", "rad/s", "dB"}
        assert 0.0 <= c.rtol <= 0.5


def test_entry_validation_names_the_field():
    good = {"eq": "9.1", "name": "G", "role": "plant", "expr": "1/(s+1)", "description": "x"}
    assert printed._tf_entry(9, "t", good).factored.zpk.poles.tolist() == [-1.0]
    with pytest.raises(InputError, match=r"t: unknown keys \['colour'\]"):
        printed._tf_entry(9, "t", {**good, "colour": "red"})
    with pytest.raises(InputError, match="t.role: must be one of"):
        printed._tf_entry(9, "t", {**good, "role": "toy"})
    with pytest.raises(InputError, match="t.eq: not an equation label"):
        printed._tf_entry(9, "t", {**good, "eq": "nine"})
    with pytest.raises(InputError, match=r"t.expr: expected '\)'"):
        printed._tf_entry(9, "t", {**good, "expr": "1/(s+1"})
    claim = {"eq": "9.1", "quantity": "rise_time", "value": "0.1", "unit": "s", "description": "x"}
    with pytest.raises(InputError, match="c.value: not a number"):
        printed._claim_entry(9, "c", {**claim, "value": "fast"})
    with pytest.raises(InputError, match="c.quantity: must be snake_case"):
        printed._claim_entry(9, "c", {**claim, "quantity": "Rise Time"})
