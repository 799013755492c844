"""Reproduction of chapter 2: two-mass plant, notch, weights, single-loop design.

Claims: (2.19) and its roots (2.20–2.24) from the four-mass parameters, the
notch (2.25–2.27), the plant with notch (2.28), the example weights
(2.29–2.31) and W1 of (2.33), the synthesis re-run (2.34), the closed loop
(2.37) and metrics (2.38) of the printed controller (2.36), and the design with
the original weights (2.32).

Examples
--------
>>> from flexjoint.study.chapter2 import plant_claims
>>> claims, systems = plant_claims()
>>> {c.status for c in claims if c.eq == "2.19"}
{'reproduced'}
"""

from __future__ import annotations

import functools

import control

from ..analysis.loops import LoopBlocks, velocity_loop
from ..models import load_parameter_set, twomass_ss
from ..shaping.notch import notch_from_pole_pair, resonant_pair, zeta_from_real_poles
from ..shaping.weights import w1mod, ws_omega2, ws_weight, wt_weight
from ..synthesis import pd_weight
from .causes import apply_causes
from .claims import Claim, compare_printed
from .common import (
    CLOSED_LOOP_RTOL,
    ROUNDING_EXPLAINED_RTOL,
    ChapterOutput,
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

__all__ = ["PD_FAST_RATIO", "chapter2", "plant_claims", "physics_plants", "suffixed"]

#: Parameter set of the chapter-2 plant (Table 2.1).
PARAMETER_SET = "benchmark_nominal"
#: λ of W1mod (1.27) as a fraction of ωc: the printed (2.34) has its pole at 0.01 ωc.
LAMBDA_FACTOR = 0.01
#: PD factors put back on W2 (``sderiv``) are kept proper with fast poles this
#: many times above the PD corner (docs/method.md#w1mod).
PD_FAST_RATIO = 20.0
#: Free design choices of the study used as inputs (not results): ω1 of the
#: example weight (2.29–2.30) and of W1 (2.33), ω3 of (2.31), the PD corner of W2 (2.33).
OMEGA1_EXAMPLE = 3e-4
OMEGA1_W1 = 1e-6
OMEGA3_EXAMPLE = 10.0
W2_CORNER = 32.0
PHYSICS = f"physics plant ({PARAMETER_SET}, two-mass reduction, notch from its resonant pair)"
PRINTED = "printed plant (2.28)"


def suffixed(claims: list[Claim], suffix: str) -> list[Claim]:
    """Append ``suffix`` to every claim's quantity (same equation, another plant).

    Parameters
    ----------
    claims : list of Claim
        The claims to relabel.
    suffix : str
        Appended to each ``quantity`` (e.g. ``"_on_printed_plant"``); it must
        keep the quantity snake_case.

    Returns
    -------
    list of Claim
        New claims, in the same order.

    Examples
    --------
    >>> from flexjoint.study.claims import compare
    >>> c = compare("2.37", "gain", 1.0, 1.0, "", 0.0)
    >>> suffixed([c], "_on_printed_plant")[0].quantity
    'gain_on_printed_plant'
    """
    import dataclasses

    return [dataclasses.replace(c, quantity=f"{c.quantity}{suffix}") for c in claims]


@functools.cache
def physics_plants() -> dict[str, control.LTI]:
    """Motor-angle and motor-speed plants of the reduced benchmark model, the
    notch (ζ2 read off the printed (2.27) poles) and the notched plants.

    The notched plants are given as minimal well-conditioned realisations of
    their pole-zero-cancelled form (the notch cancels the resonant pair exactly).

    Cached: every call returns the same dict.

    Returns
    -------
    dict
        ``"G"`` (motor torque -> motor angle, (2.19)), ``"Gv"`` (-> motor
        speed), ``"GN"`` (the notch (2.27)), ``"zeta2"`` (its denominator
        damping), ``"pair"`` (the plant's resonant pole pair), ``"Gp"`` and
        ``"Gpv"`` (the notched plants, (2.28)) and their ``Factored`` forms
        ``"Gp_factored"`` and ``"Gpv_factored"``.

    Examples
    --------
    >>> ph = physics_plants()
    >>> round(ph["pair"].omega_n, 2), round(ph["zeta2"], 3)
    (264.57, 1.0)
    """
    p = load_parameter_set(PARAMETER_SET).reduced()
    G = twomass_ss(p, "angle")
    Gv = twomass_ss(p, "speed")
    pr = resonant_pair(G)
    den = load_chapter(2).factored("2.27").den
    p1, p2 = (-float(f.roots()[0].real) for f in den)
    zeta2, _ = zeta_from_real_poles(p1, p2)
    GN = notch_from_pole_pair(pr.omega_n, pr.zeta, zeta2)
    out = {"G": G, "Gv": Gv, "GN": GN, "zeta2": zeta2, "pair": pr}
    for name, plant in (("Gp", G), ("Gpv", Gv)):
        f = reduced_factored(control.series(control.ss(GN), plant))
        out[name] = f.zpk.to_ss()
        out[name + "_factored"] = f
    return out


def plant_claims() -> tuple[list[Claim], dict[str, control.LTI]]:
    """(2.19)–(2.28) from the four-mass parameters.

    Returns
    -------
    tuple of (list of Claim, dict)
        The claims of (2.19)–(2.28), and the systems for the figures: ``"G"``,
        ``"G_printed"``, ``"GN"``, ``"GN_printed"``.

    Examples
    --------
    >>> claims, systems = plant_claims()
    >>> claims[0].eq, {c.status for c in claims} <= {"reproduced", "explained"}
    ('2.19', True)
    >>> sorted(systems)
    ['G', 'GN', 'GN_printed', 'G_printed']
    """
    ph = physics_plants()
    G = ph["G"]
    claims = tf_claims("2.19", printed_factored("2.19"), G, PHYSICS)
    f = reduced_factored(G)
    zeros, poles = f.zpk.zeros, f.zpk.poles
    zp = next(z for z in zeros if z.imag > 0)
    pp = next(p for p in poles if p.imag > 0)
    reals = sorted((p.real for p in poles if abs(p.imag) == 0 and abs(p) > 1e-9), key=abs)
    origin = min(poles, key=abs)
    vals = {
        "zero_pair_real": zp.real,
        "zero_pair_imag": zp.imag,
        "pole_real_1": reals[0],
        "pole_pair_real": pp.real,
        "pole_pair_imag": pp.imag,
        "zeta": ph["pair"].zeta,
        "omega_n": ph["pair"].omega_n,
    }
    for q, v in vals.items():
        claims.append(printed4(printed_claim("2.20–2.24", q), float(v)))
    claims.append(
        printed4(printed_claim("2.20–2.24", "pole_origin"), float(origin.real), atol=1e-8)
    )
    # notch (2.25)-(2.27)
    pr = ph["pair"]
    claims.append(printed4(printed_claim("2.25–2.26", "notch_omega_n"), pr.omega_n))
    claims.append(printed4(printed_claim("2.25–2.26", "notch_zeta1"), pr.zeta))
    z2 = compare_printed(printed_claim("2.25–2.26", "notch_zeta2"), ph["zeta2"])
    claims += explain(
        with_note([z2], "computed: ζ2 implied by the printed (2.27) poles 268.3, 260.9"),
        "2.27-zeta2",
    )
    stated = notch_from_pole_pair(
        pr.omega_n, pr.zeta, printed_claim("2.25–2.26", "notch_zeta2").value
    )
    claims += suffixed(
        explain(
            explain(
                tf_claims(
                    "2.27", printed_factored("2.27"), stated, "notch with the stated ζ2 = 1.001"
                ),
                "2.27-zeta2",
                only=lambda c: c.quantity.startswith("pole"),
            ),
            "printed-rounding",
            "the printed numerator uses ζ1 rounded to 4 digits",
            only=lambda c: c.quantity.startswith("zero_pair"),
        ),
        "_stated_zeta2",
    )
    z1r = float(f"{pr.zeta:.4g}")
    claims += explain(
        tf_claims(
            "2.27",
            printed_factored("2.27"),
            ph["GN"],
            f"notch with ζ2 = {ph['zeta2']:.6g} (implied by (2.27))",
        ),
        "printed-rounding",
        f"the printed numerator uses ζ1 rounded to {z1r:g}: "
        f"2·{z1r:g}·ωn = {2 * z1r * pr.omega_n:.4g}",
        only=lambda c: c.quantity.startswith("zero_pair"),
    )
    claims += tf_claims("2.28", printed_factored("2.28"), ph["Gp"], PHYSICS + ", Gp = G·GN")
    systems = {
        "G": G,
        "G_printed": printed_tf("2.19"),
        "GN": ph["GN"],
        "GN_printed": printed_tf("2.27"),
    }
    return claims, systems


def weight_claims() -> list[Claim]:
    """Spec-derived weights (2.29)–(2.31) and W1 of (2.33)."""
    c = study_constraints()
    a = c.S0_bound
    claims = [
        with_note(
            [compare_printed(printed_claim("2.29–2.30", "ws_a"), a)],
            "a = S*(0) bound from the ramp spec",
        )[0]
    ]
    w2 = ws_omega2(a, OMEGA1_EXAMPLE, c.Sp0)
    claims += with_note(
        [compare_printed(printed_claim("2.29–2.30", "ws_omega_2"), w2)],
        f"ω2 = sqrt(ω1 Sp0 / a) with the study's free choice ω1 = {OMEGA1_EXAMPLE:g}",
    )
    WS = ws_weight(a, OMEGA1_EXAMPLE, c.Sp0)
    claims += tf_claims("2.29–2.30", printed_factored("2.29–2.30"), 1 / WS, "WS⁻¹ from the specs")
    WT_inv = control.tf([1.0], wt_weight(OMEGA3_EXAMPLE, c.Tp0).num[0][0])
    claims += tf_claims(
        "2.31", printed_factored("2.31"), WT_inv, f"WT⁻¹ with ω3 = {OMEGA3_EXAMPLE:g}"
    )
    W1 = ws_weight(a, OMEGA1_W1, c.Sp0)
    claims += suffixed(
        tf_claims("2.33", printed_factored("2.33", "W1"), W1, f"W1 = WS with ω1 = {OMEGA1_W1:g}"),
        "_w1",
    )
    return claims


def synthesis_runs() -> tuple[list[Claim], list, dict]:
    """(2.34) re-run, and the design with the original weights WS, WT (2.32)."""
    c = study_constraints()
    ph = physics_plants()
    Gp, Gpf = ph["Gp"], ph["Gp_factored"]
    lam = LAMBDA_FACTOR * c.omega_c
    W1 = w1mod(ws_weight(c.S0_bound, OMEGA1_W1, c.Sp0), 1, lam)
    cands = [
        (
            f"pd_weight(1/Tp0, [{W2_CORNER:g}, {W2_CORNER:g}], "
            f"fast pole {PD_FAST_RATIO * W2_CORNER:g})",
            pd_weight(1 / c.Tp0, [W2_CORNER, W2_CORNER], PD_FAST_RATIO * W2_CORNER),
        ),
        ("1/Tp0 (W2mod of (1.28), PD factors dropped)", 1 / c.Tp0),
    ]
    claims, rec = run_synthesis(
        "2.34",
        Gp,
        W1,
        cands,
        PHYSICS + f"; W1mod = W1(2.33)·s/(s+{lam:.4g})",
        printed_factored("2.34"),
        Gpf,
    )
    recs = [rec]
    systems: dict = {}
    # (2.32): original weights WS (ω1 = 3e-4) and WT (ω3 = 10)
    W1o = w1mod(ws_weight(c.S0_bound, OMEGA1_EXAMPLE, c.Sp0), 1, lam)
    cands_o = [
        (
            f"WT as pd_weight(1/Tp0, [{OMEGA3_EXAMPLE:g}, {OMEGA3_EXAMPLE:g}], fast pole "
            f"{PD_FAST_RATIO * OMEGA3_EXAMPLE:g})",
            pd_weight(1 / c.Tp0, [OMEGA3_EXAMPLE] * 2, PD_FAST_RATIO * OMEGA3_EXAMPLE),
        ),
        ("1/Tp0 (WT's PD factors dropped)", 1 / c.Tp0),
    ]
    cl_o, rec_o = run_synthesis(
        "2.32",
        Gp,
        W1o,
        cands_o,
        PHYSICS + f"; W1 = WS(2.29–2.30)·s/(s+{lam:.4g})",
        None,
        Gpf,
    )
    claims += cl_o
    recs.append(rec_o)
    if rec_o.ok:
        loop = velocity_loop(Gp, rec_o.controller, LoopBlocks(Kt=1.0, Gs=1.0))
        mc, _ = metric_claims(
            "2.32",
            loop.T,
            "",
            PHYSICS + f"; controller: raw solver output, W2 = {rec_o.weights}, "
            "no post-processing (the study does not print this controller)",
        )
        claims += mc
        systems["T_original_weights"] = loop.T
    return claims, recs, systems


def closed_loop_claims() -> tuple[list[Claim], dict]:
    """(2.36) in a unity-feedback loop with the physics and the printed plant."""
    ph = physics_plants()
    Gc = printed_tf("2.36")
    blocks = LoopBlocks(Kt=1.0, Gs=1.0)
    claims: list[Claim] = []
    systems: dict = {}
    k34, k36 = printed_factored("2.34").gain, printed_factored("2.36").gain
    kc = compare_printed(printed_claim("2.35", "kc"), k36 / k34)
    claims += explain(
        with_note(
            [kc], "ratio of the printed gains (2.36)/(2.34) (a consistency check of the print)"
        ),
        "2.36-quadratic-shift",
    )
    for plant, label, suffix in (
        (ph["Gp"], PHYSICS, ""),
        (printed_tf("2.28"), PRINTED, "_on_printed_plant"),
    ):
        loop = velocity_loop(plant, Gc, blocks)
        note = f"closed loop of the printed (2.36) on the {label}, formed in state space"
        tc = tf_claims("2.37", printed_factored("2.37"), loop.T, note, CLOSED_LOOP_RTOL)
        tc = explain(
            tc,
            "printed-rounding",
            "controller printed to 4–5 digits",
            max_rel_diff=ROUNDING_EXPLAINED_RTOL,
        )
        claims += suffixed(tc, suffix)
        mc, _ = metric_claims("2.38", loop.T, suffix, label, printed_T=printed_tf("2.37"))
        claims += mc
        systems[f"loop{suffix or '_physics'}"] = loop
    return claims, systems


def chapter2() -> ChapterOutput:
    """All chapter-2 claims, figures' systems and synthesis records.

    Returns
    -------
    ChapterOutput

    Examples
    --------
    The chapter re-runs its H∞ syntheses, which takes seconds (too slow for a
    doctest):

    >>> out = chapter2()  # doctest: +SKIP
    >>> out.claims[0].eq, "Gp" in out.systems, len(out.syntheses)  # doctest: +SKIP
    ('2.19', True, 2)
    """
    out = ChapterOutput()
    cl, sy = plant_claims()
    out.claims += cl
    out.systems.update(sy)
    out.claims += weight_claims()
    cl, recs, sy = synthesis_runs()
    out.claims += cl
    out.syntheses += recs
    out.systems.update(sy)
    cl, sy = closed_loop_claims()
    out.claims += cl
    out.systems.update(sy)
    out.systems["Gp"] = physics_plants()["Gp"]
    out.systems["Gp_printed"] = printed_tf("2.28")
    out.claims = apply_causes(out.claims)
    return out
