"""The study's chapter 5, recomputed: robustness of three printed controller pairs.

Pairs (printed controllers of chapters 4 and 5):

* ``"chapter 4"`` — (4.13) / (4.23);
* ``"solution I"`` — (5.2) / (5.3), robust in overshoot;
* ``"solution II"`` — (5.6) / (5.7), robust in rise time.

Each pair is first checked on the nominal COMAU plant (physics parameters,
``Kt = 1.0536`` implied by (4.15)): if the nested loop (or the velocity loop
alone) is not internally stable, the report says so plainly and lists the
unstable closed-loop poles. The same check is repeated with the motor
friction ``fm = 0.00996`` that is consistent with the printed
plant (4.3) (docs/inconsistencies.md#4.3-real-pole), because the printed controllers were
designed on the printed plant.

Then, for every Table 5.1 row (one parameter over its range, the others
nominal; ``points`` grid points, ends included) and for every corner of
``(Kt, Kr)`` and ``(Kt, Kr, fm, f)`` (5.8–5.13; with Kt ± 5 % and, separately,
Kt ± 30 %, the two Kt rows of Table 5.1), the batch engine gives stability,
overshoot, rise-time and settling-time ranges.

The transcribed data hold only the *ranges* of chapter 5, not Table 5.1's metric values,
so the metric tables are computed results. The
:class:`~flexjoint.study.claims.Claim` objects are (:func:`chapter5_claims`):

* the range bounds printed as numbers (``Kr`` from ± 10 %: 172.215 … 210.485);
* per pair, the nominal internal stability of the velocity loop and of the
  nested loop, on the physics plant and on the printed plant (4.3) (the study
  presents every pair as a working design: thesis 1 = stable, computed 1/0;
  an unstable loop is ``differs`` with its closed-loop poles in the note);
* the qualitative claims "solution I robust in overshoot" and "solution II
  robust in rise time", each turned into measurable criteria over every
  Table 5.1 row and corner (stated in the notes, see :data:`CRITERIA`).

Examples
--------
>>> res = reproduce_chapter5(points=3)  # doctest: +SKIP
>>> {c.quantity: c.status for c in res.claims}["nested_loop_stable"]  # doctest: +SKIP
'differs'
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import control
import numpy as np

from ..analysis.loops import LoopBlocks, nested_loop
from ..errors import InputError
from ..models import MotorLinkParams, load_parameter_set, motorlink_ss
from ..robustness.batch import evaluate
from ..robustness.margins import batch_loop_margins
from ..robustness.sweep import Samples, corners, grid
from ..robustness.tables import format_table, summary_row
from ..robustness.uncertain import UncertainBox
from .claims import Claim, compare, printed_rtol
from .printed import load_chapter, printed_tf

__all__ = [
    "CRITERIA",
    "PAIRS",
    "Chapter5Result",
    "PairReport",
    "Verdict",
    "reproduce_chapter5",
    "table51_rows",
]

#: The printed controller pairs of chapters 4 and 5: name -> (Gc_v eq, Gc_p eq).
PAIRS = {
    "chapter 4": ("4.13", "4.23"),
    "solution I": ("5.2", "5.3"),
    "solution II": ("5.6", "5.7"),
}
#: Kt implied by the printed loop (4.15) (the study never prints Kt).
KT_IMPLIED = 1.0536
#: Motor friction consistent with the printed plant (4.3) (docs/inconsistencies.md#4.3-real-pole).
FM_PRINTED = 0.00996
#: Spec overshoot bound ŝ ≤ 0.1 and the position-loop rise-time aim tr ≤ 0.2 s of
#: chapters 4–6 (docs/method.md#specs): the thresholds of the robustness criteria.
OVERSHOOT_SPEC = 0.1
RISE_TIME_AIM = 0.2
#: The study's qualitative claims and the measurable criteria they are checked by.
CRITERIA = {
    "robust_stability": "every Table 5.1 row and corner (physics plant) gives an internally "
    "stable velocity loop and nested loop",
    "robust_in_overshoot": f"every row and corner stable and the worst-case overshoot <= "
    f"{100 * OVERSHOOT_SPEC:g} % (the spec ŝ <= {OVERSHOOT_SPEC:g} of docs/method.md#specs, "
    "i.e. the requirement holds over the whole box, as a robust design must; the "
    "chapter-4 aim ŝ ≈ 0 is a nominal aim and no pair meets it over the box, so the "
    "worst case is reported for it)",
    "overshoot_range_below_chapter4": "worst-case overshoot over every row and corner below "
    "that of the chapter-4 pair (4.13)/(4.23) on the same cases (what the new pair improves)",
    "robust_in_rise_time": f"every row and corner stable and the worst-case rise time <= "
    f"{RISE_TIME_AIM:g} s (the position-loop aim tr <= {RISE_TIME_AIM:g} s of chapters 4–6, "
    "docs/method.md#specs)",
    "rise_time_spread_below_chapter4": "spread (max - min) of the rise time over every row and "
    "corner below that of the chapter-4 pair (4.13)/(4.23) on the same cases",
}
#: Which pair makes which qualitative claim: pair -> (claim eq, criteria).
QUALITATIVE = {
    "solution I": (
        "5.2–5.3",
        ("robust_stability", "robust_in_overshoot", "overshoot_range_below_chapter4"),
    ),
    "solution II": (
        "5.6–5.7",
        ("robust_stability", "robust_in_rise_time", "rise_time_spread_below_chapter4"),
    ),
}


@dataclass(frozen=True)
class Verdict:
    """Nominal internal stability of one pair on one plant."""

    plant: str
    velocity_stable: bool
    position_stable: bool
    velocity_poles: tuple[complex, ...] = field(repr=False)
    position_poles: tuple[complex, ...] = field(repr=False)
    note: str = ""

    @property
    def stable(self) -> bool:
        """Both loops internally stable."""
        return self.velocity_stable and self.position_stable

    @property
    def unstable_poles(self) -> tuple[complex, ...]:
        """Closed-loop poles with ``Re >= 0`` of either loop."""
        return tuple(z for z in self.velocity_poles + self.position_poles if z.real >= 0)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (poles as ``[re, im]``)."""
        return {
            "plant": self.plant,
            "velocity_stable": self.velocity_stable,
            "position_stable": self.position_stable,
            "unstable_poles": [[z.real, z.imag] for z in self.unstable_poles],
            "note": self.note,
        }


