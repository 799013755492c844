"""Exact step metrics of many stable SISO systems from their modal form (SPEC §8).

Used by :mod:`flexjoint.robustness.batch`. For ``(A[i], B[i], C, D)`` with
eigen-decomposition ``A = V Λ V⁻¹`` the unit-step response normalised by the
DC gain ``y_f = D − C A⁻¹ B`` is ``r(t) = c0 + Re Σ a_i e^{λ_i t}`` with
``a_i = ρ_i / (λ_i y_f)``, ``ρ_i = (C V)_i (V⁻¹ B)_i``. It is evaluated on a
piecewise-uniform grid chosen from the poles (see :func:`_grid`); the first
10 % / 90 % crossings, the peak (root of ``r'``) and the last exit from each
settling band are refined by a vectorised safeguarded Newton / bisection
iteration on the exact formula, and grid local maxima close to a level or a
band are refined as well so that an excursion between grid points is not
missed. Samples with an ill-conditioned eigenvector matrix, a pole near the
origin or long lightly damped ringing fall back to
:func:`flexjoint.metrics.step_metrics` (exact ``expm`` discretisation).
Definitions are those of :func:`flexjoint.metrics.step_metrics`.

Examples
--------
>>> A = np.array([[[-1.0]], [[-2.0]]]); B = np.array([[1.0], [2.0]])
>>> m = batch_step_metrics(A, B, np.array([1.0]))
>>> np.round(m["rise_time"], 6).tolist()   # ln 9 / a for 1/(s/a + 1)
[2.197225, 1.098612]
"""

from __future__ import annotations

import math
from typing import Any

import control
import numpy as np

from ..metrics import MAX_HORIZON, step_metrics

__all__ = ["MODAL_COND_MAX", "batch_step_metrics"]

#: Largest 1-norm condition estimate of the eigenvector matrix for the modal path.
#: (Measured on (5.2)/(5.3) samples with estimates ~1e6: metric errors ~1e-9 relative.)
MODAL_COND_MAX = 1e8
#: Initial grid step, as a fraction of ``1 / max|λ|``.
FIRST_STEP = 0.1
#: Steps per constant-step segment of the grid (the step doubles after each).
SEGMENT_STEPS = 32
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
#: Iterations of the safeguarded Newton refinement.
REFINE_ITER = 60


# --------------------------------------------------------------------------- modal metrics
def _grid(
    wmax: float, t_end: float, ring: list[tuple[float, float]]
) -> list[tuple[float, float, int]]:
    """Piecewise-uniform grid as segments ``(t_first, step, count)``: ``SEGMENT_STEPS``
    points per segment, the step doubling after each, capped at
    ``period / PERIOD_POINTS`` while a ringing mode lasts. ``ring`` lists
    ``(omega, t_significant)`` of the oscillatory modes. The first point is 0
    and every point is below ``t_end``."""
    h = min(FIRST_STEP / wmax, t_end / SEGMENT_STEPS)
    segs = [(0.0, h, 1)]
    t = 0.0
    while t < t_end:
        count = int(min(SEGMENT_STEPS, max(0, math.ceil((t_end - t) / h) - 1)))
        if count == 0:
            break
        segs.append((t + h, h, count))
        t = t + h * count
        cap = [2.0 * np.pi / w / PERIOD_POINTS for w, ts_ in ring if ts_ > t]
        h = max(h, min([2.0 * h, *cap]))
    return segs


def _grid_times(segs: list[tuple[float, float, int]]) -> np.ndarray:
    return np.concatenate([t0 + h * np.arange(c) for t0, h, c in segs])


