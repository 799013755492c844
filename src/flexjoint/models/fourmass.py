"""Four-mass benchmark model of a robot axis (equations 2.1-2.4, docs/robot-benchmark.md#model).

The gear spring is piecewise linear (:func:`gear_torque`); the linear model used
for design takes the high stiffness ``k1`` (the benchmark's reference model).
State order: ``[qm, q1, q2, q3, qm', q1', q2', q3']``; inputs ``[u, w, v]``
(motor torque, motor disturbance, tool disturbance); outputs ``qm`` and the tool
position ``z`` [mm].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from ..lti import ssbal
from .params import FourMassParams

__all__ = [
    "TOOL_WEIGHTS_MM",
    "FourMassMatrices",
    "GearSegments",
    "fourmass_linear",
    "fourmass_matrices",
    "gear_breakpoints",
    "gear_segments",
    "gear_torque",
]

#: tool position z [mm] = (20 q1 + 600 q2 + 1530 q3) / 220  (docs/robot-benchmark.md#model)
TOOL_WEIGHTS_MM = np.array([20.0, 600.0, 1530.0]) / 220.0


def gear_breakpoints(p: FourMassParams) -> tuple[np.ndarray, np.ndarray]:
    """Breakpoints ``x`` [rad] and torques ``tau`` [N m] of the gear spring.

    ``segments`` segments of equal width ``break_point / (segments - 1)``; their
    slopes step linearly from ``k1/6`` to ``k1``, the last (slope ``k1``) starting
    at the break point, and ``k1`` continues beyond (docs/robot-benchmark.md#gear-spring).
    The benchmark's own table (0.2666, 0.8666, 1.7999, 3.0664, 4.6663 N m) used
    slopes rounded down to four digits; exact slopes give the values below
    (difference < 1e-4 rel.).

    Parameters
    ----------
    p : FourMassParams
        Four-mass parameters; uses ``k1`` and ``k1_low`` [N m/rad],
        ``break_point`` [rad] and ``segments``.

    Returns
    -------
    x, tau : numpy.ndarray
        ``segments + 1`` deflections [rad] from 0 and the spring torques [N m] at
        them.

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> x, tau = gear_breakpoints(load_parameter_set("benchmark_nominal"))
    >>> [round(float(v), 4) for v in tau]
    [0.0, 0.2667, 0.8667, 1.8, 3.0667, 4.6667]
    """
    n = p.segments
    width = p.break_point / (n - 1) if n > 1 else p.break_point
    slopes = np.linspace(p.k1_low, p.k1, n)
    x = np.arange(n + 1) * width
    tau = np.concatenate([[0.0], np.cumsum(slopes * width)])
    return x, tau


def gear_torque(deflection: np.ndarray | float, p: FourMassParams) -> np.ndarray:
    """Nonlinear gear spring torque ``tau_s(x)``: odd, piecewise linear, with
    linear extrapolation (slope ``k1``) beyond the last breakpoint.

    Parameters
    ----------
    deflection : array_like or float
        Gear deflection [rad] (either sign).
    p : FourMassParams
        Four-mass parameters (gear breakpoints, see :func:`gear_breakpoints`).

    Returns
    -------
    numpy.ndarray
        Spring torque [N m], same shape as ``deflection``.

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> p = load_parameter_set("benchmark_nominal")
    >>> float(gear_torque(-0.016, p)) == -float(gear_torque(0.016, p))
    True
    """
    x, tau = gear_breakpoints(p)
    dx = np.asarray(deflection, dtype=float)
    ax = np.abs(dx)
    inner = np.interp(ax, x, tau)
    outer = tau[-1] + p.k1 * (ax - x[-1])
    return np.sign(dx) * np.where(ax <= x[-1], inner, outer)


@dataclass(frozen=True)
class GearSegments:
    """Affine pieces ``tau = slope * x + offset`` of the gear spring on
    ``[lo, hi]``, sorted by deflection; ``slope_index`` maps each piece to
    ``slopes`` (pieces with equal slope share the matrices)."""

    lo: np.ndarray
    hi: np.ndarray
    slope: np.ndarray
    offset: np.ndarray
    slopes: np.ndarray
    slope_index: np.ndarray

    def locate(self, x: float) -> int:
        """Index of the piece containing deflection ``x``."""
        return int(np.clip(np.searchsorted(self.hi, x, side="left"), 0, len(self.hi) - 1))


def gear_segments(p: FourMassParams) -> GearSegments:
    """The gear spring of :func:`gear_torque` as affine pieces.

    Parameters
    ----------
    p : FourMassParams
        Parameters (``k1``, ``k1_low``, ``break_point``, ``segments``).

    Returns
    -------
    GearSegments
        The pieces over the whole real line (the outer ones unbounded) and
        their distinct slopes.

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> g = gear_segments(load_parameter_set("benchmark_nominal"))
    >>> len(g.lo), [round(float(k), 2) for k in g.slopes]
    (9, [16.67, 37.5, 58.33, 79.17, 100.0])
    """
    x, tau = gear_breakpoints(p)
    n = len(x) - 1
    slopes = list(np.linspace(p.k1_low, p.k1, n)) + [p.k1]
    starts, ks, c0 = [], [], []
    for i in range(n + 1):
        k = slopes[i]
        if ks and math.isclose(k, ks[-1], rel_tol=1e-12):
            continue
        starts.append(x[i])
        ks.append(k)
        c0.append(tau[i] - k * x[i])
    pos = [(starts[i], starts[i + 1] if i + 1 < len(starts) else np.inf, ks[i], c0[i])
           for i in range(len(starts))]  # fmt: skip
    pieces = [(-b, -a, k, -c) for a, b, k, c in reversed(pos[1:])]
    pieces.append((-pos[0][1], pos[0][1], pos[0][2], 0.0))
    pieces += pos[1:]
    lo, hi, sl, off = (np.array(v, dtype=float) for v in zip(*pieces, strict=True))
    uniq = np.array(ks, dtype=float)
    idx = np.array([int(np.argmin(np.abs(uniq - k))) for k in sl])
    return GearSegments(lo, hi, sl, off, uniq, idx)


@dataclass(frozen=True)
class FourMassMatrices:
    """The four-mass equations (2.1)-(2.4) with a linear gear spring.

    ``inertia`` ``(Jm, J1, J2, J3)``, ``stiffness`` and ``damping`` (4x4:
    springs and dampers between neighbouring masses plus the viscous
    frictions on the diagonal of ``damping``); first-order form
    ``x' = A x + Bf f`` with ``x = [q; q']`` and ``f`` the generalised forces
    on the four masses (``Bf`` 8x4).
    """

    inertia: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    A: np.ndarray
    Bf: np.ndarray

    @property
    def B(self) -> np.ndarray:
        """Inputs ``[u, w, v]``: ``u`` and ``w`` on the motor, ``v`` on the last mass."""
        return self.Bf[:, [0, 0, 3]]

    @property
    def C(self) -> np.ndarray:
        """Outputs ``[qm, z]``, ``z`` the tool position [mm] (:data:`TOOL_WEIGHTS_MM`)."""
        C = np.zeros((2, 8))
        C[0, 0] = 1.0
        C[1, 1:4] = TOOL_WEIGHTS_MM
        return C


def fourmass_matrices(p: FourMassParams, k1: float | None = None) -> FourMassMatrices:
    """Matrices of the four-mass model with gear stiffness ``k1``.

    Parameters
    ----------
    p : FourMassParams
        Inertias, stiffnesses, dampings and frictions.
    k1 : float, optional
        Gear spring stiffness (default ``p.k1``; 0 leaves the spring out, for
        simulators that add the nonlinear :func:`gear_torque` as a force).

    Returns
    -------
    FourMassMatrices
        Inertia, stiffness and damping matrices and the first-order ``A``, ``Bf``.

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> m = fourmass_matrices(load_parameter_set("benchmark_nominal"))
    >>> m.A.shape, m.Bf.shape, float(m.stiffness[0, 0])
    ((8, 8), (8, 4), 100.0)
    """
    k1 = p.k1 if k1 is None else float(k1)
    J = np.array([p.Jm, p.J1, p.J2, p.J3])
    f = np.array([p.fm, p.f1, p.f2, p.f3])
    K = np.zeros((4, 4))
    D = np.diag(f)
    for i, (kk, dd) in enumerate(zip((k1, p.k2, p.k3), (p.d1, p.d2, p.d3), strict=True)):
        e = np.zeros(4)
        e[i], e[i + 1] = 1.0, -1.0
        K += kk * np.outer(e, e)
        D += dd * np.outer(e, e)
    Minv = np.diag(1.0 / J)
    A = np.block([[np.zeros((4, 4)), np.eye(4)], [-Minv @ K, -Minv @ D]])
    Bf = np.vstack([np.zeros((4, 4)), Minv])
    return FourMassMatrices(J, K, D, A, Bf)


def fourmass_linear(p: FourMassParams, k1: float | None = None) -> control.StateSpace:
    """Linear four-mass model with gear stiffness ``k1`` (default: ``p.k1``).

    Inputs ``[u, w, v]``, outputs ``[qm, z]``; 8 states; balanced.

    Parameters
    ----------
    p : FourMassParams
        Four-mass parameters (inertias [kg m²], stiffnesses [N m/rad], damping
        [N m s/rad]).
    k1 : float, optional
        Gear stiffness [N m/rad] of the linearisation; ``p.k1`` by default
        (``p.k1_low`` gives the small-deflection model).

    Returns
    -------
    control.StateSpace

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> G = fourmass_linear(load_parameter_set("benchmark_nominal"))
    >>> G.nstates, G.ninputs, G.noutputs
    (8, 3, 2)
    """
    m = fourmass_matrices(p, k1)
    return ssbal(control.ss(m.A, m.B, m.C, np.zeros((2, 3))))
