"""Reduced two-mass joint model (equations 2.15-2.18, docs/method.md#two-mass).

States ``x = [qm, qm', q, q']``; input the motor torque ``um``. The motor-angle
plant (2.19) follows; the motor-speed plant (3.1) uses the minimal three-state
realisation ``[qm - q, qm', q']`` because the common position mode is not
observable from a speed.
"""

from __future__ import annotations

from typing import Literal

import control
import numpy as np

from ..errors import InputError
from ..lti import ssbal
from .params import TwoMassParams

__all__ = ["twomass_matrices", "twomass_ss"]


def twomass_matrices(p: TwoMassParams) -> tuple[np.ndarray, np.ndarray]:
    """``A`` and ``B`` of (2.15-2.16) in the study's state order.

    Parameters
    ----------
    p : TwoMassParams
        Motor and load inertias ``Jm``, ``J`` [kg m²], stiffness ``k`` [N m/rad],
        damping ``d`` [N m s/rad] and frictions ``fm``, ``f`` [N m s/rad].

    Returns
    -------
    A, B : numpy.ndarray
        The ``(4, 4)`` state matrix and ``(4, 1)`` input matrix (input: motor
        torque [N m]).

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> A, B = twomass_matrices(load_parameter_set("benchmark_nominal").reduced())
    >>> A.shape, float(B[1, 0])
    ((4, 4), 200.0)
    """
    Jm, J, k, d, fm, f = p.Jm, p.J, p.k, p.d, p.fm, p.f
    A = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [-k / Jm, -(fm + d) / Jm, k / Jm, d / Jm],
            [0.0, 0.0, 0.0, 1.0],
            [k / J, d / J, -k / J, -(f + d) / J],
        ]
    )
    B = np.array([[0.0], [1.0 / Jm], [0.0], [0.0]])
    return A, B


def twomass_ss(p: TwoMassParams, output: Literal["angle", "speed"] = "angle") -> control.StateSpace:
    """State-space plant from motor torque to motor angle or motor speed.

    Parameters
    ----------
    p : TwoMassParams
    output : {"angle", "speed"}
        ``"angle"``: (2.17), 4 states. ``"speed"``: (2.18) on the minimal
        3-state realisation (deflection ``qm - q``, ``qm'``, ``q'``).

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> G = twomass_ss(load_parameter_set("benchmark_nominal").reduced(), "speed")
    >>> G.nstates
    3
    """
    if output == "angle":
        A, B = twomass_matrices(p)
        C = np.array([[1.0, 0.0, 0.0, 0.0]])
        return ssbal(control.ss(A, B, C, [[0.0]]))
    if output == "speed":
        Jm, J, k, d, fm, f = p.Jm, p.J, p.k, p.d, p.fm, p.f
        A = np.array(
            [
                [0.0, 1.0, -1.0],
                [-k / Jm, -(fm + d) / Jm, d / Jm],
                [k / J, d / J, -(f + d) / J],
            ]
        )
        B = np.array([[0.0], [1.0 / Jm], [0.0]])
        C = np.array([[0.0, 1.0, 0.0]])
        return ssbal(control.ss(A, B, C, [[0.0]]))
    raise InputError("output", f"must be 'angle' or 'speed', got {output!r}")
