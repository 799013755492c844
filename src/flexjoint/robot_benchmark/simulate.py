"""Closed-loop simulation of the nonlinear four-mass benchmark axis.

The loop (docs/robot-benchmark.md#loop): the measured motor angle
``qm(t - tau) + noise(t - tau)`` (loop delay ``tau``, a continuous transport
delay as in the benchmark's Simulink model) is sampled at ``t_k = k Ts``; the
discrete controller acts on ``e_k = r - y_k`` with ``r = 0``; its output is
saturated to +-20 N m (the recorded torque), multiplied by the loop gain and
held (ZOH) over ``[t_k, t_{k+1})``.

Integration is exact, not an ODE solver. Between gear-spring breakpoints the
plant is linear, the torque is constant and the disturbances are linear in
time (see :mod:`.scenario`), so each 0.5 ms step is one precomputed matrix
exponential of the augmented system ``[x; F; dF]`` for the current spring
segment. A step whose end deflection leaves the segment, or whose deflection
rate changes sign (an extremum inside the step), is redone on a slow path:
the exact solution inside the step is the power series ``sum_j s^j/j! M^j z``
(converged to round-off since ``||M|| Ts < 1``); the deflection polynomial is
scanned on 16 sub-points, the crossing time is found with Brent's method to
round-off, the spring segment is switched there, and the remainder is
integrated in the new segment. An excursion across a breakpoint that starts
and ends between two of the 16 scan points of a step with monotone end
rates is not detected (depth < ~1e-9 rad in practice).

A fractional loop delay (``1.1 * 0.5 ms`` in the model sets) samples ``qm`` at
``t_{k-m-1} + (Ts - delta)``, which the integrator evaluates exactly inside the
step; the held noise sample is the one active at ``t_k - tau``.

Two engines (``simulate(..., method=...)``). The default, ``"block"``
(:mod:`.blocksim`), computes the stretches without breakpoint crossing or
saturation as blocks of a linear time-invariant recursion in numpy and takes
every other step exactly as the per-step loop does (its tests, saturation
and slow path); it agrees with the per-step loop to round-off accumulated
over the run and is 4-9x faster (55 s nominal run: 0.18 s
(PID) and 0.21 s (14-state H-inf) against 0.75 s and 1.9 s, 2-core machine
under load). ``"step"`` is the per-step loop below (the
reference; unchanged by the block engine).

The per-step loop is plain Python floats: a loop generated once per controller
order, with the matrices unrolled into local variables (no numba). It steps
the state in the real modal coordinates of each spring slope (the transition
matrix is then block diagonal: 14 instead of 64 products), with the
disturbance terms of each slope precomputed for the whole scenario; the state
is mapped back to physical coordinates after the run. The modal basis costs
about one digit (agreement with a tight ``solve_ivp`` ~1e-10 instead of
~1e-11); a slope whose basis is ill-conditioned (condition > 1e6) is stepped
in physical coordinates.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache

import control
import numpy as np
import scipy.linalg
from scipy.optimize import brentq

from ..errors import InputError, check_positive
from ..models.fourmass import TOOL_WEIGHTS_MM, GearSegments, fourmass_matrices, gear_segments
from ..models.params import FourMassParams
from ._threads import single_blas_thread
from .blocksim import _mm, run_blocked
from .model import (
    MULTIPLIER_NAMES,
    NOMINAL_DELAY,
    TORQUE_LIMIT,
    BenchmarkModel,
    SimResult,
    check_controller,
    model_from_multipliers,
    nominal_model,
)
from .scenario import SAMPLE_TIME, Scenario

__all__ = [
    # defined in .model, importable from here as well
    "MULTIPLIER_NAMES",
    "NOMINAL_DELAY",
    "TORQUE_LIMIT",
    "BenchmarkModel",
    "SimResult",
    "model_from_multipliers",
    "nominal_model",
    # the exact simulator
    "closed_loop_discrete",
    "continuous_plant",
    "simulate",
]

#: deflection [rad] beyond which a run counts as diverged
DIVERGED_DEFLECTION = 1e3
_SCAN_POINTS = 16


def continuous_plant(model: BenchmarkModel, k1: float | None = None) -> control.StateSpace:
    """Linear plant at gear stiffness ``k1`` (default: the high ``k1``), in the
    simulator's own coordinates: inputs ``[u, w_m, w_a]``, outputs ``[qm, z]``.

    Parameters
    ----------
    model : BenchmarkModel
        The plant (only its physical parameters are used: neither the loop
        gain nor the delay).
    k1 : float, optional
        Gear stiffness [N m/rad] of the linearisation; ``None``: the high
        stiffness ``model.params.k1``.

    Returns
    -------
    control.StateSpace
        Eight states (four angles [rad], four rates [rad/s]); torques [N m]
        in, motor angle ``qm`` [rad] and tool position ``z`` [mm] out.

    Examples
    --------
    >>> P = continuous_plant(nominal_model())
    >>> P.nstates, P.ninputs, P.noutputs
    (8, 3, 2)
    """
    m = fourmass_matrices(model.params, k1)
    return control.ss(m.A, m.B, m.C, np.zeros((2, 3)))


def _augmented(p: FourMassParams, k1: float) -> np.ndarray:
    """``M`` (16x16) of ``[x; F; dF]``: the plant driven by forces ``F`` that
    are linear in time over a step (``dF`` constant)."""
    mech = fourmass_matrices(p, k1)
    A, Bf = mech.A, mech.Bf
    M = np.zeros((16, 16))
    M[:8, :8] = A
    M[:8, 8:12] = Bf
    M[8:12, 12:16] = np.eye(4)
    return M


@dataclass
class _Segment:
    """Per-piece discrete constants of the fast path, in the modal coordinates
    of the piece's slope."""

    lo: float
    hi: float
    offset: float
    slope: int
    consts: tuple  # Phi entries on the pattern, gu (8), cv (8), deflection/rate/qm rows (8 each)
    mid: tuple  # fractional-delay row (8), its u gain and constant, or ()


