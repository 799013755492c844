"""Lyapunov certificates for an affine LPV loop: stability and L2 gain under a rate bound.

With ``A(p) = A0 + p A1`` on ``[p_lo, p_hi]`` and ``|p'| <= rate``:

* :func:`quadratic_stability` — one ``P`` for all ``p`` (any rate of variation);
* :func:`rate_certificate` — ``P(p) = P0 + p P1`` with
  ``A(p)^T P(p) + P(p) A(p) +- rate P1 < 0``. The ``p^2`` term ``p^2 (A1^T P1 +
  P1 A1)`` makes the condition quadratic in ``p``; requiring that term to be
  positive semidefinite (multi-convexity) makes ``x^T (...) x`` convex in ``p``
  for every ``x``, so negativity at the two vertices implies it on the whole
  interval (Gahinet, Apkarian & Chilali, "Affine parameter-dependent Lyapunov
  functions and real parametric uncertainty", IEEE TAC 41(3), 1996). ``P'`` is
  affine in ``p'``, so the two signs of the rate are its vertices;
* :func:`max_certified_rate` — the largest rate certified (bisection);
* :func:`l2_gain` / :func:`l2_gain_curve` — the bounded-real lemma with the same
  ``P(p)``: an upper bound on the L2 gain of ``w -> z`` for every ``p(t)`` with
  ``|p'| <= rate``; the frozen H-infinity norms are a lower bound.

The LMIs are solved (cvxpy + Clarabel) on the balanced system
(``AffineLPV.balanced("lyapunov")``) with the parameter centred (``p = pc + ps
th``, ``th`` in ``[-1, 1]``) and time normalised by the geometric mean of the
slowest and fastest vertex modes. Every certificate is then RE-CHECKED with numpy in the
original coordinates on a dense ``p`` grid (both signs of the rate); a certificate
whose re-check fails is reported as not certified.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .lmi import Normalised, solve_lmis
from .lpv import AffineLPV
from .recheck import RECHECK_POINTS, Recheck, decay_and_cond, recheck

__all__ = [
    "MONOTONE_RTOL",
    "RATE_RTOL",
    "GainCertificate",
    "GainCurve",
    "RateResult",
    "StabilityCertificate",
    "l2_gain",
    "l2_gain_curve",
    "max_certified_rate",
    "quadratic_stability",
    "rate_certificate",
]

#: Relative slack of the monotonicity check of :func:`l2_gain_curve`: separate
#: solves may each stop ~lmi.STRICT_MARGIN above their optimum, so a decrease below
#: 1e-4 relative is solver accuracy, not a contradiction.
MONOTONE_RTOL = 1e-4
#: Default relative width of the final bracket in :func:`max_certified_rate`.
RATE_RTOL = 0.05


@dataclass(frozen=True)
class StabilityCertificate:
    """A (parameter-dependent) Lyapunov function ``V = x^T (P0 + p P1) x``.

    ``certified`` is True only if the solver found it AND the re-check passed.
    ``decay`` is the guaranteed exponential decay rate of ``V`` (1/s) on the grid;
    ``cond_P`` the largest condition number of ``P(p)`` in the balanced states.
    """

    kind: str
    rate: float
    certified: bool
    status: str
    P0: np.ndarray | None
    P1: np.ndarray | None
    decay: float
    cond_P: float
    recheck: Recheck | None
    seconds: float

    def summary(self) -> str:
        """One line."""
        what = "any rate" if self.kind == "common" else f"|p'| <= {self.rate:.4g}"
        if not self.certified:
            why = self.recheck.summary() if self.recheck else f"solver: {self.status}"
            return f"{self.kind} Lyapunov function for {what}: NOT certified ({why})"
        return (
            f"{self.kind} Lyapunov function for {what}: certified, decay {self.decay:.3g} 1/s,"
            f" cond(P) {self.cond_P:.3g}, {self.seconds:.2f} s"
        )


@dataclass(frozen=True)
class RateResult:
    """The largest certified parameter rate (``inf``: any rate, common ``P``).

    ``inertia_rate`` is the corresponding bound on ``|dJ/dt|`` for ``J = 1/p``:
    ``|dJ/dt| = |p'| J^2``, so ``|dJ/dt| <= rate * J_min^2 = rate / p_hi^2``
    guarantees ``|p'| <= rate`` everywhere (None unless ``p_lo > 0``).
    """

    rate: float
    any_rate: bool
    inertia_rate: float | None
    bracket: tuple[float, float]
    certificate: StabilityCertificate
    solves: int
    seconds: float

    def summary(self) -> str:
        """One line."""
        if self.any_rate:
            head = "stable for any rate of variation (common P)"
        elif self.rate == 0:
            head = f"no rate certified (tested down to {self.bracket[1]:.3g})"
        else:
            lo, hi = self.bracket
            head = f"certified |p'| <= {self.rate:.4g} (bracket {lo:.4g}..{hi:.4g})"
        inertia = f", |dJ/dt| <= {self.inertia_rate:.4g}" if self.inertia_rate is not None else ""
        return f"{head}{inertia}; {self.solves} LMI solves, {self.seconds:.2f} s"


@dataclass(frozen=True)
class GainCertificate:
    """An upper bound ``gamma`` on the L2 gain ``w -> z`` for ``|p'| <= rate``."""

    gamma: float
    rate: float
    certified: bool
    status: str
    P0: np.ndarray | None
    P1: np.ndarray | None
    recheck: Recheck | None
    seconds: float

    def summary(self) -> str:
        """One line."""
        if not self.certified:
            why = self.recheck.summary() if self.recheck else f"solver: {self.status}"
            return f"L2 gain for |p'| <= {self.rate:.4g}: NOT certified ({why})"
        return f"L2 gain for |p'| <= {self.rate:.4g}: <= {self.gamma:.6g} ({self.seconds:.2f} s)"


