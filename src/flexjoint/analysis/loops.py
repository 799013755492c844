"""Nested velocity / position loops, formed in state space (docs/method.md#loops).

Velocity loop (Fig. 4.4 of the study)::

    r_v -> Gr -> (+) -> Gc_v -> Ga = Kt -> Gp -> qm'
                  ^(-)                          |
                  +------- Gf <- Gs <-----------+

    L_v = Ga Gc_v Gp Gs Gf,   S_v = 1 / (1 + L_v),
    T_v = Gr Ga Gc_v Gp / (1 + L_v)     (reference -> motor speed)

With ``Gs Gf = 1`` (``Gf = 1/(Kd Gs)``, ``Kd = 1``) and ``Gr = 1``, ``T_v`` equals
``L_v / (1 + L_v)`` as in the study. Position loop: plant ``T_v / s`` (motor
angle), ``L_p = Gc_p T_v / s``, unity feedback. Link angle ``q = Gpl qm``.

Every closed loop is a state-space interconnection of the blocks' own
realisations (``control.feedback`` / ``control.series`` on ``StateSpace``), so
a near pole-zero cancellation stays visible in the closed-loop ``A`` matrix and
internal stability is judged from its eigenvalues.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np
import scipy.linalg as la

from ..errors import InputError, check_positive
from ..lti import as_ss, is_stable, ssbal

__all__ = [
    "Loop",
    "LoopBlocks",
    "NestedLoop",
    "integrator",
    "nested_loop",
    "position_loop",
    "velocity_loop",
]


def integrator() -> control.StateSpace:
    """The pure integrator ``1/s`` as a one-state model.

    Examples
    --------
    >>> integrator().poles().tolist()
    [0j]
    """
    return control.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]])


def _block(name: str, value: float | control.LTI) -> control.StateSpace:
    if isinstance(value, (int, float, np.floating)):
        if isinstance(value, bool) or not math.isfinite(float(value)):
            raise InputError(name, f"must be a finite number or an LTI block, got {value!r}")
        return control.ss([], [], [], [[float(value)]])
    if isinstance(value, control.LTI):
        if value.ninputs != 1 or value.noutputs != 1:
            raise InputError(name, "must be a SISO block")
        if isinstance(value, control.TransferFunction):
            num = np.trim_zeros(np.atleast_1d(np.squeeze(value.num[0][0])), "f")
            den = np.trim_zeros(np.atleast_1d(np.squeeze(value.den[0][0])), "f")
            if num.size > den.size:
                raise InputError(name, "improper transfer function (more zeros than poles)")
        return as_ss(value, minimal=False)
    raise InputError(
        name, f"must be a number or a python-control LTI object, got {type(value).__name__}"
    )


@dataclass(frozen=True)
class LoopBlocks:
    """Fixed blocks of the velocity loop (Fig. 4.4).

    Parameters
    ----------
    Kt : float
        Actuator gain ``Ga`` (motor torque constant) [N m per command unit].
    Gs : float
        Speed sensor gain (default ``1/(2 pi)``).
    Kd : float
        Desired DC loop gain of the measurement path; ``Gf = 1/(Kd Gs)``.
    Gr : float
        Reference filter (default 1).
    Kt_note : str
        Where the value of ``Kt`` comes from (reported in outputs).

    Examples
    --------
    >>> b = LoopBlocks(Kt=1.0536)
    >>> round(b.Gs * b.Gf, 12)
    1.0
    """

    Kt: float
    Gs: float = 1.0 / (2.0 * math.pi)
    Kd: float = 1.0
    Gr: float = 1.0
    Kt_note: str = ""
    Gf: float = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "Kt", check_positive("blocks.Kt", self.Kt))
        object.__setattr__(self, "Gs", check_positive("blocks.Gs", self.Gs))
        object.__setattr__(self, "Kd", check_positive("blocks.Kd", self.Kd))
        object.__setattr__(self, "Gr", check_positive("blocks.Gr", self.Gr))
        object.__setattr__(self, "Gf", 1.0 / (self.Kd * self.Gs))

    @property
    def loop_gain(self) -> float:
        """``Kt Gs Gf``: the constant factor the blocks put into ``L_v``."""
        return self.Kt * self.Gs * self.Gf


@dataclass(frozen=True)
class Loop:
    """One closed loop: open loop ``L``, ``S``, ``T`` and the stability verdict.

    ``closed_loop`` is the interconnection with every block state (controller,
    plant, filters); ``stable`` and ``poles`` come from its ``A`` matrix.
    """

    L: control.StateSpace
    S: control.StateSpace
    T: control.StateSpace
    closed_loop: control.StateSpace
    stable: bool
    poles: np.ndarray

    def require_stable(self, what: str = "closed loop") -> None:
        """Raise :class:`InputError` listing the unstable poles if unstable."""
        if not self.stable:
            bad = self.poles[self.poles.real >= 0]
            raise InputError(
                what, f"is not internally stable; unstable poles: {np.round(bad, 6).tolist()}"
            )


def _close(
    forward: control.StateSpace, feedback_path: control.StateSpace, pre: control.StateSpace
) -> Loop:
    L = ssbal(control.series(forward, feedback_path))
    cl = control.feedback(forward, feedback_path, sign=-1)
    T = ssbal(control.series(pre, cl))
    # S = 1/(1+L): the error at the loop's summing junction per unit input
    S = ssbal(control.feedback(control.ss([], [], [], [[1.0]]), L, sign=-1))
    A = T.A
    poles = la.eigvals(A) if A.size else np.array([], dtype=complex)
    return Loop(L=L, S=S, T=T, closed_loop=T, stable=is_stable(T), poles=poles)


def velocity_loop(Gp: control.LTI, Gc: control.LTI, blocks: LoopBlocks) -> Loop:
    """Velocity loop around the motor-speed plant ``Gp`` (torque -> speed).

    Parameters
    ----------
    Gp : control.LTI
        Motor-side plant, motor torque [N m] to motor speed [rad/s] (e.g.
        :func:`flexjoint.models.motorlink_ss`).
    Gc : control.LTI or float
        Velocity controller ``Gc_v``.
    blocks : LoopBlocks
        The fixed blocks: actuator gain ``Kt``, sensor ``Gs``, filter ``Gf`` and
        reference filter ``Gr``.

    Returns
    -------
    Loop
        ``L_v``, ``S_v``, ``T_v`` (reference to motor speed) and the internal
        stability verdict of the whole interconnection.

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set, motorlink_ss
    >>> from flexjoint.lti import zpk
    >>> Gp = motorlink_ss(load_parameter_set("comau_axis1"))
    >>> loop = velocity_loop(Gp, zpk(5.0, [], [0.0]), LoopBlocks(Kt=1.0))
    >>> loop.stable
    True
    """
    Gp_ss = _block("Gp", Gp)
    Gc_ss = _block("Gc_v", Gc)
    forward = control.series(Gc_ss, _block("Ga", blocks.Kt), Gp_ss)
    feedback_path = _block("Gs*Gf", blocks.Gs * blocks.Gf)
    return _close(forward, feedback_path, _block("Gr", blocks.Gr))


def position_loop(T_v: control.LTI, Gc: control.LTI) -> Loop:
    """Position loop: plant ``T_v / s``, controller ``Gc``, unity feedback.

    Parameters
    ----------
    T_v : control.LTI
        Closed velocity loop, reference to motor speed [rad/s] (``Loop.T`` of
        :func:`velocity_loop`); the position plant is ``T_v / s``.
    Gc : control.LTI or float
        Position controller ``Gc_p``.

    Returns
    -------
    Loop
        ``L_p = Gc_p T_v / s``, ``S_p``, ``T_p`` and the stability verdict.

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> position_loop(zpk(10.0, [], [-10.0]), 2.0).stable
    True
    """
    plant = control.series(_block("T_v", T_v), integrator())
    forward = control.series(_block("Gc_p", Gc), plant)
    one = control.ss([], [], [], [[1.0]])
    return _close(forward, one, one)


@dataclass(frozen=True)
class NestedLoop:
    """Velocity loop inside a position loop, and optionally the link output.

    Attributes
    ----------
    velocity, position : Loop
    link : control.StateSpace or None
        Position reference -> link angle, ``T_p`` in series with ``Gpl``
        (scaled by ``Kr`` when ``link_scale`` is set so a unit motor step
        reads as a unit link step).
    """

    velocity: Loop
    position: Loop
    link: control.StateSpace | None
    stable: bool


def nested_loop(
    Gp: control.LTI,
    Gc_v: control.LTI,
    Gc_p: control.LTI,
    blocks: LoopBlocks,
    Gpl: control.LTI | None = None,
    link_scale: float = 1.0,
) -> NestedLoop:
    """Both loops of docs/method.md#loops, formed in state space from the blocks.

    Parameters
    ----------
    Gp : LTI
        Motor-speed plant (torque -> ``qm'``).
    Gc_v, Gc_p : LTI
        Velocity and position controllers.
    blocks : LoopBlocks
    Gpl : LTI, optional
        Motor angle -> link angle; gives ``NestedLoop.link``.
    link_scale : float
        Factor applied to the link output (e.g. the gear ratio ``Kr`` to read
        the link angle on the motor side).

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> nl = nested_loop(zpk(1.0, [], [-1.0]), zpk(20.0, [-1.0], [0.0]), 5.0, LoopBlocks(Kt=1.0))
    >>> nl.stable
    True
    """
    v = velocity_loop(Gp, Gc_v, blocks)
    p = position_loop(v.T, Gc_p)
    link = None
    if Gpl is not None:
        link = ssbal(control.series(p.T, _block("Gpl", Gpl), _block("link_scale", link_scale)))
    stable = v.stable and p.stable and (link is None or is_stable(link))
    return NestedLoop(velocity=v, position=p, link=link, stable=stable)