@dataclass
class _Plant:
    h: float
    gear: GearSegments
    segments: list[_Segment]
    mpow: list[np.ndarray]  # per slope: (J+1, 16, 16) of M^j / j!
    theta: float  # intra-step sampling instant of the fractional delay (0: none)
    m: int  # integer part of the delay in samples
    T: list[np.ndarray]  # per slope: modal basis (x = T xm)
    Ti: list[np.ndarray]
    exo_gain: list[np.ndarray]  # per slope: (8 or 9, 4) map of [wm0, wa0, dwm, dwa]
    pattern: tuple  # (i, j) entries of the modal Phi that the fast loop multiplies
    exo_cache: dict = field(default_factory=dict)
    inputs: np.ndarray | None = None  # (4, N): wm0, wa0, dwm, dwa
    gain: float = 1.0
    expm: list = field(default_factory=list)  # per slope: (expm(M h), expm(M theta) or None)
    window: tuple = (0, None)  # steps [k0, k1) that exo() covers
    fast_scan: bool = False  # slow path: scan by a Vandermonde product instead of polyval
    vander: dict = field(default_factory=dict)  # J -> (16, J+1) powers of the full-step grid
    slow_step: Callable | None = None  # _slow_step (for blocksim, which cannot import it)

    def exo(self, slope: int) -> tuple:
        """Per-step exogenous terms of ``slope`` on the steps of ``window``
        (a float memoryview per modal row, indexed from ``window[0]``:
        indexing gives Python floats, as fast as a list, without a copy)."""
        key = (slope, *self.window)
        got = self.exo_cache.get(key)
        if got is None:
            k0, k1 = self.window
            E = np.ascontiguousarray(self.exo_gain[slope] @ self.inputs[:, k0:k1])
            got = tuple(memoryview(row) for row in E)
            self.exo_cache[key] = got
        return got


