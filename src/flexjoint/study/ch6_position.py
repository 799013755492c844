"""Chapter 6's shared helpers and its position designs (used by :mod:`.chapter6`).

The three poses, the COMAU plant at an inertia, the print-consistent motor
friction (docs/inconsistencies.md#4.3-real-pole), and the position designs
with the weights (6.10): the synthesis on a reduced position plant Gp,app,
the post-processing and the Kc rule of the study, and the verification of the
nested loop on the original plants at the chapter's targets (overshoot ≈ 0,
rise time <= 0.2 s).

Examples
--------
>>> from flexjoint.study.ch6_position import INERTIAS
>>> [t for t, *_ in INERTIAS]
['jlmin', 'jlmed', 'jlmax']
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

from ..analysis.loops import LoopBlocks, nested_loop
from ..analysis.metrics import step_metrics
from ..lti import to_zpk
from ..models import load_parameter_set, motorlink_ss
from ..shaping.weights import w1mod, ws_weight
from ..synthesis import mixsyn, pd_weight
from ..synthesis.simplify import remove_low_frequency_pairs
from .chapter2 import PD_FAST_RATIO
from .claims import Claim, compare
from .common import (
    OVERSHOOT_ATOL_PCT,
    SynthesisRecord,
    explain,
    reduced_factored,
    study_constraints,
    with_note,
)
from .printed import load_chapter, printed_factored, printed_tf

__all__ = ["INERTIAS", "KT_IMPLIED", "PARAMETER_SET", "print_consistent_fm"]

PARAMETER_SET = "comau_axis1"
#: ``(tag, plant eq, controller eq, Jl key of [parameters])`` of the three poses.
INERTIAS = (
    ("jlmin", "6.7", "6.2", "Jl_min"),
    ("jlmed", "6.8", "6.3", "Jl_med"),
    ("jlmax", "6.9", "6.4", "Jl_max"),
)
#: ``Kt·Gs·Gf`` implied by the printed gains of chapter 4 (docs/inconsistencies.md#kt-unknown).
KT_IMPLIED = 1.0536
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
#: Kc search of the position controller: bracket and bisection steps in log Kc
#: (precision 50^(1/256), 1.5 %).
KC_BRACKET = (10.0, 500.0)
KC_STEPS = 8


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


def _blocks() -> LoopBlocks:
    return LoopBlocks(
        Kt=KT_IMPLIED, Kt_note="implied by (4.15) (docs/inconsistencies.md#kt-unknown)"
    )


def _kc_search(K, G, Kv) -> float:
    """The largest Kc with the nested loop stable and its overshoot <= the
    reproduction's 0.05 % for a printed 0 % (the study's rule for Kc, e.g. (4.23)).

    Bisection in ``log Kc`` over :data:`KC_BRACKET` (:data:`KC_STEPS` steps, the
    position open loop ``L_p`` at Kc = 1 built once, ``T_p(Kc)`` its unity
    feedback with ``Kc L_p``), judged with the exact step metrics of
    :func:`~flexjoint.analysis.metrics.step_metrics`. NaN if the smallest Kc fails.
    """
    L = control.ss(nested_loop(G, Kv, K.to_ss(), _blocks()).position.L)

    def passing(kc: float) -> bool:
        T = control.feedback(L * kc, 1)
        if not np.all(np.linalg.eigvals(np.asarray(T.A)).real < 0):
            return False
        return 100.0 * step_metrics(T).overshoot <= OVERSHOOT_ATOL_PCT

    lo, hi = (math.log(x) for x in KC_BRACKET)
    if not passing(math.exp(lo)):
        return math.nan
    if passing(math.exp(hi)):
        return float(math.exp(hi))
    for _ in range(KC_STEPS):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if passing(math.exp(mid)) else (lo, mid)
    return float(math.exp(lo))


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
        if not math.isfinite(kc) and solver == "lmi":
            # the rule for Kc fails already at the bracket's smallest gain: the
            # next solver of the list designs this pose
            attempts.append(
                f"LMI controller: no Kc in {KC_BRACKET} keeps the nested loop stable with "
                f"overshoot <= {OVERSHOOT_ATOL_PCT:g} %; the central solver next"
            )
            res, solver, ratio, more = _synthesise(red.reduced, lmi=False)
            attempts += more
            info["attempts"][-1] = f"{tag}: " + " | ".join(attempts)
            if res is not None:
                K1 = remove_low_frequency_pairs(
                    reduced_factored(res.controller).zpk, REMOVE_PAIRS_BELOW
                )
                kc = _kc_search(K1, printed_tf(eq), rr[tag].reduced)
        if res is None or not math.isfinite(kc):
            why = "no synthesis succeeded" if res is None else "no Kc meets the rule"
            recs.append(
                SynthesisRecord(
                    "6.10", plant_label, _w2_label(), "none", False, attempts=tuple(attempts)
                )
            )
            cl = compare("6.10", f"position_synthesis_ok_{tag}", 1.0, 0.0, "", 0.0)
            out += with_note([cl], f"{why}: " + " | ".join(attempts))
            continue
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
                if vsuf == "_exact_velocity":
                    cl = explain(
                        cl,
                        "6.1.1-exact-velocity",
                        "the position controller was designed on the loop with the real-root "
                        "velocity controller (6.1.1), as the study's are; with the exact printed "
                        "velocity controller the loop is slower at this inertia",
                        only=lambda x: x.quantity.startswith("rise_time_within_target"),
                    )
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
