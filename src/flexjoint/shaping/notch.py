"""Notch filter that cancels a lightly damped resonant pole pair (docs/method.md#notch).

The notch of (2.25)

.. math:: G_N(s) = \\frac{s^2 + 2\\zeta_1\\omega_n s + \\omega_n^2}
                         {s^2 + 2\\zeta_2\\omega_n s + \\omega_n^2}

has the plant's resonant pole pair (natural frequency ``omega_n``, damping
``zeta1``) as zeros and puts a well damped pair (``zeta2``, default 1: a double
real pole; ``zeta2 > 1``: two distinct real poles) in its place.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from ..errors import InputError, check_positive
from ..lti import to_zpk

__all__ = [
    "ResonantPair",
    "notch_for_plant",
    "notch_from_pole_pair",
    "resonant_pair",
    "zeta_from_real_poles",
]


@dataclass(frozen=True)
class ResonantPair:
    """A complex pole pair ``s = -zeta*omega_n ± j*omega_n*sqrt(1-zeta²)``."""

    omega_n: float
    zeta: float
    pole: complex


def _check_zeta(field: str, value: float) -> float:
    z = check_positive(field, value)
    if not math.isfinite(z):
        raise InputError(field, f"must lie in (0, inf), got {value!r}")
    return z


def notch_from_pole_pair(
    omega_n: float, zeta1: float, zeta2: float = 1.0
) -> control.TransferFunction:
    """Notch filter (2.25) with zeros at the pair (``omega_n``, ``zeta1``).

    Parameters
    ----------
    omega_n : float
        Natural frequency of the pair to cancel (rad/s), ``> 0``.
    zeta1 : float
        Damping of the pair to cancel, in ``(0, inf)``.
    zeta2 : float, optional
        Damping of the replacement poles, in ``(0, inf)`` (default 1).

    Returns
    -------
    control.TransferFunction
        Unit DC gain, unit high-frequency gain.

    Examples
    --------
    >>> GN = notch_from_pole_pair(264.5751, 0.1072)
    >>> [round(float(c), 2) for c in GN.num[0][0]]
    [1.0, 56.72, 69999.98]
    """
    wn = check_positive("omega_n", omega_n)
    z1 = _check_zeta("zeta1", zeta1)
    z2 = _check_zeta("zeta2", zeta2)
    return control.tf([1.0, 2.0 * z1 * wn, wn * wn], [1.0, 2.0 * z2 * wn, wn * wn])


def resonant_pair(G: control.LTI) -> ResonantPair:
    """The complex pole pair of ``G`` with the lowest damping ratio.

    Parameters
    ----------
    G : control.LTI
        A SISO plant.

    Returns
    -------
    ResonantPair
        Natural frequency ``omega_n`` [rad/s], damping ratio ``zeta`` and the
        upper-half-plane pole.

    Raises
    ------
    InputError
        If ``G`` is not SISO or has no complex pole pair.

    Examples
    --------
    >>> G = control.tf([1.0], [1.0, 56.7, 7e4])
    >>> pr = resonant_pair(G)
    >>> round(pr.omega_n, 4), round(pr.zeta, 4)
    (264.5751, 0.1072)
    """
    if G.ninputs != 1 or G.noutputs != 1:
        raise InputError("G", "notch_for_plant needs a SISO plant")
    poles = to_zpk(G).poles
    cplx = [p for p in poles if p.imag > 1e-9 * max(1.0, abs(p))]
    if not cplx:
        raise InputError("G", "the plant has no complex (resonant) pole pair to cancel")
    zetas = [-p.real / abs(p) for p in cplx]
    k = int(np.argmin(zetas))
    p = complex(cplx[k])
    return ResonantPair(omega_n=float(abs(p)), zeta=float(zetas[k]), pole=p)


def notch_for_plant(G: control.LTI, zeta2: float = 1.0) -> control.TransferFunction:
    """Notch cancelling the least damped complex pole pair of ``G``.

    Parameters
    ----------
    G : control.LTI
        SISO plant with at least one complex pole pair.
    zeta2 : float, optional
        Damping of the replacement poles (default 1).

    Examples
    --------
    >>> G = control.tf([200.0, 8100.0, 1e7], [1.0, 57.7, 70056.7, 7e4, 0.0])
    >>> GN = notch_for_plant(G)
    >>> [round(float(c), 2) for c in GN.num[0][0]]
    [1.0, 56.7, 70000.0]
    """
    pr = resonant_pair(G)
    if pr.zeta >= 1.0:
        raise InputError("G", f"the least damped pole pair has zeta = {pr.zeta:.4g} >= 1")
    return notch_from_pole_pair(pr.omega_n, pr.zeta, zeta2)


def zeta_from_real_poles(p1: float, p2: float) -> tuple[float, float]:
    """Damping and natural frequency of ``(s + p1)(s + p2)``.

    Writing ``(s + p1)(s + p2) = s² + 2 ζ ωn s + ωn²`` gives
    ``ωn = sqrt(p1 p2)`` and ``ζ = (p1 + p2) / (2 sqrt(p1 p2)) >= 1``. Used to
    read the ``zeta2`` behind a printed notch denominator such as (2.27).

    Parameters
    ----------
    p1, p2 : float
        Pole magnitudes (the poles are at ``-p1`` and ``-p2``), both ``> 0``.

    Returns
    -------
    zeta, omega_n : float

    Examples
    --------
    >>> z, wn = zeta_from_real_poles(268.3, 260.9)
    >>> round(z, 4), round(wn, 2)
    (1.0001, 264.57)
    """
    a = check_positive("p1", p1)
    b = check_positive("p2", p2)
    wn = math.sqrt(a * b)
    return (a + b) / (2.0 * wn), wn