def _series_terms(M: np.ndarray, h: float) -> int:
    nrm = float(np.linalg.norm(M, 1)) * h
    if nrm > 2.0:
        raise InputError(
            "model", f"plant too fast for the exact stepping (||M|| Ts = {nrm:.2f} > 2)"
        )
    j, term = 0, 1.0
    while term > 1e-19 and j < 60:
        j += 1
        term *= nrm / j
    return j + 1


def _modal_basis(A: np.ndarray) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """Real modal basis of ``A`` (2x2 blocks for complex pairs) and its blocks;
    identity (one 8x8 block) if ``A`` is badly conditioned for it."""
    w, V = np.linalg.eig(A)
    cols, blocks = [], []
    order = np.argsort(-np.abs(w.imag) + 0.0)
    for i in order:
        if w[i].imag > 0:
            v = V[:, i] / np.linalg.norm(V[:, i])
            blocks.append((len(cols), len(cols) + 2))
            cols += [v.real, v.imag]
    for i in order:
        if w[i].imag == 0:
            blocks.append((len(cols), len(cols) + 1))
            cols.append(V[:, i].real / np.linalg.norm(V[:, i].real))
    T = np.array(cols).T
    if T.shape != A.shape or np.linalg.cond(T) > 1e6:
        return np.eye(len(A)), [(0, len(A))]
    return T, blocks


def _prepare(model: BenchmarkModel, h: float) -> _Plant:
    p = model.params
    gear = gear_segments(p)
    tau = model.delay
    m = int(math.floor(tau / h + 1e-9))
    delta = tau - m * h
    theta = 0.0 if delta <= 1e-9 * h else h - delta
    per_slope, mpow, Ts, Tis, exo_gain = [], [], [], [], []
    pattern: set[tuple[int, int]] = set()
    for k in gear.slopes:
        M = _augmented(p, float(k))
        E = scipy.linalg.expm(M * h)
        Et = scipy.linalg.expm(M * theta) if theta else None
        T, blocks = _modal_basis(M[:8, :8])
        Ti = np.linalg.inv(T)
        Pm = Ti @ E[:8, :8] @ T
        mask = np.zeros((8, 8), dtype=bool)
        for a, b in blocks:
            mask[a:b, a:b] = True
        if np.abs(Pm[~mask]).max(initial=0.0) > 1e-12 * np.abs(Pm).max():
            T, Ti, Pm, mask = np.eye(8), np.eye(8), E[:8, :8], np.ones((8, 8), dtype=bool)
        Pm = np.where(mask, Pm, 0.0)
        pattern |= {(int(i), int(j)) for i, j in zip(*np.nonzero(mask), strict=True)}
        G = np.column_stack([E[:8, 8], E[:8, 11], E[:8, 12] / h, E[:8, 15] / h])
        rows = Ti @ G
        if Et is not None:
            rows = np.vstack([rows, [Et[0, 8], Et[0, 11], Et[0, 12] / h, Et[0, 15] / h]])
        per_slope.append((E, Et, Pm))
        Ts.append(T)
        Tis.append(Ti)
        exo_gain.append(rows)
        # powers in balanced coordinates (terms then decay monotonically),
        # mapped back: D Mb^j D^-1 / j! = M^j / j!
        Mb, (dsc, _) = scipy.linalg.matrix_balance(M, permute=False, separate=True)
        J = _series_terms(Mb, h)
        pw = [np.eye(16)]
        for j in range(1, J + 1):
            pw.append(pw[-1] @ Mb / j)
        mpow.append(np.array(pw) * dsc[None, :, None] / dsc[None, None, :])
    pat = tuple(sorted(pattern))
    segs = []
    for i in range(len(gear.lo)):
        si = int(gear.slope_index[i])
        E, Et, Pm = per_slope[si]
        T, Ti = Ts[si], Tis[si]
        c = float(gear.offset[i])
        gu = Ti @ E[:8, 8] * model.gain
        cv = Ti @ (-c * E[:8, 8] + c * E[:8, 9])
        rows = np.concatenate([T[0] - T[1], T[4] - T[5], T[0]])
        phi = [Pm[a, b] for a, b in pat]
        consts = tuple(float(v) for v in np.concatenate([phi, gu, cv, rows]))
        mid: tuple = ()
        if Et is not None:
            r = Et[0]
            mid = tuple(
                float(v)
                for v in np.concatenate([r[:8] @ T, [r[8] * model.gain, -c * r[8] + c * r[9]]])
            )
        lo = max(float(gear.lo[i]), -DIVERGED_DEFLECTION)
        hi = min(float(gear.hi[i]), DIVERGED_DEFLECTION)
        segs.append(_Segment(lo, hi, c, si, consts, mid))
    expm = [(E, Et) for E, Et, _ in per_slope]
    return _Plant(
        h, gear, segs, mpow, theta, m, Ts, Tis, exo_gain, pat, gain=model.gain, expm=expm,
        slow_step=_slow_step,
    )  # fmt: skip


