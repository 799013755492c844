"""Reproduction of chapter 4: COMAU axis 1 (motor + link), nested loops.

Claims: the velocity plant (4.3)/(4.5) and the link transfer (4.26) from the
COMAU parameters, the weights (4.6), (4.7), (4.9), the implied ``Kt`` (4.15),
the synthesis re-runs (4.10) (printed and physics plant; LMI with a Riccati
cross-check) and (4.20), and the loops of the printed controllers (4.13),
(4.21), (4.23): (4.12), (4.14)–(4.18), (4.22), (4.24), (4.25) and the link
output of Fig. 4.20. Every printed controller is evaluated on the printed and
on the physics plant (separate claims; the plant is named in the note).

Examples
--------
>>> from flexjoint.study.chapter4 import plant_claims
>>> [c.status for c in plant_claims() if c.quantity == "pole_real_1" and c.eq == "4.3"]
['explained']
"""

from __future__ import annotations

import dataclasses
import functools

import control
import numpy as np
import scipy.optimize as opt

from ..analysis.loops import LoopBlocks, integrator, nested_loop, velocity_loop
from ..analysis.metrics import step_metrics, step_response_exact
from ..backends import have_slycot
from ..lti import to_zpk
from ..models import load_parameter_set, motor_to_link_ss, motorlink_ss
from ..shaping.weights import w1mod, ws_weight, wt_weight
from ..synthesis import pd_weight
from .causes import apply_causes
from .chapter2 import PD_FAST_RATIO, suffixed
from .claims import Claim, compare, compare_printed
from .common import (
    CLOSED_LOOP_RTOL,
    FIGURE_RTOL,
    FOUR_DIGITS_RTOL,
    GAMMA_RTOL,
    METRIC_RTOL,
    OVERSHOOT_ATOL_PCT,
    REFERENCE_GAMMA_CH4,
    REFERENCE_GAMMA_EQ,
    ROUNDING_EXPLAINED_RTOL,
    ChapterOutput,
    SynthesisRecord,
    explain,
    metric_claims,
    printed4,
    reduced_factored,
    study_constraints,
    tf_claims,
    with_note,
)
from .printed import load_chapter, printed_claim, printed_factored, printed_tf
from .resynthesis import run_synthesis

__all__ = ["chapter4", "implied_kt", "plant_claims", "short_horizon_metrics"]

PARAMETER_SET = "comau_axis1"
#: λ of W1mod (1.27) as a fraction of ωc: the printed (4.9) has its pole at 0.1 ωc.
LAMBDA_FACTOR = 0.1
#: Free design choices of the study used as inputs: ω1 of WS (4.6) and W1 (4.19),
#: ω3 of WT (4.7), the PD corner of W2 (4.19).
OMEGA1_V, OMEGA1_P, OMEGA3_V, W2_CORNER_P = 3e-4, 5e-5, 15.0, 55.0
PHYSICS = f"physics plant ({PARAMETER_SET}, 3-state motor-link velocity model)"
PRINTED = "printed plant (4.3)"


@functools.cache
def physics() -> dict:
    """Velocity plant, link transfer and parameters of the COMAU model."""
    p = load_parameter_set(PARAMETER_SET)
    return {"p": p, "Gv": motorlink_ss(p, "qm_dot"), "Gpl": motor_to_link_ss(p)}


def implied_kt() -> float:
    """``Kt·Gs·Gf`` implied by the printed gains: gain(4.15) / (gain(4.13)·gain(4.3)).

    Examples
    --------
    >>> round(implied_kt(), 4)
    1.0536
    """
    g = {eq: printed_factored(eq).gain for eq in ("4.15", "4.13", "4.3")}
    return g["4.15"] / (g["4.13"] * g["4.3"])


