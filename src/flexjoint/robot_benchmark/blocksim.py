"""Block stepping of the benchmark loop: the default engine of
:func:`.simulate.simulate`.

Inside one gear-spring segment and without torque saturation the sampled
loop -- plant, controller and the delay line of the measured samples -- is
one discrete linear time-invariant system

    s_{k+1} = A s_k + f_k,    s = [x (8); x_c (n_c); Y_{k-1} .. Y_{k-q}]

(``x`` the plant state in physical coordinates, ``Y_j`` the measured sample
of step ``j``, ``q`` the loop delay in samples, one more with a fractional
delay), driven by the known disturbance and noise terms
``f_k = Z_k F`` with ``Z_k = [wm0, wa0, dwm/h, dwa/h, 1, noise_k]``.
:func:`run_blocked` computes a whole block of ``w`` steps of it at once
(:func:`block_states`: chunks of 8 steps by one block-Toeplitz product, the
chunk ends by a Hillis--Steele scan ``c[o:] += c[:-o] @ (A^(8o))^T``, a few
matrix products in numpy per block), then finds the first step that
breaks the assumptions, with the tests of the per-step loop of
:mod:`.simulate`: the end deflection leaves the segment, or the deflection
rate changes sign with a possible excursion beyond a breakpoint, or ``|u|``
exceeds the torque limit (or anything is not finite). The steps before it
are accepted; the violating step is taken exactly as the per-step loop takes
it (:func:`_one_step`: saturation, the same tests, the slow path for
breakpoint crossings and its divergence test), and the block stepping
resumes. The block length adapts: it doubles after a clean block up to
:data:`MAX_BLOCK` and restarts at :data:`MIN_BLOCK` after a violation; while
the first step of the next block violates again the stretch of single steps
doubles, and from 16 steps on (long saturation) a stretch runs in the
generated per-step loop of :mod:`.simulate` (up to 1024 steps).

Accuracy: the block works in physical coordinates (the modal basis of the
per-step loop has near-parallel rigid-body columns; in dense products they
would cost two to three digits) and the powers ``A^o`` are squared in
extended precision where numpy has it. The accepted steps are the same
linear recursion as the per-step loop, so the two agree to round-off
accumulated over the run (tests: ``< 1e-9`` of the signal range on the
nominal runs; the per-step loop's own modal rounding is of that order).
Same inputs give bitwise the same result.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = [
    "CHUNK",
    "BlockedRun",
    "MAX_BLOCK",
    "MIN_BLOCK",
    "STRETCH",
    "block_matrices",
    "block_states",
    "run_blocked",
    "scan",
]

#: steps of one chunk of the two-level scan (block lengths are multiples)
CHUNK = 8
#: first block length after a violation
MIN_BLOCK = 64
#: longest block
MAX_BLOCK = 2048
#: single steps after a violation (doubling while violations persist)
STRETCH = 1
_MAX_STRETCH = 1024
#: stretches from this length on run in the generated per-step loop
_LOOP_STRETCH = 16
#: largest matrix product (rows x inner x columns) done in one BLAS call
_MNK = 1 << 18


@dataclass
class _SegLoop:
    """Closed-loop constants of one gear segment (block stepping)."""

    lo: float
    hi: float
    toeplitz: np.ndarray  # (R*6, R*ns): chunk inputs -> chunk states from rest
    stack: np.ndarray  # (ns, R*ns): [(A^1)^T .. (A^R)^T]
    chunk_powers: list  # (o, (A^(R o))^T) for o = 1, 2, 4, ... < MAX_BLOCK / R
    out: np.ndarray  # (ns, 3): s_k @ out = [deflection, deflection rate, u_k - Z_k @ du]
    du: np.ndarray  # (6,): the direct part of u_k
    step: tuple = ()  # single steps: P, gu, cv, G (4 -> 8), and r, rgu, Gr (4,), rcv or None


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


def _mm(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` in row slices of at most :data:`_MNK` multiply-adds: OpenBLAS
    starts threads above about that size, and for these small products the
    thread hand-off costs far more than it gains (milliseconds per product
    on a busy machine). The slices change no result: each row is the same
    dot products.

    Examples
    --------
    >>> a = np.arange(6.0).reshape(3, 2)
    >>> bool(np.array_equal(_mm(a, np.eye(2)), a))
    True
    """
    inner = a.shape[1] * b.shape[1]
    if len(a) * inner <= _MNK:
        return a @ b
    rows = max(1, _MNK // max(1, inner))
    out = np.empty((len(a), b.shape[1]))
    for i in range(0, len(a), rows):
        np.matmul(a[i : i + rows], b, out=out[i : i + rows])
    return out


def scan(b: np.ndarray, powers: list) -> np.ndarray:
    """In place: ``b[i] <- sum_{j <= i} A^(i-j) b[j]`` (Hillis--Steele), with
    ``powers`` the pairs ``(o, (A^o)^T)`` for ``o = 1, 2, 4, ...``.

    Parameters
    ----------
    b : numpy.ndarray
        ``(w, n)`` rows ``b[j]`` (row vectors, so ``A`` acts as ``b[j] @ A^T``);
        overwritten with the scanned sums.
    powers : list of tuple
        ``(o, (A^o)^T)`` for ``o = 1, 2, 4, ...`` in increasing order; the
        scan stops at the first ``o >= w``, so the list must reach at least
        ``w / 2`` for a complete scan.

    Returns
    -------
    numpy.ndarray
        ``b`` itself, now ``b[i] = sum_{j <= i} A^(i-j) b[j]`` (the states of
        ``s_{i+1} = A s_i + b[i+1]`` from ``s_0 = b[0]``).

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
        b[o:] += _mm(b[:-o], AT)
    return b


def _chunk_constants(A: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray, list]:
    """Toeplitz map, power stack and chunk powers of the two-level scan
    (:func:`block_states`), in extended precision where the platform has it
    (``numpy.longdouble``): ``A`` has large entries whose products cancel."""
    ns, ni = len(A), len(F)
    Al = A.astype(np.longdouble)
    pw = [np.eye(ns, dtype=np.longdouble)]
    for _ in range(CHUNK):
        pw.append(Al @ pw[-1])
    T = np.zeros((CHUNK * ni, CHUNK * ns), dtype=np.longdouble)
    Fl = F.astype(np.longdouble)
    for i in range(CHUNK):
        for j in range(i + 1):
            T[j * ni : (j + 1) * ni, i * ns : (i + 1) * ns] = Fl @ pw[i - j].T
    stack = np.hstack([p.T for p in pw[1:]])
    chunk, o, Ao = [], 1, pw[CHUNK]
    while o < MAX_BLOCK // CHUNK:
        chunk.append((o, np.ascontiguousarray(Ao.astype(float).T)))
        o, Ao = 2 * o, Ao @ Ao
    return np.ascontiguousarray(T.astype(float)), np.ascontiguousarray(stack.astype(float)), chunk


def block_states(L: _SegLoop, s0: np.ndarray, Zb: np.ndarray) -> np.ndarray:
    """States ``s_{k+1} .. s_{k+w}`` from ``s_k = s0`` and the inputs ``Zb``
    (``w`` rows, a multiple of :data:`CHUNK`): a two-level scan. Each chunk
    of ``R = CHUNK`` steps from rest is one product with the block-Toeplitz
    map of ``A^i F``; the chunk-end states follow from a Hillis--Steele scan
    with the powers of ``A^R``; each chunk then adds ``A^(i+1)`` times its
    start state (one product with the stacked powers). About ``2 R n_i n +
    2 n^2 (1 + log2(w/R)/R)`` flops per step instead of ``2 n^2 log2 w``.

    Parameters
    ----------
    L : _SegLoop
        Block constants of the gear segment (built per segment by the
        simulator from ``A`` and ``F``: the Toeplitz map, the stacked powers
        ``(A^1)^T .. (A^R)^T`` and the chunk powers ``(A^(R o))^T``).
    s0 : numpy.ndarray
        ``(ns,)`` block state ``s_k`` at the start of the block.
    Zb : numpy.ndarray
        ``(w, 6)`` inputs ``Z_k .. Z_{k+w-1}`` (``[wm0, wa0, dwm/h, dwa/h, 1,
        noise]``), ``w`` a multiple of :data:`CHUNK`.

    Returns
    -------
    numpy.ndarray
        ``(w, ns)`` states ``s_{k+1} .. s_{k+w}`` of ``s_{j+1} = A s_j +
        F^T Z_j``.

    Examples
    --------
    A scalar loop ``s_{j+1} = 0.5 s_j + Z_j[4]`` (only the constant input
    acts) from ``s_0 = 0``; the states approach the fixed point 2:

    >>> from flexjoint.robot_benchmark.blocksim import _chunk_constants, _SegLoop
    >>> A, F = np.array([[0.5]]), np.eye(6)[:, 4:5]
    >>> L = _SegLoop(-1.0, 1.0, *_chunk_constants(A, F), np.zeros((1, 3)), np.zeros(6))
    >>> Zb = np.tile([0.0, 0.0, 0.0, 0.0, 1.0, 0.0], (CHUNK, 1))
    >>> block_states(L, np.zeros(1), Zb).ravel()[:4].tolist()
    [1.0, 1.5, 1.75, 1.875]
    """
    R, ns = CHUNK, len(s0)
    m = len(Zb) // R
    loc = _mm(Zb.reshape(m, -1), L.toeplitz).reshape(m, R, ns)
    c = loc[:, R - 1].copy()
    c[0] += s0 @ L.stack[:, (R - 1) * ns :]
    scan(c, L.chunk_powers)
    prev = np.empty((m, ns))
    prev[0] = s0
    prev[1:] = c[:-1]
    loc += _mm(prev, L.stack).reshape(m, R, ns)
    return loc.reshape(m * R, ns)


def _seg_loop(plant, seg: int, controller: tuple, q: int, cache: dict) -> _SegLoop:
    """Block constants of segment ``seg`` in physical coordinates, from the
    plant's matrix exponentials."""
    got = cache.get(seg)
    if got is not None:
        return got
    _, Bc, _, D = controller
    nc = len(Bc)
    s = plant.segments[seg]
    E, Et = plant.expm[s.slope]
    c = s.offset
    P = E[:8, :8]
    gu = E[:8, 8] * plant.gain
    eye = np.eye(8)
    cols = [8, 11, 12, 15]  # [wm0, wa0, dwm/h, dwa/h] (simulate: plant.inputs)
    ns = 8 + nc + q
    F = np.zeros((6, ns))
    F[:4, :8] = E[:8, cols].T
    F[4, :8] = -c * E[:8, 8] + c * E[:8, 9]
    du = np.zeros(6)
    if plant.theta:
        r, rgu = Et[0, :8], Et[0, 8] * plant.gain
        A, _, cu = block_matrices(P, gu, eye[0], controller, q, (r, rgu))
        F[:4, 8 + nc] = Et[0, cols]
        F[4, 8 + nc] = -c * Et[0, 8] + c * Et[0, 9]
        F[5, 8 + nc] = 1.0
    else:
        A, _, cu = block_matrices(P, gu, eye[0], controller, q)
        if q:
            F[5, 8 + nc] = 1.0
        else:  # e_k = -(qm_k + noise_k): the noise enters directly
            du[5] = -D
            F[5, :8] = -D * gu
            F[5, 8 : 8 + nc] = -Bc
    out = np.zeros((ns, 3))
    out[:8, 0] = eye[0] - eye[1]
    out[:8, 1] = eye[4] - eye[5]
    out[:, 2] = cu
    one = (P, gu, F[4, :8].copy(), E[:8, cols].copy())
    if plant.theta:
        one += (r, rgu, Et[0, cols].copy(), float(F[4, 8 + nc]))
    else:
        one += (None, 0.0, None, 0.0)
    got = _SegLoop(s.lo, s.hi, *_chunk_constants(A, F), out, du, one)
    cache[seg] = got
    return got


def _one_step(plant, L, controller, q, k, x, xc, seg, ra, dp, Y, noise, umax, aw=None):
    """Step ``k`` exactly as the per-step loop of :mod:`.simulate` takes it
    (saturation, breakpoint and extremum tests, slow path, the anti-windup
    gain ``aw``), in physical coordinates. Returns ``(x, xc, seg, rate,
    deflection, u, Y_new)`` or None when the run diverged."""
    Ac, Bc, Cc, D = controller
    P, gu, cv, G, r, rgu, Gr, rcv = L.step
    if q:
        e = -Y[k - q] if k - q >= 0 else 0.0
    else:
        e = -(float(x[0]) + float(noise[k]))
    u = float(Cc @ xc) + D * e
    u0 = u
    if u > umax:
        u = umax
    elif u < -umax:
        u = -umax
    xc = Ac @ xc + Bc * e
    if aw is not None:
        xc = xc + aw * (u - u0)
    w = plant.inputs[:, k]
    xn = P @ x + gu * u + G @ w + cv
    qmid = float(r @ x) + rgu * u + float(Gr @ w) + rcv if r is not None else 0.0
    d, rb = float(xn[0] - xn[1]), float(xn[4] - xn[5])
    go = d < L.lo or d > L.hi
    if not go and ra * rb < 0.0:
        ex = plant.h / 2 * (abs(ra) + abs(rb))
        go = max(d, dp) + ex > L.hi or min(d, dp) - ex < L.lo
    if go:
        h = plant.h
        force = (plant.gain * u + w[0], w[1], w[2] * h, w[3] * h)
        xt, seg, qm2, bad = plant.slow_step(plant, tuple(x.tolist()), seg, force)
        if bad:
            return None
        xn = np.array(xt)
        if qm2 == qm2:
            qmid = qm2
        d, rb = float(xn[0] - xn[1]), float(xn[4] - xn[5])
    y = qmid + float(noise[k]) if r is not None else float(xn[0]) + float(noise[k + 1])
    return xn, xc, seg, rb, d, u, y


def _to_physical(plant, XS: list, seg: int, sw: list, k: int) -> np.ndarray:
    """Modal states ``x_{k+1} ..`` of a per-step stretch (segment ``seg`` at
    its start, switches ``sw``) in physical coordinates."""
    X = np.array(XS)
    bounds = [(0, seg)] + [(i - k - 1, sg) for i, sg in sw]
    ends = [b for b, _ in bounds[1:]] + [len(X)]
    for (a, sg), b in zip(bounds, ends, strict=True):
        X[a:b] = X[a:b] @ plant.T[plant.segments[sg].slope].T
    return X


@dataclass(frozen=True)
class BlockedRun:
    """Result of :func:`run_blocked`: ``(n + 1, 8)`` physical ``states`` (NaN
    after a divergence), the torques ``u``, ``diverged`` and the step counts
    ``stats`` (``block_steps``, ``loop_steps``, ``blocks``, ``stretches``)."""

    states: np.ndarray
    u: list[float]
    diverged: bool
    stats: dict


def run_blocked(
    plant,
    controller: tuple[np.ndarray, np.ndarray, np.ndarray, float],
    run: Callable,
    run_args: tuple,
    noise: np.ndarray,
    n: int,
    seg: int,
    umax: float,
    aw: np.ndarray | None = None,
) -> BlockedRun:
    """The whole run by block stepping with per-step stretches.

    Parameters
    ----------
    plant : flexjoint.robot_benchmark.simulate._Plant
        Prepared plant (segments, matrix exponentials, modal bases, inputs).
    controller : tuple
        ``(Ac, Bc, Cc, D)`` of the controller (``Bc``, ``Cc`` 1-D arrays).
    run : callable
        The per-step loop of :func:`.simulate._loop_function`.
    run_args : tuple
        Its fixed arguments ``(segs, ctrl, plant, slow, noise_list)``
        (``noise_list`` None: made from ``noise`` when the loop first runs).
    noise : numpy.ndarray
        ``N + 1`` measurement-noise samples.
    n, seg : int
        Number of steps and the initial segment.
    umax : float
        Torque limit.
    aw : numpy.ndarray, optional
        Anti-windup gain of the controller (the saturated steps are taken by
        the per-step paths, where it acts; ``run`` must be generated with it).

    Returns
    -------
    BlockedRun
        Physical states, torques, the divergence flag and the step counts.

    Examples
    --------
    >>> from flexjoint.robot_benchmark.controllers import example_pid
    >>> from flexjoint.robot_benchmark.scenario import make_scenario
    >>> from flexjoint.robot_benchmark.simulate import nominal_model, simulate
    >>> r = simulate(example_pid(), nominal_model(), make_scenario(0, duration=2.0))
    >>> r.info["block_steps"] + r.info["loop_steps"], r.info["block_steps"] > 3000
    (4000, True)
    """
    with np.errstate(all="ignore"):  # a diverging block is caught by the tests below
        states, u, diverged, stats = _run_blocked(
            plant, controller, run, run_args, noise, n, seg, umax, aw
        )
    return BlockedRun(states, u, diverged, stats)


def _run_blocked(plant, controller, run, run_args, noise, n, seg, umax, aw=None):
    nc = len(controller[1])
    q = plant.m + (1 if plant.theta else 0)
    frac = bool(plant.theta)
    segs, ctrl, _, slow, noise_list = run_args
    cache: dict = {}
    plant.fast_scan = True
    Z = np.empty((n, 6))
    Z[:, :4] = plant.inputs.T
    Z[:, 4] = 1.0
    Z[:, 5] = noise[:n]
    Y: list[float] = [] if frac else [0.0 + float(noise[0])]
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
    iy = 8 + nc
    s0 = np.empty(8 + nc + q)
    while k < n:
        L = _seg_loop(plant, seg, controller, q, cache)
        w = w_next
        s0[:8] = x
        s0[8:iy] = xc
        for i in range(q):
            s0[iy + i] = Y[k - 1 - i] if k - 1 - i >= 0 else 0.0
        if k + w <= n:
            b = block_states(L, s0, Z[k : k + w])
        else:  # the last block: pad the inputs to whole chunks
            Zb = np.zeros((-(-(n - k) // CHUNK) * CHUNK, 6))
            Zb[: n - k] = Z[k:n]
            b = block_states(L, s0, Zb)[: n - k]
            w = n - k
        o = _mm(b, L.out)  # deflection, rate at the step ends; u of the next step
        d, rb = o[:, 0], o[:, 1]
        u = np.empty(w)
        u[0] = s0 @ L.out[:, 2]
        u[1:] = o[:-1, 2]
        if q == 0:
            u += Z[k : k + w] @ L.du
        # the tests of the per-step loop (simulate._loop_function), NaN-safe
        bad = ~((d >= L.lo) & (d <= L.hi) & (np.abs(u) <= umax))
        ra_ = np.empty(w)
        ra_[0], ra_[1:] = ra, rb[:-1]
        turn = ra_ * rb < 0.0
        if turn.any():
            dp_ = np.empty(w)
            dp_[0], dp_[1:] = dp, d[:-1]
            ex = hh * (np.abs(ra_) + np.abs(rb))
            bad |= turn & ((np.maximum(d, dp_) + ex > L.hi) | (np.minimum(d, dp_) - ex < L.lo))
        hit = np.flatnonzero(bad)
        j = int(hit[0]) if hit.size else w
        stats["blocks"] += 1
        if j:
            stats["block_steps"] += j
            states[k + 1 : k + j + 1] = b[:j, :8]
            U.extend(u[:j].tolist())
            if frac:
                Y.extend(b[:j, iy].tolist())
            else:
                Y.extend((b[:j, 0] + noise[k + 1 : k + j + 1]).tolist())
            x = b[j - 1, :8].copy()
            xc = b[j - 1, 8:iy].copy()
            ra, dp = float(rb[j - 1]), float(d[j - 1])
            k += j
        if j == w:
            w_next = min(2 * w_next, MAX_BLOCK)
            stretch = STRETCH
            continue
        stats["stretches"] += 1
        if stretch < _LOOP_STRETCH:  # a violation at step k: a few single steps
            for _ in range(min(stretch, n - k)):
                one = _one_step(plant, L, controller, q, k, x, xc, seg, ra, dp, Y, noise, umax, aw)
                if one is None:
                    return states, U, True, stats
                x, xc, seg, ra, dp, u_k, y_k = one
                states[k + 1] = x
                U.append(u_k)
                Y.append(y_k)
                stats["loop_steps"] += 1
                k += 1
                L = _seg_loop(plant, seg, controller, q, cache)
            stretch = min(2 * stretch, _MAX_STRETCH) if j == 0 else STRETCH
            w_next = MIN_BLOCK
            continue
        # a run of violations: the exact per-step loop for a stretch
        stop = min(k + stretch, n)
        XS: list[tuple] = []
        i0 = len(SW)
        xm = plant.Ti[plant.segments[seg].slope] @ x
        plant.window = (k, stop)
        seg0 = seg
        if noise_list is None:
            noise_list = noise.tolist()
        kk, seg, diverged, xc_t, ra, dp = run(
            k, stop, tuple(xm.tolist()), tuple(xc.tolist()), seg, segs, ctrl, plant, slow,
            noise_list, Y, U, XS, SW, umax, plant.m, hh, ra, dp,
        )  # fmt: skip
        stats["loop_steps"] += len(XS)
        if XS:
            Xp = _to_physical(plant, XS, seg0, SW[i0:], k)
            states[k + 1 : k + 1 + len(Xp)] = Xp
            x = Xp[-1].copy()
        if diverged:
            return states, U, True, stats
        xc = np.array(xc_t, dtype=float)
        k = kk
        # a violation in the first block step: the trouble goes on, stay longer
        stretch = min(2 * stretch, _MAX_STRETCH) if j == 0 else STRETCH
        w_next = MIN_BLOCK
    return states, U, False, stats
