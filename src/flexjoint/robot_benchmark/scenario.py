"""The 55 s disturbance scenario and the measurement noise of the four-mass
robot-axis benchmark (docs/robot-benchmark.md#disturbances, docs/robot-benchmark.md#noise).

All signals live on the controller grid ``t_k = k Ts`` (``Ts = 0.5 ms``). Every
pulse and step switches on a grid instant, so for the simulator a disturbance
is piecewise *linear* between samples: :attr:`Scenario.wm_start` is its value
just after ``t_k`` and :attr:`Scenario.wm_end` its value just before
``t_{k+1}`` (the chirps are smooth inside their interval; their switch-off is a
jump at a grid instant). The simulator integrates this first-order-hold
representation exactly; the difference to the true chirp between samples is
below ``(omega Ts)^2 / 8 = 2.8e-4`` of the chirp amplitude at 15 Hz.

Measurement noise: Simulink's "band-limited white noise" of power ``P`` held
over ``Ts`` has standard deviation ``sqrt(P / Ts)`` (``0.5e-10 / 0.5e-3 ->
3.162e-4`` rad); here it is drawn from ``numpy.random.default_rng(seed)``, so
the same seed gives identical arrays (the benchmark's own seed 23341 drives
Matlab's generator, which is not reproduced).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError, check_positive

__all__ = [
    "CHIRP_AMPLITUDE",
    "NOISE_POWER",
    "SAMPLE_TIME",
    "SIM_TIME",
    "Scenario",
    "chirp",
    "make_scenario",
    "max_step_disturbance",
    "motor_disturbance",
    "rms_adjust",
    "tool_disturbance",
]

#: controller and noise sample time [s]
SAMPLE_TIME = 0.5e-3
#: length of the scenario [s]
SIM_TIME = 55.0
#: measurement noise power (Simulink band-limited white noise "Cov")
NOISE_POWER = 0.5e-10
#: chirp amplitude [N m], 15 Hz -> 2 Hz over 5 s
CHIRP_AMPLITUDE = 1.5
CHIRP_F1, CHIRP_F2 = 15.0, 2.0

# (amplitude, on, off) of the pulses and steps; off = inf for a step
_TOOL_PULSES = ((5.0, 0.0, 0.5), (-7.0, 25.0, np.inf), (5.0, 27.0, 27.5))
_TOOL_CHIRPS = ((10.5, 15.5), (37.0, 42.0))
_MOTOR_PULSES = ((3.5, 5.0, 5.5), (3.5, 6.0, 25.0), (7.0, 25.0, np.inf), (4.5, 32.0, 32.5))
_MOTOR_CHIRPS = ((16.5, 21.5), (43.0, 48.0))
#: the motor step whose torque is added back in the adjusted RMS torque
_RMS_ADJUST = (3.5, 6.0, 25.0)


def max_step_disturbance() -> float:
    """The largest torque [N m] of a disturbance step that stays on (motor or tool).

    Returns
    -------
    float
        ``max |amplitude|`` over the steps of the scenario (the 7 N m steps
        from 25 s on; the pulses switch off again).

    Examples
    --------
    >>> max_step_disturbance()
    7.0
    """
    return max(abs(a) for a, _, off in _TOOL_PULSES + _MOTOR_PULSES if np.isinf(off))


def chirp(
    t: np.ndarray | float,
    t1: float,
    t2: float,
    amplitude: float = CHIRP_AMPLITUDE,
    f1: float = CHIRP_F1,
    f2: float = CHIRP_F2,
) -> np.ndarray:
    """Chirp ``A sin((t-T1)(2 pi f1 + pi (f2-f1)(t-T1)/(T2-T1)))`` on ``[T1, T2)``.

    The instantaneous frequency sweeps linearly from ``f1`` to ``f2``; outside
    ``[T1, T2)`` the chirp is zero (the benchmark's two switches).

    Parameters
    ----------
    t : numpy.ndarray or float
        Time(s) [s].
    t1, t2 : float
        Switch-on and switch-off times ``T1 < T2`` [s].
    amplitude : float
        Amplitude ``A`` [N m] (the benchmark's 1.5).
    f1, f2 : float
        Start and end frequency [Hz] (the benchmark sweeps 15 Hz -> 2 Hz).

    Returns
    -------
    numpy.ndarray
        The chirp torque [N m], the shape of ``t``.

    Examples
    --------
    >>> float(chirp(10.5, 10.5, 15.5)), float(chirp(15.5, 10.5, 15.5))
    (0.0, 0.0)
    >>> round(float(chirp(10.5 + 1 / 60, 10.5, 15.5)), 3)  # a quarter period at 15 Hz
    1.5
    """
    t = np.asarray(t, dtype=float)
    return np.where((t >= t1) & (t < t2), _chirp_value(t, t1, t2, amplitude, f1, f2), 0.0)


def _chirp_value(t, t1, t2, amplitude, f1, f2):
    tau = t - t1
    return amplitude * np.sin(tau * (2 * np.pi * f1 + np.pi * (f2 - f1) * tau / (t2 - t1)))


def _pulses(t: np.ndarray, pulses) -> np.ndarray:
    out = np.zeros_like(t)
    for amp, on, off in pulses:
        out += np.where((t >= on) & (t < off), amp, 0.0)
    return out


def tool_disturbance(t: np.ndarray | float) -> np.ndarray:
    """Tool-side disturbance torque ``w_a(t)`` [N m] (motor-side units).

    Pulses of 5 N m on [0, 0.5) and [27, 27.5) s, a -7 N m step from 25 s
    and chirps on [10.5, 15.5) and [37, 42) s.

    Parameters
    ----------
    t : numpy.ndarray or float
        Time(s) [s].

    Returns
    -------
    numpy.ndarray
        ``w_a(t)`` [N m], the shape of ``t``.

    Examples
    --------
    >>> tool_disturbance([0.0, 0.5, 26.0, 27.2]).tolist()
    [5.0, 0.0, -7.0, -2.0]
    """
    t = np.asarray(t, dtype=float)
    return _pulses(t, _TOOL_PULSES) + sum(chirp(t, a, b) for a, b in _TOOL_CHIRPS)


def motor_disturbance(t: np.ndarray | float) -> np.ndarray:
    """Motor-side disturbance torque ``w_m(t)`` [N m].

    3.5 N m on [5, 5.5) and [6, 25) s, a 7 N m step from 25 s, a 4.5 N m
    pulse on [32, 32.5) s and chirps on [16.5, 21.5) and [43, 48) s.

    Parameters
    ----------
    t : numpy.ndarray or float
        Time(s) [s].

    Returns
    -------
    numpy.ndarray
        ``w_m(t)`` [N m], the shape of ``t``.

    Examples
    --------
    >>> motor_disturbance([5.2, 6.0, 24.9, 25.0, 32.1]).tolist()
    [3.5, 3.5, 3.5, 7.0, 11.5]
    """
    t = np.asarray(t, dtype=float)
    return _pulses(t, _MOTOR_PULSES) + sum(chirp(t, a, b) for a, b in _MOTOR_CHIRPS)


def rms_adjust(t: np.ndarray | float) -> np.ndarray:
    """The 3.5 N m motor step on ``[6, 25)`` s that the adjusted RMS torque adds
    to the controller torque (the benchmark's "Rms Torque Adjust" signal).

    Parameters
    ----------
    t : numpy.ndarray or float
        Time(s) [s].

    Returns
    -------
    numpy.ndarray
        The adjustment torque [N m] (3.5 or 0), the shape of ``t``.

    Examples
    --------
    >>> rms_adjust([5.0, 6.0, 25.0]).tolist()
    [0.0, 3.5, 0.0]
    """
    return _pulses(np.asarray(t, dtype=float), (_RMS_ADJUST,))


def _left_limits(t_start: np.ndarray, t_end: np.ndarray, pulses, chirps) -> np.ndarray:
    """Value just before ``t_end`` of a signal that is active on ``[t_start, t_end)``."""
    out = _pulses(t_start, pulses)
    for a, b in chirps:
        active = (t_start >= a) & (t_start < b)
        out += np.where(active, _chirp_value(t_end, a, b, CHIRP_AMPLITUDE, CHIRP_F1, CHIRP_F2), 0)
    return out


@dataclass(frozen=True)
class Scenario:
    """Disturbances and noise of one benchmark run on the grid ``t_k = k Ts``.

    Attributes
    ----------
    ts : float
        Sample time [s].
    t : numpy.ndarray
        ``N + 1`` sample instants ``0, Ts, ..., N Ts``.
    wm_start, wm_end, wa_start, wa_end : numpy.ndarray
        ``N`` values each: motor / tool disturbance just after ``t_k`` and just
        before ``t_{k+1}`` (linear in between).
    noise : numpy.ndarray
        ``N + 1`` measurement-noise samples, each held over ``[t_k, t_{k+1})``.
    rms_adjust : numpy.ndarray
        ``N`` values of the RMS adjustment step on ``[t_k, t_{k+1})``.
    seed : int or None
        Noise seed (``None``: noise off).
    """

    ts: float
    t: np.ndarray
    wm_start: np.ndarray
    wm_end: np.ndarray
    wa_start: np.ndarray
    wa_end: np.ndarray
    noise: np.ndarray
    rms_adjust: np.ndarray
    seed: int | None

    @property
    def n_steps(self) -> int:
        """Number of controller steps ``N``."""
        return len(self.wm_start)

    @property
    def duration(self) -> float:
        """Scenario length ``N Ts`` [s]."""
        return self.n_steps * self.ts


def make_scenario(
    seed: int | None = 0,
    *,
    duration: float = SIM_TIME,
    ts: float = SAMPLE_TIME,
    noise_power: float = NOISE_POWER,
    disturbance_scale: float = 1.0,
) -> Scenario:
    """The benchmark scenario (or its first ``duration`` seconds).

    Parameters
    ----------
    seed : int or None
        Seed of the measurement noise (``numpy.random.default_rng``); ``None``
        switches the noise off.
    duration : float
        Length [s]; the benchmark uses 55 s.
    ts : float
        Sample time [s]; must divide every switch time of the scenario
        (0.5 ms does).
    noise_power : float
        Noise power; standard deviation ``sqrt(noise_power / ts)``.
    disturbance_scale : float
        Factor on every disturbance (1 for the benchmark; tests use larger
        values to drive the gear spring through its breakpoints).

    Examples
    --------
    >>> s = make_scenario(seed=1, duration=1.0)
    >>> s.n_steps, round(float(s.noise.std()) / 3.1623e-4, 1)
    (2000, 1.0)
    """
    ts = check_positive("ts", ts)
    duration = check_positive("duration", duration)
    noise_power = check_positive("noise_power", noise_power, allow_zero=True)
    n = int(round(duration / ts))
    if n < 1 or abs(n * ts - duration) > 1e-9 * max(duration, 1.0):
        raise InputError("duration", f"must be a positive multiple of ts = {ts:g}, got {duration}")
    switches = [v for p in _TOOL_PULSES + _MOTOR_PULSES for v in p[1:] if np.isfinite(v)]
    switches += [v for c in _TOOL_CHIRPS + _MOTOR_CHIRPS for v in c]
    off_grid = [v for v in switches if abs(v / ts - round(v / ts)) > 1e-6]
    if off_grid:
        raise InputError("ts", f"must divide the switch times of the scenario, e.g. {off_grid[0]}")
    k = np.arange(n + 1)
    t = k * ts
    t0, t1 = t[:-1], t[1:]
    if seed is None:
        noise = np.zeros(n + 1)
    else:
        rng = np.random.default_rng(seed)
        noise = rng.standard_normal(n + 1) * np.sqrt(noise_power / ts)
    sc = float(disturbance_scale)
    return Scenario(
        ts=ts,
        t=t,
        wm_start=sc * motor_disturbance(t0),
        wm_end=sc * _left_limits(t0, t1, _MOTOR_PULSES, _MOTOR_CHIRPS),
        wa_start=sc * tool_disturbance(t0),
        wa_end=sc * _left_limits(t0, t1, _TOOL_PULSES, _TOOL_CHIRPS),
        noise=noise,
        rms_adjust=sc * rms_adjust(t0),
        seed=seed,
    )
