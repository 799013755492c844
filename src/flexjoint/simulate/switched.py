"""Exact integration of linear systems with one saturation, and metrics on the result.

A loop whose only nonlinearity is a saturation ``u = sat(g z)`` of a linear
function of the state is linear and time invariant between switchings. With
the exogenous signals (reference, its slope, a load, the constant 1) carried
as states, each regime is ``z' = M_i z``: mode 0 (linear), mode 1
(``u = +limit``), mode 2 (``u = -limit``). :func:`integrate_saturated`
advances ``z`` exactly with matrix exponentials on an output grid and locates
every switching to round-off:

* a sign change of ``dir (g z - level)`` over a step is bracketed at the step
  end;
* an excursion beyond the limit *inside* a step (the end values on the same
  side) is found from the derivative ``g M z``: when it changes sign from
  outward to inward and the cubic Hermite estimate of the interior maximum is
  not clearly below the limit, the maximum is located by Brent's method on the
  derivative and checked;
* the crossing instant is then located by Brent's method on the exact
  solution ``g expm(M tau) z_a`` (``xtol = 1e-16`` s on the local time).

The output grid step must be small against the fastest mode (callers use
``0.2 / max|eig|``), so a step holds at most one extremum of ``g z`` in
practice; two crossings closer together than that are not resolved.

:class:`Trajectory` evaluates the exact solution anywhere (from the grid point
on the left, in its mode), which :func:`trajectory_step_metrics` uses to refine
crossing, peak and settling times as :func:`flexjoint.analysis.metrics.step_metrics` does.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg as la
import scipy.optimize as opt

from ..analysis.metrics import StepMetrics, refine_on_grid
from ..errors import FlexjointError

__all__ = [
    "MAX_EVENTS_PER_STEP",
    "SaturatedRun",
    "SaturatedSystem",
    "Trajectory",
    "integrate_saturated",
    "peak_abs",
    "propagate",
    "trajectory_step_metrics",
]

#: Most switchings located inside one output interval (more: chattering).
MAX_EVENTS_PER_STEP = 20
_EPS4 = 4 * np.finfo(float).eps


def propagate(M: np.ndarray, tau: float, z: np.ndarray) -> np.ndarray:
    """``expm(M tau) z``: by its power series (to round-off) when
    ``||M tau||_1 <= 1``, else with :func:`scipy.linalg.expm`.

    Parameters
    ----------
    M : numpy.ndarray
        Square state matrix of the current mode.
    tau : float
        Time step in s (either sign).
    z : numpy.ndarray
        State at the start of the step.

    Returns
    -------
    numpy.ndarray
        The state ``tau`` later.

    Examples
    --------
    >>> M = np.array([[0.0, 1.0], [0.0, 0.0]])
    >>> propagate(M, 0.5, np.array([0.0, 2.0])).tolist()
    [1.0, 2.0]
    """
    if np.abs(M).sum(axis=0).max() * abs(tau) > 1.0:
        return la.expm(M * tau) @ z
    acc, term = z.copy(), z
    scale = float(np.abs(z).max()) or 1.0
    for j in range(1, 60):
        term = (M @ term) * (tau / j)
        acc = acc + term
        if float(np.abs(term).max()) <= 1e-17 * scale:
            break
    return acc


@dataclass(frozen=True)
class Trajectory:
    """Piecewise-LTI trajectory: ``z(t) = expm(M[idx[k]] (t - t[k])) Z[k]`` on
    ``[t[k], t[k+1]]``; outputs ``C z``. ``Z[k]`` is the state just after
    ``t[k]`` (after a reset or a new held sample)."""

    t: np.ndarray
    Z: np.ndarray
    idx: np.ndarray
    M: tuple[np.ndarray, ...]
    C: np.ndarray

    def value(self, row: int, t: float) -> float:
        """Output ``row`` at time ``t`` from the exact solution."""
        k = int(np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.t.size - 2))
        return float(self.C[row] @ propagate(self.M[self.idx[k]], t - self.t[k], self.Z[k]))

    def outputs(self) -> np.ndarray:
        """All outputs on the grid, shape ``(len(t), rows of C)``."""
        return self.Z @ self.C.T


@dataclass(frozen=True)
class SaturatedSystem:
    """``z' = modes[i] z``; mode 0 linear, 1 at ``+limit``, 2 at ``-limit``;
    the saturated signal is ``g z``. With ``limit = inf`` only mode 0 exists."""

    modes: tuple[np.ndarray, ...]
    g: np.ndarray
    limit: float

    def mode_of(self, z: np.ndarray, mode: int = 0) -> int:
        """The mode ``z`` belongs to, keeping ``mode`` when on the limit."""
        if math.isinf(self.limit):
            return 0
        v, L = float(self.g @ z), self.limit
        if mode == 0:
            return 1 if v > L else 2 if v < -L else 0
        return 0 if (mode == 1 and v < L) or (mode == 2 and v > -L) else mode


@dataclass(frozen=True)
class SaturatedRun:
    """Result of :func:`integrate_saturated`: the exact ``trajectory``, the
    instants of the saturation ``switchings`` (s) and the time spent
    saturated, ``time_saturated`` (s)."""

    trajectory: Trajectory
    switchings: list[float]
    time_saturated: float


def _hermite_max(fa: float, fb: float, da: float, db: float, dt: float) -> float:
    """Upper estimate of ``max f`` on ``[0, dt]``: the cubic Hermite interpolant
    of the end values and slopes plus a generous margin (a quarter of the
    variation; the interpolation error is ``O((rho dt)^4)`` of it)."""
    x = np.linspace(0.0, 1.0, 33)
    h00, h10 = 2 * x**3 - 3 * x**2 + 1, x**3 - 2 * x**2 + x
    h01, h11 = -2 * x**3 + 3 * x**2, x**3 - x**2
    p = h00 * fa + h10 * dt * da + h01 * fb + h11 * dt * db
    return float(p.max()) + 0.25 * (abs(fa - fb) + dt * (abs(da) + abs(db)))


def _first_exit(M, g, gM, za, zb, dt, exits) -> tuple[float, int] | None:
    """Earliest ``tau`` in ``[0, dt]`` where ``dir (g z(tau) - level)`` turns positive."""
    best: tuple[float, int] | None = None
    sa, sb, pa, pb = float(g @ za), float(g @ zb), float(gM @ za), float(gM @ zb)
    for level, direction, nxt in exits:
        fa, fb = direction * (sa - level), direction * (sb - level)
        da, db = direction * pa, direction * pb
        if fb <= 0 and not (da > 0 and db < 0 and _hermite_max(fa, fb, da, db, dt) > 0):
            continue

        def f(tau: float, lv: float = level, dr: float = direction) -> float:
            return dr * (float(g @ propagate(M, tau, za)) - lv)

        hi = dt
        if fb <= 0:

            def df(tau: float, dr: float = direction) -> float:
                return dr * float(gM @ propagate(M, tau, za))

            tm = opt.brentq(df, 0.0, dt, xtol=1e-16, rtol=_EPS4)
            if f(tm) <= 0:
                continue
            hi = tm
        if fa < 0:
            tau = opt.brentq(f, 0.0, hi, xtol=1e-16, rtol=_EPS4)
        elif da > 0:
            tau = 0.0  # on the limit and moving out: switch now
        else:
            # on the limit (just switched) moving back in, then out again later
            probe = [x for x in np.linspace(0.0, hi, 17)[1:] if f(x) < 0]
            tau = opt.brentq(f, probe[0], hi, xtol=1e-16, rtol=_EPS4) if probe else 0.0
        if best is None or tau < best[0]:
            best = (tau, nxt)
    return best


def integrate_saturated(
    sys: SaturatedSystem,
    z0: np.ndarray,
    grid: np.ndarray,
    C: np.ndarray,
    *,
    reset_at: float | None = None,
    reset: Callable[[np.ndarray], np.ndarray] | None = None,
) -> SaturatedRun:
    """Integrate exactly on ``grid``, locating every switching (module docstring).

    Parameters
    ----------
    sys : SaturatedSystem
    z0 : numpy.ndarray
        State at ``grid[0]`` (just after any step of the inputs).
    grid : numpy.ndarray
        Increasing output times; intervals equal to the most common step reuse
        one matrix exponential.
    C : numpy.ndarray
        Output rows of the :class:`Trajectory`.
    reset_at, reset : optional
        At the grid time ``reset_at`` the state becomes ``reset(z)`` (e.g. a
        load step carried as a state).

    Returns
    -------
    SaturatedRun
        The trajectory, the switching times and the time spent saturated (s).

    Examples
    --------
    >>> # x' = -x + u, u = sat(2 - 2x) at +-1: saturated until x = 0.5
    >>> M0 = np.array([[-3.0, 2.0], [0.0, 0.0]]); M1 = np.array([[-1.0, 1.0], [0.0, 0.0]])
    >>> s = SaturatedSystem((M0, M1, M1 * [[1, -1], [1, 1]]), np.array([-2.0, 2.0]), 1.0)
    >>> run = integrate_saturated(s, np.array([0.0, 1.0]), np.linspace(0, 2, 201), np.eye(2))
    >>> round(run.switchings[0], 12), round(float(np.log(2.0)), 12)
    (0.69314718056, 0.69314718056)
    """
    L = sys.limit
    exits = {0: [(L, 1.0, 1), (-L, -1.0, 2)], 1: [(L, -1.0, 0)], 2: [(-L, 1.0, 0)]}
    if math.isinf(L):
        exits = {0: []}
    steps = np.diff(grid)
    h = float(np.median(steps))
    gM = [sys.g @ M for M in sys.modes]
    cache: dict[int, np.ndarray] = {}
    z = np.asarray(z0, float)
    mode = sys.mode_of(z)
    times, states, idx, events = [float(grid[0])], [z], [], []
    t_sat = 0.0
    tol = 1e-12 * max(1.0, float(abs(grid[-1])))
    for k in range(grid.size - 1):
        ta, tb = float(grid[k]), float(grid[k + 1])
        for _ in range(MAX_EVENTS_PER_STEP):
            dt = tb - ta
            if dt <= 0.0:  # a switching exactly at the grid time
                zb = z
                break
            if ta == float(grid[k]) and abs(dt - h) <= 1e-9 * h:
                if mode not in cache:
                    cache[mode] = la.expm(sys.modes[mode] * h)
                zb = cache[mode] @ z
            else:
                zb = propagate(sys.modes[mode], dt, z)
            hit = _first_exit(sys.modes[mode], sys.g, gM[mode], z, zb, dt, exits[mode])
            if hit is None:
                break
            tau, nxt = hit
            z = propagate(sys.modes[mode], tau, z)
            t_sat += tau if mode else 0.0
            idx.append(mode)
            ta += tau
            times.append(ta)
            states.append(z)
            events.append(ta)
            mode = nxt
        else:
            raise FlexjointError(
                f"simulation: more than {MAX_EVENTS_PER_STEP} saturation switchings in one "
                f"output step near t = {ta:.6g} s (chattering)"
            )
        t_sat += (tb - ta) if mode else 0.0
        idx.append(mode)
        times.append(tb)
        z = zb
        if reset is not None and reset_at is not None and abs(tb - reset_at) <= tol:
            z = reset(z.copy())
            mode = sys.mode_of(z, mode)
        states.append(z)
    # a zero-length interval (a switching at a grid time) carries no information:
    # keep one point per time, with the latest state (the one the next interval uses)
    t, keep = np.asarray(times), np.ones(len(times), bool)
    keep[1:] = np.diff(t) > 0
    keep_i = keep[1:]
    Z = np.asarray(states)
    for i in np.nonzero(~keep)[0][::-1]:
        Z[i - 1] = Z[i]
    traj = Trajectory(
        t=t[keep], Z=Z[keep], idx=np.asarray(idx, int)[keep_i], M=tuple(sys.modes), C=C
    )
    return SaturatedRun(traj, events, t_sat)


# --------------------------------------------------------------------------- metrics
STEP_DEFINITIONS = {
    "final_value": "steady state of the linear (unsaturated) closed loop for the final "
    "reference (and no load), -C A^-1 B w; the saturation is inactive at rest",
    "overshoot": "(max y - y_final) / |y_final| as a fraction; 0 if y never exceeds y_final",
    "rise_time": "time from 10 % to 90 % of the final value, first crossings, refined by "
    "root finding on the exact piecewise-LTI trajectory",
    "peak_time": "time of the maximum of y (NaN if there is no overshoot)",
    "peak_value": "maximum of y; equals the final value if there is no overshoot",
    "undershoot": "max(0, -min y / y_final): initial response in the wrong direction",
    "horizon": "the step-response window (s): the simulated duration, or the load time "
    "when a load step is applied",
    "settling_time_5%": "last time |y - y_final| > 5 % of |y_final| within the window "
    "(refined); inf if not settled within it",
    "settling_time_2%": "the same at 2 %",
}


def peak_abs(traj: Trajectory, row: int) -> float:
    """``max |y|`` of output ``row``: the largest grid value refined by a
    bounded scalar search on the exact trajectory around it.

    Parameters
    ----------
    traj : Trajectory
        The exact piecewise-LTI trajectory.
    row : int
        Output row (of ``traj.C``).

    Returns
    -------
    float
        The peak of ``|y|`` over the trajectory.

    Examples
    --------
    ``y = sin t`` on a grid that misses its peak at ``t = pi/2``:

    >>> import scipy.linalg as la
    >>> M = np.array([[0.0, 1.0], [-1.0, 0.0]])  # z = [sin t, cos t]
    >>> t = np.linspace(0.0, 3.0, 8)
    >>> Z = np.array([la.expm(M * tk) @ [0.0, 1.0] for tk in t])
    >>> tr = Trajectory(t, Z, np.zeros(t.size - 1, dtype=int), (M,), np.array([[1.0, 0.0]]))
    >>> round(float(np.abs(tr.outputs()[:, 0]).max()), 4), round(peak_abs(tr, 0), 12)
    (0.9897, 1.0)
    """
    y = traj.outputs()[:, row]
    k = int(np.argmax(np.abs(y)))
    best = float(abs(y[k]))
    if 0 < k < y.size - 1:
        sg = 1.0 if y[k] >= 0 else -1.0
        t = traj.t
        res = opt.minimize_scalar(
            lambda x: -sg * traj.value(row, x),
            bounds=(t[k - 1], t[k + 1]),
            method="bounded",
            options={"xatol": 1e-12 * max(1.0, t[k + 1])},
        )
        best = max(best, float(-res.fun))
    return best


def trajectory_step_metrics(
    traj: Trajectory,
    row: int,
    final_value: float,
    t_hi: float,
    bands: tuple[float, ...] = (0.05, 0.02),
) -> StepMetrics:
    """:class:`flexjoint.analysis.metrics.StepMetrics` of output ``row`` on ``[0, t_hi]``,
    with the definitions of :func:`flexjoint.analysis.metrics.step_metrics` (see
    :data:`STEP_DEFINITIONS`): crossings, the peak and settling instants are
    refined on the exact trajectory.

    Parameters
    ----------
    traj : Trajectory
        The exact piecewise-LTI trajectory of a step response.
    row : int
        Output row (of ``traj.C``).
    final_value : float
        Steady-state value the response is normalised by (non-zero).
    t_hi : float
        End of the evaluated window in s.
    bands : tuple of float
        Relative half-widths of the settling bands (default 5 % and 2 %).

    Returns
    -------
    StepMetrics

    Examples
    --------
    The first-order response ``y = 1 - exp(-t)`` (the unit input as a constant
    state): rise time ``ln 9`` s, 5 % settling time ``ln 20`` s.

    >>> import scipy.linalg as la
    >>> M = np.array([[-1.0, 1.0], [0.0, 0.0]])
    >>> t = np.linspace(0.0, 10.0, 101)
    >>> Z = np.array([la.expm(M * tk) @ [0.0, 1.0] for tk in t])
    >>> tr = Trajectory(t, Z, np.zeros(t.size - 1, dtype=int), (M,), np.array([[1.0, 0.0]]))
    >>> m = trajectory_step_metrics(tr, 0, 1.0, 10.0)
    >>> m.overshoot, bool(np.isclose(m.rise_time, np.log(9.0), rtol=1e-9))
    (0.0, True)
    >>> bool(np.isclose(m.settling_times[0.05], np.log(20.0), rtol=1e-9))
    True
    """
    sel = traj.t <= t_hi * (1 + 1e-12)
    t = traj.t[sel]
    yf = float(final_value)
    r = traj.outputs()[sel, row] / yf

    def f(x: float) -> float:
        return traj.value(row, x) / yf

    ref = refine_on_grid(f, t, r, tuple(bands))
    overshoot = ref.overshoot
    return StepMetrics(
        final_value=yf,
        overshoot=overshoot,
        rise_time=ref.rise_time,
        settling_times=ref.settling_times,
        peak_time=ref.t_peak if overshoot > 0 else math.nan,
        peak_value=ref.r_max * yf if overshoot > 0 else yf,
        undershoot=max(0.0, -float(np.min(r))),
        horizon=float(t[-1]),
        definitions=dict(STEP_DEFINITIONS),
    )
