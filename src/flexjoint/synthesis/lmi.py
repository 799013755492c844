"""LMI H-infinity synthesis (Gahinet & Apkarian 1994), solved with cvxpy + Clarabel.

For a generalised plant ``(A, B1, B2, C1, C2, D11, D12, D21, D22=0)`` a
full-order controller with ``‖Tzw‖∞ < γ`` exists iff there are symmetric
``R, S`` with (bounded-real lemma + projection/elimination)::

    [N_R 0]ᵀ [A R + R Aᵀ   R C1ᵀ   B1 ] [N_R 0]
    [0   I]  [C1 R         -γ I    D11] [0   I]  < 0,   N_R = null([B2ᵀ D12ᵀ])
             [B1ᵀ          D11ᵀ    -γI]

    [N_S 0]ᵀ [Aᵀ S + S A   S B1    C1ᵀ] [N_S 0]
    [0   I]  [B1ᵀ S        -γ I    D11ᵀ] [0   I]  < 0,   N_S = null([C2 D21])
             [C1           D11     -γI]

    [[R, I], [I, S]] ≥ 0.

Nothing requires ``D12`` or ``D21`` to have full rank, so *singular* problems
(no control weight, ``D12 = 0``) are solved as they are: this is why the study
uses LMIs.  The steps, each a named function below:

1. :func:`_scale` — balance states, rescale frequency, ``u`` and ``y``;
2. :func:`_gamma_lmi` — minimise γ over ``(R, S, γ)`` → ``γ_opt``; then refine:
   take a well-conditioned interior solution at ``REFINE_RELAX·γ_opt`` (step 3),
   :func:`_balance` the states on it (``R, S`` span many decades in the plant's
   coordinates when a weight pole sits at 1e-6 rad/s) and minimise again, until
   γ stops improving; finally :func:`_bisect_down` tightens it by bisection on
   fixed-γ feasibility problems;
3. the same LMIs at ``γ₁ = sqrt(relax)·γ_opt`` with ``R, S`` bounded and
   ``[[R, I], [I, S]]`` kept away from singularity (well-conditioned ``I − RS``);
4. :func:`_closed_loop_lyapunov` — ``I − R S = M Nᵀ`` by SVD, then the closed-loop
   Lyapunov matrix ``X_cl`` from ``X_cl [[R, I], [Mᵀ, 0]] = [[I, S], [0, Nᵀ]]``;
   (steps 3–4 run once more after a balancing on the step-3 solution itself);
5. :func:`_controller_lmi` — the bounded-real LMI of the closed loop is now linear
   in ``Θ = [[AK, BK], [CK, DK]]``; it is written after the congruence
   ``X_cl = L Lᵀ`` (closed-loop coordinates in which the Lyapunov matrix is I, so
   the conditioning of ``X_cl`` never reaches the solver) and solved at
   ``γ₂ = relax·γ_opt`` with the smallest ``‖Θ‖``; then the scalings are undone.

The controller is not constrained to be stable itself (an H-infinity
controller need not be); the *closed loop* is verified internally stable.

Strict inequalities are imposed as ``≤ -margin·I`` with the named constants below.

Every step is solved by :func:`.clarabel.solve_step`: Clarabel's defaults
first, then up to three other settings when a step fails.  A numerical failure
near the optimum does not end the synthesis (issue 13's fuzz problems):

* a failed conditioning step (3) is replaced by :func:`_feasible_rs`, a strictly
  feasible point of the same LMIs with the coupling margin (:func:`_rs_point`);
* a failed step of the γ refinement ends the refinement, keeping the best γ;
* every controller is checked by :func:`.verify.verify` against the bound it was
  built for (:func:`_verified_rung`); one that misses it (the controller LMI
  holds only to the solver's tolerance) is rebuilt once aiming lower, then steps
  3–5 back off to a larger γ (:data:`BACKOFF_FIRST` .. :data:`BACKOFF_TOP`).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, replace

import control
import numpy as np
import scipy.linalg as la

from ..errors import SynthesisError
from ..lti import ssbal
from .clarabel import solve_step as _solve
from .plant import GeneralizedPlant
from .result import SolverSolution

__all__ = [
    "COUPLING_MARGIN",
    "LMI_MARGIN",
    "solve_lmi",
]

#: Strictness margin of the bounded-real LMIs (``LMI ≤ -LMI_MARGIN·I``) in the
#: scaled problem, where the matrices have norm of order one.
LMI_MARGIN = 1e-7
#: ``[[R, I], [I, S]] ≥ COUPLING_MARGIN·I`` in the conditioning step (3), which
#: keeps ``I − R S`` (and so the controller state basis) invertible.
COUPLING_MARGIN = 1e-6
#: Relative coupling margin of the second conditioning attempt (see :func:`_conditioned_rs`).
COUPLING_REL = 1e-6
#: Back-off ladder of steps 3–5 when they fail near the optimum: BACKOFF_STEPS
#: γ values from BACKOFF_FIRST·γ_opt up to BACKOFF_TOP·γ_opt (or WARM_TOP times
#: the warm start's achieved norm, if larger).
BACKOFF_FIRST = 1.03
BACKOFF_TOP = 1.5
BACKOFF_STEPS = 4
WARM_TOP = 1.1
#: A rung whose controller fails its verification is rebuilt aiming at
#: ``g1·(g2/g1)**AIM_FRACTION`` (between the conditioning and the design γ).
AIM_FRACTION = 0.25
#: A verified norm below ``(1 − ROUGH_RTOL)·γ_opt`` marks the γ search as unreliable.
ROUGH_RTOL = 1e-3
#: Rank threshold (relative to the largest singular value) for null-space bases.
NULL_RTOL = 1e-10
#: Relative eigenvalue floor when factoring ``R``, ``S`` for balancing.
BALANCE_FLOOR = 1e-12
#: γ refinement: at most this many (balance, minimise) rounds ...
REFINE_ITERS = 6
#: ... each balancing on the conditioned solution at REFINE_RELAX·γ ...
REFINE_RELAX = 1.2
#: ... stopping when γ improves by less than this relative amount.
REFINE_RTOL = 1e-5
#: Downward bisection after the γ minimisation: span (relative) and steps, so
#: the final resolution is BISECT_SPAN / 2**BISECT_STEPS (≈ 8e-5).
BISECT_SPAN = 5e-3
BISECT_STEPS = 6


@dataclass(frozen=True)
class _Scaled:
    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C1: np.ndarray
    C2: np.ndarray
    D11: np.ndarray
    D12: np.ndarray
    D21: np.ndarray
    w0: float  # frequency scale: s = w0 s'
    su: float  # u = su u'
    sy: float  # y' = y / sy


def _scale(P: GeneralizedPlant) -> _Scaled:
    """Balance the states, scale frequency so the eigenvalue spread is centred on
    1 rad/s (``s = w0 s'`` keeps every H-infinity norm), normalise ``u`` and ``y``.

    A state similarity does not change the controller (an input-output map), so
    only the frequency and the ``u``/``y`` scalings have to be undone afterwards."""
    nw, nz = P.nw, P.nz
    sysb = ssbal(control.ss(P.P.A, P.P.B, P.P.C, P.P.D))
    A = np.asarray(sysb.A, dtype=float)
    B = np.asarray(sysb.B, dtype=float)
    C = np.asarray(sysb.C, dtype=float)
    D = np.asarray(sysb.D, dtype=float)
    ev = np.abs(la.eigvals(A)) if A.size else np.array([])
    big = float(np.max(ev)) if ev.size else 1.0
    nz_ev = ev[ev > 1e-9 * max(big, 1.0)]
    w0 = float(np.sqrt(np.min(nz_ev) * np.max(nz_ev))) if nz_ev.size else 1.0
    if not np.isfinite(w0) or w0 <= 0:
        w0 = 1.0
    A = A / w0
    B = B / np.sqrt(w0)
    C = C / np.sqrt(w0)
    B1, B2 = B[:, :nw], B[:, nw:]
    C1, C2 = C[:nz], C[nz:]
    D11, D12, D21 = D[:nz, :nw], D[:nz, nw:], D[nz:, :nw]
    su = 1.0 / max(float(la.norm(np.vstack([B2, D12]), 2)), 1e-300)
    sy = max(float(la.norm(np.hstack([C2, D21]), 2)), 1e-300)
    return _Scaled(
        A=A,
        B1=B1,
        B2=B2 * su,
        C1=C1,
        C2=C2 / sy,
        D11=D11,
        D12=D12 * su,
        D21=D21 / sy,
        w0=w0,
        su=su,
        sy=sy,
    )


def _null(M: np.ndarray) -> np.ndarray:
    """Orthonormal basis of the null space of ``M`` (columns)."""
    if M.size == 0:
        return np.eye(M.shape[1])
    u, s, vh = la.svd(M)
    tol = NULL_RTOL * max(s[0] if s.size else 0.0, 1.0)
    r = int(np.sum(s > tol))
    return vh[r:].T.conj()


def _blocks(sc: _Scaled):
    n = sc.A.shape[0]
    nw = sc.B1.shape[1]
    nz = sc.C1.shape[0]
    NR = _null(np.hstack([sc.B2.T, sc.D12.T]))  # (n + nz) x k
    NS = _null(np.hstack([sc.C2, sc.D21]))  # (n + nw) x k
    return n, nw, nz, NR, NS


def _sym(X):
    return 0.5 * (X + X.T)


def _rs_constraints(sc: _Scaled, R, S, g, margin: float):
    import cvxpy as cp

    n, nw, nz, NR, NS = _blocks(sc)
    A, B1, C1, D11 = sc.A, sc.B1, sc.C1, sc.D11
    cons = []
    # R-LMI: rows/cols ordered (x, z, w); N_R acts on (x, z)
    M_R = cp.bmat(
        [
            [A @ R + R @ A.T, R @ C1.T, B1],
            [C1 @ R, -g * np.eye(nz), D11],
            [B1.T, D11.T, -g * np.eye(nw)],
        ]
    )
    kr = NR.shape[1]
    WR = la.block_diag(NR, np.eye(nw))
    if kr:
        L = WR.T @ M_R @ WR
        cons.append(_sym(L) << -margin * np.eye(L.shape[0]))
    # S-LMI: rows/cols ordered (x, w, z); N_S acts on (x, w)
    M_S = cp.bmat(
        [
            [A.T @ S + S @ A, S @ B1, C1.T],
            [B1.T @ S, -g * np.eye(nw), D11.T],
            [C1, D11, -g * np.eye(nz)],
        ]
    )
    ks = NS.shape[1]
    WS = la.block_diag(NS, np.eye(nz))
    if ks:
        L = WS.T @ M_S @ WS
        cons.append(_sym(L) << -margin * np.eye(L.shape[0]))
    return cons


def _gamma_lmi(sc: _Scaled, gamma: float | None) -> tuple[float, np.ndarray, np.ndarray]:
    """Step 2: minimise γ (or test feasibility at a given γ)."""
    import cvxpy as cp

    n = sc.A.shape[0]
    R = cp.Variable((n, n), symmetric=True)
    S = cp.Variable((n, n), symmetric=True)
    I = np.eye(n)
    if gamma is None:
        g = cp.Variable(nonneg=True)
        objective = cp.Minimize(g)
    else:
        g = float(gamma)
        objective = cp.Minimize(0)
    cons = _rs_constraints(sc, R, S, g, LMI_MARGIN)
    cons.append(cp.bmat([[R, I], [I, S]]) >> 0)
    prob = cp.Problem(objective, cons)
    _solve(prob, "the gamma minimisation" if gamma is None else f"the feasibility test at γ={g:g}")
    gval = float(g.value) if gamma is None else g
    return gval, np.asarray(R.value), np.asarray(S.value)


def _feasibility_problem(sc: _Scaled):
    """The R, S LMIs with γ as a cvxpy Parameter (compiled once, solved often)."""
    import cvxpy as cp

    n = sc.A.shape[0]
    R = cp.Variable((n, n), symmetric=True)
    S = cp.Variable((n, n), symmetric=True)
    g = cp.Parameter(nonneg=True)
    I = np.eye(n)
    cons = _rs_constraints(sc, R, S, g, LMI_MARGIN)
    cons.append(cp.bmat([[R, I], [I, S]]) >> 0)
    return cp.Problem(cp.Minimize(0), cons), g


def _feasible(prob, g, gamma: float) -> bool:
    """Strict feasibility at ``gamma`` (only solver status "optimal" counts)."""
    import cvxpy as cp

    g.value = float(gamma)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            prob.solve(solver=cp.CLARABEL)
    except cp.error.SolverError:
        return False
    except BaseException as exc:  # noqa: BLE001 - a Clarabel panic is a BaseException
        if isinstance(exc, (KeyboardInterrupt, SystemExit)):
            raise
        return False
    return prob.status == "optimal" and _primal_ok(prob)


#: A "feasible" verdict is accepted only if every LMI holds at the returned
#: point in NumPy to this relative tolerance (the solver's own tolerance is 1e-8).
PRIMAL_RTOL = 1e-7


def _primal_ok(prob) -> bool:
    """Re-check a solver's feasible point in NumPy: each semidefinite constraint's
    matrix must have ``λmin ≥ −PRIMAL_RTOL·max(1, ‖M‖)`` (the strict LMIs carry
    their own :data:`LMI_MARGIN`, so this is the other side of the feasibility
    test: a claimed-feasible γ is confirmed, not trusted)."""
    for c in prob.constraints:
        if not c.args or c.args[0].value is None:
            return False
        M = np.asarray(c.args[0].value, dtype=float)
        if M.ndim != 2 or M.shape[0] != M.shape[1]:
            continue
        w = la.eigvalsh(_sym(M))
        if w[0] < -PRIMAL_RTOL * max(1.0, float(np.max(np.abs(w)))):
            return False
    return True


def _bisect_down(sc: _Scaled, g_hi: float) -> float:
    """Tighten the minimised γ by bisection on feasibility problems.

    Interior-point γ-minimisation can stall above the optimum when ``R, S``
    grow without bound as γ → γ_opt (e.g. ~1.5e-3 too high on the textbook
    S/KS problem); fixed-γ feasibility problems are well posed.  The result is
    always a γ at which the LMIs were found feasible."""
    prob, g = _feasibility_problem(sc)
    lo, hi = g_hi * (1.0 - BISECT_SPAN), g_hi
    if _feasible(prob, g, lo):
        return lo
    for _ in range(BISECT_STEPS):
        mid = 0.5 * (lo + hi)
        if _feasible(prob, g, mid):
            hi = mid
        else:
            lo = mid
    return hi


#: Fallback γ search (:func:`_gamma_by_feasibility`): from γ = 1, steps by this
#: factor up or down to a bracket (at most FEAS_SEARCH_STEPS), then
#: FEAS_BISECT_STEPS geometric bisections (resolution ≈ 4^(1/2^9) − 1 ≈ 0.3 %).
FEAS_FACTOR = 4.0
FEAS_SEARCH_STEPS = 16
FEAS_BISECT_STEPS = 9


def _gamma_by_feasibility(sc: _Scaled, why: Exception) -> float:
    """γ from fixed-γ feasibility problems when the γ minimisation fails in Clarabel
    (fuzz problems 411 and 515 of issue 13): a bracket ``[lo, hi]`` with ``hi``
    found feasible, then geometric bisection.  The result is always a γ at which
    the LMIs were found feasible (and re-checked, :func:`_primal_ok`)."""
    prob, g = _feasibility_problem(sc)
    lo, hi = None, None
    x = 1.0
    if _feasible(prob, g, x):
        hi = x
        for _ in range(FEAS_SEARCH_STEPS):
            x /= FEAS_FACTOR
            if not _feasible(prob, g, x):
                lo = x
                break
            hi = x
        else:
            return hi
    else:
        lo = x
        for _ in range(FEAS_SEARCH_STEPS):
            x *= FEAS_FACTOR
            if _feasible(prob, g, x):
                hi = x
                break
            lo = x
        else:
            raise SynthesisError(
                f"{why}; no γ up to {x:.3g} found feasible by the fallback search either"
            ) from why
    for _ in range(FEAS_BISECT_STEPS):
        mid = float(np.sqrt(lo * hi))
        if _feasible(prob, g, mid):
            hi = mid
        else:
            lo = mid
    return hi


def _conditioned_rs(sc: _Scaled, gamma: float, rel: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Step 3: R, S at a relaxed γ with bounded size and ``[[R, I],[I, S]]`` definite.

    ``rel > 0`` makes the coupling margin relative to the size bound ``t``
    (``[[R, I], [I, S]] ⪰ (COUPLING_MARGIN + rel·t)·I``), so that it survives
    the solver's relative tolerance when ``R, S`` are large."""
    import cvxpy as cp

    n = sc.A.shape[0]
    R = cp.Variable((n, n), symmetric=True)
    S = cp.Variable((n, n), symmetric=True)
    t = cp.Variable()
    I = np.eye(n)
    cons = _rs_constraints(sc, R, S, gamma, LMI_MARGIN)
    cons += [
        cp.bmat([[R, I], [I, S]]) >> (COUPLING_MARGIN + rel * t) * np.eye(2 * n),
        R << t * I,
        S << t * I,
    ]
    prob = cp.Problem(cp.Minimize(t), cons)
    _solve(prob, f"the conditioning step at γ={gamma:g}")
    return np.asarray(R.value), np.asarray(S.value)


def _psd_factor(M: np.ndarray) -> np.ndarray:
    """``L`` with ``M ≈ L Lᵀ`` (eigenvalues clipped at a tiny positive floor)."""
    w, V = la.eigh(_sym(M))
    top = max(float(np.max(w)), 1e-300)
    w = np.maximum(w, BALANCE_FLOOR * top)
    return V * np.sqrt(w)


def _balance(sc: _Scaled, R: np.ndarray, S: np.ndarray) -> _Scaled:
    """State similarity ``x = T x̃`` making ``R̃ = T⁻¹ R T⁻ᵀ`` and ``S̃ = Tᵀ S T``
    equal and diagonal (square-root balancing of the LMI solution).

    The slow weight poles (``s + 0.0003``) and fast plant modes make ``R, S``
    span many decades in the plant's own coordinates; in these coordinates the
    conditioning and controller LMIs are well scaled."""
    Lr, Ls = _psd_factor(R), _psd_factor(S)
    _, sig, Vh = la.svd(Ls.T @ Lr)
    T = (Lr @ Vh.T) / np.sqrt(sig)
    Ti = la.inv(T)
    return replace(sc, A=Ti @ sc.A @ T, B1=Ti @ sc.B1, B2=Ti @ sc.B2, C1=sc.C1 @ T, C2=sc.C2 @ T)


def _closed_loop_lyapunov(R: np.ndarray, S: np.ndarray) -> np.ndarray:
    """Step 4: ``X_cl`` from ``I − R S = M Nᵀ`` (SVD)."""
    n = R.shape[0]
    R = _sym(R)
    S = _sym(S)
    U, s, Vh = la.svd(np.eye(n) - R @ S)
    if s[-1] <= 0:
        raise SynthesisError("I - R S is singular: cannot build a full-order controller")
    M = U * np.sqrt(s)
    N = Vh.T * np.sqrt(s)
    lhs = np.block([[R, np.eye(n)], [M.T, np.zeros((n, n))]])
    rhs = np.block([[np.eye(n), S], [np.zeros((n, n)), N.T]])
    X = la.solve(lhs.T, rhs.T).T  # X lhs = rhs
    return _sym(X)


def _controller_lmi(sc: _Scaled, X: np.ndarray, gamma: float) -> np.ndarray:
    """Step 5: bounded-real LMI of the closed loop, linear in Θ."""
    import cvxpy as cp

    A, B1, B2, C1, C2 = sc.A, sc.B1, sc.B2, sc.C1, sc.C2
    D11, D12, D21 = sc.D11, sc.D12, sc.D21
    n = A.shape[0]
    nk = n
    nu, ny = B2.shape[1], C2.shape[0]
    nw, nz = B1.shape[1], C1.shape[0]
    A0 = la.block_diag(A, np.zeros((nk, nk)))
    B0 = np.vstack([B1, np.zeros((nk, nw))])
    C0 = np.hstack([C1, np.zeros((nz, nk))])
    Bt = np.block([[np.zeros((n, nk)), B2], [np.eye(nk), np.zeros((nk, nu))]])
    Ct = np.block([[np.zeros((nk, n)), np.eye(nk)], [C2, np.zeros((ny, nk))]])
    D12t = np.hstack([np.zeros((nz, nk)), D12])
    D21t = np.vstack([np.zeros((nk, nw)), D21])
    # congruence with X = L Lᵀ: in closed-loop coordinates x̃ = Lᵀ x the Lyapunov
    # matrix is I, so X's own conditioning (often 1e7) never enters the LMI
    w, V = la.eigh(_sym(X))
    if w[0] <= 0:
        raise SynthesisError("closed-loop Lyapunov matrix is not positive definite")
    L = V * np.sqrt(w)
    LiT = V / np.sqrt(w)  # L⁻ᵀ
    Th = cp.Variable((nk + nu, nk + ny))
    t = cp.Variable()
    LB = L.T @ Bt
    CL = Ct @ LiT
    Acl = L.T @ A0 @ LiT + LB @ Th @ CL
    Bcl = L.T @ B0 + LB @ Th @ D21t
    Ccl = C0 @ LiT + D12t @ Th @ CL
    Dcl = D11 + D12t @ Th @ D21t
    g = float(gamma)
    L_ = cp.bmat(
        [
            [Acl.T + Acl, Bcl, Ccl.T],
            [Bcl.T, -g * np.eye(nw), Dcl.T],
            [Ccl, Dcl, -g * np.eye(nz)],
        ]
    )
    m = L_.shape[0]
    cons = [
        _sym(L_) << -LMI_MARGIN * np.eye(m),
        cp.bmat([[t * np.eye(nk + nu), Th], [Th.T, t * np.eye(nk + ny)]]) >> 0,
    ]
    prob = cp.Problem(cp.Minimize(t), cons)
    _solve(prob, f"the controller reconstruction at γ={g:g}")
    return np.asarray(Th.value)


def _feasible_rs(sc: _Scaled, gamma: float) -> tuple[np.ndarray, np.ndarray]:
    """Fallback of step 3: any strictly feasible ``R, S`` at ``gamma`` with the
    coupling margin (no objective: the interior-point method stops at a point
    well inside the feasible set, where the bound-minimising step 3 can stall
    on the boundary)."""
    import cvxpy as cp

    n = sc.A.shape[0]
    R = cp.Variable((n, n), symmetric=True)
    S = cp.Variable((n, n), symmetric=True)
    I = np.eye(n)
    cons = _rs_constraints(sc, R, S, gamma, LMI_MARGIN)
    cons.append(cp.bmat([[R, I], [I, S]]) >> COUPLING_MARGIN * np.eye(2 * n))
    prob = cp.Problem(cp.Minimize(0), cons)
    _solve(prob, f"the feasibility fallback of the conditioning step at γ={gamma:g}")
    return np.asarray(R.value), np.asarray(S.value)


def _rs_point(sc: _Scaled, gamma: float, notes: list[str], rel: float = 0.0):
    """Step 3 (:func:`_conditioned_rs`), or :func:`_feasible_rs` when it fails."""
    try:
        return _conditioned_rs(sc, gamma, rel)
    except SynthesisError as exc:
        first = str(exc)
    try:
        R, S = _feasible_rs(sc, gamma)
    except SynthesisError as exc:
        raise SynthesisError(f"{first}; feasibility fallback: {exc}") from exc
    notes.append(
        f"LMI: the conditioning step failed at γ = {gamma:.6g} ({first}); a strictly feasible "
        "point of the same LMIs was used instead"
    )
    return R, S


def _reconstruct(sc: _Scaled, g1: float, g2: float) -> tuple[np.ndarray, _Scaled, list[str]]:
    """Steps 3–5 at ``g1`` (conditioning) and ``g2`` (controller): ``Θ``, the
    coordinates it is in, and notes.  The reconstruction is repeated once with a
    relative coupling margin when the absolute one is lost in the solver's
    tolerance (large ``R, S``)."""
    notes: list[str] = []
    Rc, Sc = _rs_point(sc, g1, notes)
    scb = _balance(sc, Rc, Sc)
    try:
        R, S = _rs_point(scb, g1, notes)
        X = _closed_loop_lyapunov(R, S)
        return _controller_lmi(scb, X, g2), scb, notes
    except SynthesisError as exc:
        first = str(exc)
    try:
        R, S = _conditioned_rs(scb, g1, rel=COUPLING_REL)
        X = _closed_loop_lyapunov(R, S)
        Th = _controller_lmi(scb, X, g2)
    except SynthesisError as exc2:
        raise SynthesisError(f"{first}; with a relative coupling margin: {exc2}") from exc2
    return (
        Th,
        scb,
        [
            *notes,
            "LMI: reconstruction repeated with the coupling margin relative to ‖R‖, ‖S‖ "
            f"(first attempt: {first})",
        ],
    )


def _controller(sc: _Scaled, Th: np.ndarray, D22: np.ndarray, g2: float):
    """The controller ``u = K y`` of ``Θ`` in the plant's signals (scalings undone,
    ``D22`` absorbed) and its notes."""
    n = sc.A.shape[0]
    AK, BK = Th[:n, :n], Th[:n, n:]
    CK, DK = Th[n:, :n], Th[n:, n:]
    # undo u/y scaling, then frequency scaling (s = w0 s'): AK, BK carry w0
    BK = BK / sc.sy
    CK = CK * sc.su
    DK = DK * sc.su / sc.sy
    w0 = sc.w0
    K0 = control.ss(AK * w0, BK * np.sqrt(w0), CK * np.sqrt(w0), DK)
    if not np.any(D22):
        return ssbal(K0), []
    # designed for y0 = y - D22 u: u = K0 (y - D22 u)
    try:
        K0 = control.feedback(K0, control.ss([], [], [], D22), sign=-1)
    except ValueError as exc:  # I - D22 DK singular
        raise SynthesisError(
            f"LMI: the controller's feed-through cancels the plant's at γ = {g2:.6g} "
            "(I − D22·DK singular: ill-posed loop); add a w2 control weight or a w3 "
            "weight on T, or pass a larger gamma"
        ) from exc
    return ssbal(K0), ["LMI: D22 ≠ 0 absorbed exactly by a loop around the controller"]


def _verified_rung(P: GeneralizedPlant, sc: _Scaled, D22: np.ndarray, g1: float, g2: float):
    """Steps 3–5 at ``(g1, g2)`` and the controller, checked with :func:`.verify.verify`
    against the bound ``g2`` (stable closed loop, re-measured norm).

    The controller LMI holds only to the solver's tolerance, so its controller can
    miss ``g2`` by a little (0.003 % to 4 % on three fuzz problems of issue 13) or
    leave a closed-loop pole at +2e-7 rad/s; it is then built once more aiming at
    :data:`AIM_FRACTION` of the way from ``g1`` to ``g2``, still checked against
    ``g2``.  A rung whose controller fails both checks raises (the caller backs
    off to a larger γ)."""
    from .verify import verify

    why = ""
    for aim in (g2, g1 * (g2 / g1) ** AIM_FRACTION):
        Th, scb, extra = _reconstruct(sc, g1, aim)
        K0, extra2 = _controller(scb, Th, D22, g2)
        v = verify(P, K0, g2)
        if v.passed:
            if aim != g2:
                extra2.append(
                    f"LMI: the controller built at γ = {g2:.6g} failed its verification "
                    f"({why}); rebuilt aiming at γ = {aim:.6g}"
                )
            return K0, [*extra, *extra2], v.hinf_norm
        why = v.message
    raise SynthesisError(f"LMI controller built at γ = {g2:.6g} failed verification: {why}")


def solve_lmi(
    P: GeneralizedPlant, *, relax: float = 1.02, gamma: float | None = None
) -> SolverSolution:
    """Full-order LMI H-infinity controller for ``P`` (``D22`` handled exactly).

    Parameters
    ----------
    P : GeneralizedPlant
    relax : float
        The controller is built at ``relax·γ_opt`` (> 1) for conditioning.
    gamma : float, optional
        A user bound: only feasibility at ``gamma`` is tested (no minimisation)
        and the controller is built at ``gamma``.

    Returns
    -------
    SolverSolution
        Controller ``u = K y`` in the plant's coordinates.

    Raises
    ------
    SynthesisError
        Infeasible LMIs (e.g. ``gamma`` below the optimum) or solver failure.

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> from flexjoint.synthesis.plant import mixsyn_plant
    >>> sol = solve_lmi(mixsyn_plant(zpk(1.0, [], [-1.0]), zpk(0.5, [-1.0], [-1e-3]), None, 0.5))
    >>> sol.controller.nstates, bool(0.4 < sol.gamma_opt < 1.0)
    (2, True)
    """
    sol0 = None
    try:
        sol0, rough = _solve_lmi(P, relax, gamma, warm=False)
    except SynthesisError as exc:
        first = exc
    else:
        if not rough:
            return sol0
    from .warmstart import warm_start

    try:
        ws = warm_start(P, _scale(P))
    except SynthesisError as exc:
        if sol0 is not None:
            return sol0
        raise SynthesisError(
            f"{first}; no second attempt from a central controller ({exc}): the problem may be "
            "ill-posed (e.g. an optimum approached only with unbounded gain: add a w2 control "
            "weight or a w3 weight on T)"
        ) from first
    try:
        sol, _ = _solve_lmi(P, relax, gamma, warm=ws)
    except SynthesisError as exc:
        if sol0 is not None:
            return sol0
        raise SynthesisError(
            f"{first}; retried in coordinates from the central controller: {exc}; "
            f"solver='central' reaches {ws.gamma:.6g}"
        ) from exc
    if sol0 is not None:
        # the first attempt's γ search was cut short by a solver failure: keep the
        # better of the two verified controllers
        if sol0.gamma_design <= sol.gamma_design:
            return sol0
        note = (
            f"LMI: the first attempt's γ search was cut short by a solver failure (controller "
            f"at γ = {sol0.gamma_design:.6g}); solved again in state coordinates balanced on the "
            f"central controller's closed-loop Lyapunov matrix (its achieved norm {ws.gamma:.6g} "
            "bracketing the γ search) and the better controller kept"
        )
        return replace(sol, notes=(note, *sol.notes))
    note = (
        f"LMI: the first attempt failed ({first}); solved in state coordinates balanced on the "
        f"central controller's closed-loop Lyapunov matrix, with its achieved norm "
        f"{ws.gamma:.6g} as the upper bracket of the γ search"
    )
    return replace(sol, notes=(note, *sol.notes))


def _solve_lmi(
    P: GeneralizedPlant, relax: float, gamma: float | None, warm
) -> tuple[SolverSolution, bool]:
    """Steps 1–5 of the module docstring; ``warm`` (a :class:`.warmstart.WarmStart`
    or ``False``) balances the states on a feasible point first and brackets γ.
    Also returns whether a solver failure cut the γ search short (the γ
    minimisation replaced by bisection, or the refinement stopped by a failure):
    its γ may then be far above the optimum."""
    notes: list[str] = []
    rough = False
    blk = P.partition()
    D22 = blk["D22"]
    sc = _scale(P)
    t0 = time.perf_counter()
    if warm:
        sc = _balance(sc, warm.R, warm.S)
    if gamma is None:
        try:
            g_opt, _, _ = _gamma_lmi(sc, None)
        except SynthesisError as exc:
            if warm:
                g_opt = warm.gamma
            else:
                g_opt = _gamma_by_feasibility(sc, exc)
                rough = True
                notes.append(
                    f"LMI: the γ minimisation failed ({exc}); γ bracketed and bisected on "
                    f"feasibility problems instead ({g_opt:.6g})"
                )
        if warm:
            g_opt = min(g_opt, warm.gamma)
        # re-balance on a well-conditioned interior solution and minimise again
        # until γ stops improving (weight poles at 1e-6 rad/s need this)
        for _ in range(REFINE_ITERS):
            try:
                Rc, Sc = _rs_point(sc, g_opt * REFINE_RELAX, [])
            except SynthesisError:
                rough = True
                break
            sc_try = _balance(sc, Rc, Sc)
            try:
                g_new, _, _ = _gamma_lmi(sc_try, None)
            except SynthesisError:
                rough = True
                break
            sc = sc_try
            improved = g_new < g_opt * (1.0 - REFINE_RTOL)
            g_opt = min(g_opt, g_new)
            if not improved:
                break
        g_opt = _bisect_down(sc, g_opt)
        g1 = g_opt * float(np.sqrt(relax))
        g2 = g_opt * float(relax)
    else:
        g_opt = float(gamma)
        _gamma_lmi(sc, g_opt)
        g1 = g2 = g_opt
        notes.append(f"LMI: feasibility at the user bound γ = {g_opt:.6g} (no minimisation)")
    # steps 3-5 at g1 (conditioning) and g2 (controller); if they fail near the
    # optimum, back off along γ (towards the warm start's achieved norm, which
    # is known to be feasible with room)
    ladder = [(g1, g2)]
    if gamma is None:
        top = max(BACKOFF_TOP * g_opt, WARM_TOP * warm.gamma if warm else 0.0)
        for f in np.geomspace(BACKOFF_FIRST, top / g_opt, BACKOFF_STEPS):
            ladder.append((g_opt * f, g_opt * f * float(np.sqrt(relax))))
    errors: list[str] = []
    for k, (c1, c2) in enumerate(ladder):
        try:
            K0, extra, achieved = _verified_rung(P, sc, D22, c1, c2)
        except SynthesisError as exc:
            errors.append(str(exc))
            continue
        notes.extend(extra)
        if k:
            notes.append(
                f"LMI: steps 3-5 failed at γ = {g1:.6g} ({errors[0]}); the controller was built "
                f"at γ = {c2:.6g} instead ({k} step(s) up the back-off ladder)"
            )
        g1, g2 = c1, c2
        # a verified norm below γ_opt contradicts the γ search (the LMIs are
        # feasible above every achieved norm): its γ is not to be trusted
        rough = rough or (gamma is None and achieved < g_opt * (1.0 - ROUGH_RTOL))
        break
    else:
        raise SynthesisError(
            f"{errors[0]} (and at {len(ladder) - 1} larger γ up to {ladder[-1][1]:.6g}: "
            f"{errors[-1]})"
            if len(errors) > 1
            else errors[0]
        )
    solver_time = time.perf_counter() - t0
    w0 = sc.w0
    kp = np.linalg.eigvals(K0.A) if K0.nstates else np.array([])
    if kp.size and np.max(kp.real) >= 0:
        notes.append(
            f"LMI: the controller itself has {int(np.sum(kp.real >= 0))} pole(s) with Re ≥ 0 "
            f"(largest {kp[np.argmax(kp.real)]:.4g}); the closed loop is stable"
        )
    notes.append(
        f"LMI: γ_opt = {g_opt:.6g}, R/S conditioned at {g1:.6g}, controller built at {g2:.6g} "
        f"(frequency scale {w0:.4g} rad/s)"
    )
    sol = SolverSolution(
        controller=K0,  # the realisation that was verified
        gamma_opt=g_opt,
        gamma_design=g2,
        solver_time=solver_time,
        notes=tuple(notes),
    )
    return sol, rough
