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
import functools
import math
import time
from typing import Any

import control
import numpy as np
import scipy.optimize as opt

from ..analysis.loops import LoopBlocks, integrator, nested_loop, velocity_loop
from ..analysis.metrics import step_metrics
from ..analysis.reduction import real_root_replacement
from ..errors import FlexjointError
from ..factored import Factored
from ..lti import to_zpk
from ..models import load_parameter_set, motorlink_ss
from ..shaping.weights import w1mod, ws_weight
from ..synthesis import mixsyn, pd_weight
from ..synthesis.simplify import remove_low_frequency_pairs
from .chapter2 import PD_FAST_RATIO, suffixed
from .claims import Claim, compare, compare_printed
from .common import (
    CLOSED_LOOP_RTOL,
    FOUR_DIGITS_RTOL,
    OVERSHOOT_ATOL_PCT,
    ChapterOutput,
    SynthesisRecord,
    explain,
    reduced_factored,
    study_constraints,
    tf_claims,
    with_note,
)
from .printed import load_chapter, printed_claim, printed_factored, printed_tf

__all__ = [
    "INERTIAS",
    "chapter6",
    "plant_claims",
    "print_consistent_fm",
    "printed_structure",
    "report_section",
]

PARAMETER_SET = "comau_axis1"
#: ``(tag, plant eq, controller eq, Jl key of [parameters])`` of the three poses.
INERTIAS = (
    ("jlmin", "6.7", "6.2", "Jl_min"),
    ("jlmed", "6.8", "6.3", "Jl_med"),
    ("jlmax", "6.9", "6.4", "Jl_max"),
)
#: ``Kt·Gs·Gf`` implied by the printed gains of chapter 4 (docs/inconsistencies.md#kt-unknown).
KT_IMPLIED = 1.0536
#: A printed controller root "is" a plant root (divided out as ``Gp⁻¹``) within 4 printed digits.
INVERSE_RTOL = FOUR_DIGITS_RTOL
#: ω1 of W1 (6.10) (a design choice of the study, the same weight as (2.33)).
OMEGA1_W1 = 1e-6
#: PD corner of W2 (6.10).
W2_CORNER = 85.0
#: Fast poles of the PD weight W2 at this multiple of the PD corner (a design
#: choice: with chapters 2 and 4's 20x the central solution has a right-half-plane
#: zero and γ_opt = 1.44 on Gp,app(1); at 100x γ_opt = 1/Tp0).
W2_FAST_RATIO = 100.0
#: λ of W1mod for the position synthesis: 0.1 ωc as in chapters 4-5
#: (docs/inconsistencies.md#lambda-fraction).
LAMBDA_FACTOR = 0.1
#: Post-processing of the position solver output: real pole-zero pairs below
#: this (rad/s) are removed (as flexjoint's schedule does, its
#: ``position_remove_pairs_below``), the root-locus gain kept.
REMOVE_PAIRS_BELOW = 1.0
#: Kc search of the position controller: log-spaced bracket and points of each grid.
KC_BRACKET = (1.0, 1e3)
KC_GRID = 60


def _params():
    return load_parameter_set(PARAMETER_SET)


def _jl(key: str) -> float:
    return float(load_chapter(6).parameters[key])


@functools.cache
def print_consistent_fm() -> float:
    """Motor friction for which the physics plant at Jl,med has the printed real pole of (6.8).

    Examples
    --------
    >>> round(print_consistent_fm(), 5)
    0.00996
    """
    p = dataclasses.replace(_params(), Jl=_jl("Jl_med"))
    target = float(min(printed_factored("6.8").zpk.poles, key=abs).real)

    def miss(fm: float) -> float:
        poles = to_zpk(motorlink_ss(dataclasses.replace(p, fm=fm), "qm_dot")).poles
        return float(min(poles, key=abs).real) - target

    return float(opt.brentq(miss, 1e-5, 0.1, xtol=1e-12))


def _plant(Jl: float, fm: float | None = None) -> control.StateSpace:
    p = dataclasses.replace(_params(), Jl=Jl)
    if fm is not None:
        p = dataclasses.replace(p, fm=fm)
    return motorlink_ss(p, "qm_dot")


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