@dataclass(frozen=True)
class PairReport:
    """Chapter-5 results of one controller pair."""

    name: str
    eqs: tuple[str, str]
    nominal_stable: bool
    nominal_note: str
    printed_plant_note: str
    rows: list[dict[str, Any]] = field(repr=False)
    verdicts: dict[str, Verdict] = field(default_factory=dict, repr=False)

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
            "verdicts": {k: v.to_dict() for k, v in self.verdicts.items()},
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

    Parameters
    ----------
    params : MotorLinkParams
        Nominal motor-link parameters (the ``comau_axis1`` set in the study).
    Kt : float
        Nominal motor torque constant (N m per unit command).

    Returns
    -------
    list of (str, UncertainBox)
        A label such as ``"Jm ± 5 %"`` and a box varying that one parameter,
        in table order.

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


def _range_claims(params: MotorLinkParams, Kt: float) -> list[Claim]:
    """Range bounds printed as numbers (a relative range with absolute bounds)."""
    claims = []
    for r in _ranges():
        if not ("rel" in r and "low" in r and "high" in r):
            continue
        name = r["parameter"]
        box = UncertainBox.from_spec(params, Kt, {name: {"rel": float(r["rel"])}})
        p = box.parameters[0]
        for end, computed in (("low", p.low), ("high", p.high)):
            c = compare(
                "Table 5.1",
                f"{name.lower()}_{end}",
                float(r[end]),
                computed,
                "",
                printed_rtol(r[end]),
            )
            claims.append(
                replace(
                    c,
                    note=f"{c.note}; {name} ± {100 * float(r['rel']):g} % of the nominal "
                    f"{getattr(params, name)}",
                )
            )
    return claims


def _fmt_poles(poles: Any) -> str:
    return ", ".join(f"{z.real:.6g}{z.imag:+.6g}j" for z in poles)


