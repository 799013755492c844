"""Block stepping of the benchmark loop: the default engine of
:func:`.simulate.simulate`.

Inside one gear-spring segment and without torque saturation the sampled
loop -- plant in the segment's modal coordinates, controller, delay line of
the measured samples -- is one discrete linear time-invariant system

    s_{k+1} = A s_k + f_k,    s = [x (8, modal); x_c (n_c); Y_{k-1} .. Y_{k-q}]

(``q`` the loop delay in samples, one more with a fractional delay), driven by
the known disturbance and noise terms ``f_k``. :func:`run_blocked` computes a
whole block of ``w`` steps of it at once with a Hillis--Steele scan
(``b[o:] += b[:-o] @ (A^o)^T`` for ``o = 1, 2, 4, ...``: ``log2 w`` matrix
products in numpy), then looks for the first step that breaks the
assumptions, with exactly the tests of the per-step loop: the end
deflection leaves the segment, or the deflection rate changes sign with a
possible excursion beyond a breakpoint, or ``|u|`` exceeds the torque limit
(or anything non-finite). The steps before it are accepted; from it on the
exact per-step loop of :mod:`.simulate` (with its slow path for breakpoint
crossings and its saturation) runs a short stretch, and the block stepping
resumes. The block length adapts: it doubles after a clean block up to
:data:`MAX_BLOCK` and restarts at :data:`MIN_BLOCK` after a violation.

The accepted steps are the same linear recursion as the per-step loop with
the same constants, evaluated in a different order, so the two agree to
round-off (the tests compare them to ``1e-9`` of the signal range over 55 s
runs). Everything is deterministic: same inputs, bitwise the same result.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["MAX_BLOCK", "MIN_BLOCK", "STRETCH", "block_matrices", "run_blocked", "scan"]

#: first block length after a violation
MIN_BLOCK = 32
#: longest block
MAX_BLOCK = 4096
#: steps of the per-step loop after a violation (doubling while violations persist)
STRETCH = 16
_MAX_STRETCH = 1024


@dataclass
class _SegLoop:
    """Closed-loop constants of one gear segment (block stepping)."""

    lo: float
    hi: float
    A: np.ndarray  # (ns, ns)
    powers: list  # (o, (A^o)^T) for o = 1, 2, 4, ..., < MAX_BLOCK
    cu: np.ndarray  # u = cu . s (+ D e0)
    gu: np.ndarray  # (8,)
    cv: np.ndarray  # (8,)
    dr: np.ndarray  # deflection row (8,)
    rr: np.ndarray  # deflection-rate row (8,)
    qr: np.ndarray  # qm row (8,)
    mid: tuple  # (rgu, rcv) of the fractional-delay sample, or ()
    exo: np.ndarray  # (N, 8 or 9) per-step exogenous terms of the slope


def block_matrices(
    P: np.ndarray,
    gu: np.ndarray,
    qr: np.ndarray,
    controller: tuple[np.ndarray, np.ndarray, np.ndarray, float],
    q: int,
    mid: tuple | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closed-loop matrix ``A`` of the block state ``[x; x_c; Y_{k-1}..Y_{k-q}]``
    and the rows ``ce`` (``e_k = ce . s_k + e0_k``) and ``cu``
    (``u_k = cu . s_k + D e0_k``).

    Parameters
    ----------
    P, gu, qr : numpy.ndarray
        Plant step ``x+ = P x + gu u + ...`` and the ``qm`` row.
    controller : tuple
        ``(Ac, Bc, Cc, D)`` of the discrete controller (``Bc``, ``Cc`` 1-D).
    q : int
        Samples between a measurement and its use (``e_k = -Y_{k-q}``).
    mid : tuple, optional
        ``(r, rgu)`` of a fractional delay: ``Y_k = r . x_k + rgu u_k + ...``
        (otherwise ``Y_k = qr . x_k + noise_k``).

    Examples
    --------
    >>> A, ce, cu = block_matrices(np.eye(1) * 0.5, np.ones(1), np.ones(1),
    ...                            (np.zeros((0, 0)), np.zeros(0), np.zeros(0), 2.0), 1)
    >>> A.tolist(), ce.tolist(), cu.tolist()  # x+ = 0.5 x - 2 Y_{k-1}, Y_k = x_k
    ([[0.5, -2.0], [1.0, 0.0]], [0.0, -1.0], [0.0, -2.0])
    """
    Ac, Bc, Cc, D = controller
    n8, nc = len(gu), len(Bc)
    ns = n8 + nc + q
    ce = np.zeros(ns)
    if q == 0:
        ce[:n8] = -qr
    else:
        ce[n8 + nc + q - 1] = -1.0
    cu = D * ce
    cu[n8 : n8 + nc] += Cc
    A = np.zeros((ns, ns))
    A[:n8, :n8] = P
    A[:n8] += np.outer(gu, cu)
    A[n8 : n8 + nc, n8 : n8 + nc] = Ac
    A[n8 : n8 + nc] += np.outer(Bc, ce)
    if q:
        i0 = n8 + nc
        if mid is None:
            A[i0, :n8] = qr
        else:
            r, rgu = mid
            A[i0, :n8] = r
            A[i0] += rgu * cu
        for i in range(1, q):
            A[i0 + i, i0 + i - 1] = 1.0
    return A, ce, cu