def _fitted_fm() -> tuple[float, float]:
    """Motor friction giving the printed real pole −0.3794, and the s-coefficient
    of the denominator quadratic it implies (docs/inconsistencies.md#4.3-real-pole)."""
    ph = physics()
    target = float(
        printed_factored("4.3").zpk.poles.real[np.argmin(np.abs(printed_factored("4.3").zpk.poles))]
    )

    def real_pole(fm: float) -> float:
        p = to_zpk(motorlink_ss(ph["p"].replace(fm=fm), "qm_dot")).poles
        return float(min(p, key=abs).real) - target

    fm = float(opt.brentq(real_pole, 1e-5, 0.1, xtol=1e-12))
    p = to_zpk(motorlink_ss(ph["p"].replace(fm=fm), "qm_dot")).poles
    pair = next(r for r in p if r.imag > 0)
    return fm, -2.0 * pair.real


def plant_claims() -> list[Claim]:
    """(4.3), (4.5), (4.26) from the COMAU parameters.

    The real pole and the quadratic's damping of (4.3) are ``explained`` by
    ``4.3-real-pole`` (the print is consistent with another motor friction).

    Returns
    -------
    list of Claim

    Examples
    --------
    >>> claims = plant_claims()
    >>> sorted({c.eq for c in claims})
    ['4.26', '4.3', '4.5']
    >>> sorted(c.quantity for c in claims if c.status == "explained")
    ['pole_pair_1_zeta', 'pole_real_1']
    """
    ph = physics()
    fm, b = _fitted_fm()
    p = to_zpk(ph["Gv"]).poles
    preal = float(min(p, key=abs).real)
    pair = next(r for r in p if r.imag > 0)
    pf = printed_factored("4.3")
    cl = tf_claims("4.3", pf, ph["Gv"], PHYSICS)
    cl = explain(
        cl,
        "4.3-real-pole",
        f"physics gives {preal:.4g} with fm = {ph['p'].fm:g}; fm = {fm:.4g} would give the "
        f"printed {float(min(pf.zpk.poles, key=abs).real):.4g}",
        only=lambda c: c.quantity == "pole_real_1",
    )
    cl = explain(
        cl,
        "4.3-quadratic",
        f"physics s-coefficient {-2.0 * pair.real:.5g}; with fm = {fm:.4g} it becomes {b:.5g}",
        only=lambda c: c.quantity.startswith("pole_pair"),
    )
    cl.append(printed4(printed_claim("4.5", "pole_real_1"), float(min(p, key=abs).real)))
    cl += tf_claims(
        "4.26", printed_factored("4.26"), ph["Gpl"], PHYSICS + ", qm → q", FOUR_DIGITS_RTOL
    )
    return cl


def weight_claims() -> list[Claim]:
    """(4.6), (4.7), (4.9) from the specs."""
    c = study_constraints()
    WS = ws_weight(c.S0_bound, OMEGA1_V, c.Sp0)
    cl = tf_claims("4.6", printed_factored("4.6"), 1 / WS, f"WS⁻¹ with ω1 = {OMEGA1_V:g}")
    WT_inv = control.tf([1.0], wt_weight(OMEGA3_V, c.Tp0).num[0][0])
    cl += tf_claims("4.7", printed_factored("4.7"), WT_inv, f"WT⁻¹ with ω3 = {OMEGA3_V:g}")
    lam = LAMBDA_FACTOR * c.omega_c
    W1m = w1mod(WS, 1, lam)
    cl += suffixed(
        tf_claims(
            "4.9", printed_factored("4.9", "W1mod"), W1m, f"W1mod = WS·s/(s+{lam:.4g}) (1.27)"
        ),
        "_w1mod",
    )
    cl += suffixed(
        tf_claims("4.9", printed_factored("4.9", "W2mod"), control.tf([1 / c.Tp0], [1.0]), "1/Tp0"),
        "_w2mod",
    )
    return cl