@dataclass(frozen=True)
class GainCurve:
    """L2-gain bounds over a rate sweep, with the frozen H-infinity norms.

    ``gammas[i]`` is the certified bound at ``rates[i]``; where that solve failed
    it is taken from the next larger rate whose certificate passed (a ``P(p)``
    certified for ``|p'| <= r`` holds for every smaller rate), and ``borrowed[i]``
    says so. ``monotone`` compares the certified values only.
    """

    rates: np.ndarray
    gammas: np.ndarray
    certificates: tuple[GainCertificate, ...]
    frozen_p: np.ndarray
    frozen_hinf: np.ndarray
    monotone: bool
    seconds: float
    borrowed: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))

    @property
    def frozen_max(self) -> float:
        """The largest frozen norm: a lower bound of every ``gamma``."""
        return float(np.max(self.frozen_hinf))

    def summary(self) -> str:
        """One line."""
        g = ", ".join(f"{r:.3g}: {v:.4g}" for r, v in zip(self.rates, self.gammas, strict=True))
        return (
            f"gamma(rate) = {{{g}}}; frozen max {self.frozen_max:.4g} "
            f"({'non-decreasing' if self.monotone else 'NOT monotone'}), {self.seconds:.2f} s"
        )


def _certificate(lpv: AffineLPV, rate: float, common: bool, grid: int = 0) -> StabilityCertificate:
    t0 = time.perf_counter()
    nz = Normalised(lpv)
    status, Q0, Q1, _ = solve_lmis(nz, rate, common=common, gain=False, grid=grid)
    kind = "common" if common else "rate"
    rate = float("inf") if common else float(rate)
    if Q0 is None:
        return StabilityCertificate(
            kind, rate, False, status, None, None, float("nan"), float("nan"), None,
            time.perf_counter() - t0,
        )  # fmt: skip
    P0, P1 = nz.original(Q0, Q1)
    # a gridded P(p) may curve between the solver's points: re-check on a grid
    # fine enough for the curvature gap (h^2/4) to fall below the solver's margin
    npts = RECHECK_POINTS * max(1, grid)
    chk = recheck(lpv, P0, P1, 0.0 if common else rate, npoints=npts)
    decay, cond = decay_and_cond(lpv, P0, P1, 0.0 if common else rate, nz.t)
    return StabilityCertificate(
        kind, rate, chk.passed, status, P0, P1, decay, cond, chk, time.perf_counter() - t0
    )


