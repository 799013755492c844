"""The nested motor-link loop as matrices around the torque saturation point.

:func:`loop_matrices` writes the interconnection of
:func:`flexjoint.analysis.loops.nested_loop` (velocity loop inside the position loop,
the position loop closed on the motor angle ``qm``) with the motor torque
``um`` cut open::

    x' = Ax x + Bw w + bu um,      um_cmd = Kt u_c = U x + V w,      y = Cy x

with ``x = [plant; Gc_p; Gc_v]`` states, ``w = [r, tau_load]`` and
``y = [qm, qm', q]``. Closing ``um = um_cmd`` gives the linear nested loop
(:func:`linear_loop`); ``um = sat(um_cmd)`` the loop the simulator integrates.

The plant is the 4-state physics model (4.1)-(4.2) with a second input, a load
torque on the link (``Jl q'' = -f q' + Tl + tau_load``); every block is a
balanced realisation (:func:`flexjoint.lti.ssbal`, controllers given as
transfer functions go through their roots, :func:`flexjoint.lti.zpk_ss`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from ..analysis.loops import LoopBlocks
from ..errors import InputError
from ..lti import continuous_siso_ss, ssbal
from ..models import MotorLinkParams
from ..models.motorlink import motorlink_matrices

__all__ = [
    "LoopMatrices",
    "NestedControllers",
    "controller_ss",
    "controllers_from_design",
    "interconnect",
    "linear_loop",
    "loop_matrices",
    "plant_with_load",
]

Quad = tuple[np.ndarray, np.ndarray, np.ndarray, float]


def controller_ss(name: str, K: Any) -> control.StateSpace:
    """Balanced continuous SISO realisation of a controller (number, TF or SS).

    Parameters
    ----------
    name : str
        Name of the controller, reported in the
        :class:`~flexjoint.errors.InputError` for a bad value (``"Gc_v"``, ``"Gc_p"``).
    K : float or control.LTI
        A finite static gain or a continuous-time SISO system.

    Returns
    -------
    control.StateSpace

    Examples
    --------
    >>> controller_ss("Gc_v", control.tf([2.0], [1.0, 0.0])).nstates
    1
    """
    if isinstance(K, (int, float, np.floating)) and not isinstance(K, bool):
        if not np.isfinite(K):
            raise InputError(name, f"must be finite, got {K!r}")
        return control.ss([], [], [], [[float(K)]])
    if not isinstance(K, control.LTI):
        raise InputError(name, f"must be a number or a python-control LTI, got {type(K).__name__}")
    return continuous_siso_ss(name, K)


@dataclass(frozen=True)
class NestedControllers:
    """A nested loop to simulate: plant parameters, fixed blocks, both
    controllers (continuous; ``Kc`` included), and a name for the outputs.

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> c = NestedControllers(load_parameter_set("comau_axis1"), LoopBlocks(Kt=1.0),
    ...                       control.tf([0.5, 0.5], [1.0, 0.0]), 20.0)
    >>> c.velocity.nstates, c.position.nstates
    (1, 0)
    """

    params: MotorLinkParams
    blocks: LoopBlocks
    velocity: Any
    position: Any
    name: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.params, MotorLinkParams):
            raise InputError("params", f"must be MotorLinkParams, got {type(self.params).__name__}")
        if not isinstance(self.blocks, LoopBlocks):
            raise InputError("blocks", f"must be LoopBlocks, got {type(self.blocks).__name__}")
        object.__setattr__(self, "velocity", controller_ss("Gc_v", self.velocity))
        object.__setattr__(self, "position", controller_ss("Gc_p", self.position))


def controllers_from_design(d: Any) -> NestedControllers:
    """The controllers of a :class:`flexjoint.design.job.NestedDesign` (Kc included).

    Only ``d.config.params``, ``d.config.blocks``, ``d.config.name`` and the
    ``controller`` (a :class:`flexjoint.zpk.Zpk`) of ``d.velocity`` and
    ``d.position`` are read.

    Parameters
    ----------
    d : flexjoint.design.job.NestedDesign
        The result of :func:`flexjoint.design.job.design_nested`.

    Returns
    -------
    NestedControllers

    Examples
    --------
    A stand-in with the attributes that are read (a real design takes seconds):

    >>> from types import SimpleNamespace as NS
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.zpk import Zpk
    >>> cfg = NS(params=load_parameter_set("comau_axis1"), blocks=LoopBlocks(Kt=1.0), name="demo")
    >>> d = NS(config=cfg, velocity=NS(controller=Zpk(0.5, [-1.0], [0.0])),
    ...        position=NS(controller=Zpk(20.0, [], [])))
    >>> c = controllers_from_design(d)
    >>> c.name, c.velocity.nstates, c.position.nstates
    ('demo', 1, 0)
    """
    if d.config.params is None:
        raise InputError(
            "design.config.params", "the simulation needs the physical joint parameters"
        )
    return NestedControllers(
        params=d.config.params,
        blocks=d.config.blocks,
        velocity=d.velocity.controller.to_ss(),
        position=d.position.controller.to_ss(),
        name=d.config.name,
    )


def plant_with_load(p: MotorLinkParams) -> control.StateSpace:
    """(4.1)-(4.2): states ``[qm, qm', q, q']``, inputs ``[um, tau_load]``
    (N m; the load acts on the link), outputs ``[qm, qm', q]``, balanced.

    Parameters
    ----------
    p : MotorLinkParams
        Motor-link parameters (inertias [kg m²], stiffness [N m/rad], damping
        and friction [N m s/rad], gear ratio).

    Returns
    -------
    control.StateSpace

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> P = plant_with_load(load_parameter_set("comau_axis1"))
    >>> P.nstates, P.ninputs, P.noutputs
    (4, 2, 3)
    """
    A, b = motorlink_matrices(p)
    B = np.column_stack([b[:, 0], [0.0, 0.0, 0.0, 1.0 / p.Jl]])
    return ssbal(control.ss(A, B, np.eye(3, 4), np.zeros((3, 2))))


def quad(K: control.StateSpace) -> Quad:
    """``(A, b, c, d)`` of a SISO state-space model (``b``, ``c`` as vectors)."""
    return (
        np.asarray(K.A, float).reshape(K.nstates, K.nstates),
        np.asarray(K.B, float).reshape(K.nstates, 1)[:, 0],
        np.asarray(K.C, float).reshape(1, K.nstates)[0, :],
        float(np.asarray(K.D)[0, 0]),
    )


@dataclass(frozen=True)
class LoopMatrices:
    """``x' = Ax x + Bw w + bu um``, ``um_cmd = U x + V w``, ``y = Cy x``
    (module docstring). With discrete controllers the rows of the controller
    states are the update ``x_c[k+1] = Ax[n_plant:] x[k] + Bw[n_plant:] w[k]``."""

    Ax: np.ndarray
    Bw: np.ndarray
    bu: np.ndarray
    U: np.ndarray
    V: np.ndarray
    Cy: np.ndarray
    n_plant: int

    @property
    def A_closed(self) -> np.ndarray:
        """State matrix of the linear loop ``um = um_cmd``."""
        return self.Ax + np.outer(self.bu, self.U)

    @property
    def B_closed(self) -> np.ndarray:
        """Input matrix (``w = [r, tau_load]``) of the linear loop."""
        return self.Bw + np.outer(self.bu, self.V)


def interconnect(P: control.StateSpace, Kp: Quad, Kv: Quad, b: LoopBlocks) -> LoopMatrices:
    """The interconnection of :func:`flexjoint.analysis.loops.nested_loop`:
    ``e_p = r - qm``, ``r_v = Gc_p e_p``, ``e_v = Gr r_v - Gs Gf qm'``,
    ``um_cmd = Kt Gc_v e_v``; ``Kp``, ``Kv`` are :func:`quad` tuples.

    Parameters
    ----------
    P : control.StateSpace
        The plant of :func:`plant_with_load` (inputs ``[um, tau_load]``,
        outputs ``[qm, qm', q]``).
    Kp, Kv : tuple
        ``(A, b, c, d)`` of the position controller ``Gc_p`` and the velocity
        controller ``Gc_v`` (:func:`quad`).
    b : LoopBlocks
        Fixed blocks ``Kt``, ``Gs``, ``Gf`` and ``Gr``.

    Returns
    -------
    LoopMatrices
        States ordered ``[plant; Gc_p; Gc_v]``.

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> P = plant_with_load(load_parameter_set("comau_axis1"))
    >>> Kv = quad(controller_ss("Gc_v", control.tf([0.5, 0.5], [1.0, 0.0])))
    >>> lp = interconnect(P, quad(controller_ss("Gc_p", 20.0)), Kv, LoopBlocks(Kt=1.0))
    >>> lp.Ax.shape, lp.Bw.shape, lp.n_plant
    ((5, 5), (5, 2), 4)
    >>> bool(np.linalg.eigvals(lp.A_closed).real.max() < 0)  # the linear loop is stable
    True
    """
    Ap, Bp, Cp = np.asarray(P.A), np.asarray(P.B), np.asarray(P.C)
    Akp, bkp, ckp, dkp = Kp
    Akv, bkv, ckv, dkv = Kv
    n0, n1, n2 = Ap.shape[0], Akp.shape[0], Akv.shape[0]
    n = n0 + n1 + n2
    gf = b.Gs * b.Gf
    Z = np.zeros
    # each signal as (row over x, row over w)
    Ep, Fp = np.concatenate([-Cp[0], Z(n1 + n2)]), np.array([1.0, 0.0])
    R, S = np.concatenate([-dkp * Cp[0], ckp, Z(n2)]), dkp * Fp
    Ev, Fv = b.Gr * R - np.concatenate([gf * Cp[1], Z(n1 + n2)]), b.Gr * S
    U = b.Kt * (np.concatenate([Z(n0 + n1), ckv]) + dkv * Ev)
    V = b.Kt * dkv * Fv
    Ax = Z((n, n))
    Ax[:n0, :n0] = Ap
    Ax[n0 : n0 + n1] = np.outer(bkp, Ep)
    Ax[n0 : n0 + n1, n0 : n0 + n1] += Akp
    Ax[n0 + n1 :] = np.outer(bkv, Ev)
    Ax[n0 + n1 :, n0 + n1 :] += Akv
    Bw = np.vstack([Z((n0, 2)), np.outer(bkp, Fp), np.outer(bkv, Fv)])
    Bw[:n0, 1] = Bp[:, 1]
    bu = np.concatenate([Bp[:, 0], Z(n1 + n2)])
    Cy = np.hstack([Cp, Z((3, n1 + n2))])
    return LoopMatrices(Ax=Ax, Bw=Bw, bu=bu, U=U, V=V, Cy=Cy, n_plant=n0)


def loop_matrices(c: NestedControllers) -> LoopMatrices:
    """:func:`interconnect` of the physics plant and the continuous controllers.

    Parameters
    ----------
    c : NestedControllers
        Plant parameters, fixed blocks and both continuous controllers.

    Returns
    -------
    LoopMatrices

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> c = NestedControllers(load_parameter_set("comau_axis1"), LoopBlocks(Kt=1.0),
    ...                       control.tf([0.5, 0.5], [1.0, 0.0]), 20.0)
    >>> lp = loop_matrices(c)
    >>> lp.n_plant, lp.Ax.shape  # 4 plant states + 0 (Gc_p static) + 1 (Gc_v)
    (4, (5, 5))
    """
    return interconnect(plant_with_load(c.params), quad(c.position), quad(c.velocity), c.blocks)


def linear_loop(c: NestedControllers) -> control.StateSpace:
    """The unsaturated closed loop, inputs ``[r, tau_load]``, outputs
    ``[qm, qm', q, um]`` (the loop :func:`flexjoint.simulate.nested.simulate_nested`
    integrates, without the saturation).

    Parameters
    ----------
    c : NestedControllers
        Plant parameters, fixed blocks and both continuous controllers.

    Returns
    -------
    control.StateSpace
        Inputs reference [rad] and load torque [N m]; outputs motor angle
        [rad], motor speed [rad/s], link angle [rad] and motor torque [N m].

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> c = NestedControllers(load_parameter_set("comau_axis1"), LoopBlocks(Kt=1.0),
    ...                       control.tf([0.5, 0.5], [1.0, 0.0]), 20.0)
    >>> T = linear_loop(c)
    >>> T.noutputs, round(float(control.dcgain(T[0, 0])), 9)  # r -> qm, type 1
    (4, 1.0)
    """
    lp = loop_matrices(c)
    C = np.vstack([lp.Cy, lp.U])
    D = np.vstack([np.zeros((3, 2)), lp.V])
    return ssbal(control.ss(lp.A_closed, lp.B_closed, C, D))
