"""The scheduled nested loop in the time domain with the link inertia moving.

:func:`simulate_moving` integrates the loop of
:func:`~flexjoint.schedule.closed_loop.scheduled_loop` with ``p(t) = 1/Jl(t)``:
the plant (4.1)-(4.2) in the affine form ``Jl(t) q'' = K (qm/Kr - q) + d (qm'/Kr - q')
- f q'`` (the frozen-inertia model with ``Jl`` a function of time; the
``Jl' q'`` term of a pose change is part of the robot's dynamics, not of this
model) and the scheduled velocity controller at ``p(t)`` (the affine
standard form), with the motor torque saturated, ``um = sat(Kt u_c)``.

Integration: :func:`scipy.integrate.solve_ivp` (DOP853), ``rtol`` given,
``atol`` per state ``rtol`` times the state's peak in the unsaturated frozen
response at the initial and final inertia. The saturation switchings are
**events** (``Kt u_c = +-limit``, terminal, with direction), and the kinks of a
piecewise-linear ``Jl(t)`` are segment ends, so the vector field is smooth on
every integrated segment; the dense output of each segment evaluates the
trajectory anywhere (metrics refined on it as in
:func:`flexjoint.analysis.metrics.refine_on_grid`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg as la
from scipy.integrate import solve_ivp

from ..analysis.metrics import StepMetrics, refine_on_grid
from ..errors import FlexjointError, InputError, check_positive, check_range
from ..simulate.switched import STEP_DEFINITIONS
from .closed_loop import ScheduledLoop, scheduled_loop

__all__ = [
    "BOUND_FACTOR",
    "JlProfile",
    "MovingRun",
    "p_ramp_profile",
    "ramp_profile",
    "simulate_moving",
]

#: The run counts as bounded while every state stays below this multiple of its
#: peak in the unsaturated frozen responses (and finite).
BOUND_FACTOR = 1e3
#: Length of the frozen responses that set the state scales [s].
SCALE_WINDOW = 5.0
#: Largest number of saturation switchings of one run (more: chattering).
MAX_SWITCHINGS = 10_000
#: Points of the uniform output grid added to the solver's own steps.
OUTPUT_POINTS = 4001
#: Settling band of the "settled" verdict (relative to the step or the ramp error).
SETTLE_BAND = 0.02
_REFERENCES = ("step", "ramp")


@dataclass(frozen=True)
class JlProfile:
    """A link-inertia trajectory ``Jl(t)`` [kg m^2].

    Parameters
    ----------
    fn : callable
        ``fn(t) -> Jl``.
    breakpoints : tuple of float
        Times where ``fn`` is not smooth (segment ends of the integration).
    max_rate : float
        ``max |dJl/dt|`` [kg m^2/s] (reported; ``nan`` if unknown).
    description : str

    Examples
    --------
    >>> JlProfile(lambda t: 500.0, (), 0.0, "constant").fn(1.0)
    500.0
    """

    fn: Callable[[float], float]
    breakpoints: tuple[float, ...] = ()
    max_rate: float = math.nan
    description: str = ""


def _there_and_back(
    a: float, b: float, T: float, t0: float, hold: float, back: bool
) -> tuple[Callable[[float], float], tuple[float, ...]]:
    """``x(t)``: ``a`` until ``t0``, linear to ``b`` in ``T`` s, held ``hold`` s, and
    (``back``) linear back to ``a`` in ``T`` s; with its breakpoints (distinct, in order)."""
    t1 = t0 + T
    bps = [t0, t1] if not back else [t0, t1, t1 + hold, t1 + hold + T]

    def fn(t: float) -> float:
        if t <= t0:
            return a
        if t <= t1:
            return a + (b - a) * (t - t0) / T if T > 0 else b
        if not back or t <= t1 + hold:
            return b
        if t <= t1 + hold + T:
            return b + (a - b) * (t - t1 - hold) / T
        return a

    return fn, tuple(dict.fromkeys(float(x) for x in bps))


def ramp_profile(
    jl_from: float,
    jl_to: float,
    rate: float,
    t0: float = 0.0,
    *,
    back: bool = False,
    hold: float = 0.0,
) -> JlProfile:
    """``Jl`` linear in time at ``|dJl/dt| = rate`` from ``jl_from`` to ``jl_to``, held at the ends.

    Parameters
    ----------
    jl_from, jl_to : float
        Start and end inertia [kg m^2], ``> 0``.
    rate : float
        ``|dJl/dt|`` [kg m^2/s], ``> 0``.
    t0 : float
        When the motion starts [s], ``>= 0``.
    back : bool
        "There and back": after reaching ``jl_to`` (and ``hold`` s there), return
        to ``jl_from`` at the same rate.
    hold : float
        Time held at ``jl_to`` before going back [s], ``>= 0``.

    Returns
    -------
    JlProfile

    Examples
    --------
    >>> prof = ramp_profile(100.0, 300.0, 400.0, 0.1, back=True)
    >>> [prof.fn(t) for t in (0.0, 0.35, 0.6, 0.9, 2.0)]
    [100.0, 200.0, 300.0, 180.0, 100.0]
    >>> prof.breakpoints
    (0.1, 0.6, 1.1)
    """
    a = check_positive("jl_from", jl_from)
    b = check_positive("jl_to", jl_to)
    r = check_positive("rate", rate)
    t0 = check_positive("t0", t0, allow_zero=True)
    hold = check_positive("hold", hold, allow_zero=True)
    fn, bps = _there_and_back(a, b, abs(b - a) / r, t0, hold, back)
    way = "there and back" if back else "one way"
    desc = f"Jl {a:g} -> {b:g} kg m^2 at {r:g} kg m^2/s from t = {t0:g} s ({way})"
    return JlProfile(fn, bps, r if a != b else 0.0, desc)


def p_ramp_profile(
    jl_from: float,
    jl_to: float,
    p_rate: float,
    t0: float = 0.0,
    *,
    back: bool = False,
    hold: float = 0.0,
) -> JlProfile:
    """``p = 1/Jl`` linear in time at ``|p'| = p_rate`` (the certificate's variable).

    The certificate of :func:`~flexjoint.schedule.closed_loop.certify_schedule`
    bounds ``|p'|``; this profile moves at exactly that bound, so ``|dJl/dt| =
    |p'| Jl²`` grows with the inertia (its largest value is reported as
    ``max_rate``).

    Parameters
    ----------
    jl_from, jl_to : float
        Start and end inertia [kg m^2], ``> 0``.
    p_rate : float
        ``|p'|`` [1/(kg m^2 s)], ``> 0``.
    t0 : float
        When the motion starts [s], ``>= 0``.
    back : bool
        "There and back" (after ``hold`` s at ``jl_to``).
    hold : float
        Time held at ``jl_to`` before going back [s], ``>= 0``.

    Returns
    -------
    JlProfile

    Examples
    --------
    >>> prof = p_ramp_profile(100.0, 200.0, 0.005, 0.0)   # p: 0.01 -> 0.005 in 1 s
    >>> [round(prof.fn(t), 6) for t in (0.0, 0.5, 1.0, 2.0)]
    [100.0, 133.333333, 200.0, 200.0]
    >>> prof.max_rate   # |p'| Jl^2 at the heavy end
    200.0
    """
    a = check_positive("jl_from", jl_from)
    b = check_positive("jl_to", jl_to)
    r = check_positive("p_rate", p_rate)
    t0 = check_positive("t0", t0, allow_zero=True)
    hold = check_positive("hold", hold, allow_zero=True)
    pa, pb = 1.0 / a, 1.0 / b
    p_of, bps = _there_and_back(pa, pb, abs(pb - pa) / r, t0, hold, back)
    way = "there and back" if back else "one way"
    desc = f"Jl {a:g} -> {b:g} kg m^2 with |d(1/Jl)/dt| = {r:.4g} from t = {t0:g} s ({way})"
    return JlProfile(lambda t: 1.0 / p_of(t), bps, r * max(a, b) ** 2 if a != b else 0.0, desc)


@dataclass(frozen=True)
class MovingRun:
    """A run with the link inertia moving.

    Attributes
    ----------
    t : ndarray
        Output times [s] (the solver's steps, a uniform grid and the switchings).
    r, qm, link, torque, torque_command, jl : ndarray
        Reference, motor angle, link angle in motor units ``Kr q`` [rad], motor
        torque ``um`` and its command ``Kt u_c`` [N m], ``Jl(t)`` [kg m^2].
    reference : str
    amplitude : float
    torque_limit : float
    motor_metrics, link_metrics : StepMetrics or None
        Step metrics of ``qm`` and ``Kr q`` (step reference; final value the
        linear loop's steady state at the final inertia).
    ramp : dict
        Ramp reference: ``error_end``, ``error_max`` of ``r - qm`` and
        ``link_error_max`` of ``r - Kr q`` [rad]; ``error_linear``, the frozen
        linear loop's steady ramp error at the final inertia.
    peak_torque, peak_torque_command : float
        ``max |um|`` and ``max |Kt u_c|`` [N m] on the output grid.
    time_in_saturation : float
        [s]
    switchings : tuple of float
        Saturation switching instants [s].
    bounded : bool
        Finite, every state below :data:`BOUND_FACTOR` times its frozen peak.
    settled : bool
        Step: ``qm`` within :data:`SETTLE_BAND` of the final value at the end;
        ramp: ``r - qm`` within it of the linear ramp error.
    max_p_rate : float
        ``max |p'|`` on the output grid [1/(kg m^2 s)].
    nfev : int
    seconds : float
    profile : str
    """

    t: np.ndarray
    r: np.ndarray
    qm: np.ndarray
    link: np.ndarray
    torque: np.ndarray
    torque_command: np.ndarray
    jl: np.ndarray
    reference: str
    amplitude: float
    torque_limit: float
    motor_metrics: StepMetrics | None
    link_metrics: StepMetrics | None
    ramp: dict[str, float]
    peak_torque: float
    peak_torque_command: float
    time_in_saturation: float
    switchings: tuple[float, ...]
    bounded: bool
    settled: bool
    max_p_rate: float
    nfev: int
    seconds: float
    profile: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def stable(self) -> bool:
        """Bounded and settled."""
        return self.bounded and self.settled

    def summary(self) -> list[str]:
        """Report lines.

        Returns
        -------
        list of str
        """
        out = [
            f"{self.reference} of {self.amplitude:g} with {self.profile}; "
            f"{self.t[-1]:g} s, {self.nfev} evaluations, {self.seconds:.2f} s",
            f"  {'STABLE' if self.stable else 'NOT stable'} (bounded {self.bounded}, "
            f"settled {self.settled}); peak |um| {self.peak_torque:.4g} N m (limit "
            f"{self.torque_limit:g}, command {self.peak_torque_command:.4g}), "
            f"{self.time_in_saturation:.4g} s saturated, {len(self.switchings)} switchings",
        ]
        for name, m in (("position", self.motor_metrics), ("link", self.link_metrics)):
            if m is not None:
                ts = m.settling_times.get(0.02, math.nan)
                out.append(
                    f"  {name}: overshoot {100 * m.overshoot:.4g} %, rise time "
                    f"{m.rise_time:.4g} s, settling (2 %) {ts:.4g} s"
                )
        if self.ramp:
            out.append(
                "  ramp: error end {error_end:.4g}, max {error_max:.4g} rad (linear steady "
                "{error_linear:.4g}); link error max {link_error_max:.4g} rad".format(**self.ramp)
            )
        return out


def _profile(jl_profile: Any, lo: float, hi: float, duration: float) -> JlProfile:
    if isinstance(jl_profile, JlProfile):
        prof = jl_profile
    elif callable(jl_profile):
        prof = JlProfile(jl_profile, (), math.nan, "Jl(t) given as a function")
    elif isinstance(jl_profile, int | float) and not isinstance(jl_profile, bool):
        v = check_positive("jl_profile", jl_profile)
        prof = JlProfile(lambda _t: v, (), 0.0, f"Jl = {v:g} kg m^2 held")
    else:
        raise InputError("jl_profile", "must be a JlProfile, a callable t -> Jl, or a number")
    ts = np.unique(np.concatenate([np.linspace(0.0, duration, 1001), prof.breakpoints]))
    vals = np.array([float(prof.fn(float(t))) for t in ts])
    tol = 1e-9 * hi
    if not np.all(np.isfinite(vals)) or vals.min() < lo - tol or vals.max() > hi + tol:
        raise InputError(
            "jl_profile", f"Jl(t) must stay in the scheduled range [{lo:g}, {hi:g}] kg m^2"
        )
    return prof


def _state_scale(lp_closed, p_values, w: np.ndarray, duration: float, ramp: bool) -> np.ndarray:
    """Per-state peak of the unsaturated frozen responses (the atol scale), sampled
    at 0.2 / max|eig| or finer so that no transient is missed."""
    peaks = np.zeros(lp_closed.nstates)
    rho = max(float(np.max(np.abs(np.linalg.eigvals(lp_closed.at(p)[0])))) for p in p_values)
    ts = np.linspace(0.0, duration, max(401, math.ceil(duration * rho / 0.2) + 1))
    for p in p_values:
        A, B, _, _ = lp_closed.at(p)
        n = A.shape[0]
        M = np.zeros((n + 2, n + 2))  # [x; r; slope]
        M[:n, :n], M[:n, n] = A, B[:, 0]
        M[n, n + 1] = 1.0
        E = la.expm(M * (ts[1] - ts[0]))
        z = np.concatenate([np.zeros(n), w])
        for _ in ts:
            peaks = np.maximum(peaks, np.abs(z[:n]))
            z = E @ z
    big = float(peaks.max()) or 1.0
    return np.maximum(peaks, 1e-9 * big)


def _step_metrics(
    f: Callable[[float], float], t: np.ndarray, y: np.ndarray, yf: float
) -> StepMetrics:
    r = y / yf
    ref = refine_on_grid(lambda x: f(x) / yf, t, r, (0.05, 0.02))
    ov = ref.overshoot
    return StepMetrics(
        final_value=yf,
        overshoot=ov,
        rise_time=ref.rise_time,
        settling_times=ref.settling_times,
        peak_time=ref.t_peak if ov > 0 else math.nan,
        peak_value=ref.r_max * yf if ov > 0 else yf,
        undershoot=max(0.0, -float(np.min(r))),
        horizon=float(t[-1]),
        definitions=dict(STEP_DEFINITIONS),
    )


def simulate_moving(
    sched: Any,
    jl_profile: JlProfile | Callable[[float], float] | float,
    *,
    reference: str = "step",
    amplitude: float = 1.0,
    duration: float = 2.0,
    torque_limit: float = 25.0,
    rtol: float = 1e-10,
    t_eval: np.ndarray | None = None,
    loop: ScheduledLoop | None = None,
) -> MovingRun:
    """The saturated scheduled nested loop with ``Jl(t)`` moving (module docstring).

    Parameters
    ----------
    sched : ScheduledDesign
        The scheduled design (see :func:`~flexjoint.schedule.closed_loop.scheduled_loop`).
    jl_profile : JlProfile, callable or float
        ``Jl(t)`` [kg m^2] (e.g. :func:`ramp_profile`), inside the scheduled range.
    reference : {"step", "ramp"}
        ``r = amplitude`` (rad) or ``r = amplitude t`` (rad/s) from ``t = 0``.
    amplitude : float
        Non-zero, ``|amplitude| <= 1e6``.
    duration : float
        [s], in ``(0, 1000]``.
    torque_limit : float
        ``|um| <= torque_limit`` [N m], ``> 0`` (``inf``: no saturation).
    rtol : float
        Relative tolerance of DOP853, in ``[1e-13, 1e-3]``.
    t_eval : array, optional
        Extra output times in ``[0, duration]`` (added to the output grid).
    loop : ScheduledLoop, optional
        The affine loop if already built.

    Returns
    -------
    MovingRun

    Raises
    ------
    InputError
        A bad argument, or ``Jl(t)`` leaves the scheduled range.
    FlexjointError
        The integration failed, or the saturation chatters.

    Examples
    --------
    >>> from flexjoint.schedule.closed_loop import demo_schedule
    >>> prof = ramp_profile(122.082355609927, 1647.77302847327, 3000.0, 0.05)
    >>> run = simulate_moving(demo_schedule(), prof, amplitude=2.0, duration=1.0)
    >>> run.stable, run.peak_torque <= 25.0, run.time_in_saturation > 0
    (True, True, True)
    """
    t_start = time.perf_counter()
    if reference not in _REFERENCES:
        raise InputError("reference", f"must be one of {list(_REFERENCES)}, got {reference!r}")
    amp = float(amplitude)
    if not math.isfinite(amp) or amp == 0.0 or abs(amp) > 1e6:
        raise InputError("amplitude", f"must be non-zero with |A| <= 1e6, got {amplitude!r}")
    T = check_range("duration", duration, 0.0, 1000.0, lo_open=True)
    L = torque_limit
    if isinstance(L, bool) or not isinstance(L, int | float) or not L > 0:
        raise InputError("torque_limit", f"must be > 0 (N m) or inf, got {L!r}")
    rtol = check_range("rtol", rtol, 1e-13, 1e-3)
    loop = scheduled_loop(sched) if loop is None else loop
    lo, hi = loop.jl_range
    prof = _profile(jl_profile, lo, hi, T)
    o, cl = loop.open, loop.closed()
    w0 = np.array([amp, 0.0]) if reference == "step" else np.array([0.0, amp])
    n = o.nstates
    Jf = lambda t: float(prof.fn(t))  # noqa: E731
    # frozen responses at the range's ends and middle, and where the run starts and ends
    ps = (1.0 / Jf(0.0), 1.0 / Jf(T), 1.0 / lo, 1.0 / hi, 1.0 / math.sqrt(lo * hi))
    scale = _state_scale(cl, ps, w0, min(T, SCALE_WINDOW), reference == "ramp")
    atol = rtol * scale
    # mode 0: linear loop; modes +-1: um = +-L on the open loop
    A0c, A1c, Br0, Br1 = cl.A0, cl.A1, cl.B0[:, 0], cl.B1[:, 0]
    A0o, A1o, Bo0, Bo1 = o.A0, o.A1, o.B0[:, 0], o.B1[:, 0]
    bu = o.B0[:, 2]
    U0, U1, V0, V1 = o.C0[0], o.C1[0], o.D0[0, 0], o.D1[0, 0]

    def ref(t: float) -> float:
        return amp if reference == "step" else amp * t

    def cmd(t: float, x: np.ndarray) -> float:
        p = 1.0 / Jf(t)
        return float((U0 + p * U1) @ x + (V0 + p * V1) * ref(t))

    def rhs(mode: int):
        if mode == 0:

            def f(t, x):
                p = 1.0 / Jf(t)
                return A0c @ x + p * (A1c @ x) + (Br0 + p * Br1) * ref(t)

        else:
            u = mode * L

            def f(t, x):
                p = 1.0 / Jf(t)
                return A0o @ x + p * (A1o @ x) + (Bo0 + p * Bo1) * ref(t) + u * bu

        return f

    def events(mode: int) -> list:
        evs: list = []
        if math.isinf(L):
            return evs, []
        specs = {0: [(L, 1.0, 1), (-L, -1.0, -1)], 1: [(L, -1.0, 0)], -1: [(-L, 1.0, 0)]}
        for level, direction, _nxt in specs[mode]:

            def g(t, x, lv=level):
                return cmd(t, x) - lv

            g.terminal, g.direction = True, direction
            evs.append(g)
        return evs, [s[2] for s in specs[mode]]

    ends = sorted({float(b) for b in prof.breakpoints if 0.0 < b < T} | {T})
    segs: list[tuple[float, float, Any, int]] = []
    switch: list[float] = []
    x, t, mode, nfev = np.zeros(n), 0.0, 0, 0
    t_steps: list[np.ndarray] = []
    for t_end in ends:
        while t < t_end * (1 - 1e-15):
            ev, nxt = events(mode)
            sol = solve_ivp(
                rhs(mode), (t, t_end), x, method="DOP853", rtol=rtol, atol=atol,
                events=ev or None, dense_output=True,
            )  # fmt: skip
            nfev += sol.nfev
            if sol.status < 0:
                raise FlexjointError(
                    f"moving-inertia run: integration failed at t = {t:g} s ({sol.message})"
                )
            t_new = float(sol.t[-1])
            segs.append((t, t_new, sol.sol, mode))
            t_steps.append(sol.t)
            x = sol.y[:, -1].copy()
            if not np.all(np.isfinite(x)) or np.any(np.abs(x) > BOUND_FACTOR * 1e3 * scale):
                t = t_new
                break  # diverged: stop (reported unbounded)
            if sol.status == 1:  # an event
                k = next(i for i, te in enumerate(sol.t_events) if te.size)
                mode = nxt[k]
                switch.append(t_new)
                if len(switch) > MAX_SWITCHINGS:
                    raise FlexjointError(
                        f"moving-inertia run: more than {MAX_SWITCHINGS} saturation switchings "
                        f"(chattering near t = {t_new:.6g} s)"
                    )
            t = t_new
        else:
            continue
        break
    t_last = t
    seg_starts = np.array([s[0] for s in segs])

    def state(tq: float) -> np.ndarray:
        k = int(np.clip(np.searchsorted(seg_starts, tq, side="right") - 1, 0, len(segs) - 1))
        return segs[k][2](min(max(tq, segs[k][0]), segs[k][1]))

    def mode_at(tq: float) -> int:
        k = int(np.clip(np.searchsorted(seg_starts, tq, side="right") - 1, 0, len(segs) - 1))
        return segs[k][3]

    extra_t = [] if t_eval is None else [np.asarray(t_eval, float).ravel()]
    tt = np.unique(
        np.concatenate([*t_steps, np.linspace(0.0, t_last, OUTPUT_POINTS), switch, *extra_t])
    )
    tt = tt[(tt >= 0.0) & (tt <= t_last)]
    X = np.array([state(tq) for tq in tt])
    jl = np.array([Jf(tq) for tq in tt])
    pv = 1.0 / jl
    Ucmd = np.einsum("ij,ij->i", U0[None, :] + pv[:, None] * U1[None, :], X)
    rr = np.array([ref(tq) for tq in tt])
    Ucmd = Ucmd + (V0 + pv * V1) * rr
    modes = np.array([mode_at(tq) for tq in tt])
    um = np.where(modes == 0, Ucmd, modes * L) if not math.isinf(L) else Ucmd
    um = np.clip(um, -L, L)
    Cqm, Clink = o.C0[1], o.C0[3]  # constant rows (qm, Kr q)
    qm, link = X @ Cqm, X @ Clink
    t_sat = sum(b - a for a, b, _, m in segs if m != 0)
    ratio = float(np.max(np.abs(X) / scale[None, :])) if np.all(np.isfinite(X)) else math.inf
    bounded = bool(t_last >= T * (1 - 1e-12) and ratio <= BOUND_FACTOR)
    motor = linkm = None
    ramp: dict[str, float] = {}
    Af, Bf, Cf, _ = cl.at(1.0 / Jf(T))
    if reference == "step":
        yss = Cf @ -la.solve(Af, Bf[:, 0] * amp)
        yf_m, yf_l = float(yss[0]), float(yss[2])
        settled = bool(bounded and abs(qm[-1] - yf_m) <= SETTLE_BAND * abs(yf_m))
        if bounded:
            motor = _step_metrics(lambda s: float(Cqm @ state(s)), tt, qm, yf_m)
            linkm = _step_metrics(lambda s: float(Clink @ state(s)), tt, link, yf_l)
    else:
        # steady ramp error of the frozen linear loop: e = r - qm with r = A t
        # x_ss(t) = x1 t + x0 with A x1 = -B amp and A x0 = x1
        x1 = la.solve(Af, -Bf[:, 0] * amp)
        x0 = la.solve(Af, x1)
        e_lin = float(amp * T - Cqm @ (x1 * T + x0))
        err = rr - qm
        ramp = {
            "error_end": float(err[-1]),
            "error_max": float(np.max(np.abs(err))),
            "link_error_max": float(np.max(np.abs(rr - link))),
            "error_linear": e_lin,
        }
        settled = bool(bounded and abs(err[-1] - e_lin) <= SETTLE_BAND * abs(e_lin))
    # |p'| = |Jl'| / Jl^2: the secant of Jl (exact on linear pieces) over the
    # smaller end's Jl^2 (an upper estimate of the interval's largest |p'|)
    dp = np.abs(np.diff(jl)) / np.maximum(np.diff(tt), 1e-300) / np.minimum(jl[:-1], jl[1:]) ** 2
    return MovingRun(
        t=tt,
        r=rr,
        qm=qm,
        link=link,
        torque=um,
        torque_command=Ucmd,
        jl=jl,
        reference=reference,
        amplitude=amp,
        torque_limit=float(L),
        motor_metrics=motor,
        link_metrics=linkm,
        ramp=ramp,
        peak_torque=float(np.max(np.abs(um))),
        peak_torque_command=float(np.max(np.abs(Ucmd))),
        time_in_saturation=float(t_sat),
        switchings=tuple(switch),
        bounded=bounded,
        settled=settled,
        max_p_rate=float(dp.max()) if dp.size else 0.0,
        nfev=int(nfev),
        seconds=time.perf_counter() - t_start,
        profile=prof.description,
        extra={"state_ratio": ratio, "t_end": float(t_last)},
    )
