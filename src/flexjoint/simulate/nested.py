"""Time-domain simulation of the COMAU motor-link nested loop (the study's Fig. 4.19).

The loop is the one of :func:`flexjoint.analysis.loops.nested_loop` with a torque
saturation inserted after the actuator gain::

    r -> (+) -> Gc_p -> r_v -> Gr -> (+) -> Gc_v -> Kt -> sat(+-L) -> um -> plant -> qm', qm, q
          ^(-) qm                    ^(-) Gs Gf qm'

* the position loop compares the reference ``r`` with the **motor angle**
  ``qm`` (rad, motor side; unity feedback), as in ``nested_loop``;
* the saturation limits the **motor torque** ``um = sat(Kt u_c)`` (N m) to
  ``+-torque_limit`` (default 25 N m, docs/method.md#operating-range), ``u_c`` being the velocity
  controller's output; there is no anti-windup (the controllers keep
  integrating their error while the torque is saturated);
* the plant is the 4-state physics model (4.1)-(4.2), inputs ``um`` and an
  optional load torque on the link (``Jl q'' = -f q' + Tl + tau_load``),
  outputs ``qm, qm', q``; every realisation is balanced (:func:`lti.ssbal`).

Two controller modes:

``"continuous"``
    Controllers in continuous time. Between saturation switchings the closed
    loop is linear and time invariant; it is integrated exactly with matrix
    exponentials of the augmented system ``z = [x; r; dr/dt; tau_load; 1]`` on a
    uniform output grid (step ``<= 0.2 / max|eig|``). A switching inside a step
    (a sign change of ``|Kt u_c| - L``, or an interior extremum that crosses
    the limit, found from the derivative) is located with Brent's method to
    round-off and inserted into the grid.
``"discrete"``
    Controllers discretised with :func:`flexjoint.discrete.discretise.discretize` at
    ``fs`` (Tustin by default): at ``t_k = k/fs`` the sampled ``qm, qm'`` give
    the torque, which is saturated and held (ZOH) until ``t_{k+1}``; the plant
    is integrated exactly (``scipy.linalg.expm``) in between, on ``substeps``
    output points per period. No computation delay.

Metrics follow :mod:`flexjoint.analysis.metrics` definitions (overshoot relative to the
final value, 10-90 % rise time, settling time at 5 % and 2 % bands), evaluated
on the exact piecewise-LTI trajectory (crossings refined by root finding). The
final value is the steady state of the linear loop (the saturation is inactive
at rest; Tustin and ZOH keep the DC gains, so it holds for the discrete mode
too), not the last sample: a windup tail that has not settled by the end of the
run shows as an infinite settling time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np
import scipy.linalg as la

from ..analysis.metrics import StepMetrics, ramp_error
from ..discrete.discretise import METHODS, discretize
from ..errors import InputError, check_finite, check_range
from ..lti import is_stable
from .antiwindup import SCHEMES
from .antiwindup_nested import nested_antiwindup
from .loop import (
    LoopMatrices,
    NestedControllers,
    controllers_from_design,
    interconnect,
    linear_loop,
    loop_matrices,
    plant_with_load,
    quad,
)
from .switched import (
    SaturatedRun,
    SaturatedSystem,
    Trajectory,
    integrate_saturated,
    peak_abs,
    trajectory_step_metrics,
)

__all__ = [
    "DEFAULT_TORQUE_LIMIT",
    "MODES",
    "NestedControllers",
    "SimulationResult",
    "SimulationSettings",
    "controllers_from_design",
    "linear_loop",
    "simulate_design",
    "simulate_nested",
]

#: Torque limit of the study (``um = 25`` N m, Table 2.1; docs/method.md#operating-range).
DEFAULT_TORQUE_LIMIT = 25.0
#: Controller modes of :func:`simulate_nested`.
MODES = ("continuous", "discrete")
#: Reference shapes.
REFERENCES = ("step", "ramp")
#: Continuous mode: output step at most this fraction of ``1 / max|eig|``.
STEP_FRACTION = 0.2
#: Continuous mode: at least this many output intervals.
MIN_INTERVALS = 2000
#: Largest number of output points of one simulation.
MAX_POINTS = 2_000_000
#: Settling bands reported (as in :func:`flexjoint.analysis.metrics.step_metrics`).
BANDS = (0.05, 0.02)


@dataclass(frozen=True)
class SimulationSettings:
    """What to simulate; every field is validated (``InputError`` on ``simulation.<name>``).

    Parameters
    ----------
    amplitude : float
        Step height (rad, motor-angle reference ``r``) or ramp slope (rad/s).
    reference : {"step", "ramp"}
    duration : float
        Simulated time (s), in ``(0, 1000]``.
    torque_limit : float
        ``|um| <= torque_limit`` (N m), ``> 0``; ``math.inf`` disables the saturation.
    mode : {"continuous", "discrete"}
    fs : float
        Sample rate of the discrete mode (Hz), in ``(0, 1e7]``.
    method : {"tustin", "zoh"}
        Discretisation of the controllers (discrete mode).
    load_step : float
        Load torque on the link (N m), applied from ``load_time`` on; 0 = none.
    load_time : float, optional
        When the load step starts (s), in ``[0, duration)``; default ``duration / 2``.
    substeps : int
        Output points per sample period in the discrete mode, in ``[1, 100]``.
    antiwindup : str
        Anti-windup scheme of the controllers while the torque is saturated
        (:data:`flexjoint.simulate.antiwindup.SCHEMES`; ``"none"``: the
        controllers keep integrating, ``"auto"``: the recommended scheme,
        :func:`flexjoint.simulate.antiwindup_nested.nested_antiwindup`).

    Examples
    --------
    >>> SimulationSettings(amplitude=0.1).torque_limit
    25.0
    >>> SimulationSettings(torque_limit=-1.0)
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: simulation.torque_limit: must be > 0 (N m) or inf, got -1.0
    """

    amplitude: float = 1.0
    reference: str = "step"
    duration: float = 0.5
    torque_limit: float = DEFAULT_TORQUE_LIMIT
    mode: str = "continuous"
    fs: float = 2000.0
    method: str = "tustin"
    load_step: float = 0.0
    load_time: float | None = None
    substeps: int = 4
    antiwindup: str = "none"

    def __post_init__(self) -> None:
        a = check_finite("simulation.amplitude", self.amplitude)
        if a == 0.0 or abs(a) > 1e6:
            raise InputError("simulation.amplitude", f"must be non-zero with |A| <= 1e6, got {a:g}")
        named = (("reference", REFERENCES), ("mode", MODES), ("method", METHODS))
        for name, allowed in (*named, ("antiwindup", SCHEMES)):
            if getattr(self, name) not in allowed:
                raise InputError(
                    f"simulation.{name}",
                    f"must be one of {', '.join(allowed)}, got {getattr(self, name)!r}",
                )
        dur = check_range("simulation.duration", self.duration, 0.0, 1000.0, lo_open=True)
        lim = self.torque_limit
        if isinstance(lim, bool) or not isinstance(lim, (int, float)) or not lim > 0:
            raise InputError("simulation.torque_limit", f"must be > 0 (N m) or inf, got {lim!r}")
        fs = check_range("simulation.fs", self.fs, 0.0, 1e7, lo_open=True)
        load = check_finite("simulation.load_step", self.load_step)
        lt = 0.5 * dur if self.load_time is None else self.load_time
        lt = check_range("simulation.load_time", lt, 0.0, dur, hi_open=True)
        sub = self.substeps
        if isinstance(sub, bool) or not isinstance(sub, (int, np.integer)) or not 1 <= sub <= 100:
            raise InputError("simulation.substeps", f"must be an integer in [1, 100], got {sub!r}")
        if self.mode == "discrete" and dur * fs * sub > MAX_POINTS:
            raise InputError(
                "simulation.duration",
                f"duration * fs * substeps = {dur * fs * sub:.3g} output points; "
                f"must be <= {MAX_POINTS}",
            )
        for name, v in (("amplitude", a), ("duration", dur), ("torque_limit", float(lim))):
            object.__setattr__(self, name, v)
        for name, v in (("fs", fs), ("load_step", load), ("load_time", lt), ("substeps", int(sub))):
            object.__setattr__(self, name, v)

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form (``torque_limit = inf`` stays a float)."""
        keys = "amplitude reference duration torque_limit mode fs method load_step load_time"
        return {k: getattr(self, k) for k in (*keys.split(), "substeps", "antiwindup")}


