"""A static anti-windup gain certified by an LMI (sector condition on the dead-zone).

With the torque ``u = U x`` of the loop state ``x`` (shifted to the
equilibrium of the step, so that the rest torque is 0) and the dead-zone
``psi(u) = u - sat(u)``, the loop with the anti-windup gain ``Lambda`` on the
controller states is::

    x' = A x + Bq psi,      Bq = -(b_u + E Lambda)        (x[k+1] = ... in discrete time)

``A`` the linear closed loop, ``b_u`` the torque input, ``E`` the controller
rows. The generalised sector condition (Gomes da Silva and Tarbouriech): for
any row ``G``, ``psi (psi - G x) <= 0`` wherever ``|(U - G) x| <= L``. A
quadratic ``V = x' P x`` decreasing there and an ellipsoid ``x' P x <= 1`` inside
that region certify every trajectory starting in the ellipsoid. With
``Q = P^-1``, ``S = T^-1``, ``Y = G Q`` and ``X = Lambda S`` the conditions are
linear (continuous time)::

    [A Q + Q A' + 2 a Q,  Bq S + Y'; *, -2 S] < 0,    Bq S = -(b_u S + E X)
    [Q, (U Q - Y)'; U Q - Y, L^2] >= 0,               [1, beta x0'; beta x0, Q] >= 0

(solved for continuous controllers; the returned numbers are re-checked
with numpy, so that an inaccurate solve is accepted only when its
certificate holds). The largest ``beta`` is found (cvxpy + Clarabel): the gain certifies steps up to
``beta`` times the one asked for. ``G = U`` and no region is the *global*
condition (the classical sector ``[0, 1]``); it is infeasible whenever the
plant alone is not exponentially stable (the motor angle of the motor-link
plant integrates: global stability under saturation is impossible for any
controller), which the report says.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np
import scipy.linalg as la

from ..errors import InputError
from .antiwindup import AntiWindup, stable_matrix
from .loop import LoopMatrices

__all__ = ["DECAY", "certify", "nested_lmi_gain"]

#: Decay margin ``a`` of the continuous LMI (1/s) and ``1 - a dt`` contraction in discrete time.
DECAY = 1e-3
#: Largest scale of the initial state sought (a bounded problem; reaching it means
#: "certified for at least this multiple", as for a stable plant, where every state is).
BETA_MAX = 1e3
#: Clarabel stopping tolerances of the second attempt (its defaults are 1e-8): the
#: certificate is re-checked with numpy whatever the solver reports.
RELAXED: dict[str, float] = {"tol_gap_abs": 1e-6, "tol_gap_rel": 1e-6, "tol_feas": 1e-7}
#: Strictness margin of the matrix inequalities (relative to unit-scaled data).
MARGIN = 1e-7


def _solve(A, bu, E, U, x0, L, gain=None, global_=False, beta_fixed=None) -> dict[str, Any]:
    import cvxpy as cp

    n, nc = A.shape[0], E.shape[1]
    Q = cp.Variable((n, n), symmetric=True)
    S = cp.Variable(nonneg=True)
    beta = cp.Variable(nonneg=True)
    if gain is None:
        X = cp.Variable((nc, 1))
        XE = E @ X
    else:
        XE = (E @ gain.reshape(nc, 1)) * S
    BqS = -(bu.reshape(n, 1) * S + XE)
    Y = U.reshape(1, n) @ Q if global_ else cp.Variable((1, n))
    I1 = np.eye(1)
    cons = [Q >> MARGIN * np.eye(n), S >= MARGIN, beta <= BETA_MAX]
    M = cp.bmat([[A @ Q + Q @ A.T + 2 * DECAY * Q, BqS + Y.T], [BqS.T + Y, -2 * S * I1]])
    cons.append((M + M.T) / 2 << -MARGIN * np.eye(n + 1))
    if not global_:
        R = U.reshape(1, n) @ Q - Y
        Mr = cp.bmat([[Q, R.T], [R, L**2 * I1]])
        cons.append((Mr + Mr.T) / 2 >> 0)
    Mx = cp.bmat([[I1, beta * x0.reshape(1, n)], [beta * x0.reshape(n, 1), Q]])
    cons.append((Mx + Mx.T) / 2 >> 0)
    if beta_fixed is not None:
        cons.append(beta == beta_fixed)
    prob = cp.Problem(cp.Maximize(beta), cons)
    status = ""
    for settings in ({}, RELAXED):  # Clarabel's defaults, then looser stopping tolerances
        try:
            with warnings.catch_warnings():  # an inaccurate solve is re-checked below
                warnings.simplefilter("ignore", UserWarning)
                prob.solve(solver=cp.CLARABEL, **settings)
            break
        except cp.error.SolverError as exc:
            status = f"solver error: {str(exc).split('.')[0]}"
    else:
        return {"status": status, "beta": 0.0}
    ok = prob.status in ("optimal", "optimal_inaccurate") and beta.value is not None
    out: dict[str, Any] = {"status": prob.status, "beta": 0.0}
    if not ok:
        return out
    # re-check the certificate with the numbers returned (an inaccurate solve must pass too)
    Qv, Sv = np.asarray(Q.value, float), float(S.value)
    Qv = (Qv + Qv.T) / 2
    lam = np.asarray(X.value, float)[:, 0] / Sv if gain is None else np.asarray(gain, float)
    Yv = U.reshape(1, n) @ Qv if global_ else np.asarray(Y.value, float).reshape(1, n)
    Bq = -(bu.reshape(n, 1) + E @ lam.reshape(nc, 1))
    Mv = np.block([[A @ Qv + Qv @ A.T, Bq * Sv + Yv.T], [(Bq * Sv + Yv.T).T, -2 * Sv * I1]])
    beta_v = float(beta.value)
    checks = [np.max(la.eigvalsh(Mv)) < 0, np.min(la.eigvalsh(Qv)) > 0]
    if not global_:
        R = U.reshape(1, n) @ Qv - Yv
        checks.append(float((R @ la.solve(Qv, R.T))[0, 0]) <= L**2 * (1 + 1e-9))
        # the largest beta with beta^2 x0' Q^-1 x0 <= 1
        beta_v = min(beta_v, 1.0 / math.sqrt(float(x0 @ la.solve(Qv, x0))))
    if not all(checks):
        out["status"] = f"{prob.status}, certificate fails its re-check"
        return out
    out["beta"] = beta_v
    out["P"] = la.inv(Qv)
    if gain is None:
        out["gain"] = lam
    return out


def _bisect(args: tuple, why: str, steps: int = 3) -> dict[str, Any]:
    """Largest feasible fixed ``beta`` (1 first, then doubling or halving, then
    ``steps`` bisections) when the maximisation itself failed."""
    best: dict[str, Any] = {"status": why, "beta": 0.0}
    lo, hi, b = 0.0, math.inf, 1.0
    for _ in range(24):
        r = _solve(*args, beta_fixed=b)
        if "P" in r:
            best, lo = {**r, "status": f"{r['status']} (bisection after: {why})"}, b
        else:
            hi = b
        if math.isinf(hi):
            if b >= BETA_MAX:
                break
            b = min(2.0 * b, BETA_MAX)
        elif lo == 0.0:
            if b < 1.0 / 64:
                break
            b /= 2.0
        else:
            break
    for _ in range(steps if lo > 0 and math.isfinite(hi) else 0):
        b = 0.5 * (lo + hi)
        r = _solve(*args, beta_fixed=b)
        if "P" in r:
            best, lo = {**r, "status": f"{r['status']} (bisection after: {why})"}, b
        else:
            hi = b
    return best


def _scaling(A: np.ndarray) -> np.ndarray:
    """Diagonal state scaling ``x = diag(t) xs`` balancing ``A`` (the LMI is badly
    conditioned in the loop's own coordinates)."""
    _, (t, _) = la.matrix_balance(A, permute=False, separate=True)
    return np.asarray(t, float)


def certify(
    A: np.ndarray,
    bu: np.ndarray,
    E: np.ndarray,
    U: np.ndarray,
    x0: np.ndarray,
    limit: float,
    *,
    gain: np.ndarray | None = None,
) -> dict[str, Any]:
    """Largest certified scale ``beta`` of the initial state ``x0`` (module docstring).

    Parameters
    ----------
    A : numpy.ndarray
        Linear closed loop (n x n, Hurwitz; continuous time).
    bu : numpy.ndarray
        Torque input column (n).
    E : numpy.ndarray
        Rows of the controller states (n x n_c; identity rows).
    U : numpy.ndarray
        Torque row ``u = U x`` (n).
    x0 : numpy.ndarray
        Initial state relative to the equilibrium (n).
    limit : float
        Torque limit ``L`` (> 0, finite).
    gain : numpy.ndarray, optional
        A fixed anti-windup gain to certify (zeros: none); ``None``: the gain is a variable.

    Returns
    -------
    dict
        ``beta`` (0 when infeasible), ``status``, ``gain`` (when a variable), ``P``.

    Examples
    --------
    Plant ``x1' = -x1 + sat(u)``, integrating controller ``x2' = -x1``,
    ``u = -2 x1 + x2`` at ``L = 1``: the plant is stable, so every state is
    certified (``beta`` reaches :data:`BETA_MAX`).

    >>> A = np.array([[-3.0, 1.0], [-1.0, 0.0]])
    >>> r = certify(A, np.array([1.0, 0.0]), np.array([[0.0], [1.0]]), np.array([-2.0, 1.0]),
    ...             np.array([1.0, 0.0]), 1.0)
    >>> r["beta"] > 100.0, r["gain"].shape
    (True, (1,))
    """
    A = np.asarray(A, float)
    if not stable_matrix(A):
        raise InputError("antiwindup.lmi", "the linear closed loop is not stable")
    x0 = np.asarray(x0, float)
    t = _scaling(A)
    At = A * t[None, :] / t[:, None]
    but = bu / t
    Et = E / t[:, None]
    Ut = U * t
    args = (At, but, Et, Ut, x0 / t, float(limit), gain)
    res = _solve(*args)
    if "P" not in res:  # the maximisation failed numerically: bisect on feasibility problems
        res = _bisect(args, res["status"])
    if "P" in res:
        res["P"] = res["P"] / t[:, None] / t[None, :]
    return res


def nested_lmi_gain(
    lp: LoopMatrices,
    *,
    limit: float,
    amplitude: float | None,
    dt: float = 0.0,
    label: str = "",
) -> AntiWindup | None:
    """The certified static gain of the nested loop for a step of ``amplitude``.

    Parameters
    ----------
    lp : LoopMatrices
        The nested loop with continuous controllers.
    limit : float
        Torque limit (N m); infinite: no saturation, None returned.
    amplitude : float or None
        Step height (rad) to certify; None: the global condition only.
    dt : float
        Controller sample time (s): must be 0 (continuous controllers).
    label : str
        Prefix of the note (``"auto -> "``).

    Returns
    -------
    AntiWindup or None

    Raises
    ------
    InputError
        ``antiwindup.lmi``: no certified gain (with the global result and the
        largest certified amplitude in the message).

    Examples
    --------
    >>> import control
    >>> from flexjoint.analysis.loops import LoopBlocks
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.simulate.loop import NestedControllers, loop_matrices
    >>> c = NestedControllers(load_parameter_set("comau_axis1"), LoopBlocks(Kt=1.0),
    ...                       control.tf([0.5, 0.5], [1.0, 0.0]), 20.0)
    >>> aw = nested_lmi_gain(loop_matrices(c), limit=25.0, amplitude=0.01)
    >>> aw.scheme, aw.details["certified_amplitude"] >= 0.01, aw.details["global"]
    ('lmi', True, 'infeasible')
    """
    if not math.isfinite(limit):
        return None
    if dt > 0:
        raise InputError(
            "antiwindup.lmi",
            "the certified gain is computed for continuous controllers; simulate it in the "
            "continuous mode (or use conditioning/observer in the discrete mode)",
        )
    n, n0 = lp.Ax.shape[0], lp.n_plant
    A = lp.A_closed
    E = np.vstack([np.zeros((n0, n - n0)), np.eye(n - n0)])
    amp = 1.0 if amplitude is None else abs(float(amplitude))
    x_eq = -la.solve(A, lp.B_closed[:, 0] * amp)
    x0 = -x_eq
    glob = _solve_global(A, lp, E, x0, limit)
    if amplitude is None:
        if glob.get("gain") is None:
            raise InputError(
                "antiwindup.lmi",
                f"no globally certified static gain exists ({glob['status']}): the plant "
                "is not exponentially stable (the motor angle integrates); give a step amplitude",
            )
        gain = glob["gain"]
        return AntiWindup(
            "lmi", gain, dt, f"{label}LMI (global sector condition)", {"global": "feasible"}
        )
    res = certify(A, lp.bu, E, lp.U, x0, limit)
    none = certify(A, lp.bu, E, lp.U, x0, limit, gain=np.zeros(n - n0))
    details = {
        "global": "feasible" if glob.get("gain") is not None else "infeasible",
        "global_status": glob["status"],
        "certified_amplitude": res["beta"] * amp,
        "certified_amplitude_without": none["beta"] * amp,
        "status": res["status"],
    }
    if res.get("gain") is None or res["beta"] < 1.0:
        raise InputError(
            "antiwindup.lmi",
            f"no static gain is certified for a step of {amp:g} rad (largest certified "
            f"{res['beta'] * amp:.4g} rad, {res['status']}; without anti-windup "
            f"{none['beta'] * amp:.4g} rad; global condition {details['global']})",
        )
    note = (
        f"{label}LMI (generalised sector condition): certified for steps up to "
        f"{details['certified_amplitude']:.4g} rad (without anti-windup "
        f"{details['certified_amplitude_without']:.4g} rad; global: {details['global']})"
    )
    return AntiWindup("lmi", res["gain"], dt, note, details)


def _solve_global(A, lp, E, x0, limit) -> dict[str, Any]:
    """The global (classical sector) condition, ``beta`` meaningless there."""
    t = _scaling(A)
    At = A * t[None, :] / t[:, None]
    res = _solve(At, lp.bu / t, E / t[:, None], lp.U * t, x0 / t, limit, None, True)
    return res
