"""Batch engine: nested closed loops of many parameter samples at once (SPEC §7–§9).

For ``N`` samples of the motor-link parameters (and ``Kt``) with *fixed*
controllers ``Gc_v`` and ``Gc_p``, the state matrices of the nested closed
loop (reference -> motor angle ``qm``) are built for all samples at once as
arrays of shape ``(N, n, n)``: the plant's matrices are explicit functions of
the parameters (the 3-state velocity plant of
:func:`flexjoint.models.motorlink_ss`), the controller parts are constant.
The states are ``[delta, qm', q', qm, x_v, x_p]`` (link-side deflection, motor
and link speed, the position integrator, then the velocity and position
controller states)::

    e_p = r - qm,   r_v = Gr (C_p x_p + D_p e_p),   e_v = r_v - Gs Gf qm',
    u = C_v x_v + D_v e_v,   torque = Kt u,

exactly the interconnection of :func:`flexjoint.loops.nested_loop`. A fixed
diagonal scaling (from balancing the first sample's matrix) conditions every
sample the same way.

Then, in batch:

* **internal stability** from the eigenvalues of every closed-loop ``A``
  (``numpy.linalg.eig`` on the stacked array; a pole is stable when its real
  part is below ``-STABILITY_MARGIN (1 + |λ|)``, as :func:`flexjoint.lti.is_stable`);
  the velocity loop alone is checked too (``numpy.linalg.eigvals``);
* **exact step metrics** from the modal form of the step response,
  ``y(t) = D + Σ ρ_i (e^{λ_i t} − 1)/λ_i`` with residues ``ρ_i = (C V)_i (V⁻¹B)_i``,
  normalised by the DC gain ``−C A⁻¹ B + D``: the response is evaluated on a
  piecewise-uniform time grid chosen from the poles (fine where the fastest
  modes act, at most ``2π/(PERIOD_POINTS ω)`` while oscillatory modes are
  significant, doubling steps up to ten times the slowest time constant of
  each sample, as :func:`flexjoint.metrics.step_metrics`), by cumulative
  products of ``e^{λ h}``; crossings, the peak and the settling exits are then
  refined by a vectorised safeguarded Newton / bisection iteration on the
  exact modal formula (for the peak, on its derivative);
* samples whose eigenvector matrix is ill-conditioned (1-norm condition
  estimate above :data:`MODAL_COND_MAX`) or with a pole near the origin fall
  back to :func:`flexjoint.metrics.step_metrics` on that sample's state space
  (exact discretisation through ``expm``); ``BatchResult.fallback`` marks them.

The definitions are those of :func:`flexjoint.metrics.step_metrics`: final
value = DC gain, overshoot relative to it, rise time 10 → 90 % of it (first
crossings), settling time = last exit from the band (``inf`` if outside at
the horizon). Work is done in chunks of ``chunk`` samples (bounded memory),
optionally on several threads (numpy's LAPACK and ufunc loops release the GIL).

Examples
--------
>>> from flexjoint.models import load_parameter_set
>>> from flexjoint.robustness import UncertainBox, corners
>>> from flexjoint.study.printed import printed_tf
>>> p = load_parameter_set("comau_axis1")
>>> box = UncertainBox.from_spec(p, 1.0536, {"Kt": {"rel": 0.3}})
>>> res = evaluate(corners(box).values, printed_tf("4.13"), printed_tf("4.23"))
>>> res.stable.tolist(), np.round(res.rise_time, 4).tolist()
([True, True], [0.0758, 0.0596])
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np
import scipy.linalg as la

from ..errors import InputError, check_positive
from ..lti import STABILITY_MARGIN, ssbal
from ..metrics import MAX_HORIZON, step_metrics
from ..synthesis.simplify import Zpk
from .uncertain import PARAMETERS, is_physical

__all__ = [
    "MODAL_COND_MAX",
    "BatchResult",
    "NestedMatrices",
    "batch_step_metrics",
    "evaluate",
    "nested_matrices",
]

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

Progress = Callable[[int, int], None]


# --------------------------------------------------------------------------- controllers
def _controller(name: str, K: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    if isinstance(K, (int, float, np.floating)) and not isinstance(K, bool):
        if not math.isfinite(float(K)):
            raise InputError(name, f"must be finite, got {K!r}")
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), float(K)
    if isinstance(K, Zpk):
        ss = K.ss()
    elif isinstance(K, control.TransferFunction):
        if K.ninputs != 1 or K.noutputs != 1:
            raise InputError(name, "must be SISO")
        ss = Zpk.from_lti(K).ss()
    elif isinstance(K, control.StateSpace):
        if K.ninputs != 1 or K.noutputs != 1:
            raise InputError(name, "must be SISO")
        ss = ssbal(K)
    else:
        raise InputError(name, f"must be a Zpk, a python-control LTI or a number, got {K!r}")
    if ss.isdtime(strict=True):
        raise InputError(name, "must be continuous-time")
    A, B, C, D = (np.asarray(m, dtype=float) for m in (ss.A, ss.B, ss.C, ss.D))
    return A, B, C, float(D[0, 0])


# --------------------------------------------------------------------------- matrices
@dataclass(frozen=True)
class NestedMatrices:
    """Stacked nested closed loops ``x' = A x + B r``, ``qm = C x + D r``.

    ``A`` has shape ``(N, n, n)``, ``B`` ``(N, n)``, ``C`` ``(n,)``; ``scale``
    is the diagonal state scaling applied (``A = S⁻¹ A_phys S``); ``Av`` the
    stacked velocity-loop matrices (plant + velocity controller only).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: float
    Av: np.ndarray
    scale: np.ndarray