# --------------------------------------------------------------------------- continuous
def _grid(t_end: float, h: float, extra: list[float]) -> np.ndarray:
    n = max(1, int(math.ceil(t_end / h - 1e-9)))
    t = np.linspace(0.0, t_end, n + 1)
    if extra:
        t = np.unique(np.concatenate([t, extra]))
        t = t[np.concatenate([[True], np.diff(t) > 1e-12 * max(t_end, 1.0)])]
    return t


def _z0(st: SimulationSettings, load_at_zero: bool) -> tuple[float, float, float]:
    r0, slope = (st.amplitude, 0.0) if st.reference == "step" else (0.0, st.amplitude)
    return r0, slope, st.load_step if load_at_zero else 0.0


def _run_continuous(
    lp: LoopMatrices, st: SimulationSettings, lam: np.ndarray | None = None
) -> SaturatedRun:
    """The closed loop with ``z = [x; r; slope; tau; 1]`` in its three regimes,
    integrated by :func:`flexjoint.simulate.switched.integrate_saturated`;
    ``lam`` (one entry per loop state, zero on the plant) adds the anti-windup
    term ``lam (um - um_cmd)`` in the saturated regimes."""
    n = lp.Ax.shape[0]
    m = n + 4
    L = st.torque_limit
    g = np.concatenate([lp.U, [lp.V[0], 0.0, lp.V[1], 0.0]])
    base = np.zeros((m, m))
    base[n, n + 1] = 1.0  # dr/dt = slope
    M0 = base.copy()
    M0[:n, :n] = lp.A_closed
    M0[:n, n] = lp.B_closed[:, 0]
    M0[:n, n + 2] = lp.B_closed[:, 1]
    mats = [M0]
    if math.isfinite(L):
        for sign in (1.0, -1.0):  # mode 1: um = +L, mode 2: um = -L
            Ms = base.copy()
            Ms[:n, :n] = lp.Ax
            Ms[:n, n] = lp.Bw[:, 0]
            Ms[:n, n + 2] = lp.Bw[:, 1]
            Ms[:n, n + 3] = sign * L * lp.bu
            if lam is not None:  # x' += lam (+-L - U x - V w)
                Ms[:n, :n] -= np.outer(lam, lp.U)
                Ms[:n, n] -= lam * lp.V[0]
                Ms[:n, n + 2] -= lam * lp.V[1]
                Ms[:n, n + 3] += sign * L * lam
            mats.append(Ms)
    # balanced coordinates z = diag(s) zb, the same in every regime
    _, (s, _) = la.matrix_balance(M0, permute=False, separate=True)
    Mb = tuple((M * s[None, :]) / s[:, None] for M in mats)
    C = np.zeros((5, m))
    C[:3, :n] = lp.Cy
    C[3] = g
    C[4, n] = 1.0
    rho = max(float(np.max(np.abs(la.eigvals(M)))) for M in Mb)
    h = min(st.duration / MIN_INTERVALS, STEP_FRACTION / max(rho, 1e-12))
    h = st.duration / max(1, math.ceil(st.duration / h - 1e-9))  # a uniform grid
    if st.duration / h > MAX_POINTS + 1:
        raise InputError(
            "simulation.duration",
            f"needs {st.duration / h:.3g} output points (fastest mode {rho:.3g} rad/s); "
            f"must be <= {MAX_POINTS}: shorten the duration",
        )
    load_on = st.load_step != 0.0
    tg = _grid(st.duration, h, [st.load_time] if load_on and st.load_time > 0 else [])
    z0 = np.zeros(m)
    z0[n:] = [*_z0(st, load_on and st.load_time == 0.0), 1.0]

    def load(z: np.ndarray) -> np.ndarray:
        z[n + 2] = st.load_step / s[n + 2]
        return z

    return integrate_saturated(
        SaturatedSystem(Mb, g * s, L),
        z0 / s,
        tg,
        C * s[None, :],
        reset_at=st.load_time if load_on and st.load_time > 0 else None,
        reset=load,
    )


