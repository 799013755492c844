"""Time-domain and loop metrics with stated definitions (docs/method.md#metrics).

* :func:`step_metrics` — overshoot, rise time, settling times, peak of the
  *exact* step response of a stable SISO closed loop;
* :func:`ramp_error` — steady-state error to a ramp, from the loop type and
  velocity constant (exact limit, no simulation);
* :func:`loop_margins` — crossover frequency, gain, phase and stability margins
  of an open loop.

Every result carries a ``definitions`` dict saying what each number means, so a
report can quote it next to the study's printed values.

The step response is computed by exact discretisation: on each segment of
constant step ``h`` the state advances with ``x+ = e^{Ah} x + (∫ e^{Aτ} dτ) B``
(one matrix exponential of the augmented matrix ``[[A, B], [0, 0]]`` per
segment), so the samples are exact up to rounding. The step ``h`` starts at
``0.02 / max|λ|`` and doubles every :data:`SEGMENT_STEPS` steps (capped so
that still-ringing oscillatory modes keep ≥ 40 samples a period), which
covers a horizon of ten times the slowest time constant — including slow
pole–zero doublets — with a few thousand samples. Crossing times are then
refined by root finding on the exact response between samples, and the peak
by a bounded scalar search.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np
import scipy.linalg as la
import scipy.optimize as opt

from ..errors import InputError, check_positive, check_range
from ..lti import BATCH_MAX_STATES, frequency_response, is_stable, ssbal, to_zpk

__all__ = [
    "LoopMargins",
    "RampError",
    "RefinedResponse",
    "StepMetrics",
    "loop_margins",
    "ramp_error",
    "refine_on_grid",
    "step_metrics",
    "step_response_exact",
]

#: Steps per constant-step segment of the step-response grid.
SEGMENT_STEPS = 200
#: Default cap on the simulation horizon (s) when none is given.
MAX_HORIZON = 1e6


def _siso_ss(name: str, sys: control.LTI) -> control.StateSpace:
    if not isinstance(sys, control.LTI):
        raise InputError(name, f"must be a python-control LTI system, got {type(sys).__name__}")
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise InputError(name, "must be SISO")
    ss = control.ss(sys)
    if ss.isdtime(strict=True):
        raise InputError(name, "must be a continuous-time system")
    return ssbal(ss)


def _require_stable(name: str, ss: control.StateSpace, what: str) -> None:
    if not is_stable(ss):
        ev = la.eigvals(ss.A)
        bad = ev[ev.real >= -1e-10 * (1.0 + np.abs(ev))]
        raise InputError(
            name, f"the {what} is unstable; unstable poles: {np.array2string(bad, precision=6)}"
        )


# --------------------------------------------------------------------------- step response
#: Largest eigenvector-matrix condition number for the modal transition path.
MODAL_COND_MAX = 1e4


class _ExactStep:
    """Exact step response of ``(A, B, C, D)`` at arbitrary times.

    The transition over a step ``h`` is ``expm([[A, B], [0, 0]] h)``. When ``A``
    is diagonalisable with a well-conditioned eigenvector matrix
    (``cond(V) <= MODAL_COND_MAX``) and no eigenvalue near zero, the same
    transition is evaluated in modal coordinates, ``V diag(e^{λh}) V⁻¹`` and
    ``V diag((e^{λh} − 1)/λ) V⁻¹ B`` — exact up to ``cond(V)·eps`` and much
    cheaper than a Padé ``expm`` for the many point evaluations of the
    root-finding refinements.
    """

    def __init__(self, ss: control.StateSpace) -> None:
        self.A = np.asarray(ss.A, dtype=float)
        self.b = np.asarray(ss.B, dtype=float)[:, 0]
        self.c = np.asarray(ss.C, dtype=float)[0, :]
        self.d = float(np.asarray(ss.D)[0, 0])
        self.n = self.A.shape[0]
        self._M = np.zeros((self.n + 1, self.n + 1))
        self._M[: self.n, : self.n] = self.A
        self._M[: self.n, self.n] = self.b
        self._modal = None
        if self.n:
            lam, V = la.eig(self.A)
            scale = float(np.max(np.abs(lam))) if lam.size else 1.0
            if np.linalg.cond(V) <= MODAL_COND_MAX and np.min(np.abs(lam)) > 1e-9 * scale:
                Vi = la.inv(V)
                self._modal = (lam, V, Vi, Vi @ self.b)

    def transition(self, h: float) -> tuple[np.ndarray, np.ndarray]:
        if self._modal is not None:
            lam, V, Vi, bt = self._modal
            e = np.exp(lam * h)
            Phi = (V * e) @ Vi
            gam = V @ ((e - 1.0) / lam * bt)
            return Phi.real, gam.real
        E = la.expm(self._M * h)
        return E[: self.n, : self.n], E[: self.n, self.n]

    def output(self, x: np.ndarray) -> np.ndarray:
        return self.c @ x + self.d


def _grid_and_states(
    sys: _ExactStep, poles: np.ndarray, t_end: float
) -> tuple[np.ndarray, np.ndarray]:
    wmax = float(np.max(np.abs(poles))) if poles.size else 1.0 / t_end
    h = min(0.02 / wmax, t_end / SEGMENT_STEPS)
    osc = poles[np.abs(poles.imag) > 1e-12 * (1.0 + np.abs(poles))]
    times = [0.0]
    states = [np.zeros(sys.n)]
    t, x = 0.0, np.zeros(sys.n)
    while t < t_end:
        Phi, gam = sys.transition(h)
        for _ in range(SEGMENT_STEPS):
            if t + h > t_end * (1.0 + 1e-12):
                break
            x = Phi @ x + gam
            t = t + h
            times.append(t)
            states.append(x)
        if t + h > t_end * (1.0 + 1e-12) and t < t_end:
            Phi_e, gam_e = sys.transition(t_end - t)
            x = Phi_e @ x + gam_e
            t = t_end
            times.append(t)
            states.append(x)
            break
        h_new = 2.0 * h
        ringing = osc[-osc.real * t < 14.0] if osc.size else osc
        if ringing.size:
            h_new = min(h_new, float(np.min(2.0 * np.pi / np.abs(ringing.imag))) / 40.0)
        h = max(h, h_new)
    return np.asarray(times), np.asarray(states).T


def step_response_exact(
    T: control.LTI, t_final: float | None = None, *, max_horizon: float = MAX_HORIZON
) -> tuple[np.ndarray, np.ndarray]:
    """Exact unit-step response of a stable SISO system on an adaptive grid.

    Parameters
    ----------
    T : control.LTI
        A stable continuous-time SISO system (typically a closed loop).
    t_final : float, optional
        Horizon in s; by default ten times the slowest time constant, capped at
        ``max_horizon``.
    max_horizon : float
        Upper bound on the automatic horizon in s (default :data:`MAX_HORIZON`).

    Returns
    -------
    t, y : numpy.ndarray
        Sample times (non-uniform, see the module docstring) and outputs.

    Examples
    --------
    >>> t, y = step_response_exact(control.tf([1.0], [1.0, 1.0]), t_final=5.0)
    >>> bool(np.allclose(y, 1 - np.exp(-t), atol=1e-12))
    True
    """
    ss = _siso_ss("T", T)
    _require_stable("T", ss, "system")
    sys = _ExactStep(ss)
    poles = la.eigvals(ss.A) if ss.nstates else np.array([])
    t_end = _horizon(poles, t_final, max_horizon)
    t, X = _grid_and_states(sys, poles, t_end)
    return t, sys.output(X) if sys.n else np.full(t.shape, sys.d)


#: Grid local maxima within this fraction of the grid overshoot of the grid
#: maximum are refined as peak candidates (see :func:`step_metrics`).
PEAK_CANDIDATE_FRACTION = 0.1


def _horizon(poles: np.ndarray, t_final: float | None, max_horizon: float) -> float:
    if t_final is not None:
        return check_positive("t_final", t_final)
    if poles.size == 0:
        return 1.0
    tau_slow = 1.0 / float(np.min(-poles.real))
    return min(10.0 * tau_slow, check_positive("max_horizon", max_horizon))


@dataclass(frozen=True)
class StepMetrics:
    """Step-response metrics of a stable SISO closed loop.

    ``settling_times`` maps each band (relative half-width, e.g. 0.05) to the
    settling time in seconds (``inf`` if not settled within the horizon).
    """

    final_value: float
    overshoot: float
    rise_time: float
    settling_times: dict[float, float]
    peak_time: float
    peak_value: float
    undershoot: float
    horizon: float
    definitions: dict[str, str] = field(repr=False)

    @property
    def settling_time(self) -> float:
        """Settling time for the first band requested (5 % by default)."""
        return next(iter(self.settling_times.values()))

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form (JSON friendly) including the definitions."""
        return {
            "final_value": self.final_value,
            "overshoot": self.overshoot,
            "rise_time": self.rise_time,
            "settling_times": {f"{100 * b:g}%": v for b, v in self.settling_times.items()},
            "peak_time": self.peak_time,
            "peak_value": self.peak_value,
            "undershoot": self.undershoot,
            "horizon": self.horizon,
            "definitions": dict(self.definitions),
        }


