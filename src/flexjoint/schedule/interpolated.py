"""A general scheduled H∞ controller: point designs interpolated in ``p = 1/Jl``.

The second family of scheduled velocity controllers. It assumes no structure:
every point design is brought to one common realisation — the controllable
canonical form of its transfer function in the scaled variable ``σ = s/ω_s``
(``ω_s`` the geometric mean of the designs' non-zero root magnitudes, so the
coefficients are of order one) — and each coefficient is fitted by a straight
line in ``p = 1/Jl`` through the grid (least squares with three or more points;
the residual is reported). The controller matrices are then affine in ``p``,
and so is the closed loop with the motor-link plant (4.1)-(4.2), which is affine
in ``p`` itself (docs/method.md#operating-range).

For the motor-link plant the point designs' polynomials *are* affine in ``p``
when they contain the plant inverse (the plant's characteristic polynomial and
its numerator are affine in ``p``, since only the link row of ``A`` carries
``1/Jl``), so the fit residual measures how far the point designs are from one
affine family. The standard form (6.6) realises the same controller with the
plant inverse in zero-dynamics coordinates, without a fit and without a
companion form (:mod:`.standard_form`); :func:`compare_families` reports both.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..models import MotorLinkParams
from ..zpk import Zpk
from .standard_form import AffineController

__all__ = ["InterpolatedFamily", "fit_interpolated"]


def _poly(roots: np.ndarray) -> np.ndarray:
    return np.real(np.poly(roots)) if roots.size else np.array([1.0])


@dataclass(frozen=True)
class InterpolatedFamily:
    """Controller coefficients affine in ``p = 1/Jl`` (controllable canonical form in ``s/ω_s``).

    ``K(σ; p) = (b0 + p b1)(σ) / (a0 + p a1)(σ)``, ``σ = s/omega``, with ``a``
    monic of degree ``n`` (coefficient arrays highest power first).

    Parameters
    ----------
    omega : float
        Frequency scaling ``ω_s`` [rad/s].
    a0, a1 : numpy.ndarray
        Denominator coefficients (length ``n + 1``; ``a1[0] = 0``).
    b0, b1 : numpy.ndarray
        Numerator coefficients (length ``n + 1``, leading zeros for a strictly
        proper controller).
    jl : tuple of float
        The design grid [kg m^2].
    residual : float
        Largest relative coefficient residual of the affine fit at the grid.

    Examples
    --------
    >>> f = InterpolatedFamily(1.0, np.array([1.0, 1.0]), np.zeros(2),
    ...                        np.array([0.0, 2.0]), np.array([0.0, 100.0]), (100.0,), 0.0)
    >>> f.controller_at(0.01).gain
    3.0
    """

    omega: float
    a0: np.ndarray
    a1: np.ndarray
    b0: np.ndarray
    b1: np.ndarray
    jl: tuple[float, ...]
    residual: float

    def controller_at(self, p: float) -> Zpk:
        """The frozen controller at ``p = 1/Jl`` as a :class:`~flexjoint.zpk.Zpk`.

        Parameters
        ----------
        p : float
            The scheduling variable [1/(kg m^2)].

        Returns
        -------
        Zpk

        Examples
        --------
        >>> f = InterpolatedFamily(2.0, np.array([1.0, 1.0]), np.zeros(2),
        ...                        np.array([0.0, 1.0]), np.zeros(2), (100.0,), 0.0)
        >>> K = f.controller_at(0.01)   # 1/(σ + 1) with σ = s/2: 2/(s + 2)
        >>> K.gain, K.poles.tolist()
        (2.0, [(-2+0j)])
        """
        a = self.a0 + p * self.a1
        b = self.b0 + p * self.b1
        nz = np.flatnonzero(np.abs(b) > 0)
        if nz.size == 0:
            return Zpk(0.0, [], self.omega * np.roots(a))
        b = b[nz[0] :]
        m, n = b.size - 1, a.size - 1
        # K(s) = b(s/w)/a(s/w): monic in s after dividing by w^m and w^n
        gain = float(b[0] / a[0]) * self.omega ** (n - m)
        return Zpk(gain, self.omega * np.roots(b), self.omega * np.roots(a)).canonical()

    def controller(self, params: MotorLinkParams) -> Zpk:
        """The frozen controller at ``params.Jl``.

        Parameters
        ----------
        params : MotorLinkParams
            The joint at the current inertia.

        Returns
        -------
        Zpk

        Examples
        --------
        >>> from flexjoint.models import load_parameter_set
        >>> f = InterpolatedFamily(2.0, np.array([1.0, 1.0]), np.zeros(2),
        ...                        np.array([0.0, 1.0]), np.zeros(2), (100.0,), 0.0)
        >>> f.controller(load_parameter_set("comau_axis1")).gain
        2.0
        """
        return self.controller_at(1.0 / params.Jl)

    def affine_controller(self, params: MotorLinkParams | None = None) -> AffineController:
        """The controllable canonical form, affine in ``p``.

        Parameters
        ----------
        params : MotorLinkParams, optional
            Unused (the family does not depend on the other parameters); for
            the same call as the standard form's.

        Returns
        -------
        AffineController

        Examples
        --------
        >>> f = InterpolatedFamily(2.0, np.array([1.0, 1.0]), np.zeros(2),
        ...                        np.array([0.0, 1.0]), np.zeros(2), (100.0,), 0.0)
        >>> K = f.affine_controller().at(0.01)
        >>> float(K.A[0, 0]), float(K.dcgain())
        (-2.0, 1.0)
        """
        n = self.a0.size - 1
        w = self.omega
        # a0 is monic (leading 1) and a1 has a zero leading coefficient: the
        # companion matrix is affine in p; b's direct term is b[0] (0 when strictly proper)
        A0 = np.zeros((n, n))
        A0[0, :] = -self.a0[1:]
        A0[1:, :-1] = np.eye(n - 1)
        A1 = np.zeros((n, n))
        A1[0, :] = -self.a1[1:]
        B = np.zeros((n, 1))
        B[0, 0] = 1.0
        if abs(self.b0[0]) > 0 or abs(self.b1[0]) > 0:
            raise InputError("b0", "the interpolated family needs strictly proper controllers")
        C0 = self.b0[1:].reshape(1, n)
        C1 = self.b1[1:].reshape(1, n)
        return AffineController(w * A0, w * A1, w * B, np.zeros((n, 1)), C0, C1, 0.0)


def fit_interpolated(points: Sequence[tuple[MotorLinkParams, Zpk]]) -> InterpolatedFamily:
    """Fit the interpolated family to velocity controllers designed at several inertias.

    Parameters
    ----------
    points : sequence of (MotorLinkParams, Zpk)
        The joint at each design inertia and the controller designed there;
        all of the same order and relative degree.

    Returns
    -------
    InterpolatedFamily

    Raises
    ------
    InputError
        Controllers of different orders, or a biproper controller.

    Examples
    --------
    >>> from dataclasses import replace
    >>> from flexjoint.models import load_parameter_set
    >>> p = load_parameter_set("comau_axis1")
    >>> pts = [(replace(p, Jl=j), Zpk(1e4 / j, [], [-1.0, -j / 10])) for j in (100.0, 400.0)]
    >>> f = fit_interpolated(pts)
    >>> sorted(np.round(f.controller(replace(p, Jl=400.0)).poles.real, 9))  # exact at the grid
    [np.float64(-40.0), np.float64(-1.0)]
    """
    if not points:
        raise InputError("points", "at least one design point")
    pts = sorted(points, key=lambda pk: pk[0].Jl)
    Ks = [K for _, K in pts]
    n = len(Ks[0].poles)
    if any(len(K.poles) != n for K in Ks) or any(len(K.zeros) != len(Ks[0].zeros) for K in Ks):
        raise InputError(
            "points", "the point designs must have the same numbers of poles and zeros"
        )
    if len(Ks[0].zeros) >= n:
        raise InputError("points", "the interpolated family needs strictly proper controllers")
    mags = np.abs(np.concatenate([np.concatenate([K.zeros, K.poles]) for K in Ks]))
    mags = mags[mags > 0]
    omega = float(np.exp(np.mean(np.log(mags)))) if mags.size else 1.0
    rows_a, rows_b = [], []
    for K in Ks:
        a = _poly(K.poles / omega)
        b = K.gain * omega ** (len(K.zeros) - n) * _poly(K.zeros / omega)
        rows_a.append(a)
        rows_b.append(np.concatenate([np.zeros(n + 1 - b.size), b]))
    p = np.array([1.0 / P.Jl for P, _ in pts])
    A = np.array(rows_a)
    Bm = np.array(rows_b)
    if p.size == 1:
        a0, a1, b0, b1 = A[0], np.zeros(n + 1), Bm[0], np.zeros(n + 1)
        resid = 0.0
    else:
        X = np.column_stack([np.ones_like(p), p])
        ca, *_ = np.linalg.lstsq(X, A, rcond=None)
        cb, *_ = np.linalg.lstsq(X, Bm, rcond=None)
        a0, a1, b0, b1 = ca[0], ca[1], cb[0], cb[1]
        a1[0] = 0.0
        a0[0] = 1.0
        fit_a, fit_b = X @ ca, X @ cb
        scale_a = np.maximum(np.abs(A), 1e-12 * np.max(np.abs(A)))
        scale_b = np.maximum(np.abs(Bm), 1e-12 * np.max(np.abs(Bm)))
        resid = float(
            max(np.max(np.abs(fit_a - A) / scale_a), np.max(np.abs(fit_b - Bm) / scale_b))
        )
    return InterpolatedFamily(
        omega=omega,
        a0=a0,
        a1=a1,
        b0=b0,
        b1=b1,
        jl=tuple(float(P.Jl) for P, _ in pts),
        residual=resid,
    )
