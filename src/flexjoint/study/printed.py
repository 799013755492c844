"""The source study's printed transfer functions and numbers, loaded from TOML.

The data files ``study/data/chapter{2..6}.toml`` and ``study/data/common.toml``
transcribe the printed numbers of the study: plants, weights, solver outputs,
controllers, closed loops, gains ``Kc`` and scalar claims, each under its
equation number, plus the specification set and the known inconsistencies.
They are *claims to check*, never results. Every entry is validated on load:
unknown keys, malformed equation numbers, numbers or transfer-function texts
raise :class:`~flexjoint.errors.InputError` naming the file and entry.

Equation numbers are looked up as the study writes them (``"4.10"``, ``"2.20–2.24"``;
an ASCII hyphen is accepted for the en dash). When one equation prints several
transfer functions (``(3.3)`` has ``W1`` and ``W2``) pass the ``name`` too.

Examples
--------
>>> G = printed_tf("2.19")
>>> sorted(round(float(abs(p)), 2) for p in G.poles())
[0.0, 1.0, 264.58, 264.58]
>>> load_chapter(4).kc["4.13"]
1.2
>>> print(printed_factored("3.3", "W2"))
(s+0.5)²/1.0487
"""

from __future__ import annotations

import difflib
import functools
import importlib.resources
import math
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import control

from ..errors import InputError
from ..factored import Factored, parse_factored, printed_rtol

__all__ = [
    "CHAPTERS",
    "Chapter",
    "Common",
    "Inconsistency",
    "PrintedClaim",
    "PrintedTF",
    "SpecItem",
    "inconsistency",
    "load_chapter",
    "load_common",
    "printed_claim",
    "printed_claims",
    "printed_entry",
    "printed_factored",
    "printed_tf",
]

#: Chapters with a data file.
CHAPTERS = (2, 3, 4, 5, 6)

ROLES = frozenset(
    {
        "plant",
        "notch",
        "weight",
        "weight_inverse",
        "synthesis_weight",
        "solver_output",
        "controller",
        "open_loop",
        "closed_loop",
    }
)
_EQ_RE = re.compile(r"^(\d+\.\d+(–\d+\.\d+)?|§\d+(\.\d+)?|Table \d+\.\d+|Fig\. \d+\.\d+)$")
_QUANTITY_RE = re.compile(r"^[a-z][a-z0-9_]*$")
_NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def normalise_eq(eq: str) -> str:
    """Canonical spelling of an equation label: no parentheses, en dash in ranges.

    Examples
    --------
    >>> normalise_eq("(2.20-2.24)")
    '2.20–2.24'
    """
    if not isinstance(eq, str):
        raise InputError("eq", f"must be a string such as '4.10', got {eq!r}")
    e = eq.strip()
    if e.startswith("(") and e.endswith(")"):
        e = e[1:-1].strip()
    return re.sub(r"(\d)\s*[-−]\s*(\d)", r"\1–\2", e)


# --------------------------------------------------------------------------- records


@dataclass(frozen=True)
class PrintedTF:
    """One printed transfer function (a claim, not a result)."""

    chapter: int
    eq: str
    name: str
    role: str
    expr: str
    description: str
    factored: Factored
    kc: float | None = None
    spec_eq: str | None = None
    reconstructed: bool = False

    @property
    def key(self) -> str:
        """``"eq/name"``, unique across all chapters."""
        return f"{self.eq}/{self.name}"

    def tf(self) -> control.TransferFunction:
        """The transfer function, built from its roots."""
        return self.factored.tf()


@dataclass(frozen=True)
class PrintedClaim:
    """One printed scalar: ``value`` as a float and ``text`` as printed."""

    chapter: int | None
    eq: str
    quantity: str
    text: str
    value: float
    unit: str
    description: str

    @property
    def rtol(self) -> float:
        """Relative half-unit of the last digit as written (0 for a printed 0).

        Scalars in the study's text are written by hand (``0.132 s``, ``13.1 %``),
        so their digits count as written; transfer-function coefficients come
        from a numeric display and count at least
        :data:`~flexjoint.factored.STUDY_MIN_DIGITS` digits.
        """
        return printed_rtol(self.text)


