"""Constant-|T| and constant-|S| loci in the Nichols plane (pure computation).

The Nichols plane has the open-loop phase ``phi`` (degrees) on the x axis and the
open-loop gain ``20 log10 r`` (dB) on the y axis, where ``L = r exp(j phi)``.
With ``|1 + L|^2 = 1 + r^2 + 2 r cos(phi)`` the two closed-loop magnitudes are

* complementary sensitivity ``T = L / (1 + L)``: ``|T| = M`` if and only if
  ``(1 - M^2) r^2 - 2 M^2 cos(phi) r - M^2 = 0``;
* sensitivity ``S = 1 / (1 + L)``: ``|S| = M`` if and only if
  ``r^2 + 2 cos(phi) r + (1 - 1/M^2) = 0``.

Each is a quadratic in ``r``; only real, strictly positive roots are points of
the locus. Cases:

* ``|T| = M``, ``M < 1``: one positive root for every phase (an open curve).
* ``|T| = 1``: the quadratic degenerates to ``r = -1 / (2 cos phi)`` (the line
  ``Re L = -1/2`` of the Nyquist plane), defined where ``cos phi < 0``.
* ``|T| = M``, ``M > 1``: two positive roots where
  ``cos phi <= -sqrt(1 - 1/M^2)``, a closed curve around the critical point.
* ``|S| = M``, ``M < 1``: one positive root for every phase.
* ``|S| = 1``: ``r = -2 cos phi`` where ``cos phi < 0`` (the other root is 0).
* ``|S| = M``, ``M > 1``: two positive roots where ``cos phi <= -sqrt(1 - 1/M^2)``.

The closed curves (``M > 1``) are the images of the Nyquist-plane M-circles
(``|T| = M``: centre ``-M^2/(M^2 - 1)``, radius ``M/(M^2 - 1)``; ``|S| = M``:
centre ``-1``, radius ``1/M``), which :func:`t_locus_curve` and
:func:`s_locus_curve` parametrise directly so the curve is closed exactly.

No plotting library is imported here; :mod:`flexjoint.plots.nichols` draws the
curves.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..errors import InputError, check_positive

__all__ = [
    "LocusBranches",
    "gain_db",
    "s_locus",
    "s_locus_curve",
    "t_locus",
    "t_locus_curve",
]

#: Number of points of a locus curve unless the caller asks otherwise.
DEFAULT_POINTS = 721


class LocusBranches(NamedTuple):
    """The two solution branches of a locus at given phases, in dB.

    ``upper`` holds the larger positive root (the only one where there is just
    one), ``lower`` the smaller; NaN where the branch has no real positive
    solution.
    """

    upper: np.ndarray
    lower: np.ndarray


def gain_db(x: np.ndarray | float) -> np.ndarray:
    """Magnitude in dB, ``20 log10 |x|`` (``-inf`` for 0).

    Parameters
    ----------
    x : array_like or complex
        Values whose magnitude is taken (real or complex).

    Returns
    -------
    numpy.ndarray
        ``20 log10 |x|`` in dB, same shape as ``x``.

    Examples
    --------
    >>> float(gain_db(10.0))
    20.0
    """
    with np.errstate(divide="ignore"):
        return 20.0 * np.log10(np.abs(np.asarray(x, dtype=complex)))


def _phase_array(phase_deg: np.ndarray | float) -> np.ndarray:
    phi = np.asarray(phase_deg, dtype=float)
    if not np.all(np.isfinite(phi)):
        raise InputError("phase_deg", "must contain finite numbers only (degrees)")
    return phi


def _positive_roots(a: float, b: np.ndarray, c: float) -> LocusBranches:
    """Positive real roots of ``a r^2 + b r + c = 0`` (``b`` varies), stably.

    Uses ``q = -(b + sign(b) sqrt(disc)) / 2``, roots ``q/a`` and ``c/q``, which
    avoids cancellation; ``a == 0`` reduces to the linear root ``-c/b``.
    """
    b = np.asarray(b, dtype=float)
    nan = np.full(b.shape, np.nan)
    if a == 0.0:
        with np.errstate(divide="ignore", invalid="ignore"):
            r = -c / b
        r = np.where(np.isfinite(r) & (r > 0), r, np.nan)
        return LocusBranches(r, nan.copy())
    disc = b * b - 4.0 * a * c
    ok = disc >= 0.0
    sq = np.sqrt(np.where(ok, disc, 0.0))
    sign = np.where(b >= 0.0, 1.0, -1.0)
    q = -0.5 * (b + sign * sq)
    with np.errstate(divide="ignore", invalid="ignore"):
        r1 = q / a
        r2 = np.where(q != 0.0, c / q, np.nan)
    r1 = np.where(ok & np.isfinite(r1) & (r1 > 0), r1, np.nan)
    r2 = np.where(ok & np.isfinite(r2) & (r2 > 0), r2, np.nan)
    upper = np.fmax(r1, r2)
    lower = np.where(np.isnan(r1) | np.isnan(r2), np.nan, np.fmin(r1, r2))
    return LocusBranches(upper, lower)


def _to_db(br: LocusBranches) -> LocusBranches:
    return LocusBranches(20.0 * np.log10(br.upper), 20.0 * np.log10(br.lower))


def t_locus(M: float, phase_deg: np.ndarray | float) -> LocusBranches:
    """Open-loop gains (dB) on the locus ``|L/(1+L)| = M`` at the given phases.

    Parameters
    ----------
    M : float
        Peak value of ``|T|``, linear, > 0.
    phase_deg : array_like
        Open-loop phases in degrees (any range; the locus is 360°-periodic).

    Returns
    -------
    LocusBranches
        ``upper`` and ``lower`` gain arrays in dB, NaN where no solution.

    Examples
    --------
    >>> br = t_locus(2.0, [-180.0])
    >>> [round(float(g), 4) for g in (br.upper[0], br.lower[0])]  # r = 2 and r = 2/3
    [6.0206, -3.5218]
    """
    M = check_positive("M", M)
    phi = np.deg2rad(_phase_array(phase_deg))
    M2 = M * M
    br = _positive_roots(1.0 - M2, -2.0 * M2 * np.cos(phi), -M2)
    return _to_db(br)


def s_locus(M: float, phase_deg: np.ndarray | float) -> LocusBranches:
    """Open-loop gains (dB) on the locus ``|1/(1+L)| = M`` at the given phases.

    Parameters
    ----------
    M : float
        Peak value of ``|S|``, linear, > 0.
    phase_deg : array_like
        Open-loop phases in degrees.

    Returns
    -------
    LocusBranches
        ``upper`` and ``lower`` gain arrays in dB, NaN where no solution.

    Examples
    --------
    >>> br = s_locus(2.0, [-180.0])
    >>> [round(float(g), 4) for g in (br.upper[0], br.lower[0])]  # r = 1.5 and r = 0.5
    [3.5218, -6.0206]
    """
    M = check_positive("M", M)
    phi = np.deg2rad(_phase_array(phase_deg))
    br = _positive_roots(1.0, 2.0 * np.cos(phi), 1.0 - 1.0 / (M * M))
    return _to_db(br)


def _check_points(n: int) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 16:
        raise InputError("n", f"must be an integer >= 16, got {n!r}")
    return int(n)


def _circle_curve(centre: float, radius: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Nichols image of a Nyquist circle that does not enclose the origin."""
    theta = np.linspace(0.0, 2.0 * np.pi, n)
    L = centre + radius * np.exp(1j * theta)
    # the circle lies around the negative real axis: phase in (-270, -90)
    phase = np.rad2deg(np.angle(L))
    phase = np.where(phase > 0.0, phase - 360.0, phase)
    return phase, 20.0 * np.log10(np.abs(L))


