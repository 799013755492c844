"""Numpy re-check of a Lyapunov certificate of an affine LPV system, in its original states.

Independent of the solver: the LMI blocks are rebuilt from ``P(p) = P0 + p P1``
and the ORIGINAL matrices on a dense ``p`` grid, both signs of the rate, and
their eigenvalues measured; the ``p^2`` (multi-convexity) coefficient bounds
what the grid leaves open between its points.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .lpv import AffineLPV

__all__ = [
    "RECHECK_MARGIN",
    "RECHECK_POINTS",
    "Recheck",
    "decay_and_cond",
    "lmi_blocks",
    "recheck",
]

#: The re-check passes when every LMI block, normalised by ONE fixed diagonal
#: congruence ``D M D`` (``D = |diag M(p_mid)|^-1/2``, computed from the block
#: itself in the original states), has its largest eigenvalue below
#: ``-RECHECK_MARGIN``, and ``D_P P(p) D_P`` its smallest above it. ``eigvalsh``
#: errs by ~n eps ~1e-14 on such a unit-diagonal matrix; 1e-10 is far above that
#: and far below the margins a solver leaves (~STRICT_MARGIN).
RECHECK_MARGIN = 1e-10
#: Number of ``p`` values of the re-check grid (both ends included).
RECHECK_POINTS = 64


def _jacobi(M: np.ndarray) -> np.ndarray | None:
    """``|diag M|^-1/2`` for a block that should be negative definite (None if not)."""
    d = -np.diag(M)
    return None if np.any(d <= 0) else 1.0 / np.sqrt(d)


def _eig_scaled(M: np.ndarray, s: np.ndarray) -> np.ndarray:
    return np.linalg.eigvalsh(s[:, None] * M * s[None, :])


@dataclass(frozen=True)
class Recheck:
    """The numpy re-check of a certificate in the original states.

    Attributes
    ----------
    passed : bool
    lmi_max : float
        Largest eigenvalue of any LMI block on the grid (raw, original units).
    lmi_max_rel : float
        The same after the fixed congruence ``D M D`` of ``RECHECK_MARGIN``.
    p_min, p_min_rel : float
        Smallest eigenvalue of ``P(p)`` on the grid, raw and normalised.
    multiconvex_rel : float
        Smallest eigenvalue of the (normalised) ``p^2`` coefficient: ``>= 0`` up
        to solver accuracy.
    bound : float
        A bound on the normalised largest eigenvalue over the WHOLE interval:
        ``lmi_max_rel + max(0, -multiconvex_rel) h^2 / 4`` with ``h`` the grid
        step (a quadratic ``x^T M(p) x`` with curvature ``>= -c`` exceeds its
        chord between neighbouring grid points ``a, b`` by at most
        ``c (p - a)(b - p) <= c h^2 / 4``). ``passed`` requires it ``< 0``.
    worst_p : float
        Where ``lmi_max_rel`` is attained.
    npoints : int
    p_grid : ndarray, shape (npoints,)
    lmi_grid : ndarray, shape (npoints, 2)
        Normalised largest eigenvalue of the block at each ``p``, for
        ``p' = -rate`` and ``+rate``.
    P_grid : ndarray, shape (npoints,)
        Normalised smallest eigenvalue of ``P(p)``.

    Raw eigenvalues in the original states are reported but not trusted:
    ``eigvalsh`` errs by ``eps ||M||``, and for a 14-state loop with fast filters
    it returned a largest eigenvalue of +4e18 and a P eigenvalue of -3e15 for a
    certificate whose normalised blocks are definite with margin ~1e-4.
    """

    passed: bool
    lmi_max: float
    lmi_max_rel: float
    p_min: float
    p_min_rel: float
    multiconvex_rel: float
    bound: float
    worst_p: float
    npoints: int
    p_grid: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    lmi_grid: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)), repr=False)
    P_grid: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)

    def summary(self) -> str:
        """One line."""
        return (
            f"re-check {'passed' if self.passed else 'FAILED'} on {self.npoints} p values: "
            f"max eig {self.lmi_max:.3g} (normalised {self.lmi_max_rel:.3g}"
            f" at p={self.worst_p:.4g}),"
            f" min eig P {self.p_min:.3g} (normalised {self.p_min_rel:.3g}),"
            f" multi-convexity {self.multiconvex_rel:.3g}, bound {self.bound:.3g}"
        )


def lmi_blocks(
    lpv: AffineLPV,
    P0: np.ndarray,
    P1: np.ndarray,
    p: float,
    sign: float,
    rate: float,
    gamma: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The LMI block at ``p`` and ``p' = sign * rate``, and ``P(p)``, original states.

    Stability: ``A^T P + P A + p' P1``. With ``gamma``: the bounded-real block
    ``[[A^T P + P A + p' P1, P B, C^T], [B^T P, -gamma I, D^T], [C, D, -gamma I]]``.

    Parameters
    ----------
    lpv : AffineLPV
    P0, P1 : ndarray
    p, sign, rate : float
    gamma : float, optional

    Returns
    -------
    block, P : ndarray
        Both symmetrised.

    Examples
    --------
    >>> lpv = AffineLPV.autonomous([[-1.0]], [[0.0]], 0.0, 1.0)
    >>> lmi_blocks(lpv, np.eye(1), np.zeros((1, 1)), 0.5, 1.0, 0.0)[0].tolist()
    [[-2.0]]
    """
    sg = sign
    A, B, C, D = lpv.at(p)
    P = P0 + p * P1
    L = A.T @ P + P @ A + sg * rate * P1
    if gamma is None:
        return 0.5 * (L + L.T), 0.5 * (P + P.T)
    m, q = lpv.ninputs, lpv.noutputs
    M = np.block([[L, P @ B, C.T], [B.T @ P, -gamma * np.eye(m), D.T], [C, D, -gamma * np.eye(q)]])
    return 0.5 * (M + M.T), 0.5 * (P + P.T)