# --------------------------------------------------------------------------- discrete
def _discrete_controllers(c: NestedControllers, st: SimulationSettings):
    out = []
    for name, K in (("position", c.position), ("velocity", c.velocity)):
        try:
            Kd = discretize(K, st.fs, method=st.method)
        except InputError as exc:
            msg = str(exc).split(": ", 1)[1].split("; raise fs")[0]
            raise InputError(f"simulation.{exc.field}", f"{name} controller: {msg}") from None
        out.append(quad(Kd))
    return out


def _run_discrete(c: NestedControllers, st: SimulationSettings) -> tuple[SaturatedRun, Any]:
    """Sampled controllers, held saturated torque, exact plant between samples;
    returns the run and the anti-windup gain used (None without)."""
    P = plant_with_load(c.params)
    Kp, Kv = _discrete_controllers(c, st)
    lp = interconnect(P, Kp, Kv, c.blocks)  # controller rows: x_c[k+1] = Ax x[k] + Bw w[k]
    aw = nested_antiwindup(
        lp, st.antiwindup, dt=1.0 / st.fs, amplitude=_amplitude(st), limit=st.torque_limit
    )
    n0 = 4
    L = st.torque_limit
    h = 1.0 / st.fs
    # plant with held inputs: zp = [xp; um; um_cmd; tau; r; slope]
    m = n0 + 5
    Mp = np.zeros((m, m))
    Mp[:n0, :n0] = P.A
    Mp[:n0, n0] = np.asarray(P.B)[:, 0]
    Mp[:n0, n0 + 2] = np.asarray(P.B)[:, 1]
    Mp[n0 + 3, n0 + 4] = 1.0
    E = la.expm(Mp * h)
    Phi, Gam = E[:n0, :n0], E[:n0, n0]
    Ad = np.vstack([np.hstack([Phi, np.zeros((n0, lp.Ax.shape[0] - n0))]), lp.Ax[n0:]])
    Ad[:n0] += np.outer(Gam, lp.U)
    rad = float(np.max(np.abs(la.eigvals(Ad))))
    if not is_stable(control.ss(Ad, np.zeros((Ad.shape[0], 1)), np.zeros((1, Ad.shape[0])), 0, h)):
        wmax = float(np.max(np.abs(la.eigvals(loop_matrices(c).A_closed))))
        raise InputError(
            "simulation.fs",
            f"{st.fs:g} Hz is too low for the loop: the sampled loop (ZOH plant, {st.method} "
            f"controllers) is unstable (spectral radius {rad:.6g}); the continuous loop's fastest "
            f"pole is {wmax:.4g} rad/s, so use fs well above {wmax / (2 * math.pi):.4g} Hz "
            f"(e.g. >= {10 * wmax / (2 * math.pi):.4g} Hz)",
        )
    # output grid: sub-points of each period, the load time, the end
    n_samples = int(math.ceil(st.duration * st.fs - 1e-9))
    sub = np.arange(n_samples * st.substeps + 1) * (h / st.substeps)
    sub = sub[sub < st.duration * (1 - 1e-12)]
    load_on = st.load_step != 0.0
    tg = _grid_points(sub, st.duration, st.load_time if load_on else None)
    sample_at = {k * st.substeps for k in range(n_samples)}
    r0, slope, tau0 = _z0(st, load_on and st.load_time == 0.0)
    z = np.zeros(m)
    z[n0 + 2 :] = [tau0, r0, slope]
    xc = np.zeros(lp.Ax.shape[0] - n0)
    times, states, events, t_sat = [0.0], [z], [], 0.0
    hsub = h / st.substeps
    Esub = la.expm(Mp * hsub)
    j = 0  # index into the uniform sub grid
    was_sat = False
    for k in range(tg.size - 1):
        ta, tb = float(tg[k]), float(tg[k + 1])
        on_sub = j < sub.size and abs(ta - sub[j]) <= 1e-12 * max(1.0, ta)
        if on_sub and j in sample_at:
            x = np.concatenate([z[:n0], xc])
            w = np.array([z[n0 + 3], z[n0 + 2]])
            ucmd = float(lp.U @ x + lp.V @ w)
            um = min(max(ucmd, -L), L)
            sat = abs(ucmd) > L
            if sat != was_sat and ta > 0:
                events.append(ta)
            was_sat = sat
            t_sat += min(h, st.duration - ta) if sat else 0.0
            xc = lp.Ax[n0:] @ x + lp.Bw[n0:] @ w
            if aw is not None:
                xc = xc + aw.gain * (um - ucmd)
            z = z.copy()
            z[n0], z[n0 + 1] = um, ucmd
            states[-1] = z
        if on_sub:
            j += 1
        dt = tb - ta
        z = (Esub if abs(dt - hsub) <= 1e-9 * hsub else la.expm(Mp * dt)) @ z
        if load_on and abs(tb - st.load_time) <= 1e-12 * max(1.0, st.duration):
            z = z.copy()
            z[n0 + 2] = st.load_step
        times.append(tb)
        states.append(z)
    C = np.zeros((5, m))
    C[:3, :n0] = np.asarray(P.C)
    C[3, n0 + 1] = 1.0
    C[4, n0 + 3] = 1.0
    traj = Trajectory(
        t=np.asarray(times), Z=np.asarray(states), idx=np.zeros(len(times) - 1, int), M=(Mp,), C=C
    )
    return SaturatedRun(traj, events, t_sat), aw


