"""Independent check of a mixed-sensitivity controller (numpy, scipy and mpmath only).

Used by ``benchmarks/fuzz.py`` to judge every controller a flexjoint solver
returns.  Nothing here imports flexjoint or python-control: the plant and the
weights are given as zeros, poles and gain (:class:`Zpk`), realised here as a
cascade of first- and second-order sections, and the controller as its raw
``(A, B, C, D)`` matrices.  The loop is ``e = w - G u``, ``u = K e`` and the
performance channel is ``z = [W1 S; W2 K S; W3 T] w`` (``S = 1/(1 + G K)``).

:func:`check_controller` decides

* internal stability of the ``G``-``K`` loop from the eigenvalues of the
  closed-loop matrix built by hand; an eigenvalue whose real part is within
  its own perturbation bound (condition number x machine epsilon x norm) of
  the axis is recomputed with ``mpmath`` at :data:`MP_DPS` digits from the
  same double data assembled exactly;
* the H-infinity norm of ``z/w`` on a :data:`GRID_POINTS`-point log grid
  (frequency responses of the factors multiplied, not of the closed loop),
  refined by a bounded scalar search at the grid's largest local maxima, at the
  closed-loop pole frequencies and at the crossings of the bounded-real
  Hamiltonian test run at ``(1 + rtol)·γ_reported``; a peak within 1e-6 of the
  threshold is re-evaluated in ``mpmath``.

The verdict is ``"verified"`` (stable and the peak at most ``(1 + rtol)``
times the reported γ) or ``"wrong"`` with the reason.

Examples
--------
>>> G = Zpk((), (-1.0,), 1.0)
>>> W1 = Zpk((), (-1.0,), 0.5)
>>> K = (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[2.0]]))
>>> c = check_controller(G, W1, None, None, K, gamma_reported=1 / 6)
>>> c.verdict, c.stable, round(c.norm, 4)
('verified', True, 0.1667)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mpmath
import numpy as np
import scipy.linalg as la
import scipy.optimize as opt

__all__ = ["GRID_POINTS", "MP_DPS", "NORM_RTOL", "Check", "Zpk", "check_controller", "realize"]

#: Relative excess of the measured norm over the reported γ that counts as wrong.
NORM_RTOL = 1e-3
#: Points of the log-spaced frequency grid.
GRID_POINTS = 6000
#: Digits of the extended-precision recomputations.
MP_DPS = 60
#: An eigenvalue is "near the axis" when |Re λ| is below this many times its
#: first-order perturbation bound (condition number x eps x ‖A‖).
DOUBT_FACTOR = 1e3
#: Leading peak candidates searched again in mpmath when in doubt, and the
#: points of the coarse mpmath scan that adds its own local maxima.
MP_CANDIDATES = 6
MP_SCAN = 120
#: The peak of a lightly damped closed-loop pole is searched this many
#: half-widths (|Re λ|) on each side of Im λ.
PEAK_HALF_WIDTHS = 50.0
#: Relative distance (|Re λ| / |λ|) of a Hamiltonian eigenvalue from the
#: imaginary axis that makes it a crossing candidate (plus 1e3·eps·‖H‖).
HAM_AXIS_RTOL = 1e-6


@dataclass(frozen=True)
class Zpk:
    """A SISO transfer function ``k · Π(s - z) / Π(s - p)``.

    Parameters
    ----------
    z, p : sequence of complex
        Zeros and poles (complex ones in conjugate pairs).
    k : float
        Gain (the leading-coefficient ratio).
    """

    z: tuple = ()
    p: tuple = ()
    k: float = 1.0

    def __call__(self, s: np.ndarray) -> np.ndarray:
        """Frequency response at the complex points ``s`` (product form)."""
        s = np.asarray(s, dtype=complex)
        out = np.full(s.shape, complex(self.k))
        for z in self.z:
            out = out * (s - z)
        for p in self.p:
            out = out / (s - p)
        return out

    def at_infinity(self) -> float:
        """Value at ``s → ∞`` (0 if strictly proper; only for proper ones)."""
        if len(self.z) > len(self.p):
            raise ValueError("improper transfer function")
        return float(self.k) if len(self.z) == len(self.p) else 0.0

    def mp(self, s: mpmath.mpc) -> mpmath.mpc:
        """Frequency response at one point in mpmath arithmetic."""
        out = mpmath.mpc(self.k)
        for z in self.z:
            out *= s - mpmath.mpc(complex(z))
        for p in self.p:
            out /= s - mpmath.mpc(complex(p))
        return out


def _factors(roots: tuple) -> list[np.ndarray]:
    """Real monic polynomial factors: one per complex pair, real roots paired."""
    roots = [complex(r) for r in roots]
    cplx = [r for r in roots if r.imag > 0]
    reals = sorted(r.real for r in roots if r.imag == 0)
    nneg = sum(1 for r in roots if r.imag < 0)
    if nneg != len(cplx):
        raise ValueError("complex roots must come in conjugate pairs")
    out = [np.array([1.0, -2.0 * r.real, abs(r) ** 2]) for r in cplx]
    while len(reals) >= 2:
        a, b = reals.pop(0), reals.pop(0)
        out.append(np.array([1.0, -(a + b), a * b]))
    if reals:
        out.append(np.array([1.0, -reals[0]]))
    return out


def _section(num: np.ndarray, den: np.ndarray) -> tuple[np.ndarray, ...]:
    """Controllable canonical form of ``num/den`` (monic ``den``, deg num ≤ deg den)."""
    n = den.size - 1
    num = np.concatenate([np.zeros(n + 1 - num.size), num])
    d = num[0]
    r = num[1:] - d * den[1:]
    A = np.zeros((n, n))
    A[0, :] = -den[1:]
    A[1:, :-1] = np.eye(n - 1)
    B = np.zeros((n, 1))
    B[0, 0] = 1.0
    C = r.reshape(1, n)
    return A, B, C, np.array([[d]])


def _series(a: tuple, b: tuple) -> tuple[np.ndarray, ...]:
    """``b ∘ a`` (a first) for SISO state-space tuples."""
    A1, B1, C1, D1 = a
    A2, B2, C2, D2 = b
    n1, n2 = A1.shape[0], A2.shape[0]
    A = np.zeros((n1 + n2, n1 + n2))
    A[:n1, :n1] = A1
    A[n1:, n1:] = A2
    A[n1:, :n1] = B2 @ C1
    B = np.vstack([B1, B2 @ D1])
    C = np.hstack([D2 @ C1, C2])
    return A, B, C, D2 @ D1


def realize(f: Zpk) -> tuple[np.ndarray, ...]:
    """State-space ``(A, B, C, D)`` of a proper :class:`Zpk`, as a cascade of
    first/second-order sections (poles at 0 stay exactly 0), diagonally
    balanced.

    Parameters
    ----------
    f : Zpk
        Proper transfer function.

    Returns
    -------
    tuple of numpy.ndarray
        ``A (n×n), B (n×1), C (1×n), D (1×1)``.
    """
    if len(f.z) > len(f.p):
        raise ValueError("improper transfer function")
    pf = sorted(_factors(f.p), key=lambda q: -q.size)
    zf = sorted(_factors(f.z), key=lambda q: -q.size)
    zq = [q for q in zf if q.size == 3]
    zl = [q for q in zf if q.size == 2]
    nums: list[np.ndarray] = [np.array([1.0]) for _ in pf]
    for i, q in enumerate(pf):
        if q.size == 3 and zq:
            nums[i] = zq.pop(0)
    if zl:  # at most one linear zero factor is left after pairing
        for i in range(len(pf)):
            if nums[i].size == 1:
                nums[i] = zl.pop(0)
                break
    if zq or zl:
        raise ValueError("could not distribute the zeros over the pole sections")
    sys = (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[float(f.k)]]))
    for num, den in zip(nums, pf, strict=True):
        sys = _series(sys, _section(num, den))
    A, B, C, D = sys
    if A.shape[0]:
        _, (sc, _perm) = la.matrix_balance(A, permute=False, separate=True)
        A = A * sc[None, :] / sc[:, None]
        B = B / sc[:, None]
        C = C * sc[None, :]
    return A, B, C, D


@dataclass
class Check:
    """Outcome of :func:`check_controller`.

    Attributes
    ----------
    verdict : str
        ``"verified"`` or ``"wrong"``.
    reason : str
        One line: why (or how it was verified).
    stable : bool
        ``G``-``K`` loop internally stable.
    max_real : float
        Largest real part of the loop's eigenvalues.
    stability_method : str
        ``"double"`` or ``"mpmath-60"`` (near-axis verdict).
    norm : float
        Measured ``‖[W1 S; W2 K S; W3 T]‖∞`` (``inf`` when unstable).
    peak_frequency : float
        Where it is reached (rad/s; ``inf`` for the feed-through).
    norm_method : str
        ``"grid"`` (double precision) or ``"mpmath-60"`` (the leading peaks
        searched again with 60-digit evaluations: near-axis loops, peaks at or
        above the threshold).
    hamiltonian_crossings : int
        Imaginary-axis eigenvalues of the bounded-real Hamiltonian at
        ``(1 + rtol)·γ_reported`` (0 means the norm is below it).
    notes : list of str
        Disagreements between methods, if any.
    """

    verdict: str
    reason: str
    stable: bool
    max_real: float
    stability_method: str
    norm: float = float("inf")
    peak_frequency: float = float("nan")
    norm_method: str = ""
    hamiltonian_crossings: int = -1
    notes: list = field(default_factory=list)


def _ss(f: Zpk | None) -> tuple[np.ndarray, ...] | None:
    return None if f is None else realize(f)


def _loop(G: tuple, K: tuple) -> dict:
    """Rows over ``[xg, xk | w]`` of u, e, G u, and the loop's A, B."""
    Ag, Bg, Cg, Dg = G
    Ak, Bk, Ck, Dk = K
    ng, nk = Ag.shape[0], Ak.shape[0]
    dg, dk = float(Dg[0, 0]), float(Dk[0, 0])
    delta = 1.0 + dk * dg
    if abs(delta) < 1e-12:
        raise ZeroDivisionError("ill-posed loop: 1 + D_K D_G = 0")
    u_x = np.hstack([-dk * Cg, Ck]) / delta
    u_w = dk / delta
    e_x = np.hstack([-Cg, np.zeros((1, nk))]) - dg * u_x
    e_w = 1.0 - dg * u_w
    y_x = np.hstack([Cg, np.zeros((1, nk))]) + dg * u_x
    y_w = dg * u_w
    A = la.block_diag(Ag, Ak) + np.vstack([Bg, np.zeros((nk, 1))]) @ u_x
    A = A + np.vstack([np.zeros((ng, 1)), Bk]) @ e_x
    B = np.vstack([Bg * u_w, Bk * e_w])
    return {"A": A, "B": B, "u": (u_x, u_w), "e": (e_x, e_w), "y": (y_x, y_w)}