def quadratic_stability(lpv: AffineLPV) -> StabilityCertificate:
    """A common quadratic Lyapunov function: stability for ANY variation of ``p``.

    Finds ``P`` with ``A(p_i)^T P + P A(p_i) < 0`` at both vertices (hence at every
    ``p``: the condition is affine in ``p``), minimising ``cond(P)`` in the
    balanced states. Infeasibility is an answer (``certified=False``), not an error.

    Parameters
    ----------
    lpv : AffineLPV

    Returns
    -------
    StabilityCertificate

    Examples
    --------
    >>> lpv = AffineLPV.autonomous([[0, 1], [0, -2]], [[0, 0], [-1, 0]], 1.0, 4.0)
    >>> quadratic_stability(lpv).certified
    True
    >>> quadratic_stability(AffineLPV.autonomous([[0, 1], [0, -0.2]], [[0, 0], [-1, 0]],
    ...                                          1.0, 9.0)).summary()[:44]
    'common Lyapunov function for any rate: NOT c'

    """
    return _certificate(lpv, 0.0, True)


def rate_certificate(lpv: AffineLPV, rate: float, grid: int = 0) -> StabilityCertificate:
    """An affine Lyapunov function ``P(p) = P0 + p P1`` for ``|p'| <= rate``.

    Conditions (see the module docstring): ``P(p_i) > 0``,
    ``A(p_i)^T P(p_i) + P(p_i) A(p_i) +- rate P1 < 0`` at both vertices and both
    signs, and ``A1^T P1 + P1 A1 >= 0`` (multi-convexity).

    Parameters
    ----------
    lpv : AffineLPV
    rate : float
        Bound on ``|dp/dt|`` (units of ``p`` per second), ``>= 0``.
    grid : int
        0: the conditions at the vertices with multi-convexity. ``>= 2``: at
        ``grid`` evenly spaced ``p`` with a bounded negative curvature instead
        (:func:`~flexjoint.schedule.lmi.solve_lmis`): less conservative when
        multi-convexity is infeasible; the re-check covers the gaps.

    Returns
    -------
    StabilityCertificate

    Examples
    --------
    >>> lpv = AffineLPV.autonomous([[0, 1], [0, -0.2]], [[0, 0], [-1, 0]], 1.0, 9.0)
    >>> rate_certificate(lpv, 0.1).certified
    True
    """
    from ..errors import check_positive

    return _certificate(lpv, check_positive("rate", rate, allow_zero=True), False, int(grid))


#: The ladder of :func:`max_certified_rate` from a first guess: rungs a factor 4
#: apart, at most 8 of them, before the bisection.
LADDER_FACTOR = 4.0
LADDER_RUNGS = 8


