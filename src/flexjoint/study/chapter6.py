"""Reproduction of chapter 6: velocity and position controllers that follow the link inertia.

Claims, in the study's order:

* the velocity plants (6.7)-(6.9) at Jl,min/med/max from the COMAU parameters
  (their real poles and the quadratic coefficients are ``explained`` by the
  motor friction, docs/inconsistencies.md#4.3-real-pole and #4.3-quadratic; the
  same plants with the print-consistent friction are separate claims);
* the standard form (6.6) measured on the printed controllers (6.2)-(6.4): the
  plant inverse divided out by hand, the fixed zero and poles that remain, the
  gains ``K``;
* flexjoint's own velocity designs at the three inertias (the design job of
  the default config, the first two steps of
  :func:`flexjoint.schedule.design.design_schedule`), measured with
  :func:`~flexjoint.schedule.standard_form.fit_standard_form`;
* the real-root velocity design of section 6.1.1
  (:func:`~flexjoint.analysis.reduction.real_root_replacement` on the printed
  controllers, the H∞ error stated) verified on the original plants;
* the position plant Gp(1) and its reduction Gp,app(1), the weights (6.10),
  a position re-synthesis on the reduced plant and its verification on the
  original plants at the three inertias against the chapter's targets
  (overshoot ≈ 0, rise time <= 0.2 s).

Examples
--------
>>> from flexjoint.study.chapter6 import plant_claims
>>> sorted({c.status for c in plant_claims() if c.quantity == "pole_real_1_fm_fitted"})
['reproduced']
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import control
import numpy as np

from ..analysis.loops import integrator, nested_loop, velocity_loop
from ..analysis.metrics import step_metrics
from ..analysis.reduction import real_root_replacement
from ..errors import FlexjointError
from ..factored import Factored
from ..lti import to_zpk
from ..shaping.weights import ws_weight
from .ch6_position import (
    INERTIAS,
    KT_IMPLIED,
    OMEGA1_W1,
    PARAMETER_SET,
    W2_CORNER,
    _blocks,
    _jl,
    _params,
    _plant,
    _position_design,
    print_consistent_fm,
)
from .chapter2 import suffixed
from .claims import Claim, compare, compare_printed
from .common import (
    CLOSED_LOOP_RTOL,
    FOUR_DIGITS_RTOL,
    ChapterOutput,
    explain,
    reduced_factored,
    study_constraints,
    tf_claims,
    with_note,
)
from .printed import printed_claim, printed_factored, printed_tf

__all__ = [
    "INERTIAS",
    "chapter6",
    "plant_claims",
    "print_consistent_fm",
    "printed_structure",
    "report_section",
]

#: A printed controller root "is" a plant root (divided out as ``Gp⁻¹``) within 4 printed digits.
INVERSE_RTOL = FOUR_DIGITS_RTOL


def plant_claims() -> list[Claim]:
    """(6.7)-(6.9) from physics (nominal and print-consistent friction), and the real poles.

    Examples
    --------
    >>> cl = [c for c in plant_claims() if c.eq == "6.9" and c.quantity == "pole_real_1"]
    >>> cl[0].status, round(cl[0].computed, 4)
    ('explained', -0.0298)
    """
    fm0, fm = _params().fm, print_consistent_fm()
    out: list[Claim] = []
    for tag, eq, _, key in INERTIAS:
        Jl = _jl(key)
        pf = printed_factored(eq)
        G0, G1 = _plant(Jl), _plant(Jl, fm)
        p0 = float(min(to_zpk(G0).poles, key=abs).real)
        p1 = float(min(to_zpk(G1).poles, key=abs).real)
        pair0 = next(r for r in to_zpk(G0).poles if r.imag > 0)
        pair1 = next(r for r in to_zpk(G1).poles if r.imag > 0)
        label = f"physics plant ({PARAMETER_SET}) at Jl = {Jl:.9g} kg m^2"
        rep = ""
        if eq == "6.7":
            rep = (
                "; compared with the reconstructed (6.7) (the print repeats a factor, "
                "docs/inconsistencies.md#6.7-repeated-factor)"
            )
        cl = tf_claims(eq, pf, G0, f"{label}, fm = {fm0:g}{rep}")
        cl = explain(
            cl,
            "4.3-real-pole",
            f"physics gives {p0:.4g} with fm = {fm0:g}; fm = {fm:.4g} gives {p1:.4g}",
            only=lambda c: c.quantity == "pole_real_1",
        )
        cl = explain(
            cl,
            "4.3-quadratic",
            f"physics s-coefficient {-2 * pair0.real:.5g}; with fm = {fm:.4g} it is "
            f"{-2 * pair1.real:.5g}",
            only=lambda c: c.quantity.startswith("pole_pair"),
        )
        out += cl
        out += suffixed(
            tf_claims(
                eq,
                pf,
                G1,
                f"{label}, print-consistent fm = {fm:.6g} (fitted to the real pole of (6.8), "
                f"docs/inconsistencies.md#4.3-real-pole){rep}; roots to 4 digits",
                FOUR_DIGITS_RTOL,
            ),
            "_fm_fitted",
        )
        pc = printed_claim("6.7–6.9", f"pole_real_{tag}")
        c0 = compare_printed(pc, p0, rtol=max(pc.rtol, FOUR_DIGITS_RTOL))
        out += explain(
            with_note([c0], f"{label}, fm = {fm0:g}"),
            "4.3-real-pole",
            f"fm = {fm:.4g} gives {p1:.5g}",
        )
        c1 = compare_printed(pc, p1, rtol=max(pc.rtol, FOUR_DIGITS_RTOL))
        out += suffixed(
            with_note([c1], f"{label}, print-consistent fm = {fm:.6g} (fitted at Jl,med only)"),
            "_fm_fitted",
        )
    return out


# --------------------------------------------------------------------------- the standard form


def _divide(K: Any, G: Any) -> tuple[float, list[complex], list[complex], float]:
    """``K / Gp⁻¹`` by hand: match each plant pole to a controller zero and each plant
    zero to a controller pole (nearest); returns ``(K gain × plant gain, zeros left,
    poles left, largest relative mismatch of a matched root)``."""
    kz = K.zpk if isinstance(K, Factored) else to_zpk(K)
    gz = G.zpk if isinstance(G, Factored) else to_zpk(G)
    zeros, poles = list(kz.zeros), list(kz.poles)
    worst = 0.0
    for roots, targets in ((zeros, gz.poles), (poles, gz.zeros)):
        for t in targets:
            d = [abs(r - t) / max(abs(t), 1e-12) for r in roots]
            i = int(np.argmin(d))
            worst = max(worst, d[i])
            roots.pop(i)
    return float(kz.gain * gz.gain), zeros, poles, worst


def printed_structure() -> dict[str, dict[str, Any]]:
    """The standard form (6.6) measured on the printed (6.2)-(6.4), per pose tag.

    Each entry: ``K`` (controller gain), ``K_loop`` (times the plant gain),
    ``zero``, ``poles`` (what remains after dividing out the printed plant's
    inverse) and ``mismatch`` / ``mismatch_physics`` (largest relative distance
    between a controller root and the root of the printed plant / of the
    print-consistent physics plant it cancels).

    Examples
    --------
    >>> s = printed_structure()
    >>> round(s["jlmed"]["zero"], 4), [round(p, 4) for p in s["jlmed"]["poles"]]
    (-0.3969, [-800.0, -0.2439, 0.0])
    """
    fm = print_consistent_fm()
    out = {}
    for tag, eq, ceq, key in INERTIAS:
        Kf, Gf = printed_factored(ceq), printed_factored(eq)
        Kl, z, p, mm = _divide(Kf, Gf)
        *_, mm_phys = _divide(Kf, _plant(_jl(key), fm))
        *_, mm_nom = _divide(Kf, _plant(_jl(key)))
        out[tag] = {
            "K": float(Kf.gain),
            "K_loop": Kl,
            "zero": float(z[0].real) if len(z) == 1 else math.nan,
            "poles": sorted((float(r.real) for r in p), key=lambda x: -abs(x)),
            "mismatch": mm,
            "mismatch_physics": mm_phys,
            "mismatch_nominal": mm_nom,
            "n_left": (len(z), len(p)),
        }
    return out


def _structure_claims(s: dict[str, dict[str, Any]]) -> list[Claim]:
    """(6.6) on the printed controllers: z_fix, p1, p2 and the plant inverse."""
    out: list[Claim] = []
    fm = print_consistent_fm()
    gains = [v["K"] for v in s.values()]
    spread = (max(gains) - min(gains)) / float(np.mean(gains))
    for tag, _, ceq, _ in INERTIAS:
        v = s[tag]
        note = (
            f"printed ({ceq}) divided by the inverse of the printed plant by hand (each plant "
            f"pole matched to the nearest controller zero, each plant zero to a pole); left: "
            f"{v['n_left'][0]} zero, {v['n_left'][1]} poles; K = {v['K']:.5g} (times the plant "
            f"gain {v['K_loop']:.6g}); the printed K over the three poses "
            f"{[round(g, 2) for g in gains]} spread {100 * spread:.3g} %"
        )
        poles = v["poles"]
        cl = [
            compare_printed(printed_claim("6.6", "z_fix"), v["zero"]),
            compare_printed(printed_claim("6.6", "p1_fix"), poles[0]),
            compare_printed(printed_claim("6.6", "p2_fix"), poles[1]),
            compare("6.6", "integrator", 0.0, poles[2], "rad/s", 0.0, atol=1e-12),
        ]
        out += suffixed(with_note(cl, note), f"_{tag}")
        for q, val, what in (
            ("plant_inverse_mismatch", v["mismatch"], "the printed plant (reconstructed)"),
            (
                "plant_inverse_mismatch_physics",
                v["mismatch_physics"],
                f"the physics plant with the print-consistent fm = {fm:.6g}",
            ),
        ):
            c = compare(ceq, q, 0.0, val, "", 0.0, atol=INVERSE_RTOL)
            out += with_note(
                [c],
                f"the controller contains Gp⁻¹ of {what}: largest relative distance of a "
                f"cancelling root, tolerance {INVERSE_RTOL:g} (4 printed digits)",
            )
        c = compare(
            ceq,
            "plant_inverse_mismatch_nominal",
            0.0,
            v["mismatch_nominal"],
            "",
            0.0,
            atol=INVERSE_RTOL,
        )
        out += explain(
            with_note(
                [c], f"the controller against Gp⁻¹ of the physics plant with fm = {_params().fm:g}"
            ),
            "4.3-real-pole",
            "the controller zero is the printed real pole, not the physics one",
        )
    return out


def _flexjoint_designs(fm: float | None = None, tags: tuple[str, ...] = ()) -> tuple[Any, list]:
    """flexjoint's velocity designs (default config) at the three poses and their form.

    The first two steps of :func:`flexjoint.schedule.design.design_schedule`
    (the design job's velocity loop at each inertia, then
    :func:`~flexjoint.schedule.standard_form.fit_standard_form`); the position
    step is not needed here. ``fm`` replaces the motor friction of the config;
    ``tags`` (default all) selects poses.
    """
    from ..design.config import default_config
    from ..design.job import design_velocity
    from ..schedule.standard_form import fit_standard_form

    cfg = default_config()
    base = cfg.params if fm is None else dataclasses.replace(cfg.params, fm=fm)
    pts, pairs = [], []
    for tag, _, _, key in INERTIAS:
        if tags and tag not in tags:
            continue
        p = dataclasses.replace(base, Jl=_jl(key))
        d = design_velocity(dataclasses.replace(cfg, params=p))
        pts.append(d)
        pairs.append((p, d.controller))
    return fit_standard_form(pairs), pts


def _flexjoint_claims(form: Any, pts: list, form_fm: Any) -> list[Claim]:
    """flexjoint's own designs against the study's form (6.6) and gains."""
    g = np.asarray(form.gains)
    spread = (g.max() - g.min()) / g.mean()
    plant_gain = 1.0 / _params().Jm
    note = (
        "flexjoint's velocity design (design job, default config: the weights (4.9), "
        f"post-processing fast pole 800, Kc = {pts[0].kc:g}) at the three poses, the standard "
        "form measured by fit_standard_form (plant inverse of the physics plant divided out "
        f"to 1e-4); K (loop) = {[round(x, 1) for x in g]}, spread {spread:.2e}; the same "
        f"design at Jl,med with the print-consistent fm = {print_consistent_fm():.6g} gives "
        f"the zero {form_fm.zeros[0]:.6g} (the zero does not follow the plant's real pole)"
    )
    zq = compare_printed(printed_claim("6.6", "z_fix"), form.zeros[0])
    zq = dataclasses.replace(zq, quantity="z_fix_flexjoint")
    zdet = (
        f"flexjoint's zero {form.zeros[0]:.6g} is set by its weights, not by the plant: "
        "(6.6) is a design's structure, and the study prints no chapter-6 velocity weights; "
        "chapter 4's (4.13), with the weights of this config, has its zero at -0.8279 "
        "(docs/inconsistencies.md#6.6-fixed-zero)"
    )
    out = explain(with_note([zq], note), "6.6-fixed-zero", zdet)
    poles = sorted(form.poles, key=lambda x: -abs(x))
    for q, val in (("p1_fix", poles[0]), ("p2_fix", poles[1])):
        c = compare_printed(printed_claim("6.6", q), val)
        out += with_note([dataclasses.replace(c, quantity=f"{q}_flexjoint")], note)
    for (_tag, _, ceq, _), K in zip(INERTIAS, g, strict=True):
        pf = printed_factored(ceq)
        c = compare(ceq, "gain_flexjoint", pf.gain, float(K / plant_gain), "", pf.gain_rtol)
        out += explain(
            with_note([c], note + f"; controller gain K/plant gain ({plant_gain:.5g})"),
            "6.6-fixed-zero",
            "a different design (other weights and Kc), so the gain differs; both are "
            f"constant over Jl, to {max(spread, 0.0):.1e} (flexjoint) and 0.27 % (print)",
        )
    return out


# --------------------------------------------------------------------------- 6.1.1 real roots


def _real_root_velocity() -> dict[str, Any]:
    """The printed controllers with their complex pairs replaced by real roots (6.1.1).

    ``form="single", keep="high"``: one real root at each pair's natural
    frequency, the root-locus gain kept (the printed Gp(1) has the gain of
    (6.2) times the plant gain and Kt·Gs·Gf: 36832).
    """
    return {
        tag: real_root_replacement(printed_tf(ceq), form="single", keep="high")
        for tag, _, ceq, _ in INERTIAS
    }


def _reduction_text(r: Any) -> str:
    """The error of a real-root replacement, as measured (with its caveats)."""
    rel = "undefined" if r.relative_error is None else f"{r.relative_error:.3g}"
    return (
        f"||Gc - Gc,rr||inf = {r.hinf_error:.4g}, relative error {rel} ("
        + "; ".join(r.notes[:2])
        + ")"
    )


def _velocity_claims(rr: dict[str, Any]) -> list[Claim]:
    """The real-root velocity controllers verified on the original plants."""
    out: list[Claim] = []
    blocks = _blocks()
    for tag, eq, ceq, key in INERTIAS:
        r = rr[tag]
        for suffix, G, label in (
            ("", printed_tf(eq), f"the printed plant ({eq})"),
            ("_physics", _plant(_jl(key)), f"the physics plant at Jl = {_jl(key):.6g}"),
        ):
            v = velocity_loop(G, r.reduced, blocks)
            m = step_metrics(v.T) if v.stable else None
            mtxt = (
                f"overshoot {100 * m.overshoot:.3g} %, rise time {m.rise_time:.3g} s (10-90 %)"
                if m
                else "unstable"
            )
            c = compare(
                "§6.1.1", f"velocity_loop_stable_{tag}{suffix}", 1.0, float(v.stable), "", 0.0
            )
            out += with_note(
                [c],
                f"({ceq}) with its complex pairs replaced by real roots at their natural "
                f"frequencies (real_root_replacement single, root-locus gain kept): "
                f"{_reduction_text(r)}; velocity "
                f"loop on {label}, Kt·Gs·Gf = {blocks.loop_gain:g}: {mtxt}; thesis 1 = stable",
            )
    return out


# --------------------------------------------------------------------------- position loop


def _position_plants(rr: dict[str, Any]) -> dict[str, control.StateSpace]:
    """``T_v/s`` with the real-root velocity controllers on the printed plants (6.7)-(6.9)."""
    blocks = _blocks()
    return {
        tag: control.series(velocity_loop(printed_tf(eq), rr[tag].reduced, blocks).T, integrator())
        for tag, eq, _, _ in INERTIAS
    }


def _gp1_claims(Gp1: control.StateSpace) -> tuple[list[Claim], Any, Any]:
    """Gp(1) and Gp,app(1): computed vs printed, and the printed reduction reproduced."""
    out: list[Claim] = []
    P1, Papp = printed_factored("§6", "Gp1"), printed_factored("§6", "Gp_app1")
    out += explain(
        suffixed(
            tf_claims(
                "§6",
                P1,
                Gp1,
                "T_v/s at Jl,min: printed (6.2) with its pairs replaced by real roots (root-locus "
                f"gain kept) on the printed plant (6.7), Kt·Gs·Gf = {KT_IMPLIED:g}; the printed "
                "Gp(1) keeps the plant zeros (s²+220.8s+5.519·10⁴), as this does; the printed "
                "Gp(1) has the zero -0.4 (z_fix of (6.6)) where (6.2) gives -0.396, and a zero "
                "-272.2 where the pair it replaces has ωn = 262.1: it was computed from a "
                "controller not exactly (6.2) (docs/inconsistencies.md#6-gp1-controller)",
                CLOSED_LOOP_RTOL,
            ),
            "_gp1",
        ),
        "6-gp1-controller",
        "the print's zero -0.4 is the z_fix of (6.6): Gp(1) was built with the standard form",
    )
    red_p = real_root_replacement(printed_tf("§6", "Gp1"), form="single", keep="low")
    out += suffixed(
        tf_claims(
            "§6",
            Papp,
            red_p.reduced,
            f"real_root_replacement(printed Gp(1), single, low-frequency gain kept): "
            f"||Gp(1) - Gp,app(1)||inf = {red_p.hinf_error:.3g}, relative "
            f"{red_p.relative_error:.3g}",
        ),
        "_gp_app1",
    )
    Gm = reduced_factored(Gp1).zpk.to_ss()
    red_c = real_root_replacement(Gm, form="single", keep="low")
    out += explain(
        suffixed(
            tf_claims(
                "§6",
                Papp,
                red_c.reduced,
                "real_root_replacement(computed Gp(1), single, low-frequency gain kept): "
                f"||Gp(1) - Gp,app(1)||inf = {red_c.hinf_error:.3g}, relative "
                f"{red_c.relative_error:.3g}; differs where the computed Gp(1) does "
                "(docs/inconsistencies.md#6-gp1-controller)",
                CLOSED_LOOP_RTOL,
            ),
            "_gp_app1_computed",
        ),
        "6-gp1-controller",
        "the reduction inherits the computed Gp(1)'s differences",
    )
    return out, red_p, red_c


def _weight_claims() -> list[Claim]:
    """W1 and W2 of (6.10) from the specs."""
    c = study_constraints()
    W1 = ws_weight(c.S0_bound, OMEGA1_W1, c.Sp0)
    out = suffixed(
        tf_claims("6.10", printed_factored("6.10", "W1"), W1, f"W1 = WS with ω1 = {OMEGA1_W1:g}"),
        "_w1",
    )
    pw = printed_factored("6.10", "W2")
    gain = 1.0 / c.Tp0
    cl = compare("6.10", "gain_w2", pw.gain, gain, "", pw.gain_rtol)
    zeros = sorted(pw.zpk.zeros.real)
    cl2 = [
        compare("6.10", f"zero_real_{i + 1}_w2", z, -W2_CORNER, "rad/s", 0.0)
        for i, z in enumerate(zeros)
    ]
    return out + with_note(
        [cl, *cl2], f"W2 = (s + {W2_CORNER:g})²·Tp0⁻¹, the PD corner a design choice"
    )


def report_section(info: dict[str, Any]) -> list[tuple[str, Any]]:
    """Blocks of the chapter-6 report section (``heading`` / ``paragraph`` / ``table``).

    Parameters
    ----------
    info : dict
        ``structure`` (:func:`printed_structure`), ``form`` (flexjoint's measured
        standard form), ``rr`` (the real-root replacements of (6.2)-(6.4), by pose
        tag) and ``position`` (the position designs: ``attempts``, ``kc``, ``rows``).

    Returns
    -------
    list of (str, object)
        A table's content is ``(rows, caption)``.

    Examples
    --------
    >>> out = chapter6()  # doctest: +SKIP
    >>> out.systems["chapter6_section"][0]  # doctest: +SKIP
    ('heading', 'Chapter 6: controllers that follow the link inertia')
    """
    s = info["structure"]
    rows = [
        {
            "pose": tag,
            "Jl (kg m²)": _jl(key),
            "printed K": s[tag]["K"],
            "z": s[tag]["zero"],
            "poles": ", ".join(f"{p:.5g}" for p in s[tag]["poles"]),
            "flexjoint K/plant gain": info["form"].gains[i] * _params().Jm,
            "flexjoint z": info["form"].zeros[0],
            "6.1.1: stable-part ||Gc - Gc,rr||inf": info["rr"][tag].hinf_error,
            "6.1.1: relative error": info["rr"][tag].relative_error,
        }
        for i, (tag, _, _, key) in enumerate(INERTIAS)
    ]
    pos = info["position"]
    blocks: list[tuple[str, Any]] = [
        ("heading", "Chapter 6: controllers that follow the link inertia"),
        (
            "paragraph",
            "The printed velocity controllers (6.2)-(6.4) are each K (s - z)/(s (s+800)"
            "(s+0.2439)) times the inverse of the printed plant at their inertia (6.6); "
            "flexjoint's own designs have the same structure with another zero (its weights). "
            f"Print-consistent motor friction fm = {print_consistent_fm():.6g} "
            "(docs/inconsistencies.md#4.3-real-pole). Position synthesis attempts: "
            + " || ".join(pos.get("attempts", []))
            + "; Kc per pose: "
            + ", ".join(f"{t} {k:.4g}" for t, k in pos.get("kc", {}).items()),
        ),
        ("table", (rows, "Standard form (6.6): printed and flexjoint's velocity controllers")),
    ]
    if pos.get("rows"):
        blocks.append(
            (
                "table",
                (pos["rows"], "Position design on Gp,app(1) verified on the original plants"),
            )
        )
    return blocks


def chapter6() -> ChapterOutput:
    """All chapter-6 claims, the report section and the systems of the figures.

    Returns
    -------
    ChapterOutput
        ``systems``: ``chapter6_section`` (:func:`report_section`) and
        ``chapter6_position_steps`` (the position closed loops, by label).

    Examples
    --------
    >>> out = chapter6()  # doctest: +SKIP
    >>> sorted({c.status for c in out.claims})  # doctest: +SKIP
    ['differs', 'explained', 'reproduced']
    """
    out = ChapterOutput()
    out.claims += plant_claims()
    s = printed_structure()
    out.claims += _structure_claims(s)
    form, pts = _flexjoint_designs()
    try:
        form_fm, _ = _flexjoint_designs(print_consistent_fm(), ("jlmed",))
    except FlexjointError:
        form_fm = form
    out.claims += _flexjoint_claims(form, pts, form_fm)
    rr = _real_root_velocity()
    out.claims += _velocity_claims(rr)
    Gpos = _position_plants(rr)
    cl, red_p, red_c = _gp1_claims(Gpos["jlmin"])
    out.claims += cl
    out.claims += _weight_claims()
    reduced = {"jlmin": (red_p, "the printed Gp,app(1) (its reduction reproduced)")}
    for tag in ("jlmed", "jlmax"):
        Gm = reduced_factored(Gpos[tag]).zpk.to_ss()
        reduced[tag] = (
            real_root_replacement(Gm, form="single", keep="low"),
            f"Gp,app at {tag} (computed Gp with its pairs replaced as for Gp,app(1))",
        )
    cl, recs, pos = _position_design(reduced, rr)
    out.claims += cl
    out.syntheses += recs
    info = {"structure": s, "form": form, "rr": rr, "position": pos}
    out.systems["chapter6_section"] = report_section(info)
    out.systems["chapter6_position_steps"] = {
        f"Jl = {_jl(key):.5g}: ({ceq}) real roots + position (6.10), printed ({eq})": nested_loop(
            printed_tf(eq), rr[tag].reduced, pos["K"][tag].to_ss() * pos["kc"][tag], _blocks()
        ).position.T
        for tag, eq, ceq, key in INERTIAS
        if tag in pos["K"]
    }
    return out
