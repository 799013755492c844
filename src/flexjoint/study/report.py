"""Figures, ``report.html`` and ``claims.json`` of the study reproduction.

Everything (figures included) is built in memory first; then ``claims.json``
and ``report.html`` are written atomically, so a failure midway leaves no
partial output file.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import control
import numpy as np

from ..shaping.weights import ws_weight, wt_weight
from .claims import Claim, claims_summary, unexplained, write_claims_json
from .common import TOLERANCES, ChapterOutput, SynthesisRecord, study_constraints

__all__ = ["HEADLINE", "build_figures", "build_report", "write_outputs"]

#: Horizon (s) of the step-response figures.
STEP_FIGURE_HORIZON = 0.6
#: Frequency grid (rad/s) of the chapter-5 Nichols overlay (33 loops: a fixed
#: grid keeps it cheap; the default grid from all poles/zeros takes ~6 s).
NICHOLS_OMEGA_CH5 = np.logspace(-2.0, 4.0, 400)
#: Claims shown in the headline table of the report, ``(eq, quantity)``.
HEADLINE = (
    ("2.19", "pole_pair_1_wn"),
    ("2.20–2.24", "zeta"),
    ("2.25–2.26", "notch_zeta2"),
    ("§3", "zeta"),
    ("§3", "tp0"),
    ("1.11", "sp0"),
    ("§3", "omega_c1"),
    ("§3", "omega_c2"),
    ("2.29–2.30", "ws_omega_2"),
    ("4.3", "pole_real_1"),
    ("4.5", "pole_real_1"),
    ("4.26", "gain"),
    ("4.15", "kt_gs_gf"),
    ("4.10", "gamma_opt"),
    ("4.10", "gamma_opt_riccati"),
    ("2.38", "rise_time"),
    ("2.38", "overshoot"),
    ("2.32", "overshoot"),
    ("3.10", "rise_time"),
    ("3.17", "rise_time"),
    ("4.16", "overshoot"),
    ("4.16", "rise_time"),
    ("4.22", "rise_time"),
    ("4.22", "rise_time_kt_twice"),
    ("4.25", "rise_time"),
    ("Fig. 4.20", "link_settling_time"),
    ("5.5", "omega_2"),
    ("5.3", "nested_loop_stable"),
    ("5.2–5.3", "robust_in_overshoot"),
    ("5.7", "nested_loop_stable"),
    ("5.6–5.7", "robust_in_rise_time"),
    ("6.8", "pole_real_1"),
    ("6.8", "pole_real_1_fm_fitted"),
    ("6.6", "z_fix_jlmed"),
    ("6.6", "z_fix_flexjoint"),
    ("§6", "gain_gp_app1"),
    ("§6", "rise_time_within_target_jlmin"),
    ("§6", "rise_time_within_target_jlmax"),
)


def _get(outputs: Mapping[int, ChapterOutput], n: int, key: str) -> Any:
    o = outputs.get(n)
    return None if o is None else o.systems.get(key)


def build_figures(outputs: Mapping[int, ChapterOutput]) -> list[tuple[Any, str]]:
    """The report's figures as ``(matplotlib Figure, caption)`` pairs.

    Figures are made only for the systems present: a chapter missing from
    ``outputs`` (or a system missing from its ``systems``) drops the figures
    that need it.

    Parameters
    ----------
    outputs : mapping of int to ChapterOutput
        The chapters' outputs by chapter number (2–5), as returned by
        :func:`~flexjoint.study.chapter2.chapter2` and the others; their
        ``systems`` (e.g. ``"Gp"``, ``"Gp_printed"``) are plotted.

    Returns
    -------
    list of (matplotlib.figure.Figure, str)
        Figures with their captions, in report order.

    Examples
    --------
    >>> from flexjoint.study.common import ChapterOutput
    >>> from flexjoint.study.printed import printed_tf
    >>> figs = build_figures({2: ChapterOutput(systems={"Gp_printed": printed_tf("2.28")})})
    >>> len(figs), figs[0][1].startswith("Bode diagrams of the plants")
    (1, True)
    """
    from ..plots import bode_plot, nichols_plot, step_plot, weights_plot

    c = study_constraints()
    figs: list[tuple[Any, str]] = []
    plants = {
        "(2.19) physics": _get(outputs, 2, "G"),
        "(2.19) printed": _get(outputs, 2, "G_printed"),
        "(2.28) physics": _get(outputs, 2, "Gp"),
        "(2.28) printed": _get(outputs, 2, "Gp_printed"),
        "(4.3) physics": _get(outputs, 4, "Gv"),
        "(4.3) printed": _get(outputs, 4, "Gv_printed"),
        "(4.26) physics": _get(outputs, 4, "Gpl"),
        "(4.26) printed": _get(outputs, 4, "Gpl_printed"),
    }
    plants = {k: v for k, v in plants.items() if v is not None}
    if plants:
        figs.append(
            (
                bode_plot(plants, title="Plants: physics vs printed"),
                "Bode diagrams of the plants computed from the physical parameters and as printed "
                "((2.19), (2.28), (4.3), (4.26)).",
            )
        )
    if _get(outputs, 2, "GN") is not None:
        figs.append(
            (
                bode_plot(
                    {
                        "GN (physics, ζ2 implied by (2.27))": _get(outputs, 2, "GN"),
                        "GN printed (2.27)": _get(outputs, 2, "GN_printed"),
                    },
                    title="Notch filter (2.25)–(2.27)",
                ),
                "Notch filter from the resonant pair of the physics plant vs the printed (2.27).",
            )
        )
    v = _get(outputs, 4, "velocity_loop_printed")
    if v is not None:
        WS = ws_weight(c.S0_bound, 3e-4, c.Sp0)
        WT = wt_weight(15.0, c.Tp0)
        figs.append(
            (
                weights_plot(
                    {"(4.13) on printed plant": v.S},
                    {"(4.13) on printed plant": v.T},
                    1 / WS,
                    control.tf([1.0], WT.num[0][0]),
                    Sp0=c.Sp0,
                    Tp0=c.Tp0,
                    title="Chapter 4 velocity loop against WS⁻¹ (4.6), WT⁻¹ (4.7)",
                ),
                "|S| and |T| of the chapter-4 velocity loop with the printed (4.13) against the "
                "inverse weights computed from the specs.",
            )
        )
    loops = {}
    for n, key, attr, label in (
        (2, "loop_physics", "L", "ch2 (2.36), physics"),
        (3, "velocity_loop_physics", "L", "ch3 velocity (3.7), physics"),
        (4, "velocity_loop_printed", "L", "ch4 velocity (4.13), printed plant"),
        (4, "velocity_loop_physics_plant", "L", "ch4 velocity (4.13), physics"),
    ):
        lp = _get(outputs, n, key)
        if lp is not None:
            loops[label] = getattr(lp, attr)
    for n, key, label in (
        (3, "position_loop_physics", "ch3 position (3.15), physics"),
        (4, "nested_loop_printed", "ch4 position (4.23), printed plant"),
    ):
        lp = _get(outputs, n, key)
        if lp is not None:
            loops[label] = lp.L if hasattr(lp, "L") else lp.position.L
    ch5 = _get(outputs, 5, "chapter5_nichols")
    if ch5:
        figs.append(
            (
                nichols_plot(
                    ch5,
                    Tp0=c.Tp0,
                    Sp0=c.Sp0,
                    omega=NICHOLS_OMEGA_CH5,
                    title="Chapter 5: position open loops over Table 5.1",
                ),
                "Nichols chart of the position open loops L_p of the chapter-4 pair (4.13)/(4.23) "
                "and of solution I (5.2)/(5.3) at both ends of every Table 5.1 row (physics "
                "plant), and of solution II (5.6)/(5.7) at the nominal plant (its closed loop is "
                "unstable), against the constant-|T| = Tp0 and constant-|S| = Sp0 loci.",
            )
        )
    if loops:
        figs.append(
            (
                nichols_plot(loops, Tp0=c.Tp0, Sp0=c.Sp0, title="Open loops with Tp0 and Sp0 loci"),
                "Nichols chart of the reproduced open loops with the constant-|T| = Tp0 and "
                "constant-|S| = Sp0 loci (1.11).",
            )
        )
    vel: dict[str, Any] = {}
    pos: dict[str, Any] = {}
    for n, key, label, group in (
        (2, "loop_physics", "(2.37) ch2 single loop, physics", pos),
        (3, "velocity_loop_physics", "(3.9) ch3 velocity, physics", vel),
        (3, "position_loop_physics", "(3.16) ch3 position, physics", pos),
        (4, "velocity_loop_printed", "(4.14) ch4 velocity, printed plant", vel),
        (4, "velocity_loop_physics_plant", "(4.14) ch4 velocity, physics", vel),
    ):
        lp = _get(outputs, n, key)
        if lp is not None:
            group[label] = lp.T
    for key, label in (
        ("nested_loop_printed", "printed plant"),
        ("nested_loop_physics_plant", "physics"),
    ):
        nl = _get(outputs, 4, key)
        if nl is not None:
            pos[f"(4.24) ch4 position, {label}"] = nl.position.T
            pos[f"Fig. 4.20 link angle·Kr, {label}"] = nl.link
    ch6 = _get(outputs, 6, "chapter6_position_steps")
    if ch6:
        figs.append(
            (
                step_plot(
                    ch6,
                    t_final=STEP_FIGURE_HORIZON,
                    final_value=1.0,
                    title="Chapter 6: position loops at Jl,min, Jl,med, Jl,max",
                ),
                "Unit-step responses of the chapter-6 position loops on the original plants "
                "(6.7)-(6.9): the printed velocity controllers with their complex pairs replaced "
                "by real roots (6.1.1), and the position controllers designed with the weights "
                "(6.10) on the reduced plants Gp,app (dotted: the unit reference).",
            )
        )
    for group, what in ((vel, "velocity loops"), (pos, "position loops and link angle")):
        if group:
            figs.append(
                (
                    step_plot(
                        group,
                        t_final=STEP_FIGURE_HORIZON,
                        final_value=1.0,
                        title=f"Step responses: {what}",
                    ),
                    f"Unit-step responses of the {what}, closed loops rebuilt in state space "
                    "from the printed controllers and the physics / printed plants "
                    "(dotted: the unit reference).",
                )
            )
    return figs


def _fmt(x: float) -> str:
    return "—" if not math.isfinite(x) else f"{x:.6g}"


def _add_section(rep: Any, blocks: Sequence[tuple[str, Any]]) -> None:
    """Render a chapter's report blocks (``heading`` / ``paragraph`` / ``table``)."""
    for kind, content in blocks:
        if kind == "heading":
            rep.add_heading(content)
        elif kind == "paragraph":
            rep.add_paragraph(content)
        elif kind == "table":
            rows, caption = content
            rep.add_table(rows, caption=caption)
        else:
            raise ValueError(f"unknown report block kind {kind!r}")


