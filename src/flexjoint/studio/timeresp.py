"""Time responses of the velocity loop alone, linear and under the torque limit.

The velocity loop of :func:`flexjoint.analysis.loops.velocity_loop` on the
physics plant (4.1)-(4.2) with a load torque on the link, in the coordinates
``[qm/Kr - q, qm', q']`` (the angles themselves do not act on the speeds, so
the rigid-body integrator is left out), the motor torque limited to
``+-torque_limit``::

    e_v = Gr r_v - Gs Gf qm',   u_c = Gc_v e_v,   um = sat(Kt u_c),   tau_load on the link.

With the constant inputs carried as states, ``z = [x_plant; x_c; r_v; tau_load; 1]``,
the loop is linear in each regime of the saturation and is integrated exactly by
:func:`flexjoint.simulate.switched.integrate_saturated` (the engine of
:func:`flexjoint.simulate.nested.simulate_nested`); ``torque_limit = inf`` gives
the linear loop on the same grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg as la

from ..analysis.loops import LoopBlocks
from ..analysis.metrics import StepMetrics
from ..errors import FlexjointError, InputError, check_positive
from ..models import MotorLinkParams
from ..models.motorlink import motorlink_matrices
from ..simulate.loop import quad
from ..simulate.switched import (
    SaturatedRun,
    SaturatedSystem,
    Trajectory,
    integrate_saturated,
    trajectory_step_metrics,
)

__all__ = ["VelocityRun", "velocity_run", "velocity_step_runs"]

#: Output grid step as a fraction of the fastest mode's time constant.
STEP_FRACTION = 0.2
#: At least this many output intervals per run.
MIN_INTERVALS = 400
#: A linear run whose torque peak on the grid stays below this fraction of the
#: limit is the saturated run as well (the grid resolves the fastest mode with
#: five points per time constant, so the peak between samples is within a few %).
LINEAR_FRACTION = 0.95


@dataclass(frozen=True)
class VelocityRun:
    """One run of the velocity loop: motor speed ``qm'`` (rad/s), the commanded
    and the applied motor torque (N m) on the grid ``t`` (s), the time spent
    saturated, and the step metrics of the speed (``None`` without a reference step)."""

    t: np.ndarray
    speed: np.ndarray
    torque_command: np.ndarray
    torque: np.ndarray
    amplitude: float
    load: float
    torque_limit: float
    time_in_saturation: float
    metrics: StepMetrics | None


def velocity_run(
    params: MotorLinkParams,
    blocks: LoopBlocks,
    Gc_v: control.StateSpace,
    *,
    amplitude: float = 1.0,
    load: float = 0.0,
    torque_limit: float = math.inf,
    duration: float = 2.0,
) -> VelocityRun:
    """Simulate the velocity loop exactly: a speed step ``amplitude`` and a load
    step ``load`` at ``t = 0``, the motor torque limited to ``torque_limit``.

    Parameters
    ----------
    params : MotorLinkParams
        The joint (4.1)-(4.2).
    blocks : LoopBlocks
        ``Kt``, ``Gs``, ``Gf``, ``Gr``.
    Gc_v : control.StateSpace
        The velocity controller (Kc included).
    amplitude : float
        Motor-speed reference step (rad/s); 0 for a pure load response.
    load : float
        Load torque step on the link (N m).
    torque_limit : float
        ``|um| <= torque_limit`` (N m); ``inf``: the linear loop.
    duration : float
        Simulated time (s).

    Returns
    -------
    VelocityRun

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.lti import zpk
    >>> p, b = load_parameter_set("comau_axis1"), LoopBlocks(Kt=1.0)
    >>> K = control.ss(zpk(2.0, [-1.0], [0.0]))
    >>> lin = velocity_run(p, b, K, amplitude=1.0, duration=3.0)
    >>> sat = velocity_run(p, b, K, amplitude=1.0, duration=3.0, torque_limit=0.5)
    >>> round(lin.metrics.final_value, 9), sat.time_in_saturation > 0, float(abs(sat.torque).max())
    (1.0, True, 0.5)
    """
    lin, sat = _runs(params, blocks, Gc_v, amplitude, load, torque_limit, duration)
    return lin if sat is None else sat


def velocity_step_runs(
    params: MotorLinkParams,
    blocks: LoopBlocks,
    Gc_v: control.StateSpace,
    *,
    amplitude: float = 1.0,
    torque_limit: float = math.inf,
    duration: float = 2.0,
) -> tuple[VelocityRun, VelocityRun]:
    """The linear and the torque-limited speed step together: the same as
    ``velocity_run(..., torque_limit=inf)`` and ``velocity_run(..., torque_limit=...)``
    (bit for bit), with the loop built and its linear trajectory computed once.

    Parameters
    ----------
    params : MotorLinkParams
        The joint (4.1)-(4.2).
    blocks : LoopBlocks
        ``Kt``, ``Gs``, ``Gf``, ``Gr``.
    Gc_v : control.StateSpace
        The velocity controller (Kc included).
    amplitude : float
        Motor-speed reference step (rad/s).
    torque_limit : float
        ``|um| <= torque_limit`` (N m) of the second run.
    duration : float
        Simulated time (s).

    Returns
    -------
    (VelocityRun, VelocityRun)
        The linear run and the run under the limit.

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.lti import zpk
    >>> p, b = load_parameter_set("comau_axis1"), LoopBlocks(Kt=1.0)
    >>> K = control.ss(zpk(2.0, [-1.0], [0.0]))
    >>> lin, sat = velocity_step_runs(p, b, K, amplitude=1.0, duration=3.0, torque_limit=0.5)
    >>> bool(np.array_equal(lin.speed, velocity_run(p, b, K, amplitude=1.0, duration=3.0).speed))
    True
    """
    lin, sat = _runs(params, blocks, Gc_v, amplitude, 0.0, torque_limit, duration)
    return lin, lin if sat is None else sat


def _runs(
    params: MotorLinkParams,
    blocks: LoopBlocks,
    Gc_v: control.StateSpace,
    amplitude: float,
    load: float,
    torque_limit: float,
    duration: float,
) -> tuple[VelocityRun, VelocityRun | None]:
    """The linear run, and the run under ``torque_limit`` (``None`` for an infinite
    limit; the linear trajectory itself when the torque peak stays clearly inside it)."""
    duration = check_positive("duration", duration)
    if not (torque_limit > 0):
        raise InputError("torque_limit", f"must be > 0 (N m) or inf, got {torque_limit!r}")
    Ap, Bp, cqd = _speed_plant(params)
    Ak, bk, ck, dk = quad(control.ss(Gc_v))
    n_p, n_k = Ap.shape[0], Ak.shape[0]
    n = n_p + n_k
    m = n + 3  # + r_v, tau_load, 1
    Kt, fb, Gr = blocks.Kt, blocks.Gs * blocks.Gf, blocks.Gr
    g = np.zeros(m)
    g[:n_p] = -Kt * dk * fb * cqd
    g[n_p:n] = Kt * ck
    g[n] = Kt * dk * Gr
    base = np.zeros((m, m))
    base[:n_p, :n_p] = Ap
    base[:n_p, n + 1] = Bp[:, 1]
    base[n_p:n, n_p:n] = Ak
    base[n_p:n, :n_p] = -np.outer(bk, fb * cqd)
    base[n_p:n, n] = bk * Gr
    M0 = base.copy()
    M0[:n_p] += np.outer(Bp[:, 0], g)
    modes = [M0]
    if math.isfinite(torque_limit):
        for sign in (1.0, -1.0):
            Ms = base.copy()
            Ms[:n_p, n + 2] += sign * torque_limit * Bp[:, 0]
            modes.append(Ms)
    ev = la.eigvals(M0[:n, :n])
    if np.any(ev.real >= 0):
        raise FlexjointError("velocity loop: the linear loop is unstable; no time response")
    _, (s, _) = la.matrix_balance(M0, permute=False, separate=True)
    Mb = tuple((M * s[None, :]) / s[:, None] for M in modes)
    C = np.zeros((2, m))
    C[0, :n_p] = cqd
    C[1] = g
    rho = float(np.max(np.abs(ev)))
    h = min(duration / MIN_INTERVALS, STEP_FRACTION / max(rho, 1e-12))
    grid = np.linspace(0.0, duration, max(1, math.ceil(duration / h - 1e-9)) + 1)
    z0 = np.zeros(m)
    z0[n:] = [amplitude, load, 1.0]
    # the linear loop by one matrix exponential on the uniform grid; it is the
    # saturated loop too when its torque stays clearly inside the limit
    Phi = la.expm(Mb[0] * (grid[1] - grid[0]))
    Z = np.empty((grid.size, m))
    Z[0] = z0 / s
    for k in range(1, grid.size):
        Z[k] = Phi @ Z[k - 1]
    traj = Trajectory(grid, Z, np.zeros(grid.size, dtype=int), Mb[:1], C * s[None, :])
    final = None
    if amplitude != 0.0 and load == 0.0:
        # final value of the linear loop (the saturation is inactive at rest)
        x_ss = -la.solve(M0[:n, :n], M0[:n, n:] @ np.array([amplitude, 0.0, 0.0]))
        final = float(cqd @ x_ss[:n_p])

    def result(run: SaturatedRun, limit: float) -> VelocityRun:
        Y = run.trajectory.outputs()
        metrics = None
        if final is not None:
            try:
                metrics = trajectory_step_metrics(run.trajectory, 0, final, duration)
            except FlexjointError:
                metrics = None
        return VelocityRun(
            t=run.trajectory.t,
            speed=Y[:, 0],
            torque_command=Y[:, 1],
            torque=np.clip(Y[:, 1], -limit, limit),
            amplitude=float(amplitude),
            load=float(load),
            torque_limit=float(limit),
            time_in_saturation=float(run.time_saturated),
            metrics=metrics,
        )

    linear = SaturatedRun(traj, [], 0.0)
    peak = float(np.max(np.abs(traj.outputs()[:, 1])))
    limited = None
    if math.isfinite(torque_limit):
        run = linear
        if peak > LINEAR_FRACTION * torque_limit:
            run = integrate_saturated(
                SaturatedSystem(Mb, g * s, float(torque_limit)), z0 / s, grid, C * s[None, :]
            )
        limited = result(run, torque_limit)
    return result(linear, math.inf), limited


def _speed_plant(p: MotorLinkParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A, [b_um, b_load], c_speed)`` in ``[qm/Kr - q, qm', q']``, balanced.

    ``x3 = T x4`` with ``x4 = [qm, qm', q, q']``; ``A4`` vanishes on the kernel of
    ``T`` (a common rotation ``qm = Kr q`` moves no spring), so ``A3 = T A4 T^+``.
    """
    A4, b4 = motorlink_matrices(p)
    T = np.array([[1.0 / p.Kr, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
    A = T @ A4 @ np.linalg.pinv(T)
    B = T @ np.column_stack([b4[:, 0], [0.0, 0.0, 0.0, 1.0 / p.Jl]])
    _, (s, _) = la.matrix_balance(A, permute=False, separate=True)
    return (A * s[None, :]) / s[:, None], B / s[:, None], np.array([0.0, 1.0, 0.0]) * s