def _refine(fun, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Roots of ``g`` in ``[lo, hi]`` with ``g(lo) < 0 <= g(hi)``, vectorised.

    ``fun(idx, t) -> (g, g')`` evaluates samples ``idx`` at times ``t``.
    Safeguarded Newton: a Newton step inside the bracket, else bisection."""
    lo, hi = lo.copy(), hi.copy()
    x = 0.5 * (lo + hi)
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


#: Grid points evaluated together (modes that have decayed are dropped per block).
BLOCK_POINTS = 32
#: A mode is dropped from a block when ``|a_i| e^{Re(λ_i) t}`` is below this for
#: every sample of the chunk (the response is normalised to a final value of 1).
DROP_TOL = 1e-15


def _grid_response(
    lam: np.ndarray,
    a: np.ndarray,
    c0: np.ndarray,
    segs: list[tuple[float, float, int]],
    osc: np.ndarray,
) -> np.ndarray:
    """``c0 + Re Σ a_i e^{λ_i t}`` on the grid segments for every sample, ``(N, T)``.

    Conjugate modes are folded (weight 2 on the upper one), modes with a
    negligible residue are skipped, and in each segment the modes that have
    decayed below :data:`DROP_TOL` for every sample are left out. Real modes
    use the real exponential ``e^{σ t}``; oscillatory modes the cumulative
    product of ``e^{λ h}`` along the uniform segment (at most
    :data:`SEGMENT_STEPS` factors), started from the exact ``e^{λ t0}`` at the
    segment's first point."""
    w = np.where(osc, np.where(lam.imag > 0, 2.0, 0.0), 1.0)
    aw = a * w
    amp = np.abs(aw)
    live = amp > DROP_TOL
    key = np.where(live, lam.real, -np.inf)  # dead modes first, then fast -> slow
    order = np.argsort(key, axis=1, kind="stable")
    sig = np.take_along_axis(lam.real, order, axis=1)
    om = np.take_along_axis(np.where(osc, lam.imag, 0.0), order, axis=1)
    a_s = np.take_along_axis(aw, order, axis=1)
    ar = a_s.real.copy()
    amp_s = np.take_along_axis(np.where(live, amp, 0.0), order, axis=1)
    N = lam.shape[0]
    T = sum(c for _, _, c in segs)
    r = np.empty((N, T))
    col = 0
    for t0, h, cnt in segs:
        tb = t0 + h * np.arange(cnt)
        out = r[:, col : col + cnt]
        col += cnt
        with np.errstate(under="ignore"):
            env = np.max(amp_s * np.exp(sig * t0), axis=0)
        alive = np.nonzero(env > DROP_TOL)[0]
        out[:] = c0[:, None]
        if alive.size == 0:
            continue
        i0 = int(alive[0])
        oc = np.nonzero(np.any(om[:, i0:] != 0.0, axis=0))[0] + i0
        rc = np.setdiff1d(np.arange(i0, sig.shape[1]), oc)
        with np.errstate(under="ignore"):
            if rc.size:  # real modes: a e^{σ t}
                dec = np.exp(sig[:, rc, None] * tb[None, None, :])
                out += np.einsum("nm,nmt->nt", ar[:, rc], dec)
            if oc.size:  # oscillatory modes: e^{λ t} by products of e^{λ h} along the segment
                lam_oc = sig[:, oc] + 1j * om[:, oc]
                rot = np.empty((N, oc.size, cnt), dtype=complex)
                rot[:, :, 0] = np.exp(lam_oc * t0)
                if cnt > 1:
                    rot[:, :, 1:] = np.exp(lam_oc * h)[:, :, None]
                    np.cumprod(rot, axis=2, out=rot)
                out += np.einsum("nm,nmt->nt", a_s[:, oc], rot).real
    return r


def _metrics_modal(
    lam: np.ndarray,
    a: np.ndarray,
    c0: np.ndarray,
    horizon: np.ndarray,
    bands: tuple[float, ...],
) -> dict[str, Any]:
    """Step metrics of modal responses ``r(t) = c0 + Re Σ a_i e^{λ_i t}`` (final value 1)."""
    N, n = lam.shape
    wmax = float(np.max(np.abs(lam)))
    amp = np.abs(a)
    osc = np.abs(lam.imag) > 1e-12 * (1.0 + np.abs(lam))
    sig = osc & (amp > AMPLITUDE_TOL)
    ring = []
    if np.any(sig):
        # per oscillatory significant mode: how long it stays significant
        tsig = np.log(amp[sig] / AMPLITUDE_TOL) / (-lam.real[sig])
        w = np.abs(lam.imag[sig])
        # group: the fastest oscillation lasting at least as long as each duration
        order = np.argsort(-tsig)
        wmax_run = np.maximum.accumulate(w[order])
        ring = list(zip(wmax_run.tolist(), tsig[order].tolist(), strict=True))
        # keep a compact list (the cap only needs the envelope)
        if len(ring) > 32:
            sel = np.unique(np.linspace(0, len(ring) - 1, 32).astype(int))
            ring = [ring[i] for i in sel]
    segs = _grid(wmax, float(horizon.max()), ring)
    t_grid = _grid_times(segs)
    r = _grid_response(lam, a, c0, segs, osc)
    # per-sample horizon: clamp the grid and append r(H)
    eH = np.exp(lam * horizon[:, None])
    rH = c0 + np.real(np.sum(a * eH, axis=1))
    valid = t_grid[None, :] < horizon[:, None]
    tt = np.where(valid, t_grid[None, :], horizon[:, None])
    r = np.where(valid, r, rH[:, None])
    tt = np.concatenate([tt, horizon[:, None]], axis=1)
    r = np.concatenate([r, rH[:, None]], axis=1)
    rows = np.arange(N)

    def resp(idx, t, deriv=0):
        e = np.exp(lam[idx] * t[:, None])
        if deriv == 0:
            return c0[idx] + np.real(np.sum(a[idx] * e, axis=1))
        return np.real(np.sum(a[idx] * lam[idx] ** deriv * e, axis=1))

    def g_level(level):
        def fun(idx, t):
            e = np.exp(lam[idx] * t[:, None])
            y = c0[idx] + np.real(np.sum(a[idx] * e, axis=1))
            dy = np.real(np.sum(a[idx] * lam[idx] * e, axis=1))
            return y - level, dy

        return fun

    out: dict[str, Any] = {}
    # rise: first crossings of 10 % and 90 %
    cross = {}
    for level in (0.1, 0.9):
        hit = r >= level
        anyhit = hit.any(axis=1)
        k = np.argmax(hit, axis=1)
        tc = np.full(N, np.nan)
        tc[anyhit & (k == 0)] = tt[anyhit & (k == 0), 0]
        sel_i = np.nonzero(anyhit & (k > 0))[0]
        if sel_i.size:
            lo = tt[sel_i, k[sel_i] - 1]
            hi = tt[sel_i, k[sel_i]]
            f = g_level(level)
            tc[sel_i] = _refine(lambda idx, t, f=f, s=sel_i: f(s[idx], t), lo, hi)
        # a grid local maximum just below the level, before the first crossing
        # found, may reach the level between grid points
        Tn = r.shape[1]
        kf = np.where(anyhit, k, Tn)
        kk = np.arange(1, Tn - 1)
        cand = (
            (r[:, 1:-1] >= r[:, :-2])
            & (r[:, 1:-1] >= r[:, 2:])
            & (r[:, 1:-1] > level - NEAR_LEVEL)
            & (kk[None, :] < kf[:, None])
            & (tt[:, 2:] > tt[:, 1:-1])
        )
        si, ki = np.nonzero(cand)
        if si.size:
            ki = ki + 1
            lo, hi = tt[si, ki - 1], tt[si, ki + 1]
            ok = (resp(si, lo, 1) > 0) & (resp(si, hi, 1) < 0)
            si, ki, lo, hi = si[ok], ki[ok], lo[ok], hi[ok]
        if si.size:

            def dfun(idx, t, s=si):
                e = np.exp(lam[s[idx]] * t[:, None])
                al = a[s[idx]] * lam[s[idx]]
                return -np.real(np.sum(al * e, axis=1)), -np.real(
                    np.sum(al * lam[s[idx]] * e, axis=1)
                )

            text = _refine(dfun, lo, hi)
            ex = resp(si, text, 0) >= level
            si, ki, lo, text = si[ex], ki[ex], lo[ex], text[ex]
            if si.size:
                order = np.lexsort((ki, si))  # per sample the earliest
                first = np.ones(order.size, dtype=bool)
                first[1:] = si[order][1:] != si[order][:-1]
                pick = order[first]
                s2 = si[pick]
                f = g_level(level)
                tc[s2] = _refine(lambda idx, t, f=f, s=s2: f(s[idx], t), lo[pick], text[pick])
        cross[level] = tc
    out["rise_time"] = cross[0.9] - cross[0.1]
    # peak: grid argmax, then the root of r' in the neighbouring intervals
    k = np.argmax(r, axis=1)
    rmax = r[rows, k]
    tpk = tt[rows, k]
    inner = (k > 0) & (tt[rows, k] < horizon)
    sel_i = np.nonzero(inner)[0]
    if sel_i.size:
        lo, hi = tt[sel_i, k[sel_i] - 1], tt[sel_i, k[sel_i] + 1]
        dlo = resp(sel_i, lo, 1)
        dhi = resp(sel_i, hi, 1)
        br = (dlo > 0) & (dhi < 0)
        s2 = sel_i[br]
        if s2.size:

            def fun(idx, t, s=s2):
                e = np.exp(lam[s[idx]] * t[:, None])
                al = a[s[idx]] * lam[s[idx]]
                return -np.real(np.sum(al * e, axis=1)), -np.real(
                    np.sum(al * lam[s[idx]] * e, axis=1)
                )

            tp = _refine(fun, lo[br], hi[br])
            rp = resp(s2, tp, 0)
            better = rp > rmax[s2]
            rmax[s2[better]] = rp[better]
            tpk[s2[better]] = tp[better]
    ov = np.maximum(0.0, rmax - 1.0)
    out["overshoot"] = ov
    out["peak_time"] = np.where(ov > 0, tpk, np.nan)
    # settling: last exit from each band
    err = np.abs(r - 1.0)
    sett = {}
    for b in bands:
        outside = err > b
        anyout = outside.any(axis=1)
        j = (r.shape[1] - 1) - np.argmax(outside[:, ::-1], axis=1)
        ts = np.where(anyout, np.nan, 0.0)
        ts[anyout & (j == r.shape[1] - 1)] = np.inf
        sel_i = np.nonzero(anyout & (j < r.shape[1] - 1))[0]
        if sel_i.size:
            jj = j[sel_i]
            sgn = np.where(r[sel_i, jj] > 1.0, 1.0, -1.0)
            lo, hi = tt[sel_i, jj], tt[sel_i, jj + 1]

            def fun(idx, t, s=sel_i, sg=sgn, b=b):
                e = np.exp(lam[s[idx]] * t[:, None])
                y = c0[s[idx]] + np.real(np.sum(a[s[idx]] * e, axis=1))
                dy = np.real(np.sum(a[s[idx]] * lam[s[idx]] * e, axis=1))
                # g < 0 outside the band (left end), >= 0 inside (right end)
                return b - sg[idx] * (y - 1.0), -sg[idx] * dy

            ts[sel_i] = _refine(fun, lo, hi)
        # a local extremum between grid points may leave the band although the
        # neighbouring samples are inside: check every grid local maximum of
        # |r - 1| above NEAR_BAND * b after the last exit found
        Tn = r.shape[1]
        jl = np.where(anyout, j, -1)
        k = np.arange(1, Tn - 1)
        cand = (
            (err[:, 1:-1] >= err[:, :-2])
            & (err[:, 1:-1] >= err[:, 2:])
            & (err[:, 1:-1] > NEAR_BAND * b)
            & (err[:, 1:-1] <= b)
            & (k[None, :] > jl[:, None])
            & (tt[:, 2:] > tt[:, 1:-1])
        )
        si, ki = np.nonzero(cand)
        if si.size:
            ki = ki + 1
            sg = np.where(r[si, ki] > 1.0, 1.0, -1.0)
            lo, hi = tt[si, ki - 1], tt[si, ki + 1]
            dlo = sg * resp(si, lo, 1)
            dhi = sg * resp(si, hi, 1)
            ok = (dlo > 0) & (dhi < 0)
            si, ki, sg, lo, hi = si[ok], ki[ok], sg[ok], lo[ok], hi[ok]
        if si.size:

            def dfun(idx, t, s=si, sg=sg):
                e = np.exp(lam[s[idx]] * t[:, None])
                al = a[s[idx]] * lam[s[idx]]
                d1 = np.real(np.sum(al * e, axis=1))
                d2 = np.real(np.sum(al * lam[s[idx]] * e, axis=1))
                return -sg[idx] * d1, -sg[idx] * d2

            text = _refine(dfun, lo, hi)
            ex = sg * (resp(si, text, 0) - 1.0) > b
            si, ki, sg, text, hi = si[ex], ki[ex], sg[ex], text[ex], hi[ex]
            if si.size:
                # per sample the latest excursion
                order = np.lexsort((-ki, si))
                first = np.ones(order.size, dtype=bool)
                first[1:] = si[order][1:] != si[order][:-1]
                pick = order[first]
                s2, sg2, lo2, hi2 = si[pick], sg[pick], text[pick], hi[pick]

                def efun(idx, t, s=s2, sg=sg2, b=b):
                    e = np.exp(lam[s[idx]] * t[:, None])
                    y = c0[s[idx]] + np.real(np.sum(a[s[idx]] * e, axis=1))
                    dy = np.real(np.sum(a[s[idx]] * lam[s[idx]] * e, axis=1))
                    return b - sg[idx] * (y - 1.0), -sg[idx] * dy

                ts[s2] = _refine(efun, lo2, hi2)
        sett[b] = ts
    out["settling_times"] = sett
    return out


def batch_step_metrics(
    A: np.ndarray,
    B: np.ndarray,
    C: np.ndarray,
    D: float = 0.0,
    *,
    settling_bands: tuple[float, ...] = (0.05, 0.02),
    max_horizon: float = MAX_HORIZON,
    eig: tuple[np.ndarray, np.ndarray] | None = None,
) -> dict[str, Any]:
    """Exact step metrics of stable SISO systems ``(A[i], B[i], C, D)``, batched.

    Parameters
    ----------
    A : (N, n, n) array
    B : (N, n) array
    C : (n,) array
    D : float
    eig : (lam, V), optional
        Eigen-decomposition of ``A`` if already computed.

    Returns
    -------
    dict
        ``final_value, overshoot, rise_time, settling_times (band -> array),
        peak_time, horizon, fallback`` arrays (NaN where undefined).

    Examples
    --------
    >>> A = np.array([[[-1.0]], [[-2.0]]]); B = np.array([[1.0], [2.0]])
    >>> m = batch_step_metrics(A, B, np.array([1.0]))
    >>> np.round(m["rise_time"], 6).tolist()   # ln 9 / a for 1/(s/a + 1)
    [2.197225, 1.098612]
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    C = np.asarray(C, dtype=float)
    N = A.shape[0]
    lam, V = np.linalg.eig(A) if eig is None else eig
    Vi = np.linalg.inv(V)
    cond = np.abs(V).sum(axis=1).max(axis=1) * np.abs(Vi).sum(axis=1).max(axis=1)
    z = np.einsum("nij,nj->ni", Vi, B)
    cv = np.einsum("j,nji->ni", C, V)
    rho = cv * z
    yf = D - np.einsum("j,nj->n", C, np.linalg.solve(A, B[:, :, None])[:, :, 0])
    scale = np.max(np.abs(lam), axis=1)
    small = np.min(np.abs(lam), axis=1) <= 1e-9 * scale
    zero_dc = np.abs(yf) <= 1e-14 * (1.0 + abs(D) + np.abs(C).sum())
    modal = (cond <= MODAL_COND_MAX) & ~small & ~zero_dc & np.all(np.isfinite(rho), axis=1)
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
    horizon = np.minimum(10.0 / slow, max_horizon)
    bands = tuple(settling_bands)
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
        c0 = np.real(D - np.sum(rho[idx] / lam[idx], axis=1)) / yf[idx]
        m = _metrics_modal(lam[idx], a, c0, horizon[idx], bands)
        out["overshoot"][idx] = m["overshoot"]
        out["rise_time"][idx] = m["rise_time"]
        out["peak_time"][idx] = m["peak_time"]
        for b in bands:
            out["settling_times"][b][idx] = m["settling_times"][b]
    for i in np.nonzero(~modal & ~zero_dc)[0]:
        sm = step_metrics(
            control.ss(A[i], B[i][:, None], C[None, :], [[D]]),
            settling_bands=bands,
            max_horizon=max_horizon,
        )
        out["overshoot"][i] = sm.overshoot
        out["rise_time"][i] = sm.rise_time
        out["peak_time"][i] = sm.peak_time
        out["horizon"][i] = sm.horizon
        for b in bands:
            out["settling_times"][b][i] = sm.settling_times[b]
    return out