def short_horizon_metrics(T: control.LTI, overshoot: float) -> tuple[float, float]:
    """Horizon at which measuring against the *last sample* gives ``overshoot``
    (a fraction), and the 10–90 % rise time measured the same way (docs/method.md#metrics).

    Returns ``(nan, nan)`` if no horizon gives that overshoot.

    Used to explain the overshoot printed for (4.16) (inconsistency
    ``4.16-short-horizon-overshoot``).

    Parameters
    ----------
    T : control.LTI
        Stable closed loop (reference -> output) whose unit-step response is
        measured.
    overshoot : float
        The overshoot reading to reproduce, a fraction (0.2 for 20 %).

    Returns
    -------
    tuple of (float, float)
        The horizon (s) and the 10–90 % rise time (s) against the value at that
        horizon.

    Examples
    --------
    A second-order loop with 25 % overshoot reads 20 % at a horizon of 2.6 s:

    >>> import control
    >>> t, tr = short_horizon_metrics(control.tf([4.0], [1.0, 1.6, 4.0]), 0.2)
    >>> round(t, 2), round(tr, 2)
    (2.61, 0.77)
    >>> short_horizon_metrics(control.tf([1.0], [1.0, 1.0]), 0.1)  # no overshoot
    (nan, nan)
    """
    m = step_metrics(T)
    if m.overshoot <= 0.0:  # no peak: measuring earlier can only lower the reading
        return float("nan"), float("nan")
    t, y = step_response_exact(T, t_final=max(20.0 * m.peak_time, 10.0 * m.rise_time))
    t = np.linspace(t[0], t[-1], 20001)
    y = np.interp(t, *step_response_exact(T, t_final=t[-1]))
    peak = np.maximum.accumulate(y)
    with np.errstate(divide="ignore", invalid="ignore"):
        meas = np.where(y > 0, peak / np.where(y > 0, y, 1.0) - 1.0, -np.inf)
    k0 = int(np.argmax(y))
    idx = np.nonzero((np.arange(t.size) > k0) & (meas >= overshoot))[0]
    if idx.size == 0:
        return float("nan"), float("nan")
    k = int(idx[0])
    yf = y[k]
    t10 = t[np.argmax(y >= 0.1 * yf)]
    t90 = t[np.argmax(y >= 0.9 * yf)]
    return float(t[k]), float(t90 - t10)


def _rounding(claims: list[Claim]) -> list[Claim]:
    return explain(
        claims,
        "printed-rounding",
        "controllers printed to 4–5 digits",
        max_rel_diff=ROUNDING_EXPLAINED_RTOL,
    )


def _gamma_claims(rec: SynthesisRecord, suffix: str, label: str) -> list[Claim]:
    """γ_opt of the LMI run and of its Riccati cross-check against the reference γ."""
    ref = "reference: the solver cross-check of docs/method.md#synthesis (the study prints no γ)"
    out = with_note(
        [
            compare(
                REFERENCE_GAMMA_EQ,
                f"gamma_opt{suffix}",
                REFERENCE_GAMMA_CH4,
                rec.gamma_opt,
                "",
                GAMMA_RTOL,
            )
        ],
        f"LMI γ_opt on the {label}; {ref}",
    )
    if have_slycot():
        rc = compare(
            REFERENCE_GAMMA_EQ,
            f"gamma_opt_riccati{suffix}",
            REFERENCE_GAMMA_CH4,
            rec.riccati_gamma_opt,
            "",
            GAMMA_RTOL,
        )
        out += with_note([rc], f"Riccati (SB10AD, ε-regularised) cross-check on the {label}; {ref}")
    return out