def _values(values: Mapping[str, Any]) -> tuple[dict[str, np.ndarray], int]:
    if not isinstance(values, Mapping):
        raise InputError("values", "must map parameter names to arrays")
    unknown = sorted(set(values) - set(PARAMETERS))
    if unknown:
        raise InputError(f"values.{unknown[0]}", f"unknown parameter; allowed: {list(PARAMETERS)}")
    missing = [n for n in PARAMETERS if n not in values]
    if missing:
        raise InputError(f"values.{missing[0]}", "missing (give every parameter, e.g. box.fill)")
    arr = {k: np.atleast_1d(np.asarray(values[k], dtype=float)).reshape(-1) for k in PARAMETERS}
    n = arr["Jm"].size
    for k, v in arr.items():
        if v.size != n:
            raise InputError(f"values.{k}", f"expected {n} values, got {v.size}")
    bad = np.nonzero(~is_physical(arr))[0]
    if bad.size:
        i = int(bad[0])
        vals = {k: float(arr[k][i]) for k in PARAMETERS}
        raise InputError("values", f"sample {i} is not physical: {vals}")
    return arr, n


def nested_matrices(
    values: Mapping[str, Any],
    Gc_v: Any,
    Gc_p: Any,
    *,
    Gs: float = 1.0 / (2.0 * math.pi),
    Kd: float = 1.0,
    Gr: float = 1.0,
    scale: np.ndarray | None = None,
) -> NestedMatrices:
    """Nested closed-loop matrices of every sample, vectorised.

    Parameters
    ----------
    values : mapping
        Every name of :data:`~flexjoint.robustness.uncertain.PARAMETERS` ->
        ``(N,)`` values (``UncertainBox.fill`` / ``Samples.values``).
    Gc_v, Gc_p : Zpk, LTI or float
        Fixed velocity and position controllers.
    Gs, Kd, Gr : float
        Loop blocks of :class:`flexjoint.loops.LoopBlocks` (``Gf = 1/(Kd Gs)``).
    scale : array, optional
        Diagonal state scaling; default from balancing the first sample.

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.robustness import UncertainBox
    >>> box = UncertainBox.from_spec(load_parameter_set("comau_axis1"), 1.0, {"Kt": {"rel": 0.1}})
    >>> M = nested_matrices(box.fill({}, 3), 2.0, 1.0)
    >>> M.A.shape
    (3, 4, 4)
    """
    v, N = _values(values)
    Av_, Bv_, Cv_, Dv = _controller("Gc_v", Gc_v)
    Ac_, Bc_, Cc_, Dc = _controller("Gc_p", Gc_p)
    check_positive("blocks.Gs", Gs)
    g = 1.0 / check_positive("blocks.Kd", Kd)  # Gs Gf with Gf = 1/(Kd Gs)
    Gr = check_positive("blocks.Gr", Gr)
    nv, nc = Av_.shape[0], Ac_.shape[0]
    n = 4 + nv + nc
    iv, ic = 4, 4 + nv
    Jm, Jl, fm, f, K, Kr, d, Kt = (v[k] for k in PARAMETERS)
    Ap = np.zeros((N, 3, 3))
    Ap[:, 0, 1] = 1.0 / Kr
    Ap[:, 0, 2] = -1.0
    Ap[:, 1, 0] = -K / (Kr * Jm)
    Ap[:, 1, 1] = -(fm + d / Kr**2) / Jm
    Ap[:, 1, 2] = d / (Kr * Jm)
    Ap[:, 2, 0] = K / Jl
    Ap[:, 2, 1] = d / (Kr * Jl)
    Ap[:, 2, 2] = -(f + d) / Jl
    kk = Kt / Jm  # torque gain into the qm' row
    # constant part
    A0 = np.zeros((n, n))
    B0 = np.zeros(n)
    A0[3, 1] = 1.0  # qm' = x_p[1]
    if nv:
        A0[iv:ic, 1] = -g * Bv_[:, 0]
        A0[iv:ic, 3] = -Gr * Dc * Bv_[:, 0]
        A0[iv:ic, iv:ic] = Av_
        if nc:
            A0[iv:ic, ic:] = Gr * np.outer(Bv_[:, 0], Cc_[0])
        B0[iv:ic] = Gr * Dc * Bv_[:, 0]
    if nc:
        A0[ic:, 3] = -Bc_[:, 0]
        A0[ic:, ic:] = Ac_
        B0[ic:] = Bc_[:, 0]
    row = np.zeros(n)  # u as a function of the state (times Kt/Jm into row 1)
    row[1] = -g * Dv
    row[3] = -Gr * Dc * Dv
    if nv:
        row[iv:ic] = Cv_[0]
    if nc:
        row[ic:] = Dv * Gr * Cc_[0]
    A = np.broadcast_to(A0, (N, n, n)).copy()
    A[:, :3, :3] += Ap
    A[:, 1, :] += kk[:, None] * row[None, :]
    B = np.broadcast_to(B0, (N, n)).copy()
    B[:, 1] += kk * (Dv * Gr * Dc)
    C = np.zeros(n)
    C[3] = 1.0
    # velocity loop alone: plant + velocity controller, input r_v
    m = 3 + nv
    Avl = np.zeros((N, m, m))
    Avl[:, :3, :3] = Ap
    Avl[:, 1, 1] += -kk * g * Dv
    if nv:
        Avl[:, 1, 3:] += kk[:, None] * Cv_[0][None, :]
        Avl[:, 3:, 1] = -g * Bv_[:, 0]
        Avl[:, 3:, 3:] = Av_
    if scale is None:
        _, (scale, _) = la.matrix_balance(A[0], permute=False, separate=True)
    s = np.asarray(scale, dtype=float)
    if s.shape != (n,) or np.any(s <= 0):
        raise InputError("scale", f"must be {n} positive numbers")
    A = A * (s[None, None, :] / s[None, :, None])
    B = B / s[None, :]
    C = C * s
    return NestedMatrices(A=A, B=B, C=C, D=Gr * Dc * 0.0, Av=Avl, scale=s)