def scan(b: np.ndarray, powers: list) -> np.ndarray:
    """In place: ``b[i] <- sum_{j <= i} A^(i-j) b[j]`` (Hillis--Steele), with
    ``powers`` the pairs ``(o, (A^o)^T)`` for ``o = 1, 2, 4, ...``.

    Examples
    --------
    >>> A = np.array([[0.5]])
    >>> scan(np.ones((4, 1)), [(1, A.T), (2, (A @ A).T)]).ravel().tolist()
    [1.0, 1.5, 1.75, 1.875]
    """
    w = len(b)
    for o, AT in powers:
        if o >= w:
            break
        b[o:] += b[:-o] @ AT
    return b


def _powers(A: np.ndarray) -> list:
    """``(o, (A^o)^T)`` for ``o = 1, 2, 4, ... < MAX_BLOCK``, the squarings in
    extended precision where the platform has it (``numpy.longdouble``): the
    closed-loop matrix has large entries whose products cancel, and float
    squarings would cost two to three digits."""
    out, o, Ao = [], 1, A.astype(np.longdouble)
    while o < MAX_BLOCK:
        out.append((o, np.ascontiguousarray(Ao.astype(float).T)))
        o, Ao = 2 * o, Ao @ Ao
    return out


def _seg_loop(plant, seg: int, controller: tuple, q: int, cache: dict) -> _SegLoop:
    """Block constants of segment ``seg`` in physical coordinates (from the
    plant's matrix exponentials: no modal basis, whose near-parallel
    rigid-body columns would cost digits in the dense products)."""
    got = cache.get(seg)
    if got is not None:
        return got
    s = plant.segments[seg]
    E, Et = plant.expm[s.slope]
    c = s.offset
    P = E[:8, :8]
    gu = E[:8, 8] * plant.gain
    cv = -c * E[:8, 8] + c * E[:8, 9]
    eye = np.eye(8)
    dr, rr, qr = eye[0] - eye[1], eye[4] - eye[5], eye[0]
    mid: tuple = ()
    if plant.theta:
        r = Et[0, :8]
        rgu = Et[0, 8] * plant.gain
        mid = (rgu, -c * Et[0, 8] + c * Et[0, 9])
        A, _, cu = block_matrices(P, gu, qr, controller, q, (r, rgu))
    else:
        A, _, cu = block_matrices(P, gu, qr, controller, q)
    exo = cache.get(("exo", s.slope))
    if exo is None:
        cols = [8, 11, 12, 15]  # [wm0, wa0, dwm/h, dwa/h] (simulate: plant.inputs)
        G = E[:8, cols]
        if plant.theta:
            G = np.vstack([G, Et[0, cols]])
        exo = np.ascontiguousarray((G @ plant.inputs).T)
        cache[("exo", s.slope)] = exo
    got = _SegLoop(s.lo, s.hi, A, _powers(A), cu, gu, cv, dr, rr, qr, mid, exo)
    cache[seg] = got
    return got