def kt_twice_claims(blocks: LoopBlocks) -> list[Claim]:
    """(4.22), (4.24), (4.25) under the hypothesis that the study's position loop
    counted ``Kt·Gs·Gf`` a second time (suggested by the gain of (4.24)).

    Claims carry the suffix ``_kt_twice`` and a note naming the hypothesis; they
    test the hypothesis, they do not replace the claims of the loop as specified.
    """
    G, k = printed_tf("4.3"), blocks.loop_gain
    hyp = (
        f"HYPOTHESIS: position controller × Kt·Gs·Gf = {k:.5g} (Kt·Gs·Gf counted twice), "
        f"{PRINTED}, (4.13)"
    )
    out: list[Claim] = []
    n0 = nested_loop(G, printed_tf("4.13"), printed_tf("4.21") * k, blocks)
    mc, _ = metric_claims("4.22", n0.position.T, "_kt_twice", hyp + ", (4.21)")
    out += mc
    n = nested_loop(G, printed_tf("4.13"), printed_tf("4.23") * k, blocks)
    tc = tf_claims(
        "4.24", printed_factored("4.24"), n.position.T, hyp + ", (4.23)", CLOSED_LOOP_RTOL
    )
    out += suffixed(_rounding(tc), "_kt_twice")
    mc, _ = metric_claims(
        "4.25", n.position.T, "_kt_twice", hyp + ", (4.23)", printed_T=printed_tf("4.24")
    )
    return out + mc


def chapter4() -> ChapterOutput:
    """All chapter-4 claims, figures' systems and synthesis records.

    The named steps, in the study's order: plants and weights, the implied
    ``Kt`` (4.15), the velocity synthesis (4.10), the velocity loops
    (4.12)-(4.16), the position plant and synthesis (4.17)-(4.20), the position
    loops and the link output (4.21)-(4.25), Fig. 4.20.

    Returns
    -------
    ChapterOutput

    Examples
    --------
    The chapter re-runs its H∞ syntheses, which takes seconds (too slow for a
    doctest):

    >>> out = chapter4()  # doctest: +SKIP
    >>> out.claims[0].eq, len(out.syntheses) > 0  # doctest: +SKIP
    ('4.3', True)
    """
    out = ChapterOutput()
    c = study_constraints()
    ph = physics()
    out.claims += plant_claims()
    out.claims += weight_claims()
    kt, kc = _kt_claim()
    out.claims.append(kc)
    blocks = LoopBlocks(Kt=kt / (LoopBlocks(Kt=1.0).loop_gain), Kt_note="implied by (4.15)")
    lam = LAMBDA_FACTOR * c.omega_c
    W1m = w1mod(ws_weight(c.S0_bound, OMEGA1_V, c.Sp0), 1, lam)
    plants = {"": (printed_tf("4.3"), PRINTED), "_physics_plant": (ph["Gv"], PHYSICS)}
    _velocity_syntheses(out, plants, blocks, W1m, c)
    Tv = _velocity_loops(out, plants, blocks, ph)
    _position_synthesis(out, Tv, c, lam)
    _position_loops(out, plants, blocks, ph)
    out.systems.update(
        {
            "Gv": ph["Gv"],
            "Gv_printed": printed_tf("4.3"),
            "W1mod": W1m,
            "Gpl": ph["Gpl"],
            "Gpl_printed": printed_tf("4.26"),
        }
    )
    out.claims = apply_causes(out.claims)
    return out


def _kt_claim() -> tuple[float, Claim]:
    """``Kt·Gs·Gf`` implied by the printed gains of (4.15), (4.13) and (4.3)."""
    kt = implied_kt()
    kc = compare_printed(printed_claim("4.15", "kt_gs_gf"), kt)
    kc = dataclasses.replace(
        kc,
        status="explained",
        note=f"{kc.note}; explained: kt-unknown (docs/inconsistencies.md#kt-unknown): Kt is "
        "never printed; computed from the printed gains as gain(4.15)/(gain(4.13)·gain(4.3)), "
        "not from physics",
        cause="kt-unknown (docs/inconsistencies.md#kt-unknown): Kt is never printed; it is "
        "computed from the printed gains, not from physics",
    )
    return kt, kc