def _step_definitions(bands: tuple[float, ...]) -> dict[str, str]:
    d = {
        "final_value": "DC gain of the closed loop, -C A^-1 B + D (not the last simulated sample)",
        "overshoot": "(max y - y_final) / |y_final| as a fraction; 0 if y never exceeds y_final",
        "rise_time": "time from 10 % to 90 % of the final value (DC gain), first crossings, "
        "interpolated on the exact response",
        "peak_time": "time of the maximum of y (NaN if there is no overshoot)",
        "peak_value": "maximum of y; equals the final value if there is no overshoot",
        "undershoot": "max(0, -min y / y_final): initial response in the wrong direction",
        "horizon": "simulated time span (s): 10x the slowest closed-loop time constant "
        "unless t_final is given",
    }
    for b in bands:
        d[f"settling_time_{100 * b:g}%"] = (
            f"last time |y - y_final| > {100 * b:g} % of |y_final| (interpolated); "
            "inf if not settled within the horizon"
        )
    return d


def _first_crossing(f, times: np.ndarray, vals: np.ndarray, level: float) -> float:
    idx = np.nonzero(vals >= level)[0]
    if idx.size == 0:
        return math.nan
    k = int(idx[0])
    if k == 0:
        return float(times[0])
    return float(opt.brentq(lambda t: f(t) - level, times[k - 1], times[k], xtol=1e-14, rtol=1e-13))


