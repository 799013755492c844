"""Reference implementation of the benchmark loop with
:func:`scipy.integrate.solve_ivp`: one ODE solve per sample interval on the
nonlinear model, no segment logic. For tests and the speed benchmark (about a
millisecond per step).
"""

from __future__ import annotations

import math

import control
import numpy as np
from scipy.integrate import solve_ivp

from ..errors import check_positive
from ..models.fourmass import TOOL_WEIGHTS_MM, fourmass_matrices, gear_torque
from .model import TORQUE_LIMIT, BenchmarkModel, SimResult, check_controller
from .scenario import Scenario

__all__ = ["simulate_ivp"]


def simulate_ivp(
    controller: control.StateSpace,
    model: BenchmarkModel,
    scenario: Scenario,
    *,
    torque_limit: float = TORQUE_LIMIT,
    rtol: float = 1e-10,
    atol: float = 1e-13,
    method: str = "DOP853",
) -> SimResult:
    """Straightforward reference implementation of
    :func:`flexjoint.robot_benchmark.simulate.simulate`: one
    :func:`scipy.integrate.solve_ivp` call per sample interval on the nonlinear
    model with :func:`flexjoint.models.gear_torque` (no segment logic), the same
    ZOH torque, the same piecewise-linear disturbances and the same delayed,
    noisy sampling (the fractional-delay instant from the dense output).

    Slow (about a millisecond per step); for tests and the speed benchmark.

    Parameters
    ----------
    controller : control.StateSpace
        Discrete SISO controller ``e -> u`` with ``dt = scenario.ts``.
    model : BenchmarkModel
        Plant, loop gain and delay.
    scenario : Scenario
        Disturbances and noise (:func:`.scenario.make_scenario`).
    torque_limit : float
        Saturation of the controller output [N m].
    rtol, atol : float
        Tolerances of :func:`scipy.integrate.solve_ivp` (relative; absolute
        in the state units rad and rad/s).
    method : str
        Integrator of :func:`scipy.integrate.solve_ivp` (default
        ``"DOP853"``).

    Returns
    -------
    SimResult
        The run on the sample grid; ``info`` holds the integrator settings.
        The run is never cut (``diverged`` is False).

    Examples
    --------
    >>> from flexjoint.robot_benchmark.controllers import example_pid
    >>> from flexjoint.robot_benchmark.scenario import make_scenario
    >>> from flexjoint.robot_benchmark.model import nominal_model
    >>> r = simulate_ivp(example_pid(), nominal_model(), make_scenario(0, duration=0.01))
    >>> r.states.shape
    (21, 8)
    """
    h = scenario.ts
    K = check_controller(controller, h)
    umax = check_positive("torque_limit", torque_limit)
    p = model.params
    mech = fourmass_matrices(p, 0.0)  # gear spring added as a nonlinear force
    A0, Bf = mech.A, mech.Bf
    Ac, Bc = np.asarray(K.A), np.asarray(K.B)[:, 0]
    Cc, Dc = np.asarray(K.C)[0], float(K.D[0, 0])
    tau = model.delay
    m = int(math.floor(tau / h + 1e-9))
    delta = tau - m * h
    theta = 0.0 if delta <= 1e-9 * h else h - delta
    n = scenario.n_steps
    noise = scenario.noise
    X = np.zeros((n + 1, 8))
    U = np.zeros(n)
    qmid = np.zeros(n)
    xc = np.zeros(K.nstates)

    def rhs(t, x, k, ug):
        s = (t - k * h) / h
        wm = scenario.wm_start[k] + (scenario.wm_end[k] - scenario.wm_start[k]) * s
        wa = scenario.wa_start[k] + (scenario.wa_end[k] - scenario.wa_start[k]) * s
        ts_ = float(gear_torque(x[0] - x[1], p))
        return A0 @ x + Bf @ np.array([ug + wm - ts_, ts_, 0.0, wa])

    for k in range(n):
        if theta:
            j = k - m - 1
            y = qmid[j] + noise[j] if j >= 0 else 0.0
        else:
            j = k - m
            y = X[j, 0] + noise[j] if j >= 0 else 0.0
        e = -y
        u = min(max(float(Cc @ xc + Dc * e), -umax), umax)
        xc = Ac @ xc + Bc * e
        U[k] = u
        sol = solve_ivp(
            rhs, (k * h, (k + 1) * h), X[k], method=method, rtol=rtol, atol=atol,
            args=(k, model.gain * u), dense_output=bool(theta),
        )  # fmt: skip
        X[k + 1] = sol.y[:, -1]
        if theta:
            qmid[k] = sol.sol(k * h + theta)[0]
    return SimResult(
        t=scenario.t,
        qm=X[:, 0],
        z=X[:, 1:4] @ TOOL_WEIGHTS_MM,
        u=U,
        states=X,
        rms_adjust=scenario.rms_adjust,
        diverged=False,
        model=model,
        ts=h,
        info={"method": method, "rtol": rtol, "atol": atol},
    )