def _horner(c: list, t: float) -> float:
    """``numpy.polyval(c, t)`` for a float ``t`` (the same operations, so the
    same bits), without numpy's per-call overhead."""
    y = 0.0
    for ci in c:
        y = y * t + ci
    return y


def _horner_grid(c: list, t: np.ndarray) -> np.ndarray:
    """``numpy.polyval(c, t)`` for an array ``t`` (same operations, same bits)."""
    y = np.zeros_like(t)
    for ci in c:
        y *= t
        y += ci
    return y


def _slow_step(plant: _Plant, x: tuple, seg: int, force: tuple) -> tuple[tuple, int, float, bool]:
    """Exact step with breakpoint crossings: returns the new state, the new
    segment, ``qm`` at the fractional-delay instant (NaN if none) and whether
    the run diverged."""
    h, gear = plant.h, plant.gear
    ug, wa, dm, da = force
    c = plant.segments[seg].offset
    z = np.array([*x, ug - c, c, 0.0, wa, dm / h, 0.0, 0.0, da / h])
    a, qmid = 0.0, math.nan
    theta = plant.theta
    for _ in range(64):
        s = plant.segments[seg]
        L = h - a
        Mp = plant.mpow[gear.slope_index[seg]]
        if plant.fast_scan:  # one matrix-vector product instead of J+1
            V = (Mp.reshape(-1, 16) @ z).reshape(-1, 16)
        else:
            V = Mp @ z  # (J+1, 16): M^j z / j!
        pd = V[:, 0] - V[:, 1]  # deflection polynomial, ascending powers
        pv = pd[::-1].tolist()
        grid = L * np.arange(1, _SCAN_POINTS + 1) / _SCAN_POINTS
        if not plant.fast_scan:
            vals = _horner_grid(pv, grid)
        elif a == 0.0:  # the same values to round-off; the scan only brackets
            G = plant.vander.get(len(pd))
            if G is None:
                G = plant.vander[len(pd)] = grid[:, None] ** np.arange(len(pd))
            vals = G @ pd
        else:
            vals = (grid[:, None] ** np.arange(len(pd))) @ pd
        out = np.nonzero((vals < s.lo - 1e-13) | (vals > s.hi + 1e-13))[0]
        if not len(out):
            tend = L
        else:
            i = int(out[0])
            b = s.hi if vals[i] > s.hi else s.lo
            sgn = 1.0 if b == s.hi else -1.0
            left = 0.0 if i == 0 else float(grid[i - 1])

            def g(t, b=b, sgn=sgn, pv=pv):
                return sgn * (_horner(pv, t) - b) - 1e-13

            if g(left) >= 0.0:  # already on the boundary: switch at once
                tend = left
            else:
                tend = float(brentq(g, left, float(grid[i]), xtol=1e-17, rtol=1e-15))
        if theta and a <= theta <= a + tend:
            qmid = _horner(V[::-1, 0].tolist(), theta - a)
        powers = tend ** np.arange(V.shape[0])
        z = powers @ V
        if not len(out):
            break
        if abs(b) >= DIVERGED_DEFLECTION:
            return tuple(z[:8]), seg, qmid, True
        new = seg + (1 if b == s.hi else -1)
        cn = plant.segments[new].offset
        z[8] += s.offset - cn
        z[9] += cn - s.offset
        seg, a = new, a + tend
        if a >= h:
            break
    return tuple(float(v) for v in z[:8]), seg, qmid, False