# --------------------------------------------------------------------------- results
@dataclass(frozen=True)
class BatchResult:
    """Per-sample results of :func:`evaluate` (arrays of shape ``(N,)``).

    Metrics are NaN for samples that are not internally stable. ``fallback``
    marks samples computed by the per-sample ``expm`` path.
    """

    values: dict[str, np.ndarray] = field(repr=False)
    stable: np.ndarray
    velocity_stable: np.ndarray
    spectral_abscissa: np.ndarray
    final_value: np.ndarray
    overshoot: np.ndarray
    rise_time: np.ndarray
    settling_times: dict[float, np.ndarray]
    peak_time: np.ndarray
    horizon: np.ndarray
    fallback: np.ndarray
    poles: np.ndarray | None = field(default=None, repr=False)

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.stable.size)

    @property
    def settling_time(self) -> np.ndarray:
        """Settling time for the first band requested (5 % by default)."""
        return next(iter(self.settling_times.values()))

    def columns(self) -> dict[str, np.ndarray]:
        """Flat columns (parameters, then results) for tables and CSV."""
        out: dict[str, np.ndarray] = dict(self.values)
        out["stable"] = self.stable & self.velocity_stable
        out["spectral_abscissa"] = self.spectral_abscissa
        out["final_value"] = self.final_value
        out["overshoot"] = self.overshoot
        out["rise_time"] = self.rise_time
        for b, v in self.settling_times.items():
            out[f"settling_time_{100 * b:g}%"] = v
        out["peak_time"] = self.peak_time
        out["fallback"] = self.fallback
        return out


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


