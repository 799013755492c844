"""H-infinity synthesis: generalised plants, LMI and Riccati solvers, verification.

Conventions follow python-control and MATLAB: ``hinfsyn(P, nmeas, ncon)`` on a
generalised plant, ``mixsyn(G, w1, w2, w3)`` with ``w1`` on ``S``, ``w2`` on
``K S`` and ``w3`` on ``T`` (the study's ``W2`` on ``T`` is the ``w3`` slot; see
``docs/method.md``, section "Weight naming").

Solvers (``hinfsyn(P, solver=...)``): ``"lmi"`` (cvxpy + Clarabel), ``"riccati"``
(SLICOT SB10AD via the optional Slycot), ``"central"`` (the same Glover–Doyle
central controller on SciPy only, :mod:`.central`) and ``"lmi-central"`` (γ_opt
from the LMIs, controller from the central formulas at ``relax·γ_opt``).

Every synthesis result is verified independently (closed loop formed in state
space, internal stability from its eigenvalues, norm re-measured) before it is
returned; one that fails raises :class:`~flexjoint.errors.VerificationError`.
It carries the interval ``[gamma_lower, gamma]``: a certified lower bound on
the optimum of the problem as given (:mod:`.bounds`) and the achieved norm.
"""

from __future__ import annotations

import time
from typing import Any

import control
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


def _as_generalized_plant(P: Any, nmeas: int | None, ncon: int | None) -> GeneralizedPlant:
    """``P`` as a :class:`GeneralizedPlant` (python-control's ``(P, nmeas, ncon)``)."""
    for name, v in (("nmeas", nmeas), ("ncon", ncon)):
        if isinstance(v, str):
            raise InputError(
                name, f"must be a positive integer, got {v!r} (solver is keyword-only)"
            )
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, np.integer))):
            raise InputError(name, f"must be a positive integer, got {v!r}")
    if isinstance(P, GeneralizedPlant):
        for name, v, have in (("nmeas", nmeas, P.nmeas), ("ncon", ncon, P.ncon)):
            if v is not None and int(v) != have:
                raise InputError(name, f"must match the GeneralizedPlant ({have}), got {v}")
        return P
    if isinstance(P, control.StateSpace) and nmeas is not None and ncon is not None:
        return GeneralizedPlant.from_ss(P, nmeas=int(nmeas), ncon=int(ncon))
    got = type(P).__name__
    if isinstance(P, control.StateSpace):
        got = "a StateSpace without nmeas and ncon"
    raise InputError(
        "P", f"must be a GeneralizedPlant, or a control.StateSpace with nmeas and ncon; got {got}"
    )