def _slow_modal(plant: _Plant, xm: tuple, seg: int, k: int, u: float) -> tuple:
    """:func:`_slow_step` from the fast loop's modal coordinates: returns the
    new modal state (in the new segment's basis), the new segment, ``qm`` at
    the fractional-delay instant, the divergence flag, deflection and rate."""
    si = plant.segments[seg].slope
    x = plant.T[si] @ np.array(xm)
    w = plant.inputs
    force = (plant.gain * u + w[0, k], w[1, k], w[2, k] * plant.h, w[3, k] * plant.h)
    xn, seg2, qmid, bad = _slow_step(plant, tuple(x), seg, force)
    xa = np.array(xn)
    xmn = plant.Ti[plant.segments[seg2].slope] @ xa
    return tuple(float(v) for v in xmn), seg2, qmid, bad, xa[0] - xa[1], xa[4] - xa[5]


@lru_cache(maxsize=16)
def _loop_function(nc: int, frac: bool, pattern: tuple, aw: bool = False):
    """Generate the fast closed-loop stepping function for a controller of
    order ``nc`` (``frac``: fractional loop delay) and the modal sparsity
    ``pattern`` of the plant's transition matrix; ``aw``: the controller
    tuple ends with an anti-windup gain ``w`` and the state update gets
    ``w (u_applied - u_command)``.

    ``_run`` steps ``k0 .. n-1`` from the modal state ``x``, controller state
    ``xc`` and segment ``seg``; ``ra``, ``dp`` are the deflection rate and
    deflection at the start of step ``k0`` (0 at rest). The exogenous rows of
    ``plant.exo`` are indexed from ``plant.window[0]``. Returns ``(k, seg,
    diverged, xc, ra, dp)`` at the end, so that a run can be continued."""
    X = [f"x{i}" for i in range(8)]
    N = [f"n{i}" for i in range(8)]
    XC = [f"c{i}" for i in range(nc)]
    L: list[str] = []
    w = L.append
    w(
        "def _run(k0, n, x, xc, seg, segs, ctrl, plant, slow, noise, Y, U, XS, SW, umax, m, hh,"
        " ra=0.0, dp=0.0):"
    )
    w(f"    {', '.join(X)}, = x")
    if nc:
        w(f"    {', '.join(XC)}, = xc")
    names = [f"a{i}_{j}" for i in range(nc) for j in range(nc)]
    names += [f"b{i}" for i in range(nc)] + [f"cc{j}" for j in range(nc)] + ["dd"]
    if aw:
        names += [f"w{i}" for i in range(nc)]
    w(f"    {', '.join(names)}, = ctrl")
    P = [f"p{i}_{j}" for i, j in pattern]
    seg_names = P + [f"{v}{i}" for v in ("gu", "cv", "dr", "rr", "qr") for i in range(8)]
    mid = [f"r{j}" for j in range(8)] + ["rgu", "rcv"]
    ex = [f"e{i}" for i in range(8)] + (["em"] if frac else [])

    def load(indent: str) -> None:
        w(f"{indent}s = segs[seg]")
        w(f"{indent}lo = s.lo; hi = s.hi")
        w(f"{indent}({', '.join(seg_names)},) = s.consts")
        w(f"{indent}({', '.join(ex)},) = plant.exo(s.slope)")
        if frac:
            w(f"{indent}({', '.join(mid)},) = s.mid")

    load("    ")
    w("    app_u = U.append; app_x = XS.append; app_y = Y.append")
    w("    kb = plant.window[0]")
    w("    for k in range(k0, n):")
    w("        kr = k - kb")
    w("        j = k - m" + (" - 1" if frac else ""))
    w("        e = -Y[j] if j >= 0 else 0.0")
    w("        u = " + " + ".join([f"cc{j}*c{j}" for j in range(nc)] + ["dd*e"]))
    if aw:
        w("        u0 = u")
    w("        if u > umax:\n            u = umax\n        elif u < -umax:\n            u = -umax")
    for i in range(nc):
        terms = [f"a{i}_{j}*c{j}" for j in range(nc)] + [f"b{i}*e"]
        w(f"        t{i} = " + " + ".join(terms + ([f"w{i}*(u - u0)"] if aw else [])))
    for i in range(8):
        terms = " + ".join(f"p{a}_{b}*x{b}" for a, b in pattern if a == i)
        w(f"        n{i} = {terms} + gu{i}*u + e{i}[kr] + cv{i}")
    if frac:
        terms = " + ".join(f"r{j}*x{j}" for j in range(8))
        w(f"        qmid = {terms} + rgu*u + em[kr] + rcv")
    w("        d = " + " + ".join(f"dr{i}*n{i}" for i in range(8)))
    w("        rb = " + " + ".join(f"rr{i}*n{i}" for i in range(8)))
    w("        go = d < lo or d > hi")
    # extremum inside the step: with a linear rate the excursion beyond the end
    # points is <= h/2 min(|ra|, |rb|); test h/2 (|ra| + |rb|) (factor >= 2)
    w("        if not go and ra*rb < 0.0:")
    w("            ex = hh*(abs(ra) + abs(rb))")
    w("            go = (d if d > dp else dp) + ex > hi or (d if d < dp else dp) - ex < lo")
    w("        if go:")
    w(f"            nn, seg2, qm2, bad, d, rb = slow(plant, ({', '.join(X)}), seg, k, u)")
    w(f"            {', '.join(N)}, = nn")
    if frac:
        w("            if qm2 == qm2:\n                qmid = qm2")
    w("            if bad:")
    w("                return k, seg, True, (), 0.0, 0.0")
    w("            if seg2 != seg:")
    w("                seg = seg2")
    w("                SW.append((k + 1, seg))")
    load("                ")
    w(f"        {', '.join(X)} = {', '.join(N)}")
    for i in range(nc):
        w(f"        c{i} = t{i}")
    w("        ra = rb; dp = d")
    w("        app_u(u)")
    w(f"        app_x(({', '.join(X)}))")
    if frac:
        w("        app_y(qmid + noise[k])")
    else:
        w("        app_y(" + " + ".join(f"qr{i}*x{i}" for i in range(8)) + " + noise[k + 1])")
    w(f"    return n, seg, False, ({''.join(c + ', ' for c in XC)}), ra, dp")
    src = "\n".join(L)
    ns: dict = {}
    exec(compile(src, f"<flexjoint.robot_benchmark loop nc={nc} frac={frac}>", "exec"), ns)  # noqa: S102
    return ns["_run"]


