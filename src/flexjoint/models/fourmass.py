"""Four-mass benchmark model of a robot axis (equations 2.1-2.4, docs/robot-benchmark.md#model).

The gear spring is piecewise linear (:func:`gear_torque`); the linear model used
for design takes the high stiffness ``k1`` (the benchmark's reference model).
State order: ``[qm, q1, q2, q3, qm', q1', q2', q3']``; inputs ``[u, w, v]``
(motor torque, motor disturbance, tool disturbance); outputs ``qm`` and the tool
position ``z`` [mm].
"""

from __future__ import annotations

import control
import numpy as np

from ..lti import ssbal
from .params import FourMassParams

__all__ = ["TOOL_WEIGHTS_MM", "fourmass_linear", "gear_breakpoints", "gear_torque"]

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


def fourmass_linear(p: FourMassParams, k1: float | None = None) -> control.StateSpace:
    """Linear four-mass model with gear stiffness ``k1`` (default: ``p.k1``).

    Inputs ``[u, w, v]``, outputs ``[qm, z]``; 8 states; balanced.

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> G = fourmass_linear(load_parameter_set("benchmark_nominal"))
    >>> G.nstates, G.ninputs, G.noutputs
    (8, 3, 2)
    """
    k1 = p.k1 if k1 is None else float(k1)
    J = np.array([p.Jm, p.J1, p.J2, p.J3])
    f = np.array([p.fm, p.f1, p.f2, p.f3])
    ks = [k1, p.k2, p.k3]
    ds = [p.d1, p.d2, p.d3]
    K = np.zeros((4, 4))
    Dm = np.diag(f)
    for i, (kk, dd) in enumerate(zip(ks, ds, strict=True)):
        e = np.zeros(4)
        e[i], e[i + 1] = 1.0, -1.0
        K += kk * np.outer(e, e)
        Dm += dd * np.outer(e, e)
    Minv = np.diag(1.0 / J)
    A = np.block([[np.zeros((4, 4)), np.eye(4)], [-Minv @ K, -Minv @ Dm]])
    Bf = np.zeros((4, 3))
    Bf[0, 0] = Bf[0, 1] = 1.0  # u and w act on the motor
    Bf[3, 2] = 1.0  # v acts on the last mass
    B = np.vstack([np.zeros((4, 3)), Minv @ Bf])
    C = np.zeros((2, 8))
    C[0, 0] = 1.0
    C[1, 1:4] = TOOL_WEIGHTS_MM
    return ssbal(control.ss(A, B, C, np.zeros((2, 3))))