def recheck(
    lpv: AffineLPV,
    P0: np.ndarray,
    P1: np.ndarray,
    rate: float,
    gamma: float | None = None,
    npoints: int = RECHECK_POINTS,
) -> Recheck:
    """Re-check ``P(p) = P0 + p P1`` with numpy on a ``p`` grid, original states.

    Parameters
    ----------
    lpv : AffineLPV
    P0, P1 : ndarray
        The Lyapunov matrices in the original states.
    rate : float
        The rate bound ``|p'| <= rate`` (both signs are checked).
    gamma : float, optional
        Check the bounded-real inequality at this gain instead of stability.
    npoints : int
        Grid size (both vertices included).

    Returns
    -------
    Recheck

    Examples
    --------
    >>> lpv = AffineLPV.autonomous([[-1.0]], [[0.0]], 0.0, 1.0)
    >>> recheck(lpv, np.eye(1), np.zeros((1, 1)), 0.0).passed
    True
    """
    pm = 0.5 * (lpv.p_lo + lpv.p_hi)
    Mm, Pm = lmi_blocks(lpv, P0, P1, pm, 1.0, rate, gamma)
    sM, sP = _jacobi(Mm), _jacobi(-Pm)
    grid = lpv.grid(npoints)
    nan = float("nan")
    if sM is None or sP is None:  # a non-negative diagonal: not definite
        return Recheck(False, nan, float("inf"), nan, -float("inf"), nan, float("inf"), pm, 0)
    lmi_max, p_min = -np.inf, np.inf
    lmi_grid, P_grid = np.empty((len(grid), 2)), np.empty(len(grid))
    for i, p in enumerate(grid):
        for j, sg in enumerate((-1.0, 1.0)):
            M, P = lmi_blocks(lpv, P0, P1, p, sg, rate, gamma)
            lmi_max = max(lmi_max, float(np.linalg.eigvalsh(M)[-1]))
            lmi_grid[i, j] = _eig_scaled(M, sM)[-1]
        p_min = min(p_min, float(np.linalg.eigvalsh(P)[0]))
        P_grid[i] = _eig_scaled(P, sP)[0]
    k = int(np.argmax(lmi_grid.max(axis=1)))
    lmi_rel, worst, p_rel = float(lmi_grid[k].max()), float(grid[k]), float(P_grid.min())
    # the p^2 coefficient of the block: A1^T P1 + P1 A1 (and P1 B1 for a gain)
    n = lpv.nstates
    M2 = np.zeros_like(Mm)
    M2[:n, :n] = lpv.A1.T @ P1 + P1 @ lpv.A1
    if gamma is not None:
        m = lpv.ninputs
        M2[:n, n : n + m] = P1 @ lpv.B1
        M2[n : n + m, :n] = (P1 @ lpv.B1).T
    mc = float(_eig_scaled(0.5 * (M2 + M2.T), sM)[0])
    # between two neighbouring grid points the block exceeds its chord (<= the
    # larger end value) by at most c h^2 / 4, h the grid step
    h = (lpv.p_hi - lpv.p_lo) / (len(grid) - 1)
    bound = lmi_rel + max(0.0, -mc) * h**2 / 4.0
    passed = bound < -RECHECK_MARGIN and p_rel > RECHECK_MARGIN
    return Recheck(
        bool(passed), lmi_max, lmi_rel, p_min, p_rel, mc, bound, worst, len(grid),
        grid, lmi_grid, P_grid,
    )  # fmt: skip


def decay_and_cond(
    lpv: AffineLPV, P0: np.ndarray, P1: np.ndarray, rate: float, t: np.ndarray | None = None
) -> tuple[float, float]:
    """Guaranteed decay rate of ``V = x^T P(p) x`` and the conditioning of ``P(p)``.

    Parameters
    ----------
    lpv : AffineLPV
    P0, P1 : ndarray
        ``P(p) = P0 + p P1`` in the original states (must be positive definite).
    rate : float
        ``|p'| <= rate`` (both signs on the grid).
    t : ndarray, optional
        A diagonal state scaling (``AffineLPV.balanced``): ``cond(T P T)`` is
        reported, since the physical states' units alone make ``cond(P)`` ~1e10
        for the motor-link loop.

    Returns
    -------
    decay : float
        ``a`` with ``V' <= -2 a V`` on the grid (generalised eigenvalues).
    cond : float
        The largest ``cond(T P(p) T)`` on the grid.

    Examples
    --------
    >>> lpv = AffineLPV.autonomous([[-1.0]], [[0.0]], 0.0, 1.0)
    >>> decay_and_cond(lpv, np.eye(1), np.zeros((1, 1)), 0.0)
    (1.0, 1.0)
    """
    import scipy.linalg as la

    t = np.ones(lpv.nstates) if t is None else np.asarray(t, dtype=float)
    worst, cond = -np.inf, 1.0
    for p in lpv.grid(RECHECK_POINTS):
        for sg in (-1.0, 1.0):
            L, P = lmi_blocks(lpv, P0, P1, p, sg, rate)
            worst = max(worst, float(la.eigh(L, P, eigvals_only=True)[-1]))
        cond = max(cond, float(np.linalg.cond(t[:, None] * P * t[None, :])))
    return -0.5 * worst, cond
