"""The study's standard form (6.6): a velocity controller that follows the link inertia.

Chapter 6 of the study observes that its velocity controllers designed at three
link inertias share one structure, and writes it as

    Gc(s; Jl) = K(Jl) · (s − z_fix) / (s (s − p1)(s − p2)) · Gp⁻¹(s; Jl)      (6.6)

a fixed zero and fixed poles (the integrator, the fast pole of the
post-processing and the W1mod pole), the inverse of the velocity plant at the
current inertia, and a gain ``K(Jl)`` from a table through the designed points.
flexjoint's own central H∞ velocity designs have exactly this structure (the
central controller cancels the plant's stable poles and zeros), so
:func:`fit_standard_form` *measures* it on point designs instead of assuming
it: it divides the plant inverse out of each designed controller, checks that
what remains is the same at every point, and tabulates ``K``.

With the plant inverse at the current inertia the velocity loop
``Kt Gs Gf Gc Gp = K (s − z)/(s (s − p1)(s − p2))`` does not depend on ``Jl``
(only on ``K``), so one position controller sees one plant over the range.

:meth:`StandardForm.affine_controller` realises the form with matrices affine in
``p = 1/Jl`` (docs/method.md#operating-range): the plant is affine in ``p`` with
constant ``B`` and ``C`` and relative degree one (``C B = 1/Jm``), so its inverse
driven by the strictly proper prefilter is a 2-state zero dynamics plus the
prefilter's states; the gain enters through the input matrix, so it may be
affine in ``p`` too (the ``"linear-inv"`` interpolation).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg as la
from scipy.interpolate import PchipInterpolator

from ..errors import FlexjointError, InputError, check_positive
from ..models import MotorLinkParams, motorlink_ss
from ..zpk import Zpk, to_zpk

__all__ = [
    "INTERPOLATIONS",
    "AffineController",
    "StandardForm",
    "fit_standard_form",
    "motorlink_affine",
]

#: ``K(Jl)`` interpolants: linear in ``p = 1/Jl`` (keeps the loop affine in ``p``),
#: linear in ``log Jl``, and monotone cubic (PCHIP) in ``log Jl`` or in ``1/Jl``.
INTERPOLATIONS = ("linear-inv", "linear-log", "pchip-log", "pchip-inv")
#: A designed controller's root matches a plant root (to be divided out) when
#: they agree to this relative distance (measured: 5e-6 or better on the
#: central designs of the default config at 122-1648 kg m^2).
INVERSE_MATCH_RTOL = 1e-4
#: The remaining fixed zeros/poles must agree across the grid to this relative
#: distance (measured: 1e-7 on the same designs) for the standard form to hold.
STRUCTURE_RTOL = 1e-3


def motorlink_affine(
    params: MotorLinkParams,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The 3-state velocity plant (4.1)-(4.2) as ``A(p) = A0 + p A1``, ``p = 1/Jl``.

    States ``[qm/Kr − q, qm', q']`` (the same as :func:`flexjoint.models.motorlink_ss`
    before balancing), input the motor torque [N m], output the motor speed
    [rad/s]; ``B`` and ``C`` do not depend on ``Jl``.

    Parameters
    ----------
    params : MotorLinkParams
        The joint (its ``Jl`` is not used).

    Returns
    -------
    (A0, A1, B, C) : numpy.ndarray
        ``(3, 3), (3, 3), (3, 1), (1, 3)``.

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> p = load_parameter_set("comau_axis1")
    >>> A0, A1, B, C = motorlink_affine(p)
    >>> G = control.ss(A0 + A1 / p.Jl, B, C, 0)
    >>> bool(np.allclose(np.sort_complex(control.poles(G)),
    ...                  np.sort_complex(control.poles(motorlink_ss(p)))))
    True
    """
    Jm, K, Kr, d, fm, f = params.Jm, params.K, params.Kr, params.d, params.fm, params.f
    A0 = np.array(
        [
            [0.0, 1.0 / Kr, -1.0],
            [-K / (Kr * Jm), -(fm + d / Kr**2) / Jm, d / (Kr * Jm)],
            [0.0, 0.0, 0.0],
        ]
    )
    A1 = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [K, d / Kr, -(f + d)]])
    B = np.array([[0.0], [1.0 / Jm], [0.0]])
    C = np.array([[0.0, 1.0, 0.0]])
    return A0, A1, B, C