def _closed_loop(loop: dict, weights: list) -> tuple[np.ndarray, ...]:
    """``z/w`` in state space: the loop followed by each weight on its signal."""
    A, B = loop["A"], loop["B"]
    n0 = A.shape[0]
    rows_C, rows_D, feed = [], [], []
    n = n0
    for W, sig in weights:
        Aw, Bw, Cw, Dw = W
        sx, sw = loop[sig]
        nw = Aw.shape[0]
        feed.append((n, nw, Bw @ sx, Bw * sw, Aw))
        rows_C.append((n, nw, Dw @ sx, Cw))
        rows_D.append(float(Dw[0, 0]) * sw)
        n += nw
    Acl = np.zeros((n, n))
    Acl[:n0, :n0] = A
    Bcl = np.zeros((n, 1))
    Bcl[:n0] = B
    Ccl = np.zeros((len(weights), n))
    for off, nw, bsx, bsw, Aw in feed:
        Acl[off : off + nw, :n0] = bsx
        Acl[off : off + nw, off : off + nw] = Aw
        Bcl[off : off + nw] = bsw
    for i, (off, nw, dsx, Cw) in enumerate(rows_C):
        Ccl[i, :n0] = dsx[0]
        Ccl[i, off : off + nw] = Cw[0]
    Dcl = np.array(rows_D, dtype=float).reshape(-1, 1)
    return Acl, Bcl, Ccl, Dcl