@dataclass(frozen=True)
class RefinedResponse:
    """Metrics of a normalised response (final value 1), refined on its exact form.

    ``rise_time`` (10 % to 90 %), ``overshoot`` (``max(0, r_max - 1)``), the
    peak ``r_max`` and its instant ``t_peak`` (the sampled maximum if nothing
    exceeds it), and ``settling_times`` per band (``inf``: not settled).
    """

    rise_time: float
    overshoot: float
    r_max: float
    t_peak: float
    settling_times: dict[float, float]


def refine_on_grid(
    f: Callable[[float], float], times: np.ndarray, r: np.ndarray, bands: tuple[float, ...]
) -> RefinedResponse:
    """Rise time, overshoot, peak and settling times of a normalised response.

    ``r`` samples the response (final value 1) at ``times``; ``f(t)`` evaluates
    it exactly anywhere. Crossings of 10 % / 90 % and the last exits from each
    band are bracketed on the samples and found by root finding on ``f``; every
    interior sampled local maximum within :data:`PEAK_CANDIDATE_FRACTION` of the
    sampled overshoot of the sampled maximum is refined by a bounded scalar
    search (two humps of nearly equal height may swap between the samples and
    the exact response).

    Parameters
    ----------
    f : callable
        ``f(t)``: the normalised response at any ``t`` in ``[times[0], times[-1]]``.
    times : numpy.ndarray
        Increasing sample instants.
    r : numpy.ndarray
        ``f`` at ``times``.
    bands : tuple of float
        Settling band half-widths (relative to the final value 1).

    Returns
    -------
    RefinedResponse
        Rise time, overshoot, peak and its instant, settling times.

    Examples
    --------
    >>> t = np.linspace(0.0, 10.0, 201)
    >>> f = lambda x: 1.0 - math.exp(-x)
    >>> m = refine_on_grid(f, t, 1.0 - np.exp(-t), (0.05,))
    >>> round(m.rise_time, 6), m.overshoot, round(m.settling_times[0.05], 6)  # ln 9, none, ln 20
    (2.197225, 0.0, 2.995732)
    """
    t10 = _first_crossing(f, times, r, 0.1)
    t90 = _first_crossing(f, times, r, 0.9)
    rise = t90 - t10

    k = int(np.argmax(r))
    rmax, tpk = float(r[k]), float(times[k])
    # every interior grid local maximum within PEAK_CANDIDATE_FRACTION of the grid
    # overshoot of the grid maximum is refined: two humps of nearly equal height
    # may swap between the grid and the exact response
    thr = rmax - PEAK_CANDIDATE_FRACTION * abs(rmax - 1.0) - 1e-12
    inner = np.arange(1, times.size - 1)
    cand = inner[(r[1:-1] >= r[:-2]) & (r[1:-1] >= r[2:]) & (r[1:-1] >= thr)]
    for kc in cand:
        res = opt.minimize_scalar(
            lambda t: -f(t),
            bounds=(times[kc - 1], times[kc + 1]),
            method="bounded",
            options={"xatol": 1e-12 * max(1.0, times[kc + 1])},
        )
        if -res.fun > rmax:
            rmax, tpk = float(-res.fun), float(res.x)
    overshoot = max(0.0, rmax - 1.0)

    settling: dict[float, float] = {}
    err = np.abs(r - 1.0)
    for b in bands:
        outside = np.nonzero(err > b)[0]
        if outside.size == 0:
            settling[b] = 0.0
        elif outside[-1] == times.size - 1:
            settling[b] = math.inf
        else:
            j = int(outside[-1])
            sgn = 1.0 if r[j] > 1.0 else -1.0
            settling[b] = float(
                opt.brentq(
                    lambda t, s=sgn, b=b: s * (f(t) - 1.0) - b,
                    times[j],
                    times[j + 1],
                    xtol=1e-14,
                    rtol=1e-13,
                )
            )
    return RefinedResponse(rise, overshoot, rmax, tpk, settling)


