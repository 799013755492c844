"""Exact step metrics of many stable SISO systems from their modal form (docs/method.md#metrics).

Used by the batch engine (:mod:`flexjoint.robustness.batch`), the frozen-inertia
checks of :mod:`flexjoint.schedule.frozen` and the gain search of the design job
(:mod:`flexjoint.design.kc_batch`). For ``(A[i], B[i], C, D)`` with
poles ``λ_i`` and residues ``ρ_i`` (from the eigenvectors, ``ρ_i = (C V)_i
(V⁻¹ B)_i``, or from the open-loop poles, see :func:`batch_step_metrics`) the
unit-step response normalised by the DC gain ``y_f = D − C A⁻¹ B`` is
``r(t) = c0 + Re Σ a_i e^{λ_i t}`` with ``a_i = ρ_i / (λ_i y_f)``. It is
evaluated on a piecewise-uniform grid chosen from the poles (see
:func:`_grid`); the first 10 % / 90 % crossings, the peak (root of ``r'``;
every grid local maximum close to the grid maximum is tried) and the last
exit from each settling band are refined by a vectorised safeguarded Newton /
bisection iteration on the exact formula, and grid local maxima close to a
level or a band are refined as well so that an excursion between grid points
is not missed. Samples with ill-conditioned residues, a pole near the origin
or long lightly damped ringing fall back to
:func:`flexjoint.analysis.metrics.step_metrics` (exact ``expm`` discretisation).
Definitions are those of :func:`flexjoint.analysis.metrics.step_metrics`.

Examples
--------
>>> A = np.array([[[-1.0]], [[-2.0]]]); B = np.array([[1.0], [2.0]])
>>> m = batch_step_metrics(A, B, np.array([1.0]))
>>> np.round(m.rise_time, 6).tolist()   # ln 9 / a for 1/(s/a + 1)
[2.197225, 1.098612]
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from ..errors import FlexjointError, InputError
from .metrics import MAX_HORIZON, step_metrics

__all__ = ["MODAL_COND_MAX", "BatchStepMetrics", "batch_step_metrics"]

#: Largest 1-norm condition estimate of the eigenvector matrix (or, for residues
#: from poles, round-off amplification ``Σ|ρ_i/λ_i| / |y_f|``) for the modal path.
#: (Measured on (5.2)/(5.3) samples with estimates ~1e6: metric errors ~1e-9 relative.)
MODAL_COND_MAX = 1e8
#: Initial grid step, as a fraction of ``1 / max|λ|``.
FIRST_STEP = 0.1
#: Steps per constant-step segment of the grid (the step doubles after each).
SEGMENT_STEPS = 32
#: Steps per segment once no oscillatory mode is significant (sum of real exponentials).
TAIL_STEPS = 8
#: Largest step times ``|σ|`` of a significant real mode (a real exponential
#: changes by at most ``1 - e^{-0.5} = 39 %`` of its value between grid points).
REAL_STEP = 0.5
#: Grid points per period of a significant oscillatory mode.
PERIOD_POINTS = 12
#: A mode counts for the grid while ``|a_i| e^{Re(λ_i) t}`` exceeds this.
AMPLITUDE_TOL = 1e-7
#: Samples whose significant oscillatory modes need more grid points than this
#: (lightly damped ringing over a long time) take the per-sample path.
MAX_RING_POINTS = 20000
#: Grid local maxima of ``|r - 1|`` above this fraction of a settling band are
#: refined, so that an excursion between grid points is not missed (a sinusoid
#: sampled at PERIOD_POINTS = 12 points a period shows >= cos(pi/12) = 0.966 of
#: its peak).
NEAR_BAND = 0.9
#: Grid local maxima of the normalised response within this of a rise level
#: (10 % or 90 %) before its first crossing found are refined the same way.
NEAR_LEVEL = 0.01
#: Grid local maxima within this fraction of the grid overshoot ``max r - 1`` of
#: the grid maximum are refined as peak candidates.
NEAR_PEAK = 0.1
#: Bound on ``(|λ| h)^2 / 8`` for every significant mode: the grid caps ``ω h`` at
#: ``2π/PERIOD_POINTS`` and ``|σ| h`` at ``REAL_STEP``, so ``(|λ| h)^2 <= 0.524``;
#: a local extremum of the exact response exceeds the grid values next to it by
#: at most ``h^2/8 max|r''| <= GRID_SAG Σ_i |a_i| e^{σ_i t}`` (rounded up).
GRID_SAG = 0.07
#: Iterations of the safeguarded Newton refinement.
REFINE_ITER = 60


# --------------------------------------------------------------------------- modal metrics
def _grid(
    wmax: float,
    t_end: float,
    ring: list[tuple[float, float]],
    real: list[tuple[float, float]] | None = None,
) -> list[tuple[float, float, int]]:
    """Piecewise-uniform grid as segments ``(t_first, step, count)``.

    The step starts at ``FIRST_STEP / wmax`` and doubles after each segment of
    ``SEGMENT_STEPS`` points, capped at ``period / PERIOD_POINTS`` while an
    oscillatory mode is significant and at ``REAL_STEP / |σ|`` while a real
    mode is. ``ring`` lists ``(omega, t_significant)`` of the oscillatory
    modes, ``real`` ``(|σ|, t_significant)`` of the real ones. Once no
    fast oscillatory mode is significant any more the response is a sum of real
    exponentials (or oscillates slower than ``SEGMENT_STEPS`` steps a period),
    smooth on the scale of the step caps: segments then have ``TAIL_STEPS``
    points. The first point is 0 and every point is below
    ``t_end``."""
    real = real or []
    h = min(FIRST_STEP / wmax, t_end / SEGMENT_STEPS)
    segs = [(0.0, h, 1)]
    t = 0.0
    while t < t_end:
        fast_ring = any(ts_ > t and 2.0 * np.pi / w < SEGMENT_STEPS * h for w, ts_ in ring)
        per = SEGMENT_STEPS if fast_ring else TAIL_STEPS
        count = int(min(per, max(0, math.ceil((t_end - t) / h) - 1)))
        if count == 0:
            break
        segs.append((t + h, h, count))
        t = t + h * count
        cap = [2.0 * np.pi / w / PERIOD_POINTS for w, ts_ in ring if ts_ > t]
        cap += [REAL_STEP / s_ for s_, ts_ in real if ts_ > t]
        h = max(h, min([2.0 * h, *cap]))
    return segs


def _grid_times(segs: list[tuple[float, float, int]]) -> np.ndarray:
    return np.concatenate([t0 + h * np.arange(c) for t0, h, c in segs])


def _refine(fun, lo: np.ndarray, hi: np.ndarray, x0: np.ndarray | None = None) -> np.ndarray:
    """Roots of ``g`` in ``[lo, hi]`` with ``g(lo) < 0 <= g(hi)``, vectorised.

    ``fun(idx, t) -> (g, g')`` evaluates samples ``idx`` at times ``t``.
    Safeguarded Newton from ``x0`` (an interpolation of the grid values; the
    midpoint where it is missing or outside the bracket): a Newton step inside
    the bracket, else bisection."""
    lo, hi = lo.copy(), hi.copy()
    x = 0.5 * (lo + hi)
    if x0 is not None:
        good = np.isfinite(x0) & (x0 > lo) & (x0 < hi)
        x = np.where(good, x0, x)
    active = np.arange(lo.size)
    for _ in range(REFINE_ITER):
        if active.size == 0:
            break
        xa = x[active]
        g, dg = fun(active, xa)
        neg = g < 0
        lo[active[neg]] = xa[neg]
        hi[active[~neg]] = xa[~neg]
        with np.errstate(divide="ignore", invalid="ignore"):
            xn = xa - g / dg
        a_lo, a_hi = lo[active], hi[active]
        ok = np.isfinite(xn) & (xn >= a_lo) & (xn <= a_hi)
        xn = np.where(ok, xn, 0.5 * (a_lo + a_hi))
        zero = g == 0
        xn = np.where(zero, xa, xn)
        step = np.abs(xn - xa)
        x[active] = xn
        done = zero | (step <= 1e-15 * np.abs(xn) + 1e-300)
        done |= a_hi - a_lo <= 4e-16 * np.abs(a_hi)
        active = active[~done]
    return x


#: A mode is dropped from a segment when ``|a_i| e^{Re(λ_i) t}`` is below this for
#: every sample of the chunk (the response is normalised to a final value of 1).
DROP_TOL = 1e-15


def _fold_weights(lam: np.ndarray, osc: np.ndarray) -> np.ndarray:
    """Weights folding conjugate pairs: 2 on the upper mode, 0 on the lower, 1 on real ones."""
    return np.where(osc, np.where(lam.imag > 0, 2.0, 0.0), 1.0)


def _grid_response(
    lam: np.ndarray,
    a: np.ndarray,
    c0: np.ndarray,
    segs: list[tuple[float, float, int]],
    osc: np.ndarray,
) -> np.ndarray:
    """``c0 + Re Σ a_i e^{λ_i t}`` on the grid segments for every sample, ``(N, T)``.

    Conjugate modes are folded (weight 2 on the upper one, the lower one
    skipped) and modes with a negligible residue are skipped. The terms
    ``a_i e^{λ_i t}`` are advanced from grid point to grid point by one complex
    multiplication by ``e^{λ_i h}`` (relative error ``~ T ε``, far below what
    the grid is used for: it only brackets crossings and extrema, which are
    then refined on the exact formula), for all samples at once; at the start
    of each segment the modes that have decayed below :data:`DROP_TOL` for
    every sample are left out. Also returns ``E`` ``(N, T)``: the envelope
    ``Σ_i |a_i| e^{Re(λ_i) t}`` at the start of each point's segment, an upper
    bound on it over the segment (every term decays)."""
    w = _fold_weights(lam, osc)
    aw = a * w
    amp = np.abs(aw)
    live = amp > DROP_TOL
    key = np.where(live, lam.real, -np.inf)  # dead modes first, then fast -> slow
    order = np.argsort(key, axis=1, kind="stable")
    # mode-major layout (n, N): the live modes are a contiguous block of rows
    lam_s = np.ascontiguousarray(np.take_along_axis(np.where(osc, lam, lam.real), order, axis=1).T)
    a_s = np.ascontiguousarray(np.take_along_axis(np.where(live, aw, 0.0), order, axis=1).T)
    N, n = lam.shape
    T = sum(c for _, _, c in segs)
    r = np.empty((T, N))  # filled row by row (contiguous), transposed at the end
    z = a_s.copy()  # the terms a_i e^{λ_i t} at the current grid point
    h_prev, i_step, step_all = math.nan, 0, z
    i0 = int(np.argmax(np.any(live, axis=0))) if live.any() else n
    row = 0
    E = np.empty((T, N))  # Σ_i |a_i e^{λ_i t}| at the start of each point's segment
    with np.errstate(under="ignore"):
        for k, (_t0, h, cnt) in enumerate(segs):
            # by construction (see _grid) the first point of every segment but
            # the first lies one step h of that segment after the previous point
            if i0 < n:
                mag = np.abs(z[i0:])
                env = np.max(mag, axis=1)
                alive = np.nonzero(env > DROP_TOL)[0]
                E[row : row + cnt] = mag.sum(axis=0) + n * DROP_TOL
                i0 = n if alive.size == 0 else i0 + int(alive[0])
            else:
                E[row : row + cnt] = n * DROP_TOL
            if i0 >= n:
                r[row : row + cnt] = 0.0
                row += cnt
                continue
            zz = z[i0:]
            zr = zz.real  # a view: the sum of the real parts is the response
            if h != h_prev:
                step_all, h_prev, i_step = np.exp(lam_s[i0:] * h), h, i0
            step = step_all[i0 - i_step :]  # the same step: reuse e^{λ h}
            for j in range(cnt):
                if j or k:
                    zz *= step
                np.sum(zr, axis=0, out=r[row])
                row += 1
    r += c0
    return r.T, E.T


def _envelope(
    rate: np.ndarray, amp: np.ndarray, decay: np.ndarray, merge: float = 1.1
) -> list[tuple[float, float]]:
    """``(rate, t_significant)`` pairs bounding the fastest significant mode.

    Mode ``j`` (rate ``rate[j]``: frequency or ``|σ|``) is significant until
    ``t_j = ln(amp_j / AMPLITUDE_TOL) / decay_j``. The returned list ``E``
    satisfies ``max{rate_e : (rate_e, t_e) in E, t_e > t} >= max{rate_j : t_j > t}``
    for every ``t``: the staircase of the running maximum of the rate over
    decreasing ``t_j``, with consecutive steps whose rates fall in one
    logarithmic bin of width ``merge`` merged into one (its largest rate, its
    largest time), so the grid can only get finer, by at most that factor."""
    if rate.size == 0:
        return []
    with np.errstate(divide="ignore"):
        tsig = np.log(amp / AMPLITUDE_TOL) / decay
    order = np.argsort(-tsig)
    run = np.maximum.accumulate(rate[order])
    ts_ = tsig[order]
    step = np.concatenate([[True], run[1:] > run[:-1]])
    rs, tss = run[step], ts_[step]
    # consecutive steps whose rates share a bin of width ``merge`` (log scale)
    # form one group; the rate rises along the staircase, so a group's largest
    # rate is its last and its largest time its first
    b = np.floor(np.log(np.maximum(rs, 1e-300)) / math.log(merge))
    start = np.concatenate([[True], b[1:] != b[:-1]])
    first = np.nonzero(start)[0]
    last = np.concatenate([first[1:] - 1, [rs.size - 1]])
    return list(zip(rs[last].tolist(), tss[first].tolist(), strict=True))


class _Exact:
    """Exact evaluations of ``r(t) = c0 + Re Σ a_i e^{λ_i t}`` and of the
    functions whose roots the refinements find, on folded modes (conjugate
    pairs: weight 2 on the upper mode, the lower one dropped;
    ``Re(a e^{λt}) + Re(ā e^{λ̄t}) = 2 Re(a e^{λt})``), zero-weight columns
    moved last and cut where every sample has one."""

    def __init__(self, lam: np.ndarray, a: np.ndarray, c0: np.ndarray, osc: np.ndarray) -> None:
        wf = _fold_weights(lam, osc)
        keep = np.argsort(wf == 0.0, axis=1, kind="stable")
        nf = int((wf != 0.0).sum(axis=1).max())
        self.lam = np.take_along_axis(lam, keep, axis=1)[:, :nf]
        self.a = np.take_along_axis(a * wf, keep, axis=1)[:, :nf]
        self.c0 = c0

    def resp(self, idx: np.ndarray, t: np.ndarray, deriv: int = 0) -> np.ndarray:
        """``r`` (``deriv`` 0) or its derivative of order ``deriv`` for samples ``idx`` at ``t``."""
        lam, a = self.lam, self.a
        e = np.exp(lam[idx] * t[:, None])
        if deriv == 0:
            return self.c0[idx] + np.real(np.sum(a[idx] * e, axis=1))
        return np.real(np.sum(a[idx] * lam[idx] ** deriv * e, axis=1))

    def level(self, level: float, s: np.ndarray):
        """``(r - level, r')`` of samples ``s[idx]``: roots are level crossings."""
        lam, a, c0 = self.lam, self.a, self.c0

        def fun(idx, t):
            i = s[idx]
            e = np.exp(lam[i] * t[:, None])
            y = c0[i] + np.real(np.sum(a[i] * e, axis=1))
            dy = np.real(np.sum(a[i] * lam[i] * e, axis=1))
            return y - level, dy

        return fun

    def slope(self, s: np.ndarray, sg: np.ndarray | None = None):
        """``(-sg r', -sg r'')`` of samples ``s[idx]`` (``sg`` None: 1): roots
        are maxima of ``sg r``."""
        lam, a = self.lam, self.a

        def fun(idx, t):
            e = np.exp(lam[s[idx]] * t[:, None])
            al = a[s[idx]] * lam[s[idx]]
            d1 = np.real(np.sum(al * e, axis=1))
            d2 = np.real(np.sum(al * lam[s[idx]] * e, axis=1))
            if sg is None:
                return -d1, -d2
            return -sg[idx] * d1, -sg[idx] * d2

        return fun

    def band(self, s: np.ndarray, sg: np.ndarray, b: float):
        """``(b - sg (r - 1), -sg r')`` of samples ``s[idx]``: negative outside
        the band on the side ``sg``, roots are band exits."""
        lam, a, c0 = self.lam, self.a, self.c0

        def fun(idx, t):
            e = np.exp(lam[s[idx]] * t[:, None])
            y = c0[s[idx]] + np.real(np.sum(a[s[idx]] * e, axis=1))
            dy = np.real(np.sum(a[s[idx]] * lam[s[idx]] * e, axis=1))
            return b - sg[idx] * (y - 1.0), -sg[idx] * dy

        return fun


def _first_per_sample(si: np.ndarray, key: np.ndarray) -> np.ndarray:
    """Indices into ``si`` of the entry with the smallest ``key`` of each sample."""
    order = np.lexsort((key, si))
    first = np.ones(order.size, dtype=bool)
    first[1:] = si[order][1:] != si[order][:-1]
    return order[first]


def _response_on_grid(
    lam: np.ndarray, a: np.ndarray, c0: np.ndarray, horizon: np.ndarray, osc: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Grid times ``tt``, response ``r`` (clamped at each sample's horizon, ``r(H)``
    appended) and the sag bound ``S`` of the exact response between grid points."""
    n = lam.shape[1]
    wmax = float(np.max(np.abs(lam)))
    amp = np.abs(a)
    sig = osc & (amp > AMPLITUDE_TOL)
    ring = _envelope(np.abs(lam.imag[sig]), amp[sig], -lam.real[sig])
    # decay-rate caps from every significant mode, oscillatory ones included, so
    # that |λ| h <= sqrt(REAL_STEP^2 + (2π/PERIOD_POINTS)^2) for all of them
    rsig = amp > AMPLITUDE_TOL
    real = _envelope(-lam.real[rsig], amp[rsig], -lam.real[rsig])
    segs = _grid(wmax, float(horizon.max()), ring, real)
    t_grid = _grid_times(segs)
    r, E = _grid_response(lam, a, c0, segs, osc)
    # per-sample horizon: clamp the grid and append r(H)
    eH = np.exp(lam * horizon[:, None])
    rH = c0 + np.real(np.sum(a * eH, axis=1))
    valid = t_grid[None, :] < horizon[:, None]
    tt = np.where(valid, t_grid[None, :], horizon[:, None])
    r = np.where(valid, r, rH[:, None])
    tt = np.concatenate([tt, horizon[:, None]], axis=1)
    r = np.concatenate([r, rH[:, None]], axis=1)
    # how far a local extremum of the exact response may lie beyond the grid
    # values around it: h^2/8 max|r''| <= GRID_SAG Σ|a_i| e^{σ_i t} for the
    # significant modes, whose steps the grid caps; 2 AMPLITUDE_TOL for each other
    S = GRID_SAG * np.concatenate([E, E[:, -1:]], axis=1) + 2.0 * n * AMPLITUDE_TOL
    return tt, r, S


def _first_crossing(
    ex: _Exact, tt: np.ndarray, r: np.ndarray, S: np.ndarray, lmax: np.ndarray, level: float
) -> np.ndarray:
    """First crossing of ``level`` per sample (NaN: none), refined on the exact response."""
    N, Tn = r.shape
    hit = r >= level
    anyhit = hit.any(axis=1)
    k = np.argmax(hit, axis=1)
    tc = np.full(N, np.nan)
    tc[anyhit & (k == 0)] = tt[anyhit & (k == 0), 0]
    sel_i = np.nonzero(anyhit & (k > 0))[0]
    if sel_i.size:
        lo = tt[sel_i, k[sel_i] - 1]
        hi = tt[sel_i, k[sel_i]]
        r_lo, r_hi = r[sel_i, k[sel_i] - 1], r[sel_i, k[sel_i]]
        with np.errstate(divide="ignore", invalid="ignore"):
            x0 = lo + (hi - lo) * (level - r_lo) / (r_hi - r_lo)
        tc[sel_i] = _refine(ex.level(level, sel_i), lo, hi, x0)
    # a grid local maximum just below the level, before the first crossing
    # found, may reach the level between grid points
    kf = np.where(anyhit, k, Tn)
    K = int(min(Tn - 2, kf.max()))  # only columns before some first crossing
    kk = np.arange(1, K + 1)
    r_in = r[:, 1 : K + 1]
    near = (r_in > level - NEAR_LEVEL) | (r_in + S[:, 1 : K + 1] >= level)
    cand = lmax[:, :K] & near & (kk[None, :] < kf[:, None])
    si, ki = np.nonzero(cand)
    if si.size:
        ki = ki + 1
        lo, hi = tt[si, ki - 1], tt[si, ki + 1]
        ok = (ex.resp(si, lo, 1) > 0) & (ex.resp(si, hi, 1) < 0)
        si, ki, lo, hi = si[ok], ki[ok], lo[ok], hi[ok]
    if si.size:
        text = _refine(ex.slope(si), lo, hi)
        hit_max = ex.resp(si, text, 0) >= level
        si, ki, lo, text = si[hit_max], ki[hit_max], lo[hit_max], text[hit_max]
        if si.size:
            pick = _first_per_sample(si, ki)  # per sample the earliest
            s2 = si[pick]
            tc[s2] = _refine(ex.level(level, s2), lo[pick], text[pick])
    return tc


def _peak(
    ex: _Exact, tt: np.ndarray, r: np.ndarray, S: np.ndarray, lmax: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Peak value and time per sample: the grid maximum, or a refined local maximum above it."""
    # every grid local maximum within NEAR_PEAK of the grid maximum (two humps
    # of nearly equal height may swap on the grid), refined to the root of r'
    # in its neighbouring intervals; the largest refined value wins
    rows = np.arange(r.shape[0])
    k = np.argmax(r, axis=1)
    rmax = r[rows, k]
    tpk = tt[rows, k]
    thr = rmax - NEAR_PEAK * np.abs(rmax - 1.0) - 1e-12
    r_in = r[:, 1:-1]
    si, ki = np.nonzero(lmax & ((r_in >= thr[:, None]) | (r_in + S[:, 1:-1] >= rmax[:, None])))
    if si.size:
        ki = ki + 1
        lo, hi = tt[si, ki - 1], tt[si, ki + 1]
        br = (ex.resp(si, lo, 1) > 0) & (ex.resp(si, hi, 1) < 0)
        si, ki, lo, hi = si[br], ki[br], lo[br], hi[br]
        # vertex of the parabola through the three grid points as the start
        t1, r0, r1, r2 = tt[si, ki], r[si, ki - 1], r[si, ki], r[si, ki + 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            num = (t1 - lo) ** 2 * (r1 - r2) - (t1 - hi) ** 2 * (r1 - r0)
            x0 = t1 - 0.5 * num / ((t1 - lo) * (r1 - r2) - (t1 - hi) * (r1 - r0))
    if si.size:
        tp = _refine(ex.slope(si), lo, hi, x0)
        rp = ex.resp(si, tp, 0)
        pick = _first_per_sample(si, -rp)  # per sample the highest refined peak
        s2, rp2, tp2 = si[pick], rp[pick], tp[pick]
        better = rp2 > rmax[s2]
        rmax[s2[better]] = rp2[better]
        tpk[s2[better]] = tp2[better]
    return rmax, tpk


def _settling_time(
    ex: _Exact,
    tt: np.ndarray,
    r: np.ndarray,
    S: np.ndarray,
    inc: np.ndarray,
    err: np.ndarray,
    lmax_e: np.ndarray,
    b: float,
) -> np.ndarray:
    """Last exit from the band ``|r - 1| <= b`` per sample (``inf``: not settled)."""
    Tn = r.shape[1]
    outside = err > b
    anyout = outside.any(axis=1)
    j = (Tn - 1) - np.argmax(outside[:, ::-1], axis=1)
    ts = np.where(anyout, np.nan, 0.0)
    ts[anyout & (j == Tn - 1)] = np.inf
    sel_i = np.nonzero(anyout & (j < Tn - 1))[0]
    if sel_i.size:
        jj = j[sel_i]
        sgn = np.where(r[sel_i, jj] > 1.0, 1.0, -1.0)
        lo, hi = tt[sel_i, jj], tt[sel_i, jj + 1]
        e_lo, e_hi = err[sel_i, jj], err[sel_i, jj + 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            x0 = lo + (hi - lo) * (e_lo - b) / (e_lo - e_hi)
        ts[sel_i] = _refine(ex.band(sel_i, sgn, b), lo, hi, x0)
    # a local extremum between grid points may leave the band although the
    # neighbouring samples are inside: check every grid local maximum of
    # |r - 1| above NEAR_BAND * b after the last exit found
    jl = np.where(anyout, j, -1)
    J = int(max(0, jl.min()))  # only columns after some last exit
    k = np.arange(J + 1, Tn - 1)
    e_in = err[:, J + 1 : -1]
    near = (e_in > NEAR_BAND * b) | (e_in + S[:, J + 1 : -1] > b)
    cand = lmax_e[:, J:] & near & (e_in <= b) & (k[None, :] > jl[:, None])
    si, ki = np.nonzero(cand)
    ki = ki + J
    if si.size:
        ki = ki + 1
        sg = np.where(r[si, ki] > 1.0, 1.0, -1.0)
        lo, hi = tt[si, ki - 1], tt[si, ki + 1]
        dlo = sg * ex.resp(si, lo, 1)
        dhi = sg * ex.resp(si, hi, 1)
        ok = (dlo > 0) & (dhi < 0)
        si, ki, sg, lo, hi = si[ok], ki[ok], sg[ok], lo[ok], hi[ok]
    if si.size:
        text = _refine(ex.slope(si, sg), lo, hi)
        out = sg * (ex.resp(si, text, 0) - 1.0) > b
        si, ki, sg, text, hi = si[out], ki[out], sg[out], text[out], hi[out]
        if si.size:
            pick = _first_per_sample(si, -ki)  # per sample the latest excursion
            s2, sg2, lo2, hi2 = si[pick], sg[pick], text[pick], hi[pick]
            ts[s2] = _refine(ex.band(s2, sg2, b), lo2, hi2)
    return ts


def _metrics_modal(
    lam: np.ndarray,
    a: np.ndarray,
    c0: np.ndarray,
    horizon: np.ndarray,
    bands: tuple[float, ...],
) -> dict[str, Any]:
    """Step metrics of modal responses ``r(t) = c0 + Re Σ a_i e^{λ_i t}`` (final value 1)."""
    osc = np.abs(lam.imag) > 1e-12 * (1.0 + np.abs(lam))
    tt, r, S = _response_on_grid(lam, a, c0, horizon, osc)
    ex = _Exact(lam, a, c0, osc)
    # grid local maxima of r and of |r - 1| (interior, not on the clamped tail)
    inc = tt[:, 2:] > tt[:, 1:-1]
    lmax = (r[:, 1:-1] >= r[:, :-2]) & (r[:, 1:-1] >= r[:, 2:]) & inc
    err = np.abs(r - 1.0)
    lmax_e = (err[:, 1:-1] >= err[:, :-2]) & (err[:, 1:-1] >= err[:, 2:]) & inc
    t10, t90 = (_first_crossing(ex, tt, r, S, lmax, level) for level in (0.1, 0.9))
    rmax, tpk = _peak(ex, tt, r, S, lmax)
    ov = np.maximum(0.0, rmax - 1.0)
    return {
        "rise_time": t90 - t10,
        "overshoot": ov,
        "peak_time": np.where(ov > 0, tpk, np.nan),
        "settling_times": {b: _settling_time(ex, tt, r, S, inc, err, lmax_e, b) for b in bands},
    }


#: Relative tolerance of the a posteriori checks of residues from poles.
RESIDUE_CHECK_RTOL = 1e-9
#: Largest ``|c0 - 1|``: the modal form's limit against the DC gain of the linear
#: solve (both normalised); larger samples take the per-sample path.
FINAL_VALUE_TOL = 1e-9


def _check_systems(
    A: Any, B: Any, C: Any, D: Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    try:
        A = np.asarray(A, dtype=float)
        B = np.asarray(B, dtype=float)
        C = np.asarray(C, dtype=float)
        D = float(D)
    except (TypeError, ValueError) as exc:
        raise InputError("A", f"A, B, C, D must be real arrays / a number: {exc}") from None
    if A.ndim != 3 or A.shape[1] != A.shape[2] or A.shape[1] == 0:
        raise InputError("A", f"must have shape (N, n, n) with n >= 1, got {A.shape}")
    N, n = A.shape[:2]
    if B.shape != (N, n):
        raise InputError("B", f"must have shape {(N, n)}, got {B.shape}")
    if C.shape != (n,):
        raise InputError("C", f"must have shape {(n,)}, got {C.shape}")
    for name, arr in (("A", A), ("B", B), ("C", C), ("D", np.array(D))):
        if not np.all(np.isfinite(arr)):
            raise InputError(name, "must be finite (NaN or inf found)")
    return A, B, C, D


def _residues_from_poles(
    lam: np.ndarray, mu: np.ndarray, cb: np.ndarray, dc: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Residues ``ρ_i`` of ``C (sI - A)^{-1} B`` from the poles ``λ`` of ``A``
    and ``μ`` of ``A + B C``, and a conditioning measure (``inf`` where the
    checks fail): ``Σ ρ_i = C B`` and ``-Σ ρ_i / λ_i = -C A^{-1} B = dc``."""
    n = lam.shape[1]
    if mu.shape != lam.shape:
        raise InputError("open_loop_poles", f"must have shape {lam.shape}, got {mu.shape}")
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        lt = lam.T  # mode-major: the products run over contiguous rows
        num = np.ones(lt.shape, dtype=complex)
        den = np.ones(lt.shape, dtype=complex)
        for k in range(n):
            num *= lt - mu[:, k]
            d = lt - lt[k]
            d[k] = 1.0
            den *= d
        rho = (-num / den).T
        g = rho / lam
        gsum = np.abs(g).sum(axis=1)
        cond = gsum / np.abs(dc)
        ok = np.abs(-g.sum(axis=1) - dc) <= RESIDUE_CHECK_RTOL * gsum
        ok &= np.abs(rho.sum(axis=1) - cb) <= RESIDUE_CHECK_RTOL * np.abs(rho).sum(axis=1)
    cond = np.where(ok & np.isfinite(cond), cond, np.inf)
    return rho, cond


@dataclass(frozen=True)
class BatchStepMetrics:
    """Step metrics of ``N`` systems (:func:`batch_step_metrics`), arrays of
    length ``N``, NaN where undefined.

    ``final_value``, ``overshoot`` (fraction), ``rise_time`` (10 % to 90 %),
    ``settling_times`` (band -> array; ``inf``: not settled within the
    horizon), ``peak_time`` (NaN without overshoot), ``horizon`` (s) and
    ``fallback`` (True: computed per sample by
    :func:`flexjoint.analysis.metrics.step_metrics`).
    """

    final_value: np.ndarray
    overshoot: np.ndarray
    rise_time: np.ndarray
    settling_times: dict[float, np.ndarray]
    peak_time: np.ndarray
    horizon: np.ndarray
    fallback: np.ndarray


def batch_step_metrics(
    A: np.ndarray,
    B: np.ndarray,
    C: np.ndarray,
    D: float = 0.0,
    *,
    settling_bands: tuple[float, ...] = (0.05, 0.02),
    max_horizon: float = MAX_HORIZON,
    eig: tuple[np.ndarray, np.ndarray | None] | None = None,
    open_loop_poles: np.ndarray | None = None,
) -> BatchStepMetrics:
    """Exact step metrics of stable SISO systems ``(A[i], B[i], C, D)``, batched.

    Parameters
    ----------
    A : (N, n, n) array
    B : (N, n) array
    C : (n,) array
    D : float
    eig : (lam, V), optional
        Eigen-decomposition of ``A`` if already computed (``V`` may be None
        with ``open_loop_poles``).
    open_loop_poles : (N, n) array, optional
        Eigenvalues ``μ`` of ``A + B C``: when ``A`` is a unity negative
        feedback loop closed from the output to the input, these are the
        open-loop poles. The residues then follow from eigenvalues alone
        (matrix determinant lemma: ``C adj(λ_i - A) B = -det(λ_i - A - B C)``),
        ``ρ_i = -Π_k (λ_i - μ_k) / Π_{j≠i} (λ_i - λ_j)``, with no eigenvectors.
        The samples pass a posteriori checks (DC gain and first Markov
        parameter recomputed from the residues, round-off amplification
        ``Σ|ρ_i/λ_i| / |y_f|`` below :data:`MODAL_COND_MAX`) or take the
        per-sample path.

    Returns
    -------
    BatchStepMetrics
        ``final_value, overshoot, rise_time, settling_times (band -> array),
        peak_time, horizon, fallback`` arrays (NaN where undefined).

    Examples
    --------
    >>> A = np.array([[[-1.0]], [[-2.0]]]); B = np.array([[1.0], [2.0]])
    >>> m = batch_step_metrics(A, B, np.array([1.0]))
    >>> np.round(m.rise_time, 6).tolist()   # ln 9 / a for 1/(s/a + 1)
    [2.197225, 1.098612]
    """
    A, B, C, D = _check_systems(A, B, C, D)
    mh = float(max_horizon) if isinstance(max_horizon, (int, float, np.floating)) else math.nan
    if not (math.isfinite(mh) and mh > 0):
        raise InputError(
            "max_horizon", f"must be a finite number of seconds > 0, got {max_horizon!r}"
        )
    bands = tuple(settling_bands)
    if not bands or any(not (isinstance(b, (int, float)) and 0.0 < b < 1.0) for b in bands):
        raise InputError("settling_bands", "must be relative band half-widths in (0, 1)")
    N = A.shape[0]
    yf = D - np.einsum("j,nj->n", C, np.linalg.solve(A, B[:, :, None])[:, :, 0])
    if open_loop_poles is None:
        lam, V = np.linalg.eig(A) if eig is None else eig
        Vi = np.linalg.inv(V)
        cond = np.abs(V).sum(axis=1).max(axis=1) * np.abs(Vi).sum(axis=1).max(axis=1)
        z = np.einsum("nij,nj->ni", Vi, B)
        cv = np.einsum("j,nji->ni", C, V)
        rho = cv * z
    else:
        lam = np.linalg.eigvals(A) if eig is None else eig[0]
        rho, cond = _residues_from_poles(lam, np.asarray(open_loop_poles), B @ C, yf - D)
    bad = np.nonzero(~np.all(lam.real < 0.0, axis=1))[0]
    if bad.size:
        i = int(bad[0])
        raise InputError(
            "A",
            f"sample {i} is not stable (max Re(pole) = {lam[i].real.max():.6g}); "
            "step metrics need stable systems",
        )
    scale = np.max(np.abs(lam), axis=1)
    small = np.min(np.abs(lam), axis=1) <= 1e-9 * scale
    zero_dc = np.abs(yf) <= 1e-14 * (1.0 + abs(D) + np.abs(C).sum())
    modal = (cond <= MODAL_COND_MAX) & ~small & ~zero_dc & np.all(np.isfinite(rho), axis=1)
    # the limit of the modal form must be the DC gain from the linear solve
    with np.errstate(divide="ignore", invalid="ignore"):
        c0_all = np.real(D - np.sum(rho / lam, axis=1)) / yf
    modal &= np.abs(c0_all - 1.0) <= FINAL_VALUE_TOL
    # lightly damped significant oscillations would need a huge common grid:
    # such samples take the per-sample path
    with np.errstate(divide="ignore", invalid="ignore"):
        amp = np.abs(rho / (lam * yf[:, None]))
        osc = np.abs(lam.imag) > 1e-12 * (1.0 + np.abs(lam))
        t_sig = np.log(np.maximum(amp, AMPLITUDE_TOL) / AMPLITUDE_TOL) / np.maximum(
            -lam.real, 1e-300
        )
        ring_points = np.where(osc, t_sig * np.abs(lam.imag) / (2 * np.pi) * PERIOD_POINTS, 0.0)
    modal &= np.max(ring_points, axis=1) <= MAX_RING_POINTS
    slow = np.min(-lam.real, axis=1)
    horizon = np.minimum(10.0 / slow, mh)
    out = {
        "final_value": yf,
        "overshoot": np.full(N, np.nan),
        "rise_time": np.full(N, np.nan),
        "settling_times": {b: np.full(N, np.nan) for b in bands},
        "peak_time": np.full(N, np.nan),
        "horizon": horizon,
        "fallback": ~modal,
    }
    idx = np.nonzero(modal)[0]
    if idx.size:
        a = rho[idx] / (lam[idx] * yf[idx, None])
        m = _metrics_modal(lam[idx], a, c0_all[idx], horizon[idx], bands)
        out["overshoot"][idx] = m["overshoot"]
        out["rise_time"][idx] = m["rise_time"]
        out["peak_time"][idx] = m["peak_time"]
        for b in bands:
            out["settling_times"][b][idx] = m["settling_times"][b]
    for i in np.nonzero(~modal & ~zero_dc)[0]:
        try:
            sm = step_metrics(
                control.ss(A[i], B[i][:, None], C[None, :], [[D]]),
                settling_bands=bands,
                max_horizon=mh,
            )
        except (FlexjointError, ArithmeticError, ValueError, np.linalg.LinAlgError):
            continue  # numerically intractable sample: metrics stay NaN (fallback True)
        out["overshoot"][i] = sm.overshoot
        out["rise_time"][i] = sm.rise_time
        out["peak_time"][i] = sm.peak_time
        out["horizon"][i] = sm.horizon
        for b in bands:
            out["settling_times"][b][i] = sm.settling_times[b]
    return BatchStepMetrics(**out)