def _open_curve(fn, M: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    phase = np.linspace(-360.0, 0.0, n)
    return phase, fn(M, phase).upper


def t_locus_curve(M: float, n: int = DEFAULT_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """The ``|T| = M`` locus as one drawable curve over phases in [-360°, 0°].

    For ``M > 1`` the locus is a closed curve around (-180°, 0 dB): the first
    and last points coincide. For ``M <= 1`` it is the single open branch
    sampled on ``n`` phases from -360° to 0° (NaN where undefined, ``M = 1``).

    Parameters
    ----------
    M : float
        Level of the complementary sensitivity magnitude, ``|T| = M`` (absolute,
        not dB); must be > 0.
    n : int
        Number of points, at least 16 (default :data:`DEFAULT_POINTS`).

    Returns
    -------
    phase_deg, gain_db : numpy.ndarray

    Examples
    --------
    >>> ph, g = t_locus_curve(1.0487)  # Tp0 of (1.11)
    >>> bool(abs(ph[0] - ph[-1]) < 1e-9 and abs(g[0] - g[-1]) < 1e-9)
    True
    """
    M = check_positive("M", M)
    n = _check_points(n)
    if M > 1.0:
        M2 = M * M
        return _circle_curve(-M2 / (M2 - 1.0), M / (M2 - 1.0), n)
    return _open_curve(t_locus, M, n)


def s_locus_curve(M: float, n: int = DEFAULT_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """The ``|S| = M`` locus as one drawable curve over phases in [-360°, 0°].

    Closed around (-180°, 0 dB) for ``M > 1``; the open branch for ``M <= 1``.

    Parameters
    ----------
    M : float
        Level of the sensitivity magnitude, ``|S| = M`` (absolute, not dB);
        must be > 0.
    n : int
        Number of points, at least 16 (default :data:`DEFAULT_POINTS`).

    Returns
    -------
    phase_deg, gain_db : numpy.ndarray

    Examples
    --------
    >>> ph, g = s_locus_curve(1.3611)  # Sp0 of (1.11)
    >>> bool(ph.min() > -270 and ph.max() < -90)
    True
    """
    M = check_positive("M", M)
    n = _check_points(n)
    if M > 1.0:
        return _circle_curve(-1.0, 1.0 / M, n)
    return _open_curve(s_locus, M, n)