def step_metrics(
    T: control.LTI,
    *,
    t_final: float | None = None,
    settling_bands: tuple[float, ...] = (0.05, 0.02),
    max_horizon: float = MAX_HORIZON,
) -> StepMetrics:
    """Overshoot, rise time, settling times and peak of the exact step response.

    Parameters
    ----------
    T : control.LTI
        Stable SISO continuous-time closed loop with non-zero DC gain.
    t_final : float, optional
        Horizon (s). Default: 10 times the slowest closed-loop time constant
        (capped at ``max_horizon``), long enough for slow pole–zero doublets.
    settling_bands : tuple of float, optional
        Relative band half-widths in ``(0, 1)`` (default 5 % and 2 %).
    max_horizon : float, optional
        Cap (s) on the automatic horizon.

    Raises
    ------
    InputError
        If ``T`` is unstable (the unstable poles are listed), not SISO, or
        has zero DC gain.

    Examples
    --------
    >>> m = step_metrics(control.tf([1.0], [1.0, 1.0]))
    >>> round(m.rise_time, 6), round(m.settling_time, 6), m.overshoot
    (2.197225, 2.995732, 0.0)
    """
    bands = tuple(
        check_range("settling_bands", b, 0.0, 1.0, lo_open=True, hi_open=True)
        for b in settling_bands
    )
    if not bands:
        raise InputError("settling_bands", "must contain at least one band in (0, 1)")
    ss = _siso_ss("T", T)
    _require_stable("T", ss, "closed loop")
    sys = _ExactStep(ss)
    if sys.n == 0:
        raise InputError("T", "is a static gain; step metrics need dynamics")
    yf = float(sys.d - sys.c @ la.solve(sys.A, sys.b))
    if abs(yf) <= 1e-14 * (1.0 + abs(sys.d) + float(np.abs(sys.c).sum())):
        raise InputError("T", "has zero DC gain; metrics relative to the final value are undefined")
    poles = la.eigvals(sys.A)
    t_end = _horizon(poles, t_final, max_horizon)
    times, X = _grid_and_states(sys, poles, t_end)
    r = sys.output(X) / yf  # normalised response, final value 1

    def r_at(t: float) -> float:
        k = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, times.size - 1))
        Phi, gam = sys.transition(t - times[k])
        return float(sys.output(Phi @ X[:, k] + gam) / yf)

    ref = refine_on_grid(r_at, times, r, bands)
    if ref.overshoot == 0.0:
        peak_time, peak_value = math.nan, yf
    else:
        peak_time, peak_value = ref.t_peak, ref.r_max * yf

    return StepMetrics(
        final_value=yf,
        overshoot=ref.overshoot,
        rise_time=ref.rise_time,
        settling_times=ref.settling_times,
        peak_time=peak_time,
        peak_value=peak_value,
        undershoot=max(0.0, -float(np.min(r))),
        horizon=t_end,
        definitions=_step_definitions(bands),
    )


