"""Anti-windup for the nested COMAU loop: the schemes of
:mod:`flexjoint.simulate.antiwindup` applied to both controllers at once.

The nested loop of :mod:`flexjoint.simulate.loop` is one controller from the
reference and the plant outputs to the torque command: its states are the
stacked position and velocity controller states ``x_c = [Gc_p; Gc_v]``,
``x_c' = A_c x_c + (coupling to the plant) + B_r r`` and ``um_cmd = C_c x_c +
(plant terms) + D_r r``. The anti-windup gain acts on all of ``x_c``, so the
position controller (which would otherwise keep asking for speed the
saturated velocity loop cannot give) is corrected as well as the velocity
controller:

* ``"back-calculation"``: the integrator modes of ``A_c`` (the velocity
  controller's integrator);
* ``"conditioning"``: Hanus on the reference input ``r`` (the realisable
  reference; both controllers are strictly proper, so ``D_r`` is regularised);
* ``"observer"``: the Riccati observer gain of ``(A_c, C_c)``;
* ``"lmi"``: the sector-condition gain (:mod:`flexjoint.simulate.antiwindup_lmi`),
  for the step amplitude simulated (regional) or globally;
* ``"auto"``: :data:`AUTO_SCHEME`, conditioning, the scheme that meets the
  chapter-4 overshoot requirement on the default design under the +-25 N m
  limit with the fastest response (docs/method.md#anti-windup); when the
  controller's reference channel is not minimum phase (no conditioned
  controller is stable), the observer form.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import InputError
from .antiwindup import (
    SCHEMES,
    AntiWindup,
    back_calculation_gain,
    conditioning_gain,
    observer_gain,
)
from .loop import LoopMatrices

__all__ = ["AUTO_SCHEME", "OBSERVER_RHO", "controller_part", "nested_antiwindup"]

#: What ``"auto"`` resolves to for the nested loop (module docstring).
AUTO_SCHEME = "conditioning"
#: ``rho`` of the observer scheme for the nested loop, relative to ``||C_c||^2``.
OBSERVER_RHO = 1e-4


def controller_part(lp: LoopMatrices) -> dict[str, Any]:
    """The controller rows of a :class:`~flexjoint.simulate.loop.LoopMatrices`.

    Parameters
    ----------
    lp : LoopMatrices
        The nested loop (continuous, or with discrete controller rows).

    Returns
    -------
    dict
        ``A`` (``A_c``), ``B`` (columns: coupling to each plant state, then
        ``r``, ``tau_load``), ``C`` (``C_c`` as a 1 x n row), ``D`` (the
        matching row of ``um_cmd``) and ``r_column`` (index of ``r`` in ``B``).

    Examples
    --------
    >>> import control
    >>> from flexjoint.analysis.loops import LoopBlocks
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.simulate.loop import NestedControllers, loop_matrices
    >>> c = NestedControllers(load_parameter_set("comau_axis1"), LoopBlocks(Kt=1.0),
    ...                       control.tf([0.5, 0.5], [1.0, 0.0]), 20.0)
    >>> part = controller_part(loop_matrices(c))
    >>> part["A"].shape, part["B"].shape, part["r_column"]
    ((1, 1), (1, 6), 4)
    """
    n0 = lp.n_plant
    A = lp.Ax[n0:, n0:]
    B = np.hstack([lp.Ax[n0:, :n0], lp.Bw[n0:]])
    C = lp.U[n0:].reshape(1, -1)
    D = np.concatenate([lp.U[:n0], lp.V]).reshape(1, -1)
    return {"A": A, "B": B, "C": C, "D": D, "r_column": n0}


def nested_antiwindup(
    lp: LoopMatrices,
    scheme: str,
    *,
    dt: float = 0.0,
    amplitude: float | None = None,
    limit: float = math.inf,
    options: dict[str, Any] | None = None,
) -> AntiWindup | None:
    """The anti-windup gain of the nested loop's controller states for ``scheme``.

    Parameters
    ----------
    lp : LoopMatrices
        The nested loop (controller rows continuous, or discrete updates when ``dt > 0``).
    scheme : str
        One of :data:`flexjoint.simulate.antiwindup.SCHEMES`.
    dt : float
        Controller sample time (s); 0: continuous controllers.
    amplitude : float, optional
        Step height (rad) the ``"lmi"`` scheme is certified for; None: globally.
    limit : float
        Torque limit (N m) (``"lmi"``).
    options : dict, optional
        ``tracking_time`` (back-calculation), ``delta`` (conditioning),
        ``rho`` (observer, absolute).

    Returns
    -------
    AntiWindup or None
        None for ``"none"``, for a loop without controller states, or with
        no saturation (``limit`` infinite and ``"lmi"``).

    Raises
    ------
    InputError
        ``antiwindup``: the scheme does not apply to this controller (reason in
        the message), or no certified gain exists (``"lmi"``).

    Examples
    --------
    >>> import control
    >>> from flexjoint.analysis.loops import LoopBlocks
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.simulate.loop import NestedControllers, loop_matrices
    >>> c = NestedControllers(load_parameter_set("comau_axis1"), LoopBlocks(Kt=1.0),
    ...                       control.tf([0.5, 0.5], [1.0, 0.0]), 20.0)
    >>> aw = nested_antiwindup(loop_matrices(c), "back-calculation")
    >>> aw.scheme, round(aw.details["tracking_time"], 6)  # PI 0.5 + 0.5/s, Kp = 20 * 0.5: Tt = Ti
    ('back-calculation', 1.0)
    """
    if scheme not in SCHEMES:
        raise InputError("antiwindup", f"must be one of {', '.join(SCHEMES)}, got {scheme!r}")
    opts = dict(options or {})
    if scheme == "none" or lp.Ax.shape[0] == lp.n_plant:
        return None
    chosen = AUTO_SCHEME if scheme == "auto" else scheme
    k = controller_part(lp)
    A, B, C, D = k["A"], k["B"], k["C"], k["D"]
    rc = k["r_column"]
    where = "auto -> " if scheme == "auto" else ""
    if chosen == "back-calculation":
        gain, Tt = back_calculation_gain(
            A, B[:, rc : rc + 1], C, D[:, rc], tracking_time=opts.get("tracking_time"), dt=dt
        )
        note = f"{where}back-calculation on the integrator modes, tracking time {Tt:.4g} s"
        details: dict[str, Any] = {"tracking_time": Tt}
    elif chosen == "conditioning":
        try:
            gain, delta = conditioning_gain(A, B, C, D, column=rc, delta=opts.get("delta"), dt=dt)
        except InputError:
            if scheme != "auto":
                raise
            return nested_antiwindup(lp, "observer", dt=dt, options=opts)
        note = f"{where}conditioning (Hanus) on the reference, D_r = {delta:.4g} N m/rad"
        details = {"delta": delta}
    elif chosen == "observer":
        rho = opts.get("rho", OBSERVER_RHO * float(np.sum(C * C)))
        gain, poles = observer_gain(A, B, C, rho=rho, dt=dt)
        slowest = float(np.max(np.abs(poles))) if dt > 0 else float(np.max(poles.real))
        note = (
            f"{where}observer form, Riccati gain (rho = {rho:.4g}); "
            f"{'largest |z|' if dt > 0 else 'slowest pole real part'} of A - L C: {slowest:.4g}"
        )
        details = {"rho": rho, "poles": [[float(p.real), float(p.imag)] for p in poles]}
    else:  # lmi
        from .antiwindup_lmi import nested_lmi_gain

        return nested_lmi_gain(lp, limit=limit, amplitude=amplitude, dt=dt, label=where)
    return AntiWindup(chosen, gain, dt, note, details)
