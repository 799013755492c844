"""Claim-by-claim comparison of computed numbers with the study's printed ones.

A :class:`Claim` records one printed number (``thesis``), the number the
project computed, their difference and a status:

* ``"reproduced"`` — the difference is within the stated tolerance;
* ``"explained"`` — it is not, and a known inconsistency of the study accounts
  for it (the print is a typo, or uses a different plant or definition, and that
  cause reproduces the printed number); ``cause`` names it, typically by an id of
  docs/inconsistencies.md, e.g. ``"4.3-real-pole: ..."``;
* ``"differs"`` — it is not, and nothing reproduces the printed number; ``cause``
  says why when that is known (e.g. the study's claim does not hold, or flexjoint's
  design differs by a stated choice), and is ``""`` while no cause is known
  (:func:`unexplained` lists those);
* ``"info"`` — a comparison kept for information that is not a claim of the
  study, e.g. the root-by-root comparison of a printed H∞ solver output, which is
  not unique (its invariants are the claims); ``cause`` says why it is informational.

The difference is relative, ``|computed − thesis| / |thesis|``, except when the
printed value is 0, where it is absolute; the ``note`` says which, and
``tolerance`` is always in the same units as ``rel_diff`` so that
``status == "reproduced"`` exactly when ``rel_diff <= tolerance``.

Examples
--------
>>> c = compare("2.38", "rise_time", 0.132, 0.1318, "s", rtol=printed_rtol("0.132"))
>>> c.status, round(c.rel_diff, 5)
('reproduced', 0.00152)
>>> claims_summary([c])
{'reproduced': 1, 'differs': 0, 'explained': 0, 'info': 0, 'total': 1}
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from numbers import Real
from pathlib import Path
from typing import Any

import control
import numpy as np
from scipy.optimize import linear_sum_assignment

from ..errors import InputError, check_finite, check_positive
from ..factored import REAL_ROOT_RTOL, ZERO_ROOT_ATOL, Factored, printed_rtol
from ..fileio import atomic_open
from ..lti import Zpk, to_zpk
from .printed import PrintedClaim

__all__ = [
    "STATUSES",
    "Claim",
    "claims_summary",
    "claims_to_records",
    "compare",
    "compare_printed",
    "compare_tf",
    "as_info",
    "printed_rtol",
    "unexplained",
    "with_cause",
    "write_claims_json",
]

#: The possible values of :attr:`Claim.status`.
STATUSES = ("reproduced", "differs", "explained", "info")
#: Default absolute tolerance of :func:`compare_tf` for printed roots at 0.
ORIGIN_ATOL = 1e-8

_QUANTITY_RE = re.compile(r"^[a-z][a-z0-9_]*$")


@dataclass(frozen=True)
class Claim:
    """One printed number compared with the computed one.

    Attributes
    ----------
    eq : str
        Equation number as the study writes it (``"2.38"``).
    quantity : str
        snake_case name (``"rise_time"``, ``"pole_real_1"``).
    thesis, computed : float
        Printed and computed values (``computed`` may be NaN when a
        computation failed; it is written to JSON as ``null``).
    unit : str
        Unit of both values (``""`` if dimensionless).
    rel_diff : float
        Relative difference, or absolute when ``thesis == 0`` (see ``note``).
    status : str
        One of :data:`STATUSES`.
    tolerance : float
        Tolerance in the units of ``rel_diff``.
    note : str
        Which difference was used, and the explanation if any.
    cause : str
        Why the claim is ``explained``, ``differs`` or ``info`` (a short sentence
        with the evidence, citing docs/inconsistencies.md where it applies);
        ``""`` when no cause is known (always so for ``reproduced``, unless a
        note of what a reproduced value needed is worth keeping).
    """

    eq: str
    quantity: str
    thesis: float
    computed: float
    unit: str
    rel_diff: float
    status: str
    tolerance: float
    note: str
    cause: str = ""


def _real(field: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, Real):
        raise InputError(field, f"must be a real number, got {value!r}")
    return float(value)


def compare(
    eq: str,
    quantity: str,
    thesis: float,
    computed: float,
    unit: str,
    rtol: float,
    explanation: str | None = None,
    atol: float = 0.0,
    *,
    cause: str = "",
) -> Claim:
    """Compare a computed value with a printed one.

    Parameters
    ----------
    eq, quantity, unit : str
        Equation number, snake_case quantity name and unit.
    thesis : float
        Printed value (finite).
    computed : float
        Computed value; NaN/inf means the computation failed (status ``differs``
        or ``explained``).
    rtol, atol : float
        Reproduced when ``|computed − thesis| <= atol + rtol·|thesis|``. For
        a printed number use ``rtol=printed_rtol(text)``.
    explanation : str, optional
        Known cause of a difference (e.g. ``"4.3-real-pole: ..."``) that
        accounts for the printed number; turns ``differs`` into ``explained``
        (and becomes the claim's ``cause``).
    cause : str, optional
        Known cause of a difference that does not account for the printed
        number: the status stays ``differs``, with this ``cause``.

    Returns
    -------
    Claim

    Examples
    --------
    >>> compare("4.3", "pole_real_1", -0.3794, -0.0666, "rad/s", 5e-4,
    ...         explanation="4.3-real-pole").status
    'explained'
    >>> c = compare("2.38", "overshoot", 0.0, 0.004, "%", 0.0, atol=0.01)
    >>> c.status, c.note
    ('reproduced', 'absolute difference (printed value is 0), tolerance atol=0.01')
    >>> compare("5.7", "stable", 1.0, 0.0, "", 0.0, cause="the loop is unstable").cause
    'the loop is unstable'
    """
    if not isinstance(eq, str) or not eq.strip():
        raise InputError("eq", f"must be a non-empty equation label, got {eq!r}")
    if not isinstance(quantity, str) or not _QUANTITY_RE.match(quantity):
        raise InputError("quantity", f"must be a snake_case name, got {quantity!r}")
    if not isinstance(unit, str):
        raise InputError("unit", f"must be a string ('' if dimensionless), got {unit!r}")
    t = check_finite("thesis", thesis)
    c = _real("computed", computed)
    rtol = check_positive("rtol", rtol, allow_zero=True)
    atol = check_positive("atol", atol, allow_zero=True)
    if explanation is not None and (not isinstance(explanation, str) or not explanation.strip()):
        raise InputError("explanation", "must be a non-empty string naming the cause, or None")
    if not isinstance(cause, str):
        raise InputError("cause", f"must be a string ('' if unknown), got {cause!r}")
    if t == 0.0:
        tol = atol
        kind = f"absolute difference (printed value is 0), tolerance atol={atol:g}"
    else:
        tol = rtol + atol / abs(t)
        kind = f"relative difference, tolerance rtol={rtol:.3g}"
        if atol:
            kind += f" + atol={atol:g}/|thesis|"
    if math.isfinite(c):
        diff = abs(c - t) if t == 0.0 else abs(c - t) / abs(t)
        ok = diff <= tol
    else:
        diff, ok = float("nan"), False
        kind = f"computed value is not finite ({c}); " + kind
    why = ""
    if ok:
        status = "reproduced"
        note = kind if explanation is None else f"{kind}; note: {explanation}"
    elif explanation is not None:
        status, note, why = "explained", f"{kind}; explained: {explanation}", explanation
    else:
        status, note, why = "differs", kind, cause.strip()
    return Claim(eq, quantity, t, c, unit, diff, status, tol, note, why)


def compare_printed(
    printed: PrintedClaim,
    computed: float,
    rtol: float | None = None,
    explanation: str | None = None,
    atol: float = 0.0,
    *,
    cause: str = "",
) -> Claim:
    """:func:`compare` against a loaded printed claim (default ``rtol``: its printed digits).

    Parameters
    ----------
    printed : PrintedClaim
        The printed claim (:func:`flexjoint.study.printed.printed_claim`); its
        equation, quantity, value and unit are used.
    computed : float
        The computed value, in the claim's unit; NaN/inf means the computation
        failed.
    rtol : float, optional
        Relative tolerance; ``None`` (default) takes the one implied by the
        printed digits (:attr:`PrintedClaim.rtol`).
    explanation : str, optional
        Known cause of a difference; turns ``differs`` into ``explained``.
    atol : float, default 0.0
        Absolute tolerance, in the claim's unit.
    cause : str, optional
        Known cause of a difference that leaves it ``differs`` (see :func:`compare`).

    Returns
    -------
    Claim

    Examples
    --------
    >>> from flexjoint.study.printed import printed_claim
    >>> compare_printed(printed_claim("2.38", "rise_time"), 0.1322).status
    'reproduced'
    """
    if not isinstance(printed, PrintedClaim):
        raise InputError("printed", "must be a PrintedClaim (see flexjoint.study.printed)")
    return compare(
        printed.eq,
        printed.quantity,
        printed.value,
        computed,
        printed.unit,
        printed.rtol if rtol is None else rtol,
        explanation,
        atol,
        cause=cause,
    )


# --------------------------------------------------------------------------- transfer functions


@dataclass(frozen=True)
class _Item:
    """A real root or a complex pair (represented by its upper root)."""

    root: complex
    pair: bool
    rtol: tuple[float, ...] = ()  # printed rtol of (a,) or (b, c)


def _items_from_roots(roots: np.ndarray, rtol: float) -> list[_Item]:
    out: list[_Item] = []
    for r in roots:
        if abs(r.imag) <= REAL_ROOT_RTOL * abs(r) or abs(r) <= ZERO_ROOT_ATOL:
            out.append(_Item(complex(r.real), False, (rtol,)))
        elif r.imag > 0:
            out.append(_Item(complex(r), True, (rtol, rtol)))
    return sorted(out, key=lambda it: (-abs(it.root), it.root.imag))


def _items_from_factored(factors: Iterable, rtol: float | None) -> list[_Item]:
    out: list[_Item] = []
    for f in factors:
        tol = f.rtol if rtol is None else (rtol,) * len(f.coeffs)
        for _ in range(f.power):
            if f.kind == "s":
                out.append(_Item(0j, False, ()))
            elif f.kind == "linear":
                out.append(_Item(complex(-f.coeffs[0]), False, tol))
            else:
                r = f.roots()[0]
                if abs(r.imag) > 0:
                    out.append(_Item(complex(r.real, abs(r.imag)), True, tol))
                else:  # a printed quadratic with real roots: compare both roots
                    for rr in f.roots():
                        out.append(_Item(complex(rr.real), False, (tol[0] + tol[1],)))
    return out


def _zpk_of(field: str, sys: Factored | control.LTI) -> Zpk:
    if isinstance(sys, Factored):
        return sys.zpk
    if isinstance(sys, control.LTI):
        return to_zpk(sys)
    raise InputError(
        field, f"must be a Factored or a python-control LTI system, got {type(sys).__name__}"
    )


def _match(thesis: Sequence[_Item], computed: Sequence[_Item]) -> dict[int, int]:
    if not thesis or not computed:
        return {}
    cost = np.empty((len(thesis), len(computed)))
    for i, a in enumerate(thesis):
        for j, b in enumerate(computed):
            cost[i, j] = abs(a.root - b.root) / max(abs(a.root), abs(b.root), 1e-300)
            if a.pair != b.pair:
                cost[i, j] += 1.0  # prefer like with like
    rows, cols = linear_sum_assignment(cost)
    return dict(zip(rows.tolist(), cols.tolist(), strict=True))


def _root_claims(
    eq: str,
    kind: str,
    thesis: list[_Item],
    computed: list[_Item],
    rtol: float | None,
    atol: float,
    explanation: str | None,
) -> list[Claim]:
    out: list[Claim] = []
    pairing = _match(thesis, computed)
    counters = {"origin": 0, "real": 0, "pair": 0}
    for i, it in enumerate(thesis):
        c = computed[pairing[i]] if i in pairing else None
        if it.pair:
            counters["pair"] += 1
            q = f"{kind}_pair_{counters['pair']}"
            wn_t, z_t = abs(it.root), -it.root.real / abs(it.root)
            wn_c = abs(c.root) if c else float("nan")
            z_c = (
                (-c.root.real / abs(c.root) if abs(c.root) else float("nan")) if c else float("nan")
            )
            b_tol, c_tol = it.rtol if it.rtol else (0.0, 0.0)
            tol_wn = c_tol / 2 if rtol is None else rtol
            tol_z = b_tol + c_tol / 2 if rtol is None else rtol
            extra = _mismatch(it, c)
            out.append(
                _with_extra(compare(eq, f"{q}_wn", wn_t, wn_c, "rad/s", tol_wn, explanation), extra)
            )
            out.append(
                _with_extra(compare(eq, f"{q}_zeta", z_t, z_c, "", tol_z, explanation), extra)
            )
        elif it.root == 0:
            counters["origin"] += 1
            q = f"{kind}_origin_{counters['origin']}"
            val = c.root.real if c else float("nan")
            out.append(
                _with_extra(
                    compare(eq, q, 0.0, val, "rad/s", 0.0, explanation, atol), _mismatch(it, c)
                )
            )
        else:
            counters["real"] += 1
            q = f"{kind}_real_{counters['real']}"
            tol = (it.rtol[0] if it.rtol else 0.0) if rtol is None else rtol
            val = c.root.real if c else float("nan")
            out.append(
                _with_extra(
                    compare(eq, q, it.root.real, val, "rad/s", tol, explanation),
                    _mismatch(it, c),
                )
            )
    return out


def _mismatch(thesis: _Item, computed: _Item | None) -> str:
    if computed is None:
        return "no computed root left to pair with"
    if thesis.pair and not computed.pair:
        return f"paired with a real computed root {computed.root.real:.6g}"
    if not thesis.pair and computed.pair:
        return f"paired with a computed complex pair {computed.root:.6g}; real part compared"
    return ""


def _with_extra(claim: Claim, extra: str) -> Claim:
    return dataclasses.replace(claim, note=f"{claim.note}; {extra}") if extra else claim


def compare_tf(
    eq: str,
    thesis_tf: Factored | control.LTI,
    computed_tf: Factored | control.LTI,
    rtol: float | None = None,
    *,
    atol: float = ORIGIN_ATOL,
    explanation: str | None = None,
) -> list[Claim]:
    """Claims for the gain and every root of a printed transfer function.

    Roots are paired with the computed ones by a minimum-cost assignment
    (``scipy.optimize.linear_sum_assignment`` on the relative distance, real
    roots preferring real roots and pairs pairs). Claims are named ``gain``,
    ``n_zeros``/``n_poles`` (counts, exact), ``zero_real_k``/``pole_real_k``
    (a real root), ``pole_origin_k`` (a root at 0, absolute difference with
    ``atol``), and ``pole_pair_k_wn``/``pole_pair_k_zeta`` for a complex pair
    (natural frequency and damping), numbered in the printed order.

    Parameters
    ----------
    eq : str
        Equation number of the printed transfer function.
    thesis_tf : Factored or control.LTI
        The printed transfer function (a :class:`~flexjoint.factored.Factored`
        parsed from the printed text keeps the printed precision of each number).
    computed_tf : Factored or control.LTI
        The computed one.
    rtol : float, optional
        One relative tolerance for all claims. Default: the printed precision
        of each coefficient (needs a ``Factored`` thesis): ``(s+a)`` → that of
        ``a``; ``(s²+bs+c)`` → ``rtol_c/2`` for ωn and ``rtol_b + rtol_c/2`` for ζ.
    atol : float
        Absolute tolerance for printed roots at 0 (:data:`ORIGIN_ATOL`).
    explanation : str, optional
        Known cause of differences, passed to every :func:`compare`.

    Examples
    --------
    >>> from flexjoint.factored import parse_factored
    >>> printed = parse_factored("200 (s^2+40.5s+5e4) / (s (s+1)(s^2+56.7s+7e4))")
    >>> computed = control.tf([200.0, 8100.0, 1e7], [1.0, 57.7, 70056.7, 70000.0, 0.0])
    >>> claims = compare_tf("2.19", printed, computed)
    >>> [c.quantity for c in claims][:5]
    ['gain', 'n_zeros', 'n_poles', 'zero_pair_1_wn', 'zero_pair_1_zeta']
    >>> claims_summary(claims)
    {'reproduced': 9, 'differs': 0, 'explained': 0, 'info': 0, 'total': 9}
    """
    thesis_zpk = _zpk_of("thesis_tf", thesis_tf)
    computed_zpk = _zpk_of("computed_tf", computed_tf)
    kt, zt, pt = thesis_zpk.gain, thesis_zpk.zeros, thesis_zpk.poles
    kc, zc, pc = computed_zpk.gain, computed_zpk.zeros, computed_zpk.poles
    if rtol is None and not isinstance(thesis_tf, Factored):
        raise InputError(
            "rtol", "needed when thesis_tf is not a Factored (no printed digits known)"
        )
    if rtol is not None:
        rtol = check_positive("rtol", rtol, allow_zero=True)
    if isinstance(thesis_tf, Factored):
        tz = _items_from_factored(thesis_tf.num, rtol)
        tp = _items_from_factored(thesis_tf.den, rtol)
        gain_tol = thesis_tf.gain_rtol if rtol is None else rtol
    else:
        tz, tp = _items_from_roots(zt, rtol or 0.0), _items_from_roots(pt, rtol or 0.0)
        gain_tol = rtol or 0.0
    cz, cp = _items_from_roots(zc, 0.0), _items_from_roots(pc, 0.0)
    out = [compare(eq, "gain", kt, kc, "", gain_tol, explanation)]
    out.append(compare(eq, "n_zeros", float(len(zt)), float(len(zc)), "", 0.0, explanation))
    out.append(compare(eq, "n_poles", float(len(pt)), float(len(pc)), "", 0.0, explanation))
    out += _root_claims(eq, "zero", tz, cz, rtol, atol, explanation)
    out += _root_claims(eq, "pole", tp, cp, rtol, atol, explanation)
    return out


# --------------------------------------------------------------------------- output


def claims_to_records(claims: Iterable[Claim]) -> list[dict[str, Any]]:
    """JSON-ready dicts; non-finite floats become ``None`` and the note says so.

    Parameters
    ----------
    claims : iterable of Claim
        The claims to convert.

    Returns
    -------
    list of dict
        One dict per claim with the :class:`Claim` fields as keys.

    Raises
    ------
    InputError
        An element is not a :class:`Claim`.

    Examples
    --------
    >>> c = compare("4.16", "overshoot", 2.18, float("nan"), "%", 0.01)
    >>> r = claims_to_records([c])[0]
    >>> r["computed"], r["rel_diff"], r["note"].endswith("written as null")
    (None, None, True)
    """
    out = []
    for c in claims:
        if not isinstance(c, Claim):
            raise InputError("claims", f"must contain Claim objects, got {type(c).__name__}")
        rec = dataclasses.asdict(c)
        nulls = []
        for k, v in rec.items():
            if isinstance(v, float) and not math.isfinite(v):
                nulls.append(f"{k}={v}")
                rec[k] = None
        if nulls:
            rec["note"] = f"{rec['note']}; {', '.join(nulls)} written as null"
        out.append(rec)
    return out


def write_claims_json(claims: Iterable[Claim], path: str | os.PathLike[str]) -> Path:
    """Write the claims as a JSON list of objects, atomically.

    The file is written to a temporary file in the same directory and moved
    into place with :func:`os.replace`, so readers never see a partial file.
    NaN/inf are never written (they become ``null``, see :func:`claims_to_records`).

    Parameters
    ----------
    claims : iterable of Claim
        The claims to write.
    path : str or os.PathLike
        Target file; its directory must exist.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    InputError
        The directory does not exist, or an element is not a :class:`Claim`.

    Examples
    --------
    >>> import json, pathlib, tempfile
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> c = compare("2.38", "rise_time", 0.132, 0.1318, "s", 0.004)
    >>> p = write_claims_json([c], d / "c.json")
    >>> json.loads(p.read_text())[0]["status"]
    'reproduced'
    """
    records = claims_to_records(claims)
    text = json.dumps(records, indent=2, ensure_ascii=False, allow_nan=False) + "\n"
    target = Path(path)
    if not target.parent.is_dir():
        raise InputError("path", f"directory {str(target.parent)!r} does not exist")
    with atomic_open(target) as fh:
        fh.write(text.encode("utf-8"))
    return target


def claims_summary(claims: Iterable[Claim]) -> dict[str, int]:
    """Count the claims per status (plus ``total``).

    Parameters
    ----------
    claims : iterable of Claim
        The claims to count.

    Returns
    -------
    dict of str to int
        One count per status of :data:`STATUSES`, then ``total``.

    Examples
    --------
    >>> claims_summary([])
    {'reproduced': 0, 'differs': 0, 'explained': 0, 'info': 0, 'total': 0}
    """
    counts = dict.fromkeys(STATUSES, 0)
    for c in claims:
        if not isinstance(c, Claim):
            raise InputError("claims", f"must contain Claim objects, got {type(c).__name__}")
        counts[c.status] += 1
    counts["total"] = sum(counts.values())
    return counts


def unexplained(claims: Iterable[Claim]) -> list[Claim]:
    """The claims with status ``differs`` and no known cause (an empty ``cause``).

    Parameters
    ----------
    claims : iterable of Claim
        The claims to filter.

    Returns
    -------
    list of Claim
        In the given order.

    Examples
    --------
    >>> a = compare("a.1", "x", 1.0, 2.0, "", 0.0)
    >>> b = compare("a.1", "y", 1.0, 2.0, "", 0.0, cause="a different plant")
    >>> [c.quantity for c in unexplained([a, b])]
    ['x']
    """
    out = []
    for c in claims:
        if not isinstance(c, Claim):
            raise InputError("claims", f"must contain Claim objects, got {type(c).__name__}")
        if c.status == "differs" and not c.cause.strip():
            out.append(c)
    return out


def with_cause(
    claims: Iterable[Claim], cause: str, *, only: Callable[[Claim], bool] | None = None
) -> list[Claim]:
    """Give every ``differs`` claim without a cause (and selected by ``only``) this ``cause``.

    The status stays ``differs``: use this for a known cause that does not
    reproduce the printed number (``explain`` in :mod:`.common` is for one that does).

    Parameters
    ----------
    claims : iterable of Claim
        The claims; only those with status ``differs`` and an empty cause change.
    cause : str
        A short sentence with the evidence.
    only : callable, optional
        Predicate selecting the claims to touch (default: all).

    Returns
    -------
    list of Claim

    Examples
    --------
    >>> c = compare("5.7", "stable", 1.0, 0.0, "", 0.0)
    >>> with_cause([c], "closed-loop poles 116.6 ± 206.3j")[0].cause
    'closed-loop poles 116.6 ± 206.3j'
    """
    if not isinstance(cause, str) or not cause.strip():
        raise InputError("cause", "must be a non-empty sentence naming the cause")
    out = []
    for c in claims:
        hit = c.status == "differs" and not c.cause and (only is None or only(c))
        out.append(dataclasses.replace(c, cause=cause.strip()) if hit else c)
    return out


def as_info(claims: Iterable[Claim], why: str) -> list[Claim]:
    """Mark comparisons as informational (status ``info``), keeping their numbers.

    For comparisons that are not claims of the study, e.g. the roots of a
    printed H∞ solver output against a re-synthesised controller: H∞
    controllers are not unique, so their invariants are the claims. The note
    keeps whether the comparison was within its tolerance.

    Parameters
    ----------
    claims : iterable of Claim
        The comparisons.
    why : str
        Why they are informational (becomes the ``cause``).

    Returns
    -------
    list of Claim

    Examples
    --------
    >>> c = compare("2.34", "pole_real_1", -0.02439, -663.0, "rad/s", 2e-4)
    >>> i = as_info([c], "solver outputs are not unique")[0]
    >>> i.status, i.note.startswith("outside tolerance (information)")
    ('info', True)
    """
    if not isinstance(why, str) or not why.strip():
        raise InputError("why", "must be a non-empty sentence")
    out = []
    for c in claims:
        if not isinstance(c, Claim):
            raise InputError("claims", f"must contain Claim objects, got {type(c).__name__}")
        within = "within tolerance" if c.status == "reproduced" else "outside tolerance"
        out.append(
            dataclasses.replace(
                c, status="info", note=f"{within} (information); {c.note}", cause=why.strip()
            )
        )
    return out
