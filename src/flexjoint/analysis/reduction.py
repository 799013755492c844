"""Model reduction whose every result states its error (Slycot-free, on SciPy).

* :func:`real_root_replacement` — the study's simplification of section 6.1.1:
  every complex pair of poles and/or zeros is replaced by real roots at the
  same natural frequency, keeping the low-frequency gain;
* :func:`balanced_truncation` — square-root balanced truncation (Laub;
  Tombs & Penrose) of the stable part, the unstable part (integrators of the
  position plants, right-half-plane poles) kept exactly;
* :class:`Reduction` — the reduced model with the *measured* error
  ``||G - Gr||inf``, the relative error, and for balanced truncation the
  Hankel singular values and the a-priori bound ``2 sum(truncated sigma_i)``.

How the error is measured. ``G`` and ``Gr`` are each split by a
block-diagonalising similarity (ordered real Schur form, then a Sylvester
equation) into a stable part and an unstable part (poles with real part
``>= -STABILITY_MARGIN (1 + |p|)``, e.g. the pole at the origin). The two
unstable parts are compared at points of the open left half-plane; when they
agree (relative :data:`UNSTABLE_MATCH_RTOL`) the difference ``G - Gr`` has no
pole there — it cancels by construction, not by a rank decision — and
``||G - Gr||inf`` is the norm of the stable difference, formed in state space
as a parallel connection (block-diagonal ``A``; hidden modes do not change an
H-infinity norm). When they differ the true error is infinite; the error of
the stable parts is reported instead and ``notes`` says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import control
import numpy as np
import scipy.linalg as la
import scipy.optimize as opt

from ..errors import InputError, check_positive
from ..lti import STABILITY_MARGIN, continuous_siso_ss, hinf_norm, minreal_ss, ssbal, zpk_ss

__all__ = [
    "GRID_PER_DECADE",
    "HSV_RANK_RTOL",
    "PAIR_IMAG_RTOL",
    "RELATIVE_COND_MAX",
    "ROUNDING_RTOL",
    "UNSTABLE_MATCH_RTOL",
    "ZERO_AXIS_RTOL",
    "ZERO_FINITE_MAX",
    "Reduction",
    "balanced_truncation",
    "real_root_replacement",
]

#: A Hankel singular value below this times the largest one is numerically
#: zero (a non-minimal state): it cannot be kept, its ``sigma^(-1/2)`` blows up.
HSV_RANK_RTOL = 1e-11
#: A root is one of a complex pair when ``|Im| > PAIR_IMAG_RTOL * |root|``.
PAIR_IMAG_RTOL = 1e-9
#: The unstable parts of ``G`` and ``Gr`` are equal when their responses agree
#: to this (relative) at test points of the open left half-plane.
UNSTABLE_MATCH_RTOL = 1e-8
#: ``G(jw)`` with a condition number above this counts as singular: the
#: relative error is then undefined (a zero on or near the imaginary axis).
RELATIVE_COND_MAX = 1e12
#: A generalised eigenvalue of the system pencil is a finite zero when
#: ``|z| < ZERO_FINITE_MAX * max(1, ||[[A, B], [C, D]]||_1)``; the infinite
#: ones come out near ``1/eps`` times that norm.
ZERO_FINITE_MAX = 1e8
#: A zero with ``|Re z| <= ZERO_AXIS_RTOL (1 + |z|)`` lies on the imaginary
#: axis, where ``G^-1 (G - Gr)`` is unbounded.
ZERO_AXIS_RTOL = 1e-9
#: A measured error below this times the peak gain of ``G`` is rounding.
ROUNDING_RTOL = 1e-13
#: Points per decade of the grid on which the relative error is evaluated.
GRID_PER_DECADE = 200


@dataclass(frozen=True)
class Reduction:
    """A reduced model with its measured error.

    Attributes
    ----------
    original, reduced : control.StateSpace
        ``G`` (as given, in state space) and ``Gr``.
    method : str
        What was done, e.g. ``"balanced truncation"``.
    order_before, order_after : int
        States of ``G`` (minimal for real-root replacement) and of ``Gr``.
    hinf_error : float
        ``||G - Gr||inf`` measured (see the module docstring).
    relative_error : float or None
        ``max_w sigma_max(G(jw)^-1 (G(jw) - Gr(jw)))`` on a log grid
        (:data:`GRID_PER_DECADE` points a decade, 2 decades beyond the poles);
        ``None`` where undefined (non-square or singular ``G``).
    bound : float or None
        Balanced truncation: ``2 sum`` of the truncated Hankel singular values,
        an upper bound of ``hinf_error``; ``None`` for other methods.
    hankel_singular_values : tuple of float
        Of the stable part of ``G`` (empty for real-root replacement).
    notes : tuple of str
        How the numbers were obtained and anything unusual.
    """

    original: control.StateSpace
    reduced: control.StateSpace
    method: str
    order_before: int
    order_after: int
    hinf_error: float
    relative_error: float | None
    bound: float | None
    hankel_singular_values: tuple[float, ...]
    notes: tuple[str, ...]

    def summary(self) -> str:
        """One line: method, orders, measured error and the bound.

        Examples
        --------
        >>> from flexjoint.lti import zpk
        >>> r = balanced_truncation(zpk(1.0, [-2.0], [-1.0, -3.0]), order=1)
        >>> r.summary()
        'balanced truncation 2 -> 1 states: ||G - Gr||inf = 0.033 (bound 0.033), relative 0.084'
        """
        bound = "" if self.bound is None else f" (bound {self.bound:.2g})"
        rel = "" if self.relative_error is None else f", relative {self.relative_error:.2g}"
        return (
            f"{self.method} {self.order_before} -> {self.order_after} states: "
            f"||G - Gr||inf = {self.hinf_error:.2g}{bound}{rel}"
        )


# --------------------------------------------------------------------- helpers


def _hinf(sys: control.StateSpace) -> float:
    """``flexjoint.lti.hinf_norm`` as a float."""
    return float(hinf_norm(sys).value)


def _as_state_space(name: str, sys: Any) -> control.StateSpace:
    """Continuous-time, finite state space of a SISO or MIMO LTI object."""
    if not isinstance(sys, control.LTI):
        raise InputError(name, f"must be a python-control LTI system, got {type(sys).__name__}")
    if sys.isdtime(strict=True):
        raise InputError(name, "must be a continuous-time system (dt = 0)")
    if isinstance(sys, control.TransferFunction):
        if sys.ninputs == 1 and sys.noutputs == 1:
            ss = continuous_siso_ss(name, sys)
        else:
            try:
                ss = control.ss(sys)
            except Exception as exc:  # improper, or MIMO conversion without Slycot
                raise InputError(
                    name, f"cannot convert this MIMO transfer function ({exc}); pass a StateSpace"
                ) from exc
    elif isinstance(sys, control.StateSpace):
        ss = control.ss(sys.A, sys.B, sys.C, sys.D)
    else:
        raise InputError(
            name, f"must be a StateSpace or TransferFunction, got {type(sys).__name__}"
        )
    mats = [np.asarray(m, dtype=float).ravel() for m in (ss.A, ss.B, ss.C, ss.D)]
    if not np.all(np.isfinite(np.concatenate(mats))):
        raise InputError(name, "has non-finite matrix entries")
    return ss


def _split(ss: control.StateSpace) -> tuple[control.StateSpace, control.StateSpace, float]:
    """``G = Gs + Gu``: stable part (with ``D``), unstable part, and ``||X||``
    of the Sylvester solution that decouples them (large = ill-conditioned)."""
    n, m, p = ss.nstates, ss.ninputs, ss.noutputs
    if n == 0:
        empty = control.ss(np.zeros((0, 0)), np.zeros((0, m)), np.zeros((p, 0)), np.zeros((p, m)))
        return ss, empty, 0.0
    stable = lambda x, y: x < -STABILITY_MARGIN * (1.0 + math.hypot(x, y))  # noqa: E731
    T, Z, ns = la.schur(ss.A, output="real", sort=stable)
    Bt, Ct = Z.T @ ss.B, ss.C @ Z
    A11, A12, A22 = T[:ns, :ns], T[:ns, ns:], T[ns:, ns:]
    # T^-1 [[A11, A12], [0, A22]] T = diag(A11, A22) with T = [[I, X], [0, I]]
    X = la.solve_sylvester(A11, -A22, -A12) if 0 < ns < n else np.zeros((ns, n - ns))
    Gs = control.ss(A11, Bt[:ns] - X @ Bt[ns:], Ct[:, :ns], ss.D)
    Gu = control.ss(A22, Bt[ns:], Ct[:, :ns] @ X + Ct[:, ns:], np.zeros((p, m)))
    return Gs, Gu, float(la.norm(X, 2)) if X.size else 0.0


def _response(ss: control.StateSpace, s: np.ndarray) -> np.ndarray:
    """``C (sI - A)^-1 B + D`` at the complex points ``s``: shape (len(s), p, m)."""
    n = ss.nstates
    D = np.broadcast_to(ss.D.astype(complex), (s.size, *ss.D.shape))
    if n == 0:
        return D.copy()
    M = s[:, None, None] * np.eye(n)[None] - ss.A[None]
    with np.errstate(all="ignore"):
        X = np.linalg.solve(M, np.broadcast_to(ss.B.astype(complex), (s.size, *ss.B.shape)))
    return ss.C[None] @ X + D


def _same_unstable(Gu: control.StateSpace, Gru: control.StateSpace) -> bool:
    """True if the two unstable parts (strictly proper, poles in the closed
    right half-plane) have the same response at ``nu + nr + 2`` points of the
    open left half-plane: a rational difference of that degree vanishing there
    is zero."""
    if Gu.nstates == 0 and Gru.nstates == 0:
        return True
    ev = np.concatenate([la.eigvals(Gu.A), la.eigvals(Gru.A)])
    rho = max(1.0, float(np.max(np.abs(ev))))
    f = np.geomspace(0.3, 5.0, Gu.nstates + Gru.nstates + 2)
    s = rho * (-1.0 + 1j * f)
    a, b = _response(Gu, s), _response(Gru, s)
    diff = np.linalg.norm(a - b, axis=(1, 2))
    size = np.maximum(np.linalg.norm(a, axis=(1, 2)), np.linalg.norm(b, axis=(1, 2)))
    return bool(np.all(diff <= UNSTABLE_MATCH_RTOL * size))


def _grid(G: control.StateSpace, Gr: control.StateSpace) -> np.ndarray:
    ev = np.concatenate([la.eigvals(S.A) for S in (G, Gr) if S.nstates])
    mags = np.abs(ev[np.abs(ev) > 0]) if ev.size else np.zeros(0)
    mags = mags if mags.size else np.array([1.0])
    lo, hi = 0.01 * float(mags.min()), 100.0 * float(mags.max())
    num = int(GRID_PER_DECADE * max(np.log10(hi / lo), 1.0))
    return np.unique(np.concatenate([np.geomspace(lo, hi, num), mags]))


def _relative(G: control.StateSpace, Gr: control.StateSpace) -> tuple[float | None, str]:
    if G.ninputs != G.noutputs:
        return None, "relative error undefined: G is not square"
    z = _invariant_zeros(ssbal(G)) if G.nstates else np.array([])
    on_axis = z[np.abs(z.real) <= ZERO_AXIS_RTOL * (1.0 + np.abs(z))]
    if on_axis.size:
        return None, f"relative error undefined: G has zeros on the imaginary axis {on_axis}"
    w = _grid(G, Gr)
    Gw, Grw = _response(G, 1j * w), _response(Gr, 1j * w)
    finite = np.all(np.isfinite(Gw), axis=(1, 2)) & np.all(np.isfinite(Grw), axis=(1, 2))
    Gw, Ew = Gw[finite], Gw[finite] - Grw[finite]
    sv = np.linalg.svd(Gw, compute_uv=False)
    if not sv.size or np.any(sv[:, -1] * RELATIVE_COND_MAX <= sv[:, 0]):
        return None, "relative error undefined: G(jw) is singular on the grid"
    rel = float(np.max(np.linalg.svd(np.linalg.solve(Gw, Ew), compute_uv=False)[:, 0]))
    return rel, (
        f"relative error = max sigma_max(G^-1 (G - Gr)) on {w.size} frequencies "
        f"{w[0]:.3g}..{w[-1]:.3g} rad/s"
    )


def _sv(S: control.StateSpace, w: np.ndarray) -> np.ndarray:
    sv = np.linalg.svd(_response(S, 1j * w), compute_uv=False)[:, 0]
    return np.where(np.isfinite(sv), sv, 0.0)


def _peak(S: control.StateSpace, w: np.ndarray) -> float:
    return max(float(np.max(_sv(S, w), initial=0.0)), float(la.norm(S.D, 2)))


def _stable_norm(E: control.StateSpace, ref: float) -> tuple[float, list[str]]:
    """H-infinity norm of a stable error system, measured on a copy scaled to
    a unit grid peak (a tiny error would otherwise put the Hamiltonian
    bisection at gamma ~ 0, where it overflows). An error below
    :data:`ROUNDING_RTOL` times ``ref`` (the peak of ``G``) is rounding: the
    grid peak is returned."""
    w = _grid(E, E)
    peak = _peak(E, w)
    if E.nstates == 0 or peak <= ROUNDING_RTOL * ref:
        note = [] if E.nstates == 0 else ["error at the rounding level of G: the grid peak"]
        return peak, note
    h = 1.0 / math.sqrt(peak)  # unit peak: python-control's bisection tests |Re| <= 1e-8
    Es = ssbal(control.ss(E.A, E.B * h, E.C * h, E.D / peak))
    try:
        with np.errstate(all="ignore"):  # the bisection may probe gamma ~ 0
            return peak * _hinf(Es), []
    except (np.linalg.LinAlgError, ValueError) as exc:
        k = int(np.argmax(_sv(E, w)))
        res = opt.minimize_scalar(
            lambda lw: -_peak(E, np.array([math.exp(lw)])),
            bounds=(math.log(w[max(k - 1, 0)]), math.log(w[min(k + 1, w.size - 1)])),
            method="bounded",
        )
        return max(peak, -float(res.fun)), [
            f"hinf_norm failed ({exc}): ||G - Gr||inf is the refined peak on a grid"
        ]


def _measure(
    G: control.StateSpace, Gr: control.StateSpace
) -> tuple[float, float | None, list[str]]:
    """Measured ``||G - Gr||inf``, relative error and notes (module docstring)."""
    Gs, Gu, _ = _split(ssbal(G))
    Grs, Gru, _ = _split(ssbal(Gr))
    E = control.ss(
        la.block_diag(Gs.A, Grs.A),
        np.vstack([Gs.B, Grs.B]),
        np.hstack([Gs.C, -Grs.C]),
        Gs.D - Grs.D,
    )
    err, notes = _stable_norm(E, _peak(G, _grid(G, G)))
    if _same_unstable(Gu, Gru):
        if Gu.nstates or Gru.nstates:
            notes.append(
                f"the unstable parts ({Gu.nstates} and {Gru.nstates} states) are equal and "
                "cancel in G - Gr; ||G - Gr||inf measured on the stable difference"
            )
    else:
        notes.append(
            "the unstable parts of G and Gr differ, so ||G - Gr||inf is infinite: "
            "hinf_error is the error of the stable parts only"
        )
    rel, note = _relative(G, Gr)
    notes.append(note)
    return err, rel, notes


# ------------------------------------------------------ real-root replacement


def _invariant_zeros(ss: control.StateSpace) -> np.ndarray:
    """Finite generalised eigenvalues of the pencil ``([[A, B], [C, D]], diag(I, 0))``;
    the infinite ones come out as ``|alpha/beta| ~ 1/eps`` and are dropped."""
    n = ss.nstates
    M = np.block([[ss.A, ss.B], [ss.C, ss.D]])
    N = la.block_diag(np.eye(n), np.zeros_like(ss.D))
    alpha, beta = la.eig(M, N, right=False, homogeneous_eigvals=True)
    finite = np.abs(alpha) < ZERO_FINITE_MAX * max(1.0, la.norm(M, 1)) * np.abs(beta)
    return (alpha[finite] / beta[finite]).astype(complex)


def _siso_zpk(ss: control.StateSpace) -> tuple[float, np.ndarray, np.ndarray]:
    """Root-locus gain, zeros and poles of a minimal SISO realisation (gain
    from the response at a point away from every root)."""
    p = la.eigvals(ss.A) if ss.nstates else np.array([], dtype=complex)
    z = _invariant_zeros(ss) if ss.nstates else np.array([], dtype=complex)
    if p.size == 0:
        return float(ss.D[0, 0]), z, p
    roots = np.concatenate([z, p])
    mags = np.abs(roots[np.abs(roots) > 0])
    w0 = float(np.exp(np.mean(np.log(mags)))) if mags.size else 1.0
    cands = w0 * np.array([1.0, 1.37, 0.61, 2.9, 0.23]) * np.exp(1.1j)  # right half-plane
    s0 = max(cands, key=lambda c: float(np.min(np.abs(roots - c))) / abs(c))
    g = _response(ss, np.array([s0]))[0, 0, 0]
    return float((g * np.prod(s0 - p) / np.prod(s0 - z)).real), z, p


def _replace(
    roots: np.ndarray, form: str, field: str
) -> tuple[list[complex], list[float], list[float]]:
    """Real roots kept, the new real roots, and the natural frequencies replaced."""
    kept: list[complex] = []
    new: list[float] = []
    wn: list[float] = []
    for r in roots:
        if abs(r.imag) <= PAIR_IMAG_RTOL * abs(r):
            kept.append(complex(r.real))
        elif r.imag > 0:
            if r.real >= 0:
                raise InputError(
                    field, f"complex pair {r:.6g} is not in the open left half-plane: not replaced"
                )
            wn.append(abs(r))
            new += [-abs(r)] * (2 if form == "double" else 1)
    return kept, new, wn


def real_root_replacement(
    sys: control.LTI,
    *,
    which: Literal["both", "poles", "zeros"] = "both",
    form: Literal["single", "double"] = "single",
    keep: Literal["low", "high"] = "low",
) -> Reduction:
    """Replace complex pole/zero pairs by real roots at their natural frequency.

    The study's simplification (section 6.1.1): each factor
    ``s^2 + 2 zeta wn s + wn^2`` becomes

    * ``form="double"``: ``(s + wn)^2`` — same order; the DC factor ``wn^2`` and
      the leading coefficient are unchanged, so low- and high-frequency gains
      both stay;
    * ``form="single"``: one real root ``(s + wn)`` — the order drops by one a
      pair; ``keep="low"`` multiplies the gain by ``wn`` (zeros) or divides it
      by ``wn`` (poles) so the low-frequency gain (of ``s^k G`` at 0 when ``G``
      has ``k`` poles at the origin) stays; ``keep="high"`` keeps the
      root-locus gain (the high-frequency asymptote when as many zero as pole
      pairs are replaced).

    The chapter-6 print is reproduced by ``form="single", keep="low"``: from
    Gp(1) = 36832 (s+272.2)(s+0.4)(s²+220.8s+5.519·10⁴) / (s (s+750.6)(s+234.7)
    (s+44.71)(s+0.4015)(s²+289.8s+6.998·10⁴)) it gives 32709.1 (s+272.2)
    (s+234.93)(s+0.4) / (s (s+750.6)(s+264.54)(s+234.7)(s+44.71)(s+0.4015)):
    the printed Gp,app(1) = 32709 (s+272.2)(s+234.9)(s+0.4) / (...(s+264.5)...)
    to every printed digit (5 of the gain, 4 of each root). ``keep="high"``
    would keep 36832 and ``form="double"`` would keep 36832 with squared
    factors; neither matches the print.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Continuous-time SISO model; replaced pairs must lie in the open left
        half-plane.
    which : {"both", "poles", "zeros"}
        Which complex pairs to replace.
    form : {"single", "double"}
        One real root per pair (the print) or the real double root.
    keep : {"low", "high"}
        For ``form="single"``: which end of the frequency axis keeps its gain.

    Returns
    -------
    Reduction
        With ``bound = None`` (there is no a-priori bound) and the measured
        errors; ``order_before`` counts the minimal realisation of ``sys``.

    Examples
    --------
    >>> from flexjoint.lti import zpk, dcgain
    >>> G = zpk(5.0, [], [-1.0, -1.0 + 2.0j, -1.0 - 2.0j])  # wn = sqrt(5)
    >>> r = real_root_replacement(G)
    >>> r.order_before, r.order_after, round(dcgain(r.reduced), 12)
    (3, 2, 1.0)
    >>> sorted(np.round(r.reduced.poles().real, 6).tolist())
    [-2.236068, -1.0]
    """
    for name, value, allowed in (
        ("which", which, ("both", "poles", "zeros")),
        ("form", form, ("single", "double")),
        ("keep", keep, ("low", "high")),
    ):
        if value not in allowed:
            raise InputError(name, f"must be one of {allowed}, got {value!r}")
    G = _as_state_space("sys", sys)
    if G.ninputs != 1 or G.noutputs != 1:
        raise InputError("sys", "real_root_replacement needs a SISO system")
    Gm = minreal_ss(G)
    k, z, p = _siso_zpk(Gm)
    znew, pnew = list(z), list(p)
    wz: list[float] = []
    wp: list[float] = []
    if which in ("both", "zeros"):
        kept, new, wz = _replace(z, form, "sys")
        znew = kept + new
    if which in ("both", "poles"):
        kept, new, wp = _replace(p, form, "sys")
        pnew = kept + new
    if len(znew) > len(pnew):
        raise InputError("which", f"replacing only the {which} leaves an improper model")
    gain = k * float(np.prod(wz)) / float(np.prod(wp)) if form == "single" and keep == "low" else k
    Gr = zpk_ss(gain, znew, pnew)
    err, rel, notes = _measure(G, Gr)
    desc = "real double roots" if form == "double" else f"one real root, {keep}-frequency gain"
    notes.insert(
        0,
        f"pairs replaced: zeros at wn = {np.round(wz, 6).tolist()}, poles at wn = "
        f"{np.round(wp, 6).tolist()}; gain {k:.6g} -> {gain:.6g}",
    )
    return Reduction(
        original=G,
        reduced=Gr,
        method=f"real-root replacement ({desc})",
        order_before=Gm.nstates,
        order_after=Gr.nstates,
        hinf_error=err,
        relative_error=rel,
        bound=None,
        hankel_singular_values=(),
        notes=tuple(notes),
    )


# -------------------------------------------------------- balanced truncation


def _factor(M: np.ndarray) -> np.ndarray:
    """``L`` with ``M = L L^T`` for a symmetric positive semidefinite gramian:
    Cholesky, or ``V sqrt(max(lambda, 0))`` from ``eigh`` when it is singular."""
    M = 0.5 * (M + M.T)
    try:
        return la.cholesky(M, lower=True)
    except la.LinAlgError:
        lam, V = la.eigh(M)
        return V * np.sqrt(np.clip(lam, 0.0, None))[None, :]


def _hankel(Gs: control.StateSpace) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Hankel singular values and the SVD pieces of the square-root method."""
    A, B, C = Gs.A, Gs.B, Gs.C
    P = la.solve_continuous_lyapunov(A, -B @ B.T)
    Q = la.solve_continuous_lyapunov(A.T, -C.T @ C)
    Lc, Lo = _factor(P), _factor(Q)
    U, s, Vt = la.svd(Lo.T @ Lc)
    return s, U, Vt, np.stack([Lc, Lo])