def _velocity_syntheses(out: ChapterOutput, plants: dict, blocks: LoopBlocks, W1m, c) -> None:
    """The velocity synthesis (4.10) re-run on the printed and the physics plant."""
    for suffix, (G, label) in plants.items():
        Gk = control.series(control.ss(G), control.ss([], [], [], [[blocks.loop_gain]]))
        Gf = reduced_factored(Gk)
        Gmin = Gf.zpk.to_ss()
        cl, rec = run_synthesis(
            "4.10",
            Gmin,
            W1m,
            [("1/Tp0 (W2mod of (4.9))", 1 / c.Tp0)],
            f"{label} × Kt·Gs·Gf = {blocks.loop_gain:.5g}",
            printed_factored("4.10"),
            Gf,
        )
        out.claims += suffixed(cl, suffix)
        out.syntheses.append(rec)
        if rec.ok:
            out.claims += _gamma_claims(rec, suffix, label)


def _velocity_loops(out: ChapterOutput, plants: dict, blocks: LoopBlocks, ph: dict) -> dict:
    """The printed (4.13) around both plants: (4.12), (4.14)-(4.16); returns the ``T_v``."""
    pph = to_zpk(ph["Gv"]).poles
    kz = printed_factored("4.13").zpk.zeros
    pz = min(pph, key=abs).real
    czero = min(kz, key=lambda z: abs(z - pz)).real
    mismatch = (
        f"the printed controller zero at {czero:.4g} (the printed plant pole) no longer cancels "
        f"the physical plant pole at {pz:.4g}"
    )
    Tv = {}
    for suffix, (G, label) in plants.items():
        expl = ("4.3-real-pole", mismatch) if suffix else None
        v0 = velocity_loop(G, printed_tf("4.13") * (1.0 / load_chapter(4).kc["4.13"]), blocks)
        mc, _ = metric_claims(
            "4.12", v0.T, suffix, label + "; (4.13)/Kc, Kc = 1.2", explanation=expl
        )
        out.claims += mc
        v = velocity_loop(G, printed_tf("4.13"), blocks)
        note = f"printed (4.13) on the {label}, Kt·Gs·Gf = {blocks.loop_gain:.5g}"
        for eq in ("4.15", "4.14"):
            sysx = v.L if eq == "4.15" else v.T
            tc = _rounding(tf_claims(eq, printed_factored(eq), sysx, note, CLOSED_LOOP_RTOL))
            if expl:
                tc = explain(tc, *expl)
            out.claims += suffixed(tc, suffix)
        mc, m = metric_claims(
            "4.16", v.T, suffix, label, explanation=expl, printed_T=printed_tf("4.14")
        )
        if not suffix:
            th, tr = short_horizon_metrics(v.T, printed_claim("4.16", "overshoot").value / 100)
            detail = (
                f"measured against the sample at t = {th:.3g} s the same response shows "
                f"ŝ = 2.18 % and tr = {tr:.3g} s"
            )
            mc = explain(
                mc,
                "4.16-short-horizon-overshoot",
                detail,
                only=lambda cl, tr=tr: (
                    cl.quantity == "overshoot" or abs(tr - cl.thesis) <= METRIC_RTOL * cl.thesis
                ),
            )
        out.claims += mc
        Tv[suffix] = v.T
        out.systems[f"velocity_loop{suffix or '_printed'}"] = v

    return Tv


def _position_synthesis(out: ChapterOutput, Tv: dict, c, lam: float) -> None:
    """The position plant (4.17)-(4.18), its weight (4.19) and the synthesis (4.20)."""
    Gpos = control.series(Tv[""], integrator())
    out.claims += _rounding(
        tf_claims(
            "4.17–4.18",
            printed_factored("4.17–4.18"),
            Gpos,
            "T_v/s with (4.13) on the " + PRINTED,
            CLOSED_LOOP_RTOL,
        )
    )
    Gpos_f = reduced_factored(Gpos)
    Gpos_min = Gpos_f.zpk.to_ss()
    W1p = ws_weight(c.S0_bound, OMEGA1_P, c.Sp0)
    out.claims += suffixed(
        tf_claims("4.19", printed_factored("4.19", "W1"), W1p, f"W1 = WS with ω1 = {OMEGA1_P:g}"),
        "_w1",
    )
    z = W2_CORNER_P
    cands = [
        (
            f"pd_weight(1/Tp0, [{z:g}, {z:g}], fast pole {PD_FAST_RATIO * z:g})",
            pd_weight(1 / c.Tp0, [z, z], PD_FAST_RATIO * z),
        ),
        ("1/Tp0 (PD factors dropped)", 1 / c.Tp0),
    ]
    cl, rec = run_synthesis(
        "4.20",
        Gpos_min,
        w1mod(W1p, 1, lam),
        cands,
        f"position plant T_v/s ({PRINTED}, (4.13)); W1mod = W1(4.19)·s/(s+{lam:.4g})",
        printed_factored("4.20"),
        Gpos_f,
    )
    out.claims += cl
    out.syntheses.append(rec)