def _grid_points(sub: np.ndarray, t_end: float, extra: float | None) -> np.ndarray:
    pts = [sub, [t_end]] + ([[extra]] if extra is not None and extra > 0 else [])
    t = np.unique(np.concatenate(pts))
    return t[np.concatenate([[True], np.diff(t) > 1e-12 * max(t_end, 1.0)])]


def _amplitude(st: SimulationSettings) -> float | None:
    """The step height the LMI scheme certifies (None for a ramp)."""
    return st.amplitude if st.reference == "step" else None


def _full(gain: np.ndarray, lp: LoopMatrices) -> np.ndarray:
    """The controller-state gain padded with zeros on the plant states."""
    return np.concatenate([np.zeros(lp.n_plant), gain])


# --------------------------------------------------------------------------- result
@dataclass(frozen=True)
class SimulationResult:
    """A simulated run: signals on the output grid, metrics and conventions.

    Signals (arrays of equal length, values at ``t``; the held torque of the
    discrete mode is the value applied from ``t`` on): ``r`` reference (rad,
    motor side), ``qm`` motor angle (rad), ``qm_dot`` motor speed (rad/s),
    ``q`` link angle (rad), ``torque_command = Kt u_c`` and ``torque`` (the
    saturated motor torque ``um``, N m).
    """

    settings: SimulationSettings
    t: np.ndarray
    r: np.ndarray
    qm: np.ndarray
    qm_dot: np.ndarray
    q: np.ndarray
    torque_command: np.ndarray
    torque: np.ndarray
    gear_ratio: float
    motor_metrics: StepMetrics | None
    link_metrics: StepMetrics | None
    max_abs_torque: float
    max_abs_torque_command: float
    time_in_saturation: float
    switching_times: tuple[float, ...]
    extra: dict[str, Any] = field(default_factory=dict)
    name: str = ""

    def check_requirements(self, motor: Any = None, link: Any = None) -> dict[str, dict[str, Any]]:
        """Check :class:`flexjoint.design.job.Requirements` on the simulated step:
        ``motor`` on ``qm`` (the position loop's output), ``link`` on ``q``.
        Keys ``motor_<name>`` / ``link_<name>`` -> ``{limit, value, passed}``;
        empty for a ramp."""
        out: dict[str, dict[str, Any]] = {}
        for key, req, m in (
            ("motor", motor, self.motor_metrics),
            ("link", link, self.link_metrics),
        ):
            if req is not None and m is not None:
                out.update({f"{key}_{k}": v for k, v in req.check(m).items()})
        return out

    def metrics(self) -> dict[str, Any]:
        """Every scalar result with its definition (JSON friendly after ``io.json_ready``)."""
        out: dict[str, Any] = {
            "max_abs_torque": self.max_abs_torque,
            "max_abs_torque_command": self.max_abs_torque_command,
            "torque_limit": self.settings.torque_limit,
            "time_in_saturation": self.time_in_saturation,
            "saturation_switchings": len(self.switching_times),
            "switching_times": list(self.switching_times),
            **self.extra,
        }
        for key, m in (("motor", self.motor_metrics), ("link", self.link_metrics)):
            if m is not None:
                out[key] = m.to_dict()
        out["definitions"] = {
            "max_abs_torque": "max |um| of the saturated motor torque (N m): "
            "min(max_abs_torque_command, torque_limit)",
            "max_abs_torque_command": "max |Kt u_c| (N m): the largest grid value refined by a "
            "bounded search on the exact trajectory (held values in the discrete mode)",
            "time_in_saturation": "total time with |Kt u_c| > torque_limit (s); continuous "
            "mode: between located switching instants; discrete mode: whole sample periods",
            "switching_times": "continuous mode: instants where |Kt u_c| crosses the limit "
            "(located to round-off); discrete mode: samples where the saturation state changes",
            "motor": "step metrics of qm (the controlled output of the position loop)",
            "link": "step metrics of the link angle q (final value r / Kr)",
        }
        return out