def max_certified_rate(
    lpv: AffineLPV,
    rate_max: float | None = None,
    rtol: float = RATE_RTOL,
    rate_min: float | None = None,
    grid: int = 0,
    start: float | None = None,
) -> RateResult:
    """The largest ``|p'|`` for which :func:`rate_certificate` certifies stability.

    First the common-``P`` test (feasible: any rate). Otherwise bisection in
    ``log(rate)`` on ``[rate_min, rate_max]`` until ``hi / lo <= 1 + rtol``; the
    result is the lower end (certified, re-checked). Certification at a rate
    implies it at every smaller one, so the bisection is sound.

    Parameters
    ----------
    lpv : AffineLPV
    rate_max, rate_min : float, optional
        Bracket; default ``1e3`` and ``1e-6`` times ``(p_hi - p_lo) ||A||``
        (the range crossed in one characteristic time of the fastest mode).
    rtol : float
        Relative width of the final bracket, ``> 0``.
    grid : int
        Passed to :func:`rate_certificate`.

    Returns
    -------
    RateResult
        ``rate = inf`` (any rate), the certified rate, or 0 if even ``rate_min``
        fails; ``inertia_rate`` converts to ``|dJ/dt|`` for ``J = 1/p``.

    Examples
    --------
    >>> lpv = AffineLPV.autonomous([[0, 1], [0, -0.2]], [[0, 0], [-1, 0]], 1.0, 9.0)
    >>> res = max_certified_rate(lpv, rtol=0.2)
    >>> res.any_rate, 0 < res.rate < float("inf")
    (False, True)
    """
    from ..errors import InputError, check_positive

    t0 = time.perf_counter()
    rtol = check_positive("rtol", rtol)
    nz = Normalised(lpv)
    scale = (lpv.p_hi - lpv.p_lo) * nz.w
    hi = check_positive("rate_max", rate_max) if rate_max is not None else 1e3 * scale
    lo = check_positive("rate_min", rate_min) if rate_min is not None else 1e-6 * scale
    if not lo < hi:
        raise InputError("rate_min", f"must be below rate_max = {hi:g}, got {lo:g}")

    def inertia(r: float) -> float | None:
        return r / lpv.p_hi**2 if lpv.p_lo > 0 else None

    def done(r: float, cert, bracket, solves) -> RateResult:
        return RateResult(
            r, r == np.inf, inertia(r), bracket, cert, solves, time.perf_counter() - t0
        )

    common = quadratic_stability(lpv)
    if common.certified:
        return done(float("inf"), common, (float("inf"), float("inf")), 1)
    if start is not None:
        # a ladder from a first guess (factor LADDER_FACTOR), then bisection: fewer
        # solves than bisecting the whole [rate_min, rate_max] bracket
        r = min(max(check_positive("start", start), lo), hi)
        c = rate_certificate(lpv, r, grid)
        solves = 2
        if c.certified:
            lo, c_lo = r, c
            while lo < hi and solves < 2 + LADDER_RUNGS:
                up = min(lo * LADDER_FACTOR, hi)
                cu = rate_certificate(lpv, up, grid)
                solves += 1
                if not cu.certified:
                    hi = up
                    break
                lo, c_lo = up, cu
            else:
                return done(lo, c_lo, (lo, float("inf") if lo >= hi else hi), solves)
        else:
            hi = r
            c_lo = None
            while solves < 2 + LADDER_RUNGS:
                down = max(hi / LADDER_FACTOR, lo)
                cd = rate_certificate(lpv, down, grid)
                solves += 1
                if cd.certified:
                    lo, c_lo = down, cd
                    break
                hi = down
                if down <= lo:
                    break
            if c_lo is None:
                return done(0.0, cd, (0.0, hi), solves)
    else:
        c_hi = rate_certificate(lpv, hi, grid)
        if c_hi.certified:
            return done(hi, c_hi, (hi, float("inf")), 2)
        c_lo = rate_certificate(lpv, lo, grid)
        if not c_lo.certified:
            return done(0.0, c_lo, (0.0, lo), 3)
        solves = 3
    while hi / lo > 1.0 + rtol:
        mid = float(np.sqrt(lo * hi))
        c = rate_certificate(lpv, mid, grid)
        solves += 1
        if c.certified:
            lo, c_lo = mid, c
        else:
            hi = mid
    return done(lo, c_lo, (lo, hi), solves)