def _verdict(plant: str, G: Any, Kt: float, Kv: Any, Kp: Any) -> Verdict:
    nl = nested_loop(G, Kv, Kp, LoopBlocks(Kt=Kt))
    parts = []
    for what, loop in (("velocity loop", nl.velocity), ("nested position loop", nl.position)):
        if loop.stable:
            parts.append(f"{what} stable (slowest pole {np.max(loop.poles.real):.4g})")
        else:
            bad = loop.poles[loop.poles.real >= 0]
            parts.append(
                f"{what} NOT internally stable; unstable closed-loop poles: " + _fmt_poles(bad)
            )
            gm, pm, _, wg, wp, _ = control.stability_margins(loop.L)
            parts.append(
                f"its open loop has phase margin {pm:.4g} deg at {wp:.4g} rad/s and gain margin "
                f"{gm:.4g} at {wg:.4g} rad/s (python-control stability_margins)"
            )
    return Verdict(
        plant=plant,
        velocity_stable=bool(nl.velocity.stable),
        position_stable=bool(nl.position.stable),
        velocity_poles=tuple(complex(z) for z in nl.velocity.poles),
        position_poles=tuple(complex(z) for z in nl.position.poles),
        note="; ".join(parts),
    )


def _stability_claims(rep: PairReport) -> list[Claim]:
    """Nominal stability of the velocity and nested loop of one pair, per plant."""
    out = []
    for key, suffix in (("physics", ""), ("printed_plant", "_on_printed_plant")):
        v = rep.verdicts[key]
        for eq, q, ok in (
            (rep.eqs[0], "velocity_loop_stable", v.velocity_stable),
            (rep.eqs[1], "nested_loop_stable", v.position_stable and v.velocity_stable),
        ):
            c = compare(eq, f"{q}{suffix}", 1.0, float(ok), "", 0.0)
            note = (
                f"{c.note}; {rep.name} ({rep.eqs[0]})/({rep.eqs[1]}) on the {v.plant}: "
                f"thesis 1 = the study presents the pair as a working (stable) design, "
                f"computed 1 if internally stable else 0; {v.note}"
            )
            if key == "physics" and not ok and "fm_printed" in rep.verdicts:
                fmv = rep.verdicts["fm_printed"]
                note += f"; also with the {fmv.plant}: {fmv.note}"
            out.append(replace(c, note=note))
    return out


def _overall(rows: list[dict[str, Any]], key: str) -> tuple[float, float]:
    lo = [r[key][0] for r in rows if r["stable"] > 0 and math.isfinite(r[key][0])]
    hi = [r[key][1] for r in rows if r["stable"] > 0 and math.isfinite(r[key][1])]
    return (min(lo), max(hi)) if lo else (math.nan, math.nan)


def _qualitative_claims(pairs: dict[str, PairReport]) -> list[Claim]:
    """The study's "robust in overshoot / rise time" claims as measurable criteria."""
    ref = pairs["chapter 4"]
    ref_ov, ref_tr = _overall(ref.rows, "overshoot"), _overall(ref.rows, "rise_time")
    ref_all = all(r["stable"] == r["n"] for r in ref.rows)
    ref_txt = (
        f"chapter-4 pair (4.13)/(4.23) on the same cases: all stable {ref_all}, overshoot "
        f"{100 * ref_ov[0]:.4g} .. {100 * ref_ov[1]:.4g} %, rise time {ref_tr[0]:.4g} .. "
        f"{ref_tr[1]:.4g} s"
    )
    out = []
    for name, (eq, criteria) in QUALITATIVE.items():
        rep = pairs[name]
        n = sum(r["n"] for r in rep.rows)
        n_ok = sum(r["stable"] for r in rep.rows)
        all_ok = n_ok == n
        ov, tr = _overall(rep.rows, "overshoot"), _overall(rep.rows, "rise_time")
        measured = (
            f"{name}: {n_ok}/{n} cases stable over {len(rep.rows)} Table 5.1 rows and corner "
            "sets (physics plant)"
        )
        if n_ok:
            measured += (
                f", overshoot {100 * ov[0]:.4g} .. {100 * ov[1]:.4g} %, rise time "
                f"{tr[0]:.4g} .. {tr[1]:.4g} s"
            )
        if not rep.nominal_stable:
            measured += f"; nominal loop: {rep.nominal_note}"
        values = {
            "robust_stability": all_ok,
            "robust_in_overshoot": all_ok and ov[1] <= OVERSHOOT_SPEC,
            "overshoot_range_below_chapter4": all_ok and ov[1] < ref_ov[1],
            "robust_in_rise_time": all_ok and tr[1] <= RISE_TIME_AIM,
            "rise_time_spread_below_chapter4": all_ok and (tr[1] - tr[0]) < (ref_tr[1] - ref_tr[0]),
        }
        for q in criteria:
            c = compare(eq, q, 1.0, float(values[q]), "", 0.0)
            out.append(
                replace(
                    c,
                    note=f"{c.note}; criterion (thesis 1 = the claim holds, computed 1/0): "
                    f"{CRITERIA[q]}; measured: {measured}; {ref_txt}",
                )
            )
    return out