def simulate(
    controller: control.StateSpace,
    model: BenchmarkModel,
    scenario: Scenario,
    *,
    torque_limit: float = TORQUE_LIMIT,
    method: str = "block",
    antiwindup: np.ndarray | None = None,
) -> SimResult:
    """Run the benchmark loop for one plant.

    Parameters
    ----------
    controller : control.StateSpace
        Discrete SISO controller ``e -> u`` with ``dt = scenario.ts``.
    model : BenchmarkModel
        Plant, loop gain and delay.
    scenario : Scenario
        Disturbances and noise (:func:`.scenario.make_scenario`).
    torque_limit : float
        Saturation of the controller output [N m].
    method : {"block", "step"}
        ``"block"`` (default): block stepping of the linear stretches
        (:mod:`.blocksim`) with the exact per-step loop where a step crosses
        a breakpoint or saturates; ``"step"``: the per-step loop throughout
        (the reference; same results to round-off, 4-9x slower).
    antiwindup : numpy.ndarray, optional
        Anti-windup gain ``w`` (one entry per controller state): the
        controller update becomes ``x_c = A x_c + B e + w (u_applied - u)``
        with ``u_applied`` the saturated torque
        (:mod:`flexjoint.simulate.antiwindup`); None: none (the default).

    Examples
    --------
    >>> from flexjoint.robot_benchmark.controllers import example_pid
    >>> from flexjoint.robot_benchmark.scenario import make_scenario
    >>> r = simulate(example_pid(), nominal_model(), make_scenario(0, duration=1.0))
    >>> r.diverged, r.u.shape, bool(abs(r.z).max() < 10)
    (False, (2000,), True)
    """
    with single_blas_thread():
        return _simulate(controller, model, scenario, torque_limit, method, antiwindup)