def simulate_nested(
    c: NestedControllers, settings: SimulationSettings | None = None
) -> SimulationResult:
    """Simulate the nested loop with the torque saturation (see the module docstring).

    Parameters
    ----------
    c : NestedControllers
        Plant parameters, blocks and the continuous controllers (Kc included).
    settings : SimulationSettings, optional
        Default: unit step, 0.5 s, +-25 N m, continuous controllers.

    Returns
    -------
    SimulationResult

    Raises
    ------
    InputError
        The linear nested loop is unstable, ``fs`` too low for the loop
        (``simulation.fs``), or a bad setting.

    Examples
    --------
    >>> from flexjoint.analysis.loops import LoopBlocks
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.lti import zpk
    >>> c = NestedControllers(load_parameter_set("comau_axis1"), LoopBlocks(Kt=1.0),
    ...                       zpk(0.5, [-1.0], [0.0]), 20.0)
    >>> res = simulate_nested(c, SimulationSettings(amplitude=0.01, duration=3.0))
    >>> round(res.motor_metrics.final_value, 12), res.max_abs_torque < 25.0
    (0.01, True)
    """
    if not isinstance(c, NestedControllers):
        raise InputError("controllers", f"must be NestedControllers, got {type(c).__name__}")
    st = settings if settings is not None else SimulationSettings()
    if not isinstance(st, SimulationSettings):
        raise InputError("settings", f"must be SimulationSettings, got {type(st).__name__}")
    lp = loop_matrices(c)
    Acl, Bcl = lp.A_closed, lp.B_closed
    extra: dict[str, Any] = {}
    if not is_stable(control.ss(Acl, np.zeros((Acl.shape[0], 1)), np.zeros((1, Acl.shape[0])), 0)):
        ev = la.eigvals(Acl)
        raise InputError(
            "controllers",
            "the linear nested loop is not internally stable; unstable poles: "
            f"{np.round(ev[ev.real >= 0], 6).tolist()}",
        )
    if st.mode == "continuous":
        aw = nested_antiwindup(lp, st.antiwindup, amplitude=_amplitude(st), limit=st.torque_limit)
        run = _run_continuous(lp, st, None if aw is None else _full(aw.gain, lp))
    else:
        run, aw = _run_discrete(c, st)
    if aw is not None:
        extra["antiwindup"] = aw.to_dict()
    traj, events, t_sat = run.trajectory, run.switchings, run.time_saturated
    Y = traj.outputs()
    L = st.torque_limit
    torque = np.clip(Y[:, 3], -L, L)
    peak = peak_abs(traj, 3)
    load_on = st.load_step != 0.0
    motor = link = None
    if st.reference == "step":
        y0 = lp.Cy @ -la.solve(Acl, Bcl @ np.array([st.amplitude, 0.0]))
        t_hi = st.load_time if load_on and st.load_time > 0 else st.duration
        if not (load_on and st.load_time == 0.0):
            motor = trajectory_step_metrics(traj, 0, float(y0[0]), t_hi)
            link = trajectory_step_metrics(traj, 2, float(y0[2]), t_hi)
    else:
        T = control.ss(Acl, Bcl[:, :1], lp.Cy[:1], 0)
        extra["ramp_error_linear"] = ramp_error(T, closed_loop=True, R0=abs(st.amplitude)).error
        extra["ramp_error_end"] = float(Y[-1, 4] - Y[-1, 0])
        extra["ramp_error_max"] = float(np.max(np.abs(Y[:, 4] - Y[:, 0])))
    if load_on:
        after = traj.t >= st.load_time
        y_before = float(Y[np.nonzero(after)[0][0], 2])
        extra["load_link_max_deviation"] = float(np.max(np.abs(Y[after, 2] - y_before)))
        if st.reference == "step":
            yl = lp.Cy @ -la.solve(Acl, Bcl @ np.array([st.amplitude, st.load_step]))
            extra["load_link_final_value"] = float(yl[2])
    return SimulationResult(
        settings=st,
        t=traj.t,
        r=Y[:, 4],
        qm=Y[:, 0],
        qm_dot=Y[:, 1],
        q=Y[:, 2],
        torque_command=Y[:, 3],
        torque=torque,
        gear_ratio=c.params.Kr,
        motor_metrics=motor,
        link_metrics=link,
        max_abs_torque=min(peak, L),
        max_abs_torque_command=peak,
        time_in_saturation=float(t_sat),
        switching_times=tuple(float(e) for e in events),
        extra=extra,
        name=c.name,
    )