# --------------------------------------------------------------------------- ramp error
@dataclass(frozen=True)
class RampError:
    """Steady-state error to a ramp ``R0 t`` of a stable unity-feedback loop."""

    error: float
    system_type: int
    velocity_constant: float
    definitions: dict[str, str] = field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form including the definitions."""
        return {
            "error": self.error,
            "system_type": self.system_type,
            "velocity_constant": self.velocity_constant,
            "definitions": dict(self.definitions),
        }


_RAMP_DEFS = {
    "error": "steady-state error to the ramp R0 t: e = Kd R0 lim_{s->0} S(s)/s "
    "(= Kd R0 / Kv for type 1, inf for type 0, 0 for type >= 2)",
    "system_type": "number of integrators of the open loop (poles at 0 minus zeros at 0)",
    "velocity_constant": "Kv = lim_{s->0} s L(s) (0 for type 0, inf for type >= 2)",
}


def ramp_error(
    sys: control.LTI,
    *,
    closed_loop: bool = False,
    R0: float = 1.0,
    Kd: float = 1.0,
    tol: float = 1e-11,
) -> RampError:
    """Exact steady-state error of a unity-feedback loop to the ramp ``R0 t``.

    Parameters
    ----------
    sys : control.LTI
        Open loop ``L`` (default) or, with ``closed_loop=True``, the closed
        loop ``T = L/(1+L)``.
    R0, Kd : float, optional
        Ramp slope and feedback gain (``|e_r∞| = Kd |S*(0)| R0``, docs/method.md#specs).
    tol : float, optional
        Poles / zeros with ``|p| <= tol (1 + max|p|)`` count as at the origin
        (open loop); for a closed loop, ``|S(0)| <= tol`` counts as zero.

    Raises
    ------
    InputError
        If the closed loop is unstable (the unstable poles are listed).

    Examples
    --------
    >>> r = ramp_error(control.tf([10.0], [1.0, 2.0, 0.0]))
    >>> r.system_type, r.velocity_constant, r.error
    (1, 5.0, 0.2)
    """
    R0 = check_positive("R0", R0)
    Kd = check_positive("Kd", Kd)
    if closed_loop:
        Tss = _siso_ss("T", sys)
        _require_stable("T", Tss, "closed loop")
        A, B, C, D = Tss.A, Tss.B, Tss.C, Tss.D
        S0 = float(1.0 - (D - C @ la.solve(A, B))[0, 0])
        if abs(S0) > tol:
            return RampError(math.inf, 0, 0.0, dict(_RAMP_DEFS))
        dS0 = float((C @ la.solve(A, la.solve(A, B)))[0, 0])  # S'(0) = -T'(0) = C A^-2 B
        if abs(dS0) <= tol * (1.0 + float(la.norm(la.solve(A, B)))):
            return RampError(0.0, 2, math.inf, dict(_RAMP_DEFS))
        return RampError(Kd * R0 * abs(dS0), 1, 1.0 / dS0, dict(_RAMP_DEFS))
    Lss = _siso_ss("L", sys)
    _require_stable("L", control.feedback(Lss, 1), "closed loop")
    Lz = to_zpk(sys)
    k, z, p = Lz.gain, Lz.zeros, Lz.poles
    scale = 1.0 + float(np.max(np.abs(np.concatenate([p, z])), initial=0.0))
    p0 = np.abs(p) <= tol * scale
    z0 = np.abs(z) <= tol * scale
    typ = int(p0.sum() - z0.sum())
    if typ <= 0:
        return RampError(math.inf, max(typ, 0), 0.0, dict(_RAMP_DEFS))
    if typ >= 2:
        return RampError(0.0, typ, math.inf, dict(_RAMP_DEFS))
    kv = k * np.prod(-z[~z0]) / np.prod(-p[~p0])
    kv = float(kv.real)
    return RampError(Kd * R0 / abs(kv), 1, kv, dict(_RAMP_DEFS))


# --------------------------------------------------------------------------- margins
@dataclass(frozen=True)
class LoopMargins:
    """Classical margins of an open loop ``L`` (negative unity feedback)."""

    omega_c: float
    gain_margin: float
    phase_margin: float
    stability_margin: float
    omega_pc: float
    omega_sm: float
    gain_crossovers: tuple[float, ...]
    definitions: dict[str, str] = field(repr=False)
    omega_pc_limit: float = math.inf

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form including the definitions."""
        return {
            "omega_c": self.omega_c,
            "gain_margin": self.gain_margin,
            "gain_margin_dB": 20 * math.log10(self.gain_margin)
            if 0 < self.gain_margin < math.inf
            else self.gain_margin,
            "phase_margin": self.phase_margin,
            "stability_margin": self.stability_margin,
            "omega_pc": self.omega_pc,
            "omega_sm": self.omega_sm,
            "gain_crossovers": list(self.gain_crossovers),
            "omega_pc_limit": self.omega_pc_limit,
            "phase_crossover": (
                f"at {self.omega_pc:.6g} rad/s"
                if math.isfinite(self.omega_pc)
                else f"none below {self.omega_pc_limit:.3g} rad/s"
            ),
            "definitions": dict(self.definitions),
        }


_MARGIN_DEFS = {
    "omega_c": "gain crossover frequency (rad/s): |L(j omega_c)| = 1, the one that sets "
    "the phase margin (python-control stability_margins)",
    "gain_margin": "1/|L(j omega_pc)| at the phase crossover (absolute; inf if the phase "
    "never crosses -180 deg below omega_pc_limit)",
    "omega_pc_limit": "highest phase crossover considered (rad/s): 1e3 x the fastest pole or "
    "zero of L; beyond it |L| is at round-off and a crossing says nothing about the loop",
    "phase_crossover": "where the phase crosses -180 deg, or 'none below omega_pc_limit'",
    "phase_margin": "180 deg + arg L(j omega_c), in degrees",
    "stability_margin": "minimum distance of the Nyquist curve L(j omega) to -1 (= 1/||S||inf)",
    "omega_pc": "phase crossover frequency (rad/s) of the gain margin",
    "omega_sm": "frequency (rad/s) of the stability margin",
    "gain_crossovers": "every frequency where |L(j omega)| = 1, from a dense log grid "
    "refined by root finding",
}


#: Largest condition number of the eigenvector matrix for which the crossover
#: grid is evaluated in modal form (:func:`_log_gain_on_grid`).
MODAL_COND_MAX = 1e8
#: Safety factor on the modal form's first-order error bound.
MODAL_ERR_FACTOR = 1e3


def _modal_gain(L: control.StateSpace, w: np.ndarray) -> np.ndarray | None:
    """``|L(jw)|`` from the modal form, each point whose distance to 1 is within
    its rounding bound set to NaN; ``None`` where the modal form is not used (no
    states, more than ``BATCH_MAX_STATES``, or ``κ(V)`` above :data:`MODAL_COND_MAX`)."""
    A, B, C, D = (np.asarray(m, dtype=float) for m in (L.A, L.B, L.C, L.D))
    n = A.shape[0]
    if not 0 < n <= BATCH_MAX_STATES:  # (the grid x n terms within the memory bound)
        return None
    try:
        lam, V = la.eig(A)
        kappa = float(np.linalg.cond(V))
        if not (np.isfinite(kappa) and kappa <= MODAL_COND_MAX):
            return None
        res = (C @ V)[0] * la.solve(V, B)[:, 0]
    except (np.linalg.LinAlgError, ValueError):
        return None
    with np.errstate(all="ignore"):
        terms = res[None, :] / (1j * w[:, None] - lam[None, :])
        mag = np.abs(terms.sum(axis=1) + D[0, 0])
        err = MODAL_ERR_FACTOR * n * np.finfo(float).eps * kappa
        err = err * (np.abs(terms).sum(axis=1) + abs(D[0, 0]))
        mag[~(np.abs(mag - 1.0) > err)] = np.nan  # in doubt (or not finite)
    return mag


def _log_gain_on_grid(L: control.StateSpace, w: np.ndarray) -> np.ndarray:
    """``log|L(jw)|`` on the dense bracketing grid of :func:`_gain_crossovers`.

    In modal form, ``D + sum_i (C v_i)(u_i B) / (jw - lambda_i)``: O(n) per
    frequency instead of one n x n solve (about 20x faster on 20000 points).
    Only the *sign* matters here (it brackets the crossovers, which root finding
    then refines on the exact solve), so each point carries a first-order bound
    of the modal sum's rounding error, ``c·n·u·κ(V)·sum_i |terms|``; every point
    where that bound could flip the sign, and the whole grid when ``κ(V)``
    exceeds :data:`MODAL_COND_MAX`, is evaluated by the exact solve."""
    mag = _modal_gain(L, w)
    if mag is None:
        mag = np.abs(frequency_response(L, w))
    else:
        doubt = np.isnan(mag)
        if doubt.any():
            mag[doubt] = np.abs(frequency_response(L, w[doubt]))
    with np.errstate(divide="ignore"):
        return np.log(mag)


def _gain_crossovers(L: control.StateSpace) -> tuple[float, ...]:
    Lz = to_zpk(L)
    r = np.abs(np.concatenate([Lz.zeros, Lz.poles]))
    r = r[r > 0]
    lo = float(r.min()) * 1e-3 if r.size else 1e-3
    hi = float(r.max()) * 1e3 if r.size else 1e3
    w = np.logspace(np.log10(lo), np.log10(hi), 20000)

    def g(x: float | np.ndarray) -> np.ndarray:
        return np.log(np.abs(frequency_response(L, np.atleast_1d(x))))

    v = _log_gain_on_grid(L, w)
    out = []
    for i in np.nonzero(np.sign(v[:-1]) * np.sign(v[1:]) < 0)[0]:
        # the bracket on the exact solve, which the refinement uses (the modal grid's
        # error bound makes a disagreement unlikely, not impossible)
        if not float(g(w[i])[0]) * float(g(w[i + 1])[0]) < 0:
            continue
        out.append(
            float(opt.brentq(lambda x: float(g(x)[0]), w[i], w[i + 1], xtol=1e-14, rtol=1e-13))
        )
    return tuple(out)


def loop_margins(L: control.LTI) -> LoopMargins:
    """Crossover frequency, gain / phase / stability margins of the open loop ``L``.

    Uses ``control.stability_margins`` for the margins, ignoring crossings below
    ``1e-6`` times the slowest non-zero pole/zero modulus (treated as static
    gain: rounding noise around an integrator must not produce a spurious
    phase crossover at ω ≈ 0). The list of all gain crossovers is computed
    independently (grid + root finding).

    Parameters
    ----------
    L : control.LTI
        The SISO open loop (continuous time).

    Returns
    -------
    LoopMargins
        ``omega_c`` [rad/s], ``gain_margin`` (absolute, not dB),
        ``phase_margin`` [deg], ``stability_margin`` and the crossover lists.

    Examples
    --------
    >>> m = loop_margins(control.tf([1.0], [1.0, 1.0, 0.0]))
    >>> round(m.omega_c, 4), round(m.phase_margin, 2)
    (0.7862, 51.83)
    """
    Lss = _siso_ss("L", L)
    Lz = to_zpk(L)
    r = np.abs(np.concatenate([Lz.zeros, Lz.poles]))
    r = r[r > 1e-9 * float(np.max(r, initial=0.0))]
    epsw = 1e-6 * float(np.min(r)) if r.size else 0.0
    sysdata = L if isinstance(L, control.TransferFunction) else Lss
    gm, pm, sm, wpc, wgc, wms = control.stability_margins(sysdata, epsw=epsw)
    # phase crossovers far beyond the loop's dynamics are round-off (a velocity loop
    # showed a 297.9 dB margin at 4e9 rad/s): keep those below 1e3 x its fastest root
    wpc_limit = 1e3 * float(np.max(r)) if r.size else math.inf
    if math.isfinite(wpc) and wpc > wpc_limit:
        gms, _, _, w180s, _, _ = control.stability_margins(sysdata, returnall=True, epsw=epsw)
        gms, w180s = np.asarray(gms, float), np.asarray(w180s, float)
        keep = np.isfinite(gms) & (w180s <= wpc_limit)
        if keep.any():
            i = int(np.argmin(np.abs(np.log(gms[keep]))))
            gm, wpc = float(gms[keep][i]), float(w180s[keep][i])
        else:
            gm, wpc = math.inf, math.nan
    return LoopMargins(
        omega_c=float(wgc),
        gain_margin=float(gm),
        phase_margin=float(pm),
        stability_margin=float(sm),
        omega_pc=float(wpc),
        omega_sm=float(wms),
        gain_crossovers=_gain_crossovers(Lss),
        definitions=dict(_MARGIN_DEFS),
        omega_pc_limit=wpc_limit,
    )
