"""The LMIs behind :mod:`.certificate`, set up on a normalised problem and solved
with cvxpy + Clarabel.

:class:`Normalised` holds the balanced system (``AffineLPV.balanced("lyapunov")``)
with the parameter centred, ``p = pc + ps th`` with ``th`` in ``[-1, 1]``, and
time scaled by the geometric mean of the slowest and fastest vertex modes;
:func:`solve_lmis` builds the vertex conditions (both signs of the rate, the
multi-convexity condition on the ``th^2`` term) and solves them.
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.linalg as la

from .lpv import AffineLPV

__all__ = ["GAIN_P_BOUND", "SOLVER_LADDER", "STRICT_MARGIN", "Normalised", "solve_lmis"]

#: Stability LMIs are homogeneous in P, so they are normalised without loss:
#: ``P >= I`` and ``A^T P + P A (+- rate P1) <= -I`` (in the normalised time),
#: minimising ``kappa`` with ``P <= kappa I``.
#: The bounded-real LMI is not homogeneous; there ``STRICT_MARGIN`` is its
#: strictness (``M <= -STRICT_MARGIN I``, ``P >= STRICT_MARGIN I``): 100x above
#: Clarabel's ~1e-8 feasibility tolerance, negligible next to O(1) entries.
STRICT_MARGIN = 1e-6
#: Upper bound on the normalised ``P`` of the bounded-real LMI: keeps the problem
#: bounded so that Clarabel reports an infeasible gain problem as infeasible
#: instead of diverging (it returned NumericalError without it); it only binds
#: if the balanced certificate needs ``cond(P) > 1e12``.
GAIN_P_BOUND = 1e6
#: Clarabel settings tried in turn when a solve ends in NumericalError: the
#: interior point stalls near the optimum of kappa (or gamma) on stiff loops, and
#: a looser duality GAP only costs optimality (conditioning of P, or a slightly
#: larger gamma); feasibility is left at Clarabel's default and the numpy
#: re-check is the guard in every case.
SOLVER_LADDER: tuple[dict[str, float], ...] = (
    {},
    {"tol_gap_rel": 1e-5, "tol_gap_abs": 1e-5},
    {"tol_gap_rel": 1e-3, "tol_gap_abs": 1e-3},
)
_OK = ("optimal", "optimal_inaccurate")


class Normalised:
    """The balanced, centred, time-normalised problem the LMIs are solved on.

    Parameters
    ----------
    lpv : AffineLPV
    gain : bool
        Also scale all states by one factor for the bounded-real LMI.

    Examples
    --------
    >>> nz = Normalised(AffineLPV.autonomous([[0, 1], [0, -2]], [[0, 0], [-1, 0]], 1.0, 4.0))
    >>> round(nz.w, 6), nz.pc, nz.ps  # vertex modes |s| = 1 (p = 1) and 2 (p = 4)
    (1.414214, 2.5, 1.5)
    """

    def __init__(self, lpv: AffineLPV, gain: bool = False) -> None:
        self.lpv = lpv
        scaled, self.t = lpv.balanced("lyapunov")
        self.pc, self.ps = 0.5 * (lpv.p_lo + lpv.p_hi), 0.5 * (lpv.p_hi - lpv.p_lo)
        # time scale: geometric mean of the slowest and fastest vertex modes, so
        # that "-I" in the stability LMIs is neither negligible for the fast
        # modes nor huge for the slow ones (the largest ||A|| made Clarabel stall)
        ev = np.abs(np.concatenate([np.linalg.eigvals(scaled.at(p)[0]) for p in self.ends]))
        ev = ev[ev > 1e-12 * max(ev.max(initial=0.0), 1e-300)]
        self.w = float(np.sqrt(ev.min() * ev.max())) if ev.size else 1.0
        if gain:
            # the bounded-real P is not homogeneous: its size is set by C (P ~ the
            # observability Gramian / gamma). One common state factor brings that
            # Gramian's mean diagonal (normalised time, mid-range) to 1, so that
            # STRICT_MARGIN and GAIN_P_BOUND mean the same for every loop
            A, _, C, _ = scaled.at(0.5 * (lpv.p_lo + lpv.p_hi))
            if np.any(C) and np.all(np.linalg.eigvals(A).real < 0):
                Wo = la.solve_continuous_lyapunov(A.T / self.w, -C.T @ C)
                c = 2.0 ** np.round(-0.5 * np.log2(np.mean(np.diag(Wo))))
                scaled, self.t = scaled.transformed(np.full(lpv.nstates, c)), self.t * c
        s, w = scaled, self.w
        self.Ac, self.Ad = (s.A0 + self.pc * s.A1) / w, self.ps * s.A1 / w
        self.Bc, self.Bd = (s.B0 + self.pc * s.B1) / w, self.ps * s.B1 / w
        self.Cc, self.Cd = s.C0 + self.pc * s.C1, self.ps * s.C1
        self.Dc, self.Dd = s.D0 + self.pc * s.D1, self.ps * s.D1

    @property
    def ends(self) -> tuple[float, float]:
        return self.lpv.p_lo, self.lpv.p_hi

    def theta_rate(self, rate: float) -> float:
        return rate / (self.ps * self.w)

    def original(self, Q0: np.ndarray, Q1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``P0, P1`` in the original states and ``p`` (V = x^T P x keeps its units)."""
        ti = 1.0 / self.t
        P1 = ti[:, None] * Q1 * ti[None, :] / (self.ps * self.w)
        P0 = ti[:, None] * Q0 * ti[None, :] / self.w - self.pc * P1
        return 0.5 * (P0 + P0.T), 0.5 * (P1 + P1.T)


