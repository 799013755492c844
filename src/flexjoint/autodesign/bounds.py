"""Physical bounds of the problem: what the torque limit allows the rated move.

A rise-time spec and a torque limit conflict when no controller, however
tuned, can move the joint fast enough.  The estimate treats the joint as a rigid
inertia ``J = Jm + Jl / Kr^2`` (motor side) driven by the torque ``Kt u`` with
``|u| <= u_max`` and moving the rated step ``A`` rest to rest without
overshoot.  The fastest such move is bang-bang: full torque for half the
distance, full braking for the other half, so ``q(t) = a t^2 / 2`` with ``a =
Kt u_max / J`` up to ``t = sqrt(A / a)``.  It crosses ``0.1 A`` at
``sqrt(0.2 A / a)`` and ``0.9 A`` symmetrically before the end at ``2 sqrt(A /
a)``, so its 10-90 % rise time is

    t_r = (2 - 2 sqrt(0.2)) sqrt(A J / (Kt u_max)),

and a rise time ``t_r`` needs at least ``u = (2 - 2 sqrt(0.2))^2 A J / (Kt t_r^2)``.
Friction and the elastic link only add to that need, so it is an optimistic
(lower) estimate.  The worst plant of the box is the one with the largest
``J / Kt``: ``Jl,max``, the largest ``Jm``, the smallest ``Kr`` and ``Kt``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .spec import AutodesignSpec

__all__ = ["BANG_BANG", "TorqueBound", "torque_bound"]

#: ``(2 - 2 sqrt(0.2))^2``: the rest-to-rest bang-bang factor of the 10-90 % rise time.
BANG_BANG = (2.0 - 2.0 * math.sqrt(0.2)) ** 2


@dataclass(frozen=True)
class TorqueBound:
    """The rigid-inertia bang-bang estimate at the worst plant (module docstring).

    Parameters
    ----------
    J : float
        Total inertia on the motor side at the worst plant [kg m²].
    kt : float
        Smallest actuator gain of the box.
    plant : str
        The worst plant's parameters.
    amplitude : float
        Rated step [rad].
    torque_limit : float
        ``u_max`` [N m].
    rise_time : float or None
        The spec [s] (``None``: no rise-time spec).
    torque_needed : float or None
        Torque the rise-time spec needs [N m].
    fastest_rise_time : float
        The fastest 10-90 % rise time the torque limit allows [s].
    """

    J: float
    kt: float
    plant: str
    amplitude: float
    torque_limit: float
    rise_time: float | None
    torque_needed: float | None
    fastest_rise_time: float

    @property
    def feasible(self) -> bool:
        """False when the rise-time spec needs more than the torque limit."""
        return self.torque_needed is None or self.torque_needed <= self.torque_limit

    def sentence(self) -> str:
        """The estimate in words (the infeasibility statement quotes it).

        Examples
        --------
        >>> from flexjoint.autodesign.spec import load_autodesign
        >>> s = load_autodesign(None, ["position.requirements.rise_time_max=0.005"])
        >>> torque_bound(s).sentence()[:60]
        'rise time 0.005 s of the rated 0.1 rad step needs about 341 '
        """
        fast = f"the fastest rise time the limit allows is about {self.fastest_rise_time:.3g} s"
        if self.rise_time is None:
            return f"{fast} (rigid-inertia bang-bang estimate at {self.plant})"
        return (
            f"rise time {self.rise_time:.3g} s of the rated {self.amplitude:.3g} rad step "
            f"needs about {self.torque_needed:.3g} N m at Jl,max (rigid-inertia bang-bang "
            f"estimate at {self.plant}); the limit is {self.torque_limit:.3g} N m, and {fast}"
        )


def torque_bound(spec: AutodesignSpec) -> TorqueBound:
    """The bang-bang torque and rise-time estimate of the module docstring.

    Parameters
    ----------
    spec : AutodesignSpec
        The problem (range, box, drive, rise-time spec).

    Returns
    -------
    TorqueBound

    Examples
    --------
    >>> from flexjoint.autodesign.spec import default_autodesign
    >>> b = torque_bound(default_autodesign())
    >>> b.feasible, round(b.torque_needed, 3), round(b.fastest_rise_time, 4)
    (True, 0.213, 0.0185)
    """
    p, box = spec.params, spec.box
    jm = box.get("Jm", (p.Jm, p.Jm))[1]
    kr = box.get("Kr", (p.Kr, p.Kr))[0]
    kt = box.get("Kt", (spec.kt, spec.kt))[0]
    J = jm + spec.jl_max / kr**2
    A, u = spec.step_amplitude, spec.torque_limit
    tr = spec.rise_time_max
    need = None if tr is None else BANG_BANG * A * J / (kt * tr**2)
    fastest = math.sqrt(BANG_BANG * A * J / (kt * u))
    plant = f"Jl={spec.jl_max:.6g} Jm={jm:.6g} Kr={kr:.6g} Kt={kt:.6g}, J={J:.4g} kg m^2"
    return TorqueBound(J, kt, plant, A, u, tr, need, fastest)
