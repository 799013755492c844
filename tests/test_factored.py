"""Tests of flexjoint.factored: parsing, roots, printing and grouping of roots."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import InputError
from flexjoint.factored import (
    Factor,
    Factored,
    factored_from_lti,
    factored_from_zpk,
    format_number,
    parse_factored,
    printed_rtol,
    significant_digits,
)
from flexjoint.lti import Zpk

#: closed-form roots of each factor are exact up to a few ulps
ROOT_RTOL = 1e-12
#: python-control's polynomial evaluation of a product of 10 factors
FREQ_RTOL = 1e-9

TF_410 = (
    "1324.6 (s+0.8279)(s+0.3794)(s^2+112.6s+2.808e4) / "
    "((s+9474)(s+0.2439)(s+0.0002906)(s^2+58.18s+1.455e4))"
)
# (4.10) exactly as SPEC.md prints it (Unicode)
TF_410_SPEC = (
    "1324.6 (s+0.8279)(s+0.3794)(s²+112.6s+2.808·10⁴) / "
    "((s+9474)(s+0.2439)(s+0.0002906)(s²+58.18s+1.455·10⁴))"
)


def _pair(b: float, c: float) -> list[complex]:
    """Hand formula for the roots of s² + b s + c with b² < 4c."""
    re, im = -b / 2.0, math.sqrt(c - b * b / 4.0)
    return [complex(re, im), complex(re, -im)]


def _sorted(z):
    return np.array(sorted(np.asarray(z, complex), key=lambda r: (r.real, r.imag)))


def test_parse_219_roots_and_gain_match_hand_formulas():
    # (2.19): zeros -20.25 ± j sqrt(5e4 - 20.25²), poles 0, -1, -28.35 ± j sqrt(7e4 - 28.35²)
    f = parse_factored("200 (s^2 + 40.5 s + 5e4) / (s (s + 1)(s^2 + 56.7 s + 7e4))")
    assert f.gain == 200.0
    assert_allclose(_sorted(f.zpk.zeros), _sorted(_pair(40.5, 5e4)), rtol=ROOT_RTOL)
    assert_allclose(_sorted(f.zpk.poles), _sorted([0.0, -1.0, *_pair(56.7, 7e4)]), rtol=ROOT_RTOL)
    assert f.relative_degree == 2


def test_parse_410_roots_and_gain_match_hand_formulas():
    f = parse_factored(TF_410)
    assert f.gain == 1324.6
    zeros = [-0.8279, -0.3794, *_pair(112.6, 2.808e4)]
    poles = [-9474.0, -0.2439, -0.0002906, *_pair(58.18, 1.455e4)]
    assert_allclose(_sorted(f.zpk.zeros), _sorted(zeros), rtol=ROOT_RTOL)
    assert_allclose(_sorted(f.zpk.poles), _sorted(poles), rtol=ROOT_RTOL)


def test_parse_unicode_form_equals_ascii_form():
    assert parse_factored(TF_410_SPEC) == parse_factored(TF_410)


def test_str_prints_the_study_notation_back():
    # the printed text of (4.10) in SPEC.md is reproduced character by character
    assert str(parse_factored(TF_410)) == TF_410_SPEC
    assert parse_factored(TF_410).format(ascii=True) == TF_410


@pytest.mark.parametrize(
    "text",
    [
        TF_410,
        "s",
        "(s+32)^2/1.0487",
        "200 (s^2 + 40.5 s + 5e4) / (s (s + 1)(s^2 + 56.7 s + 7e4))",
        "1/1.0487",
        "2.5",
        "(s^2+2.857s+4.083)/(1.3611 s (s+0.0003))",
        "1.3611 s (s+0.0003)/(s^2+2.857s+4.083)",
        "302.26 (s+268.3)(s+0.0004242) / ((s+1.318e-7)(s^2+178.8s+9192))",
        "-2 (s-1)",
        "1.0487 / (s/10 + 1)^2",
    ],
)
def test_round_trip_through_both_notations(text):
    f = parse_factored(text)
    assert parse_factored(str(f)) == f
    assert parse_factored(f.format(ascii=True)) == f


def test_simple_forms():
    s = parse_factored("s")
    assert s.gain == 1.0 and s.zpk.zeros.tolist() == [0j] and s.zpk.poles.size == 0
    w2 = parse_factored("(s+32)^2/1.0487")
    assert_allclose(w2.gain, 1.0 / 1.0487, rtol=ROOT_RTOL)
    assert w2.zpk.zeros.tolist() == [-32.0, -32.0] and w2.relative_degree == -2
    const = parse_factored("2.5")
    assert const.gain == 2.5 and not const.num and not const.den
    # (2.31) in time-constant form: 1.0487 / (s/10 + 1)² = 104.87 / (s + 10)²
    wt = parse_factored("1.0487 / (s/10 + 1)^2")
    assert_allclose(wt.gain, 104.87, rtol=ROOT_RTOL)
    assert wt.den == (Factor("linear", (10.0,), 2),)
    # a constant in a parenthesised denominator (3.3)
    w1 = parse_factored("(s^2+2.857s+4.083)/(1.3611 s (s+0.0003))")
    assert_allclose(w1.gain, 1.0 / 1.3611, rtol=ROOT_RTOL)
    assert str(w1) == "(s²+2.857s+4.083) / (1.3611 s (s+0.0003))"


def test_quadratic_with_real_roots_is_accurate():
    # s² + 1e4 s + 1 has roots ≈ -1e-4 and -1e4; the stable formula keeps the small one
    r = np.sort(Factor("quadratic", (1e4, 1.0)).roots().real)
    assert_allclose(
        r, [-(1e4 + math.sqrt(1e8 - 4)) / 2, -2 / (1e4 + math.sqrt(1e8 - 4))], rtol=ROOT_RTOL
    )


def test_tf_frequency_response_matches_direct_evaluation():
    # independent: evaluate the printed product of factors directly at s = jω
    f = parse_factored(TF_410)
    tf = f.tf()
    for w in (1e-4, 0.3, 12.0, 170.0, 9e3):
        s = 1j * w
        direct = (
            1324.6
            * (s + 0.8279)
            * (s + 0.3794)
            * (s**2 + 112.6 * s + 2.808e4)
            / ((s + 9474) * (s + 0.2439) * (s + 0.0002906) * (s**2 + 58.18 * s + 1.455e4))
        )
        assert_allclose(complex(tf(s)), direct, rtol=FREQ_RTOL)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "empty"),
        ("(s+1", r"expected '\)', found end of text at position 4"),
        ("2 (s^3+1)", "degree 3 .* at position 2"),
        ("s^0", "positive integer.* at position 2"),
        ("2 $ s", r"unexpected character '\$' at position 2"),
        ("(s+1))", r"unexpected '\)' at position 5"),
        ("3 /", "found end of text at position 3"),
        ("(s (s+1) + 2)", "polynomial in s at position 0"),
        ("1/0", "division by zero"),
        ("(s^2+1.5.3s)", "at position"),
        ("s²+x", r"unexpected character 'x' at position 3"),
    ],
)
def test_malformed_text_raises_input_error_with_field_and_position(text, message):
    with pytest.raises(InputError, match="tf.expr: .*" + message) as info:
        parse_factored(text, field="tf.expr")
    assert info.value.field == "tf.expr"


def test_non_string_raises_input_error():
    with pytest.raises(InputError, match="expr: must be a string"):
        parse_factored(3.0)  # type: ignore[arg-type]


def test_factor_validation():
    with pytest.raises(InputError, match="factor.kind"):
        Factor("cubic", (1.0, 2.0, 3.0))  # type: ignore[arg-type]
    with pytest.raises(InputError, match="factor.power"):
        Factor("s", (), 0)
    with pytest.raises(InputError, match="factor.coeffs"):
        Factor("linear", (1.0, 2.0))


@pytest.mark.parametrize(
    ("x", "text"),
    [
        (28080.0, "2.808·10⁴"),
        (12103.0, "12103"),
        (1.318e-7, "1.318·10⁻⁷"),
        (0.0002906, "0.0002906"),
        (800.0, "800"),
        (1.6059e9, "1.6059·10⁹"),
        (50000.0, "5·10⁴"),
        (-0.4, "-0.4"),
    ],
)
def test_format_number_like_the_study(x, text):
    assert format_number(x) == text
    assert float(format_number(x, ascii=True)) == x


def test_significant_digits_and_printed_rtol():
    assert [significant_digits(t) for t in ("1.455e4", "0.0002906", "800", "1.0487", "5·10⁴")] == [
        4,
        4,
        1,
        5,
        1,
    ]
    # half a unit of the last digit, relative: 0.5e1 / 14550 (k = 4 digits)
    assert_allclose(printed_rtol("1.455e4"), 5.0 / 14550.0, rtol=ROOT_RTOL)
    assert printed_rtol("1.455e4") <= 0.5 * 10 ** (1 - 4)
    assert_allclose(printed_rtol("0.17", min_digits=4), 0.00005 / 0.17, rtol=ROOT_RTOL)
    assert printed_rtol("0") == 0.0
    with pytest.raises(InputError, match="number"):
        printed_rtol("abc")


def test_parser_keeps_printed_precision_of_coefficients():
    f = parse_factored("134.22 (s+0.8279) / (s^2+58.18s+1.455e4)")
    assert_allclose(f.gain_rtol, printed_rtol("134.22"), rtol=ROOT_RTOL)
    assert_allclose(f.num[0].rtol[0], printed_rtol("0.8279"), rtol=ROOT_RTOL)
    assert_allclose(f.den[0].rtol, (printed_rtol("58.18"), printed_rtol("1.455e4")), rtol=ROOT_RTOL)
    # normalising (2 s + 4) -> 2 (s + 2) adds the relative precisions of 4 and 2 (4 digits each)
    g = parse_factored("(2 s + 4)")
    assert g.gain == 2.0 and g.num == (Factor("linear", (2.0,)),)
    assert_allclose(g.num[0].rtol[0], 0.5e-3 / 4 + 0.5e-3 / 2, rtol=ROOT_RTOL)


def test_factored_from_lti_groups_roots_in_study_notation():
    G = parse_factored("200 (s^2 + 40.5 s + 5e4) / (s (s + 1)(s^2 + 56.7 s + 7e4))").tf()
    f = factored_from_lti(G, digits=4)
    assert str(f) == "200 (s²+40.5s+5·10⁴) / (s (s+1)(s²+56.7s+7·10⁴))"
    # without rounding the grouping still returns the same structure
    g = factored_from_lti(control.ss(G))
    assert [x.kind for x in g.den] == ["s", "linear", "quadratic"]
    assert_allclose(g.den[2].coeffs, (56.7, 7e4), rtol=1e-9)


def test_factored_from_zpk_merges_equal_factors_when_rounded():
    # a numerically split triple root (imaginary parts below REAL_ROOT_RTOL count as real)
    f = factored_from_zpk(Zpk(2.0, [-32.0 + 1e-9j, -32.0 - 1e-9j, -32.0000001], [-1.0]), digits=4)
    assert f.num == (Factor("linear", (32.0,), 3),)
    h = factored_from_zpk(Zpk(1.0, [-3.0, -3.0], []), digits=4)
    assert h.num == (Factor("linear", (3.0,), 2),)


def test_factored_from_lti_rejects_bad_input():
    with pytest.raises(InputError, match="sys"):
        factored_from_lti("1/s")  # type: ignore[arg-type]
    mimo = control.ss(-np.eye(2), np.eye(2), np.eye(2), np.zeros((2, 2)))
    with pytest.raises(InputError, match="SISO"):
        factored_from_lti(mimo)
    with pytest.raises(InputError, match="conjugate pairs"):
        factored_from_zpk(Zpk(1.0, [1j], []))


def test_factored_is_frozen_and_compares_by_value():
    f = parse_factored("(s+1)")
    with pytest.raises(AttributeError):
        f.gain = 2.0  # type: ignore[misc]
    assert f == Factored(1.0, (Factor("linear", (1.0,)),), ())


def test_factored_zpk_round_trip():
    f = parse_factored("200 (s^2 + 40.5 s + 5e4) / (s (s + 1)(s^2 + 56.7 s + 7e4))")
    K = f.zpk
    assert isinstance(K, Zpk) and K.gain == f.gain == 200.0
    # roots in factor order, each factor's roots in closed form
    assert_allclose(K.zeros, _pair(40.5, 5e4), rtol=ROOT_RTOL)
    assert K.poles[0] == 0j and K.poles[1] == -1.0
    # back: rounding to the printed digits recovers the value exactly; without
    # rounding the coefficients are |r|^2 and -2 Re r of the closed-form roots
    assert factored_from_zpk(K, digits=4) == f
    g = factored_from_zpk(K)
    assert [x.kind for x in g.den] == [x.kind for x in f.den]
    assert_allclose(g.num[0].coeffs, f.num[0].coeffs, rtol=ROOT_RTOL)
    G, H = f.tf(), K.to_tf()
    assert np.array_equal(G.num[0][0], H.num[0][0]) and np.array_equal(G.den[0][0], H.den[0][0])
    # improper notation converts too (the study's verification weights)
    w2 = parse_factored("(s+32)^2/1.0487").zpk
    assert w2.relative_degree == -2 and w2.zeros.tolist() == [-32.0, -32.0]


def test_factored_from_zpk_rounds_and_rejects_non_zpk():
    K = Zpk(1324.6123, [-0.82791], [0.0, -9474.04])
    assert str(factored_from_zpk(K, digits=4)) == "1325 (s+0.8279) / (s (s+9474))"
    with pytest.raises(InputError, match="K: must be a flexjoint.lti.Zpk"):
        factored_from_zpk((1.0, [], [-1.0]))  # type: ignore[arg-type]
