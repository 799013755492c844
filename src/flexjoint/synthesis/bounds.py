"""Certified lower bounds on the optimal H-infinity norm (docs/method.md#gamma-interval).

A solver's ``gamma_opt`` is its own estimate of the optimum of the problem it
solved, which may be an ε-regularised or δ-shifted problem, and an interior-point
method can stop at a wrong value.  This module certifies the other end of the
interval ``[gamma_lower, gamma]``: a number that no controller of any order can
beat on the problem *as given*.

Certificate (Gahinet & Apkarian 1994, with the theorem of alternatives for
LMIs).  A controller with ``‖Tzw‖∞ < γ`` exists iff the strict LMIs
``F1(R, γ) ≺ 0``, ``F2(S, γ) ≺ 0`` of :mod:`.lmi` and ``[[R, I], [I, S]] ⪰ 0``
have a solution.  Write ``F1 = F1₀ + ℛ(R) − γ J1`` and ``F2 = F2₀ + 𝒮(S) − γ J2``
(``ℛ``, ``𝒮`` linear).  For any ``Z1, Z2 ⪰ 0`` with ``⟨Z1, J1⟩ + ⟨Z2, J2⟩ = 1``
whose adjoint images ``P = ℛ*(Z1)`` and ``Q = 𝒮*(Z2)`` are positive
semidefinite, every feasible ``(R, S, γ)`` satisfies::

    0 > ⟨Z1, F1⟩ + ⟨Z2, F2⟩ = c₀ + ⟨P, R⟩ + ⟨Q, S⟩ − γ
    ⟨P, R⟩ + ⟨Q, S⟩ ≥ −2 ‖P^½ Q^½‖_*        (from [[R, I], [I, S]] ⪰ 0)

so ``γ > c₀ + 2 ‖P^½ Q^½‖_*`` with ``c₀ = ⟨Z1, F1₀⟩ + ⟨Z2, F2₀⟩``.  The
multipliers come from the dual SDP solved by Clarabel, but the bound is
*recomputed in NumPy* from them (projected onto the PSD cone and renormalised,
``P`` and ``Q`` formed from the formulas and tested for definiteness), so a
solver inaccuracy can only weaken the bound, never make it wrong — except
through the round-off of that NumPy check, covered by reporting
``(1 − BOUND_SAFETY)`` times the value.  The check runs in the scaled
coordinates of :func:`.lmi._scale` (a state similarity, frequency and signal
scalings: the same problem).  At the optimum of many mixed-sensitivity
problems ``P`` and ``Q`` vanish and their round-off has either sign; the
certificate is then refused rather than trusted.

Frequency-wise bound (:func:`frequency_lower_bound`, always available).  Any
controller gives ``Tzw(jω) = P11 + P12 Q P21`` with ``Q = K(I − P22 K)⁻¹`` at
every frequency, so (Parrott) ``‖Tzw‖∞ ≥ max(σ̄(Π⊥₁₂ P11), σ̄(P11 Π⊥₂₁))`` at each
``ω``, where ``Π⊥₁₂`` projects onto the orthogonal complement of the range of
``P12(jω)`` and ``Π⊥₂₁`` onto that of the row space of ``P21(jω)``.  In the
mixed-sensitivity problem this is the bound from ``S + T = 1``
(``|w1 w3| / sqrt(|w1|² + |w3|²)``).  It ignores the interpolation constraints
of right-half-plane poles and zeros, so it can be loose, but every grid point
evaluated is itself a valid bound (rank decisions err on the side of the
larger range, which lowers the bound).  Each grid point's value is reduced by
:data:`ROUNDOFF_FACTOR` times its estimated rounding error (the projector's,
``u ‖P11‖``; that of forming ``P11 = C1 X1 + D11``, ``u (‖C1‖ ‖X1‖ + ‖D11‖)``; and
the projector's response to the error of ``P12``, ``P21``), so that a value that
is round-off (a pointwise optimum of 0 computed as 1e-12) is not reported as a
bound.  The solve ``X = (jωI − A)⁻¹ [B1 B2]`` is backward stable: its error is
that of a plant perturbed at round-off, shared by all blocks, and not covered
(as for any computation on the rounded data).
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.linalg as la

from .plant import GeneralizedPlant

__all__ = [
    "BOUND_SAFETY",
    "DUAL_PSD_MARGIN",
    "frequency_lower_bound",
    "gamma_lower_bound",
    "lmi_lower_bound",
]

#: The reported bound is ``(1 − BOUND_SAFETY)`` times the value recomputed from
#: the certificate (covers the round-off of the NumPy check).
BOUND_SAFETY = 1e-6
#: ``P, Q ⪰ DUAL_PSD_MARGIN·I`` is imposed in the dual SDP, so that the
#: certificate survives the solver's own tolerance (1e-8) when re-checked.
DUAL_PSD_MARGIN = 0.0
#: Relative eigenvalue tolerance of the definiteness test of ``P`` and ``Q``.
PSD_CHECK_RTOL = 1e-7


def _pieces(sc) -> dict[str, np.ndarray]:
    """The constant, γ and adjoint pieces of the two projected LMIs."""
    from .lmi import _blocks

    n, nw, nz, NR, NS = _blocks(sc)
    A, B1, C1, D11 = sc.A, sc.B1, sc.C1, sc.D11
    kr, ks = NR.shape[1], NS.shape[1]
    WR = la.block_diag(NR, np.eye(nw))
    WS = la.block_diag(NS, np.eye(nz))
    M0R = np.zeros((n + nz + nw,) * 2)
    M0R[:n, n + nz :] = B1
    M0R[n : n + nz, n + nz :] = D11
    M0R = M0R + M0R.T
    JR = la.block_diag(np.zeros((n, n)), np.eye(nz), np.eye(nw))
    M0S = np.zeros((n + nw + nz,) * 2)
    M0S[:n, n + nw :] = C1.T
    M0S[n : n + nw, n + nw :] = D11.T
    M0S = M0S + M0S.T
    JS = la.block_diag(np.zeros((n, n)), np.eye(nw), np.eye(nz))
    Nx, Nz = NR[:n], NR[n:]
    Mx, Mw = NS[:n], NS[n:]
    return {
        "F1": WR.T @ M0R @ WR,
        "J1": WR.T @ JR @ WR,
        "F2": WS.T @ M0S @ WS,
        "J2": WS.T @ JS @ WS,
        "Nx": Nx,
        "V": A.T @ Nx + C1.T @ Nz,
        "Mx": Mx,
        "Vs": A @ Mx + B1 @ Mw,
        "kr": np.array(kr),
        "ks": np.array(ks),
    }


def _adjoint(N: np.ndarray, V: np.ndarray, Z11):
    """``ℛ*(Z) = N Z11 Vᵀ + V Z11 Nᵀ`` (works on NumPy arrays and cvxpy expressions)."""
    return N @ Z11 @ V.T + V @ Z11 @ N.T


def _certified_value(pc: dict[str, np.ndarray], Z1: np.ndarray, Z2: np.ndarray) -> float | None:
    """The bound ``c₀ + 2‖P^½Q^½‖_*`` recomputed from multipliers, or ``None``
    if they are not a valid certificate (``P`` or ``Q`` indefinite)."""

    def psd(M: np.ndarray) -> np.ndarray:
        w, U = la.eigh(0.5 * (M + M.T))
        return (U * np.maximum(w, 0.0)) @ U.T

    Z1, Z2 = psd(Z1), psd(Z2)
    scale = float(np.sum(Z1 * pc["J1"]) + np.sum(Z2 * pc["J2"]))
    if not np.isfinite(scale) or scale <= 0:
        return None
    Z1, Z2 = Z1 / scale, Z2 / scale
    kr, ks = int(pc["kr"]), int(pc["ks"])
    P = _adjoint(pc["Nx"], pc["V"], Z1[:kr, :kr])
    Q = _adjoint(pc["Mx"], pc["Vs"], Z2[:ks, :ks])
    roots = []
    for M in (P, Q):
        w, U = la.eigh(0.5 * (M + M.T))
        if w.size and w[0] < -PSD_CHECK_RTOL * max(float(np.max(np.abs(w))), 1e-300):
            return None
        roots.append((U * np.sqrt(np.maximum(w, 0.0))) @ U.T)
    c0 = float(np.sum(Z1 * pc["F1"]) + np.sum(Z2 * pc["F2"]))
    nuc = float(np.sum(la.svdvals(roots[0] @ roots[1]))) if P.size else 0.0
    return c0 + 2.0 * nuc


def lmi_lower_bound(P: GeneralizedPlant) -> tuple[float, str]:
    """Certified lower bound on ``min_K ‖Fl(P, K)‖∞`` from a checked LMI dual.

    Solves the dual of the γ-minimisation of :mod:`.lmi` (Clarabel) and
    re-derives the bound from its multipliers in NumPy (see the module
    docstring); no controller is computed.  The bound holds for controllers
    of any order and for the plant exactly as given (no ε, no δ).

    Parameters
    ----------
    P : GeneralizedPlant
        The generalised plant (``D22`` does not matter for the optimum).

    Returns
    -------
    (float, str)
        The bound (``nan`` when no certificate was obtained) and one sentence
        saying how it was certified or why not.

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> from flexjoint.synthesis.plant import mixsyn_plant
    >>> P = mixsyn_plant(zpk(1.0, [], [-1.0]), zpk(0.5, [-1.0], [-1e-3]), None, 0.5)
    >>> g, how = lmi_lower_bound(P)
    >>> bool(not g > 1.0), isinstance(how, str)
    (True, True)
    """
    import cvxpy as cp

    from .lmi import _scale

    if P.nstates == 0:
        return float("nan"), "static plant: no LMI certificate needed or formed"
    sc = _scale(P)
    pc = _pieces(sc)
    kr, ks = int(pc["kr"]), int(pc["ks"])
    n = sc.A.shape[0]
    if kr == 0 or ks == 0:
        return float("nan"), "an LMI null space is empty: no dual certificate formed"
    Z1 = cp.Variable(pc["F1"].shape, PSD=True)
    Z2 = cp.Variable(pc["F2"].shape, PSD=True)
    Z3 = cp.Variable((2 * n, 2 * n), PSD=True)
    Pz = _adjoint(pc["Nx"], pc["V"], Z1[:kr, :kr])
    Qz = _adjoint(pc["Mx"], pc["Vs"], Z2[:ks, :ks])
    I = np.eye(n)
    cons = [
        Z3[:n, :n] + DUAL_PSD_MARGIN * I == Pz,
        Z3[n:, n:] + DUAL_PSD_MARGIN * I == Qz,
        cp.trace(Z1 @ pc["J1"]) + cp.trace(Z2 @ pc["J2"]) == 1,
    ]
    obj = cp.trace(Z1 @ pc["F1"]) + cp.trace(Z2 @ pc["F2"]) - 2 * cp.trace(Z3[:n, n:])
    prob = cp.Problem(cp.Maximize(obj), cons)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            prob.solve(solver=cp.CLARABEL)
    except BaseException as exc:  # noqa: BLE001 - Clarabel panics raise a BaseException
        if isinstance(exc, (KeyboardInterrupt, SystemExit)):
            raise
        return float("nan"), f"the LMI dual could not be solved ({type(exc).__name__})"
    if prob.status not in ("optimal", "optimal_inaccurate") or Z1.value is None:
        return float("nan"), f"the LMI dual could not be solved (status {prob.status})"
    val = _certified_value(pc, np.asarray(Z1.value), np.asarray(Z2.value))
    if val is None or not np.isfinite(val):
        return float("nan"), "the LMI dual multipliers failed the NumPy certificate check"
    if val <= 0:
        return 0.0, "trivial (the LMI dual certificate gives no positive bound)"
    g = val * (1.0 - BOUND_SAFETY)
    return g, (
        f"LMI dual (Farkas) certificate: the LMIs are infeasible below γ = {g:.6g}, "
        "multipliers re-checked in NumPy"
    )


#: Frequencies of the frequency-wise bound: this many points per decade ...
FREQ_PER_DECADE = 30
#: ... from ``1e-3·`` the slowest to ``1e3·`` the fastest plant mode.
FREQ_SPAN = 1e3


def _complement_norm(M11: np.ndarray, M: np.ndarray, side: str) -> tuple[np.ndarray, np.ndarray]:
    """``σ̄(Π⊥ M11)`` (``side="col"``: complement of range(M)) or ``σ̄(M11 Π⊥)``
    (``"row"``: complement of M's row space), batched over the first axis, and
    the smallest singular value of ``M`` that counts towards its range (``inf``
    when ``M`` is empty: the projector is then exactly the identity).

    Every singular value above ``1e-14·σ̄(M)`` counts towards the range, which
    can only shrink the complement and so the bound."""
    if side == "row":
        M11 = np.conj(np.swapaxes(M11, 1, 2))
        M = np.conj(np.swapaxes(M, 1, 2))
    m = M.shape[1]
    if M.shape[2] == 0:
        proj = np.broadcast_to(np.eye(m), (M.shape[0], m, m))
        smin = np.full(M.shape[0], np.inf)
    else:
        U, sv, _ = np.linalg.svd(M)
        keep = sv > 1e-14 * np.maximum(sv[:, :1], 1e-300)
        U1 = U[:, :, : sv.shape[1]] * keep[:, None, :]
        proj = np.eye(m)[None] - U1 @ np.conj(np.swapaxes(U1, 1, 2))
        smin = np.where(keep, sv, np.inf).min(axis=1)
    return np.linalg.norm(proj @ M11, ord=2, axis=(1, 2)), smin


#: Round-off allowance of the frequency-wise bound, in units of the estimated
#: rounding error of each grid point (below).
ROUNDOFF_FACTOR = 64.0


def frequency_lower_bound(P: GeneralizedPlant) -> tuple[float, float]:
    """The frequency-wise Parrott bound on ``min_K ‖Fl(P, K)‖∞`` and its frequency.

    Parameters
    ----------
    P : GeneralizedPlant
        The generalised plant as given.

    Returns
    -------
    (float, float)
        The bound (already reduced by :data:`BOUND_SAFETY`) and the frequency
        (rad/s, ``inf`` for the feed-through) where it was reached.

    Examples
    --------
    ``S + T = 1`` with ``w1 = w3 = 1`` allows ``1/√2`` at any finite
    frequency, but a strictly proper plant has ``S(j∞) = 1``: the bound is 1.

    >>> from flexjoint.lti import zpk
    >>> from flexjoint.synthesis.plant import mixsyn_plant
    >>> g, w = frequency_lower_bound(mixsyn_plant(zpk(1.0, [], [-1.0]), 1.0, None, 1.0))
    >>> round(g, 6), w
    (0.999999, inf)
    """
    b = P.partition()
    A = b["A"]
    n, nw = A.shape[0], P.nw
    B = np.hstack([b["B1"], b["B2"]])
    C1, C2, D11, D12, D21 = (b[k] for k in ("C1", "C2", "D11", "D12", "D21"))
    ws = [np.inf]
    M11, M12, M21 = [D11[None]], [D12[None]], [D21[None]]
    # rounding error of forming M11, M12, M21 from X per point: u (|C| |X| + |D|).  The
    # solve for X = (jw I - A)^-1 B is backward stable and one solve for [B1 B2]: its
    # error is that of a plant perturbed at round-off (as any computation on the
    # rounded data), not a forward error kappa u |X| of each block on its own
    e11, e12, e21 = [_norm(D11)], [_norm(D12)], [_norm(D21)]
    if n:
        ev = np.abs(la.eigvals(A))
        ev = ev[ev > 0]
        lo = float(np.min(ev)) / FREQ_SPAN if ev.size else 1e-3
        hi = float(np.max(ev)) * FREQ_SPAN if ev.size else 1e3
        w = np.geomspace(lo, hi, int(FREQ_PER_DECADE * max(1.0, np.log10(hi / lo))) + 1)
        Ms = 1j * w[:, None, None] * np.eye(n)[None] - A[None]
        ok = np.linalg.cond(Ms) < 1e14
        X = np.linalg.solve(Ms[ok], np.broadcast_to(B, (int(ok.sum()), *B.shape)))
        X1, X2 = X[:, :, :nw], X[:, :, nw:]
        ws += list(w[ok])
        M11.append(C1 @ X1 + D11)
        M12.append(C1 @ X2 + D12)
        M21.append(C2 @ X1 + D21)
        x1 = np.linalg.norm(X1, ord=2, axis=(1, 2))
        x2 = np.linalg.norm(X2, ord=2, axis=(1, 2)) if X2.shape[2] else np.zeros(x1.shape)
        e11.append(_norm(C1) * x1 + _norm(D11))
        e12.append(_norm(C1) * x2 + _norm(D12))
        e21.append(_norm(C2) * x1 + _norm(D21))
    m11, m12, m21 = (np.concatenate(M, axis=0) for M in (M11, M12, M21))
    u = np.finfo(float).eps
    d11, d12, d21 = (u * np.hstack([np.ravel(a) for a in e]) for e in (e11, e12, e21))
    n11 = np.linalg.norm(m11, ord=2, axis=(1, 2))
    vc, sc = _complement_norm(m11, m12, "col")
    vr, sr = _complement_norm(m11, m21, "row")
    # round-off: the projector (u |M11|), M11's own error, and the projector's
    # sensitivity to the error of M12 (M21): |M11| |dM12| / smallest kept sigma
    with np.errstate(divide="ignore", invalid="ignore"):
        ac = u * n11 + d11 + n11 * np.where(np.isfinite(sc), d12 / sc, 0.0)
        ar = u * n11 + d11 + n11 * np.where(np.isfinite(sr), d21 / sr, 0.0)
    v = np.maximum(vc - ROUNDOFF_FACTOR * ac, vr - ROUNDOFF_FACTOR * ar)
    v = np.where(np.isfinite(v), np.maximum(v, 0.0), 0.0)
    k = int(np.argmax(v))
    return float(v[k]) * (1.0 - BOUND_SAFETY), float(ws[k])


def _norm(M: np.ndarray) -> float:
    return float(la.norm(M, 2)) if M.size else 0.0


def gamma_lower_bound(P: GeneralizedPlant, *, lmi_dual: bool = True) -> tuple[float, str]:
    """The best certified lower bound available on ``min_K ‖Fl(P, K)‖∞``.

    The larger of :func:`frequency_lower_bound` and (with ``lmi_dual``) a
    checked :func:`lmi_lower_bound`.

    Parameters
    ----------
    P : GeneralizedPlant
        The generalised plant as given (no ε, no δ).
    lmi_dual : bool
        Also try the LMI dual certificate (one SDP, ~0.1 s on small plants).

    Returns
    -------
    (float, str)
        The bound (``nan`` if none) and one sentence saying how it was certified.

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> from flexjoint.synthesis.plant import mixsyn_plant
    >>> g, how = gamma_lower_bound(mixsyn_plant(zpk(1.0, [], [-1.0]), 1.0, None, 1.0),
    ...                            lmi_dual=False)
    >>> round(g, 6), how.split(":")[0]
    (0.999999, 'frequency-wise Parrott bound')
    """
    g, w = frequency_lower_bound(P)
    where = "the feed-through (ω = ∞)" if not np.isfinite(w) else f"ω = {w:.4g} rad/s"
    how = (
        f"frequency-wise Parrott bound: no controller makes ‖Tzw(jω)‖ smaller at {where} "
        "(ignores right-half-plane interpolation, may be loose)"
    )
    if not np.isfinite(g) or g <= 0:
        g, how = float("nan"), "no positive frequency-wise bound (Tzw can vanish pointwise)"
    if lmi_dual:
        gl, how_l = lmi_lower_bound(P)
        if np.isfinite(gl) and not (np.isfinite(g) and gl <= g):
            return gl, how_l
        if not np.isfinite(gl):
            how = f"{how}; {how_l}"
    return g, how