def _simulate(
    controller: control.StateSpace,
    model: BenchmarkModel,
    scenario: Scenario,
    torque_limit: float,
    method: str,
    antiwindup: np.ndarray | None = None,
) -> SimResult:
    h = scenario.ts
    K = check_controller(controller, h)
    umax = check_positive("torque_limit", torque_limit)
    if method not in ("block", "step"):
        raise InputError("method", f"must be 'block' or 'step', got {method!r}")
    plant = _prepare(model, h)
    n = scenario.n_steps
    wm0, wa0 = scenario.wm_start, scenario.wa_start
    plant.inputs = np.vstack([wm0, wa0, (scenario.wm_end - wm0) / h, (scenario.wa_end - wa0) / h])
    # the loop's exogenous rows use [wm0, wa0, dwm/h, dwa/h]: rescale the slope columns
    plant.exo_gain = [g * np.array([1.0, 1.0, h, h]) for g in plant.exo_gain]
    nc = K.nstates
    A, B = np.asarray(K.A), np.asarray(K.B)
    C, D = np.asarray(K.C), np.asarray(K.D)
    aw = None
    if antiwindup is not None:
        aw = np.asarray(antiwindup, dtype=float).reshape(-1)
        if aw.size != nc or not np.all(np.isfinite(aw)):
            raise InputError("antiwindup", f"must be {nc} finite numbers, got {aw.size}")
        if not np.any(aw):
            aw = None
    parts = [A.ravel(), B.ravel(), C.ravel(), D.ravel()] + ([] if aw is None else [aw])
    ctrl = tuple(float(v) for v in np.concatenate(parts))
    run = _loop_function(nc, bool(plant.theta), plant.pattern, aw is not None)
    seg = plant.gear.locate(0.0)
    noise = scenario.noise.tolist() if method == "step" else None  # block: made when needed
    x0 = (0.0,) * 8
    info: dict = {"delay_samples": plant.m, "delay_fraction_instant": plant.theta}
    if method == "block":
        blocked = run_blocked(
            plant, (A, B[:, 0], C[0], float(D[0, 0])), run,
            (plant.segments, ctrl, plant, _slow_modal, noise), scenario.noise, n, seg, umax,
            aw=aw,
        )  # fmt: skip
        states, U, bad = blocked.states, blocked.u, blocked.diverged
        info.update(blocked.stats)
    else:
        Y: list[float] = [] if plant.theta else [0.0 + noise[0]]
        U = []
        XS: list[tuple] = [x0]
        SW = [(0, seg)]
        _, seg, bad, _, _, _ = run(
            0, n, x0, (0.0,) * nc, seg, plant.segments, ctrl, plant, _slow_modal,
            noise, Y, U, XS, SW, umax, plant.m, h / 2,
        )  # fmt: skip
        modal = np.array(XS)
        states = np.full((n + 1, 8), np.nan)
        bounds = [s for s, _ in SW] + [len(XS)]
        for (start, sg), stop in zip(SW, bounds[1:], strict=True):
            states[start:stop] = _mm(modal[start:stop], plant.T[plant.segments[sg].slope].T)
    u = np.full(n, np.nan)
    u[: len(U)] = U
    w0, w1, w2 = (float(v) for v in TOOL_WEIGHTS_MM)  # not a threaded BLAS gemv
    z = states[:, 1] * w0 + states[:, 2] * w1 + states[:, 3] * w2
    return SimResult(
        t=scenario.t,
        qm=states[:, 0],
        z=z,
        u=u,
        states=states,
        rms_adjust=scenario.rms_adjust,
        diverged=bool(bad),
        model=model,
        ts=h,
        info=info,
    )