@dataclass(frozen=True)
class AffineController:
    """A SISO controller ``x' = (A0 + p A1) x + (B0 + p B1) e``, ``u = (C0 + p C1) x + D e``.

    Parameters
    ----------
    A0, A1, B0, B1, C0, C1 : numpy.ndarray
        The affine pieces (``p = 1/Jl``).
    D : float
        Direct feedthrough (zero for the standard form).

    Examples
    --------
    >>> K = AffineController(np.array([[-1.0]]), np.zeros((1, 1)), np.ones((1, 1)),
    ...                      np.zeros((1, 1)), np.ones((1, 1)), np.ones((1, 1)), 0.0)
    >>> float(control.dcgain(K.at(1.0)))
    2.0
    """

    A0: np.ndarray
    A1: np.ndarray
    B0: np.ndarray
    B1: np.ndarray
    C0: np.ndarray
    C1: np.ndarray
    D: float = 0.0

    def at(self, p: float) -> control.StateSpace:
        """The frozen controller at ``p = 1/Jl``.

        Parameters
        ----------
        p : float
            The scheduling variable ``1/Jl`` [1/(kg m^2)].

        Returns
        -------
        control.StateSpace

        Examples
        --------
        >>> K = AffineController(-np.eye(1), np.eye(1), np.ones((1, 1)), np.zeros((1, 1)),
        ...                      np.ones((1, 1)), np.zeros((1, 1)))
        >>> float(K.at(0.5).A[0, 0])
        -0.5
        """
        return control.ss(
            self.A0 + p * self.A1, self.B0 + p * self.B1, self.C0 + p * self.C1, [[self.D]]
        )


def _take(roots: list[complex], target: complex, rtol: float, what: str) -> None:
    if not roots:
        raise FlexjointError(f"standard form: no {what} left to match {target:.6g}")
    dist = [abs(r - target) for r in roots]
    i = int(np.argmin(dist))
    if dist[i] > rtol * max(abs(target), 1e-12):
        raise FlexjointError(
            f"standard form (6.6): the controller has no {what} at the plant's "
            f"{target:.6g} (nearest {roots[i]:.6g}); the design is not of the form "
            "K (s - z)/(s (s - p1)(s - p2)) Gp^-1"
        )
    roots.pop(i)


def _residual(K: Zpk, Gp: Zpk) -> tuple[np.ndarray, np.ndarray]:
    """``K / Gp⁻¹``: the controller's roots left after dividing out the plant inverse."""
    zeros, poles = list(K.zeros), list(K.poles)
    for p in Gp.poles:
        _take(zeros, p, INVERSE_MATCH_RTOL, "zero")
    for z in Gp.zeros:
        _take(poles, z, INVERSE_MATCH_RTOL, "pole")
    return np.sort_complex(np.array(zeros)), np.sort_complex(np.array(poles))


