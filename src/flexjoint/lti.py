"""Small LTI helpers on top of python-control that work without Slycot.

python-control supplies the LTI objects and most analysis. What it only offers
through Slycot (state-space ``minreal``, balancing) is provided here on SciPy:

* :class:`Zpk` is the package's one zero-pole-gain type; :func:`to_zpk` returns
  it for a SISO system, :func:`zpk_ss` realises it, :func:`zpk` is the
  convenience constructor of a python-control transfer function from gain,
  zeros and poles (it returns an LTI object, not a :class:`Zpk`);
* :func:`ssbal` rescales a realisation's states (diagonal similarity);
* :func:`minreal_ss` removes uncontrollable / unobservable states (staircase);
* :func:`as_ss` converts anything LTI to a balanced minimal state space;
* :func:`is_stable`, :func:`hinf_norm` (a :class:`HinfNorm`) measure properties
  of state-space models.

The zero-pole-gain layer (:class:`Zpk`, :func:`zpk`, :func:`to_zpk`,
:func:`zpk_ss`, :func:`ssbal`) is defined in :mod:`flexjoint.zpk` and
re-exported here.

Tolerances are relative to the size of the matrices they act on and are named
module constants so tests can refer to them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import control
import numpy as np
import scipy.linalg as la

from .errors import InputError
from .zpk import CANCEL_RTOL, Zpk, ssbal, to_zpk, zpk, zpk_ss

__all__ = [
    "CANCEL_RTOL",
    "MINREAL_RTOL",
    "STABILITY_MARGIN",
    "HinfNorm",
    "Zpk",
    "as_ss",
    "continuous_siso_ss",
    "dcgain",
    "frequency_response",
    "hinf_norm",
    "is_stable",
    "minreal_ss",
    "sigma_max",
    "ssbal",
    "to_zpk",
    "zpk",
    "zpk_ss",
]

#: Relative singular-value threshold for rank decisions in :func:`minreal_ss`.
MINREAL_RTOL = 1e-9
#: State-space models up to this many states get the batched frequency response.
BATCH_MAX_STATES = 80
#: Elements of the batched (frequencies x n x n) array per chunk (bounded memory).
BATCH_MAX_ELEMENTS = 2_000_000
#: Relative agreement expected between the grid and the Hamiltonian H-inf norms.
HINF_AGREE_RTOL = 1e-6
#: :func:`hinf_norm` searches the peak of each lightly damped pole this many
#: half-widths (``|Re λ|``) on each side of ``Im λ``.
PEAK_HALF_WIDTHS = 50.0
#: A pole counts as stable when its real part is below ``-STABILITY_MARGIN``
#: times (1 + its modulus); this keeps near-imaginary-axis poles from passing.
STABILITY_MARGIN = 1e-10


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
        K = to_zpk(sys, cancel_rtol=max(rtol, CANCEL_RTOL))
        k = K.gain
        if len(K.zeros) == len(K.poles):
            k = float(sys.D[0, 0]) if len(K.poles) == 0 else k
        return zpk_ss(k, K.zeros, K.poles)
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

    Parameters
    ----------
    sys : control.LTI or float
        The system; a plain number becomes a static gain (no states).
    minimal : bool
        Remove uncontrollable and unobservable states (:func:`minreal_ss`);
        with ``False`` the realisation is only balanced (:func:`ssbal`).

    Returns
    -------
    control.StateSpace

    Raises
    ------
    InputError
        A NaN or infinite coefficient (field ``"system"``; callers that know
        the field's name may re-raise under it).

    Examples
    --------
    >>> as_ss(zpk(2.0, [], [-1.0])).nstates
    1
    """
    if isinstance(sys, (int, float, np.floating)):
        if not np.isfinite(sys):
            raise InputError("system", f"must be finite, got {float(sys)}")
        return control.ss([], [], [], [[float(sys)]])
    if isinstance(sys, control.TransferFunction):  # before the conversion (Slycot's fails)
        for name, polys in (("numerator", sys.num), ("denominator", sys.den)):
            if not all(np.all(np.isfinite(np.asarray(c, dtype=float))) for r in polys for c in r):
                raise InputError("system", f"has a non-finite (NaN or inf) {name} coefficient")
    ss = control.ss(sys)
    for name in ("A", "B", "C", "D"):
        M = np.asarray(getattr(ss, name))
        if M.size and not np.all(np.isfinite(M)):
            raise InputError(
                "system", f"has a non-finite (NaN or inf) coefficient in its realisation ({name})"
            )
    return minreal_ss(ss) if minimal else ssbal(ss)