def check_stabilizable(P: GeneralizedPlant) -> None:
    """Raise :class:`SynthesisError` unless ``(A, B2)`` is stabilisable and
    ``(C2, A)`` detectable.

    Eigenvector (PBH) test at every eigenvalue with ``Re ≥ 0``: its left
    eigenvector must see ``B2`` and its right eigenvector must be seen by ``C2``
    (relative threshold :data:`PBH_RTOL`).  Eigenvectors are used rather than the
    rank of ``[A − λI, B2]`` so that a nearby *stable* weight mode (``s + 1e-6``)
    is not mistaken for a defect of the marginal one.

    Parameters
    ----------
    P : GeneralizedPlant
        Generalised plant with inputs ``[w; u]`` and outputs ``[z; y]``; its
        ``A``, ``B2`` and ``C2`` blocks are tested.

    Returns
    -------
    None
        Returns normally when every mode with ``Re ≥ 0`` is controllable from
        ``u`` and observable from ``y``.

    Raises
    ------
    SynthesisError
        Naming the first unstabilisable or undetectable mode.

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> check_stabilizable(mixsyn_plant(zpk(1.0, [], [0.0]), zpk(1.0, [-1.0], [-1e-3]), None, 1.0))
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
    P: GeneralizedPlant | control.StateSpace,
    nmeas: int | None = None,
    ncon: int | None = None,
    *,
    solver: str = "lmi",
    relax: float = 1.02,
    epsilon: float | None = None,
    gamma: float | None = None,
    delta: float | None = None,
    lmi_dual_bound: bool = False,
) -> HinfResult:
    """Full-order H-infinity controller for a generalised plant, verified.

    Called as python-control's ``control.hinfsyn(P, nmeas, ncon)``: ``P`` has
    inputs ``[w; u]`` and outputs ``[z; y]``, the last ``ncon`` inputs being
    controls and the last ``nmeas`` outputs measurements; the controller is
    ``u = K y``.  Unlike python-control the result is a verified
    :class:`HinfResult`, not a tuple.

    Parameters
    ----------
    P : GeneralizedPlant or control.StateSpace
        The generalised plant.  A ``StateSpace`` needs ``nmeas`` and ``ncon``.
    nmeas, ncon : int, optional
        Numbers of measurements and controls (python-control's order); for a
        :class:`GeneralizedPlant` they may be omitted and must match it if given.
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
    lmi_dual_bound : bool
        Also try the checked LMI dual (Farkas) certificate of
        :func:`.bounds.lmi_lower_bound` for ``gamma_lower`` (one more SDP,
        0.1-0.3 s on small plants; any solver).  Off by default: the
        frequency-wise Parrott bound is always computed, and the dual
        certificate is refused on most problems (its multipliers vanish to
        round-off at the optimum).

    Returns
    -------
    HinfResult
        With the certified interval ``[gamma_lower, gamma]`` on the optimal
        norm of ``P`` as given (``gamma_lower_method`` says how the lower end
        was certified, see :mod:`.bounds` and ``docs/method.md#gamma-interval``);
        ``gamma_opt`` is the solver's own estimate, never above ``gamma``.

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
    >>> r = hinfsyn(mixsyn_plant(zpk(1.0, [], [-1.0]), zpk(0.5, [-1.0], [-1e-3]), None, 0.5))
    >>> r.verification.stable, r.controller.nstates
    (True, 2)

    python-control's calling convention on a raw state-space plant:

    >>> p = control.ss(-1, [[1, 1]], [[1], [1]], [[0, 1], [1, 0]])
    >>> K = hinfsyn(p, 1, 1).controller
    >>> round(float(np.real(control.dcgain(K))), 3)
    -0.333
    """
    P = _as_generalized_plant(P, nmeas, ncon)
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
    if not isinstance(lmi_dual_bound, (bool, np.bool_)):
        raise InputError("lmi_dual_bound", f"must be True or False, got {lmi_dual_bound!r}")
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
    g_opt = float(sol.gamma_opt)
    if g_opt > v.hinf_norm:
        notes = (
            *notes,
            f"the solver's γ_opt estimate {g_opt:.6g} is above the verified achieved norm "
            f"{v.hinf_norm:.6g}: γ_opt reported as the achieved norm (the estimate was wrong)",
        )
        g_opt = v.hinf_norm
    g_lo, how = _lower_bound(P, bool(lmi_dual_bound), v.hinf_norm)
    return HinfResult(
        controller=K,
        gamma=v.hinf_norm,
        gamma_opt=g_opt,
        solver=solver,
        plant=P,
        closed_loop=closed_loop(P, K),
        verification=v,
        notes=tuple(notes),
        solve_time=min(sol.solver_time, elapsed),
        gamma_lower=g_lo,
        gamma_lower_method=how,
    )


def _lower_bound(P: GeneralizedPlant, lmi_dual: bool, achieved: float) -> tuple[float, str]:
    """The certified lower end of ``[gamma_lower, gamma]`` (see :mod:`.bounds`).

    Every solver gets the frequency-wise Parrott bound; with ``lmi_dual`` (the
    ``lmi_dual_bound`` keyword of :func:`hinfsyn`) the checked LMI dual
    certificate is tried as well.  A bound above the verified achieved
    norm would be a contradiction: it is then withheld (``nan``) with the reason."""
    from .bounds import gamma_lower_bound

    g, how = gamma_lower_bound(P, lmi_dual=lmi_dual)
    if np.isfinite(g) and g > achieved * (1.0 + 1e-9):
        return float("nan"), (
            f"withheld: the certificate gave {g:.6g}, above the verified achieved norm "
            f"{achieved:.6g} ({how})"
        )
    return float(g), how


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
        if epsilon is None and gamma is None and solver == "central":
            sol = _shrink_epsilon(P, sol, relax=relax, delta=delta)
    except SynthesisError as exc:
        if g_lmi is not None:
            # the ε regularisation raises the optimum above relax·γ_opt(LMI): the
            # central bisection (with ε scaled to the problem) builds the controller
            try:
                sol = solve_central(P, relax=relax, epsilon=epsilon, delta=delta)
                if epsilon is None:
                    sol = _shrink_epsilon(P, sol, relax=relax, delta=delta)
            except SynthesisError as exc2:
                raise SynthesisError(
                    f"central controller infeasible at relax·γ_opt(LMI) = {g_user:.6g} ({exc}), "
                    f"and the central bisection failed too ({exc2}); use solver='lmi'"
                ) from exc
            lmi_note = (
                *lmi_note,
                f"lmi-central: the central controller is infeasible at relax·γ_opt(LMI) = "
                f"{g_user:.6g} (the ε regularisation raises the optimum); built at the central "
                "bisection's γ instead",
            )
            return replace(
                sol,
                gamma_opt=g_lmi,
                solver_time=sol.solver_time + t_lmi,
                notes=(*lmi_note, *sol.notes),
            )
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


#: The default ε "matters" when the added ``ε u`` output alone reaches this
#: fraction of the regularised design bound ...
EPS_ACTIVE = 0.1
#: ... then ε is divided by this factor (down to the bottom of EPSILON_RANGE)
#: while the achieved norm improves by more than 1 %.
EPS_SHRINK = 100.0


def _shrink_epsilon(P: GeneralizedPlant, sol: Any, *, relax: float, delta: float | None) -> Any:
    """Scale the forced ε regularisation down when it dominates the problem.

    With the default ε the added ``ε u`` output can set the regularised
    optimum on its own (a plant that needs a large controller gain): the
    controller is then far from optimal for the problem as given.  When the
    ``ε u`` channel alone reaches :data:`EPS_ACTIVE` of the bound, ε is reduced by
    :data:`EPS_SHRINK` while that improves the achieved norm; the best
    controller is kept and a note says so.  Problems where ε does not matter
    (the default designs) are untouched."""
    from dataclasses import replace

    from ..lti import hinf_norm, is_stable
    from .central import solve_central
    from .riccati import DEFAULT_EPSILON, EPSILON_RANGE, regularize

    if not any("D12 rank deficient" in n for n in sol.notes):
        return sol

    def achieved(s: Any) -> float:
        v = verify(P, s.controller, s.gamma_design)
        return v.hinf_norm if v.passed else float("inf")

    Pr, _ = regularize(P)
    rows = [i for i, name in enumerate(Pr.z_names) if name.startswith("eps u")]
    T = closed_loop(Pr, sol.controller)
    if not is_stable(T):
        return sol
    Te = control.ss(T.A, T.B, T.C[rows], T.D[rows])
    if hinf_norm(Te).value < EPS_ACTIVE * sol.gamma_design:
        return sol
    best, g_best = sol, achieved(sol)
    eps, first = DEFAULT_EPSILON, g_best
    while eps / EPS_SHRINK >= EPSILON_RANGE[0] * (1 - 1e-12):
        eps /= EPS_SHRINK
        try:
            cand = solve_central(P, relax=relax, epsilon=eps, delta=delta)
        except SynthesisError:
            break
        g = achieved(cand)
        if not g < g_best * 0.99:
            break
        best, g_best = cand, g
    if best is sol:
        return sol
    note = (
        f"central: the default ε = {DEFAULT_EPSILON:g} dominated the problem (norm on the plant "
        f"as given {first:.6g} against the regularised bound {sol.gamma_design:.6g}); ε reduced "
        f"to the value in the note above, achieved {g_best:.6g}"
    )
    return replace(best, notes=(*best.notes, note))


def mixsyn(
    G: Any, w1: Any, w2: Any = None, w3: Any = None, *, solver: str = "lmi", **kw: Any
) -> HinfResult:
    """Mixed-sensitivity design ``min ‖[w1 S; w2 K S; w3 T]‖∞``, verified.

    The weights are positional exactly as in python-control's
    ``control.mixsyn(g, w1, w2, w3)`` (and MATLAB's ``mixsyn``): ``w1`` on the
    sensitivity ``S``, ``w2`` on the control effort ``K S``, ``w3`` on the
    complementary sensitivity ``T``.  The study's ``W2`` (on ``T``) is
    therefore passed as ``w3``: the chapter-4 design is
    ``mixsyn(G, W1mod, None, W2mod)``; ``docs/method.md`` (section
    "Weight naming") maps the study's names to these slots.

    Builds :func:`mixsyn_plant` and calls :func:`hinfsyn` (``solver`` and the
    other keywords pass through).

    Parameters
    ----------
    G : control.TransferFunction or control.StateSpace
        SISO plant.
    w1 : LTI or float
        Weight on ``S``.
    w2, w3 : LTI or float, optional
        Weights on ``K S`` and on ``T``.
    solver : str
        See :func:`hinfsyn`.
    **kw
        ``relax``, ``epsilon``, ``gamma``, ``delta``, ``lmi_dual_bound`` of
        :func:`hinfsyn`.

    Returns
    -------
    HinfResult

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> r = mixsyn(zpk(1.0, [], [-1.0]), zpk(0.5, [-1.0], [-1e-3]), None, 0.5)
    >>> r.plant.z_names
    ('w1 S', 'w3 T')
    """
    return hinfsyn(mixsyn_plant(G, w1, w2, w3), solver=solver, **kw)
