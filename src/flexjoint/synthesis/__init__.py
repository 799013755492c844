"""H-infinity synthesis: generalised plants, LMI and Riccati solvers, verification.

Solvers (``hinfsyn(P, solver=...)``): ``"lmi"`` (cvxpy + Clarabel), ``"riccati"``
(SLICOT SB10AD via the optional Slycot), ``"central"`` (the same Glover–Doyle
central controller on SciPy only, :mod:`.central`) and ``"lmi-central"`` (γ_opt
from the LMIs, controller from the central formulas at ``relax·γ_opt``).

Every synthesis result is verified independently (closed loop formed in state
space, internal stability from its eigenvalues, norm re-measured) before it is
returned; one that fails raises :class:`~flexjoint.errors.VerificationError`.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import scipy.linalg as la

from ..errors import InputError, SynthesisError, VerificationError, check_range
from .plant import GeneralizedPlant, mixsyn_plant, pd_weight
from .result import HinfResult
from .verify import Verification, closed_loop, verify

__all__ = [
    "RELAX_RANGE",
    "SOLVERS",
    "GeneralizedPlant",
    "HinfResult",
    "Verification",
    "check_stabilizable",
    "closed_loop",
    "hinfsyn",
    "mixsyn",
    "mixsyn_plant",
    "pd_weight",
    "verify",
]

#: Accepted ``solver`` names of :func:`hinfsyn`.
SOLVERS = ("lmi", "riccati", "central", "lmi-central")
#: Accepted ``relax`` (controller built at ``relax·γ_opt``).
RELAX_RANGE = (1.0005, 2.0)
#: PBH rank threshold relative to the system-matrix norm.
PBH_RTOL = 1e-9


def check_stabilizable(P: GeneralizedPlant) -> None:
    """Raise :class:`SynthesisError` unless ``(A, B2)`` is stabilisable and
    ``(C2, A)`` detectable.

    Eigenvector (PBH) test at every eigenvalue with ``Re ≥ 0``: its left
    eigenvector must see ``B2`` and its right eigenvector must be seen by ``C2``
    (relative threshold :data:`PBH_RTOL`).  Eigenvectors are used rather than the
    rank of ``[A − λI, B2]`` so that a nearby *stable* weight mode (``s + 1e-6``)
    is not mistaken for a defect of the marginal one.

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> check_stabilizable(mixsyn_plant(zpk(1.0, [], [0.0]), zpk(1.0, [-1.0], [-1e-3]), 1.0))
    """
    b = P.partition()
    A, B2, C2 = b["A"], b["B2"], b["C2"]
    if A.shape[0] == 0:
        return
    ev, W, V = la.eig(A, left=True, right=True)
    nb = max(float(la.norm(B2, 2)), 1e-300)
    nc = max(float(la.norm(C2, 2)), 1e-300)
    for k, lam in enumerate(ev):
        if lam.real < -1e-9 * (1.0 + abs(lam)):
            continue
        w = W[:, k] / la.norm(W[:, k])
        v = V[:, k] / la.norm(V[:, k])
        if la.norm(w.conj() @ B2) < PBH_RTOL * nb:
            raise SynthesisError(
                f"plant not stabilisable: the mode at {lam:.4g} is not controllable from u"
            )
        if la.norm(C2 @ v) < PBH_RTOL * nc:
            raise SynthesisError(f"plant not detectable: the mode at {lam:.4g} is not seen in y")


def hinfsyn(
    P: GeneralizedPlant,
    solver: str = "lmi",
    *,
    relax: float = 1.02,
    epsilon: float | None = None,
    gamma: float | None = None,
    delta: float | None = None,
) -> HinfResult:
    """Full-order H-infinity controller for a generalised plant, verified.

    Parameters
    ----------
    P : GeneralizedPlant
    solver : {"lmi", "riccati", "central", "lmi-central"}
        ``"lmi"`` (cvxpy + Clarabel, handles singular problems), ``"riccati"``
        (SLICOT SB10AD via Slycot; singular problems get an ε regularisation),
        ``"central"`` (the Glover–Doyle central controller on SciPy, no Slycot:
        ε regularisation as for ``"riccati"``, imaginary-axis plant poles shifted
        to ``−δ`` for synthesis, see :mod:`.central`) or ``"lmi-central"``
        (``γ_opt`` of the unregularised problem from the LMIs, then the central
        controller at ``relax·γ_opt``).  The central controller is the
        structured one (stable in mixed-sensitivity designs, cancels the plant's
        stable poles and zeros) that :mod:`.simplify` post-processes.
    relax : float
        The controller is built at ``relax·γ_opt`` (in :data:`RELAX_RANGE`) for
        conditioning; the verified bound is ``relax·γ_opt``.
    epsilon : float, optional
        Riccati / central regularisation (see :data:`.riccati.EPSILON_RANGE`);
        LMI ignores it.
    delta : float, optional
        Central solvers only: shift (rad/s) of imaginary-axis plant poles in
        the synthesis plant (see :data:`.central.DELTA_RANGE`); the controller
        is verified on the original plant.  Other solvers ignore it.
    gamma : float, optional
        A user γ bound: no minimisation, a controller with ``‖Tzw‖∞ < gamma``
        is sought; below the optimum this raises :class:`SynthesisError`.

    Returns
    -------
    HinfResult

    Raises
    ------
    InputError
        Bad arguments.
    SynthesisError
        Infeasible problem (γ bound too small, unstabilisable plant) or solver failure.
    VerificationError
        The controller failed its own verification (never returned).

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> r = hinfsyn(mixsyn_plant(zpk(1.0, [], [-1.0]), zpk(0.5, [-1.0], [-1e-3]), 0.5))
    >>> r.verification.stable, r.controller.nstates
    (True, 2)
    """
    if not isinstance(P, GeneralizedPlant):
        raise InputError("P", f"must be a GeneralizedPlant, got {type(P).__name__}")
    if solver not in SOLVERS:
        raise InputError(
            "solver", f"must be 'lmi' or 'riccati' (or 'central', 'lmi-central'), got {solver!r}"
        )
    relax = check_range("relax", relax, *RELAX_RANGE)
    if gamma is not None:
        gamma = check_range("gamma", gamma, 0.0, np.inf, lo_open=True, hi_open=True)
    if delta is not None:
        from .central import DELTA_RANGE

        delta = check_range("delta", delta, *DELTA_RANGE)
    check_stabilizable(P)
    t0 = time.perf_counter()
    if solver in ("central", "lmi-central"):
        sol = _solve_central(P, solver, relax=relax, epsilon=epsilon, gamma=gamma, delta=delta)
        notes = sol.notes
    elif solver == "lmi":
        from .lmi import solve_lmi

        if gamma is not None:
            try:
                sol = solve_lmi(P, relax=relax, gamma=gamma)
            except SynthesisError as exc:
                raise SynthesisError(
                    f"no controller achieves ‖Tzw‖∞ < γ = {gamma:g} ({exc}); "
                    "call hinfsyn without gamma to get the optimum"
                ) from exc
        else:
            sol = solve_lmi(P, relax=relax)
        notes = sol.notes
        if epsilon is not None:
            notes = (*notes, "epsilon ignored by the LMI solver (it solves singular problems)")
        if delta is not None:
            notes = (*notes, "delta ignored by the LMI solver")
    else:
        from .riccati import solve_riccati

        try:
            sol = solve_riccati(P, relax=relax, epsilon=epsilon, gamma=gamma)
        except SynthesisError as exc:
            if gamma is None:
                raise
            raise SynthesisError(
                f"no controller achieves ‖Tzw‖∞ < γ = {gamma:g} ({exc}); "
                "call hinfsyn without gamma to get the optimum"
            ) from exc
        notes = sol.notes
        if delta is not None:
            notes = (*notes, "delta ignored by the Riccati (SB10AD) solver")
    elapsed = time.perf_counter() - t0
    K = sol.controller
    v = verify(P, K, sol.gamma_design)
    if not v.passed:
        raise VerificationError(
            f"{solver} controller failed its own verification at bound "
            f"{sol.gamma_design:.6g}: {v.message}"
        )
    return HinfResult(
        controller=K,
        gamma=v.hinf_norm,
        gamma_opt=sol.gamma_opt,
        solver=solver,
        plant=P,
        closed_loop=closed_loop(P, K),
        verification=v,
        notes=tuple(notes),
        solve_time=min(sol.solver_time, elapsed),
    )


def _solve_central(
    P: GeneralizedPlant,
    solver: str,
    *,
    relax: float,
    epsilon: float | None,
    gamma: float | None,
    delta: float | None,
) -> Any:
    """``"central"``: bisection on the Riccati conditions; ``"lmi-central"``:
    γ_opt from the LMIs (the unregularised, unshifted problem), controller
    from the central formulas at ``relax·γ_opt``.  With a user ``gamma`` both
    build the central controller at ``gamma`` (no LMI is solved)."""
    from dataclasses import replace

    from .central import solve_central

    g_user = gamma
    lmi_note: tuple[str, ...] = ()
    g_lmi = None
    t_lmi = 0.0
    if solver == "lmi-central" and gamma is None:
        from .lmi import solve_lmi

        lsol = solve_lmi(P, relax=relax)
        g_lmi, t_lmi = lsol.gamma_opt, lsol.solver_time
        g_user = relax * g_lmi
        lmi_note = (f"lmi-central: γ_opt = {g_lmi:.6g} from the LMIs",)
    try:
        sol = solve_central(P, relax=relax, epsilon=epsilon, gamma=g_user, delta=delta)
    except SynthesisError as exc:
        if g_lmi is not None:
            raise SynthesisError(
                f"central controller infeasible at relax·γ_opt(LMI) = {g_user:.6g} ({exc}); "
                "the ε regularisation may raise the optimum: use a larger relax or solver='central'"
            ) from exc
        if gamma is None:
            raise
        raise SynthesisError(
            f"no controller achieves ‖Tzw‖∞ < γ = {gamma:g} ({exc}); "
            "call hinfsyn without gamma to get the optimum"
        ) from exc
    if g_lmi is not None:
        sol = replace(
            sol,
            gamma_opt=g_lmi,
            solver_time=sol.solver_time + t_lmi,
            notes=(*lmi_note, *sol.notes),
        )
    return sol


def mixsyn(
    G: Any, W1: Any, W2: Any = None, W3: Any = None, solver: str = "lmi", **kw: Any
) -> HinfResult:
    """Mixed-sensitivity design ``min ‖[W1 S; W2 T; W3 K S]‖∞`` (docs/method.md#synthesis).

    Builds :func:`mixsyn_plant` and calls :func:`hinfsyn` (keywords pass through).

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> r = mixsyn(zpk(1.0, [], [-1.0]), zpk(0.5, [-1.0], [-1e-3]), 0.5)
    >>> r.plant.z_names
    ('W1 S', 'W2 T')
    """
    return hinfsyn(mixsyn_plant(G, W1, W2, W3), solver, **kw)