@dataclass(frozen=True)
class SpecItem:
    """One specification value."""

    name: str
    text: str
    value: float
    unit: str
    description: str


@dataclass(frozen=True)
class Inconsistency:
    """A known inconsistency of the source, citable by ``id``."""

    id: str
    source: str
    eqs: tuple[str, ...]
    text: str


@dataclass(frozen=True, eq=False)
class Chapter:
    """Everything one chapter prints.

    Attributes
    ----------
    number, title : int, str
    tfs : tuple of PrintedTF
    claims : tuple of PrintedClaim
    parameters : mapping of str to str
        Printed parameter values (strings, as printed), with key ``eq``.
    extra : mapping
        Other tables of the file (``range``, ``corners``, ``targets``) as read.
    """

    number: int
    title: str
    tfs: tuple[PrintedTF, ...]
    claims: tuple[PrintedClaim, ...]
    parameters: Mapping[str, str] = field(default_factory=dict)
    extra: Mapping[str, Any] = field(default_factory=dict)

    @property
    def kc(self) -> dict[str, float]:
        """``Kc`` of every controller that prints one, keyed by equation."""
        return {t.eq: t.kc for t in self.tfs if t.kc is not None}

    def entry(self, eq: str, name: str | None = None) -> PrintedTF:
        """The printed entry ``eq`` (and ``name`` if the equation has several)."""
        return _find(self.tfs, eq, name, f"chapter {self.number}")

    def tf(self, eq: str, name: str | None = None) -> control.TransferFunction:
        """Transfer function of the printed entry."""
        return self.entry(eq, name).tf()

    def factored(self, eq: str, name: str | None = None) -> Factored:
        """Factored form of the printed entry."""
        return self.entry(eq, name).factored

    def claim(self, eq: str, quantity: str) -> PrintedClaim:
        """The printed scalar ``quantity`` of equation ``eq``."""
        return _find_claim(self.claims, eq, quantity)


@dataclass(frozen=True, eq=False)
class Common:
    """Specifications, spec-derived claims and known inconsistencies."""

    title: str
    specs: Mapping[str, SpecItem]
    specs_position: Mapping[str, SpecItem]
    claims: tuple[PrintedClaim, ...]
    inconsistencies: Mapping[str, Inconsistency]


# --------------------------------------------------------------------------- validation