def _with_cause(c: Claim) -> Claim:
    """The claim with its cause at the end of the note (once), for the claims table."""
    if not c.cause or c.cause in c.note:
        return c
    return dataclasses.replace(c, note=f"{c.note}; cause: {c.cause}")


def build_report(
    claims: Sequence[Claim],
    syntheses: Sequence[SynthesisRecord],
    figures: Sequence[tuple[Any, str]],
    timings: Mapping[str, float],
    sections: Sequence[Sequence[tuple[str, Any]]] = (),
):
    """The :class:`~flexjoint.report.Report` of the reproduction.

    ``sections``: extra chapter sections (lists of ``(kind, content)`` blocks,
    e.g. the chapter-5 tables of :func:`flexjoint.study.chapter5.report_section` and the
    chapter-6 section of :func:`flexjoint.study.chapter6.report_section`),
    placed before the claims table.

    Parameters
    ----------
    claims : sequence of Claim
        All claims, in report order.
    syntheses : sequence of SynthesisRecord
        The synthesis re-runs (one table row each).
    figures : sequence of (matplotlib.figure.Figure, str)
        Figures and captions (:func:`build_figures`).
    timings : mapping of str to float
        Run time (s) per stage, for the closing table.
    sections : sequence of sequence of (str, object), optional
        Extra sections, each a list of ``("heading"|"paragraph"|"table",
        content)`` blocks, a table's content being ``(rows, caption)``.

    Returns
    -------
    flexjoint.report.Report
        The report, not yet rendered or written.

    Examples
    --------
    >>> from flexjoint.study.claims import compare
    >>> c = compare("2.38", "rise_time", 0.132, 0.1318, "s", 0.004)
    >>> rep = build_report([c], [], [], {"chapter 2": 0.5})
    >>> html = rep.to_html()
    >>> "Claims per status" in html, "Claim-by-claim reproduction" in html
    (True, True)
    """
    from ..report import Report

    rep = Report("flexjoint — reproduction of the source study, chapters 2–6")
    s = claims_summary(claims)
    rep.add_paragraph(
        "Every number below is recomputed from the physical parameters and the study's method "
        "and compared with the printed value. Status: reproduced (within the stated tolerance), "
        "explained (a known inconsistency of the study, cited by its id in "
        "docs/inconsistencies.md, accounts for the printed number), differs (nothing reproduces "
        "the printed number; the cause says why when it is known), info (a comparison kept for "
        "information, e.g. the roots of a printed H∞ solver output, which is not unique: its "
        "invariants are the claims). Every claim's cause is in the note column and in the "
        "'cause' field of claims.json."
    )
    rep.add_heading("Summary")
    rows = [{"status": k, "claims": v} for k, v in s.items()]
    n_unexplained = len(unexplained(claims))
    rows.insert(2, {"status": "differs, no known cause", "claims": n_unexplained})
    rep.add_table(rows, caption="Claims per status")
    from . import causes, invariants

    tol_rows = [{"tolerance": k, "value": v} for k, v in TOLERANCES.items()]
    tol_rows += [
        {"tolerance": "solver_output_gamma_rtol", "value": invariants.INVARIANT_GAMMA_RTOL},
        {"tolerance": "solver_output_metric_rtol", "value": invariants.INVARIANT_METRIC_RTOL},
        {
            "tolerance": "solver_output_overshoot_atol_pct",
            "value": invariants.INVARIANT_OVERSHOOT_ATOL,
        },
        {"tolerance": "solver_output_freq_atol", "value": invariants.INVARIANT_FREQ_ATOL},
        {"tolerance": "degenerate_rtol", "value": invariants.DEGENERATE_RTOL},
        {"tolerance": "alt_rise_time_definition_rtol", "value": causes.ALT_DEFINITION_RTOL},
    ]
    rep.add_table(
        tol_rows,
        caption="Tolerance policy (flexjoint.study.reproduce, .invariants, .causes)",
    )
    index = {(c.eq, c.quantity): c for c in claims}
    head = [
        {
            "eq": f"({eq})",
            "quantity": q,
            "thesis": index[(eq, q)].thesis,
            "computed": index[(eq, q)].computed,
            "unit": index[(eq, q)].unit,
            "status": index[(eq, q)].status,
        }
        for eq, q in HEADLINE
        if (eq, q) in index
    ]
    if head:
        rep.add_table(head, caption="Headline claims (all claims with notes below)")
    rep.add_heading("Synthesis re-runs")
    rows = [
        {
            "eq": r.eq,
            "plant": r.plant,
            "W2 used": r.weights,
            "solver": r.solver,
            "ok": r.ok,
            "gamma_opt": _fmt(r.gamma_opt),
            "gamma": _fmt(r.gamma),
            "order": r.order,
            "attempts": " | ".join(r.attempts),
            "structure": r.structure,
        }
        for r in syntheses
    ]
    if rows:
        rep.add_table(rows, caption="H∞ synthesis re-runs with the study's weights")
    for blocks in sections:
        _add_section(rep, blocks)
    rep.add_heading("Claims")
    rep.add_claims_table(
        [_with_cause(c) for c in claims if c.status != "info"],
        caption="Claim-by-claim reproduction (the cause of a difference ends the note)",
    )
    info = [c for c in claims if c.status == "info"]
    if info:
        rep.add_heading("Information: root-by-root comparison of printed solver outputs")
        rep.add_table(
            [
                {
                    "eq": c.eq,
                    "quantity": c.quantity,
                    "thesis": c.thesis,
                    "computed": _fmt(c.computed),
                    "unit": c.unit,
                    "rel_diff": _fmt(c.rel_diff),
                    "note": c.note,
                }
                for c in info
            ],
            caption=f"{len(info)} comparisons kept for information: {info[0].cause}",
        )
    rep.add_heading("Figures")
    for fig, cap in figures:
        rep.add_figure(fig, cap)
    rep.add_table(
        [{"stage": k, "seconds": round(v, 3)} for k, v in timings.items()], caption="Run time"
    )
    return rep