def _flexjoint_designs(fm: float | None = None) -> tuple[Any, list]:
    """flexjoint's velocity designs (default config) at the three poses and their form.

    The first two steps of :func:`flexjoint.schedule.design.design_schedule`
    (the design job's velocity loop at each inertia, then
    :func:`~flexjoint.schedule.standard_form.fit_standard_form`); the position
    step is not needed here. ``fm`` replaces the motor friction of the config.
    """
    from ..design.config import default_config
    from ..design.job import design_velocity
    from ..schedule.standard_form import fit_standard_form

    cfg = default_config()
    base = cfg.params if fm is None else dataclasses.replace(cfg.params, fm=fm)
    pts, pairs = [], []
    for _, _, _, key in INERTIAS:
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
        f"designs with the print-consistent fm = {print_consistent_fm():.6g} give the zero "
        f"{form_fm.zeros[0]:.6g} (the zero does not follow the plant's real pole)"
    )
    zq = compare_printed(printed_claim("6.6", "z_fix"), form.zeros[0])
    zq = dataclasses.replace(zq, quantity="z_fix_flexjoint")
    zdet = (
        f"flexjoint's zero {form.zeros[0]:.6g} is set by its weights, not by the plant: "
        "(6.6) is a design's structure, and the study prints no chapter-6 velocity weights; "
        "chapter 4's (4.13), with the weights of this config, has its zero at -0.8279 "
        "(docs/inconsistencies.md#6.6-fixed-zero)"
    )
    out = with_note([zq], note + "; " + zdet)
    poles = sorted(form.poles, key=lambda x: -abs(x))
    for q, val in (("p1_fix", poles[0]), ("p2_fix", poles[1])):
        c = compare_printed(printed_claim("6.6", q), val)
        out += with_note([dataclasses.replace(c, quantity=f"{q}_flexjoint")], note)
    for (_tag, _, ceq, _), K in zip(INERTIAS, g, strict=True):
        pf = printed_factored(ceq)
        c = compare(ceq, "gain_flexjoint", pf.gain, float(K / plant_gain), "", pf.gain_rtol)
        out += with_note(
            [c],
            note + f"; controller gain K/plant gain ({plant_gain:.5g}); a different design "
            "(other weights and Kc, docs/inconsistencies.md#6.6-fixed-zero), so the gain "
            "differs; both are constant over Jl to "
            f"{max(spread, 0.0):.1e} (flexjoint) and 0.27 % (print)",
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


def _blocks() -> LoopBlocks:
    return LoopBlocks(
        Kt=KT_IMPLIED, Kt_note="implied by (4.15) (docs/inconsistencies.md#kt-unknown)"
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
    out += suffixed(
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
    out += suffixed(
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


def _kc_search(K, G, Kv) -> float:
    """The largest Kc with the nested loop stable and its overshoot <= the
    reproduction's 0.05 % for a printed 0 % (the study's rule for Kc, e.g. (4.23)).

    The position open loop ``L_p`` (Kc = 1) is built once; ``T_p(Kc)`` is its
    unity feedback with ``Kc L_p``, evaluated on a log grid of
    :data:`KC_GRID` points over :data:`KC_BRACKET` and then on a finer grid
    between the last passing and the first failing point, with the exact
    batched step metrics of :func:`flexjoint.robustness.modal.batch_step_metrics`.
    The result is re-checked with :func:`~flexjoint.analysis.metrics.step_metrics`
    by the caller (the verification claims). NaN if even the smallest Kc fails.
    """
    from ..robustness.modal import batch_step_metrics

    L = control.ss(nested_loop(G, Kv, K.to_ss(), _blocks()).position.L)
    A, B, C = (np.asarray(m, dtype=float) for m in (L.A, L.B, L.C))
    if np.any(np.asarray(L.D) != 0.0):
        raise FlexjointError("chapter 6 Kc search: the position open loop must be strictly proper")

    def passing(kcs: np.ndarray) -> np.ndarray:
        As = A[None, :, :] - kcs[:, None, None] * (B @ C)[None, :, :]
        stable = np.array([np.all(np.linalg.eigvals(a).real < 0) for a in As])
        ok = np.zeros(kcs.size, dtype=bool)
        if stable.any():
            m = batch_step_metrics(
                As[stable], kcs[stable, None] * B[:, 0][None, :], C[0], settling_bands=(0.05,)
            )
            ok[stable] = 100.0 * np.nan_to_num(m.overshoot, nan=np.inf) <= OVERSHOOT_ATOL_PCT
        return ok

    lo, hi = (math.log10(x) for x in KC_BRACKET)
    for _ in range(2):
        grid = np.logspace(lo, hi, KC_GRID)
        ok = passing(grid)
        if not ok[0]:
            return math.nan
        bad = np.nonzero(~ok)[0]
        if bad.size == 0:
            return float(grid[-1])
        j = int(bad[0])
        lo, hi = math.log10(grid[j - 1]), math.log10(grid[j])
    return float(10.0**lo)


def _synthesise(Gred: control.StateSpace, lmi: bool) -> tuple[Any, str, float, list[str]]:
    """The (6.10) synthesis on a reduced position plant: the LMI solver first (when
    ``lmi``), then the central (Riccati-free) one, with the PD fast poles at
    :data:`W2_FAST_RATIO`, then at chapter 2-4's ``PD_FAST_RATIO``, times the PD corner;
    returns ``(result, solver, fast-pole ratio, attempts)``."""
    from ..errors import SynthesisError, VerificationError

    c = study_constraints()
    W1 = w1mod(ws_weight(c.S0_bound, OMEGA1_W1, c.Sp0), 1, LAMBDA_FACTOR * c.omega_c)
    attempts: list[str] = []
    tries = [("lmi", W2_FAST_RATIO)] if lmi else []
    tries += [("central", W2_FAST_RATIO), ("central", PD_FAST_RATIO)]
    for sv, ratio in tries:
        W2 = pd_weight(1 / c.Tp0, [W2_CORNER, W2_CORNER], ratio * W2_CORNER)
        t0 = time.perf_counter()
        try:
            res = mixsyn(Gred, W1, None, W2, solver=sv)
            attempts.append(f"{sv.upper()}, W2 = {_w2_label(ratio)}: γ_opt = {res.gamma_opt:.6g}")
            return res, sv, ratio, attempts
        except (SynthesisError, VerificationError) as exc:
            attempts.append(
                f"{sv.upper()}, W2 = {_w2_label(ratio)} failed after "
                f"{time.perf_counter() - t0:.2g} s: {str(exc)[:140]}"
            )
    return None, "none", math.nan, attempts


def _w2_label(ratio: float = W2_FAST_RATIO) -> str:
    return f"pd_weight(1/Tp0, [{W2_CORNER:g}, {W2_CORNER:g}], fast pole {ratio * W2_CORNER:g})"


def _position_design(
    reduced: dict[str, Any], rr: dict[str, Any]
) -> tuple[list[Claim], list[SynthesisRecord], dict]:
    """One position controller per pose, designed with (6.10) on the reduced plant
    Gp,app(i) and verified on the original plants (printed and physics)."""
    lam = LAMBDA_FACTOR * study_constraints().omega_c
    targets = load_chapter(6).extra["targets"]
    tr_max = float(targets["rise_time_max"])
    out: list[Claim] = []
    recs: list[SynthesisRecord] = []
    info: dict[str, Any] = {"attempts": [], "rows": [], "K": {}, "kc": {}}
    for i, (tag, eq, ceq, key) in enumerate(INERTIAS):
        Jl = _jl(key)
        red, rlabel = reduced[tag]
        res, solver, ratio, attempts = _synthesise(red.reduced, lmi=i == 0)
        info["attempts"].append(f"{tag}: " + " | ".join(attempts))
        plant_label = (
            f"{rlabel} (||Gp - Gp,app||inf = {red.hinf_error:.3g}); W1mod = W1(6.10)·s/"
            f"(s+{lam:.4g})"
        )
        if res is None:
            recs.append(
                SynthesisRecord(
                    "6.10", plant_label, _w2_label(), "none", False, attempts=tuple(attempts)
                )
            )
            cl = compare("6.10", f"position_synthesis_ok_{tag}", 1.0, 0.0, "", 0.0)
            out += with_note([cl], " | ".join(attempts))
            continue
        K1 = remove_low_frequency_pairs(reduced_factored(res.controller).zpk, REMOVE_PAIRS_BELOW)
        kc = _kc_search(K1, printed_tf(eq), rr[tag].reduced)
        info["K"][tag], info["kc"][tag] = K1, kc
        recs.append(
            SynthesisRecord(
                eq="6.10",
                plant=plant_label,
                weights=_w2_label(ratio),
                solver=solver,
                ok=True,
                gamma_opt=float(res.gamma_opt),
                gamma=float(res.gamma),
                order=int(res.controller.nstates),
                solve_time=float(res.solve_time),
                attempts=tuple(attempts),
                structure=(
                    f"real pole-zero pairs below {REMOVE_PAIRS_BELOW:g} rad/s removed: "
                    f"{K1.describe()}; Kc = {kc:.4g} (largest with overshoot <= "
                    f"{OVERSHOOT_ATOL_PCT:g} % on the original plant)"
                ),
                controller=res.controller,
            )
        )
        design = (
            f"position controller for Jl = {Jl:.6g}: {solver.upper()} synthesis on {rlabel} "
            f"with W2 = {_w2_label(ratio)} "
            f"(||Gp - Gp,app||inf = {red.hinf_error:.3g}, γ_opt = {res.gamma_opt:.5g}), pairs "
            f"below {REMOVE_PAIRS_BELOW:g} rad/s removed, Kc = {kc:.4g} (the largest keeping "
            f"overshoot <= {OVERSHOOT_ATOL_PCT:g} % with the real-root velocity controller on "
            f"the printed plant ({eq}); the study prints no chapter-6 position controller)"
        )
        K = K1.to_ss() * kc
        printed_rows: dict[str, list[Claim]] = {}
        for suffix, G, label in (
            ("", printed_tf(eq), f"printed plant ({eq})"),
            ("_physics", _plant(Jl), f"physics plant, fm = {_params().fm:g}"),
        ):
            for vlabel, Kv, vsuf in (
                ("real-root velocity controller (6.1.1)", rr[tag].reduced, ""),
                (f"printed velocity controller ({ceq})", printed_tf(ceq), "_exact_velocity"),
            ):
                cl, row = _verify(G, Kv, K, tag, suffix, vsuf, tr_max, float(targets["overshoot"]))
                row.update({"Jl": Jl, "plant": label, "velocity controller": vlabel})
                info["rows"].append(row)
                cl = with_note(
                    cl,
                    f"{design}; nested loop on the original {label} at Jl = {Jl:.6g}, "
                    f"{vlabel}: {row['text']}; targets: overshoot ≈ 0, tr <= {tr_max:g} s",
                )
                if suffix == "_physics":
                    # explained only where the loop on the printed plant meets the target
                    ok = {
                        x.quantity.replace(f"{tag}{vsuf}", ""): x.status == "reproduced"
                        for x in printed_rows[vsuf]
                    }
                    cl = explain(
                        cl,
                        "4.3-real-pole",
                        "the velocity controllers cancel the printed real pole, not the "
                        "physics one; the same loop on the printed plant meets this target",
                        only=lambda x, ok=ok, t=f"{tag}{suffix}{vsuf}": ok.get(
                            x.quantity.replace(t, ""), False
                        ),
                    )
                elif suffix == "":
                    printed_rows[vsuf] = cl
                out += cl
    for row in info["rows"]:
        row.pop("text")
    return out, recs, info


def _verify(G, Kv, K, tag, suffix, vsuf, tr_max, os_target) -> tuple[list[Claim], dict]:
    """Stability, overshoot and the rise-time target of one nested loop."""
    n = nested_loop(G, Kv, K, _blocks())
    m = step_metrics(n.position.T) if n.stable else None
    row = {
        "stable": n.stable,
        "overshoot (%)": 100 * m.overshoot if m else math.nan,
        "rise time (s)": m.rise_time if m else math.nan,
    }
    row["text"] = (
        f"overshoot {row['overshoot (%)']:.3g} %, rise time {row['rise time (s)']:.4g} s "
        "(10-90 %, exact response)"
        if m
        else "UNSTABLE"
    )
    q = f"{tag}{suffix}{vsuf}"
    met = float(m is not None and row["rise time (s)"] <= tr_max)
    cl = [
        compare("§6", f"nested_loop_stable_{q}", 1.0, float(n.stable), "", 0.0),
        compare(
            "§6",
            f"overshoot_{q}",
            os_target,
            row["overshoot (%)"],
            "%",
            0.0,
            atol=OVERSHOOT_ATOL_PCT,
        ),
        compare("§6", f"rise_time_within_target_{q}", 1.0, met, "", 0.0),
    ]
    return cl, row


# --------------------------------------------------------------------------- the chapter


def report_section(info: dict[str, Any]) -> list[tuple[str, Any]]:
    """Blocks of the chapter-6 report section (``heading`` / ``paragraph`` / ``table``)."""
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
    """All chapter-6 claims, the report section and the systems of the figures."""
    out = ChapterOutput()
    out.claims += plant_claims()
    s = printed_structure()
    out.claims += _structure_claims(s)
    form, pts = _flexjoint_designs()
    try:
        form_fm, _ = _flexjoint_designs(print_consistent_fm())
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