# --------------------------------------------------------------------------- evaluate
def _stable(lam: np.ndarray) -> np.ndarray:
    return np.all(lam.real < -STABILITY_MARGIN * (1.0 + np.abs(lam)), axis=1)


def _chunk(
    M: NestedMatrices, bands: tuple[float, ...], max_horizon: float, keep_poles: bool
) -> dict[str, Any]:
    N = M.A.shape[0]
    lam, V = np.linalg.eig(M.A)
    st = _stable(lam)
    vst = _stable(np.linalg.eigvals(M.Av)) if M.Av.shape[1] else np.ones(N, dtype=bool)
    res: dict[str, Any] = {
        "stable": st,
        "velocity_stable": vst,
        "spectral_abscissa": lam.real.max(axis=1),
        "final_value": np.full(N, np.nan),
        "overshoot": np.full(N, np.nan),
        "rise_time": np.full(N, np.nan),
        "settling_times": {b: np.full(N, np.nan) for b in bands},
        "peak_time": np.full(N, np.nan),
        "horizon": np.full(N, np.nan),
        "fallback": np.zeros(N, dtype=bool),
        "poles": lam if keep_poles else None,
    }
    ok = np.nonzero(st)[0]
    if ok.size:
        m = batch_step_metrics(
            M.A[ok],
            M.B[ok],
            M.C,
            M.D,
            settling_bands=bands,
            max_horizon=max_horizon,
            eig=(lam[ok], V[ok]),
        )
        for key in ("final_value", "overshoot", "rise_time", "peak_time", "horizon", "fallback"):
            res[key][ok] = m[key]
        for b in bands:
            res["settling_times"][b][ok] = m["settling_times"][b]
    return res


def _work(
    part: dict[str, np.ndarray],
    Gc_v: Any,
    Gc_p: Any,
    Gs: float,
    Kd: float,
    Gr: float,
    scale: np.ndarray,
    bands: tuple[float, ...],
    max_horizon: float,
    keep_poles: bool,
) -> dict[str, Any]:
    M = nested_matrices(part, Gc_v, Gc_p, Gs=Gs, Kd=Kd, Gr=Gr, scale=scale)
    return _chunk(M, bands, max_horizon, keep_poles)


def _work_packed(args: tuple) -> dict[str, Any]:
    return _work(*args)