def write_outputs(
    out_dir: Path,
    claims: Sequence[Claim],
    outputs: Mapping[int, ChapterOutput],
    syntheses: Sequence[SynthesisRecord],
    timings: Mapping[str, float],
) -> tuple[dict[str, Path], list[str]]:
    """Build figures and report, then write ``claims.json`` and ``report.html`` atomically.

    Parameters
    ----------
    out_dir : Path
        Existing output directory.
    claims : sequence of Claim
        All claims (written to ``claims.json`` and tabulated in the report).
    outputs : mapping of int to ChapterOutput
        The chapters' outputs by chapter number, for the figures (and, for
        chapter 5, its ``"chapter5_section"`` report section).
    syntheses : sequence of SynthesisRecord
        The synthesis re-runs.
    timings : mapping of str to float
        Run time (s) per stage.

    Returns
    -------
    tuple of (dict of str to Path, list of str)
        The files written (``"claims_json"``, ``"report_html"``) and the figure
        captions.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from flexjoint.study.claims import compare
    >>> c = compare("2.38", "rise_time", 0.132, 0.1318, "s", 0.004)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     paths, captions = write_outputs(pathlib.Path(d), [c], {}, [], {"chapter 2": 0.5})
    ...     sorted(p.name for p in paths.values()), captions
    (['claims.json', 'report.html'], [])
    """
    figures = build_figures(outputs)
    sections = [
        o.systems[f"chapter{n}_section"]
        for n, o in sorted(outputs.items())
        if f"chapter{n}_section" in o.systems
    ]
    rep = build_report(claims, syntheses, figures, timings, sections)
    rep.to_html()  # render fully before anything is written
    paths = {
        "claims_json": write_claims_json(claims, out_dir / "claims.json"),
        "report_html": rep.write(out_dir / "report.html"),
    }
    return paths, [cap for _, cap in figures]
