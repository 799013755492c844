"""Invariants of a printed H∞ solver output against a re-synthesised controller.

An H∞ (sub)optimal controller is not unique: two solvers, or the same solver
at another relaxation, return controllers whose roots differ while the loop
they make is equally good. The root-by-root comparison of a printed solver
output (e.g. (2.34), (4.10)) with flexjoint's re-synthesis is therefore kept
as information only (status ``info``, :func:`~flexjoint.study.claims.as_info`),
and these invariants are the claims, each decided within a stated tolerance:

* ``gamma_printed_controller`` — ``‖[W1 S; W2 T]‖∞`` of the printed controller
  on the problem flexjoint solved (thesis) against the γ flexjoint's
  controller achieves (computed), within :data:`INVARIANT_GAMMA_RTOL`;
* ``cancellation_mismatch`` — number of plant poles/zeros cancelled by one
  controller and not by the other (thesis 0, exact);
* ``overshoot_loop``, ``rise_time_loop`` — step metrics of the unity-feedback
  loop with the printed controller (thesis) and with flexjoint's (computed),
  within :data:`INVARIANT_METRIC_RTOL` (overshoot also :data:`INVARIANT_OVERSHOOT_ATOL`);
* ``max_abs_diff_s``, ``max_abs_diff_t`` — ``max_ω |S_printed − S| `` and the
  same for ``T`` on :data:`FREQUENCY_GRID` (thesis 0, within
  :data:`INVARIANT_FREQ_ATOL`).

Examples
--------
>>> from flexjoint.study.invariants import INVARIANT_GAMMA_RTOL
>>> INVARIANT_GAMMA_RTOL
0.05
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import control
import numpy as np

from ..analysis.metrics import step_metrics
from ..errors import FlexjointError, InputError
from ..factored import Factored
from ..lti import is_stable
from ..zpk import zpk_ss
from .claims import Claim, compare, with_cause

__all__ = [
    "DEGENERATE_RTOL",
    "FREQUENCY_GRID",
    "INVARIANT_FREQ_ATOL",
    "INVARIANT_GAMMA_RTOL",
    "INVARIANT_METRIC_RTOL",
    "INVARIANT_OVERSHOOT_ATOL",
    "NOT_UNIQUE",
    "ROOTS_ARE_INFO",
    "loop_responses",
    "solver_output_invariants",
]

#: γ of the printed controller against the re-synthesised one: the solvers
#: return sub-optimal controllers at 1.01–1.05 γ_opt (docs/method.md#synthesis).
INVARIANT_GAMMA_RTOL = 0.05
#: Step metrics of the two loops (different controllers of the same problem).
INVARIANT_METRIC_RTOL = 0.05
#: ... and an absolute 0.5 %-point on the overshoot (a printed 0.x % is a shape, not a digit).
INVARIANT_OVERSHOOT_ATOL = 0.5
#: max |ΔS|, max |ΔT| over the grid (|S|, |T| are of order 1 near crossover).
INVARIANT_FREQ_ATOL = 0.05
#: γ_opt within 1 % of the DC bound |W2(0)| marks a degenerate problem (see :func:`_causes`).
DEGENERATE_RTOL = 0.01
#: Inconsistency id (docs/inconsistencies.md) of the non-uniqueness of solver outputs.
NOT_UNIQUE = "solver-output-not-unique"
#: Frequencies (rad/s) of the frequency-response comparison: 1e-3 … 1e5, 601 points.
FREQUENCY_GRID = np.logspace(-3, 5, 601)
#: Cause of the informational root-by-root comparisons.
ROOTS_ARE_INFO = (
    "an H∞ solver output is not unique (any controller with ‖Tzw‖∞ ≤ γ is a solution, and "
    "the print's LMI solver picks one by its own conditioning step), so its roots are "
    "compared for information; the invariants of this equation are the claims"
)


def _ss(K: Factored | control.LTI) -> control.StateSpace:
    if isinstance(K, Factored):
        z = K.zpk
        return zpk_ss(z.gain, z.zeros, z.poles)
    if isinstance(K, control.LTI):
        return control.ss(K)
    raise InputError("controller", f"must be a Factored or an LTI system, got {type(K).__name__}")


def loop_responses(G: control.LTI, K: Factored | control.LTI) -> dict[str, Any]:
    """Unity-feedback loop ``L = G K``: closed loop ``T``, stability, S and T on the grid.

    Parameters
    ----------
    G : control.LTI
        The plant (SISO).
    K : Factored or control.LTI
        The controller (``u = K e``, ``e = r − y``).

    Returns
    -------
    dict
        ``T`` (state space, ``r → y``), ``stable`` (internal stability of the
        realisation), ``S`` and ``T_jw`` (complex arrays on :data:`FREQUENCY_GRID`).

    Examples
    --------
    >>> from flexjoint.zpk import zpk
    >>> r = loop_responses(zpk(1.0, [], [-1.0]), zpk(4.0, [], []))
    >>> bool(r["stable"]), round(float(abs(r["T_jw"][0])), 3)
    (True, 0.8)
    """
    Gs, Ks = control.ss(G), _ss(K)
    L = control.series(Ks, Gs)
    T = control.feedback(L, 1)
    w = FREQUENCY_GRID
    Lj = (
        np.asarray(control.frequency_response(Gs, w).complex).ravel()
        * np.asarray(control.frequency_response(Ks, w).complex).ravel()
    )
    return {"T": T, "stable": bool(is_stable(T)), "S": 1.0 / (1.0 + Lj), "T_jw": Lj / (1.0 + Lj)}


def _gamma(result: Any, K: control.StateSpace) -> float:
    from ..synthesis.verify import verify

    v = verify(result.plant, K, max(float(result.gamma), 1e-12))
    return float(v.hinf_norm) if v.stable else math.inf


def solver_output_invariants(
    eq: str,
    result: Any,
    printed: Factored,
    G: control.LTI,
    cancellation: tuple[int, str],
    note: str,
    dc_bound: float = math.nan,
) -> list[Claim]:
    """The invariant claims of a printed solver output (see the module docstring).

    Parameters
    ----------
    eq : str
        Equation of the printed solver output (e.g. ``"2.34"``).
    result : HinfResult
        flexjoint's synthesis of the same problem (its ``plant`` is the
        generalised plant the printed controller is measured on).
    printed : Factored
        The printed controller.
    G : control.LTI
        The plant of the problem solved (unity-feedback loops are formed with it).
    cancellation : tuple of (int, str)
        Number of plant roots cancelled by one controller and not the other,
        and the sentence that lists them
        (:func:`~flexjoint.study.resynthesis.cancellation_mismatch`).
    note : str
        What was solved; appended to every note.
    dc_bound : float, optional
        ``|W2(0)|``: with integral action ``T(0) = 1``, so ``γ ≥ |W2(0)|``. When
        γ_opt is within :data:`DEGENERATE_RTOL` of it the problem is degenerate
        (the bound is set at DC and leaves the loop free elsewhere), which the
        causes say.

    Returns
    -------
    list of Claim
        ``gamma_printed_controller``, ``cancellation_mismatch``,
        ``overshoot_loop``, ``rise_time_loop``, ``max_abs_diff_s``,
        ``max_abs_diff_t``; a claim that cannot be measured (an unstable loop)
        is ``differs`` with that as its cause.

    Examples
    --------
    Runs an H∞ synthesis and two step responses (seconds; not a doctest):

    >>> claims = solver_output_invariants("2.34", res, printed, G, (0, ""), "")  # doctest: +SKIP
    """
    Kp = _ss(printed)
    Kc = control.ss(result.controller)
    out: list[Claim] = []
    gp = _gamma(result, Kp)
    gc = float(result.gamma)
    gnote = (
        f"‖[W1 S; W2 T]‖∞ of the printed controller on the problem solved (thesis) vs "
        f"the γ flexjoint's controller achieves (γ_opt = {float(result.gamma_opt):.6g})"
    )
    if math.isfinite(gp):
        out.append(_c(eq, "gamma_printed_controller", gp, gc, "", INVARIANT_GAMMA_RTOL, 0.0, gnote))
    else:
        out.append(
            _c(
                eq,
                "printed_controller_stabilises",
                1.0,
                0.0,
                "",
                0.0,
                0.0,
                "thesis 1 = the print presents a stabilising solver output, computed 1/0",
                cause="the printed controller does not stabilise the problem flexjoint solved",
            )
        )
    n_mis, mis_note = cancellation
    out.append(_c(eq, "cancellation_mismatch", 0.0, float(n_mis), "", 0.0, 0.0, mis_note or "none"))
    rp, rc = loop_responses(G, Kp), loop_responses(G, Kc)
    if rp["stable"] and rc["stable"]:
        try:
            mp, mc = step_metrics(rp["T"]), step_metrics(rc["T"])
        except FlexjointError as exc:
            mp = mc = None
            why = f"step metrics failed: {exc}"
        if mp is not None:
            mnote = (
                "unity-feedback loop with the printed controller (thesis) vs with flexjoint's "
                f"(computed); exact responses over {mp.horizon:.3g} s and {mc.horizon:.3g} s"
            )
            out.append(
                _c(
                    eq,
                    "overshoot_loop",
                    100 * mp.overshoot,
                    100 * mc.overshoot,
                    "%",
                    INVARIANT_METRIC_RTOL,
                    INVARIANT_OVERSHOOT_ATOL,
                    mnote,
                )
            )
            out.append(
                _c(
                    eq,
                    "rise_time_loop",
                    mp.rise_time,
                    mc.rise_time,
                    "s",
                    INVARIANT_METRIC_RTOL,
                    0.0,
                    mnote,
                )
            )
    else:
        why = (
            "unstable loop: "
            + ("printed " if not rp["stable"] else "")
            + ("flexjoint's" if not rc["stable"] else "")
        )
        mp = None
    if mp is None:
        for q, unit in (("overshoot_loop", "%"), ("rise_time_loop", "s")):
            out.append(_c(eq, q, 0.0, math.nan, unit, 0.0, 0.0, why, cause=why))
    for q, key in (("max_abs_diff_s", "S"), ("max_abs_diff_t", "T_jw")):
        d = np.abs(rp[key] - rc[key])
        i = int(np.argmax(d))
        fnote = (
            f"max over ω in [1e-3, 1e5] rad/s ({FREQUENCY_GRID.size} points) of the difference "
            f"between the loops with the printed and flexjoint's controller, at ω = "
            f"{FREQUENCY_GRID[i]:.4g} rad/s"
        )
        out.append(_c(eq, q, 0.0, float(d[i]), "", 0.0, INVARIANT_FREQ_ATOL, fnote))
    out = _causes(out, gp, gc, float(result.gamma_opt), dc_bound, n_mis, mis_note, result.solver)
    return [dataclasses.replace(c, note=f"{c.note}; {note}") if note else c for c in out]


def _causes(
    claims: list[Claim],
    gp: float,
    gc: float,
    gopt: float,
    dc: float,
    n_mis: int,
    mis_note: str,
    solver: str,
) -> list[Claim]:
    """Causes of the differing invariants, from the measured γ's and structure."""
    cite = f"{NOT_UNIQUE} (docs/inconsistencies.md#{NOT_UNIQUE})"
    gap = 100.0 * (gp / gopt - 1.0) if math.isfinite(gp) else math.inf
    degenerate = math.isfinite(dc) and gopt <= (1.0 + DEGENERATE_RTOL) * dc
    near = math.isfinite(gp) and gp <= (1.0 + INVARIANT_GAMMA_RTOL) * gc
    if degenerate:
        why = (
            f"{cite}: the problem is degenerate, γ_opt = {gopt:.5g} is within "
            f"{100 * (gopt / dc - 1):.2g} % of the DC bound |W2(0)|·|T(0)| = {dc:.5g}, which "
            "fixes no loop shape away from DC"
        )
    else:
        why = f"{cite}: γ_opt = {gopt:.5g} (DC bound |W2(0)| = {dc:.4g})"
    if near:
        why += (
            f"; both controllers solve it (the printed one reaches {gp:.4g}, flexjoint's "
            f"{solver} one {gc:.4g}), so their loops are two of many solutions"
        )
    else:
        why += (
            f"; the printed controller reaches {gp:.4g} on this problem, {gap:.3g} % above "
            f"γ_opt (flexjoint's {solver} controller {gc:.4g}): it is not a near-optimal "
            "solution of the problem as flexjoint states it (another weight, scaling or a "
            "sub-optimal solver level), so its loop need not match"
        )
    out = []
    for c in claims:
        if c.status == "differs" and not c.cause:
            if c.quantity.startswith("cancellation_mismatch"):
                c = with_cause([c], f"{mis_note}; {why}")[0]  # noqa: PLW2901
            else:
                c = with_cause([c], why)[0]  # noqa: PLW2901
        out.append(c)
    return out


def _c(
    eq: str,
    q: str,
    thesis: float,
    computed: float,
    unit: str,
    rtol: float,
    atol: float,
    note: str,
    *,
    cause: str = "",
) -> Claim:
    c = compare(eq, q, thesis, computed, unit, rtol, atol=atol)
    c = dataclasses.replace(c, note=f"{c.note}; invariant of the solver output: {note}")
    return with_cause([c], cause)[0] if cause else c