def _block(
    L: _SegLoop, s0: np.ndarray, k: int, w: int, controller: tuple, q: int, noise: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """States ``s_{k+1} .. s_{k+w}`` and torques ``u_k .. u_{k+w-1}``."""
    _, Bc, _, D = controller
    nc = len(Bc)
    ns = len(s0)
    b = np.zeros((w, ns))
    b[:, :8] = L.exo[k : k + w, :8]
    b[:, :8] += L.cv
    if q == 0:  # e_k = -(qm_k + noise_k): the noise enters directly
        e0 = -noise[k : k + w]
        b[:, :8] += np.outer(D * e0, L.gu)
        b[:, 8 : 8 + nc] += np.outer(e0, Bc)
    else:
        e0 = None
        b[:, 8 + nc] = noise[k : k + w]
        if L.mid:
            b[:, 8 + nc] += L.exo[k : k + w, 8] + L.mid[1]
    b[0] += L.A @ s0
    scan(b, L.powers)
    u = np.empty(w)
    u[0] = L.cu @ s0
    u[1:] = b[:-1] @ L.cu
    if e0 is not None:
        u += D * e0
    return b, u


def _to_physical(plant, XS: list, seg: int, sw: list, k: int) -> np.ndarray:
    """Modal states ``x_{k+1} ..`` of a per-step stretch (segment ``seg`` at
    its start, switches ``sw``) in physical coordinates."""
    X = np.array(XS)
    bounds = [(0, seg)] + [(i - k - 1, sg) for i, sg in sw]
    ends = [b for b, _ in bounds[1:]] + [len(X)]
    for (a, sg), b in zip(bounds, ends, strict=True):
        X[a:b] = X[a:b] @ plant.T[plant.segments[sg].slope].T
    return X


def run_blocked(
    plant,
    controller: tuple[np.ndarray, np.ndarray, np.ndarray, float],
    run: Callable,
    run_args: tuple,
    noise: np.ndarray,
    n: int,
    seg: int,
    umax: float,
) -> tuple[np.ndarray, list[float], bool, dict]:
    """The whole run by block stepping with per-step stretches.

    Parameters
    ----------
    plant : flexjoint.benchmark.simulate._Plant
        Prepared plant (segments, matrix exponentials, modal bases, inputs).
    controller : tuple
        ``(Ac, Bc, Cc, D)`` of the controller (``Bc``, ``Cc`` 1-D arrays).
    run : callable
        The per-step loop of :func:`.simulate._loop_function`.
    run_args : tuple
        Its fixed arguments ``(segs, ctrl, plant, slow, noise_list)``.
    noise : numpy.ndarray
        ``N + 1`` measurement-noise samples.
    n, seg : int
        Number of steps and the initial segment.
    umax : float
        Torque limit.

    Returns
    -------
    states : numpy.ndarray
        ``(n + 1, 8)`` physical states (NaN after a divergence).
    U : list of float
        Torques.
    diverged : bool
    stats : dict
        ``block_steps``, ``loop_steps``, ``blocks``, ``stretches``.

    Examples
    --------
    >>> from flexjoint.benchmark.controllers import example_pid
    >>> from flexjoint.benchmark.scenario import make_scenario
    >>> from flexjoint.benchmark.simulate import nominal_model, simulate
    >>> r = simulate(example_pid(), nominal_model(), make_scenario(0, duration=2.0))
    >>> r.info["block_steps"] + r.info["loop_steps"], r.info["block_steps"] > 3000
    (4000, True)
    """
    Ac, Bc, Cc, D = controller
    nc = len(Bc)
    q = plant.m + (1 if plant.theta else 0)
    frac = bool(plant.theta)
    segs, ctrl, _, slow, noise_list = run_args
    cache: dict = {}
    Y: list[float] = [] if frac else [0.0 + noise_list[0]]
    U: list[float] = []
    SW: list[tuple[int, int]] = [(0, seg)]
    states = np.full((n + 1, 8), np.nan)
    states[0] = 0.0
    x = np.zeros(8)
    xc = np.zeros(nc)
    ra = dp = 0.0
    k = 0
    w_next, stretch = MIN_BLOCK, STRETCH
    stats = {"block_steps": 0, "loop_steps": 0, "blocks": 0, "stretches": 0}
    hh = plant.h / 2
    while k < n:
        L = _seg_loop(plant, seg, controller, q, cache)
        w = min(w_next, n - k)
        s0 = np.empty(8 + nc + q)
        s0[:8] = x
        s0[8 : 8 + nc] = xc
        for i in range(q):
            j = k - 1 - i
            s0[8 + nc + i] = Y[j] if j >= 0 else 0.0
        with np.errstate(all="ignore"):
            b, u = _block(L, s0, k, w, controller, q, noise)
            X = b[:, :8]
            d = X[:, 0] - X[:, 1]
            rb = X[:, 4] - X[:, 5]
            ra_ = np.empty(w)
            ra_[0], ra_[1:] = ra, rb[:-1]
            dp_ = np.empty(w)
            dp_[0], dp_[1:] = dp, d[:-1]
            # the per-step loop's tests (simulate._loop_function), NaN-safe
            bad = ~((d >= L.lo) & (d <= L.hi)) | ~(np.abs(u) <= umax)
            ex = hh * (np.abs(ra_) + np.abs(rb))
            bad |= (ra_ * rb < 0.0) & (
                (np.maximum(d, dp_) + ex > L.hi) | (np.minimum(d, dp_) - ex < L.lo)
            )
        hit = np.flatnonzero(bad)
        j = int(hit[0]) if hit.size else w
        stats["blocks"] += 1
        if j:
            stats["block_steps"] += j
            states[k + 1 : k + j + 1] = X[:j]
            U.extend(u[:j].tolist())
            if frac:
                Y.extend(b[:j, 8 + nc].tolist())
            else:
                Y.extend((X[:j, 0] + noise[k + 1 : k + j + 1]).tolist())
            x = X[j - 1].copy()
            xc = b[j - 1, 8 : 8 + nc].copy()
            ra, dp = float(rb[j - 1]), float(d[j - 1])
            k += j
        if j == w:
            w_next = min(2 * w_next, MAX_BLOCK)
            stretch = STRETCH
            continue
        # a violation at step k: the exact per-step loop for a stretch
        stop = min(k + stretch, n)
        XS: list[tuple] = []
        i0 = len(SW)
        xm = plant.Ti[plant.segments[seg].slope] @ x
        seg0 = seg
        kk, seg, diverged, xc_t, ra, dp = run(
            k, stop, tuple(xm.tolist()), tuple(xc.tolist()), seg, segs, ctrl, plant, slow,
            noise_list, Y, U, XS, SW, umax, plant.m, hh, ra, dp,
        )  # fmt: skip
        stats["stretches"] += 1
        stats["loop_steps"] += len(XS)
        if XS:
            Xp = _to_physical(plant, XS, seg0, SW[i0:], k)
            states[k + 1 : k + 1 + len(Xp)] = Xp
        if diverged:
            return states, U, True, stats
        x = Xp[-1].copy()
        xc = np.array(xc_t, dtype=float)
        k = kk
        # a violation in the first block step: the trouble goes on, stay longer
        stretch = min(2 * stretch, _MAX_STRETCH) if j == 0 else STRETCH
        w_next = MIN_BLOCK
    return states, U, False, stats
