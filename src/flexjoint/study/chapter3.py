"""Reproduction of chapter 3: nested velocity/position loops on the two-mass model.

Claims: the speed plant (3.1) and with notch (3.2) from physics, W1 of (3.3)
and (3.12) from the specs, the synthesis re-runs (3.4) and (3.13), the loops of
the printed controllers (3.7) and (3.15): (3.6)–(3.11), (3.16), (3.17).

Examples
--------
>>> from flexjoint.study.chapter3 import velocity_plant_claims
>>> {c.status for c in velocity_plant_claims() if c.eq == "3.1"}
{'reproduced'}
"""

from __future__ import annotations

import control

from ..analysis.loops import LoopBlocks, integrator, position_loop, velocity_loop
from ..analysis.metrics import loop_margins
from ..shaping.weights import w1mod, ws_weight
from ..synthesis import pd_weight
from .causes import apply_causes
from .chapter2 import LAMBDA_FACTOR, PD_FAST_RATIO, PHYSICS, physics_plants, suffixed
from .claims import Claim, compare_printed
from .common import (
    CLOSED_LOOP_RTOL,
    METRIC_RTOL,
    ROUNDING_EXPLAINED_RTOL,
    ChapterOutput,
    explain,
    metric_claims,
    reduced_factored,
    study_constraints,
    tf_claims,
    with_note,
)
from .printed import printed_claim, printed_factored, printed_tf
from .resynthesis import run_synthesis

__all__ = ["chapter3", "velocity_plant_claims"]

#: Free design choices of the study used as inputs: ω1 of W1 (3.3) and (3.12),
#: the PD corners of W2 (3.3) and (3.12).
OMEGA1_V, OMEGA1_P = 3e-4, 1e-5
W2_CORNER_V, W2_CORNER_P = 0.5, 44.0
PHYSICS_V = PHYSICS.replace("physics plant", "physics speed plant")
UNITY = LoopBlocks(Kt=1.0, Gs=1.0)


def velocity_plant_claims() -> list[Claim]:
    """(3.1) and (3.2) from the four-mass parameters.

    Returns
    -------
    list of Claim
        The gain and roots of the speed plant (3.1) and of the notched speed
        plant (3.2) against the print.

    Examples
    --------
    >>> claims = velocity_plant_claims()
    >>> sorted({c.eq for c in claims}), {c.status for c in claims}
    (['3.1', '3.2'], {'reproduced'})
    """
    ph = physics_plants()
    claims = tf_claims("3.1", printed_factored("3.1"), ph["Gv"], PHYSICS_V + ", without notch")
    claims += tf_claims("3.2", printed_factored("3.2"), ph["Gpv"], PHYSICS_V + ", Gp = Gv·GN")
    return claims


def _rounding(claims: list[Claim]) -> list[Claim]:
    return explain(
        claims,
        "printed-rounding",
        "controller printed to 4–5 digits",
        max_rel_diff=ROUNDING_EXPLAINED_RTOL,
    )


def _crossover(eq: str, L: control.LTI, suffix: str, note: str) -> Claim:
    pc = printed_claim(eq, "crossover_frequency")
    wc = loop_margins(L).omega_c
    c = compare_printed(pc, wc, rtol=max(pc.rtol, METRIC_RTOL))
    c = with_note([c], f"{note}; gain crossover of L (flexjoint.analysis.metrics.loop_margins)")[0]
    return suffixed([c], suffix)[0]


def _weights(eq: str, name: str, omega1: float) -> tuple[list[Claim], control.LTI]:
    c = study_constraints()
    W1 = ws_weight(c.S0_bound, omega1, c.Sp0)
    cl = tf_claims(eq, printed_factored(eq, name), W1, f"W1 = WS with ω1 = {omega1:g}")
    return suffixed(cl, "_w1"), W1