def evaluate(
    values: Mapping[str, Any],
    Gc_v: Any,
    Gc_p: Any,
    *,
    Gs: float = 1.0 / (2.0 * math.pi),
    Kd: float = 1.0,
    Gr: float = 1.0,
    chunk: int = 2000,
    threads: int = 1,
    processes: int = 1,
    settling_bands: tuple[float, ...] = (0.05, 0.02),
    max_horizon: float = MAX_HORIZON,
    keep_poles: bool = False,
    progress: Progress | None = None,
) -> BatchResult:
    """Stability and exact step metrics of the nested loop for every sample.

    Parameters
    ----------
    values : mapping
        Every parameter name -> ``(N,)`` values (``Samples.values``).
    Gc_v, Gc_p : Zpk, LTI or float
        Fixed controllers.
    Gs, Kd, Gr : float
        Loop blocks (see :class:`flexjoint.loops.LoopBlocks`); ``Kt`` is a
        sampled parameter.
    chunk : int
        Samples per chunk (memory is about ``chunk · n · T · 16`` bytes for a
        grid of ``T`` points; ``T`` is a few hundred).
    threads : int
        Chunks processed concurrently by threads (numpy releases the GIL in
        most of the work).
    processes : int
        Chunks processed by this many worker processes instead (takes
        precedence over ``threads``; each worker imports flexjoint once).
    progress : callable, optional
        ``progress(done, total)`` after each chunk.

    Returns
    -------
    BatchResult

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.robustness import UncertainBox, grid
    >>> from flexjoint.study.printed import printed_tf
    >>> p = load_parameter_set("comau_axis1")
    >>> box = UncertainBox.from_spec(p, 1.0536, {"Jl": {"rel": 0.05}})
    >>> r = evaluate(grid(box, "Jl", 3).values, printed_tf("4.13"), printed_tf("4.23"))
    >>> bool(r.stable.all()), bool(np.all(r.overshoot < 0.01))
    (True, True)
    """
    v, N = _values(values)
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise InputError("chunk", f"must be an integer >= 1, got {chunk!r}")
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
        raise InputError("threads", f"must be an integer >= 1, got {threads!r}")
    if isinstance(processes, bool) or not isinstance(processes, (int, np.integer)) or processes < 1:
        raise InputError("processes", f"must be an integer >= 1, got {processes!r}")
    bands = tuple(float(b) for b in settling_bands)
    if not bands or any(not 0.0 < b < 1.0 for b in bands):
        raise InputError("settling_bands", "must be relative band half-widths in (0, 1)")
    first = nested_matrices({k: x[:1] for k, x in v.items()}, Gc_v, Gc_p, Gs=Gs, Kd=Kd, Gr=Gr).scale
    starts = list(range(0, N, int(chunk)))

    def job(s: int) -> tuple:
        part = {k: x[s : s + chunk] for k, x in v.items()}
        return (part, Gc_v, Gc_p, Gs, Kd, Gr, first, bands, max_horizon, keep_poles)

    parts: list[dict[str, Any]] = []
    done = 0
    if threads == 1 and processes == 1:
        results = (_work(*job(s)) for s in starts)
    elif processes > 1:
        ex = ProcessPoolExecutor(max_workers=int(processes))
        results = ex.map(_work_packed, (job(s) for s in starts))
    else:
        ex = ThreadPoolExecutor(max_workers=int(threads))
        results = ex.map(_work_packed, (job(s) for s in starts))
    try:
        for p in results:
            parts.append(p)
            done += p["stable"].size
            if progress:
                progress(done, N)
    finally:
        if threads > 1 or processes > 1:
            ex.shutdown()

    def cat(key: str) -> np.ndarray:
        return np.concatenate([p[key] for p in parts])

    return BatchResult(
        values=v,
        stable=cat("stable"),
        velocity_stable=cat("velocity_stable"),
        spectral_abscissa=cat("spectral_abscissa"),
        final_value=cat("final_value"),
        overshoot=cat("overshoot"),
        rise_time=cat("rise_time"),
        settling_times={b: np.concatenate([p["settling_times"][b] for p in parts]) for b in bands},
        peak_time=cat("peak_time"),
        horizon=cat("horizon"),
        fallback=cat("fallback"),
        poles=cat("poles") if keep_poles else None,
    )