def _discrete_plant(model: BenchmarkModel, k1: float, h: float) -> control.StateSpace:
    """Exact ZOH discretisation ``gain * u -> qm(t_k - tau)`` at stiffness ``k1``."""
    p = model.params
    M = _augmented(p, k1)
    E = scipy.linalg.expm(M * h)
    Phi, gu = E[:8, :8], E[:8, 8] * model.gain
    tau = model.delay
    m = int(math.floor(tau / h + 1e-9))
    delta = tau - m * h
    if delta > 1e-9 * h:
        Et = scipy.linalg.expm(M * (h - delta))
        cq, dq, nd = Et[0, :8], Et[0, 8] * model.gain, m + 1
    else:
        cq, dq, nd = np.eye(8)[0], 0.0, m
    n = 8 + nd
    A = np.zeros((n, n))
    A[:8, :8] = Phi
    B = np.zeros((n, 1))
    B[:8, 0] = gu
    C = np.zeros((1, n))
    if nd == 0:
        C[0, :8] = cq
        D = np.array([[dq]])
    else:
        A[8, :8] = cq  # delay line: s0 <- qm at the delayed instant of this step
        B[8, 0] = dq
        for i in range(1, nd):
            A[8 + i, 8 + i - 1] = 1.0
        C[0, 8 + nd - 1] = 1.0
        D = np.zeros((1, 1))
    return control.ss(A, B, C, D, h)


def closed_loop_discrete(
    controller: control.StateSpace, model: BenchmarkModel, k1: float | None = None
) -> control.StateSpace:
    """Linearised sampled closed loop ``r -> qm(t_k - tau)`` at gear stiffness
    ``k1`` (default ``model.params.k1``; use ``model.params.k1_low`` for the
    slope at zero deflection), without saturation, formed with
    :func:`control.feedback`.

    Parameters
    ----------
    controller : control.StateSpace
        Discrete SISO controller ``e -> u``; its ``dt`` is the sample time.
    model : BenchmarkModel
        Plant, loop gain and delay (exact ZOH discretisation, the delay as a
        delay line plus a fractional-delay output).
    k1 : float, optional
        Gear stiffness [N m/rad] of the linearisation, > 0; ``None``:
        ``model.params.k1``.

    Returns
    -------
    control.StateSpace
        Discrete closed loop (negative unity feedback); stable when all its
        poles lie strictly inside the unit circle.

    Examples
    --------
    >>> from flexjoint.robot_benchmark.controllers import example_pid
    >>> m = nominal_model()
    >>> cl = closed_loop_discrete(example_pid(), m)
    >>> bool(np.abs(cl.poles()).max() < 1)
    True
    >>> cl_low = closed_loop_discrete(example_pid(), m, m.params.k1_low)  # zero deflection
    >>> bool(np.abs(cl_low.poles()).max() < 1)
    True
    """
    K = check_controller(controller, float(controller.dt) if controller.dt else SAMPLE_TIME)
    kk = model.params.k1 if k1 is None else check_positive("k1", k1)
    P = _discrete_plant(model, kk, float(K.dt))
    return control.feedback(control.series(K, P), 1, sign=-1)