def _row(samples: Samples, label: str, Kv, Kp) -> dict[str, Any]:
    res = evaluate(samples.values, Kv, Kp)
    row = summary_row(samples, res, label, margins=batch_loop_margins(samples.values, Kv, Kp))
    row["kind"] = samples.kind
    return row


def _corner_boxes(params: MotorLinkParams, Kt: float) -> list[tuple[str, UncertainBox, tuple]]:
    out = []
    for kt_rel in (0.05, 0.30):
        spec = {
            "Kt": {"rel": kt_rel},
            "Kr": {"rel": 0.10},
            "fm": {"rel": 0.10},
            "f": {"low": 0.05, "high": 0.1},
        }
        box = UncertainBox.from_spec(params, Kt, spec)
        out.append((f"5.8–5.11 corners (Kt ± {100 * kt_rel:g} %, Kr ± 10 %)", box, ("Kt", "Kr")))
        out.append(
            (
                f"5.12–5.13 corners (Kt ± {100 * kt_rel:g} %, Kr ± 10 %, fm ± 10 %, "
                "0.05 <= f <= 0.1)",
                box,
                ("Kt", "Kr", "fm", "f"),
            )
        )
    return out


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
        ``claims``: the printed range bounds (Kr), the nominal stability of
        every pair (physics and printed plant) and the qualitative robustness
        claims of solutions I and II; ``pairs``: per pair the stability
        verdicts (with the unstable poles if any) and the table rows
        (computed results; no printed metric values are transcribed for them).

    Examples
    --------
    >>> res = reproduce_chapter5(points=2)  # doctest: +SKIP
    >>> res.pairs["solution II"].nominal_stable  # doctest: +SKIP
    False
    """
    if isinstance(points, bool) or not isinstance(points, int) or points < 2:
        raise InputError("points", f"must be an integer >= 2, got {points!r}")
    if isinstance(Kt, bool) or not isinstance(Kt, (int, float)) or not Kt > 0:
        raise InputError("Kt", f"must be a positive number, got {Kt!r}")
    params = load_parameter_set("comau_axis1")
    rows51 = table51_rows(params, Kt)
    corner_boxes = _corner_boxes(params, Kt)
    plants = {
        "physics": ("physics plant (comau_axis1)", motorlink_ss(params)),
        "fm_printed": (
            f"physics plant with fm = {FM_PRINTED} (docs/inconsistencies.md#4.3-real-pole, "
            "print-consistent)",
            motorlink_ss(params.replace(fm=FM_PRINTED)),
        ),
        "printed_plant": ("printed plant (4.3)", printed_tf("4.3")),
    }
    pairs = {}
    for name, (ev, ep) in PAIRS.items():
        Kv, Kp = printed_tf(ev), printed_tf(ep)
        verdicts = {k: _verdict(lab, G, Kt, Kv, Kp) for k, (lab, G) in plants.items()}
        rows = []
        for label, box in rows51:
            rows.append(_row(grid(box, box.names[0], points), f"Table 5.1: {label}", Kv, Kp))
        for label, box, names in corner_boxes:
            rows.append(_row(corners(box, names), label, Kv, Kp))
        pairs[name] = PairReport(
            name=name,
            eqs=(ev, ep),
            nominal_stable=verdicts["physics"].stable,
            nominal_note=verdicts["physics"].note,
            printed_plant_note=f"with fm = {FM_PRINTED} (docs/inconsistencies.md#4.3-real-pole, "
            "print-consistent): " + verdicts["fm_printed"].note,
            rows=rows,
            verdicts=verdicts,
        )
    claims = _range_claims(params, Kt)
    for rep in pairs.values():
        claims += _stability_claims(rep)
    claims += _qualitative_claims(pairs)
    note = (
        f"Kt = {Kt} (implied by (4.15); never printed). Plants from the physics parameters "
        "(comau_axis1). Metric ranges are computed results: no chapter-5 metric values of the "
        "study are transcribed, so they carry no thesis comparison."
    )
    return Chapter5Result(claims=claims, pairs=pairs, Kt=Kt, note=note)
