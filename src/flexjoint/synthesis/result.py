"""The records of an H-infinity synthesis: a solver's raw output and the verified result."""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from .plant import GeneralizedPlant
from .verify import Verification

__all__ = ["HinfResult", "SolverSolution"]


@dataclass(frozen=True, eq=False)
class SolverSolution:
    """Raw output of one solver (:func:`.lmi.solve_lmi`,
    :func:`.central.solve_central`, :func:`.riccati.solve_riccati`), not yet
    verified; :func:`flexjoint.synthesis.hinfsyn` verifies it and returns a
    :class:`HinfResult`.

    Attributes
    ----------
    controller : control.StateSpace
        ``u = K y`` in the caller's plant coordinates.
    gamma_opt : float
        The solver's optimal γ (LMI minimum or Riccati bisection).
    gamma_design : float
        The γ the controller was built at (``relax·γ_opt`` or a user bound);
        the bound the verification checks.
    solver_time : float
        Wall time of the solver proper (s).
    notes : tuple of str
        What the solver did (scalings, regularisation, relaxation).
    synthesis_plant : GeneralizedPlant or None
        The plant the Riccati equations were solved for, after ε
        regularisation (and, for the central solver, the δ shift); ``None``
        for the LMI solver, which solves the plant as given.  The controller
        is always verified on the original plant.

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> from flexjoint.synthesis.lmi import solve_lmi
    >>> from flexjoint.synthesis.plant import mixsyn_plant
    >>> sol = solve_lmi(mixsyn_plant(zpk(1.0, [], [-1.0]), zpk(0.5, [-1.0], [-1e-3]), None, 0.5))
    >>> type(sol).__name__, sol.synthesis_plant is None, bool(sol.gamma_design > sol.gamma_opt)
    ('SolverSolution', True, True)
    """

    controller: control.StateSpace
    gamma_opt: float
    gamma_design: float
    solver_time: float
    notes: tuple[str, ...]
    synthesis_plant: GeneralizedPlant | None = None


@dataclass(frozen=True, eq=False)
class HinfResult:
    """A verified H-infinity controller and how it was obtained.

    Attributes
    ----------
    controller : control.StateSpace
        ``u = K y``.
    gamma : float
        Achieved ``‖Tzw‖∞``, re-measured independently (see :mod:`.verify`).
    gamma_opt : float
        The solver's optimal (LMI) or bisection (Riccati) γ; a lower bound up to
        solver accuracy.
    solver : str
        ``"lmi"``, ``"central"``, ``"lmi-central"`` or ``"riccati"``.
    plant : GeneralizedPlant
        The plant the controller was designed for (before any ε regularisation).
    closed_loop : control.StateSpace
        ``Tzw = Fl(plant, controller)``.
    verification : Verification
    notes : tuple of str
        What the solver did (regularisation, relaxation, scalings).
    solve_time : float
        Wall time of the solver proper (s).

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> from flexjoint.synthesis import mixsyn
    >>> r = mixsyn(zpk(1.0, [], [-1.0]), zpk(0.5, [-1.0], [-1e-3]), None, 0.5)
    >>> r.solver, r.verification.passed, bool(r.gamma <= 1.02 * r.gamma_opt * (1 + 1e-5))
    ('lmi', True, True)
    """

    controller: control.StateSpace
    gamma: float
    gamma_opt: float
    solver: str
    plant: GeneralizedPlant
    closed_loop: control.StateSpace
    verification: Verification
    notes: tuple[str, ...]
    solve_time: float

    def summary(self) -> str:
        """A few readable lines: γ values, controller order and poles, notes."""
        poles = (
            np.sort_complex(np.linalg.eigvals(self.controller.A)) if self.controller.nstates else []
        )
        pstr = ", ".join(f"{p:.4g}" for p in poles) if len(poles) else "none"
        lines = [
            f"H-infinity synthesis ({self.solver}), z = [{'; '.join(self.plant.z_names)}]",
            f"  gamma (re-measured) = {self.gamma:.6g}, gamma_opt = {self.gamma_opt:.6g}, "
            f"ratio = {self.gamma / self.gamma_opt:.4f}",
            f"  controller: {self.controller.nstates} states, poles {pstr}",
            f"  verification: {self.verification.message}",
            f"  solve time: {self.solve_time:.3g} s",
        ]
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)