def solve_lmis(nz: Normalised, rate: float, *, common: bool, gain: bool, grid: int = 0):
    """Solve the LMIs of :mod:`.certificate` on ``nz``.

    Parameters
    ----------
    nz : Normalised
    rate : float
        ``|p'|`` bound in the original units.
    common : bool
        One ``P`` (``P1 = 0``, any rate).
    gain : bool
        Bounded-real LMI (minimise gamma) instead of stability (minimise kappa).
    grid : int
        Stability with ``P(p)`` (not common, not gain) only: ``>= 2`` imposes the
        LMIs at ``grid`` evenly spaced ``th`` instead of the two vertices and
        relaxes multi-convexity to a bounded curvature, ``th^2`` coefficient
        ``>= -(2/h^2) I`` (``h`` the grid step): between two grid points the block
        then exceeds its chord (``<= -I``) by at most ``I/2``. 0: the vertices.

    Returns
    -------
    status : str
    Q0, Q1 : ndarray or None
        ``P(th) = Q0 + th Q1`` in the normalised states (None if not solved).
    objective : float

    Examples
    --------
    >>> nz = Normalised(AffineLPV.autonomous([[0, 1], [0, -2]], [[0, 0], [-1, 0]], 1.0, 4.0))
    >>> solve_lmis(nz, 0.0, common=True, gain=False)[0]
    'optimal'
    """
    import cvxpy as cp

    n, m, q = nz.lpv.nstates, nz.lpv.ninputs, nz.lpv.noutputs
    r = nz.theta_rate(rate)
    I = np.eye(n)
    Q0 = cp.Variable((n, n), symmetric=True)
    Q1 = np.zeros((n, n)) if common else cp.Variable((n, n), symmetric=True)
    obj = cp.Variable()
    cons = []
    sym = lambda M: 0.5 * (M + M.T)  # noqa: E731
    gridded = grid >= 2 and not common and not gain
    thetas = np.linspace(-1.0, 1.0, grid) if gridded else (-1.0, 1.0)
    for th in thetas:
        A = nz.Ac + th * nz.Ad
        Q = Q0 + th * Q1
        signs = (0.0,) if common or r == 0 else (-1.0, 1.0)  # no duplicate LMIs
        for sg in signs:
            L = A.T @ Q + Q @ A + sg * r * Q1
            if not gain:
                cons.append(sym(L) << -I)
                continue
            B, C, D = nz.Bc + th * nz.Bd, nz.Cc + th * nz.Cd, nz.Dc + th * nz.Dd
            M = cp.bmat(
                [
                    [L, Q @ B, C.T],
                    [B.T @ Q, -obj * np.eye(m), D.T],
                    [C, D, -obj * np.eye(q)],
                ]
            )
            cons.append(sym(M) << -STRICT_MARGIN * np.eye(n + m + q))
        if common and th > 0:
            continue  # P is the same at both vertices: no duplicate constraints
        if gain:
            cons += [Q >> STRICT_MARGIN * I, Q << GAIN_P_BOUND * I]
        elif not gridded or abs(th) == 1.0:  # P(th) is affine: the ends suffice
            cons += [Q >> I, Q << obj * I]
    if not common:
        M2 = nz.Ad.T @ Q1 + Q1 @ nz.Ad
        if gain and m and np.any(nz.Bd):
            M2 = cp.bmat([[M2, Q1 @ nz.Bd], [nz.Bd.T @ Q1, np.zeros((m, m))]])
        h = 2.0 / (grid - 1) if gridded else 0.0
        cons.append(sym(M2) >> (-(2.0 / h**2) * I if gridded else 0))
    prob = cp.Problem(cp.Minimize(obj), cons)
    status = "not solved"
    for rung, opts in enumerate(SOLVER_LADDER):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                prob.solve(solver=cp.CLARABEL, **opts)
        except cp.error.SolverError:
            status = f"solver NumericalError (tolerances {rung + 1}/{len(SOLVER_LADDER)})"
            continue
        status = (
            prob.status if rung == 0 else f"{prob.status} (gap tolerance {opts['tol_gap_rel']:g})"
        )
        break
    if prob.status not in _OK or Q0.value is None:
        return status, None, None, float("inf")
    Q1v = np.zeros((n, n)) if common else Q1.value
    return status, Q0.value, Q1v, float(obj.value)
