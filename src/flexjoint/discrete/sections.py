"""Second-order sections of a discrete SISO controller and their reference filter.

* :class:`SOS` — real sections ``[b0, b1, b2, 1, a1, a2]`` and the sample period;
* :func:`to_sos` — the sections of a discrete model, from its poles, zeros and
  gain, with a stated pairing and ordering, verified against the model;
* :func:`sos_filter` — the reference difference equation (direct form II
  transposed, float64), the exact recursion the C header implements
  (:mod:`flexjoint.discrete.cheader`).

Section format: one row ``[b0, b1, b2, 1, a1, a2]`` per section (SciPy's
``sos`` layout), ``H_i(z) = (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2)``,
cascaded in row order. Difference equation of one section (input ``x``,
output ``y``, state ``w1, w2``)::

    y  = b0 x + w1
    w1 = b1 x - a1 y + w2
    w2 = b2 x - a2 y
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np

from ..errors import InputError, VerificationError
from ..lti import frequency_response, to_zpk

__all__ = ["INTEGRATOR_TOL", "SOS", "SOS_VERIFY_RTOL", "sos_filter", "to_sos"]

#: Discrete poles within this distance of ``z = 1`` are set to exactly 1.
INTEGRATOR_TOL = 1e-12
#: Relative tolerance of the SOS-vs-model frequency-response self-check.
SOS_VERIFY_RTOL = 1e-6
_PAIRING = (
    "poles within INTEGRATOR_TOL of z = 1 are set to exactly 1 (integrators); "
    "each complex-conjugate pole pair forms one section; real poles are sorted in "
    "descending order, the largest one forms a first-order section when their number "
    "is odd, and the rest are paired outermost-in (largest with smallest) so that the "
    "two roots of a quadratic are far apart; zeros are grouped the same way; each zero "
    "pair goes to the nearest free two-pole section, a single zero to the nearest "
    "section with room; sections are ordered by increasing pole radius (the poles "
    "closest to the unit circle last); numerators are monic times |k|^(1/n), the sign "
    "of k on the first section"
)


@dataclass(frozen=True)
class SOS:
    """Second-order sections of a discrete SISO filter.

    Parameters
    ----------
    sections : numpy.ndarray
        ``(n, 6)`` rows ``[b0, b1, b2, 1, a1, a2]``, real and finite.
    dt : float
        Sample period (s).
    pairing : str
        How roots were grouped and sections ordered.

    Examples
    --------
    >>> s = SOS(np.array([[0.5, 0.5, 0.0, 1.0, -0.5, 0.0]]), dt=0.01)
    >>> s.n_sections, s.fs
    (1, 100.0)
    """

    sections: np.ndarray
    dt: float
    pairing: str = field(default="given", repr=False)

    def __post_init__(self) -> None:
        arr = np.array(self.sections, dtype=float, copy=True)
        if arr.ndim != 2 or arr.shape[1] != 6 or arr.shape[0] < 1:
            raise InputError("sections", f"must have shape (n >= 1, 6), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise InputError("sections", "must contain finite numbers only")
        if not np.all(arr[:, 3] == 1.0):
            raise InputError("sections", "a0 (column 3) must be exactly 1 in every section")
        dt = float(self.dt)
        if not (math.isfinite(dt) and dt > 0):
            raise InputError("dt", f"must be finite and > 0, got {self.dt!r}")
        arr.setflags(write=False)
        object.__setattr__(self, "sections", arr)
        object.__setattr__(self, "dt", dt)

    @property
    def n_sections(self) -> int:
        """Number of sections."""
        return int(self.sections.shape[0])

    @property
    def fs(self) -> float:
        """Sample rate (Hz)."""
        return 1.0 / self.dt

    def frequency_response(self, omega: np.ndarray) -> np.ndarray:
        """Complex response at ``exp(j omega dt)`` (omega in rad/s)."""
        zi = np.exp(-1j * np.asarray(omega, dtype=float) * self.dt)
        h = np.ones(zi.shape, dtype=complex)
        for b0, b1, b2, _a0, a1, a2 in self.sections:
            h *= (b0 + b1 * zi + b2 * zi**2) / (1.0 + a1 * zi + a2 * zi**2)
        return h


# --------------------------------------------------------------------------- pairing
def _split(roots: np.ndarray) -> tuple[list[complex], list[float]]:
    """Complex roots (one per conjugate pair, imag > 0) and real roots."""
    tol = 1e-9
    cplx_pos = [r for r in roots if r.imag > tol * (1 + abs(r))]
    cplx_neg = [r for r in roots if r.imag < -tol * (1 + abs(r))]
    real = [float(r.real) for r in roots if abs(r.imag) <= tol * (1 + abs(r))]
    if len(cplx_pos) != len(cplx_neg):
        raise InputError("Kd", "complex roots must come in conjugate pairs")
    left = list(cplx_neg)
    for r in cplx_pos:
        d = [abs(r - np.conj(q)) for q in left]
        i = int(np.argmin(d))
        if d[i] > 1e-6 * (1 + abs(r)):
            raise InputError("Kd", f"complex root {r} has no conjugate partner")
        left.pop(i)
    return [complex(r.real, r.imag) for r in cplx_pos], real


def _groups(roots: np.ndarray) -> list[tuple[complex, ...]]:
    cplx, real = _split(roots)
    out: list[tuple[complex, ...]] = [(r, r.conjugate()) for r in cplx]
    real = sorted(real, reverse=True)
    if len(real) % 2:
        out.append((complex(real.pop(0)),))
    while real:
        out.append((complex(real.pop(0)), complex(real.pop(-1))))
    return out


def _poly(group: tuple[complex, ...]) -> np.ndarray:
    """Monic real polynomial of the roots, highest power first."""
    if len(group) == 2 and group[0].imag != 0:
        r = group[0]
        return np.array([1.0, -2.0 * r.real, r.real**2 + r.imag**2])
    if len(group) == 2:
        a, b = group[0].real, group[1].real
        return np.array([1.0, -(a + b), a * b])
    if len(group) == 1:
        return np.array([1.0, -group[0].real])
    return np.array([1.0])


def _dist(g: tuple[complex, ...], h: tuple[complex, ...]) -> float:
    return min(abs(a - b) for a in g for b in h)


def _sections(k: float, z: np.ndarray, p: np.ndarray) -> np.ndarray:
    p = np.where(np.abs(p - 1.0) <= INTEGRATOR_TOL, 1.0 + 0j, p)
    pg = _groups(p) or [()]
    zg = _groups(z)
    assigned: list[list[tuple[complex, ...]]] = [[] for _ in pg]
    for g in sorted((g for g in zg if len(g) == 2), key=lambda g: -abs(g[0])):
        free = [i for i, s in enumerate(pg) if len(s) == 2 and not assigned[i]]
        i = min(free, key=lambda i: _dist(g, pg[i]))
        assigned[i].append(g)
    for g in (g for g in zg if len(g) == 1):
        room = [i for i, s in enumerate(pg) if sum(map(len, assigned[i])) < len(s)]
        i = min(room, key=lambda i: _dist(g, pg[i]))
        assigned[i].append(g)
    order = sorted(range(len(pg)), key=lambda i: max((abs(r) for r in pg[i]), default=0.0))
    n = len(pg)
    scale = abs(k) ** (1.0 / n)
    rows = []
    for j, i in enumerate(order):
        den = _poly(pg[i])
        num = np.array([1.0])
        for g in assigned[i]:
            num = np.convolve(num, _poly(g))
        b = np.zeros(3)
        b[len(den) - len(num) : len(den)] = num  # z^-1 form: delay by the degree gap
        a = np.zeros(3)
        a[: len(den)] = den
        b = b * scale * (math.copysign(1.0, k) if j == 0 else 1.0)
        rows.append([b[0], b[1], b[2], 1.0, a[1], a[2]])
    return np.array(rows, dtype=float)


def to_sos(Kd: control.LTI) -> SOS:
    """Real second-order sections of a discrete SISO model.

    Poles, zeros and gain come from :func:`flexjoint.lti.to_zpk` (eigenvalues
    and invariant zeros of the realisation; no pair is cancelled). Pairing
    and ordering:

    * poles within :data:`INTEGRATOR_TOL` of ``z = 1`` are set to exactly 1, so
      an integrator stays an integrator (``a1 = -1`` in its own section or
      ``1 + a1 + a2 = 0`` exactly in a pair);
    * each complex-conjugate pair forms one section with real coefficients
      ``[1, -2 Re p, |p|^2]``;
    * real poles are sorted in descending order; when their number is odd the
      largest forms a first-order section; the rest are paired outermost-in
      (largest with smallest), which keeps the two roots of each quadratic
      far apart (close real roots in one quadratic are ill-conditioned);
    * zeros are grouped the same way; every zero pair goes to the nearest free
      two-pole section, a single zero to the nearest section with room;
      sections with fewer zeros than poles get leading ``b`` zeros (delays);
    * sections are ordered by increasing pole radius (poles closest to the
      unit circle last, as in SciPy's ``zpk2sos``);
    * numerators are monic times ``|k|^(1/n)``, the sign of ``k`` on the first.

    The result is verified: its frequency response must match ``Kd``'s to
    :data:`SOS_VERIFY_RTOL` (relative to the peak) on a grid up to Nyquist.

    Parameters
    ----------
    Kd : control.LTI
        A proper discrete-time SISO model (``dt > 0``).

    Returns
    -------
    SOS
        The sections ``[b0, b1, b2, 1, a1, a2]`` per row and the sample time.

    Raises
    ------
    InputError
        ``Kd`` not a discrete SISO LTI model, improper, or with unpaired
        complex roots.
    VerificationError
        The sections do not reproduce ``Kd``.

    Examples
    --------
    >>> Kd = control.ss([[0.5]], [[1.0]], [[0.25]], [[1.0]], 0.01)  # (z - 0.25)/(z - 0.5)
    >>> to_sos(Kd).sections.round(12).tolist()
    [[1.0, -0.25, 0.0, 1.0, -0.5, 0.0]]
    """
    if not isinstance(Kd, control.LTI) or not Kd.isdtime(strict=True):
        raise InputError("Kd", "must be a discrete-time python-control LTI model (dt > 0)")
    if Kd.ninputs != 1 or Kd.noutputs != 1:
        raise InputError("Kd", "must be SISO")
    Kz = to_zpk(Kd, cancel_rtol=0.0)
    k, z, p = Kz.gain, Kz.zeros, Kz.poles
    if len(z) > len(p):
        raise InputError("Kd", f"is improper: {len(z)} zeros > {len(p)} poles")
    if not (np.isfinite(k) and np.all(np.isfinite(z)) and np.all(np.isfinite(p))):
        raise InputError("Kd", "has non-finite poles, zeros or gain")
    sos = SOS(_sections(float(k), z, p), float(Kd.dt), pairing=_PAIRING)
    w = np.linspace(0.0, math.pi / sos.dt, 257)[1:-1]
    ref = frequency_response(Kd, w)
    got = sos.frequency_response(w)
    err = float(np.max(np.abs(got - ref)) / max(float(np.max(np.abs(ref))), 1e-300))
    if not err <= SOS_VERIFY_RTOL:
        raise VerificationError(
            f"second-order sections do not reproduce the model: relative difference {err:.3g}"
        )
    return sos


# --------------------------------------------------------------------------- filter
def _as_sections(sos: SOS | np.ndarray) -> np.ndarray:
    return sos.sections if isinstance(sos, SOS) else SOS(np.asarray(sos), 1.0).sections


def sos_filter(sos: SOS | np.ndarray, u: np.ndarray) -> np.ndarray:
    """Reference difference equation: the cascade in direct form II
    transposed, float64, zero initial state.

    Evaluates, per sample and section in order, ``y = b0 x + w1;
    w1 = b1 x - a1 y + w2; w2 = b2 x - a2 y`` with IEEE double arithmetic
    in exactly this operation order (the order of the exported C code).

    Parameters
    ----------
    sos : SOS or numpy.ndarray
        The sections, an :class:`SOS` or an ``(n, 6)`` array of rows
        ``[b0, b1, b2, a0, a1, a2]`` with ``a0 = 1``.
    u : array_like
        Input samples (finite).

    Returns
    -------
    numpy.ndarray
        Output samples, same length as ``u``.

    Examples
    --------
    >>> sos_filter(np.array([[1.0, 0.0, 0.0, 1.0, -0.5, 0.0]]), [1.0, 0.0, 0.0]).tolist()
    [1.0, 0.5, 0.25]
    """
    sec = [tuple(float(c) for c in row) for row in _as_sections(sos)]
    x_in = np.asarray(u, dtype=float).reshape(-1)
    if not np.all(np.isfinite(x_in)):
        raise InputError("u", "must contain finite numbers only")
    w1 = [0.0] * len(sec)
    w2 = [0.0] * len(sec)
    out = np.empty(x_in.size)
    for n, xn in enumerate(x_in.tolist()):
        x = xn
        for i, (b0, b1, b2, _a0, a1, a2) in enumerate(sec):
            y = b0 * x + w1[i]
            w1[i] = b1 * x - a1 * y + w2[i]
            w2[i] = b2 * x - a2 * y
            x = y
        out[n] = x
    return out
