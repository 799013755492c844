"""Industrial motor-link model with gear ratio (equations 4.1-4.2, docs/method.md#motor-link).

    Jm qm'' = um - fm qm' - Tl / Kr,    Jl q'' = -f q' + Tl,
    Tl = K (qm/Kr - q) + d (qm'/Kr - q')

Outputs are the motor angle ``qm``, the motor speed ``qm'`` and the link angle
``q``. The speed plant uses the minimal 3-state realisation (link-side
deflection, motor speed, link speed): the rigid-body position mode is not
observable from a speed (docs/method.md#motor-link). The model spans ten decades
(K ~ 7e6 next to Jm ~ 1e-2), so every realisation is balanced.
"""

from __future__ import annotations

from typing import Literal

import control
import numpy as np

from ..errors import InputError
from ..lti import ssbal
from .params import MotorLinkParams

__all__ = ["motor_to_link_ss", "motorlink_matrices", "motorlink_ss"]

Output = Literal["qm", "qm_dot", "q", "all"]


def motorlink_matrices(p: MotorLinkParams) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of (4.1)-(4.2) with states ``[qm, qm', q, q']`` and input ``um``.

    Parameters
    ----------
    p : MotorLinkParams
        Motor and link inertias ``Jm``, ``Jl`` [kg m²], frictions ``fm``, ``f``
        [N m s/rad], joint stiffness ``K`` [N m/rad], damping ``d``
        [N m s/rad] and gear ratio ``Kr``.

    Returns
    -------
    A, B : numpy.ndarray
        The ``(4, 4)`` state matrix and ``(4, 1)`` input matrix (input: motor
        torque [N m]).

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> A, B = motorlink_matrices(load_parameter_set("comau_axis1"))
    >>> A.shape, B.shape
    ((4, 4), (4, 1))
    """
    Jm, Jl, fm, f, K, Kr, d = p.Jm, p.Jl, p.fm, p.f, p.K, p.Kr, p.d
    A = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [-K / (Kr**2 * Jm), -(fm + d / Kr**2) / Jm, K / (Kr * Jm), d / (Kr * Jm)],
            [0.0, 0.0, 0.0, 1.0],
            [K / (Kr * Jl), d / (Kr * Jl), -K / Jl, -(f + d) / Jl],
        ]
    )
    B = np.array([[0.0], [1.0 / Jm], [0.0], [0.0]])
    return A, B


def motorlink_ss(p: MotorLinkParams, output: Output = "qm_dot") -> control.StateSpace:
    """State-space plant from motor torque ``um`` [N m].

    Parameters
    ----------
    p : MotorLinkParams
    output : {"qm", "qm_dot", "q", "all"}
        ``"qm_dot"`` (default): motor speed, minimal 3-state model (velocity
        plant (4.3)). ``"qm"`` / ``"q"``: motor / link angle, 4 states.
        ``"all"``: outputs ``[qm, qm', q]`` from the 4-state model.

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> G = motorlink_ss(load_parameter_set("comau_axis1"))
    >>> G.nstates, round(float((G.C @ G.B)[0, 0]), 3)  # high-frequency gain 1/Jm
    (3, 73.529)
    """
    if output == "qm_dot":
        Jm, Jl, fm, f, K, Kr, d = p.Jm, p.Jl, p.fm, p.f, p.K, p.Kr, p.d
        # states [delta = qm/Kr - q, qm', q']
        A = np.array(
            [
                [0.0, 1.0 / Kr, -1.0],
                [-K / (Kr * Jm), -(fm + d / Kr**2) / Jm, d / (Kr * Jm)],
                [K / Jl, d / (Kr * Jl), -(f + d) / Jl],
            ]
        )
        B = np.array([[0.0], [1.0 / Jm], [0.0]])
        C = np.array([[0.0, 1.0, 0.0]])
        return ssbal(control.ss(A, B, C, [[0.0]]))
    A, B = motorlink_matrices(p)
    rows = {"qm": [1.0, 0, 0, 0], "q": [0, 0, 1.0, 0]}
    if output in rows:
        C = np.array([rows[output]])
    elif output == "all":
        C = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 0]])
    else:
        raise InputError("output", f"must be one of 'qm', 'qm_dot', 'q', 'all'; got {output!r}")
    return ssbal(control.ss(A, B, C, np.zeros((C.shape[0], 1))))


def motor_to_link_ss(p: MotorLinkParams) -> control.StateSpace:
    """Motor angle -> link angle, ``Gpl(s)`` of (4.26), from the link equation
    ``Jl q'' + (f + d) q' + K q = (d s + K) qm / Kr``.

    Parameters
    ----------
    p : MotorLinkParams
        Link inertia ``Jl`` [kg m²], friction ``f`` [N m s/rad], stiffness ``K``
        [N m/rad], damping ``d`` [N m s/rad] and gear ratio ``Kr``.

    Returns
    -------
    control.StateSpace
        Two states; input motor angle [rad], output link angle [rad].

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> G = motor_to_link_ss(load_parameter_set("comau_axis1"))
    >>> round(float(control.dcgain(G)) * 191.35, 6)  # static: q = qm / Kr
    1.0
    """
    Jl, f, K, Kr, d = p.Jl, p.f, p.K, p.Kr, p.d
    A = np.array([[0.0, 1.0], [-K / Jl, -(f + d) / Jl]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[K / (Kr * Jl), d / (Kr * Jl)]])
    return ssbal(control.ss(A, B, C, [[0.0]]))