def _mp_loop_matrix(G: tuple, K: tuple) -> mpmath.matrix:
    """The loop's A assembled in mpmath from the double data (no rounding)."""
    Ag, Bg, Cg, Dg = (np.asarray(M, dtype=float) for M in G)
    Ak, Bk, Ck, Dk = (np.asarray(M, dtype=float) for M in K)
    ng, nk = Ag.shape[0], Ak.shape[0]
    dg, dk = mpmath.mpf(float(Dg[0, 0])), mpmath.mpf(float(Dk[0, 0]))
    delta = 1 + dk * dg
    n = ng + nk
    M = mpmath.matrix(n, n)
    cg = [mpmath.mpf(float(x)) for x in Cg[0]]
    ck = [mpmath.mpf(float(x)) for x in Ck[0]]
    u_x = [-dk * c / delta for c in cg] + [c / delta for c in ck]
    e_x = [-c for c in cg] + [mpmath.mpf(0)] * nk
    e_x = [e_x[j] - dg * u_x[j] for j in range(n)]
    for i in range(ng):
        for j in range(ng):
            M[i, j] = mpmath.mpf(float(Ag[i, j]))
        bg = mpmath.mpf(float(Bg[i, 0]))
        for j in range(n):
            M[i, j] += bg * u_x[j]
    for i in range(nk):
        for j in range(nk):
            M[ng + i, ng + j] = mpmath.mpf(float(Ak[i, j]))
        bk = mpmath.mpf(float(Bk[i, 0]))
        for j in range(n):
            M[ng + i, j] += bk * e_x[j]
    return M