def chapter3() -> ChapterOutput:
    """All chapter-3 claims, figures' systems and synthesis records.

    Returns
    -------
    ChapterOutput

    Examples
    --------
    The chapter re-runs its H∞ syntheses, which takes seconds (too slow for a
    doctest):

    >>> out = chapter3()  # doctest: +SKIP
    >>> out.claims[0].eq, len(out.syntheses)  # doctest: +SKIP
    ('3.1', 2)
    """
    out = ChapterOutput()
    c = study_constraints()
    ph = physics_plants()
    out.claims += velocity_plant_claims()
    lam = LAMBDA_FACTOR * c.omega_c

    # velocity synthesis (3.4)
    cl, W1v = _weights("3.3", "W1", OMEGA1_V)
    out.claims += cl
    z = W2_CORNER_V
    cands = [
        (
            f"pd_weight(1/Tp0, [{z:g}, {z:g}], fast pole {PD_FAST_RATIO * z:g})",
            pd_weight(1 / c.Tp0, [z, z], PD_FAST_RATIO * z),
        ),
        ("1/Tp0 (W2mod of (1.28), PD factors dropped)", 1 / c.Tp0),
    ]
    cl, rec = run_synthesis(
        "3.4",
        ph["Gpv"],
        w1mod(W1v, 1, lam),
        cands,
        PHYSICS_V + f"; W1mod = W1(3.3)·s/(s+{lam:.4g})",
        printed_factored("3.4"),
        ph["Gpv_factored"],
    )
    out.claims += cl
    out.syntheses.append(rec)

    # velocity loops of the printed controllers (3.5) and (3.7)
    Tv: dict[str, control.LTI] = {}
    for plant, label, suffix in (
        (ph["Gpv"], PHYSICS_V, ""),
        (printed_tf("3.2"), "printed plant (3.2)", "_on_printed_plant"),
    ):
        loop0 = velocity_loop(plant, printed_tf("3.5"), UNITY)
        out.claims.append(_crossover("3.6", loop0.L, suffix, f"(3.5) on the {label}"))
        loop = velocity_loop(plant, printed_tf("3.7"), UNITY)
        note = f"printed (3.7) on the {label}, loop formed in state space"
        out.claims.append(_crossover("3.7", loop.L, suffix, note))
        out.claims += suffixed(
            _rounding(tf_claims("3.8", printed_factored("3.8"), loop.L, note, CLOSED_LOOP_RTOL)),
            suffix,
        )
        out.claims += suffixed(
            _rounding(tf_claims("3.9", printed_factored("3.9"), loop.T, note, CLOSED_LOOP_RTOL)),
            suffix,
        )
        mc, _ = metric_claims("3.10", loop.T, suffix, label, printed_T=printed_tf("3.9"))
        out.claims += mc
        Tv[suffix] = loop.T
        out.systems[f"velocity_loop{suffix or '_physics'}"] = loop

    # position plant (3.11) = T_v / s from physics
    Gpos = control.series(Tv[""], integrator())
    out.claims += _rounding(
        tf_claims(
            "3.11",
            printed_factored("3.11"),
            Gpos,
            "T_v/s with the printed (3.7) on the " + PHYSICS_V,
            CLOSED_LOOP_RTOL,
        )
    )
    Gpos_f = reduced_factored(Gpos)
    Gpos_min = Gpos_f.zpk.to_ss()

    # position synthesis (3.13)
    cl, W1p = _weights("3.12", "W1", OMEGA1_P)
    out.claims += cl
    z = W2_CORNER_P
    cands = [
        (
            f"pd_weight(1/Tp0, [{z:g}, {z:g}], fast pole {PD_FAST_RATIO * z:g})",
            pd_weight(1 / c.Tp0, [z, z], PD_FAST_RATIO * z),
        ),
        ("1/Tp0 (W2mod of (1.28), PD factors dropped)", 1 / c.Tp0),
    ]
    cl, rec = run_synthesis(
        "3.13",
        Gpos_min,
        w1mod(W1p, 1, lam),
        cands,
        "position plant T_v/s (physics, printed (3.7); pairs within tolerance cancelled)"
        f"; W1mod = W1(3.12)·s/(s+{lam:.4g})",
        printed_factored("3.13"),
        Gpos_f,
    )
    out.claims += cl
    out.syntheses.append(rec)

    # position loops of the printed (3.15)
    for suffix, label in (("", PHYSICS_V), ("_on_printed_plant", "printed plant (3.9)")):
        T_v = Tv[""] if suffix == "" else printed_tf("3.9")
        loop = position_loop(T_v, printed_tf("3.15"))
        note = f"printed (3.15) around T_v/s, T_v with the printed (3.7) on the {label}"
        out.claims += suffixed(
            _rounding(tf_claims("3.16", printed_factored("3.16"), loop.T, note, CLOSED_LOOP_RTOL)),
            suffix,
        )
        mc, _ = metric_claims("3.17", loop.T, suffix, note, printed_T=printed_tf("3.16"))
        out.claims += mc
        out.systems[f"position_loop{suffix or '_physics'}"] = loop
    out.claims = apply_causes(out.claims)
    return out
