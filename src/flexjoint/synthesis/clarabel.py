"""Clarabel solves of the LMI steps, with a fixed ladder of retries.

Every step of :mod:`.lmi` is solved by :func:`solve_step`: Clarabel's defaults
first; a step that fails (solver error, or no solution) is solved again with
:data:`CLARABEL_RETRY`, then :data:`CLARABEL_EQUILIBRATE`, then
:data:`CLARABEL_ROBUST`.  A step that succeeds first time is solved exactly as
with the defaults.  The settings are Clarabel's (``DefaultSettings`` field names,
passed through cvxpy).  Nothing here decides whether a point is good enough:
the callers re-check feasible points and the final controller is verified.
"""

from __future__ import annotations

import warnings
from typing import Any

from ..errors import SynthesisError

__all__ = [
    "CLARABEL_EQUILIBRATE",
    "CLARABEL_RETRY",
    "CLARABEL_ROBUST",
    "attempt",
    "solve_step",
]

#: Solver status strings accepted as a solution.
_OK = ("optimal", "optimal_inaccurate")
#: Clarabel settings of the one retry of a failed step: chordal decomposition
#: (on by default) off.  The first conditioning step runs in the plant's own
#: state coordinates, where ``R, S`` span ~11 decades (``t ≈ 1e6`` with a weight
#: pole at 3e-4 rad/s); there Clarabel 0.11 stops with a zero step length
#: (status NumericalError) on the decomposed problem for some realisations and
#: on the undecomposed one for others (the chapter-4 plant without Slycot, the
#: chapter-2 plant with it).  The two formulations fail on different
#: realisations, so the retry is a second, different attempt, and a step that
#: succeeds first time is solved exactly as before.
CLARABEL_RETRY: dict[str, object] = {"chordal_decomposition_enable": False}
#: Settings of the fourth attempt: a larger static regularisation and a shorter
#: maximal step.  On integrator and double-integrator fuzz plants (issue 13) the
#: conditioning step stops with NumericalError under both settings above (the
#: cost oscillates over decades, the step length falls to zero); with these it
#: converges on about a quarter of those steps.  Every point it returns is
#: re-checked (``lmi._primal_ok`` or the final verification).
CLARABEL_ROBUST: dict[str, object] = {
    "static_regularization_constant": 1e-7,
    "max_step_fraction": 0.9,
}
#: Settings of the third attempt: as :data:`CLARABEL_ROBUST` with a wider and
#: longer Ruiz equilibration (Clarabel's default clips the row/column scalings at
#: 1e-4..1e4, too narrow when a weight pole at 1e-2 rad/s and a control-weight
#: pole at 1e5 rad/s sit in one plant; fuzz problems 0 and 255 of issue 13).
CLARABEL_EQUILIBRATE: dict[str, object] = {
    **CLARABEL_ROBUST,
    "equilibrate_min_scaling": 1e-6,
    "equilibrate_max_scaling": 1e6,
    "equilibrate_max_iter": 50,
}


def attempt(prob: Any, settings: dict[str, object]) -> tuple[str, str]:
    """Solve ``prob`` once with Clarabel.

    Parameters
    ----------
    prob : cvxpy.Problem
        The problem (solved in place: its variables hold the solution).
    settings : dict
        Clarabel settings passed through ``Problem.solve``.

    Returns
    -------
    (str, str)
        ``("", "")`` on success (status optimal or optimal_inaccurate), else
        ``("crash", message)`` (solver error or panic) or ``("status", status)``.

    Examples
    --------
    >>> import cvxpy as cp
    >>> x = cp.Variable()
    >>> attempt(cp.Problem(cp.Minimize(x), [x >= 1]), {})
    ('', '')
    >>> attempt(cp.Problem(cp.Minimize(x), [x >= 1, x <= 0]), {})
    ('status', 'infeasible')
    """
    import cvxpy as cp

    try:
        with warnings.catch_warnings():
            # "optimal_inaccurate" is accepted here: every controller is verified
            # independently afterwards, which is the real guard
            warnings.simplefilter("ignore", UserWarning)
            prob.solve(solver=cp.CLARABEL, **settings)
    except cp.error.SolverError as exc:
        return "crash", str(exc)
    except BaseException as exc:  # noqa: BLE001 - a Clarabel panic is a BaseException
        if isinstance(exc, (KeyboardInterrupt, SystemExit)):
            raise
        return "crash", f"Clarabel aborted ({type(exc).__name__}: {exc})"
    if prob.status not in _OK:
        return "status", str(prob.status)
    return "", ""


def solve_step(prob: Any, what: str) -> None:
    """Solve one LMI step: Clarabel defaults, then :data:`CLARABEL_RETRY`, then
    :data:`CLARABEL_EQUILIBRATE` and :data:`CLARABEL_ROBUST`, until one succeeds.

    Parameters
    ----------
    prob : cvxpy.Problem
        The step's problem (solved in place).
    what : str
        The step's name for the error message ("the gamma minimisation", ...).

    Raises
    ------
    SynthesisError
        Every attempt failed; the message names the first two failures.

    Examples
    --------
    >>> import cvxpy as cp
    >>> x = cp.Variable()
    >>> prob = cp.Problem(cp.Minimize(x), [x >= 1])
    >>> solve_step(prob, "a test step")
    >>> round(float(x.value), 6)
    1.0
    """
    kind, why = attempt(prob, {})
    if not kind:
        return
    kind2, why2 = attempt(prob, CLARABEL_RETRY)
    if not kind2:
        return
    for settings in (CLARABEL_EQUILIBRATE, CLARABEL_ROBUST):
        if not attempt(prob, settings)[0]:
            return
    if kind == kind2 == "status":
        raise SynthesisError(f"LMI problem infeasible or unsolved in {what} (status {why})")
    raise SynthesisError(
        f"LMI solver failed in {what}: {why if kind == 'crash' else 'status ' + why}; "
        f"retried without chordal decomposition: {why2 if kind2 == 'crash' else 'status ' + why2}"
    )