def l2_gain(lpv: AffineLPV, rate: float) -> GainCertificate:
    """Bounded-real lemma with ``P(p) = P0 + p P1``: minimal ``gamma`` for ``w -> z``.

    ``[[A^T P + P A +- rate P1, P B, C^T], [B^T P, -g I, D^T], [C, D, -g I]] < 0``
    at both vertices and both signs, ``P(p_i) > 0``, and the ``p^2`` coefficient
    ``[[A1^T P1 + P1 A1, P1 B1], [B1^T P1, 0]] >= 0`` (multi-convexity; with
    ``B1 != 0`` this forces ``P1 B1 = 0``, so prefer channels whose input matrix
    does not depend on ``p``). ``rate = 0`` gives frozen-``p`` robustness with
    one affine ``P(p)``.

    Parameters
    ----------
    lpv : AffineLPV
        Needs at least one input and one output.
    rate : float
        Bound on ``|dp/dt|``, ``>= 0``; ``inf`` for a common ``P`` (any rate).

    Returns
    -------
    GainCertificate
        ``gamma = inf`` and ``certified=False`` if infeasible.

    Examples
    --------
    >>> lpv = AffineLPV([[0.0]], [[-1.0]], [[1.0]], [[0.0]], [[1.0]], [[0.0]],
    ...                 [[0.0]], [[0.0]], 1.0, 4.0)
    >>> round(l2_gain(lpv, 0.0).gamma, 3)  # 1/(s + p), worst at p = 1
    1.0
    """
    from ..errors import InputError, check_positive

    t0 = time.perf_counter()
    if lpv.ninputs == 0 or lpv.noutputs == 0:
        raise InputError("lpv", "needs at least one input w and one output z for an L2 gain")
    common = rate == float("inf")
    rate = float("inf") if common else check_positive("rate", rate, allow_zero=True)
    nz = Normalised(lpv, gain=True)
    status, Q0, Q1, g = solve_lmis(nz, 0.0 if common else rate, common=common, gain=True)
    if Q0 is None:
        return GainCertificate(
            float("inf"), rate, False, status, None, None, None, time.perf_counter() - t0
        )
    P0, P1 = nz.original(Q0, Q1)
    chk = recheck(lpv, P0, P1, 0.0 if common else rate, gamma=g)
    return GainCertificate(g, rate, chk.passed, status, P0, P1, chk, time.perf_counter() - t0)


def l2_gain_curve(lpv: AffineLPV, rates, npoints: int = 25) -> GainCurve:
    """:func:`l2_gain` over a rate sweep, with the frozen H-infinity norms.

    Parameters
    ----------
    lpv : AffineLPV
    rates : sequence of float
        Rates to certify (sorted ascending in the result).
    npoints : int
        Size of the ``p`` grid of the frozen norms (:func:`flexjoint.lti.hinf_norm`).

    Returns
    -------
    GainCurve
        ``monotone`` says whether the bounds are non-decreasing in the rate (the
        exact optimum is; a violation beyond solver accuracy flags a problem).

    Examples
    --------
    >>> lpv = AffineLPV([[0.0]], [[-1.0]], [[1.0]], [[0.0]], [[1.0]], [[0.0]],
    ...                 [[0.0]], [[0.0]], 1.0, 4.0)
    >>> c = l2_gain_curve(lpv, [0.0, 1.0], npoints=5)
    >>> c.monotone, round(c.frozen_max, 6)
    (True, 1.0)
    """
    from ..lti import hinf_norm

    t0 = time.perf_counter()
    rates = np.sort(np.asarray(rates, dtype=float))
    certs = tuple(l2_gain(lpv, float(r)) for r in rates)
    own = np.array([c.gamma if c.certified else np.inf for c in certs])
    fin = own[np.isfinite(own)]
    ok = all(b >= a * (1.0 - MONOTONE_RTOL) for a, b in zip(fin[:-1], fin[1:], strict=True))
    gammas = np.minimum.accumulate(own[::-1])[::-1]  # a larger rate's certificate covers
    borrowed = ~np.isfinite(own) & np.isfinite(gammas)
    fp = lpv.grid(npoints)
    fh = np.array([hinf_norm(lpv.at(p, as_ss=True)).value for p in fp])
    dt = time.perf_counter() - t0
    return GainCurve(rates, gammas, certs, fp, fh, bool(ok), dt, borrowed)