def _read(filename: str) -> dict[str, Any]:
    res = importlib.resources.files("flexjoint.study") / "data" / filename
    try:
        text = res.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("study.data", f"missing data file {filename}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"study.data.{filename}", f"invalid TOML: {exc}") from None


def _keys(where: str, table: Mapping[str, Any], required: set[str], optional: set[str]) -> None:
    missing = required - set(table)
    if missing:
        raise InputError(where, f"missing keys {sorted(missing)}")
    unknown = set(table) - required - optional
    if unknown:
        raise InputError(
            where, f"unknown keys {sorted(unknown)}; allowed {sorted(required | optional)}"
        )


def _str(where: str, value: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        raise InputError(where, f"must be a non-empty string, got {value!r}")
    return value


def _eq(where: str, value: Any) -> str:
    eq = _str(where, value)
    if not _EQ_RE.match(eq):
        raise InputError(where, f"not an equation label like '4.10' or '2.20–2.24': {eq!r}")
    return eq


def _number(where: str, value: Any) -> float:
    text = _str(where, value)
    try:
        x = float(text)
    except ValueError:
        raise InputError(where, f"not a number: {text!r}") from None
    if not math.isfinite(x):
        raise InputError(where, f"must be finite, got {text!r}")
    return x


def _tf_entry(chapter: int, where: str, t: Mapping[str, Any]) -> PrintedTF:
    _keys(
        where,
        t,
        {"eq", "name", "role", "expr", "description"},
        {"kc", "spec_eq", "reconstructed"},
    )
    eq = _eq(f"{where}.eq", t["eq"])
    name = _str(f"{where}.name", t["name"])
    if not _NAME_RE.match(name):
        raise InputError(f"{where}.name", f"must be an identifier, got {name!r}")
    role = _str(f"{where}.role", t["role"])
    if role not in ROLES:
        raise InputError(f"{where}.role", f"must be one of {sorted(ROLES)}, got {role!r}")
    reconstructed = t.get("reconstructed", False)
    if not isinstance(reconstructed, bool):
        raise InputError(f"{where}.reconstructed", "must be true or false")
    return PrintedTF(
        chapter=chapter,
        eq=eq,
        name=name,
        role=role,
        expr=t["expr"],
        description=_str(f"{where}.description", t["description"]),
        factored=parse_factored(_str(f"{where}.expr", t["expr"]), field=f"{where}.expr"),
        kc=_number(f"{where}.kc", t["kc"]) if "kc" in t else None,
        spec_eq=_eq(f"{where}.spec_eq", t["spec_eq"]) if "spec_eq" in t else None,
        reconstructed=reconstructed,
    )


def _claim_entry(chapter: int | None, where: str, c: Mapping[str, Any]) -> PrintedClaim:
    _keys(where, c, {"eq", "quantity", "value", "unit", "description"}, set())
    quantity = _str(f"{where}.quantity", c["quantity"])
    if not _QUANTITY_RE.match(quantity):
        raise InputError(f"{where}.quantity", f"must be snake_case, got {quantity!r}")
    if not isinstance(c["unit"], str):
        raise InputError(f"{where}.unit", "must be a string ('' when dimensionless)")
    return PrintedClaim(
        chapter=chapter,
        eq=_eq(f"{where}.eq", c["eq"]),
        quantity=quantity,
        text=c["value"],
        value=_number(f"{where}.value", c["value"]),
        unit=c["unit"],
        description=_str(f"{where}.description", c["description"]),
    )


def _unique(where: str, items: list[Any], key) -> None:
    seen: set[Any] = set()
    for it in items:
        k = key(it)
        if k in seen:
            raise InputError(where, f"duplicate entry {k!r}")
        seen.add(k)


# --------------------------------------------------------------------------- loaders


@functools.cache
def load_chapter(n: int) -> Chapter:
    """Load and validate ``study/data/chapter{n}.toml``.

    Parameters
    ----------
    n : int
        Chapter number, one of :data:`CHAPTERS` (2–6).

    Returns
    -------
    Chapter
        The chapter's printed transfer functions, scalar claims, parameters
        and extra tables (cached: the same object on every call).

    Raises
    ------
    InputError
        Unknown chapter number, or the data file is invalid.

    Examples
    --------
    >>> ch = load_chapter(3)
    >>> ch.kc
    {'3.7': 35.0, '3.15': 2.2}
    >>> ch.claim("3.10", "rise_time").value
    0.0597
    """
    if isinstance(n, bool) or n not in CHAPTERS:
        raise InputError("chapter", f"must be one of {list(CHAPTERS)}, got {n!r}")
    fname = f"chapter{n}.toml"
    data = _read(fname)
    where = f"study.data.{fname}"
    _keys(
        where,
        data,
        {"chapter", "title"},
        {"tf", "claim", "parameters", "range", "corners", "targets"},
    )
    if data["chapter"] != n:
        raise InputError(f"{where}.chapter", f"must be {n}, got {data['chapter']!r}")
    tfs = [_tf_entry(n, f"{where}.tf[{i}]", t) for i, t in enumerate(data.get("tf", []))]
    claims = [
        _claim_entry(n, f"{where}.claim[{i}]", c) for i, c in enumerate(data.get("claim", []))
    ]
    _unique(f"{where}.tf", tfs, lambda t: t.key)
    _unique(f"{where}.claim", claims, lambda c: (c.eq, c.quantity))
    params = dict(data.get("parameters", {}))
    for k, v in params.items():
        (_eq if k == "eq" else _str)(f"{where}.parameters.{k}", v)
    extra = {k: data[k] for k in ("range", "corners", "targets") if k in data}
    return Chapter(
        number=n,
        title=_str(f"{where}.title", data["title"]),
        tfs=tuple(tfs),
        claims=tuple(claims),
        parameters=MappingProxyType(params),
        extra=MappingProxyType(extra),
    )


def _specs(where: str, table: Mapping[str, Any]) -> Mapping[str, SpecItem]:
    out = {}
    for name, item in table.items():
        w = f"{where}.{name}"
        if not isinstance(item, Mapping):
            raise InputError(w, "must be a table {value, unit, description}")
        _keys(w, item, {"value", "unit", "description"}, set())
        out[name] = SpecItem(
            name,
            item["value"],
            _number(f"{w}.value", item["value"]),
            item["unit"],
            item["description"],
        )
    return MappingProxyType(out)


@functools.cache
def load_common() -> Common:
    """Load ``study/data/common.toml``: specs, spec-derived claims, inconsistencies.

    Examples
    --------
    >>> c = load_common()
    >>> c.specs["rise_time_max"].value, c.specs_position["rise_time_max"].value
    (0.5, 0.2)
    >>> "4.3-real-pole" in c.inconsistencies
    True
    """
    where = "study.data.common.toml"
    data = _read("common.toml")
    _keys(where, data, {"title", "specs", "specs_position"}, {"claim", "inconsistency"})
    claims = [
        _claim_entry(None, f"{where}.claim[{i}]", c) for i, c in enumerate(data.get("claim", []))
    ]
    _unique(f"{where}.claim", claims, lambda c: (c.eq, c.quantity))
    incs: dict[str, Inconsistency] = {}
    for i, item in enumerate(data.get("inconsistency", [])):
        w = f"{where}.inconsistency[{i}]"
        _keys(w, item, {"id", "source", "eqs", "text"}, set())
        iid = _str(f"{w}.id", item["id"])
        if iid in incs:
            raise InputError(f"{w}.id", f"duplicate id {iid!r}")
        eqs = tuple(_eq(f"{w}.eqs", e) for e in item["eqs"])
        incs[iid] = Inconsistency(
            iid, _str(f"{w}.source", item["source"]), eqs, _str(f"{w}.text", item["text"])
        )
    return Common(
        title=_str(f"{where}.title", data["title"]),
        specs=_specs(f"{where}.specs", data["specs"]),
        specs_position=_specs(f"{where}.specs_position", data["specs_position"]),
        claims=tuple(claims),
        inconsistencies=MappingProxyType(incs),
    )


# --------------------------------------------------------------------------- look-ups


def _all_tfs() -> tuple[PrintedTF, ...]:
    return tuple(t for n in CHAPTERS for t in load_chapter(n).tfs)


def _find(tfs: tuple[PrintedTF, ...], eq: str, name: str | None, scope: str) -> PrintedTF:
    e = normalise_eq(eq)
    if name is None and "/" in e:
        e, name = e.split("/", 1)
    hits = [t for t in tfs if t.eq == e and (name is None or t.name == name)]
    if len(hits) == 1:
        return hits[0]
    if len(hits) > 1:
        names = ", ".join(t.name for t in hits)
        raise InputError(
            "name", f"equation {e!r} prints several transfer functions ({names}); pass name="
        )
    keys = sorted({t.eq for t in tfs} | {t.key for t in tfs})
    close = difflib.get_close_matches(e if name is None else f"{e}/{name}", keys, n=5, cutoff=0.5)
    hint = f"; close matches: {', '.join(close)}" if close else ""
    what = e if name is None else f"{e}/{name}"
    raise InputError("eq", f"no printed transfer function {what!r} in {scope}{hint}")


def _find_claim(claims: tuple[PrintedClaim, ...], eq: str, quantity: str) -> PrintedClaim:
    e = normalise_eq(eq)
    for c in claims:
        if c.eq == e and c.quantity == quantity:
            return c
    keys = sorted(f"{c.eq}/{c.quantity}" for c in claims)
    close = difflib.get_close_matches(f"{e}/{quantity}", keys, n=5, cutoff=0.5)
    hint = f"; close matches: {', '.join(close)}" if close else ""
    raise InputError("eq", f"no printed claim {e!r} {quantity!r}{hint}")


def printed_entry(eq: str, name: str | None = None) -> PrintedTF:
    """The printed transfer-function entry of any chapter (``"4.10"``, ``("3.3", "W1")``).

    Parameters
    ----------
    eq : str
        Equation number as printed, e.g. ``"4.10"``.
    name : str, optional
        Name of the transfer function when an equation prints several
        (``"W1"`` and ``"W2"`` of (3.3)); ``None`` when it prints one.

    Returns
    -------
    PrintedTF
        The entry: factored form, role, description and printed ``Kc``.

    Raises
    ------
    InputError
        No such entry; the message lists close matches.

    Examples
    --------
    >>> printed_entry("4.23").kc
    1.8
    >>> try:
    ...     printed_entry("4.01")
    ... except InputError as exc:
    ...     print(str(exc).split("; ")[1])
    close matches: 4.21, 4.20, 4.19, 4.15, 4.14
    """
    return _find(_all_tfs(), eq, name, "the study")


def printed_factored(eq: str, name: str | None = None) -> Factored:
    """Factored form of a printed transfer function.

    Parameters
    ----------
    eq : str
        Equation number as printed, e.g. ``"4.13"``.
    name : str, optional
        Name of the transfer function when the equation prints several.

    Returns
    -------
    Factored
        The printed gain and factors, exactly as printed (no rounding).

    Examples
    --------
    >>> f = printed_factored("4.13")
    >>> f.gain, len(f.zpk.poles)
    (134.22, 5)
    """
    return printed_entry(eq, name).factored


def printed_tf(eq: str, name: str | None = None) -> control.TransferFunction:
    """A printed transfer function of any chapter, built from its roots.

    Parameters
    ----------
    eq : str
        Equation number as printed, e.g. ``"4.13"``.
    name : str, optional
        Name of the transfer function when the equation prints several.

    Returns
    -------
    control.TransferFunction
        The transfer function of the printed factors.

    Examples
    --------
    >>> round(float(printed_tf("4.13").num[0][0][0]), 2)
    134.22
    """
    return printed_entry(eq, name).tf()


def printed_claims() -> list[PrintedClaim]:
    """Every printed scalar claim: the spec-derived ones, then chapters 2–6.

    Returns
    -------
    list of PrintedClaim
        In that order; each chapter's in file order.

    Examples
    --------
    >>> claims = printed_claims()
    >>> claims[0].eq, claims[0].quantity, claims[0].value
    ('§3', 'zeta', 0.5912)
    >>> any(c.eq == "2.38" and c.quantity == "rise_time" for c in claims)
    True
    """
    out = list(load_common().claims)
    for n in CHAPTERS:
        out.extend(load_chapter(n).claims)
    return out


def printed_claim(eq: str, quantity: str) -> PrintedClaim:
    """One printed scalar claim of any chapter.

    Parameters
    ----------
    eq : str
        Equation number as printed (``"2.38"``, or a range such as
        ``"2.20–2.24"``).
    quantity : str
        The snake_case quantity name (``"rise_time"``, ``"omega_n"``).

    Returns
    -------
    PrintedClaim

    Raises
    ------
    InputError
        No such claim; the message lists close matches.

    Examples
    --------
    >>> printed_claim("2.38", "rise_time").value
    0.132
    """
    return _find_claim(tuple(printed_claims()), eq, quantity)


def inconsistency(iid: str) -> Inconsistency:
    """A known inconsistency by id (``"4.3-real-pole"``).

    Parameters
    ----------
    iid : str
        The inconsistency id, as in ``docs/inconsistencies.md``.

    Returns
    -------
    Inconsistency
        Its source page, the equations concerned and the explanation.

    Raises
    ------
    InputError
        Unknown id; the message lists the close (or all) known ids.

    Examples
    --------
    >>> inconsistency("4.3-real-pole").eqs
    ('4.3', '4.5', '6.7–6.9')
    """
    incs = load_common().inconsistencies
    if iid not in incs:
        close = difflib.get_close_matches(str(iid), list(incs), n=5, cutoff=0.4)
        raise InputError(
            "id", f"unknown inconsistency {iid!r}; known: {', '.join(close or sorted(incs))}"
        )
    return incs[iid]