def _position_loops(out: ChapterOutput, plants: dict, blocks: LoopBlocks, ph: dict) -> None:
    """The printed position loops (4.21)-(4.25) and the link output of Fig. 4.20."""
    out.claims += kt_twice_claims(blocks)
    links = {"": printed_tf("4.26"), "_physics_plant": ph["Gpl"]}
    for suffix, (G, label) in plants.items():
        expl = (
            ("4.3-real-pole", "the velocity loop was designed for the printed plant")
            if suffix
            else None
        )
        n0 = nested_loop(G, printed_tf("4.13"), printed_tf("4.21"), blocks)
        mc, _ = metric_claims("4.22", n0.position.T, suffix, label + "; (4.21)", explanation=expl)
        out.claims += mc
        n = nested_loop(
            G,
            printed_tf("4.13"),
            printed_tf("4.23"),
            blocks,
            Gpl=links[suffix],
            link_scale=ph["p"].Kr,
        )
        note = f"printed (4.23) around T_v/s, (4.13) on the {label}"
        ratio = printed_factored("4.24").gain / reduced_factored(n.position.T).gain
        note += f"; the printed (4.24) gain is {ratio:.5g}× the gain of this loop"
        if abs(ratio - blocks.loop_gain) <= 1e-3 * blocks.loop_gain:
            n2 = nested_loop(G, printed_tf("4.13"), printed_tf("4.23") * ratio, blocks)
            f2 = reduced_factored(n2.position.T)
            big = sorted((-p.real for p in f2.zpk.poles if abs(p) > 1.0), reverse=True)
            note += (
                " = Kt·Gs·Gf: with that factor once more in the loop the closed-loop poles are "
                + ", ".join(f"{-x:.4g}" for x in big)
                + " (the print looks like Kt·Gs·Gf counted twice)"
            )
        tc = _rounding(
            tf_claims("4.24", printed_factored("4.24"), n.position.T, note, CLOSED_LOOP_RTOL)
        )
        if expl:
            tc = explain(tc, *expl)
        out.claims += suffixed(tc, suffix)
        mc, _ = metric_claims(
            "4.25", n.position.T, suffix, note, explanation=expl, printed_T=printed_tf("4.24")
        )
        out.claims += mc
        ml = step_metrics(n.link)
        lnote = (
            f"link angle q·Kr for a unit position step, {label}; settling "
            f"5 % {ml.settling_times[0.05]:.3g} s, 2 % {ml.settling_times[0.02]:.3g} s, "
            f"tr {ml.rise_time:.3g} s"
        )
        pc = printed_claim("Fig. 4.20", "link_settling_time")
        lc = [
            compare(
                pc.eq,
                f"link_settling_time{suffix}",
                pc.value,
                ml.settling_times[0.05],
                pc.unit,
                FIGURE_RTOL,
            )
        ]
        pc = printed_claim("Fig. 4.20", "link_overshoot")
        lc.append(
            compare(
                pc.eq,
                f"link_overshoot{suffix}",
                pc.value,
                100 * ml.overshoot,
                pc.unit,
                0.0,
                atol=OVERSHOOT_ATOL_PCT,
            )
        )
        lc = with_note(lc, lnote + " (value read off a figure by the study)")
        if expl:
            lc = explain(lc, *expl)
        out.claims += lc
        out.systems[f"nested_loop{suffix or '_printed'}"] = n
