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
        The solver's own estimate of the optimal γ (LMI minimum or Riccati
        bisection) of the problem it solved — after any ε regularisation or
        δ shift, so *not* a certified bound on the problem as given (that is
        ``gamma_lower``).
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
    gamma_lower : float
        A certified lower bound on the optimal H∞ norm of the problem as given
        (no regularisation, no shift), ``nan`` when none is certified; see
        :mod:`.bounds` and ``docs/method.md#gamma-interval``.
    gamma_lower_method : str
        One sentence: how ``gamma_lower`` was certified, or why it is not.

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
    gamma_lower: float = float("nan")
    gamma_lower_method: str = "not certified by this solver"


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
        The solver's own estimate of the optimum (LMI minimum, Riccati
        bisection) of the problem it solved, never above ``gamma`` (a value
        above the verified achieved norm is replaced by it, with a note).  It is
        an estimate, not a bound: with ε regularisation or a δ shift it belongs
        to a different problem.  The certified statement is the interval
        ``[gamma_lower, gamma]``.
    gamma_lower : float
        Certified lower bound on the optimal ``‖Tzw‖∞`` of the problem as given
        (``nan`` when none is certified): no controller of any order does
        better.  See ``gamma_lower_method`` and ``docs/method.md#gamma-interval``.
    gamma_lower_method : str
        One sentence saying how ``gamma_lower`` was certified (LMI
        infeasibility with a checked dual certificate, or the Riccati existence
        conditions failing on the unregularised regular plant), or why not.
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
    gamma_lower: float = float("nan")
    gamma_lower_method: str = "not certified"

    def summary(self) -> str:
        """A few readable lines: the γ interval, controller order and poles, notes.

        The second line is the certified interval ``[gamma_lower, gamma]`` on
        the optimal norm and how its lower end was certified (or why not).

        Examples
        --------
        >>> from flexjoint.lti import zpk
        >>> from flexjoint.synthesis import mixsyn
        >>> r = mixsyn(zpk(1.0, [], [-1.0]), zpk(0.5, [-1.0], [-1e-3]), None, 0.5)
        >>> r.summary().splitlines()[2].startswith("  optimal norm in [")
        True
        """
        poles = (
            np.sort_complex(np.linalg.eigvals(self.controller.A)) if self.controller.nstates else []
        )
        pstr = ", ".join(f"{p:.4g}" for p in poles) if len(poles) else "none"
        if np.isfinite(self.gamma_lower):
            lower_how = f"lower bound: {self.gamma_lower_method}"
        else:
            lower_how = f"no certified lower bound: {self.gamma_lower_method}"
        lines = [
            f"H-infinity synthesis ({self.solver}), z = [{'; '.join(self.plant.z_names)}]",
            f"  gamma (re-measured) = {self.gamma:.6g}, gamma_opt = {self.gamma_opt:.6g} "
            "(solver estimate)",
            f"  optimal norm in [{self.gamma_lower:.6g}, {self.gamma:.6g}] ({lower_how})",
            f"  controller: {self.controller.nstates} states, poles {pstr}",
            f"  verification: {self.verification.message}",
            f"  solve time: {self.solve_time:.3g} s",
        ]
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)
