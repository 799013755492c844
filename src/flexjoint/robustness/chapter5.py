"""The study's chapter 5, recomputed: robustness of three printed controller pairs.

Pairs (printed controllers, SPEC §6 "Chapter 5"):

* ``"chapter 4"`` — (4.13) / (4.23);
* ``"solution I"`` — (5.2) / (5.3), robust in overshoot;
* ``"solution II"`` — (5.6) / (5.7), robust in rise time.

Each pair is first checked on the nominal COMAU plant (physics parameters,
``Kt = 1.0536`` implied by (4.15)): if the nested loop (or the velocity loop
alone) is not internally stable, the report says so plainly and lists the
unstable closed-loop poles. The same check is repeated with the motor
friction ``fm = 0.00996`` that SPEC §12 finds consistent with the printed
plant (4.3) (``"4.3-real-pole"``), because the printed controllers were
designed on the printed plant.

Then, for every Table 5.1 row (one parameter over its range, the others
nominal; ``points`` grid points, ends included) and for every corner of
``(Kt, Kr)`` and ``(Kt, Kr, fm, f)`` (5.8–5.13; with Kt ± 5 % and, separately,
Kt ± 30 %, the two Kt rows of Table 5.1), the batch engine gives stability,
overshoot, rise-time and settling-time ranges.

SPEC prints only the *ranges* of chapter 5, not the table's metric values,
so the only :class:`~flexjoint.study.claims.Claim` objects are the range
bounds SPEC prints as numbers (``Kr`` from ± 10 %: 172.215 … 210.485); the
metric tables are computed results, with no thesis value attached.

Examples
--------
>>> res = reproduce_chapter5(points=3)  # doctest: +SKIP
>>> [c.status for c in res.claims]  # doctest: +SKIP
['reproduced', 'reproduced']
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InputError
from ..loops import LoopBlocks, nested_loop
from ..models import MotorLinkParams, load_parameter_set, motorlink_ss
from ..study.claims import Claim, compare, printed_rtol
from ..study.printed import load_chapter, printed_tf
from .batch import evaluate
from .margins import batch_loop_margins
from .sweep import Samples, corners, grid
from .tables import format_table, summary_row
from .uncertain import UncertainBox

__all__ = ["PAIRS", "Chapter5Result", "PairReport", "reproduce_chapter5", "table51_rows"]

#: The printed controller pairs of chapters 4 and 5: name -> (Gc_v eq, Gc_p eq).
PAIRS = {
    "chapter 4": ("4.13", "4.23"),
    "solution I": ("5.2", "5.3"),
    "solution II": ("5.6", "5.7"),
}
#: Kt implied by the printed loop (4.15) (the study never prints Kt).
KT_IMPLIED = 1.0536
#: Motor friction consistent with the printed plant (4.3) (SPEC §12).
FM_PRINTED = 0.00996


@dataclass(frozen=True)
class PairReport:
    """Chapter-5 results of one controller pair."""

    name: str
    eqs: tuple[str, str]
    nominal_stable: bool
    nominal_note: str
    printed_plant_note: str
    rows: list[dict[str, Any]] = field(repr=False)

    def table(self) -> str:
        """The rows as a text table."""
        return format_table(self.rows)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "name": self.name,
            "controllers": list(self.eqs),
            "nominal_stable": self.nominal_stable,
            "nominal_note": self.nominal_note,
            "printed_plant_note": self.printed_plant_note,
            "rows": self.rows,
        }


@dataclass(frozen=True)
class Chapter5Result:
    """Claims (printed range bounds) and the computed tables of every pair."""

    claims: list[Claim]
    pairs: dict[str, PairReport]
    Kt: float
    note: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "Kt": self.Kt,
            "note": self.note,
            "claims": [c.__dict__ for c in self.claims],
            "pairs": {k: v.to_dict() for k, v in self.pairs.items()},
        }


def _ranges() -> list[dict[str, Any]]:
    return list(load_chapter(5).extra.get("range", []))


def table51_rows(params: MotorLinkParams, Kt: float) -> list[tuple[str, UncertainBox]]:
    """One single-parameter box per Table 5.1 row, from ``study/data/chapter5.toml``.

    Examples
    --------
    >>> rows = table51_rows(load_parameter_set("comau_axis1"), 1.0536)
    >>> [label for label, _ in rows][:3]
    ['Jm ± 5 %', 'Jl ± 5 %', 'Kt ± 5 %']
    """
    out = []
    for r in _ranges():
        name = r["parameter"]
        if "rel" in r:
            rel = float(r["rel"])
            spec = {name: {"rel": rel}}
            label = f"{name} ± {100 * rel:g} %"
        else:
            spec = {name: {"low": float(r["low"]), "high": float(r["high"])}}
            label = f"{r['low']} <= {name} <= {r['high']}"
        out.append((label, UncertainBox.from_spec(params, Kt, spec)))
    return out


def _claims(params: MotorLinkParams, Kt: float) -> list[Claim]:
    """Range bounds SPEC prints as numbers (a relative range with absolute bounds)."""
    claims = []
    for r in _ranges():
        if not ("rel" in r and "low" in r and "high" in r):
            continue
        name = r["parameter"]
        box = UncertainBox.from_spec(params, Kt, {name: {"rel": float(r["rel"])}})
        p = box.parameters[0]
        for end, computed in (("low", p.low), ("high", p.high)):
            claims.append(
                compare(
                    "Table 5.1",
                    f"{name.lower()}_{end}",
                    float(r[end]),
                    computed,
                    "",
                    printed_rtol(r[end]),
                )
            )
    return claims


def _stability_note(params: MotorLinkParams, Kt: float, Kv, Kp) -> tuple[bool, str]:
    nl = nested_loop(motorlink_ss(params), Kv, Kp, LoopBlocks(Kt=Kt))
    parts = []
    for what, loop in (("velocity loop", nl.velocity), ("nested position loop", nl.position)):
        if loop.stable:
            parts.append(f"{what} stable (slowest pole {np.max(loop.poles.real):.4g})")
        else:
            bad = loop.poles[loop.poles.real >= 0]
            parts.append(
                f"{what} NOT internally stable; unstable closed-loop poles: "
                + ", ".join(f"{z.real:.6g}{z.imag:+.6g}j" for z in bad)
            )
    return nl.stable, "; ".join(parts)


def _row(samples: Samples, label: str, Kv, Kp) -> dict[str, Any]:
    res = evaluate(samples.values, Kv, Kp)
    row = summary_row(samples, res, label, margins=batch_loop_margins(samples.values, Kv, Kp))
    row["kind"] = samples.kind
    return row


def reproduce_chapter5(points: int = 11, *, Kt: float = KT_IMPLIED) -> Chapter5Result:
    """Table 5.1 rows and corner cases for the three printed pairs, recomputed.

    Parameters
    ----------
    points : int
        Grid points per Table 5.1 row (ends included).
    Kt : float
        Nominal actuator gain (default: the value (4.15) implies).

    Returns
    -------
    Chapter5Result
        ``claims``: the printed range bounds (Kr); ``pairs``: per pair the
        nominal stability verdict (with the unstable poles if any) and the
        table rows (computed results; SPEC prints no metric values for them).

    Examples
    --------
    >>> res = reproduce_chapter5(points=2)  # doctest: +SKIP
    >>> res.pairs["solution II"].nominal_stable  # doctest: +SKIP
    False
    """
    if isinstance(points, bool) or not isinstance(points, int) or points < 2:
        raise InputError("points", f"must be an integer >= 2, got {points!r}")
    params = load_parameter_set("comau_axis1")
    rows51 = table51_rows(params, Kt)
    corner_boxes = []
    for kt_rel in (0.05, 0.30):
        spec = {
            "Kt": {"rel": kt_rel},
            "Kr": {"rel": 0.10},
            "fm": {"rel": 0.10},
            "f": {"low": 0.05, "high": 0.1},
        }
        box = UncertainBox.from_spec(params, Kt, spec)
        corner_boxes.append(
            (f"5.8–5.11 corners (Kt ± {100 * kt_rel:g} %, Kr ± 10 %)", box, ("Kt", "Kr"))
        )
        corner_boxes.append(
            (
                f"5.12–5.13 corners (Kt ± {100 * kt_rel:g} %, Kr ± 10 %, fm ± 10 %, "
                "0.05 <= f <= 0.1)",
                box,
                ("Kt", "Kr", "fm", "f"),
            )
        )
    pairs = {}
    for name, (ev, ep) in PAIRS.items():
        Kv, Kp = printed_tf(ev), printed_tf(ep)
        stable, note = _stability_note(params, Kt, Kv, Kp)
        _, pnote = _stability_note(params.replace(fm=FM_PRINTED), Kt, Kv, Kp)
        rows = []
        for label, box in rows51:
            rows.append(_row(grid(box, box.names[0], points), f"Table 5.1: {label}", Kv, Kp))
        for label, box, names in corner_boxes:
            rows.append(_row(corners(box, names), label, Kv, Kp))
        pairs[name] = PairReport(
            name=name,
            eqs=(ev, ep),
            nominal_stable=stable,
            nominal_note=note,
            printed_plant_note=f"with fm = {FM_PRINTED} (SPEC §12, print-consistent): {pnote}",
            rows=rows,
        )
    note = (
        f"Kt = {Kt} (implied by (4.15); never printed). Plants from the physics parameters "
        "(comau_axis1). Metric ranges are computed results: SPEC prints no chapter-5 metric "
        "values, so they carry no thesis comparison."
    )
    return Chapter5Result(claims=_claims(params, Kt), pairs=pairs, Kt=Kt, note=note)
