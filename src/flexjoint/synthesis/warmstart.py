"""Coordinates for the LMI solver from a feasible controller (docs/method.md#gamma-interval).

When the LMI steps fail in the plant's own (balanced, frequency-scaled)
coordinates — ``R, S`` spanning ten or more decades, which Clarabel cannot
resolve — a second attempt starts from a controller that is known to work:
the central controller of :mod:`.central` (computed on the ε-regularised,
δ-shifted plant, but its closed loop is formed on the plant as given).

From its closed loop ``(Acl, Bcl, Ccl, Dcl)`` with achieved norm ``γc`` the
bounded-real Riccati equation at ``γ = WARM_RELAX·γc`` gives a Lyapunov matrix
``Xcl``; its plant block ``S = Xcl₁₁`` and the plant block ``R = (Xcl⁻¹)₁₁``
satisfy the LMIs of :mod:`.lmi` at that γ (Gahinet & Apkarian 1994, the
projection lemma run backwards).  Balancing the states on that ``(R, S)``
puts the LMI variables at order one, and ``γc`` is a feasible upper bracket of
the γ search (the LMIs are feasible at every γ above an achieved norm).
Only the coordinates and the bracket are taken from the central controller:
the LMI controller is still built from the LMIs.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg as la

from ..errors import FlexjointError, SynthesisError
from ..lti import hinf_norm, is_stable
from .plant import GeneralizedPlant

__all__ = ["WARM_RELAX", "WarmStart", "warm_start"]

#: The Lyapunov matrix is taken from the bounded-real Riccati equation at
#: ``WARM_RELAX`` times the central controller's achieved norm ...
WARM_RELAX = 1.05
#: ... or, if that Hamiltonian's stable subspace cannot be separated (closed-loop
#: poles at −1e-5 rad/s give Hamiltonian eigenvalues ±1e-5), at these multiples.
WARM_RELAX_LADDER = (WARM_RELAX, 1.5, 4.0)


@dataclass(frozen=True)
class WarmStart:
    """A feasible point of the LMIs in the scaled coordinates of :func:`.lmi._scale`.

    Attributes
    ----------
    R, S : numpy.ndarray
        Plant blocks of the closed-loop Lyapunov matrix and of its inverse.
    gamma : float
        The central controller's achieved norm on the plant as given.
    """

    R: np.ndarray
    S: np.ndarray
    gamma: float


def _scaled_closed_loop(sc, K: control.StateSpace):
    """Closed loop of the scaled plant ``sc`` with ``K`` mapped to its signals
    (``u = su u'``, ``y' = y/sy``, ``s = w0 s'``)."""
    w0 = sc.w0
    AK = np.asarray(K.A, dtype=float) / w0
    BK = np.asarray(K.B, dtype=float) / np.sqrt(w0) * sc.sy
    CK = np.asarray(K.C, dtype=float) / np.sqrt(w0) / sc.su
    DK = np.asarray(K.D, dtype=float) * sc.sy / sc.su
    A, B1, B2, C1, C2 = sc.A, sc.B1, sc.B2, sc.C1, sc.C2
    D11, D12, D21 = sc.D11, sc.D12, sc.D21
    Acl = np.block([[A + B2 @ DK @ C2, B2 @ CK], [BK @ C2, AK]])
    Bcl = np.vstack([B1 + B2 @ DK @ D21, BK @ D21])
    Ccl = np.hstack([C1 + D12 @ DK @ C2, D12 @ CK])
    Dcl = D11 + D12 @ DK @ D21
    return Acl, Bcl, Ccl, Dcl


def _brl_solution(Acl, Bcl, Ccl, Dcl, g: float) -> tuple[np.ndarray | None, str]:
    """Stabilising solution of the bounded-real Riccati equation at ``g``
    (ordered Schur form; no imaginary-axis tolerance test: slow closed-loop
    poles are legitimate here), nudged into the interior, or ``(None, why)``."""
    B, C, D = Bcl / np.sqrt(g), Ccl / np.sqrt(g), Dcl / g
    n = Acl.shape[0]
    try:
        Ri = la.inv(np.eye(D.shape[1]) - D.T @ D)
    except la.LinAlgError:
        return None, "I − DᵀD singular"
    Ah = Acl + B @ Ri @ D.T @ C
    Q = C.T @ (np.eye(D.shape[0]) + D @ Ri @ D.T) @ C
    H = np.block([[Ah, B @ Ri @ B.T], [-Q, -Ah.T]])
    _, Z, sdim = la.schur(H, output="real", sort="lhp")
    if sdim != n:
        return None, f"Hamiltonian has {sdim} stable eigenvalues, not {n}"
    X1, X2 = Z[:n, :n], Z[n:, :n]
    if np.linalg.cond(X1) > 1e14:
        return None, "stable subspace not a graph"
    X = la.solve(X1.T, X2.T).T
    X = 0.5 * (X + X.T)
    # the stabilising solution is the smallest: nudge it into the interior
    X = X + 1e-9 * max(1.0, float(la.norm(X, 2))) * np.eye(n)
    if not np.all(np.isfinite(X)) or np.min(la.eigvalsh(X)) <= 0:
        return None, "closed-loop Lyapunov matrix not positive definite"
    return X, ""


def warm_start(P: GeneralizedPlant, sc) -> WarmStart:
    """A feasible ``(R, S)`` and an upper bracket from the central controller.

    Parameters
    ----------
    P : GeneralizedPlant
        The plant as given (the LMIs design for ``y − D22 u``, so the central
        controller is mapped to those signals first).
    sc : lmi._Scaled
        The scaled plant of :func:`.lmi._scale`.

    Returns
    -------
    WarmStart

    Raises
    ------
    SynthesisError
        No central controller, an unstable closed loop or no Riccati solution.

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> from flexjoint.synthesis.plant import mixsyn_plant
    >>> from flexjoint.synthesis.lmi import _scale
    >>> P = mixsyn_plant(zpk(1.0, [], [-1.0]), zpk(0.5, [-1.0], [-1e-3]), None, 0.5)
    >>> ws = warm_start(P, _scale(P))
    >>> ws.R.shape, bool(0.4 < ws.gamma < 1.0)
    ((2, 2), True)
    """
    from .central import solve_central

    try:
        K = solve_central(P).controller
    except (FlexjointError, la.LinAlgError, ValueError, ArithmeticError) as exc:
        # a numerical failure of the central formulas (e.g. non-finite data) is
        # no central controller here, not a crash of the LMI solver
        raise SynthesisError(f"warm start: no central controller ({exc})") from exc
    D22 = P.partition()["D22"]
    if np.any(D22):
        # the LMIs design K0 for y0 = y − D22 u: K0 = K (I − D22 K)⁻¹
        try:
            K = control.feedback(K, control.ss([], [], [], D22), sign=1)
        except ValueError as exc:
            raise SynthesisError("warm start: I − D22·K singular") from exc
    Acl, Bcl, Ccl, Dcl = _scaled_closed_loop(sc, K)
    T = control.ss(Acl, Bcl, Ccl, Dcl)
    if not is_stable(T):
        raise SynthesisError("warm start: the central closed loop is not stable")
    try:
        gc = float(hinf_norm(T).value)
    except (la.LinAlgError, ValueError, ArithmeticError) as exc:
        raise SynthesisError(f"warm start: the central closed loop's norm failed ({exc})") from exc
    if not np.isfinite(gc) or gc <= 0:
        raise SynthesisError(f"warm start: the central closed loop's norm is {gc:g}")
    why = ""
    for f in WARM_RELAX_LADDER:
        X, why = _brl_solution(Acl, Bcl, Ccl, Dcl, f * gc)
        if X is not None:
            break
    else:
        raise SynthesisError(f"warm start: bounded-real Riccati failed ({why})")
    m = sc.A.shape[0]
    return WarmStart(R=la.inv(X)[:m, :m], S=X[:m, :m], gamma=gc)