@dataclass(frozen=True)
class StandardForm:
    """The standard form (6.6) with its gain table.

    Parameters
    ----------
    zeros : tuple of float
        Fixed zeros of the prefilter (the study: one, ``z_fix``).
    poles : tuple of float
        Fixed poles (the integrator at 0, ``p1``, ``p2``).
    jl : tuple of float
        The design grid [kg m^2], increasing.
    gains : tuple of float
        ``K`` at the grid points: the controller gain times the plant's gain, so
        that the loop is ``Kt Gs Gf K (s - z)/(...)``.
    interpolation : str
        One of :data:`INTERPOLATIONS`.

    Examples
    --------
    >>> f = StandardForm((-0.7,), (0.0, -800.0, -0.2439), (100.0, 1000.0), (2.0e4, 2.2e4))
    >>> round(f.gain(1000.0), 6), round(f.gain(100.0), 6)
    (22000.0, 20000.0)
    """

    zeros: tuple[float, ...]
    poles: tuple[float, ...]
    jl: tuple[float, ...]
    gains: tuple[float, ...]
    interpolation: str = "linear-inv"

    def __post_init__(self) -> None:
        if self.interpolation not in INTERPOLATIONS:
            raise InputError(
                "interpolation",
                f"must be one of {list(INTERPOLATIONS)}, got {self.interpolation!r}",
            )
        jl = np.asarray(self.jl, dtype=float)
        if jl.ndim != 1 or jl.size < 1 or len(self.gains) != jl.size:
            raise InputError("gains", "one gain per grid inertia")
        for i, v in enumerate(jl):
            check_positive(f"jl[{i}]", v)
        if np.any(np.diff(jl) <= 0):
            raise InputError("jl", "must be strictly increasing")
        for i, g in enumerate(self.gains):
            check_positive(f"gains[{i}]", g)
        if len(self.poles) - len(self.zeros) < 2:
            raise InputError("poles", "the prefilter must have relative degree >= 2")

    # ----------------------------------------------------------------- the gain
    def gain(self, Jl: float | np.ndarray) -> float | np.ndarray:
        """``K(Jl)`` by the chosen interpolation; outside the grid: an error.

        Parameters
        ----------
        Jl : float or array
            Link inertia [kg m^2], inside ``[jl[0], jl[-1]]``.

        Returns
        -------
        float or numpy.ndarray

        Examples
        --------
        >>> f = StandardForm((-0.7,), (0.0, -800.0, -0.2439), (100.0, 400.0), (1.0, 2.0))
        >>> round(float(f.gain(200.0)), 6)  # linear in 1/Jl: halfway in p is 1/200
        1.666667
        """
        x = np.asarray(Jl, dtype=float)
        lo, hi = self.jl[0], self.jl[-1]
        tol = 1e-9 * hi
        if np.any(~np.isfinite(x)) or np.any(x < lo - tol) or np.any(x > hi + tol):
            raise InputError("Jl", f"must lie in the scheduled range [{lo:g}, {hi:g}] kg m^2")
        x = np.clip(x, lo, hi)  # round-off at the ends only (checked above)
        g = np.asarray(self.gains, dtype=float)
        if len(self.jl) == 1:
            out = np.full_like(x, g[0])
        else:
            kind, var = self.interpolation.split("-")
            u = np.log(np.asarray(self.jl)) if var == "log" else 1.0 / np.asarray(self.jl)
            xu = np.log(x) if var == "log" else 1.0 / x
            order = np.argsort(u)
            if kind == "linear":
                out = np.interp(xu, u[order], g[order])
            else:
                out = PchipInterpolator(u[order], g[order])(xu)
        return float(out) if np.ndim(Jl) == 0 else out

    def prefilter(self, Jl: float) -> Zpk:
        """``K(Jl) (s − z)/(s (s − p1)(s − p2))``: the velocity loop's shape.

        Parameters
        ----------
        Jl : float
            Link inertia [kg m^2].

        Returns
        -------
        Zpk

        Examples
        --------
        >>> f = StandardForm((-0.7,), (0.0, -800.0, -0.2439), (100.0,), (2.0e4,))
        >>> f.prefilter(100.0).gain
        20000.0
        """
        return Zpk(self.gain(Jl), list(self.zeros), list(self.poles))

    def controller(self, params: MotorLinkParams) -> Zpk:
        """The frozen velocity controller at ``params.Jl`` (plant inverse included).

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
        >>> p = load_parameter_set("comau_axis1")
        >>> f = StandardForm((-0.7,), (0.0, -800.0, -0.2439), (100.0, 2000.0), (2.0e4, 2.0e4))
        >>> K = f.controller(p)
        >>> len(K.zeros), len(K.poles)
        (4, 5)
        """
        G = to_zpk(motorlink_ss(params, "qm_dot"))
        F = self.prefilter(params.Jl)
        return Zpk(
            F.gain / G.gain,
            np.concatenate([F.zeros, G.poles]),
            np.concatenate([F.poles, G.zeros]),
        ).canonical()

    def affine_controller(self, params: MotorLinkParams) -> AffineController:
        """The form with matrices affine in ``p = 1/Jl`` (gain linear in ``p``).

        Parameters
        ----------
        params : MotorLinkParams
            The joint (all but ``Jl``).

        Returns
        -------
        AffineController
            Input the velocity error, output the controller output ``u``;
            states ``[x_F (prefilter, controllable canonical form), ξ (zero dynamics)]``.

        Raises
        ------
        InputError
            ``interpolation``: only ``"linear-inv"`` is affine in ``p``.

        Examples
        --------
        >>> from flexjoint.models import load_parameter_set
        >>> p = load_parameter_set("comau_axis1")
        >>> f = StandardForm((-0.7,), (0.0, -800.0, -0.2439), (122.0, 1648.0), (2.0e4, 2.0e4))
        >>> Ka = f.affine_controller(p).at(1.0 / p.Jl)
        >>> Kz = f.controller(p).to_ss()
        >>> w = 1j * np.array([0.3, 30.0, 3000.0])
        >>> bool(np.allclose(Ka(w), Kz(w), rtol=1e-8))
        True
        """
        if self.interpolation != "linear-inv" and len(self.jl) > 1:
            raise InputError(
                "interpolation", "only 'linear-inv' (linear in p = 1/Jl) is affine in p"
            )
        A0, A1, B, C = motorlink_affine(params)
        CB = float((C @ B)[0, 0])
        num = np.real(np.poly(self.zeros)) if self.zeros else np.array([1.0])
        den = np.real(np.poly(self.poles))
        AF, BF, CF, DF = (
            np.asarray(m, dtype=float) for m in control.ssdata(control.tf2ss(num, den))
        )
        if abs(float(DF[0, 0])) > 0 or abs(float((CF @ BF)[0, 0])) > 1e-12 * float(
            np.linalg.norm(CF) * np.linalg.norm(BF)
        ):
            raise InputError("poles", "the prefilter must have relative degree >= 2")
        nF = AF.shape[0]
        N = la.null_space(C)  # basis of ker C: coordinates of the zero dynamics
        Cp = C.T / float((C @ C.T)[0, 0])
        # K(p) = k0 + k1 p, linear in p through the grid's ends (exact for 1-2 points)
        if len(self.jl) == 1:
            k0, k1 = float(self.gains[0]), 0.0
        else:
            p_a, p_b = 1.0 / self.jl[0], 1.0 / self.jl[-1]
            g_a, g_b = float(self.gains[0]), float(self.gains[-1])
            k1 = (g_a - g_b) / (p_a - p_b)
            k0 = g_a - k1 * p_a
            if len(self.jl) > 2:
                inner = np.asarray(self.gains[1:-1]) - (k0 + k1 / np.asarray(self.jl[1:-1]))
                if np.max(np.abs(inner)) > 1e-9 * max(self.gains):
                    raise InputError(
                        "gains", "linear-inv with more than two points: gains not linear in 1/Jl"
                    )

        def linear(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            # the parts linear in the plant's A (u = (y' - C A x)/CB on ker C)
            Az = A - B @ (C @ A) / CB
            Ac = np.zeros((nF + 2, nF + 2))
            Ac[nF:, :nF] = N.T @ Az @ Cp @ CF
            Ac[nF:, nF:] = N.T @ Az @ N
            Cc = np.hstack([-(C @ A @ Cp @ CF) / CB, -(C @ A @ N) / CB])
            return Ac, Cc

        # the parts that do not depend on A: the prefilter, and y' = CF AF xF
        Ac_const = np.zeros((nF + 2, nF + 2))
        Ac_const[:nF, :nF] = AF
        Ac_const[nF:, :nF] = N.T @ B @ (CF @ AF) / CB
        Cc_const = np.hstack([(CF @ AF) / CB, np.zeros((1, 2))])
        L0, M0 = linear(A0)
        Ac1, Cc1 = linear(A1)
        Ac0, Cc0 = Ac_const + L0, Cc_const + M0
        Bc0 = np.vstack([BF * k0, np.zeros((2, 1))])
        Bc1 = np.vstack([BF * k1, np.zeros((2, 1))])
        return AffineController(Ac0, Ac1, Bc0, Bc1, Cc0, Cc1, 0.0)


def fit_standard_form(
    points: Sequence[tuple[MotorLinkParams, Zpk]],
    *,
    interpolation: str = "linear-inv",
) -> StandardForm:
    """Measure the standard form (6.6) on velocity controllers designed at several inertias.

    Parameters
    ----------
    points : sequence of (MotorLinkParams, Zpk)
        The joint at each design inertia and the controller designed there
        (Kc included), in any order.
    interpolation : str
        How ``K(Jl)`` is interpolated (:data:`INTERPOLATIONS`).

    Returns
    -------
    StandardForm

    Raises
    ------
    FlexjointError
        A controller does not contain the plant inverse, or the remaining
        fixed zeros/poles differ between the points (the form does not hold).

    Examples
    --------
    >>> from dataclasses import replace
    >>> from flexjoint.models import load_parameter_set
    >>> p = load_parameter_set("comau_axis1")
    >>> f0 = StandardForm((-0.7,), (0.0, -800.0, -0.2439), (100.0, 2000.0), (2.0e4, 2.0e4))
    >>> pts = [(replace(p, Jl=j), f0.controller(replace(p, Jl=j))) for j in (150.0, 1500.0)]
    >>> f = fit_standard_form(pts)
    >>> f.jl, [round(g, 6) for g in f.gains], round(f.zeros[0], 9)
    ((150.0, 1500.0), [20000.0, 20000.0], -0.7)
    """
    if not points:
        raise InputError("points", "at least one design point")
    rows = []
    for params, K in sorted(points, key=lambda pk: pk[0].Jl):
        G = to_zpk(motorlink_ss(params, "qm_dot"))
        z, p = _residual(Zpk.from_lti(K) if not isinstance(K, Zpk) else K, G)
        if np.any(np.abs(np.imag(np.concatenate([z, p]))) > 0):
            raise FlexjointError("standard form (6.6): the fixed roots must be real")
        rows.append((params.Jl, np.real(z), np.real(p), K.gain * G.gain))
    z0, p0 = rows[0][1], rows[0][2]
    for Jl, z, p, _ in rows[1:]:
        if z.size != z0.size or p.size != p0.size:
            raise FlexjointError(
                f"standard form (6.6): different fixed structure at Jl = {Jl:g} kg m^2"
            )
        for a, b in ((z, z0), (p, p0)):
            scale = np.maximum(np.abs(b), 1e-9)
            if np.any(np.abs(a - b) > STRUCTURE_RTOL * scale + 1e-12):
                raise FlexjointError(
                    f"standard form (6.6): fixed roots {a} at Jl = {Jl:g} differ from {b}"
                )
    zs = np.median(np.array([r[1] for r in rows]), axis=0) if z0.size else np.zeros(0)
    ps = np.median(np.array([r[2] for r in rows]), axis=0)
    ps[np.abs(ps) < 1e-9 * max(1.0, float(np.max(np.abs(ps))))] = 0.0
    return StandardForm(
        zeros=tuple(float(x) for x in zs),
        poles=tuple(float(x) for x in ps),
        jl=tuple(float(r[0]) for r in rows),
        gains=tuple(float(r[3]) for r in rows),
        interpolation=interpolation,
    )