def is_stable(sys: control.LTI, margin: float = STABILITY_MARGIN) -> bool:
    """True if every eigenvalue of the state matrix lies strictly in the open
    left half-plane (continuous time) or inside the unit disc (discrete time).

    The test uses the realisation's own ``A`` matrix, so hidden modes count:
    this is internal stability, not input-output stability.

    Parameters
    ----------
    sys : control.LTI
        The system (continuous or discrete time).
    margin : float
        Safety margin: continuous-time eigenvalues need real part below
        ``-margin * (1 + |λ|)``, discrete-time ones modulus below ``1 - margin``
        (default :data:`STABILITY_MARGIN`).

    Returns
    -------
    bool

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


def sigma_max(ss: control.StateSpace, w: np.ndarray) -> np.ndarray:
    """Largest singular value of ``C (jwI - A)^-1 B + D`` on a grid (batched).

    Parameters
    ----------
    ss : control.StateSpace
        Continuous-time system (any number of states, inputs and outputs).
    w : numpy.ndarray
        Frequencies [rad/s], one-dimensional.

    Returns
    -------
    numpy.ndarray
        ``σ̄(G(jω))`` per frequency.

    Examples
    --------
    >>> G = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    >>> np.round(sigma_max(G, np.array([0.0, 1.0])), 6)  # |1/(jw + 1)|
    array([1.      , 0.707107])
    """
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
        if min(G.shape[1:]) == 1:  # one input or one output: the vector 2-norm
            out[i : i + step] = np.sqrt(np.sum(G.real**2 + G.imag**2, axis=(1, 2)))
        else:
            out[i : i + step] = np.linalg.svd(G, compute_uv=False)[:, 0]
    return out


#: Points per bracket and zoom step of :func:`_refine_peaks`, and the final
#: bracket width in the log-frequency parameter ``t`` (as Brent's ``xatol``).
REFINE_POINTS = 33
REFINE_XATOL = 1e-10


def _refine_peaks(
    ss: control.StateSpace, brackets: list[tuple[float, float]]
) -> tuple[float, float]:
    """Largest singular value in each bracket ``(a, b)``, all brackets at once.

    Each bracket is parametrised as ``w = a (b/a)^t``, ``t in [0, 1]`` (the
    tolerance is relative to the bracket, so narrow peaks resolve), sampled
    at :data:`REFINE_POINTS` points per bracket in one batched evaluation, and
    narrowed to the two samples beside its best one until it is
    :data:`REFINE_XATOL` wide: about ten batched calls instead of one call
    per point of a scalar search.  Returns ``(value, frequency)`` of the
    best sample seen (``(-inf, nan)`` without brackets)."""
    if not brackets:
        return float("-inf"), float("nan")
    a = np.array([x[0] for x in brackets], dtype=float)
    r = np.log(np.array([x[1] for x in brackets], dtype=float) / a)
    lo, hi = np.zeros(a.size), np.ones(a.size)
    u = np.linspace(0.0, 1.0, REFINE_POINTS)
    best_v, best_w = float("-inf"), float("nan")
    rows = np.arange(a.size)
    while True:
        t = lo[:, None] + (hi - lo)[:, None] * u[None, :]
        w = a[:, None] * np.exp(r[:, None] * t)
        sv = sigma_max(ss, w.ravel()).reshape(w.shape)
        k = np.argmax(sv, axis=1)
        j = int(np.argmax(sv[rows, k]))
        if sv[j, k[j]] > best_v:
            best_v, best_w = float(sv[j, k[j]]), float(w[j, k[j]])
        if np.all(hi - lo <= REFINE_XATOL):
            return best_v, best_w
        lo, hi = t[rows, np.maximum(k - 1, 0)], t[rows, np.minimum(k + 1, u.size - 1)]


def _grid_peak(ss: control.StateSpace) -> tuple[float, float]:
    """Peak of the largest singular value: dense log grid (with every pole's
    frequency), then a batched refinement around the five highest maxima."""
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
    sv = sigma_max(ss, w)
    try:
        best_v, best_w = float(sigma_max(ss, np.array([0.0]))[0]), 0.0
    except np.linalg.LinAlgError:  # a stable pole within round-off of s = 0: the grid
        best_v, best_w = 0.0, float(w[0])  # starts at 1 % of the smallest pole
    if sv.max() > best_v:
        best_v, best_w = float(sv.max()), float(w[int(np.argmax(sv))])
    peaks = [k for k in range(1, w.size - 1) if sv[k] >= sv[k - 1] and sv[k] >= sv[k + 1]]
    brackets = [(w[k - 1], w[k + 1]) for k in sorted(peaks, key=lambda k: -sv[k])[:5]]
    # a lightly damped pole's peak is narrower than the grid spacing and may sit a
    # few |Re λ| away from |Im λ| (a zero close by, e.g. a near-cancelled axis
    # pole): sample PEAK_HALF_WIDTHS half-widths on each side, refine at the best
    for lam in ev[ev.imag > 0]:
        half = max(PEAK_HALF_WIDTHS * abs(lam.real), 1e-9 * abs(lam))
        if half >= 0.05 * lam.imag:
            continue  # well damped: the grid resolves it
        wl = lam.imag + half * np.linspace(-1.0, 1.0, 201)
        sl = sigma_max(ss, wl)
        k = int(np.argmax(sl))
        if sl[k] > best_v:
            best_v, best_w = float(sl[k]), float(wl[k])
        brackets.append((wl[max(k - 1, 0)], wl[min(k + 1, wl.size - 1)]))
    v, wv = _refine_peaks(ss, brackets)
    if v > best_v:
        best_v, best_w = v, wv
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
    # tol (1 + |λ|) for systems with a mode faster than 1 rad/s; for slower ones
    # the 1 becomes the fastest |λ|, so a system with poles at 1e-9 rad/s is judged
    # like its time-scaled copy (an absolute 1e-8 would see every λ on the axis)
    scale = min(1.0, float(np.max(np.abs(ev), initial=0.0))) or 1.0
    return bool(np.any(np.abs(ev.real) <= tol * (scale + np.abs(ev))))


def _hamiltonian_norm(
    ss: control.StateSpace, grid_v: float, w_peak: float, rtol: float
) -> HinfNorm:
    """The norm from the bounded-real Hamiltonian test with a *relative* axis
    tolerance (:func:`_hamiltonian_crosses`), where python-control's bisection
    failed: the grid peak if no axis eigenvalue appears just above it, else a
    bisection upward from it; ``inf`` with method ``"failed"`` when the test
    itself cannot be formed (the verification then refuses)."""
    try:
        lo = grid_v
        hi = grid_v * (1.0 + HINF_AGREE_RTOL)
        if not _hamiltonian_crosses(ss, hi):
            return HinfNorm(grid_v, w_peak, "grid")
        for _ in range(200):
            lo, hi = hi, 2.0 * hi
            if not _hamiltonian_crosses(ss, hi):
                break
        else:
            return HinfNorm(float("inf"), w_peak, "failed")
        while hi - lo > rtol * hi:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if _hamiltonian_crosses(ss, mid) else (lo, mid)
        return HinfNorm(hi, w_peak, "hamiltonian")
    except (np.linalg.LinAlgError, ValueError, OverflowError):
        return HinfNorm(float("inf"), w_peak, "failed")


@dataclass(frozen=True)
class HinfNorm:
    """Result of :func:`hinf_norm`.

    Attributes
    ----------
    value : float
        The H-infinity norm (largest singular value over frequency); ``inf``
        for an unstable system.
    peak_frequency : float
        Frequency (rad/s) of the peak found on the grid; ``nan`` if unstable.
    method : str
        Which measurement gave ``value``: ``"agree"`` (grid and Hamiltonian
        bisection agree to :data:`HINF_AGREE_RTOL`; the larger is returned),
        ``"grid"`` (the bisection was higher but the bounded-real Hamiltonian
        confirms the grid peak as an upper bound), ``"hamiltonian"`` (the
        bisection value is kept), ``"static"`` (no states: the gain),
        ``"unstable"``, or ``"failed"`` (``inf``: neither Hamiltonian test could
        be formed in floating point).

    Examples
    --------
    >>> HinfNorm(2.0, 1.0, "agree").value
    2.0
    """

    value: float
    peak_frequency: float
    method: str


def hinf_norm(sys: control.LTI, rtol: float = 1e-8) -> HinfNorm:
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

    Parameters
    ----------
    sys : control.LTI
        Continuous-time model (any number of inputs and outputs).
    rtol : float
        Tolerance of the Hamiltonian bisection.

    Returns
    -------
    HinfNorm
        ``value`` (``inf`` for an unstable system), ``peak_frequency`` (rad/s,
        of the peak found on the grid) and the ``method`` that gave the value.

    Examples
    --------
    >>> h = hinf_norm(control.tf([1.0], [1.0, 0.2, 1.0]))
    >>> round(h.value, 4), round(h.peak_frequency, 2), h.method
    (5.0252, 0.99, 'agree')
    """
    ss = control.ss(sys)
    if not is_stable(ss):
        return HinfNorm(float("inf"), float("nan"), "unstable")
    ss = ssbal(ss) if ss.nstates else ss
    grid_v, w_peak = _grid_peak(ss)
    if ss.nstates == 0:
        return HinfNorm(grid_v, w_peak, "static")
    # python-control's SciPy method needs a square D; padding with zero
    # inputs or outputs leaves every singular value unchanged.
    pad_in, pad_out = max(0, ss.noutputs - ss.ninputs), max(0, ss.ninputs - ss.noutputs)
    sq = control.ss(
        ss.A,
        np.hstack([ss.B, np.zeros((ss.nstates, pad_in))]),
        np.vstack([ss.C, np.zeros((pad_out, ss.nstates))]),
        np.pad(ss.D, ((0, pad_out), (0, pad_in))),
    )
    try:
        with np.errstate(all="ignore"):
            ham = float(
                control.system_norm(sq, p="inf", tol=rtol, method="scipy", print_warning=False)
            )
    except (np.linalg.LinAlgError, ValueError, OverflowError):
        ham = float("nan")  # its absolute axis test can double γ to overflow
    if not math.isfinite(ham):
        return _hamiltonian_norm(ss, grid_v, w_peak, rtol)
    if ham <= grid_v * (1.0 + HINF_AGREE_RTOL):
        return HinfNorm(max(ham, grid_v), w_peak, "agree")
    if not _hamiltonian_crosses(ss, grid_v * (1.0 + HINF_AGREE_RTOL)):
        return HinfNorm(grid_v, w_peak, "grid")
    return HinfNorm(ham, w_peak, "hamiltonian")


def dcgain(sys: control.LTI) -> float:
    """DC gain of a SISO system, from its state space (``-C A^-1 B + D``).

    Parameters
    ----------
    sys : control.LTI
        A SISO continuous-time system without a pole at ``s = 0``.

    Returns
    -------
    float
        The gain ``G(0)``.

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

    Parameters
    ----------
    sys : control.LTI
        A SISO system, continuous or discrete time.
    omega : array_like
        Frequencies in rad/s (any shape; flattened).

    Returns
    -------
    numpy.ndarray
        Complex response, one value per frequency.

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

    Parameters
    ----------
    name : str
        Name of the input, reported in the :class:`~flexjoint.errors.InputError`.
    sys : control.LTI
        The system to convert; must be SISO, continuous-time, proper and finite.

    Returns
    -------
    control.StateSpace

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
        K = to_zpk(sys, cancel_rtol=0.0)
        ss = K.to_ss() if K.poles.size else control.ss([], [], [], [[K.gain]])
    else:
        ss = ssbal(control.ss(sys))
    if not np.all(np.isfinite(np.concatenate([m.ravel() for m in (ss.A, ss.B, ss.C, ss.D)]))):
        raise InputError(name, "has non-finite matrix entries")
    return ss
