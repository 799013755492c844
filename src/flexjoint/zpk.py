"""Zero-pole-gain models: the :class:`Zpk` type, its realisation and extraction.

One representation of a SISO transfer function by its roots is used across
the package,

    H(s) = gain · Π(s − zᵢ) / Π(s − pⱼ)

with ``gain`` the "root-locus" gain (ratio of leading coefficients), as the
study prints it:

* :class:`Zpk` — the value type (frozen; read-only root arrays);
* :func:`to_zpk` / :meth:`Zpk.from_lti` — roots of a python-control LTI object,
  from eigenvalues and invariant zeros of its state space (no polynomial);
* :meth:`Zpk.to_ss` — balanced cascade of first- and second-order sections
  (:func:`zpk_ss`), :meth:`Zpk.to_tf` — polynomial transfer function;
* :func:`zpk` — a convenience *constructor of python-control LTI objects*
  (returns a ``control.TransferFunction``, not a :class:`Zpk`).

The study's printed notation — factors, powers, printed digits — is
:class:`flexjoint.factored.Factored`, which converts to and from :class:`Zpk`.

:func:`ssbal` lives here because both the realisation and the root extraction
balance a state space; :mod:`flexjoint.lti` builds on this module and
re-exports everything in it, so ``flexjoint.lti.Zpk`` is the usual import.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np
import scipy.linalg as la

from .errors import InputError

__all__ = [
    "CANCEL_RTOL",
    "CONJUGATE_RTOL",
    "Zpk",
    "ssbal",
    "to_zpk",
    "zpk",
    "zpk_ss",
]

#: Pole-zero pairs closer than this (relative) are cancelled by :func:`to_zpk`.
CANCEL_RTOL = 1e-8
#: :class:`Zpk` validation: a root whose imaginary part exceeds ``CONJUGATE_RTOL``
#: times its modulus needs a partner within ``CONJUGATE_RTOL · |r|`` of its conjugate.
CONJUGATE_RTOL = 1e-9
#: :meth:`Zpk.canonical`: roots with ``|r| <= ORIGIN_TOL`` are put at the origin.
ORIGIN_TOL = 1e-14
#: :meth:`Zpk.canonical`: imaginary parts below ``REAL_TOL · |r|`` are set to zero.
REAL_TOL = 1e-9


# --------------------------------------------------------------------------- the Zpk type
def _roots(name: str, values: Any) -> np.ndarray:
    """Read-only 1-D complex copy of ``values``, finite, in conjugate pairs."""
    try:
        arr = np.array(values, dtype=complex)
    except (TypeError, ValueError):
        raise InputError(
            name, f"must be a 1-D sequence of complex numbers, got {values!r}"
        ) from None
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        raise InputError(name, f"must be a 1-D sequence of roots, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(name, f"must contain finite numbers only, got {arr.tolist()}")
    _check_conjugates(name, arr)
    arr.setflags(write=False)
    return arr


def _check_conjugates(name: str, arr: np.ndarray) -> None:
    cplx = np.abs(arr.imag) > CONJUGATE_RTOL * np.abs(arr)
    if not cplx.any():
        return
    upper = arr[cplx & (arr.imag > 0)]
    lower = np.conj(arr[cplx & (arr.imag < 0)])
    if upper.size == lower.size:
        # exact conjugates (LAPACK, closed-form roots) line up once both are sorted
        u = upper[np.lexsort((upper.imag, upper.real))]
        v = lower[np.lexsort((lower.imag, lower.real))]
        if np.all(np.abs(u - v) <= CONJUGATE_RTOL * np.abs(u)):
            return
        rest = list(v)  # otherwise: nearest-partner matching
        for r in u:
            d = np.abs(np.array(rest) - r)
            i = int(np.argmin(d))
            if d[i] > CONJUGATE_RTOL * abs(r):
                break
            rest.pop(i)
        else:
            return
    raise InputError(name, f"complex roots must come in conjugate pairs, got {arr.tolist()}")


def _fmt_roots(roots: np.ndarray) -> str:
    return (
        "["
        + ", ".join(repr(float(r.real)) if r.imag == 0 else repr(complex(r)) for r in roots)
        + "]"
    )


@dataclass(frozen=True, eq=False)
class Zpk:
    """SISO transfer function as gain, zeros and poles.

    ``H(s) = gain · Π(s − z) / Π(s − p)``; improper models (more zeros than
    poles, e.g. the study's verification weights) are allowed, but have no
    state-space realisation (:meth:`to_ss` raises).

    Parameters
    ----------
    gain : float
        Root-locus gain (ratio of leading coefficients); finite.
    zeros, poles : sequence of complex
        Roots, finite, complex ones in conjugate pairs (see
        :data:`CONJUGATE_RTOL`). Stored as read-only complex arrays in the
        order given: :func:`to_zpk` keeps LAPACK's order, :meth:`canonical`
        sorts.

    Notes
    -----
    Equality is exact and order-sensitive: two values are equal when the gains
    are equal and the root arrays are equal element for element, in stored
    order (``-0.0 == 0.0``). Compare ``a.canonical() == b.canonical()`` to
    ignore the order, and use tolerances for computed models. Equal values
    hash equally.

    Raises
    ------
    InputError
        Naming ``gain``, ``zeros`` or ``poles``: not finite, not 1-D, or a
        complex root without its conjugate.

    Examples
    --------
    >>> K = Zpk(2.0, [-1.0], [0.0, -10.0])
    >>> K
    Zpk(gain=2.0, zeros=[-1.0], poles=[0.0, -10.0])
    >>> K.describe()
    '2 (s+1) / (s (s+10))'
    >>> bool(abs(K(1j) - complex(K.to_ss()(1j).item())) < 1e-12)
    True
    >>> Zpk(1.0, [1j], [])
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: zeros: complex roots must come in conjugate pairs, got [1j]
    """

    gain: float
    zeros: np.ndarray
    poles: np.ndarray

    def __post_init__(self) -> None:
        g = self.gain
        if isinstance(g, (bool, str, bytes)):
            raise InputError("gain", f"must be a finite real number, got {g!r}")
        try:
            g = float(g)
        except (TypeError, ValueError):
            raise InputError("gain", f"must be a finite real number, got {self.gain!r}") from None
        if not np.isfinite(g):
            raise InputError("gain", f"must be finite, got {g!r}")
        object.__setattr__(self, "gain", g)
        object.__setattr__(self, "zeros", _roots("zeros", self.zeros))
        object.__setattr__(self, "poles", _roots("poles", self.poles))

    # -- value semantics
    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Zpk):
            return NotImplemented
        return (
            self.gain == other.gain
            and np.array_equal(self.zeros, other.zeros)
            and np.array_equal(self.poles, other.poles)
        )

    def __hash__(self) -> int:
        return hash((self.gain, tuple(self.zeros.tolist()), tuple(self.poles.tolist())))

    def __repr__(self) -> str:
        return (
            f"Zpk(gain={self.gain!r}, zeros={_fmt_roots(self.zeros)}, "
            f"poles={_fmt_roots(self.poles)})"
        )

    # -- conversions
    @classmethod
    def from_lti(cls, sys: control.LTI | Zpk, cancel_rtol: float = CANCEL_RTOL) -> Zpk:
        """Roots of a SISO LTI object (:func:`to_zpk`); a :class:`Zpk` passes through.

        Parameters
        ----------
        sys : control.LTI or Zpk
        cancel_rtol : float
            Passed to :func:`to_zpk`.

        Returns
        -------
        Zpk

        Examples
        --------
        >>> Zpk.from_lti(zpk(3.0, [-2.0], [-1.0]))
        Zpk(gain=3.0, zeros=[-2.0], poles=[-1.0])
        """
        if isinstance(sys, Zpk):
            return sys
        if not isinstance(sys, control.LTI):
            raise InputError(
                "sys", f"must be a Zpk or a python-control LTI, got {type(sys).__name__}"
            )
        return to_zpk(sys, cancel_rtol)

    def to_tf(self) -> control.TransferFunction:
        """Polynomial transfer function (:func:`zpk`; for display and evaluation).

        Returns
        -------
        control.TransferFunction

        Examples
        --------
        >>> Zpk(2.0, [], [-1.0]).to_tf().num[0][0].tolist()
        [2.0]
        """
        return zpk(self.gain, self.zeros, self.poles)

    def to_ss(self) -> control.StateSpace:
        """Balanced cascade of first/second-order sections (:func:`zpk_ss`).

        Returns
        -------
        control.StateSpace

        Raises
        ------
        InputError
            ``zeros``: the model is improper.

        Examples
        --------
        >>> Zpk(2.0, [-1.0], [-3.0, -4.0]).to_ss().nstates
        2
        """
        return zpk_ss(self.gain, self.zeros, self.poles)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready record: gain and roots as ``[re, im]`` pairs, sorted (``np.sort_complex``).

        Returns
        -------
        dict

        Examples
        --------
        >>> Zpk(2.0, [-1.0], [-3.0, -2.0]).to_dict()
        {'gain': 2.0, 'zeros': [[-1.0, 0.0]], 'poles': [[-3.0, 0.0], [-2.0, 0.0]]}
        """
        return {
            "gain": float(self.gain),
            "zeros": [[float(r.real), float(r.imag)] for r in np.sort_complex(self.zeros)],
            "poles": [[float(r.real), float(r.imag)] for r in np.sort_complex(self.poles)],
        }

    @classmethod
    def from_dict(cls, rec: Mapping[str, Any], field: str = "zpk") -> Zpk:
        """Inverse of :meth:`to_dict`; a malformed record raises ``InputError(field)``.

        Parameters
        ----------
        rec : mapping
            ``{"gain": g, "zeros": [[re, im], ...], "poles": [[re, im], ...]}``.
        field : str
            Name reported in errors.

        Returns
        -------
        Zpk

        Examples
        --------
        >>> K = Zpk(2.0, [-1.0 + 2.0j, -1.0 - 2.0j], [0.0, -3.0, -4.0])
        >>> Zpk.from_dict(K.to_dict()).canonical() == K.canonical()
        True
        """
        try:
            gain = rec["gain"]
            zeros = [complex(a, b) for a, b in rec["zeros"]]
            poles = [complex(a, b) for a, b in rec["poles"]]
        except (KeyError, TypeError, ValueError):
            raise InputError(
                field, "must be a record {gain, zeros: [[re, im], ...], poles: [[re, im], ...]}"
            ) from None
        return cls(gain, zeros, poles)

    def canonical(self) -> Zpk:
        """Roots snapped and sorted: ``|r| <= ORIGIN_TOL`` to 0, imaginary parts
        below ``REAL_TOL · |r|`` to 0, then sorted by modulus (then imaginary part).

        The form the post-processing steps (:mod:`flexjoint.synthesis.simplify`)
        work on: the first pole is the slowest. Returns ``self`` if already canonical.

        Returns
        -------
        Zpk

        Examples
        --------
        >>> Zpk(1.0, [], [-10.0, -1.0 + 1e-12j, -1.0 - 1e-12j]).canonical()
        Zpk(gain=1.0, zeros=[], poles=[-1.0, -1.0, -10.0])
        """
        z, p = _canonical_roots(self.zeros), _canonical_roots(self.poles)
        if z.tobytes() == self.zeros.tobytes() and p.tobytes() == self.poles.tobytes():
            return self
        return Zpk(self.gain, z, p)

    # -- evaluation and display
    @property
    def relative_degree(self) -> int:
        """Number of poles minus number of zeros (negative: improper).

        Examples
        --------
        >>> Zpk(1.0, [-1.0, -2.0], [-3.0]).relative_degree
        -1
        """
        return int(self.poles.size - self.zeros.size)

    def __call__(self, s: complex | np.ndarray) -> complex | np.ndarray:
        """Evaluate at the complex frequency ``s`` (scalar or array), factor by factor.

        Parameters
        ----------
        s : complex or array of complex

        Returns
        -------
        complex or numpy.ndarray
            ``gain · Π(s − z) / Π(s − p)``, of the shape of ``s``.

        Examples
        --------
        >>> K = Zpk(2.0, [], [-1.0])
        >>> K(0.0), K(np.array([1j, 1.0])).round(3).tolist()
        ((2+0j), [(1-1j), (1+0j)])
        """
        x = np.asarray(s, dtype=complex)
        d = x[..., None]
        out = self.gain * np.prod(d - self.zeros, axis=-1) / np.prod(d - self.poles, axis=-1)
        return complex(out) if x.ndim == 0 else out

    def describe(self) -> str:
        """Short factored text such as ``134.22 (s+0.8279) / (s (s+800))`` (4-5 digits).

        For the study's notation with printed digits use
        :func:`flexjoint.factored.factored_from_zpk`.

        Returns
        -------
        str

        Examples
        --------
        >>> Zpk(134.22, [-0.8279], [0.0, -800.0]).describe()
        '134.22 (s+0.8279) / (s (s+800))'
        """

        def factors(roots: np.ndarray) -> str:
            parts, seen = [], set()
            for r in roots:
                if r == 0:
                    parts.append("s")
                elif r.imag == 0:
                    parts.append(f"(s{-r.real:+.4g})")
                elif r.imag > 0 and r not in seen:
                    seen.add(r)
                    parts.append(f"(s^2{-2 * r.real:+.4g}s{abs(r) ** 2:+.4g})")
            return " ".join(parts) or "1"

        return f"{self.gain:.5g} {factors(self.zeros)} / ({factors(self.poles)})"


def _canonical_roots(roots: np.ndarray) -> np.ndarray:
    out = []
    for r in roots:
        if abs(r) <= ORIGIN_TOL:
            out.append(0j)
        elif abs(r.imag) <= REAL_TOL * abs(r):
            out.append(complex(r.real, 0.0))
        else:
            out.append(complex(r))
    return np.array(sorted(out, key=lambda x: (abs(x), x.imag)), dtype=complex)


# --------------------------------------------------------------------------- constructors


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

    A convenience constructor of python-control LTI objects (it returns a
    ``control.TransferFunction``, not a :class:`Zpk`); ``Zpk(gain, zeros,
    poles).to_tf()`` gives the same polynomials.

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


def to_zpk(sys: control.LTI, cancel_rtol: float = CANCEL_RTOL) -> Zpk:
    """Gain, zeros and poles of a SISO system, as a :class:`Zpk`.

    For a state-space model the poles are the eigenvalues of ``A`` and the zeros
    the invariant zeros of the system matrix, so no polynomial is ever formed;
    uncontrollable or unobservable modes appear in both lists and pairs closer
    than ``cancel_rtol * (1 + |p|)`` are cancelled (``cancel_rtol=0`` keeps them).
    Transfer functions give the roots of their polynomials. The roots keep the
    order in which LAPACK returns them (see :meth:`Zpk.canonical`).

    Parameters
    ----------
    sys : control.LTI
        SISO model (continuous or discrete time).
    cancel_rtol : float
        Relative distance below which a pole and a zero cancel; 0 keeps all.

    Returns
    -------
    Zpk

    Examples
    --------
    >>> K = to_zpk(zpk(3.0, [-2.0], [-1.0, -5.0]))
    >>> round(K.gain, 12), K.zeros.real.tolist(), sorted(K.poles.real.tolist())
    (3.0, [-2.0], [-5.0, -1.0])
    """
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise InputError("sys", "to_zpk needs a SISO system")
    if isinstance(sys, control.TransferFunction):
        num = np.trim_zeros(np.atleast_1d(np.squeeze(sys.num[0][0])), "f")
        den = np.trim_zeros(np.atleast_1d(np.squeeze(sys.den[0][0])), "f")
        if num.size == 0:
            return Zpk(0.0, np.array([], dtype=complex), np.roots(den).astype(complex))
        k, z, p = (
            float(num[0] / den[0]),
            np.roots(num).astype(complex),
            np.roots(den).astype(complex),
        )
    else:
        ss = control.ss(sys)
        if ss.nstates == 0:
            return Zpk(float(ss.D[0, 0]), np.array([], dtype=complex), np.array([], dtype=complex))
        ss = ssbal(ss)
        p = la.eigvals(ss.A).astype(complex)
        z = _invariant_zeros(ss).astype(complex)
        k = _zpk_gain(ss, z, p)
    if cancel_rtol > 0:
        z, p = _cancel(z, p, cancel_rtol)
    return Zpk(k, z, p)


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
    z = (alpha[finite] / beta[finite]).astype(complex)
    # A relative degree r leaves an r-fold infinite eigenvalue of the pencil, which
    # round-off splits into a ring of spurious large "finite" zeros (radius ~ eps^(-1/r)):
    # a strictly proper SISO system has at most n - r finite zeros; drop the largest extras.
    if ss.ninputs == 1 and ss.noutputs == 1 and ss.D[0, 0] == 0.0:
        r = _relative_degree(ss)
        if z.size > n - r:
            z = z[np.argsort(np.abs(z))][: n - r]
    return z


#: A Markov parameter ``C A^k B`` counts as zero below this fraction of ``|C| |A^k B|``
#: (structural zeros are exactly 0 or at round-off, 1e-16; a stiff loop's first
#: non-zero one was 2.6e-5 of that product in the case that motivated this bound).
MARKOV_ZERO_RTOL = 1e-10


def _relative_degree(ss: control.StateSpace) -> int:
    """Relative degree of a strictly proper SISO state space, from Markov parameters."""
    n = ss.nstates
    C = np.asarray(ss.C, dtype=float)
    v = np.asarray(ss.B, dtype=float)
    for k in range(n):
        m = float((C @ v)[0, 0])
        if abs(m) > MARKOV_ZERO_RTOL * la.norm(C) * la.norm(v):
            return k + 1
        v = ss.A @ v
        nv = la.norm(v)
        if nv == 0.0:
            break
        v = v / nv  # keep the direction only (the test is relative)
    return n


def zpk_ss(gain: float, zeros: Sequence[complex], poles: Sequence[complex]) -> control.StateSpace:
    """Balanced state-space realisation of a proper zpk model, built as a
    series of first- and second-order sections (no polynomial expansion).

    Parameters
    ----------
    gain : float
        The zpk gain ``k`` of ``k * prod(s - z) / prod(s - p)`` (not the DC gain).
    zeros, poles : sequence of complex
        Zeros and poles in rad/s; complex ones must come in conjugate pairs, and
        there must be no more zeros than poles.

    Returns
    -------
    control.StateSpace
        A balanced realisation with ``len(poles)`` states.

    Examples
    --------
    >>> G = zpk_ss(2e6, [-1.0], [-3.0, -1e6])
    >>> G.nstates, round(float(control.dcgain(G)), 9)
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


# --------------------------------------------------------------------------- balancing
def ssbal(sys: control.StateSpace) -> control.StateSpace:
    """Diagonally rescale the states so that rows and columns of the system
    matrix ``[[A, B], [C, D]]`` have comparable norms (LAPACK ``gebal``).

    This is a similarity transformation: poles, zeros and the frequency
    response are unchanged; only the conditioning of the realisation improves.

    Parameters
    ----------
    sys : control.StateSpace
        The model to rescale (any number of inputs and outputs).

    Returns
    -------
    control.StateSpace
        The rescaled model; ``sys`` itself when it has no states.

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
