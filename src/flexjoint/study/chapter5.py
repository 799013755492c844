"""Reproduction of chapter 5: robustness of the chapter-4 pair and two robust pairs.

Claims:

* from :func:`flexjoint.study.ch5_tables.reproduce_chapter5`: the printed
  ``Kr`` bounds of Table 5.1, the nominal stability of every pair (physics and
  printed plant; an unstable loop is ``differs`` with its closed-loop poles)
  and "solution I robust in overshoot" / "solution II robust in rise time"
  as measurable criteria over every Table 5.1 row and corner (5.8–5.13);
* the weights: (5.4) ``W1`` from the specs with ``ω1 = 5e-5`` (the design
  choice its pole shows), the gain ``1/Tp0`` of (5.4) ``W2``, and ``ω2`` of
  (5.5) from ``ω1 = 2e-5`` by (1.15);
* the structure the weights imply for the printed controllers: the velocity
  controllers (5.2), (5.6) need one integrator (ramp spec, type 1, velocity
  plant without a pole at 0), carry the W1mod pole ``−λ = −0.1 ωc`` (1.27) and
  cancel the velocity plant's poles and zeros; the position controllers
  (5.3), (5.7) cancel the poles and the zero of *their own* velocity loop
  ``T_v`` and carry ``−λ``. A structure claim compares the printed root
  (thesis) with the root the weights / loop imply (computed) at
  :data:`~flexjoint.study.reproduce.STRUCTURE_RTOL`;
* the solution-I velocity synthesis re-run with the weights (5.4) and
  post-processed as in docs/method.md#post-processing against (5.2), and the ``Kc`` = 1.2 that (5.2)
  implies for that controller (:func:`resynthesis_claims`);
* (5.6) as (4.13) with its fast pole moved from 800 to 900 at equal
  high-frequency gain (the same ``Kc``), :func:`derivation_claims`.

The report section gives the three pairs' tables in the study's form
(range -> stability, overshoot, rise and settling ranges) with the stability
verdicts stated plainly, and a Nichols overlay of the open loops over the
Table 5.1 samples against the ``|T| = Tp0`` / ``|S| = Sp0`` loci.

Not checked (stated in the report): ``ω1`` and ``ω3`` of (5.5) themselves and
the gain ``Kc`` = 0.4 of (5.3): the chapter-5 solver outputs are not printed,
so the factor ``Kc`` cannot be separated from the solver gain.

Examples
--------
>>> from flexjoint.study.chapter5 import weight_claims
>>> {c.quantity: c.status for c in weight_claims()}["omega_2"]
'reproduced'
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import control
import numpy as np

from ..analysis.loops import LoopBlocks, nested_loop, velocity_loop
from ..factored import Factored, factored_from_zpk
from ..lti import Zpk, to_zpk
from ..models import load_parameter_set, motorlink_ss
from ..shaping.weights import w1mod, ws_omega2, ws_weight
from .causes import apply_causes
from .ch5_tables import (
    CRITERIA,
    KT_IMPLIED,
    PAIRS,
    Chapter5Result,
    reproduce_chapter5,
    table51_rows,
)
from .chapter2 import suffixed
from .claims import Claim, compare, compare_printed, compare_tf
from .common import (
    STRUCTURE_RTOL,
    ChapterOutput,
    SynthesisRecord,
    explain,
    reduced_factored,
    structure_note,
    study_constraints,
    tf_claims,
    with_note,
)
from .printed import load_chapter, printed_claim, printed_factored, printed_tf

__all__ = [
    "POINTS",
    "chapter5",
    "derivation_claims",
    "nichols_loops",
    "report_section",
    "resynthesis_claims",
    "structure_claims",
    "weight_claims",
]

#: Grid points per Table 5.1 row in the reproduction (ends included).
POINTS = 11
#: ω1 of the (5.4) velocity W1 (design choice, as its pole (s+5e-5) shows; = (4.19)).
OMEGA1_V5 = 5e-5
#: λ of W1mod as a fraction of ωc (1.27), as in chapter 4.
LAMBDA_FACTOR = 0.1
PHYSICS = "physics plant (comau_axis1, 3-state motor-link velocity model)"
PRINTED = "printed plant (4.3)"


def weight_claims() -> list[Claim]:
    """(5.4) W1 and the gain of W2 from the specs; (5.5) ω2 from ω1 by (1.15).

    Returns
    -------
    list of Claim
        The gain and roots of ``W1`` (suffix ``_w1``), the gain of ``W2`` and
        ``ω2``.

    Examples
    --------
    >>> claims = weight_claims()
    >>> sorted({c.eq for c in claims}), {c.status for c in claims}
    (['5.4', '5.5'], {'reproduced'})
    """
    c = study_constraints()
    W1 = ws_weight(c.S0_bound, OMEGA1_V5, c.Sp0)
    out = suffixed(
        tf_claims(
            "5.4",
            printed_factored("5.4", "W1"),
            W1,
            f"W1 = WS (1.12) from the specs with ω1 = {OMEGA1_V5:g} (the design choice the "
            "printed pole shows; the same weight as (4.19))",
        ),
        "_w1",
    )
    pf = printed_factored("5.4", "W2")
    g = compare("5.4", "w2_gain", pf.gain, 1.0 / c.Tp0, "", pf.gain_rtol)
    out.append(
        dataclasses.replace(
            g,
            note=f"{g.note}; W2 = (s+ω3)²/Tp0 in the study's convention (as (4.19)): gain 1/Tp0 "
            "from the overshoot spec; the zeros −ω3 = −15 are the design choice itself",
        )
    )
    pc = printed_claim("5.5", "omega_2")
    w1p = printed_claim("5.5", "omega_1").value  # the printed design choice, an input
    w2 = ws_omega2(c.S0_bound, w1p, c.Sp0)
    cl = compare_printed(pc, w2)
    out.append(
        dataclasses.replace(
            cl,
            note=f"{cl.note}; ω2 = sqrt(ω1 Sp0 / a) (1.15) with the printed ω1 = {w1p:g} (input), "
            f"a = {c.S0_bound:g}, Sp0 = {c.Sp0:.5g}",
        )
    )
    return out


def _nearest(roots: np.ndarray, target: complex) -> complex:
    return complex(min(roots, key=lambda r: abs(r - target) / max(abs(target), 1e-300)))


def _root_claim(
    eq: str, quantity: str, printed_roots: np.ndarray, target: complex, what: str
) -> list[Claim]:
    """Printed root nearest ``target`` (thesis) against ``target`` (computed)."""
    p = _nearest(printed_roots, target)
    if abs(target.imag) > 0:
        out = []
        for q, fn, unit in (
            ("wn", abs, "rad/s"),
            ("zeta", lambda z: -z.real / abs(z), ""),
        ):
            c = compare(eq, f"{quantity}_{q}", fn(p), fn(target), unit, STRUCTURE_RTOL)
            out.append(c)
    else:
        out = [compare(eq, quantity, p.real, target.real, "rad/s", STRUCTURE_RTOL)]
    note = (
        f"structure: {what}; printed root nearest it {p.real:.6g}{p.imag:+.6g}j (thesis), "
        f"implied root {target.real:.6g}{target.imag:+.6g}j (computed); match within "
        f"{STRUCTURE_RTOL:g} (STRUCTURE_RTOL)"
    )
    return [dataclasses.replace(c, note=f"{c.note}; {note}") for c in out]


def _upper(roots: np.ndarray) -> list[complex]:
    """Real roots and the upper root of each complex pair."""
    return [complex(r) for r in roots if r.imag >= -1e-12 * max(abs(r), 1.0)]


def _velocity_structure(eq: str, K: Factored, Gp: control.LTI, suffix: str, label: str):
    c = study_constraints()
    out: list[Claim] = []
    n0 = int(np.sum(np.abs(K.zpk.poles) <= 1e-9))
    Gpz = to_zpk(Gp)
    zeros, poles = Gpz.zeros, Gpz.poles
    plant_int = int(np.sum(np.abs(poles) <= 1e-9))
    if not suffix:
        cl = compare(eq, "n_integrators", float(n0), float(c.system_type - plant_int), "", 0.0)
        out.append(
            dataclasses.replace(
                cl,
                note=f"{cl.note}; structure: thesis = poles at 0 of the printed controller, "
                f"computed = type ν+p = {c.system_type} required by the ramp spec "
                f"(docs/method.md#specs) minus {plant_int} plant pole(s) at 0 (velocity plant)",
            )
        )
        lam = LAMBDA_FACTOR * c.omega_c
        out += _root_claim(
            eq, "w1mod_pole", K.zpk.poles, complex(-lam), "W1mod pole −λ = −0.1 ωc (1.27)"
        )
    kz, kp = K.zpk.zeros, K.zpk.poles
    for i, r in enumerate(_upper(poles), 1):
        kind = "pair" if abs(r.imag) > 0 else "real"
        out += suffixed(
            _root_claim(
                eq,
                f"zero_cancels_plant_pole_{kind}_{i}",
                kz,
                r,
                f"controller zero cancelling the pole of the {label}",
            ),
            suffix,
        )
    for i, r in enumerate(_upper(zeros), 1):
        kind = "pair" if abs(r.imag) > 0 else "real"
        out += suffixed(
            _root_claim(
                eq,
                f"pole_cancels_plant_zero_{kind}_{i}",
                kp,
                r,
                f"controller pole cancelling the zero of the {label}",
            ),
            suffix,
        )
    return out


def _position_structure(eq: str, eq_v: str, K: Factored) -> list[Claim]:
    """(5.3)/(5.7) against their own velocity loop T_v (printed plant, printed Gc_v)."""
    c = study_constraints()
    v = velocity_loop(printed_tf("4.3"), printed_tf(eq_v), LoopBlocks(Kt=KT_IMPLIED))
    Tv = reduced_factored(v.T)  # near pole-zero pairs cancelled (CANCEL_RTOL)
    tz, tp = Tv.zpk.zeros, Tv.zpk.poles
    label = f"T_v of ({eq_v}) on the {PRINTED}, Kt = {KT_IMPLIED}"
    out: list[Claim] = []
    for i, r in enumerate(sorted(_upper(tp), key=lambda x: -abs(x)), 1):
        out += _root_claim(
            eq,
            f"zero_cancels_tv_pole_{i}",
            K.zpk.zeros,
            r,
            f"controller zero cancelling a pole of {label}",
        )
    for i, r in enumerate(_upper(tz), 1):
        out += _root_claim(
            eq,
            f"pole_cancels_tv_zero_{i}",
            K.zpk.poles,
            r,
            f"controller pole cancelling the zero of {label}",
        )
    lam = LAMBDA_FACTOR * c.omega_c
    out += _root_claim(
        eq, "w1mod_pole", K.zpk.poles, complex(-lam), "W1mod pole −λ = −0.1 ωc (1.27)"
    )
    return out


def _drop_fastest(roots: np.ndarray) -> tuple[float, np.ndarray]:
    i = int(np.argmax(np.abs(roots)))
    return float(abs(roots[i])), np.sort_complex(np.delete(roots, i))


def derivation_claims() -> list[Claim]:
    """(5.6) as (4.13) with its fast pole moved from 800 to 900 at equal high-frequency gain.

    Post-processing step 3 (docs/method.md#post-processing): replacing a fast
    pole ``p`` by ``p'`` at equal high-frequency behaviour scales the gain by
    ``p'/p``. The other roots of (5.6) and (4.13) are compared in the note.

    Examples
    --------
    >>> derivation_claims()[0].status
    'reproduced'
    """
    k4, k5 = printed_factored("4.13"), printed_factored("5.6")
    p4, rest4 = _drop_fastest(k4.zpk.poles)
    p5, rest5 = _drop_fastest(k5.zpk.poles)
    z4, z5 = np.sort_complex(k4.zpk.zeros), np.sort_complex(k5.zpk.zeros)
    same = len(rest4) == len(rest5) and len(z4) == len(z5)
    diff = (
        max(
            float(np.max(np.abs(rest4 - rest5) / np.maximum(np.abs(rest4), 1e-12), initial=0.0)),
            float(np.max(np.abs(z4 - z5) / np.maximum(np.abs(z4), 1e-12), initial=0.0)),
        )
        if same
        else math.inf
    )
    c = compare("5.6", "gain_from_4_13", k5.gain, k4.gain * p5 / p4, "", k5.gain_rtol)
    note = (
        f"{c.note}; computed = gain(4.13) × {p5:g}/{p4:g}: (4.13) with its fast pole "
        f"−{p4:g} replaced by −{p5:g} at equal high-frequency gain "
        f"(docs/method.md#post-processing, step 3), i.e. the same Kc = 1.2; all other poles and "
        f"zeros of (5.6) and (4.13) "
        + (f"agree within {diff:.2g} (relative)" if same else "differ in number")
    )
    return [dataclasses.replace(c, note=note)]


def structure_claims() -> list[Claim]:
    """Do the printed controllers have the structure the weights and loops imply?

    Examples
    --------
    >>> cl = {(c.eq, c.quantity): c for c in structure_claims()}
    >>> cl[("5.2", "n_integrators")].status
    'reproduced'
    """
    p = load_parameter_set("comau_axis1")
    plants = {"": (printed_tf("4.3"), PRINTED), "_physics_plant": (motorlink_ss(p), PHYSICS)}
    out: list[Claim] = []
    for name in ("solution I", "solution II"):
        ev, ep = PAIRS[name]
        K = printed_factored(ev)
        for suffix, (G, label) in plants.items():
            cl = _velocity_structure(ev, K, G, suffix, label)
            if suffix:
                cl = explain(
                    cl,
                    "4.3-real-pole",
                    "the controller cancels the printed plant's real pole, not the physical one",
                    only=lambda x: "real" in x.quantity,
                )
                cl = explain(
                    cl,
                    "4.3-quadratic",
                    "the physics s-coefficient 112.37 vs the printed 112.6/112.7",
                    only=lambda x: "pair" in x.quantity,
                )
            out += cl
        out += _position_structure(ep, ev, printed_factored(ep))
    # diagnosis of (5.7): its denominator is that of (5.3), designed around T_v of (5.2)
    d3, d7 = printed_factored("5.3").zpk.poles, printed_factored("5.7").zpk.poles
    if len(d3) == len(d7) and np.allclose(np.sort_complex(d3), np.sort_complex(d7), rtol=1e-9):
        z52 = ", ".join(f"{z.real:.4g}" for z in printed_factored("5.2").zpk.zeros if z.imag == 0)
        diag = (
            "the printed (5.7) has exactly the denominator of (5.3) (solution I's position "
            f"controller, designed around T_v of (5.2), whose real zeros are {z52}): its poles fit "
            "solution I's velocity loop, not the loop of (5.6) it is printed with"
        )
        out = [
            dataclasses.replace(c, note=f"{c.note}; {diag}")
            if c.eq == "5.7" and c.status == "differs"
            else c
            for c in out
        ]
    return out


#: Fast pole of (5.2) after post-processing (step 3), read from the print.
FAST_POLE_52 = 500.0


def resynthesis_claims() -> tuple[list[Claim], SynthesisRecord]:
    """Re-run the solution-I velocity synthesis with the weights (5.4) and post-process it.

    Plant (4.3) × Kt·Gs·Gf, ``W1mod = W1(5.4)·s/(s+λ)``, ``W2mod = 1/Tp0``
    (as (4.9)); LMI γ with the central controller (the LMI controller
    reconstruction is not used: H∞ controllers are not unique and the study's
    solver output of chapter 5 is not printed). Post-processing as in
    docs/method.md#post-processing: the lowest pole moved to the origin, the fastest
    pole replaced by ``−500`` (the print's) at equal high-frequency gain, then ``Kc`` = 1.2
    (printed). Claims: every root and the gain against (5.2) (suffix
    ``_resynthesis``), and the ``Kc`` the print implies for this controller.

    Returns
    -------
    tuple of (list of Claim, SynthesisRecord)
        The claims (the last one is ``kc``) and the record of the re-run.

    Examples
    --------
    >>> claims, rec = resynthesis_claims()
    >>> rec.ok, claims[-1].quantity
    (True, 'kc')
    """
    from ..errors import SynthesisError, VerificationError
    from ..synthesis import mixsyn

    c = study_constraints()
    kt = LoopBlocks(Kt=KT_IMPLIED).loop_gain
    Gf = reduced_factored(
        control.series(control.ss(printed_tf("4.3")), control.ss([], [], [], [[kt]]))
    )
    G = Gf.zpk.to_ss()
    W1m = w1mod(ws_weight(c.S0_bound, OMEGA1_V5, c.Sp0), 1, LAMBDA_FACTOR * c.omega_c)
    label = f"{PRINTED} × Kt·Gs·Gf = {kt:.5g}; W1mod = W1(5.4)·s/(s+λ), W2mod = 1/Tp0"
    try:
        res = mixsyn(G, W1m, None, 1.0 / c.Tp0, solver="central")
    except (SynthesisError, VerificationError) as exc:
        rec = SynthesisRecord("5.2", label, "1/Tp0", "central", False, attempts=(str(exc),))
        pc = printed_claim("5.4", "kc")
        cl = compare_printed(pc, math.nan)
        return [dataclasses.replace(cl, note=f"{cl.note}; re-synthesis FAILED: {exc}")], rec
    K = reduced_factored(res.controller)
    poles = K.zpk.poles
    i_slow, i_fast = int(np.argmin(np.abs(poles))), int(np.argmax(np.abs(poles)))
    p_slow, p_fast = poles[i_slow], abs(poles[i_fast])
    poles = poles.copy()
    poles[i_slow], poles[i_fast] = 0.0, -FAST_POLE_52
    k_post = K.gain * FAST_POLE_52 / p_fast
    kc = load_chapter(5).kc["5.2"]
    printed = printed_factored("5.2")
    post = factored_from_zpk(Zpk(kc * k_post, K.zpk.zeros, poles))
    how = (
        f"re-synthesis on the {label}: central controller, γ_opt = {res.gamma_opt:.6g}; "
        f"post-processed (docs/method.md#post-processing): pole {p_slow.real:.3g} -> 0, "
        f"fast pole −{p_fast:.6g} -> −{FAST_POLE_52:g} at equal high-frequency gain, "
        f"× Kc = {kc:g} (printed); H∞ "
        "controllers are not unique (the study's LMI solver returns another sub-optimal one), "
        "so a difference in the free zero or the gain stays 'differs'"
    )
    imposed = [
        x
        for x in compare_tf("5.2", printed, post)
        if not (x.quantity.startswith("pole_origin") or x.thesis == -FAST_POLE_52)
    ]  # the integrator and the −500 are set by the post-processing: not claims
    imposed = explain(
        imposed,
        "4.10-quadratic-112.6",
        "the controller cancels the printed plant's (s²+112.7s+2.808e4), (5.2) prints 112.6",
        only=lambda x: x.quantity == "zero_pair_1_zeta",
    )
    cl = suffixed(with_note(imposed, how), "_resynthesis")
    pc = printed_claim("5.4", "kc")
    kc_c = compare_printed(pc, printed.gain / k_post)
    cl.append(
        dataclasses.replace(
            kc_c,
            note=f"{kc_c.note}; computed Kc = gain(5.2) / gain of the post-processed "
            f"re-synthesised controller ({k_post:.5g}); {how}",
        )
    )
    rec = SynthesisRecord(
        eq="5.2",
        plant=label,
        weights="1/Tp0 (W2mod of (4.9))",
        solver="central",
        ok=True,
        gamma_opt=float(res.gamma_opt),
        gamma=float(res.gamma),
        order=int(res.controller.nstates),
        solve_time=float(res.solve_time),
        attempts=(f"CENTRAL with W2 = 1/Tp0: γ_opt = {res.gamma_opt:.6g}",),
        structure=structure_note(K, printed, Gf),
        controller=res.controller,
    )
    return cl, rec


def _loop_of(params: Any, Kt: float, ev: str, ep: str) -> control.StateSpace:
    nl = nested_loop(motorlink_ss(params), printed_tf(ev), printed_tf(ep), LoopBlocks(Kt=Kt))
    return nl.position.L


def nichols_loops(Kt: float = KT_IMPLIED) -> dict[str, Any]:
    """Position open loops ``L_p`` at the ends of every Table 5.1 row (physics plant).

    Chapter-4 pair and solution I as sample sets; solution II at the nominal
    plant only (its closed loop is unstable there).

    Parameters
    ----------
    Kt : float, default :data:`KT_IMPLIED`
        Motor torque constant (N m per unit command) of the nominal loop; the
        ``Kt`` row of Table 5.1 varies it.

    Returns
    -------
    dict of str to control.StateSpace or list of control.StateSpace
        By label: the chapter-4 pair and solution I, a list of loops (both ends
        of each Table 5.1 row), and solution II, one nominal loop.

    Examples
    --------
    >>> loops = nichols_loops()
    >>> [len(v) if isinstance(v, list) else 1 for v in loops.values()]
    [16, 16, 1]
    """
    p = load_parameter_set("comau_axis1")
    rows = table51_rows(p, Kt)
    out: dict[str, Any] = {}
    for name in ("chapter 4", "solution I"):
        ev, ep = PAIRS[name]
        Ls = []
        for _, box in rows:
            par = box.parameters[0]
            for val in (par.low, par.high):
                kt = val if par.name == "Kt" else Kt
                q = p if par.name == "Kt" else p.replace(**{par.name: val})
                Ls.append(_loop_of(q, kt, ev, ep))
        out[f"{name} ({ev})/({ep}), Table 5.1 row ends"] = Ls
    ev, ep = PAIRS["solution II"]
    out[f"solution II ({ev})/({ep}), nominal (closed loop unstable)"] = _loop_of(p, Kt, ev, ep)
    return out


def _fmt(r: list[float], pct: bool = False) -> str:
    if any(not math.isfinite(x) for x in r):
        return "—"
    return f"{100 * r[0]:.3g} .. {100 * r[1]:.3g}" if pct else f"{r[0]:.4g} .. {r[1]:.4g}"


def report_section(res: Chapter5Result) -> list[tuple[str, Any]]:
    """Blocks of the chapter-5 report section: ``("heading"|"paragraph"|"table", content)``.

    A table's content is ``(rows, caption)``.

    Parameters
    ----------
    res : Chapter5Result
        The chapter-5 robustness tables
        (:func:`flexjoint.study.ch5_tables.reproduce_chapter5`).

    Returns
    -------
    list of (str, object)
        A heading, an introduction, per controller pair a verdict paragraph and
        its table, the criteria table and a closing paragraph on what is not
        checked.

    Examples
    --------
    Even with two points per row the robustness tables take about a second
    (too slow for a doctest):

    >>> from flexjoint.study.ch5_tables import reproduce_chapter5
    >>> blocks = report_section(reproduce_chapter5(points=2))  # doctest: +SKIP
    >>> blocks[0]  # doctest: +SKIP
    ('heading', 'Chapter 5: robustness of the printed controller pairs')
    """
    blocks: list[tuple[str, Any]] = [
        ("heading", "Chapter 5: robustness of the printed controller pairs"),
        (
            "paragraph",
            f"{res.note} Each pair is checked on the nominal physics plant, on the physics "
            "plant with the print-consistent motor friction and on the printed plant (4.3); "
            "then every Table 5.1 row (one parameter over its range, "
            f"{POINTS} points, ends included) and every corner of (Kt, Kr) (5.8–5.11) and of "
            "(Kt, Kr, fm, f) (5.12–5.13), with Kt ± 5 % and, separately, ± 30 %, with the "
            "batch engine (physics plant).",
        ),
    ]
    for rep in res.pairs.values():
        verdict = "STABLE" if rep.nominal_stable else "NOT STABLE"
        text = (
            f"{rep.name} ({rep.eqs[0]})/({rep.eqs[1]}): nominal nested loop {verdict}. "
            + " ".join(f"On the {v.plant}: {v.note}." for v in rep.verdicts.values())
        )
        if not rep.nominal_stable:
            text += (
                " The printed controller pair does not stabilise the loop it is meant for; "
                "every table row below is therefore unstable (0/n)."
            )
        blocks.append(("paragraph", text))
        rows = [
            {
                "case": r["label"],
                "parameters": r["parameters"],
                "stable": f"{r['stable']}/{r['n']}",
                "overshoot (%)": _fmt(r["overshoot"], pct=True),
                "rise time 10–90 % (s)": _fmt(r["rise_time"]),
                "settling 5 % (s)": _fmt(r["settling_time"]),
                "phase margin (deg)": _fmt(r.get("phase_margin", [math.nan, math.nan])),
            }
            for r in rep.rows
        ]
        blocks.append(
            (
                "table",
                (rows, f"{rep.name} ({rep.eqs[0]})/({rep.eqs[1]}): Table 5.1 rows and corners"),
            )
        )
    blocks.append(
        (
            "table",
            (
                [{"criterion": k, "definition": v} for k, v in CRITERIA.items()],
                "Measurable criteria of the qualitative chapter-5 claims",
            ),
        )
    )
    blocks.append(
        (
            "paragraph",
            "Not checked: ω1 = 2e-5 and ω3 = 15 of (5.5) themselves (ω1 enters the printed "
            "controller only through ω2, which is checked, and a low-frequency pole–zero pair "
            "that the post-processing removes; ω3 only through weight factors not visible in "
            "(5.3)), and Kc = 0.4 of (5.3) (the chapter-5 position solver output is not "
            "printed, so Kc cannot be separated from the solver gain). Kc = 1.2 of (5.2) is "
            "compared through a re-synthesis with the weights (5.4) (claim (5.4) kc); that "
            "comparison is only indicative, since H∞ controllers are not unique.",
        )
    )
    return blocks


def chapter5() -> ChapterOutput:
    """All chapter-5 claims, the report section and the Nichols figure's systems.

    Returns
    -------
    ChapterOutput
        Its ``systems`` hold ``"chapter5"`` (the :class:`Chapter5Result`),
        ``"chapter5_section"`` (:func:`report_section`) and
        ``"chapter5_nichols"`` (:func:`nichols_loops`).

    Examples
    --------
    The robustness tables and the re-synthesis take seconds (too slow for a
    doctest):

    >>> out = chapter5()  # doctest: +SKIP
    >>> sorted(k for k in out.systems if k.startswith("chapter5"))  # doctest: +SKIP
    ['chapter5', 'chapter5_nichols', 'chapter5_section']
    """
    res = reproduce_chapter5(points=POINTS)
    out = ChapterOutput()
    out.claims += res.claims
    out.claims += weight_claims()
    out.claims += structure_claims()
    out.claims += derivation_claims()
    cl, rec = resynthesis_claims()
    out.claims += cl
    out.syntheses.append(rec)
    out.systems["chapter5"] = res
    out.systems["chapter5_section"] = report_section(res)
    out.systems["chapter5_nichols"] = nichols_loops(res.Kt)
    out.claims = apply_causes(out.claims)
    return out
