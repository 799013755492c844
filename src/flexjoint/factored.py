"""Transfer functions in the study's factored notation.

The source study prints every transfer function as a gain times products of
``s``, linear ``(s + a)`` and quadratic ``(s² + b s + c)`` factors, e.g.
``1324.6 (s+0.8279)(s²+112.6s+2.808·10⁴) / ((s+9474)(s+0.2439))``. This module
parses that notation (ASCII ``s^2`` / ``2.808e4`` or the study's Unicode
``s²`` / ``2.808·10⁴``), represents it as a :class:`Factored` value and converts it to the package's
zero-pole-gain type :class:`flexjoint.lti.Zpk` (:attr:`Factored.zpk`) and back
(:func:`factored_from_zpk`). The roots of each factor are computed on their
own, never from an expanded polynomial. :class:`Factored` is the *notation*
(factors, powers, printed digits); computations use the :class:`~flexjoint.lti.Zpk`.

Each printed coefficient remembers how precisely it was printed: a number with
``k`` significant digits carries the relative half-unit of its last digit
(see :func:`printed_rtol`). Normalising a factor (``(s/10 + 1)`` becomes
``(s + 10)`` with the constant moved into the gain) propagates those relative
tolerances, so claims can later be compared "to the printed digits".

Examples
--------
>>> f = parse_factored("200 (s^2 + 40.5 s + 5e4) / (s (s + 1)(s^2 + 56.7 s + 7e4))")
>>> print(f)
200 (s²+40.5s+5·10⁴) / (s (s+1)(s²+56.7s+7·10⁴))
>>> sorted(round(float(p.real), 2) for p in f.zpk.poles)
[-28.35, -28.35, -1.0, 0.0]
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from decimal import Decimal
from typing import Literal

import control
import numpy as np

from .errors import InputError
from .lti import Zpk, to_zpk

__all__ = [
    "STUDY_MIN_DIGITS",
    "Factor",
    "Factored",
    "factored_from_lti",
    "factored_from_zpk",
    "format_number",
    "parse_factored",
    "printed_rtol",
    "significant_digits",
]

FactorKind = Literal["s", "linear", "quadratic"]

#: Roots whose imaginary part is below this fraction of their modulus are
#: treated as real by :func:`factored_from_zpk`.
REAL_ROOT_RTOL = 1e-9
#: The study prints at least this many significant digits (trailing zeros are
#: dropped by its display format, so "216" means 216.0 and "0.17" means 0.1700).
STUDY_MIN_DIGITS = 4
#: Roots smaller in modulus than this (absolute) are treated as roots at 0.
ZERO_ROOT_ATOL = 1e-12

_SUPERSCRIPT = str.maketrans("⁰¹²³⁴⁵⁶⁷⁸⁹⁻⁺", "0123456789-+")
_NUMBER_RE = re.compile(r"(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")


# --------------------------------------------------------------------------- numbers


def significant_digits(text: str) -> int:
    """Number of significant digits of a printed number.

    Leading zeros never count; trailing zeros of an integer without a decimal
    point (``800``) are taken as not significant, the usual convention.

    Parameters
    ----------
    text : str
        A printed number (``"1.455e4"``, ``"1.455·10⁴"``, ``"0.0002906"``); a
        text that is not a number raises :class:`InputError`.

    Returns
    -------
    int
        The count of significant digits, at least 1.

    Examples
    --------
    >>> significant_digits("1.455e4"), significant_digits("0.0002906"), significant_digits("800")
    (4, 4, 1)
    """
    mant = _mantissa(text)
    digits = mant.replace(".", "").lstrip("0")
    if "." not in mant:
        digits = digits.rstrip("0")
    return max(len(digits), 1)


def _mantissa(text: str) -> str:
    t = _normalise(str(text).strip())[0].lstrip("+-")
    if not _NUMBER_RE.fullmatch(t):
        raise InputError("number", f"not a printed number: {text!r}")
    return re.split(r"[eE]", t)[0]


def printed_rtol(text: str, min_digits: int = 1) -> float:
    """Relative half-unit of the last printed digit of ``text``.

    A value is "reproduced to the printed digits" when it rounds to the printed
    number, i.e. lies within half a unit of the last printed digit. Relative to
    the printed value that is ``0.5·10^(1−k) / mantissa`` for ``k`` significant
    digits, never more than ``0.5·10^(1−k)``.

    Parameters
    ----------
    text : str
        The printed number (``"1.455e4"``, ``"1.455·10⁴"``, ``"0.17"``).
    min_digits : int
        Count at least this many significant digits. The study's displays
        (Matlab ``%.4g``-style) drop trailing zeros, so its ``0.17`` stands for
        ``0.1700``: use :data:`STUDY_MIN_DIGITS` for numbers printed by it.

    Examples
    --------
    >>> round(printed_rtol("1.455e4"), 7)   # 5 / 14550
    0.0003436
    >>> printed_rtol("1.0487") == 0.00005 / 1.0487
    True
    >>> printed_rtol("0.17", min_digits=STUDY_MIN_DIGITS) == 0.00005 / 0.17
    True
    """
    t = _normalise(str(text).strip())[0].lstrip("+-")
    value = float(t) if _NUMBER_RE.fullmatch(t) else float("nan")
    if not math.isfinite(value) or value == 0.0:
        if value == 0.0:
            return 0.0  # a printed zero: no relative precision can be stated
        raise InputError("number", f"not a printed number: {text!r}")
    k = max(significant_digits(t), min_digits)
    exponent = Decimal(t).adjusted()  # decimal exponent of the leading digit, from the text
    half_unit = 0.5 * 10.0 ** (exponent - k + 1)
    return half_unit / abs(value)


def format_number(x: float, *, ascii: bool = False, digits: int | None = None) -> str:
    """Format a coefficient the way the study prints it.

    Plain decimals between 1e-4 and 1e4, and above 1e4 when every digit is
    significant (``12103``); otherwise mantissa and power of ten
    (``2.808·10⁴``, ``1.318·10⁻⁷``; ``2.808e4`` with ``ascii=True``). The
    shortest representation that round-trips is used unless ``digits``
    (significant digits) is given.

    Parameters
    ----------
    x : float
        The coefficient to format; non-finite values come back as ``repr(x)``.
    ascii : bool
        Write the power of ten as ``e±NN`` instead of ``·10`` with superscripts.
    digits : int, optional
        Significant digits to round to; by default the shortest text that
        round-trips to ``x``.

    Returns
    -------
    str
        The printed coefficient.

    Examples
    --------
    >>> format_number(28080.0), format_number(12103.0), format_number(1.318e-7, ascii=True)
    ('2.808·10⁴', '12103', '1.318e-07')
    >>> format_number(800.0), format_number(0.0002906)
    ('800', '0.0002906')
    """
    x = float(x)
    if not math.isfinite(x):
        return repr(x)
    if x == 0.0:
        return "0"
    text = f"{x:.{digits}g}" if digits else repr(x)
    d = Decimal(text)
    sign, dig, _ = d.as_tuple()
    sig_digits = str(int("".join(map(str, dig)))).rstrip("0") or "0"
    sig = len(sig_digits)
    exp10 = d.adjusted()
    ax = abs(x)
    use_exp = ax < 1e-4 or (ax >= 1e4 and exp10 + 1 > sig)
    if not use_exp:
        out = f"{d:f}"
        if "." in out:
            out = out.rstrip("0").rstrip(".")
        return out
    mant = sig_digits[0] + ("." + sig_digits[1:] if len(sig_digits) > 1 else "")
    mant = ("-" if sign else "") + mant
    if ascii:
        return f"{mant}e{exp10:+03d}" if exp10 < 0 else f"{mant}e{exp10}"
    sup = str(exp10).translate(str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻"))
    return f"{mant}·10{sup}"


# --------------------------------------------------------------------------- factors


@dataclass(frozen=True)
class Factor:
    """One factor of a factored transfer function, raised to ``power``.

    ``kind`` is ``"s"`` (root at 0, no coefficients), ``"linear"`` for
    ``(s + a)`` with ``coeffs = (a,)``, or ``"quadratic"`` for ``(s² + b s + c)``
    with ``coeffs = (b, c)``. ``rtol`` holds the relative print precision of
    each coefficient (0 for exact ones); it does not take part in equality.

    Examples
    --------
    >>> Factor("quadratic", (2.0, 5.0)).roots().tolist()
    [(-1+2j), (-1-2j)]
    """

    kind: FactorKind
    coeffs: tuple[float, ...] = ()
    power: int = 1
    rtol: tuple[float, ...] = field(default=(), compare=False, repr=False)

    def __post_init__(self) -> None:
        n = {"s": 0, "linear": 1, "quadratic": 2}.get(self.kind)
        if n is None:
            raise InputError(
                "factor.kind", f"must be 's', 'linear' or 'quadratic', got {self.kind!r}"
            )
        if len(self.coeffs) != n:
            raise InputError("factor.coeffs", f"{self.kind} factor needs {n} coefficients")
        if not all(math.isfinite(c) for c in self.coeffs):
            raise InputError("factor.coeffs", "must be finite")
        if not isinstance(self.power, int) or self.power < 1:
            raise InputError("factor.power", f"must be an integer >= 1, got {self.power!r}")
        object.__setattr__(self, "coeffs", tuple(float(c) for c in self.coeffs))
        if not self.rtol:
            object.__setattr__(self, "rtol", (0.0,) * n)

    @property
    def degree(self) -> int:
        """Polynomial degree including the power."""
        return (2 if self.kind == "quadratic" else 1) * self.power

    def roots(self) -> np.ndarray:
        """Roots of the factor (with multiplicity), computed in closed form."""
        if self.kind == "s":
            r = [0.0 + 0.0j]
        elif self.kind == "linear":
            r = [complex(-self.coeffs[0])]
        else:
            b, c = self.coeffs
            disc = b * b - 4.0 * c
            if disc < 0:
                im = math.sqrt(-disc) / 2.0
                r = [complex(-b / 2.0, im), complex(-b / 2.0, -im)]
            else:
                q = -0.5 * (b + math.copysign(math.sqrt(disc), b))
                r = [complex(q), complex(c / q)] if q != 0.0 else [0j, 0j]
        return np.array(r * self.power, dtype=complex)

    def format(self, *, ascii: bool = False) -> str:
        """The factor in the study's notation (``(s+a)``, ``(s²+bs+c)``, ``s``)."""
        sq = "^2" if ascii else "²"
        if self.kind == "s":
            body, paren = "s", False
        elif self.kind == "linear":
            body, paren = "s" + _signed(self.coeffs[0], ascii), True
        else:
            b, c = self.coeffs
            mid = "" if b == 0 else _signed(b, ascii) + "s"
            body, paren = "s" + sq + mid + _signed(c, ascii), True
        text = f"({body})" if paren else body
        if self.power > 1:
            p = str(self.power)
            text += "^" + p if ascii else p.translate(str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹"))
        return text


def _signed(x: float, ascii: bool) -> str:
    return ("-" if x < 0 else "+") + format_number(abs(x), ascii=ascii)


# --------------------------------------------------------------------------- Factored


@dataclass(frozen=True)
class Factored:
    """``gain · Π num / Π den`` in the study's factored notation.

    Parameters
    ----------
    gain : float
        Overall root-locus gain (ratio of leading coefficients).
    num, den : tuple of Factor
        Numerator and denominator factors.
    divisor : float
        Display only: the study sometimes writes a constant as a divisor
        (``(s+32)²/1.0487``); ``gain`` already includes it.
    gain_rtol : float
        Relative print precision of ``gain`` (0 if exact). Not compared.

    Examples
    --------
    >>> f = parse_factored("(s+32)^2/1.0487")
    >>> round(f.gain, 6), str(f)
    (0.953562, '(s+32)²/1.0487')
    """

    gain: float
    num: tuple[Factor, ...] = ()
    den: tuple[Factor, ...] = ()
    divisor: float = field(default=1.0, compare=False)
    gain_rtol: float = field(default=0.0, compare=False, repr=False)

    @property
    def zpk(self) -> Zpk:
        """The value as a :class:`~flexjoint.lti.Zpk`: ``gain`` and the roots of
        the factors (with multiplicity, closed form per factor, in factor order).

        Examples
        --------
        >>> parse_factored("2 (s+1) / (s (s^2+2s+5))").zpk
        Zpk(gain=2.0, zeros=[-1.0], poles=[0.0, (-1+2j), (-1-2j)])
        """
        return Zpk(self.gain, _roots(self.num), _roots(self.den))

    @property
    def relative_degree(self) -> int:
        """Number of poles minus number of zeros (negative: improper)."""
        return sum(f.degree for f in self.den) - sum(f.degree for f in self.num)

    def tf(self) -> control.TransferFunction:
        """python-control transfer function built from the roots (``self.zpk.to_tf()``).

        Examples
        --------
        >>> G = parse_factored("2 (s+1) / (s (s+4))").tf()
        >>> complex(G(1j))
        (0.3529411764705882-0.5882352941176471j)
        """
        return self.zpk.to_tf()

    def format(self, *, ascii: bool = False) -> str:
        """Text in the study's notation; ``ascii=True`` gives the parser's ASCII form."""
        numconst = float(f"{self.gain * self.divisor:.12g}")
        nf = _join(self.num, ascii)
        if not nf:
            head = format_number(numconst, ascii=ascii)
        elif numconst == 1.0:
            head = nf
        elif numconst == -1.0:
            head = "-" + nf
        else:
            head = f"{format_number(numconst, ascii=ascii)} {nf}"
        df = _join(self.den, ascii)
        if not df and self.divisor == 1.0:
            return head
        if not df:
            return f"{head}/{format_number(self.divisor, ascii=ascii)}"
        if self.divisor != 1.0:
            return f"{head} / ({format_number(self.divisor, ascii=ascii)} {df})"
        den = df if len(self.den) == 1 else f"({df})"
        return f"{head}/{den}" if not self.num else f"{head} / {den}"

    def __str__(self) -> str:
        return self.format()


def _join(factors: tuple[Factor, ...], ascii: bool) -> str:
    """``s (s+1)(s²+2s+5)``: factors side by side, a blank next to a bare ``s``."""
    out = ""
    prev_bare = False
    for f in factors:
        bare = f.kind == "s"
        if out and (bare or prev_bare):
            out += " "
        out += f.format(ascii=ascii)
        prev_bare = bare
    return out


def _roots(factors: tuple[Factor, ...]) -> np.ndarray:
    if not factors:
        return np.array([], dtype=complex)
    return np.concatenate([f.roots() for f in factors])


# --------------------------------------------------------------------------- parser


def _normalise(text: str) -> tuple[str, list[int]]:
    """ASCII form of ``text`` and, per output character, its input position."""
    out: list[str] = []
    pos: list[int] = []
    i = 0
    while i < len(text):
        ch = text[i]
        if (
            ch == "·"
            and text[i + 1 : i + 3] == "10"
            and i + 3 < len(text)
            and text[i + 3] in "⁰¹²³⁴⁵⁶⁷⁸⁹⁻⁺"
        ):
            j = i + 3
            while j < len(text) and text[j] in "⁰¹²³⁴⁵⁶⁷⁸⁹⁻⁺":
                j += 1
            rep = "e" + text[i + 3 : j].translate(_SUPERSCRIPT)
            out.extend(rep)
            pos.extend([i] * len(rep))
            i = j
            continue
        if ch in "⁰¹²³⁴⁵⁶⁷⁸⁹":
            rep = "^" + ch.translate(_SUPERSCRIPT)
        elif ch in "−–":
            rep = "-"
        elif ch in "·×":
            rep = "*"
        else:
            rep = ch
        out.extend(rep)
        pos.extend([i] * len(rep))
        i += 1
    return "".join(out), pos


@dataclass
class _Rat:
    """Intermediate value: const · Π num / Π den (const with relative precision)."""

    const: float = 1.0
    rtol: float = 0.0
    num: list[Factor] = field(default_factory=list)
    den: list[Factor] = field(default_factory=list)
    #: product of the numbers written explicitly (not normalisation constants)
    shown: float = 1.0

    def times(self, other: _Rat) -> _Rat:
        return _Rat(
            self.const * other.const,
            self.rtol + other.rtol,
            self.num + other.num,
            self.den + other.den,
            self.shown * other.shown,
        )

    def inverse(self) -> _Rat:
        return _Rat(1.0 / self.const, self.rtol, list(self.den), list(self.num), 1.0 / self.shown)

    def s_degree(self) -> int | None:
        """Degree if this is a monomial c·s^k, else None."""
        if self.den or any(f.kind != "s" for f in self.num):
            return None
        return sum(f.power for f in self.num)


class _Parser:
    def __init__(self, text: str, field_name: str) -> None:
        self.field = field_name
        self.src = text
        self.text, self.pos = _normalise(text)
        self.tokens = self._tokenize()
        self.i = 0

    # -- errors and tokens
    def error(self, msg: str, at: int | None = None) -> InputError:
        if at is None:
            at = self.tokens[self.i][2] if self.i < len(self.tokens) else len(self.text)
        orig = self.pos[at] if at < len(self.pos) else len(self.src)
        return InputError(self.field, f"{msg} at position {orig} in {self.src!r}")

    def _tokenize(self) -> list[tuple[str, str, int]]:
        toks: list[tuple[str, str, int]] = []
        t, i = self.text, 0
        while i < len(t):
            ch = t[i]
            if ch.isspace():
                i += 1
                continue
            m = _NUMBER_RE.match(t, i)
            if m:
                if toks and toks[-1][0] == "num" and toks[-1][2] + len(toks[-1][1]) == i:
                    raise self.error("malformed number", toks[-1][2])
                toks.append(("num", m.group(), i))
                i = m.end()
            elif t.startswith("**", i):
                toks.append(("^", "^", i))
                i += 2
            elif ch in "s()+-*/^":
                toks.append((ch, ch, i))
                i += 1
            else:
                raise self.error(f"unexpected character {ch!r}", i)
        return toks

    def peek(self) -> str | None:
        return self.tokens[self.i][0] if self.i < len(self.tokens) else None

    def take(self, kind: str) -> tuple[str, str, int]:
        if self.peek() != kind:
            found = "end of text" if self.peek() is None else repr(self.tokens[self.i][1])
            raise self.error(f"expected {kind!r}, found {found}")
        tok = self.tokens[self.i]
        self.i += 1
        return tok

    # -- grammar
    def parse(self) -> Factored:
        if not self.tokens:
            raise InputError(self.field, f"empty transfer function text {self.src!r}")
        val, divisor = self.quotient()
        if self.peek() is not None:
            raise self.error(f"unexpected {self.tokens[self.i][1]!r}")
        if not math.isfinite(val.const):
            raise InputError(self.field, f"gain must be finite, got {val.const}")
        # 15 significant digits: drops the last-ulp noise of normalisations such
        # as 1.0487 * 100, so that printing and re-parsing gives an equal value
        gain = _clean(val.const)
        return Factored(gain, tuple(val.num), tuple(val.den), divisor, val.rtol)

    def quotient(self) -> tuple[_Rat, float]:
        """``a / b / c``; also returns the explicitly written constants divided by."""
        val = self.product()
        divisor = 1.0
        while self.peek() == "/":
            self.i += 1
            right = self.product()
            if right.const == 0.0:
                raise self.error("division by zero")
            divisor *= right.shown
            val = val.times(right.inverse())
        return val, divisor

    def product(self) -> _Rat:
        neg = False
        if self.peek() in ("-", "+"):
            neg = self.take(self.peek())[0] == "-"  # type: ignore[arg-type]
        val = self.atom()
        while self.peek() in ("num", "s", "(", "*"):
            if self.peek() == "*":
                self.i += 1
            val = val.times(self.atom())
        if neg:
            val.const = -val.const
        return val

    def power(self) -> int:
        if self.peek() != "^":
            return 1
        self.i += 1
        _, txt, at = self.take("num")
        if not txt.isdigit() or int(txt) < 1:
            raise self.error(f"power must be a positive integer, got {txt!r}", at)
        return int(txt)

    def atom(self) -> _Rat:
        kind = self.peek()
        if kind == "num":
            _, txt, _at = self.take("num")
            p = self.power()
            x = float(txt) ** p
            return _Rat(x, printed_rtol(txt, STUDY_MIN_DIGITS) * p if x else 0.0, shown=x)
        if kind == "s":
            self.i += 1
            return _Rat(num=[Factor("s", (), self.power())])
        if kind == "(":
            _, _, at = self.take("(")
            val = self.group(at)
            self.take(")")
            p = self.power()
            if p == 1:
                return val
            out = _Rat()
            for _ in range(p):
                out = out.times(val)
            return _merge_powers(out)
        found = "end of text" if kind is None else repr(self.tokens[self.i][1])
        raise self.error(f"expected a number, 's' or '(', found {found}")

    def group(self, at: int) -> _Rat:
        signs = [1.0]
        if self.peek() in ("+", "-"):
            signs[0] = 1.0 if self.take(self.peek())[0] == "+" else -1.0  # type: ignore[arg-type]
        first, _ = self.quotient()
        terms = [first]
        while self.peek() in ("+", "-"):
            signs.append(1.0 if self.take(self.peek())[0] == "+" else -1.0)  # type: ignore[arg-type]
            terms.append(self.quotient()[0])
        if len(terms) == 1:
            if signs[0] < 0:
                first.const, first.shown = -first.const, -first.shown
            return first
        coeffs: dict[int, tuple[float, float]] = {}
        for sign, term in zip(signs, terms, strict=True):
            k = term.s_degree()
            if k is None:
                raise self.error("a sum inside parentheses must be a polynomial in s", at)
            c = sign * term.const
            old, oldtol = coeffs.get(k, (0.0, 0.0))
            tot = old + c
            tol = (abs(old) * oldtol + abs(c) * term.rtol) / abs(tot) if tot else 0.0
            coeffs[k] = (tot, tol)
        return _poly_factor(coeffs, lambda m: self.error(m, at))


def _clean(x: float) -> float:
    return float(f"{x:.15g}")


def _merge_powers(val: _Rat) -> _Rat:
    def merge(fs: list[Factor]) -> list[Factor]:
        out: list[Factor] = []
        for f in fs:
            for j, g in enumerate(out):
                if g.kind == f.kind and g.coeffs == f.coeffs:
                    out[j] = Factor(g.kind, g.coeffs, g.power + f.power, g.rtol)
                    break
            else:
                out.append(f)
        return out

    return _Rat(val.const, val.rtol, merge(val.num), merge(val.den), val.shown)


def _poly_factor(coeffs: dict[int, tuple[float, float]], error) -> _Rat:
    deg = max((k for k, (c, _) in coeffs.items() if c != 0.0), default=-1)
    if deg > 2:
        raise error(f"factors of degree {deg} are not allowed (at most s^2)")
    if deg < 0:
        raise error("factor is identically zero")
    lead, lead_tol = coeffs[deg]
    get = {k: coeffs.get(k, (0.0, 0.0)) for k in range(3)}
    if deg == 0:
        return _Rat(lead, lead_tol)
    if deg == 1:
        a, atol = get[0]
        if a == 0.0:
            return _Rat(lead, lead_tol, [Factor("s")])
        return _Rat(lead, lead_tol, [Factor("linear", (_clean(a / lead),), 1, (atol + lead_tol,))])
    (b, btol), (c, ctol) = get[1], get[0]
    if c == 0.0 and b == 0.0:
        return _Rat(lead, lead_tol, [Factor("s", (), 2)])
    if c == 0.0:
        return _Rat(
            lead,
            lead_tol,
            [Factor("s"), Factor("linear", (_clean(b / lead),), 1, (btol + lead_tol,))],
        )
    return _Rat(
        lead,
        lead_tol,
        [
            Factor(
                "quadratic",
                (_clean(b / lead), _clean(c / lead)),
                1,
                (btol + lead_tol, ctol + lead_tol),
            )
        ],
    )


def parse_factored(text: str, field: str = "expr") -> Factored:
    """Parse a transfer function written in the study's factored notation.

    Accepted: a leading constant, ``s`` (with ``^k``), parenthesised linear or
    quadratic polynomials in ``s`` (coefficients need not be monic:
    ``(s/10 + 1)``), parenthesised products (``(s (s+1))``), powers ``^k``,
    products by juxtaposition or ``*``, and ``/`` for the denominator
    (also a trailing numeric divisor, ``(s+32)^2/1.0487``). Numbers are decimal
    with an optional ``e`` exponent; the study's Unicode ``s²``, ``·10⁴`` and
    ``−`` are accepted too.

    Parameters
    ----------
    text : str
        The expression.
    field : str
        Name reported in :class:`~flexjoint.errors.InputError` messages.

    Raises
    ------
    InputError
        On malformed text; the message names ``field`` and the position.

    Examples
    --------
    >>> f = parse_factored("1.0487 / (s/10 + 1)^2")
    >>> print(f)
    104.87/(s+10)²
    >>> parse_factored("(s+1")
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: expr: expected ')', found end of text at position 4 in '(s+1'
    """
    if not isinstance(text, str):
        raise InputError(field, f"must be a string, got {type(text).__name__}")
    return _Parser(text, field).parse()


# --------------------------------------------------------------------------- from LTI


def factored_from_zpk(K: Zpk, *, digits: int | None = None) -> Factored:
    """Group the roots of ``K`` into the study's notation: ``s``, ``(s+a)``, ``(s²+bs+c)``.

    Real roots become linear factors (in order of decreasing magnitude),
    complex pairs quadratics, roots at 0 ``s``. With ``digits`` the gain and
    the coefficients are rounded to that many significant digits (as printed)
    and equal factors merged into powers.

    Parameters
    ----------
    K : flexjoint.lti.Zpk
        The model.
    digits : int, optional
        Significant digits to round to.

    Returns
    -------
    Factored

    Examples
    --------
    >>> z = [-20.25 + 222.69j, -20.25 - 222.69j]
    >>> print(factored_from_zpk(Zpk(200.0, z, [0.0, -1.0]), digits=4))
    200 (s²+40.5s+5·10⁴) / (s (s+1))
    """
    if not isinstance(K, Zpk):
        raise InputError("K", f"must be a flexjoint.lti.Zpk, got {type(K).__name__}")
    return Factored(
        _round(K.gain, digits),
        _group(K.zeros, digits, "zeros"),
        _group(K.poles, digits, "poles"),
    )


def _round(x: float, digits: int | None) -> float:
    return float(f"{x:.{digits}g}") if digits else float(x)


def _group(roots: np.ndarray, digits: int | None, name: str) -> tuple[Factor, ...]:
    if not np.all(np.isfinite(roots)):
        raise InputError(name, "must be finite")
    nzero, reals, pairs = 0, [], []
    upper = [r for r in roots if abs(r) > ZERO_ROOT_ATOL and abs(r.imag) > REAL_ROOT_RTOL * abs(r)]
    for r in roots:
        if abs(r) <= ZERO_ROOT_ATOL:
            nzero += 1
        elif abs(r.imag) <= REAL_ROOT_RTOL * abs(r):
            reals.append(-r.real)
    ups = [r for r in upper if r.imag > 0]
    if 2 * len(ups) != len(upper):
        raise InputError(name, "complex roots must come in conjugate pairs")
    for r in ups:
        pairs.append((-2.0 * r.real, abs(r) ** 2))
    out: list[Factor] = [Factor("s", (), nzero)] if nzero else []
    lin = [Factor("linear", (_round(a, digits),)) for a in sorted(reals, key=lambda a: -abs(a))]
    quad = [
        Factor("quadratic", (_round(b, digits), _round(c, digits)))
        for b, c in sorted(pairs, key=lambda bc: -bc[1])
    ]
    merged = _merge_powers(_Rat(num=lin + quad)).num if digits else lin + quad
    return tuple(out + merged)


def factored_from_lti(sys: control.LTI, *, digits: int | None = None) -> Factored:
    """Factored form of a SISO system (via :func:`flexjoint.lti.to_zpk`).

    Parameters
    ----------
    sys : control.LTI
        A SISO python-control system (transfer function or state space).
    digits : int, optional
        Significant digits to round the factor coefficients to (as in
        :func:`factored_from_zpk`); by default they are kept exact.

    Returns
    -------
    Factored
        The gain and the ``s``, linear and quadratic factors of numerator and
        denominator.

    Examples
    --------
    >>> G = control.tf([2.0, 2.0], [1.0, 3.0, 0.0])
    >>> print(factored_from_lti(G))
    2 (s+1) / (s (s+3))
    """
    if not isinstance(sys, control.LTI):
        raise InputError("sys", f"must be a python-control LTI system, got {type(sys).__name__}")
    return factored_from_zpk(to_zpk(sys), digits=digits)