def _stability(G: tuple, K: tuple, A: np.ndarray) -> tuple[bool, float, str, complex]:
    """Stable?, max Re, method, worst eigenvalue."""
    if A.shape[0] == 0:
        return True, -np.inf, "double", complex(-np.inf)
    lam, vl, vr = la.eig(A, left=True, right=True)
    nrm = max(float(la.norm(A, "fro")), 1e-300)
    eps = np.finfo(float).eps
    doubt = False
    for i, x in enumerate(lam):
        d = abs(np.vdot(vl[:, i], vr[:, i]))
        kappa = la.norm(vl[:, i]) * la.norm(vr[:, i]) / d if d > 0 else np.inf
        bound = DOUBT_FACTOR * kappa * eps * nrm
        if abs(x.real) <= bound:
            doubt = True
    worst = complex(lam[np.argmax(lam.real)])
    if not doubt:
        return bool(worst.real < 0), float(worst.real), "double", worst
    with mpmath.workdps(MP_DPS):
        M = _mp_loop_matrix(G, K)
        ev = mpmath.eig(M, left=False, right=False)
        re = [mpmath.re(e) for e in ev]
        k = max(range(len(re)), key=lambda j: re[j])
        w = complex(ev[k])
        # an eigenvalue with |Re| below 10^(-dps/2)·‖A‖ is on the axis in
        # 60 digits (defective clusters spread like eps^(1/m)): not stable
        tiny = mpmath.mpf(10) ** (-(MP_DPS // 2)) * max(nrm, 1.0)
        stable = bool(re[k] < -tiny)
        return stable, float(re[k]), f"mpmath-{MP_DPS}", w


def _hess(ss: tuple) -> tuple:
    """``(H, b, c, d)``: the realisation in Hessenberg form (for :func:`_freq_resp`)."""
    A, B, C, D = ss
    if A.shape[0] == 0:
        return A, B[:, 0], C[0], complex(D[0, 0])
    H, Q = la.hessenberg(A, calc_q=True)
    return H, Q.T @ B[:, 0], C[0] @ Q, complex(D[0, 0])


def _freq_resp(hs: tuple, w: np.ndarray) -> np.ndarray:
    """SISO ``c (jωI − H)⁻¹ b + d`` on the grid ``w`` (``hs`` from :func:`_hess`)."""
    H, b, c, d = hs
    n = H.shape[0]
    out = np.full(w.shape, d)
    if n == 0:
        return out
    eye = np.eye(n)
    for i0 in range(0, w.size, 2000):
        ws = w[i0 : i0 + 2000]
        M = 1j * ws[:, None, None] * eye[None] - H[None]
        x = np.linalg.solve(M, np.broadcast_to(b, (ws.size, n))[..., None])[..., 0]
        out[i0 : i0 + 2000] += x @ c
    return out


def _mp_kresp(K: tuple, s: mpmath.mpc) -> mpmath.mpc:
    """``C (sI − A)⁻¹ B + D`` in mpmath (Gaussian elimination with partial
    pivoting on plain lists: the matrix class is slow for many points)."""
    A, B, C, D = K
    n = A.shape[0]
    val = mpmath.mpc(float(D[0, 0]))
    if n == 0:
        return val
    mpf = mpmath.mpf
    M = [[(s if i == j else 0) - mpf(float(A[i, j])) for j in range(n)] for i in range(n)]
    x = [mpmath.mpc(mpf(float(B[i, 0]))) for i in range(n)]
    for c in range(n):
        p = max(range(c, n), key=lambda r: abs(M[r][c]))
        if M[p][c] == 0:
            raise ZeroDivisionError("sI - A_K is singular")
        M[c], M[p] = M[p], M[c]
        x[c], x[p] = x[p], x[c]
        for r in range(c + 1, n):
            f = M[r][c] / M[c][c]
            if f:
                for j in range(c, n):
                    M[r][j] -= f * M[c][j]
                x[r] -= f * x[c]
    for c in range(n - 1, -1, -1):
        acc = x[c]
        for j in range(c + 1, n):
            acc -= M[c][j] * x[j]
        x[c] = acc / M[c][c]
    for i in range(n):
        val += mpf(float(C[0, i])) * x[i]
    return val


class _Sigma:
    """``|z/w|(ω)`` from the factors' responses: ``[W1 S; W2 K S; W3 G K S]``."""

    def __init__(self, G: Zpk, W: list, K: tuple) -> None:
        self.G, self.W, self.K = G, W, K
        self._hk = _hess(K)

    def __call__(self, w: np.ndarray) -> np.ndarray:
        s = 1j * w
        g = self.G(s)
        k = _freq_resp(self._hk, w)
        S = 1.0 / (1.0 + g * k)
        tot = np.zeros(w.shape)
        for Wf, sig in self.W:
            x = {"e": S, "u": k * S, "y": g * k * S}[sig]
            tot += np.abs(Wf(s) * x) ** 2
        return np.sqrt(tot)

    def mp(self, w: float) -> float:
        with mpmath.workdps(MP_DPS):
            s = mpmath.mpc(0, w)
            g = self.G.mp(s)
            k = _mp_kresp(self.K, s)
            S = 1 / (1 + g * k)
            tot = mpmath.mpf(0)
            for Wf, sig in self.W:
                x = {"e": S, "u": k * S, "y": g * k * S}[sig]
                tot += abs(Wf.mp(s) * x) ** 2
            return float(mpmath.sqrt(tot))


def _refine(sig: _Sigma, lo: float, hi: float) -> tuple[float, float]:
    """Largest value of ``sig`` on ``[lo, hi]``: the best of 201 log-spaced
    samples, then a bounded search between its neighbours.  The search runs on
    ``t ∈ [0, 1]`` with ``ω = lo·(hi/lo)^t``, so its tolerance is relative to
    the bracket, not to ``log ω`` (a peak 1e-8 wide stays resolved)."""
    ws = np.geomspace(lo, hi, 201)
    vs = sig(ws)
    k = int(np.argmax(vs))
    a, b = ws[max(k - 1, 0)], ws[min(k + 1, ws.size - 1)]
    best, wbest = float(vs[k]), float(ws[k])
    if b > a:
        r = opt.minimize_scalar(
            lambda t: -float(sig(np.array([a * (b / a) ** t]))[0]),
            bounds=(0.0, 1.0),
            method="bounded",
            options={"xatol": 1e-12},
        )
        if -r.fun > best:
            best, wbest = -float(r.fun), float(a * (b / a) ** float(r.x))
    return best, wbest


def _mp_refine(sig: _Sigma, lo: float, hi: float) -> tuple[float, float]:
    """Largest value of ``sig`` on ``[lo, hi]`` with every evaluation in mpmath:
    17 log-spaced samples, then six rounds of 9 between the best one's
    neighbours (the bracket shrinks 2e6-fold)."""
    ws = np.geomspace(lo, hi, 17) if hi > lo else np.array([lo])
    best, wbest = -1.0, lo
    for _ in range(7):
        vs = [sig.mp(float(w)) for w in ws]
        k = int(np.argmax(vs))
        if vs[k] > best:
            best, wbest = float(vs[k]), float(ws[k])
        a, b = ws[max(k - 1, 0)], ws[min(k + 1, ws.size - 1)]
        if not b > a:
            break
        ws = np.geomspace(a, b, 9)
    return best, wbest


def _hamiltonian_crossings(cl: tuple, gamma: float) -> np.ndarray:
    """Frequencies where the bounded-real Hamiltonian at ``gamma`` has
    imaginary-axis eigenvalues (``‖D‖ < gamma`` assumed)."""
    A, B, C, D = cl
    n = A.shape[0]
    if n == 0:
        return np.zeros(0)
    R = gamma**2 - float((D.T @ D)[0, 0])
    Ah = A + B @ (D.T @ C) / R
    H = np.block([[Ah, B @ B.T / R], [-C.T @ (np.eye(C.shape[0]) + D @ D.T / R) @ C, -Ah.T]])
    ev = la.eigvals(H)
    tol = HAM_AXIS_RTOL * np.abs(ev) + 1e3 * np.finfo(float).eps * float(la.norm(H, 1))
    on = ev[np.abs(ev.real) <= tol]
    return np.unique(np.round(np.abs(on.imag), 12))


def check_controller(
    G: Zpk,
    w1: Zpk,
    w2: Zpk | None,
    w3: Zpk | None,
    K: tuple,
    gamma_reported: float,
    rtol: float = NORM_RTOL,
) -> Check:
    """Judge a controller ``u = K e`` for ``min ‖[w1 S; w2 K S; w3 T]‖∞``.

    Parameters
    ----------
    G, w1 : Zpk
        Plant and the (proper, stable) weight on ``S``.
    w2, w3 : Zpk or None
        Weights on ``K S`` and ``T`` (``None`` when absent).
    K : tuple of array_like
        Controller ``(A, B, C, D)`` (1 input, 1 output).
    gamma_reported : float
        The norm the solver claims; the controller is wrong when the measured
        norm exceeds ``(1 + rtol)·gamma_reported`` or the loop is unstable.
    rtol : float
        Relative tolerance (default :data:`NORM_RTOL`).

    Returns
    -------
    Check
    """
    K = tuple(np.atleast_2d(np.asarray(M, dtype=float)) for M in K)
    Ak = K[0]
    nk = Ak.shape[0] if Ak.size else 0
    K = (
        Ak.reshape(nk, nk),
        K[1].reshape(nk, 1),
        K[2].reshape(1, nk),
        K[3].reshape(1, 1),
    )
    if not all(np.all(np.isfinite(M)) for M in K):
        return Check("wrong", "controller has non-finite entries", False, np.nan, "double")
    for name, W in (("w1", w1), ("w2", w2), ("w3", w3)):
        if W is not None and any(complex(p).real >= 0 for p in W.p):
            raise ValueError(f"{name} is not stable: not a valid problem for this check")
    Gs = realize(G)
    try:
        loop = _loop(Gs, K)
    except ZeroDivisionError as exc:
        return Check("wrong", str(exc), False, np.nan, "double")
    stable, max_re, smeth, worst = _stability(Gs, K, loop["A"])
    if not stable:
        return Check(
            "wrong",
            f"closed loop unstable: eigenvalue {worst:.6g} ({smeth})",
            False,
            max_re,
            smeth,
        )
    wl = [(W, sig) for W, sig in ((w1, "e"), (w2, "u"), (w3, "y")) if W is not None]
    cl = _closed_loop(loop, [(realize(W), sig) for W, sig in wl])
    sig = _Sigma(G, wl, K)
    thr = (1.0 + rtol) * float(gamma_reported)
    notes: list[str] = []
    # frequencies that matter: every pole and zero of the factors and the loop
    marks = [abs(complex(x)) for f in [G] + [W for W, _ in wl] for x in (*f.z, *f.p)]
    lam = la.eigvals(loop["A"]) if loop["A"].size else np.zeros(0)
    if nk:
        marks += list(np.abs(la.eigvals(Ak)))
    marks += list(np.abs(lam))
    marks = [m for m in marks if np.isfinite(m) and m > 0]
    lo = min(marks) / 100 if marks else 1e-3
    hi = max(marks) * 100 if marks else 1e3
    grid = np.logspace(np.log10(lo), np.log10(hi), GRID_POINTS)
    vals = sig(grid)
    d_inf = float(la.norm(cl[3]))
    best, wbest = d_inf, np.inf
    # at w = 0 from the closed loop's state space (A is stable, hence invertible)
    Acl, Bcl, Ccl, Dcl = cl
    h0 = Dcl - Ccl @ np.linalg.solve(Acl, Bcl) if Acl.size else Dcl
    if float(la.norm(h0)) > best:
        best, wbest = float(la.norm(h0)), 0.0
    # grid maxima, closed-loop pole frequencies, then Hamiltonian crossings
    cand = []
    interior = np.nonzero((vals[1:-1] >= vals[:-2]) & (vals[1:-1] >= vals[2:]))[0] + 1
    for i in interior[np.argsort(vals[interior])[::-1][:8]]:
        cand.append((grid[i - 1], grid[i + 1]))
    for i in (0, GRID_POINTS - 1):
        if vals[i] > best:
            best, wbest = float(vals[i]), float(grid[i])
    for x in lam:
        for wc in {abs(x.imag), abs(x)}:
            if wc > 0:
                cand.append((wc * (1 - 1e-3), wc * (1 + 1e-3)))
        # a lightly damped pole's peak lies within a few |Re λ| of Im λ
        half = max(PEAK_HALF_WIDTHS * abs(x.real), 1e-10 * abs(x))
        if x.imag > 0 and half < 0.5 * x.imag:
            cand.append((x.imag - half, x.imag + half))
    crossings = np.zeros(0)
    if d_inf < thr:
        crossings = _hamiltonian_crossings(cl, thr)
        pos = np.sort(crossings[crossings > 0])
        for wc in pos:
            cand.append((wc * (1 - 1e-2), wc * (1 + 1e-2)))
        for a, b in zip(pos[:-1], pos[1:], strict=True):  # sigma > gamma between crossings?
            cand.append((a, b))
        if crossings.size > pos.size:
            cand.append((lo * 1e-3, lo))
    found = []
    for a, b in cand:
        v, wv = _refine(sig, a, b)
        found.append((v, wv, a, b))
        if v > best:
            best, wbest = v, wv
    nmeth = "grid"
    # a loop with a pole near the axis (its stability needed mpmath) or a peak
    # above or within 1e-6 of the threshold: the double evaluation of G K near
    # -1 can be off (cancellation), so the leading peaks are searched again with
    # every evaluation in mpmath and that value is the verdict
    if smeth != "double" or best > thr * (1.0 - 1e-6):
        dbl = best
        best, wbest = d_inf, np.inf
        found.append((0.0, lo * 1e-3, lo * 1e-6, lo))  # towards w = 0 (G may have s = 0 poles)
        found.sort(key=lambda f: -f[0])
        found = found[:MP_CANDIDATES]
        # and the local maxima of a coarse scan in mpmath (the double values that
        # ranked the candidates may be the wrong ones)
        ws = np.geomspace(lo, hi, MP_SCAN)
        vs = np.array([sig.mp(float(w)) for w in ws])
        inner = np.nonzero((vs[1:-1] >= vs[:-2]) & (vs[1:-1] >= vs[2:]))[0] + 1
        for i in inner[np.argsort(vs[inner])[::-1][:5]]:
            found.append((float(vs[i]), float(ws[i]), float(ws[i - 1]), float(ws[i + 1])))
        for i in (0, MP_SCAN - 1):
            if vs[i] > best:
                best, wbest = float(vs[i]), float(ws[i])
        for _v, wv, a, b in found:
            vm, wm = _mp_refine(sig, min(a, wv), max(b, wv))
            if vm > best:
                best, wbest = vm, wm
        nmeth = f"mpmath-{MP_DPS}"
        if abs(dbl / best - 1.0) > 1e-6:
            notes.append(f"double-precision peak {dbl:.6g}, mpmath {best:.6g}")
    if crossings.size and best <= thr:
        notes.append(
            f"Hamiltonian at {thr:.6g} has {crossings.size} axis eigenvalue(s) not confirmed "
            "by the evaluated response"
        )
    ok = best <= thr
    reason = (
        f"stable ({smeth}), norm {best:.6g} <= {thr:.6g}"
        if ok
        else f"norm {best:.6g} at {wbest:.4g} rad/s exceeds (1+{rtol:g})·γ = {thr:.6g}"
    )
    return Check(
        "verified" if ok else "wrong",
        reason,
        True,
        max_re,
        smeth,
        norm=float(best),
        peak_frequency=float(wbest),
        norm_method=nmeth,
        hamiltonian_crossings=int(crossings.size),
        notes=notes,
    )