def balanced_truncation(
    sys: control.LTI, order: int | None = None, *, tol: float | None = None
) -> Reduction:
    """Square-root balanced truncation with the unstable part kept exactly.

    ``G`` is balanced (:func:`flexjoint.lti.ssbal`; the plants span ten
    decades), split into ``Gs + Gu`` (ordered real Schur form and a Sylvester
    equation); ``Gu`` — the integrator of a position plant, any pole with
    real part ``>= -STABILITY_MARGIN (1 + |p|)`` — is kept as it is. Of ``Gs``
    the gramians come from ``scipy.linalg.solve_continuous_lyapunov``, their
    factors from Cholesky (``eigh`` with clipped eigenvalues when a gramian
    is only semidefinite), the Hankel singular values ``sigma_i`` from the
    SVD of ``Lo^T Lc``, and the projection keeps the ``r`` largest. The error
    satisfies ``sigma_(r+1) <= ||G - Gr||inf <= 2 sum_(i>r) sigma_i``; both
    the bound and the measured error are returned. (Truncation does not keep
    the relative degree, so the relative error of a fast-rolling-off plant
    grows at high frequency although the absolute error is small.)

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Continuous-time, SISO or MIMO, finite.
    order : int, optional
        States of ``Gr`` (the unstable ones included), in ``[n_unstable, n]``.
    tol : float, optional
        If ``order`` is not given: the smallest order whose bound is
        ``<= tol``. Give exactly one of ``order`` and ``tol``.

    Returns
    -------
    Reduction
        Hankel singular values of ``Gs``, ``bound = 2 sum`` of the truncated
        ones. Values below :data:`HSV_RANK_RTOL` times the largest are
        non-minimal states and are never kept (``notes`` says so).

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> G = zpk(100.0, [-3.0], [0.0, -1.0, -10.0, -30.0])   # an integrator
    >>> r = balanced_truncation(G, order=2)
    >>> [round(x, 4) for x in r.hankel_singular_values]
    [0.3894, 0.0112, 0.0006]
    >>> round(r.hankel_singular_values[1], 4), round(r.hinf_error, 4), round(r.bound, 4)
    (0.0112, 0.0211, 0.0237)
    >>> balanced_truncation(G, tol=0.05).order_after
    2
    """
    G = _as_state_space("sys", sys)
    n = G.nstates
    if (order is None) == (tol is None):
        raise InputError("order", "give exactly one of order and tol")
    Gs, Gu, xnorm = _split(ssbal(G) if n else G)
    ns, nu = Gs.nstates, Gu.nstates
    if order is not None:
        if isinstance(order, bool) or not isinstance(order, (int, np.integer)):
            raise InputError("order", f"must be an integer, got {order!r}")
        if not nu <= order <= n:
            raise InputError(
                "order", f"must lie in [{nu}, {n}] ({nu} unstable states kept), got {order}"
            )
    notes: list[str] = []
    if nu:
        notes.append(
            f"{nu} unstable state(s) kept exactly (stable/unstable split, ||X|| = {xnorm:.3g})"
        )
    Gs = ssbal(Gs) if ns else Gs
    s, U, Vt, (Lc, Lo) = _hankel(Gs) if ns else (np.zeros(0), None, None, (None, None))
    tail = np.concatenate([np.cumsum(s[::-1])[::-1], [0.0]])  # tail[r] = sum(s[r:])
    if order is None:
        tol = check_positive("tol", tol, allow_zero=True)
        rs = int(np.argmax(2.0 * tail <= tol))
    else:
        rs = int(order) - nu
    rank = int(np.sum(s > HSV_RANK_RTOL * s[0])) if s.size else 0
    if rs > rank:
        notes.append(
            f"only {rank} of the {ns} Hankel singular values exceed {HSV_RANK_RTOL:g} times "
            f"the largest: the other states are non-minimal and are removed"
        )
        rs = rank
    if rs == ns:
        Ar, Br, Cr = Gs.A, Gs.B, Gs.C
    else:  # rs = 0 leaves empty blocks, i.e. Gr = D on the stable side
        h = 1.0 / np.sqrt(s[:rs])
        Tr = (Lc @ Vt[:rs].T) * h[None, :]
        Tl = (U[:, :rs] * h[None, :]).T @ Lo.T
        Ar, Br, Cr = Tl @ Gs.A @ Tr, Tl @ Gs.B, Gs.C @ Tr
    Gr = control.ss(la.block_diag(Ar, Gu.A), np.vstack([Br, Gu.B]), np.hstack([Cr, Gu.C]), Gs.D)
    Gr = ssbal(Gr) if Gr.nstates else Gr
    err, rel, more = _measure(G, Gr)
    bound = 2.0 * float(tail[rs])
    return Reduction(
        original=G,
        reduced=Gr,
        method="balanced truncation",
        order_before=n,
        order_after=Gr.nstates,
        hinf_error=err,
        relative_error=rel,
        bound=bound,
        hankel_singular_values=tuple(float(x) for x in s),
        notes=tuple(notes + more),
    )