def simulate_design(d: Any, settings: SimulationSettings | None = None) -> SimulationResult:
    """:func:`simulate_nested` on the controllers of a
    :class:`flexjoint.design.job.NestedDesign`.

    Parameters
    ----------
    d : flexjoint.design.job.NestedDesign
        The design (see :func:`controllers_from_design` for what is read).
    settings : SimulationSettings, optional
        Reference, duration, torque limit and mode; the defaults by default.

    Returns
    -------
    SimulationResult

    Examples
    --------
    A stand-in with the attributes that are read (a real design takes seconds):

    >>> from types import SimpleNamespace as NS
    >>> from flexjoint.analysis.loops import LoopBlocks
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.zpk import Zpk
    >>> cfg = NS(params=load_parameter_set("comau_axis1"), blocks=LoopBlocks(Kt=1.0), name="demo")
    >>> d = NS(config=cfg, velocity=NS(controller=Zpk(0.5, [-1.0], [0.0])),
    ...        position=NS(controller=Zpk(20.0, [], [])))
    >>> res = simulate_design(d, SimulationSettings(amplitude=0.01))
    >>> res.name, res.motor_metrics.final_value  # type-1 loop: qm follows the 0.01 rad step
    ('demo', 0.01)
    """
    return simulate_nested(controllers_from_design(d), settings)
