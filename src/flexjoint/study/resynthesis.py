"""Re-running the study's H∞ syntheses and comparing them with the printed solver outputs.

:func:`run_synthesis` solves the study's mixed-sensitivity problem (LMI first,
the study's method; then the Slycot-free central Riccati solver; then SB10AD
with Slycot), records every attempt, and compares the controller with the
printed solver output: its *invariants* are the claims
(:mod:`.invariants`), the root-by-root comparison is information (status
``info``), because H∞ controllers are not unique.

Examples
--------
>>> from flexjoint.study.resynthesis import SOLVER_ORDER
>>> SOLVER_ORDER
('lmi', 'central')
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np

from ..factored import Factored
from .claims import Claim, as_info, compare, compare_tf
from .common import (
    INTEGRATOR_SHIFT,
    STRUCTURE_RTOL,
    SynthesisRecord,
    _cancelled,
    _fmt_roots,
    reduced_factored,
    structure_note,
    with_note,
)
from .invariants import ROOTS_ARE_INFO, solver_output_invariants

__all__ = ["SOLVER_ORDER", "cancellation_mismatch", "run_synthesis"]

#: Solvers tried in order (Riccati SB10AD is appended when Slycot is installed).
#: The central solver is the Slycot-free fallback when the LMI fails.
SOLVER_ORDER = ("lmi", "central")


def _shift_integrators(G: control.LTI, eps: float) -> control.StateSpace | None:
    """``G`` with its poles at the origin moved to ``-eps`` (None if it has none)."""
    from ..lti import zpk_ss

    f = reduced_factored(G)
    poles = f.zpk.poles
    if not np.any(np.abs(poles) <= 1e-9):
        return None
    return zpk_ss(f.gain, f.zpk.zeros, [p if abs(p) > 1e-9 else -eps for p in poles])


def cancellation_mismatch(
    computed: Factored, printed: Factored, plant: Factored, rtol: float = STRUCTURE_RTOL
) -> tuple[int, str]:
    """Plant roots cancelled by one controller and not by the other.

    Parameters
    ----------
    computed, printed : Factored
        The two controllers.
    plant : Factored
        The plant they were designed for.
    rtol : float, default :data:`~flexjoint.study.common.STRUCTURE_RTOL`
        Relative distance at which a controller root cancels a plant root.

    Returns
    -------
    tuple of (int, str)
        The count (a complex pair counts once) and a sentence listing them.

    Examples
    --------
    >>> from flexjoint.factored import parse_factored
    >>> G = parse_factored("1 (s+2) / ((s+1)(s+3))")
    >>> cancellation_mismatch(parse_factored("5 (s+1) / (s (s+2))"),
    ...                       parse_factored("5 (s+3) / (s (s+2))"), G)
    (2, "cancelled by the printed controller only: [-3]; by flexjoint's only: [-1]")
    """
    gz, gp = plant.zpk.zeros, plant.zpk.poles
    only_p: list[complex] = []
    only_c: list[complex] = []
    for roots, ck, pk in (
        (gp, computed.zpk.zeros, printed.zpk.zeros),
        (gz, computed.zpk.poles, printed.zpk.poles),
    ):
        c = _cancelled(roots, ck, rtol)
        p = _cancelled(roots, pk, rtol)
        only_p += [r for r in p if not _cancelled([r], c, rtol)]
        only_c += [r for r in c if not _cancelled([r], p, rtol)]
    n = len(only_p) + len(only_c)
    text = (
        f"cancelled by the printed controller only: {_fmt_roots(only_p)}; "
        f"by flexjoint's only: {_fmt_roots(only_c)}"
    )
    return n, text


def _dc_bound(W2: Any) -> float:
    """``|W2(0)|``: with integral action ``T(0) = 1``, a lower bound on γ."""
    if isinstance(W2, control.LTI):
        return abs(complex(np.squeeze(control.ss(W2).dcgain())))
    return abs(float(W2))


def _solve(G, W1, W2, solver):
    from ..synthesis import mixsyn

    return mixsyn(G, W1, None, W2, solver=solver)


def run_synthesis(
    eq: str,
    G: control.LTI,
    W1: control.LTI,
    W2_candidates: Sequence[tuple[str, Any]],
    plant_label: str,
    printed: Factored | None,
    plant: Factored,
    *,
    riccati: bool = True,
) -> tuple[list[Claim], SynthesisRecord]:
    """Re-run a synthesis of the study and compare the controller with the printed one.

    Attempts, in order, every one recorded: for each ``(label, W2)`` in turn
    (the study's weight first, a simplified one after), the LMI solver (the
    study's method), then the central (Slycot-free Riccati) solver, then SB10AD
    with Slycot (:data:`SOLVER_ORDER`), each on the plant and — for a plant
    with an integrator — on the plant with the integrator moved to
    ``−``:data:`INTEGRATOR_SHIFT` (the study's solver outputs show such slow
    poles, e.g. ``s + 4.28·10⁻⁵`` in (4.20)). With ``riccati`` (default),
    cross-checks are run on the problem that was solved: ``"lmi-central"`` (LMI γ,
    central controller, no
    Slycot; claims with suffix ``_lmi_central``) and, with Slycot, the Riccati
    solver (suffix ``_riccati``); their controllers are compared as well.

    The claims are the invariants of the printed solver output
    (:func:`~flexjoint.study.invariants.solver_output_invariants`: γ of the
    printed controller on the problem solved, the cancellation structure, the
    closed-loop step metrics and frequency responses). H∞ controllers are not
    unique, so the gain and roots compared by
    :func:`~flexjoint.study.claims.compare_tf` are kept with status ``info``;
    the note of each says what was solved and how the structure compares
    (:func:`structure_note`).

    Parameters
    ----------
    eq : str
        Equation of the printed controller (claims carry this label).
    G : control.LTI
        The synthesis plant (e.g. the notched motor plant ``Gp`` of (2.28)).
    W1 : control.LTI
        Weight on the sensitivity ``S`` (the study's ``W1`` or ``W1mod``).
    W2_candidates : sequence of (str, object)
        ``(label, W2)`` pairs tried in order; ``W2`` weights the complementary
        sensitivity ``T`` (a scalar or an LTI).
    plant_label : str
        What ``G`` is, for the notes.
    printed : Factored or None
        The printed controller; ``None`` when the study prints none (no claims,
        only the record).
    plant : Factored
        The plant in factored form, for :func:`structure_note`.
    riccati : bool, default True
        Run the cross-checks (LMI-central, and Riccati with Slycot).

    Returns
    -------
    tuple of (list of Claim, SynthesisRecord)
        The controller claims and the record of what was solved (``ok`` False
        and NaN γ when every attempt failed).

    Examples
    --------
    A toy problem (an integrator with a lag; no printed controller to compare):

    >>> from flexjoint.lti import zpk
    >>> G = zpk(2.0, [], [0.0, -4.0])
    >>> cl, rec = run_synthesis("toy", G, zpk(0.5, [-1.0], [-1e-3]), [("0.1", 0.1)],
    ...                         "toy plant", None, reduced_factored(G), riccati=False)
    >>> cl, rec.ok, rec.solver, round(rec.gamma_opt, 1)
    ([], True, 'lmi', 0.5)
    """
    from ..backends import have_slycot

    with_slycot = have_slycot()
    Gs = _shift_integrators(G, INTEGRATOR_SHIFT)
    plants = [("", G)]
    if Gs is not None:
        plants.append((f", integrator moved to −{INTEGRATOR_SHIFT:g}", Gs))
    solvers = [*SOLVER_ORDER, *(["riccati"] if with_slycot else [])]
    first = _first_solution(W1, W2_candidates, plants, solvers)
    attempts = first.attempts
    if first.result is None:
        return _failed(eq, plant_label, W2_candidates, attempts, printed)
    res = first.result
    K = reduced_factored(res.controller)
    if printed is not None:
        struct = structure_note(K, printed, plant)
    else:
        struct = f"controller poles {_fmt_roots(K.zpk.poles)}, zeros {_fmt_roots(K.zpk.zeros)}"
    note = (
        f"synthesis re-run on {plant_label}, W2 = {first.used}, {first.solver.upper()} solver, "
        f"γ_opt = {res.gamma_opt:.6g}, achieved {res.gamma:.6g}; {struct}"
    )
    claims: list[Claim] = []
    if printed is not None:
        Gi = first.problem[0]
        claims = solver_output_invariants(
            eq,
            res,
            printed,
            Gi,
            cancellation_mismatch(K, printed, plant),
            note,
            _dc_bound(first.problem[1]),
        )
        claims += as_info(with_note(compare_tf(eq, printed, K), note), ROOTS_ARE_INFO)
    ric, ric_gamma = "", math.nan
    if riccati and printed is not None:
        more, ric, ric_gamma = _cross_checks(
            eq, W1, first, plants, G, printed, plant, plant_label, with_slycot
        )
        claims += more
    rec = SynthesisRecord(
        eq=eq,
        plant=plant_label,
        weights=first.used,
        solver=first.solver,
        ok=True,
        gamma_opt=float(res.gamma_opt),
        gamma=float(res.gamma),
        order=int(res.controller.nstates),
        solve_time=float(res.solve_time),
        attempts=tuple(attempts),
        structure=struct + ric,
        controller=res.controller,
        riccati_gamma_opt=ric_gamma,
    )
    return claims, rec


@dataclass
class _FirstSolution:
    """The first synthesis that worked, what it solved, and every attempt (in order)."""

    result: Any = None
    used: str = ""
    solver: str = "lmi"
    problem: tuple | None = None
    attempts: list[str] = field(default_factory=list)


def _first_solution(
    W1: control.LTI,
    W2_candidates: Sequence[tuple[str, Any]],
    plants: list[tuple[str, control.LTI]],
    solvers: list[str],
) -> _FirstSolution:
    """Try every W2 candidate, solver and plant variant in order until one solves.

    The W2 candidates are the outer loop: the study's own weight (with its PD
    factors) solved by any solver comes before a simplified weight.
    """
    from ..errors import SynthesisError, VerificationError

    out = _FirstSolution()
    for label, W2 in W2_candidates:
        for sv in solvers:
            for plabel, Gi in plants:
                if out.result is not None:
                    break
                try:
                    res = _solve(Gi, W1, W2, sv)
                    out.result, out.used, out.solver = res, f"{label}{plabel}", sv
                    out.problem = (Gi, W2, plabel)
                    out.attempts.append(
                        f"{sv.upper()} with W2 = {label}{plabel}: γ_opt = {res.gamma_opt:.6g}"
                    )
                except (SynthesisError, VerificationError) as exc:
                    out.attempts.append(
                        f"{sv.upper()} with W2 = {label}{plabel} failed: {str(exc)[:140]}"
                    )
    return out


def _failed(
    eq: str,
    plant_label: str,
    W2_candidates: Sequence[tuple[str, Any]],
    attempts: list[str],
    printed: Factored | None,
) -> tuple[list[Claim], SynthesisRecord]:
    """The record and the (differing) gain claim of a synthesis that never solved."""
    rec = SynthesisRecord(
        eq,
        plant_label,
        "; ".join(a for a, _ in W2_candidates),
        "none",
        False,
        attempts=tuple(attempts),
    )
    claims = []
    if printed is not None:
        claims = with_note(
            [
                compare(
                    eq,
                    "gain",
                    printed.gain,
                    math.nan,
                    "",
                    0.0,
                    cause="no flexjoint solver solved the problem (every attempt is in the note): "
                    "a limitation of flexjoint's solvers, not a finding about the study",
                )
            ],
            f"synthesis re-run on {plant_label} FAILED: " + " | ".join(attempts),
        )
    return claims, rec


def _cross_checks(
    eq: str,
    W1: control.LTI,
    first: _FirstSolution,
    plants: list[tuple[str, control.LTI]],
    G: control.LTI,
    printed: Factored,
    plant: Factored,
    plant_label: str,
    with_slycot: bool,
) -> tuple[list[Claim], str, float]:
    """The other solvers on the problem that was solved: claims, structure notes, Riccati γ."""
    from ..errors import SynthesisError, VerificationError

    claims: list[Claim] = []
    ric, ric_gamma = "", math.nan
    Gs = plants[1][1] if len(plants) > 1 else None
    checks = [("lmi-central", "_lmi_central", "LMI γ + central controller (SciPy)")]
    if with_slycot:
        checks.append(("riccati", "_riccati", "Riccati (SB10AD)"))
    for sv, qsuffix, what in checks:
        if sv == first.solver:
            continue
        Gi, W2, plabel = first.problem
        tries = [(Gi, plabel)] + ([(Gs, plants[1][0])] if Gs is not None and Gi is G else [])
        for Gr, rlabel in tries:
            try:
                rr = _solve(Gr, W1, W2, sv)
            except (SynthesisError, VerificationError) as exc:
                first.attempts.append(f"{what} cross-check{rlabel} failed: {str(exc)[:140]}")
                continue
            Kr = reduced_factored(rr.controller)
            if sv == "riccati":
                ric_gamma = float(rr.gamma_opt)
            info = f"{what} γ_opt = {rr.gamma_opt:.6g}{rlabel}; " + structure_note(
                Kr, printed, plant
            )
            ric += f" || {info}"
            first.attempts.append(f"{what} cross-check{rlabel}: γ_opt = {rr.gamma_opt:.6g}")
            xnote = f"{what} cross-check on {plant_label}, W2 = {first.used}{rlabel}; {info}"
            inv = solver_output_invariants(
                eq,
                rr,
                printed,
                Gr,
                cancellation_mismatch(Kr, printed, plant),
                xnote,
                _dc_bound(W2),
            )
            rc = as_info(with_note(compare_tf(eq, printed, Kr), xnote), ROOTS_ARE_INFO)
            claims += [dataclasses.replace(c, quantity=f"{c.quantity}{qsuffix}") for c in inv + rc]
            break
    return claims, ric, ric_gamma
