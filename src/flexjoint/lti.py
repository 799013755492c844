"""Small LTI helpers on top of python-control that work without Slycot.

python-control supplies the LTI objects and most analysis. What it only offers
through Slycot (state-space ``minreal``, balancing) is provided here on SciPy:

* :func:`zpk` builds a transfer function from gain, zeros and poles;
* :func:`to_zpk` returns gain, zeros and poles of a SISO system;
* :func:`ssbal` rescales a realisation's states (diagonal similarity);
* :func:`minreal_ss` removes uncontrollable / unobservable states (staircase);
* :func:`as_ss` converts anything LTI to a balanced minimal state space;
* :func:`is_stable`, :func:`hinf_norm` measure properties of state-space models.

Tolerances are relative to the size of the matrices they act on and are named
module constants so tests can refer to them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import control
import numpy as np
import scipy.linalg as la

from .errors import InputError

__all__ = [
    "CANCEL_RTOL",
    "MINREAL_RTOL",
    "STABILITY_MARGIN",
    "as_ss",
    "continuous_siso_ss",
    "dcgain",
    "frequency_response",
    "hinf_norm",
    "is_stable",
    "minreal_ss",
    "ssbal",
    "to_zpk",
    "zpk",
    "zpk_ss",
]

#: Relative singular-value threshold for rank decisions in :func:`minreal_ss`.
MINREAL_RTOL = 1e-9
#: Pole-zero pairs closer than this (relative) are cancelled by :func:`to_zpk`.
CANCEL_RTOL = 1e-8
#: State-space models up to this many states get the batched frequency response.
BATCH_MAX_STATES = 80
#: Elements of the batched (frequencies x n x n) array per chunk (bounded memory).
BATCH_MAX_ELEMENTS = 2_000_000
#: Relative agreement expected between the grid and the Hamiltonian H-inf norms.
HINF_AGREE_RTOL = 1e-6
#: A pole counts as stable when its real part is below ``-STABILITY_MARGIN``
#: times (1 + its modulus); this keeps near-imaginary-axis poles from passing.
STABILITY_MARGIN = 1e-10


def _as_array(name: str, values: Sequence[complex] | np.ndarray) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(values, dtype=complex))
    if arr.ndim != 1:
        raise InputError(name, "must be a 1-D list of roots")
    if not np.all(np.isfinite(arr)):
        raise InputError(name, "must contain finite numbers only")
    return arr


def _real_poly(name: str, roots: np.ndarray) -> np.ndarray:
    poly = np.poly(roots) if roots.size else np.array([1.0])
    poly = np.atleast_1d(poly)
    if np.max(np.abs(poly.imag), initial=0.0) > 1e-9 * np.max(np.abs(poly)):
        raise InputError(name, "complex roots must come in conjugate pairs")
    return poly.real


def zpk(
    gain: float, zeros: Sequence[complex], poles: Sequence[complex]
) -> control.TransferFunction:
    """Transfer function ``gain * prod(s - z) / prod(s - p)``.

    Parameters
    ----------
    gain : float
        Leading coefficient ratio (the "root-locus" gain).
    zeros, poles : sequence of complex
        Roots; complex ones in conjugate pairs.

    Returns
    -------
    control.TransferFunction

    Examples
    --------
    >>> G = zpk(200.0, [], [0.0, -1.0])
    >>> float(G(1j).real), float(G(1j).imag)
    (-100.0, -100.0)
    """
    z = _as_array("zeros", zeros)
    p = _as_array("poles", poles)
    g = float(gain)
    if not np.isfinite(g):
        raise InputError("gain", f"must be finite, got {gain!r}")
    return control.tf(g * _real_poly("zeros", z), _real_poly("poles", p))


def to_zpk(
    sys: control.LTI, cancel_rtol: float = CANCEL_RTOL
) -> tuple[float, np.ndarray, np.ndarray]:
    """Gain, zeros and poles of a SISO system.

    For a state-space model the poles are the eigenvalues of ``A`` and the zeros
    the invariant zeros of the system matrix, so no polynomial is ever formed;
    uncontrollable or unobservable modes appear in both lists and pairs closer
    than ``cancel_rtol * (1 + |p|)`` are cancelled (``cancel_rtol=0`` keeps them).

    Examples
    --------
    >>> k, z, p = to_zpk(zpk(3.0, [-2.0], [-1.0, -5.0]))
    >>> round(k, 12), z.real.tolist(), sorted(p.real.tolist())
    (3.0, [-2.0], [-5.0, -1.0])
    """
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise InputError("sys", "to_zpk needs a SISO system")
    if isinstance(sys, control.TransferFunction):
        num = np.trim_zeros(np.atleast_1d(np.squeeze(sys.num[0][0])), "f")
        den = np.trim_zeros(np.atleast_1d(np.squeeze(sys.den[0][0])), "f")
        if num.size == 0:
            return 0.0, np.array([], dtype=complex), np.roots(den).astype(complex)
        k, z, p = (
            float(num[0] / den[0]),
            np.roots(num).astype(complex),
            np.roots(den).astype(complex),
        )
    else:
        ss = control.ss(sys)
        if ss.nstates == 0:
            return float(ss.D[0, 0]), np.array([], dtype=complex), np.array([], dtype=complex)
        ss = ssbal(ss)
        p = la.eigvals(ss.A).astype(complex)
        z = _invariant_zeros(ss).astype(complex)
        k = _zpk_gain(ss, z, p)
    if cancel_rtol > 0:
        z, p = _cancel(z, p, cancel_rtol)
    return k, z, p


def _zpk_gain(ss: control.StateSpace, z: np.ndarray, p: np.ndarray) -> float:
    """Root-locus gain from the frequency response at a point away from every
    root: ``k = G(s0) prod(s0 - p) / prod(s0 - z)``. (Markov parameters
    ``C A^(r-1) B`` lose all accuracy for a stiff model of high relative degree.)"""
    if len(p) == len(z):
        return float(ss.D[0, 0])
    mags = np.abs(np.concatenate([z, p]))
    mags = mags[mags > 0]
    w0 = float(np.exp(np.mean(np.log(mags)))) if mags.size else 1.0
    best = None
    for f in (1.0, 1.37, 0.61, 2.9, 0.23):  # a point not close to any root
        s0 = 1j * w0 * f
        dist = float(np.min(np.abs(np.concatenate([z, p]) - s0))) / (w0 * f)
        if best is None or dist > best[1]:
            best = (s0, dist)
        if dist > 0.05:
            break
    s0 = best[0]
    n = ss.nstates
    g = (ss.C @ la.solve(s0 * np.eye(n) - ss.A, ss.B))[0, 0] + ss.D[0, 0]
    k = g * np.prod(s0 - p) / np.prod(s0 - z)
    return float(k.real)


def _cancel(z: np.ndarray, p: np.ndarray, rtol: float) -> tuple[np.ndarray, np.ndarray]:
    z = list(z)
    keep_p = []
    for pole in p:
        if z:
            d = np.abs(np.array(z) - pole)
            i = int(np.argmin(d))
            if d[i] <= rtol * (1.0 + abs(pole)):
                z.pop(i)
                continue
        keep_p.append(pole)
    return np.array(z, dtype=complex), np.array(keep_p, dtype=complex)


def _invariant_zeros(ss: control.StateSpace) -> np.ndarray:
    n = ss.nstates
    if n == 0:
        return np.array([], dtype=complex)
    M = np.block([[ss.A, ss.B], [ss.C, ss.D]])
    N = np.zeros_like(M)
    N[:n, :n] = np.eye(n)
    ab = la.eig(M, N, right=False, homogeneous_eigvals=True)
    alpha, beta = ab[0], ab[1]
    scale = max(la.norm(M, 1), 1.0)
    finite = np.abs(beta) * scale * 1e12 > np.abs(alpha)
    finite &= np.abs(beta) > 1e-14
    return (alpha[finite] / beta[finite]).astype(complex)


def zpk_ss(gain: float, zeros: Sequence[complex], poles: Sequence[complex]) -> control.StateSpace:
    """Balanced state-space realisation of a proper zpk model, built as a
    series of first- and second-order sections (no polynomial expansion).

    Examples
    --------
    >>> G = zpk_ss(2e6, [-1.0], [-3.0, -1e6])
    >>> G.nstates, round(dcgain(G), 9)
    (2, 0.666666667)
    """
    z = _as_array("zeros", zeros)
    p = _as_array("poles", poles)
    if z.size > p.size:
        raise InputError("zeros", f"improper model: {z.size} zeros > {p.size} poles")
    sections = sorted(_pair_up(p), key=len, reverse=True)  # 2-pole sections first
    assigned: list[list[complex]] = [[] for _ in sections]
    zgroups = _pair_up(z)
    pairs = [g for g in zgroups if len(g) == 2 and abs(g[0].imag) > 0]
    singles = [r for g in zgroups if not (len(g) == 2 and abs(g[0].imag) > 0) for r in g]
    for pair in pairs:  # a complex zero pair needs an empty 2-pole section
        i = next(i for i, sec in enumerate(sections) if len(sec) == 2 and not assigned[i])
        assigned[i] = list(pair)
    for r in singles:
        i = next(i for i, sec in enumerate(sections) if len(assigned[i]) < len(sec))
        assigned[i].append(r)
    sys = control.ss([], [], [], [[float(gain)]])
    for sec, zz in zip(sections, assigned, strict=True):
        sys = control.series(sys, _section_ss(_sec_poly(zz), _sec_poly(sec)))
    return ssbal(sys)


def _pair_up(roots: np.ndarray) -> list[list[complex]]:
    """Group roots: complex pairs together, real roots in pairs where possible."""
    cplx = [r for r in roots if r.imag > 1e-12 * (1 + abs(r))]
    real = sorted([r.real for r in roots if abs(r.imag) <= 1e-12 * (1 + abs(r))])
    groups: list[list[complex]] = [[complex(r), complex(np.conj(r))] for r in cplx]
    while len(real) >= 2:
        groups.append([complex(real.pop(0)), complex(real.pop(0))])
    if real:
        groups.append([complex(real.pop(0))])
    return groups


def _sec_poly(group: list[complex]) -> np.ndarray:
    return np.atleast_1d(np.real(np.poly(group))) if group else np.array([1.0])


def _section_ss(num: np.ndarray, den: np.ndarray) -> control.StateSpace:
    n = len(den) - 1
    num = np.concatenate([np.zeros(len(den) - len(num)), num])
    d0 = num[0]
    rem = num[1:] - d0 * den[1:]
    A = np.zeros((n, n))
    A[0, :] = -den[1:]
    if n > 1:
        A[1:, :-1] = np.eye(n - 1)
    B = np.zeros((n, 1))
    B[0, 0] = 1.0
    C = rem.reshape(1, n)
    return control.ss(A, B, C, [[d0]])


def ssbal(sys: control.StateSpace) -> control.StateSpace:
    """Diagonally rescale the states so that rows and columns of the system
    matrix ``[[A, B], [C, D]]`` have comparable norms (LAPACK ``gebal``).

    This is a similarity transformation: poles, zeros and the frequency
    response are unchanged; only the conditioning of the realisation improves.

    Examples
    --------
    >>> G = control.ss([[-1.0, 1e6], [0.0, -2.0]], [[0.0], [1e-3]], [[1.0, 0.0]], [[0.0]])
    >>> B = ssbal(G)
    >>> bool(np.allclose(control.dcgain(B), control.dcgain(G)))
    True
    """
    n = sys.nstates
    if n == 0:
        return sys
    S = np.zeros((n + sys.noutputs, n + sys.ninputs))
    S[:n, :n] = np.abs(sys.A)
    S[:n, n:] = np.abs(sys.B)
    S[n:, :n] = np.abs(sys.C)
    # balance only the state block, using the full system matrix's structure
    _, (scale, _perm) = la.matrix_balance(
        np.block(
            [
                [S[:n, :n], S[:n, n:] @ np.ones((sys.ninputs, n)) / max(sys.ninputs, 1)],
                [np.ones((n, sys.noutputs)) @ S[n:, :n] / max(sys.noutputs, 1), np.zeros((n, n))],
            ]
        ),
        permute=False,
        separate=True,
    )
    t = scale[:n]
    Ti = 1.0 / t
    A = (Ti[:, None] * sys.A) * t[None, :]
    B = Ti[:, None] * sys.B
    C = sys.C * t[None, :]
    return control.ss(A, B, C, sys.D, sys.dt)


def _staircase(A: np.ndarray, B: np.ndarray, rtol: float) -> np.ndarray:
    """Orthonormal basis of the controllable subspace of (A, B)."""
    n = A.shape[0]
    scale = max(la.norm(A, 2), la.norm(B, 2), 1.0)
    basis = np.zeros((n, 0))
    block = B
    for _ in range(n):
        if basis.shape[1]:
            block = block - basis @ (basis.T @ block)
            block = block - basis @ (basis.T @ block)
        if block.size == 0:
            break
        u, s, _ = la.svd(block, full_matrices=False)
        keep = s > rtol * scale * max(1.0, s[0] if s.size else 0.0) if s.size else []
        r = int(np.sum(keep))
        if r == 0:
            break
        new = u[:, :r]
        basis = np.hstack([basis, new])
        if basis.shape[1] >= n:
            break
        block = A @ new
    return basis


def minreal_ss(sys: control.StateSpace, rtol: float = MINREAL_RTOL) -> control.StateSpace:
    """Minimal realisation without Slycot.

    SISO continuous-time models go through :func:`to_zpk` (eigenvalues and
    invariant zeros, cancelling coincident pairs) and :func:`zpk_ss`, which is
    insensitive to the spread of pole magnitudes. MIMO models use orthogonal
    staircase reductions: the controllable part first, then its observable part.

    Parameters
    ----------
    sys : control.StateSpace
    rtol : float
        Relative rank threshold on singular values (see :data:`MINREAL_RTOL`).

    Examples
    --------
    >>> G = control.ss(control.tf([1.0, 1.0], [1.0, 3.0, 2.0]))  # (s+1)/((s+1)(s+2))
    >>> minreal_ss(G).nstates
    1
    """
    sys = control.ss(sys)
    if sys.nstates == 0:
        return sys
    if sys.ninputs == 1 and sys.noutputs == 1 and sys.isctime():
        k, z, p = to_zpk(sys, cancel_rtol=max(rtol, CANCEL_RTOL))
        if len(z) == len(p):
            k = float(sys.D[0, 0]) if len(p) == 0 else k
        return zpk_ss(k, z, p)
    sys = ssbal(sys)
    A, B, C, D = sys.A, sys.B, sys.C, sys.D
    Vc = _staircase(A, B, rtol)
    A1, B1, C1 = Vc.T @ A @ Vc, Vc.T @ B, C @ Vc
    if A1.shape[0] == 0:
        return control.ss([], [], [], D, sys.dt) if D.size else control.ss(D)
    Vo = _staircase(A1.T, C1.T, rtol)
    A2, B2, C2 = Vo.T @ A1 @ Vo, Vo.T @ B1, C1 @ Vo
    if A2.shape[0] == 0:
        return control.ss(
            np.zeros((0, 0)), np.zeros((0, B.shape[1])), np.zeros((C.shape[0], 0)), D, sys.dt
        )
    return ssbal(control.ss(A2, B2, C2, D, sys.dt))


def as_ss(sys: control.LTI | float, *, minimal: bool = True) -> control.StateSpace:
    """Convert to a balanced (and by default minimal) state-space model.

    Examples
    --------
    >>> as_ss(zpk(2.0, [], [-1.0])).nstates
    1
    """
    if isinstance(sys, (int, float, np.floating)):
        return control.ss([], [], [], [[float(sys)]])
    ss = control.ss(sys)
    return minreal_ss(ss) if minimal else ssbal(ss)


def is_stable(sys: control.LTI, margin: float = STABILITY_MARGIN) -> bool:
    """True if every eigenvalue of the state matrix lies strictly in the open
    left half-plane (continuous time) or inside the unit disc (discrete time).

    The test uses the realisation's own ``A`` matrix, so hidden modes count:
    this is internal stability, not input-output stability.

    Examples
    --------
    >>> is_stable(control.ss(zpk(1.0, [], [-1.0])))
    True
    >>> is_stable(control.ss(zpk(1.0, [], [0.0])))
    False
    """
    ss = control.ss(sys)
    if ss.nstates == 0:
        return True
    ev = la.eigvals(ss.A)
    if ss.isdtime(strict=True):
        return bool(np.all(np.abs(ev) < 1.0 - margin))
    return bool(np.all(ev.real < -margin * (1.0 + np.abs(ev))))


def _sigma_max(ss: control.StateSpace, w: np.ndarray) -> np.ndarray:
    """Largest singular value of ``C (jwI - A)^-1 B + D`` on a grid (batched)."""
    A, B, C, D = ss.A, ss.B, ss.C, ss.D
    n = A.shape[0]
    out = np.empty(w.size)
    step = max(1, BATCH_MAX_ELEMENTS // max(n * n, 1))
    eye = np.eye(n)
    for i in range(0, w.size, step):
        x = 1j * w[i : i + step]
        if n:
            M = x[:, None, None] * eye[None] - A[None]
            G = C[None] @ np.linalg.solve(M, np.broadcast_to(B, (x.size, *B.shape))) + D[None]
        else:
            G = np.broadcast_to(D, (x.size, *D.shape))
        out[i : i + step] = np.linalg.svd(G, compute_uv=False)[:, 0]
    return out


def _grid_peak(ss: control.StateSpace) -> tuple[float, float]:
    """Peak of the largest singular value: dense log grid (with every pole's
    frequency), then a bounded 1-D refinement around the five highest maxima."""
    import scipy.optimize as opt

    ev = la.eigvals(ss.A) if ss.nstates else np.array([])
    mags = np.abs(ev[np.abs(ev) > 0])
    lo = 0.01 * float(mags.min()) if mags.size else 1e-3
    hi = 100.0 * float(mags.max()) if mags.size else 1e3
    decades = max(np.log10(hi / lo), 1.0)
    w = np.unique(
        np.concatenate(
            [
                np.logspace(np.log10(lo), np.log10(hi), int(200 * decades)),
                np.abs(ev.imag[ev.imag > 0]),
                mags,
            ]
        )
    )
    sv = _sigma_max(ss, w)
    best_v, best_w = float(_sigma_max(ss, np.array([0.0]))[0]), 0.0
    if sv.max() > best_v:
        best_v, best_w = float(sv.max()), float(w[int(np.argmax(sv))])
    peaks = [k for k in range(1, w.size - 1) if sv[k] >= sv[k - 1] and sv[k] >= sv[k + 1]]
    for k in sorted(peaks, key=lambda k: -sv[k])[:5]:
        res = opt.minimize_scalar(
            lambda lw: -float(_sigma_max(ss, np.array([np.exp(lw)]))[0]),
            bounds=(np.log(w[k - 1]), np.log(w[k + 1])),
            method="bounded",
            options={"xatol": 1e-10},
        )
        if -res.fun > best_v:
            best_v, best_w = float(-res.fun), float(np.exp(res.x))
    return best_v, best_w


def _hamiltonian_crosses(ss: control.StateSpace, gamma: float, tol: float = 1e-8) -> bool:
    """True if ``gamma`` is a singular value of the frequency response at some
    real frequency: the Hamiltonian of the bounded-real lemma then has an
    eigenvalue on the imaginary axis (with ``gamma > sigma_max(D)``)."""
    A, B, C, D = ss.A, ss.B, ss.C, ss.D
    R = gamma**2 * np.eye(D.shape[1]) - D.T @ D
    Ri = la.inv(R)
    Ah = A + B @ Ri @ D.T @ C
    H = np.block(
        [
            [Ah, B @ Ri @ B.T],
            [-C.T @ (np.eye(D.shape[0]) + D @ Ri @ D.T) @ C, -Ah.T],
        ]
    )
    ev = la.eigvals(H)
    return bool(np.any(np.abs(ev.real) <= tol * (1.0 + np.abs(ev))))


def hinf_norm(sys: control.LTI, rtol: float = 1e-8) -> tuple[float, float]:
    """H-infinity norm of a stable continuous system and the peak frequency.

    Independent of any synthesis code. Two measurements on a balanced copy:
    a dense frequency grid refined around its maxima (a lower bound, accurate
    to the refinement tolerance), and python-control's SciPy Hamiltonian
    bisection. Where they agree to 1e-6 the larger is returned. Where the
    bisection is higher (it can be fooled on stiff loops whose poles span ten
    decades), the bounded-real Hamiltonian is tested just above the grid peak:
    if it has no imaginary-axis eigenvalue the grid value is an upper bound too
    and is returned; otherwise the bisection value is kept. The result is
    therefore never below what the grid saw.

    Returns
    -------
    norm : float
        ``inf`` for an unstable system.
    omega_peak : float
        Frequency (rad/s) of the peak found on the grid.

    Examples
    --------
    >>> n, w = hinf_norm(control.tf([1.0], [1.0, 0.2, 1.0]))
    >>> round(n, 4), round(w, 2)
    (5.0252, 0.99)
    """
    ss = control.ss(sys)
    if not is_stable(ss):
        return float("inf"), float("nan")
    ss = ssbal(ss) if ss.nstates else ss
    grid_v, w_peak = _grid_peak(ss)
    if ss.nstates == 0:
        return grid_v, w_peak
    # python-control's SciPy method needs a square D; padding with zero
    # inputs or outputs leaves every singular value unchanged.
    pad_in, pad_out = max(0, ss.noutputs - ss.ninputs), max(0, ss.ninputs - ss.noutputs)
    sq = control.ss(
        ss.A,
        np.hstack([ss.B, np.zeros((ss.nstates, pad_in))]),
        np.vstack([ss.C, np.zeros((pad_out, ss.nstates))]),
        np.pad(ss.D, ((0, pad_out), (0, pad_in))),
    )
    ham = float(control.system_norm(sq, p="inf", tol=rtol, method="scipy", print_warning=False))
    if ham <= grid_v * (1.0 + HINF_AGREE_RTOL):
        return max(ham, grid_v), w_peak
    if not _hamiltonian_crosses(ss, grid_v * (1.0 + HINF_AGREE_RTOL)):
        return grid_v, w_peak
    return ham, w_peak


def dcgain(sys: control.LTI) -> float:
    """DC gain of a SISO system, from its state space (``-C A^-1 B + D``).

    Examples
    --------
    >>> round(dcgain(zpk(6.0, [], [-2.0, -3.0])), 12)
    1.0
    """
    ss = as_ss(sys)
    if ss.nstates == 0:
        return float(ss.D[0, 0])
    return float((ss.D - ss.C @ la.solve(ss.A, ss.B))[0, 0])


def frequency_response(sys: control.LTI, omega: np.ndarray) -> np.ndarray:
    """Complex SISO frequency response as a 1-D array.

    ``sys(j omega)`` in continuous time, ``sys(exp(j omega dt))`` in discrete time.
    Transfer functions are evaluated by python-control. State-space models up to
    :data:`BATCH_MAX_STATES` states are evaluated as ``C (xI - A)^-1 B + D`` with
    one batched LAPACK solve over all frequencies, in chunks of bounded memory
    (python-control solves one frequency at a time); larger models go to
    python-control.

    Examples
    --------
    >>> frequency_response(control.tf([1.0], [1.0, 1.0]), np.array([0.0, 1.0])).round(3)
    array([1. +0.j , 0.5-0.5j])
    """
    w = np.asarray(omega, dtype=float).reshape(-1)
    discrete = sys.isdtime(strict=True)
    x = np.exp(1j * w * float(sys.dt)) if discrete else 1j * w
    if isinstance(sys, control.StateSpace) and 0 < sys.nstates <= BATCH_MAX_STATES:
        A, B, C, D = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
        n = A.shape[0]
        out = np.empty(x.size, dtype=complex)
        eye = np.eye(n)
        step = max(1, BATCH_MAX_ELEMENTS // (n * n))
        for i in range(0, x.size, step):
            xs = x[i : i + step]
            M = xs[:, None, None] * eye[None, :, :] - A[None, :, :]
            with np.errstate(all="ignore"):
                try:
                    sol = np.linalg.solve(M, np.broadcast_to(B, (xs.size, n, 1)))
                except np.linalg.LinAlgError:  # a frequency on a pole: per-point path
                    out[i : i + step] = np.asarray(sys(xs), dtype=complex).reshape(-1)
                    continue
            out[i : i + step] = (C @ sol)[:, 0, 0] + D[0, 0]
        return out
    return np.asarray(sys(x), dtype=complex).reshape(-1)


def continuous_siso_ss(name: str, sys: Any) -> control.StateSpace:
    """Balanced continuous-time SISO state space of an LTI object.

    Transfer functions go through their roots (:func:`zpk_ss`), never a
    companion form; state-space models are balanced (:func:`ssbal`). Not an
    LTI, not SISO, discrete-time, improper or non-finite -> ``InputError(name)``.

    Examples
    --------
    >>> continuous_siso_ss("K", control.tf([2.0], [1.0, 0.0])).nstates
    1
    """
    if not isinstance(sys, control.LTI):
        raise InputError(name, f"must be a python-control LTI system, got {type(sys).__name__}")
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise InputError(name, "must be SISO")
    if sys.isdtime(strict=True):
        raise InputError(name, "must be a continuous-time system (dt = 0)")
    if isinstance(sys, control.TransferFunction):
        num = np.trim_zeros(np.atleast_1d(np.squeeze(sys.num[0][0])), "f")
        den = np.trim_zeros(np.atleast_1d(np.squeeze(sys.den[0][0])), "f")
        if num.size > den.size:
            raise InputError(name, "is improper (more zeros than poles)")
        k, z, p = to_zpk(sys, cancel_rtol=0.0)
        ss = zpk_ss(k, z, p) if p.size else control.ss([], [], [], [[k]])
    else:
        ss = ssbal(control.ss(sys))
    if not np.all(np.isfinite(np.concatenate([m.ravel() for m in (ss.A, ss.B, ss.C, ss.D)]))):
        raise InputError(name, "has non-finite matrix entries")
    return ss
