"""Discretisation of controllers and checks of the discrete loop (docs/method.md#discretisation).

* :func:`discretize` — Tustin (optionally prewarped) or zero-order-hold
  discretisation of a continuous SISO controller at the drive's sample rate,
  through python-control's :func:`control.sample_system` (SciPy's
  ``cont2discrete`` underneath); refuses controllers with poles beyond the
  Nyquist frequency unless told otherwise;
* :func:`nyquist_ratio` — the largest pole modulus over the Nyquist frequency
  ``pi fs``;
* :func:`compare_discrete` — largest relative difference between the
  continuous and the discrete frequency responses up to a stated fraction of
  Nyquist;
* :func:`discrete_loop_check` — the sampled-data loop (ZOH-discretised plant,
  discrete controller) against the continuous loop: step metrics and the
  closed-loop frequency response, within stated tolerances.

Conventions: ``fs`` in Hz, ``dt = 1/fs``; frequencies in rad/s; the Nyquist
frequency is ``omega_N = pi fs``. The discrete frequency response is
``K_d(exp(j omega dt))``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np
import scipy.linalg as la

from ..analysis.metrics import refine_on_grid, step_metrics
from ..errors import InputError, check_positive, check_range
from ..lti import continuous_siso_ss, frequency_response, is_stable, ssbal, to_zpk

__all__ = [
    "DEFAULT_FREQ_TOL",
    "DEFAULT_MAX_FRACTION",
    "DEFAULT_OVERSHOOT_ATOL",
    "MAX_FS",
    "MIN_NYQUIST_RATIO",
    "DEFAULT_RISE_TIME_RTOL",
    "DiscreteLoopCheck",
    "DiscretisationWarning",
    "FrequencyComparison",
    "METHODS",
    "NYQUIST_WARN_RATIO",
    "compare_discrete",
    "discrete_loop_check",
    "discrete_step",
    "discretize",
    "nyquist_ratio",
    "sampled_step_metrics",
]

#: Discretisation methods understood by :func:`discretize`.
METHODS = ("tustin", "zoh")
#: A controller pole above this fraction of Nyquist triggers a warning.
NYQUIST_WARN_RATIO = 0.25
#: Smallest accepted fastest-pole / Nyquist ratio: sampled faster than that, the
#: discrete poles crowd at z = 1 and the coefficients lose the controller to
#: round-off (at fs = 1e300 Hz every pole sat at z = 1 and the frequency check
#: read inf); a controller without a pole off the origin is bounded by MAX_FS.
MIN_NYQUIST_RATIO = 1e-4
#: Largest accepted sample rate [Hz].
MAX_FS = 1e9
#: Default upper end of the compared band, as a fraction of Nyquist.
DEFAULT_MAX_FRACTION = 0.2
#: Default tolerance on the overshoot difference (absolute, as a fraction).
DEFAULT_OVERSHOOT_ATOL = 0.005
#: Default tolerance on the rise-time difference (relative).
DEFAULT_RISE_TIME_RTOL = 0.02
#: Default tolerance on ``max |T_d - T_c| / max |T_c|`` over the compared band.
DEFAULT_FREQ_TOL = 0.05
#: Samples per block of the vectorised discrete step recursion.
_BLOCK = 512
#: Largest number of samples :func:`discrete_step` simulates.
MAX_STEP_SAMPLES = 5_000_000


class DiscretisationWarning(UserWarning):
    """A controller pole is fast compared with the Nyquist frequency."""


def _fs(fs: Any) -> float:
    x = check_positive("fs", fs)
    if x > MAX_FS:
        raise InputError("fs", f"must lie in (0, {MAX_FS:g}] Hz, got {x:g}")
    return x


def _siso_ct(name: str, sys: Any) -> control.StateSpace:
    return continuous_siso_ss(name, sys)


def nyquist_ratio(K: control.LTI, fs: float) -> float:
    """Largest pole modulus of a continuous system over the Nyquist frequency.

    ``max |p| / (pi fs)``; 0 for a static gain. Tustin maps a pole of modulus
    ``|p|`` through the frequency warping ``omega -> (2/dt) tan(omega dt/2)``,
    which is accurate only well below Nyquist; ZOH aliases oscillatory poles
    whose imaginary part exceeds Nyquist.

    Parameters
    ----------
    K : control.LTI
        A continuous-time SISO system.
    fs : float
        Sampling frequency in Hz (> 0); Nyquist is ``pi fs`` rad/s.

    Returns
    -------
    float
        ``max |p| / (pi fs)`` (dimensionless).

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> round(nyquist_ratio(zpk(800.0, [], [-800.0]), 2000.0), 4)
    0.1273
    """
    fs = _fs(fs)
    ss = _siso_ct("K", K)
    if ss.nstates == 0:
        return 0.0
    return float(np.max(np.abs(la.eigvals(ss.A)))) / (math.pi * fs)


def discretize(
    K: control.LTI,
    fs: float,
    method: str = "tustin",
    prewarp: float | None = None,
    *,
    allow_fast_poles: bool = False,
) -> control.StateSpace:
    """Discrete equivalent of a continuous SISO controller, ``dt = 1/fs``.

    Parameters
    ----------
    K : control.LTI
        Continuous SISO controller (poles may lie on the imaginary axis, e.g.
        an integrator, or in the right half-plane).
    fs : float
        Sample rate (Hz), finite and > 0.
    method : {"tustin", "zoh"}
        ``"tustin"``: bilinear ``s = (2/dt)(z-1)/(z+1)``, or with ``prewarp``
        ``s = (omega_p / tan(omega_p dt/2)) (z-1)/(z+1)``, which makes the
        discrete response equal the continuous one exactly at ``omega_p``.
        ``"zoh"``: step-invariant (zero-order-hold) equivalent.
    prewarp : float, optional
        Prewarping frequency ``omega_p`` (rad/s) in ``(0, pi fs)``; Tustin only.
    allow_fast_poles : bool, optional
        By default a controller with a pole of modulus ``>= pi fs`` (see
        :func:`nyquist_ratio`) is refused; with ``True`` it is discretised with
        a :class:`DiscretisationWarning`. Poles above
        :data:`NYQUIST_WARN_RATIO` of Nyquist always warn.

    Returns
    -------
    control.StateSpace
        Discrete-time model with ``dt = 1/fs``.

    Raises
    ------
    InputError
        ``fs`` not finite/positive, unknown ``method``, ``prewarp`` outside
        ``(0, pi fs)`` or given with ZOH, a non-SISO / discrete / improper
        ``K``, or (without ``allow_fast_poles``) a pole beyond Nyquist.

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> Kd = discretize(zpk(10.0, [], [-10.0]), fs=100.0, method="zoh")
    >>> float(Kd.dt), round(float(Kd.A[0, 0]), 12)  # exp(-10 * 0.01)
    (0.01, 0.904837418036)
    """
    fs = _fs(fs)
    if method not in METHODS:
        raise InputError("method", f"must be one of {', '.join(METHODS)}, got {method!r}")
    if prewarp is not None:
        if method != "tustin":
            raise InputError("prewarp", f"only applies to method 'tustin', not {method!r}")
        prewarp = check_range("prewarp", prewarp, 0.0, math.pi * fs, lo_open=True, hi_open=True)
    ss = _siso_ct("K", K)
    if not isinstance(allow_fast_poles, bool):
        raise InputError("allow_fast_poles", f"must be True or False, got {allow_fast_poles!r}")
    ratio = nyquist_ratio(ss, fs)
    if ratio >= 1.0 and not allow_fast_poles:
        raise InputError(
            "fs",
            f"{fs:g} Hz is too slow for the controller: its fastest pole has modulus "
            f"{ratio:.3g} x the Nyquist frequency pi*fs = {math.pi * fs:.6g} rad/s "
            "(must be < 1); raise fs, or allow it (allow_fast_poles=True, CLI --allow-fast-poles)",
        )
    if 0.0 < ratio < MIN_NYQUIST_RATIO:
        fast = ratio * math.pi * fs
        raise InputError(
            "fs",
            f"{fs:g} Hz is too fast for the controller: its fastest pole ({fast:.4g} rad/s) "
            f"would sit at {ratio:.3g} x Nyquist (must be >= {MIN_NYQUIST_RATIO:g}: faster, the "
            "discrete poles crowd at z = 1 and round-off takes over); allowed fs in "
            f"({fast / math.pi:.4g}, {fast / (math.pi * MIN_NYQUIST_RATIO):.4g}] Hz",
        )
    if ratio > NYQUIST_WARN_RATIO:
        warnings.warn(
            f"fastest controller pole at {ratio:.3g} x Nyquist (pi*fs = {math.pi * fs:.6g} "
            f"rad/s, warning above {NYQUIST_WARN_RATIO:g}): the discrete controller "
            "departs from the continuous one near that pole",
            DiscretisationWarning,
            stacklevel=2,
        )
    dt = 1.0 / fs
    if ss.nstates == 0:
        return control.ss([], [], [], ss.D, dt)
    Kd = control.sample_system(ss, dt, method=method, prewarp_frequency=prewarp)
    return control.ss(Kd.A, Kd.B, Kd.C, Kd.D, dt)


# --------------------------------------------------------------------------- frequency
@dataclass(frozen=True)
class FrequencyComparison:
    """Largest relative difference ``|K_d(e^{j w dt}) - K_c(j w)| / |K_c(j w)|``
    on a log grid from ``omega_min`` to ``max_fraction`` of Nyquist."""

    max_rel_diff: float
    omega_at_max: float
    omega_min: float
    omega_max: float
    max_fraction: float
    n_points: int

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form with a definition."""
        return {
            "max_rel_diff": self.max_rel_diff,
            "omega_at_max": self.omega_at_max,
            "omega_min": self.omega_min,
            "omega_max": self.omega_max,
            "max_fraction_of_nyquist": self.max_fraction,
            "n_points": self.n_points,
            "definition": "max over a log grid omega_min..max_fraction*pi*fs of "
            "|K_d(exp(j w dt)) - K_c(j w)| / |K_c(j w)|",
        }


def _grid(ss_list: list[control.StateSpace], w_hi: float, n_points: int) -> np.ndarray:
    """Log grid up to ``w_hi`` starting a decade below the slowest non-zero
    root of any system (at most ``1e-4 w_hi``), plus the root frequencies."""
    mags: list[float] = []
    for ss in ss_list:
        if ss.nstates:
            K = to_zpk(ss, cancel_rtol=0.0)
            mags += [abs(r) for r in np.concatenate([K.zeros, K.poles]) if abs(r) > 0]
    w_lo = min([0.1 * m for m in mags if m < w_hi] + [1e-4 * w_hi])
    w = np.logspace(np.log10(w_lo), np.log10(w_hi), n_points)
    extra = [m for m in mags if w_lo < m < w_hi]
    return np.unique(np.concatenate([w, extra]))


def _check_fraction(max_fraction: Any) -> float:
    return check_range("max_fraction", max_fraction, 0.0, 1.0, lo_open=True, hi_open=True)


def _check_points(n_points: Any) -> int:
    if isinstance(n_points, bool) or not isinstance(n_points, (int, np.integer)):
        raise InputError("n_points", f"must be an integer in [10, 100000], got {n_points!r}")
    if not 10 <= int(n_points) <= 100_000:
        raise InputError("n_points", f"must be an integer in [10, 100000], got {n_points}")
    return int(n_points)


def compare_discrete(
    K_c: control.LTI,
    K_d: control.LTI,
    max_fraction: float = DEFAULT_MAX_FRACTION,
    *,
    n_points: int = 2000,
) -> FrequencyComparison:
    """Relative frequency-response difference of a discrete equivalent.

    Parameters
    ----------
    K_c : control.LTI
        Continuous SISO system.
    K_d : control.LTI
        Discrete SISO system (``dt > 0``).
    max_fraction : float
        Upper end of the compared band as a fraction of Nyquist, in ``(0, 1)``.
    n_points : int
        Points of the log grid (the root frequencies inside the band are added).

    Returns
    -------
    FrequencyComparison
        The maximum relative difference and the frequency where it occurs.

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> Kc = zpk(10.0, [], [-10.0])
    >>> c = compare_discrete(Kc, discretize(Kc, 1000.0), 0.1)
    >>> c.max_rel_diff < 1e-2, round(c.omega_max, 4)
    (True, 314.1593)
    """
    max_fraction = _check_fraction(max_fraction)
    n_points = _check_points(n_points)
    ssc = _siso_ct("K_c", K_c)
    if not isinstance(K_d, control.LTI) or not K_d.isdtime(strict=True):
        raise InputError("K_d", "must be a discrete-time python-control LTI system (dt > 0)")
    if K_d.ninputs != 1 or K_d.noutputs != 1:
        raise InputError("K_d", "must be SISO")
    ssd = control.ss(K_d)
    dt = float(ssd.dt)
    w_hi = max_fraction * math.pi / dt
    w = _grid([ssc], w_hi, n_points)
    gc = frequency_response(ssc, w)
    gd = frequency_response(ssd, w)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.abs(gd - gc) / np.abs(gc)
    rel = np.where(np.isfinite(rel), rel, np.inf)
    k = int(np.argmax(rel))
    return FrequencyComparison(
        max_rel_diff=float(rel[k]),
        omega_at_max=float(w[k]),
        omega_min=float(w[0]),
        omega_max=float(w_hi),
        max_fraction=max_fraction,
        n_points=int(w.size),
    )


# --------------------------------------------------------------------------- step
def discrete_step(T_d: control.LTI, n_samples: int) -> np.ndarray:
    """Exact unit-step response samples ``y[0..n-1]`` of a discrete SISO model.

    The recursion ``x[k+1] = A x[k] + B``, ``y[k] = C x[k] + D`` (``x[0] = 0``)
    is evaluated in blocks of samples with precomputed ``C A^j`` and
    ``C sum_{i<j} A^i B`` (vectorised, same result as the plain recursion up
    to rounding).

    Parameters
    ----------
    T_d : control.LTI
        A discrete-time SISO system.
    n_samples : int
        Number of samples, in ``[1, MAX_STEP_SAMPLES]``.

    Returns
    -------
    numpy.ndarray
        ``y[0], ..., y[n_samples-1]`` for a unit step applied at sample 0.

    Examples
    --------
    >>> T = control.ss([[0.5]], [[1.0]], [[0.5]], [[0.0]], 1.0)
    >>> discrete_step(T, 4).tolist()  # 0.5 (1 - 0.5^k) / 0.5
    [0.0, 0.5, 0.75, 0.875]
    """
    if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)):
        raise InputError("n_samples", f"must be an integer, got {n_samples!r}")
    if not 1 <= int(n_samples) <= MAX_STEP_SAMPLES:
        raise InputError("n_samples", f"must lie in [1, {MAX_STEP_SAMPLES}], got {n_samples}")
    ss = control.ss(T_d)
    A, B = np.asarray(ss.A, float), np.asarray(ss.B, float)[:, 0]
    C, D = np.asarray(ss.C, float)[0, :], float(np.asarray(ss.D)[0, 0])
    n = A.shape[0]
    N = int(n_samples)
    if n == 0:
        return np.full(N, D)
    M = min(_BLOCK, N)
    CA = np.empty((M, n))  # C A^j
    CS = np.empty(M)  # C sum_{i<j} A^i B
    row, S = C.copy(), np.zeros(n)
    P = np.eye(n)
    for j in range(M):
        CA[j] = row
        CS[j] = C @ S
        S = A @ S + B
        row = row @ A
        P = A @ P
    AM, SM = P, S  # A^M and sum_{i<M} A^i B
    y = np.empty(N)
    x = np.zeros(n)
    for start in range(0, N, M):
        m = min(M, N - start)
        y[start : start + m] = CA[:m] @ x + CS[:m] + D
        x = AM @ x + SM
    return y


def sampled_step_metrics(t: np.ndarray, r: np.ndarray) -> tuple[float, float]:
    """Rise time and overshoot of a normalised sampled step response (final value 1).

    The same definitions and the same engine as the continuous metrics
    (:func:`flexjoint.analysis.metrics.refine_on_grid`): rise time from the
    first 10 % crossing to the first 90 % crossing, overshoot ``max r - 1``
    (0 if never above). A discrete response exists only at the samples, so the
    response between two samples is their linear interpolant: crossings are
    interpolated linearly, the peak is the largest sample.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times (s), increasing.
    r : numpy.ndarray
        Response divided by its final value, at ``t``.

    Returns
    -------
    rise_time, overshoot : float
        ``rise_time`` is NaN when a level is never reached.

    Examples
    --------
    >>> t = np.arange(6.0)
    >>> rise, overshoot = sampled_step_metrics(t, np.array([0.0, 0.2, 0.6, 1.0, 1.1, 1.0]))
    >>> rise, round(overshoot, 12)  # 10 % at t = 0.5, 90 % at t = 2.75
    (2.25, 0.1)
    """
    t = np.asarray(t, dtype=float)
    r = np.asarray(r, dtype=float)

    def f(x: float) -> float:
        return float(np.interp(x, t, r))

    ref = refine_on_grid(f, t, r, ())
    return ref.rise_time, ref.overshoot


@dataclass(frozen=True)
class DiscreteLoopCheck:
    """The sampled-data loop against the continuous one.

    ``*_c`` are continuous-loop values (:func:`flexjoint.analysis.metrics.step_metrics`),
    ``*_d`` values of the discrete loop (exact samples, see ``definitions``).
    ``passed`` is True when the discrete loop is stable and every difference is
    within its tolerance.
    """

    fs: float
    method: str
    prewarp: float | None
    nyquist_ratio: float
    stable: bool
    final_value_c: float
    final_value_d: float
    overshoot_c: float
    overshoot_d: float
    rise_time_c: float
    rise_time_d: float
    freq_max_diff: float
    freq_omega_at_max: float
    freq_omega_max: float
    tolerances: dict[str, float]
    passed: bool
    T_c: control.StateSpace = field(repr=False)
    T_d: control.StateSpace = field(repr=False)
    definitions: dict[str, str] = field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form (JSON friendly), without the models."""
        keys = (
            "fs method prewarp nyquist_ratio stable final_value_c final_value_d overshoot_c "
            "overshoot_d rise_time_c rise_time_d freq_max_diff freq_omega_at_max "
            "freq_omega_max passed"
        ).split()
        d: dict[str, Any] = {k: getattr(self, k) for k in keys}
        d["tolerances"] = dict(self.tolerances)
        d["definitions"] = dict(self.definitions)
        return d


_LOOP_DEFS = {
    "T_c": "continuous closed loop K G / (1 + K G), unity negative feedback, state space",
    "T_d": "sampled-data loop: ZOH-discretised plant G, discrete controller K_d, same "
    "interconnection; its samples equal the hybrid loop's output at t = k dt",
    "final_value_d": "discrete DC gain C (I - A)^-1 B + D of T_d",
    "overshoot_d": "(max_k y[k] - y_final) / |y_final| over the samples, 0 if never above",
    "rise_time_d": "10 % to 90 % of the final value, first crossings (the definition and engine "
    "of the continuous rise time, flexjoint.analysis.metrics.refine_on_grid), on the linear "
    "interpolant of the samples",
    "horizon": "the continuous step-metrics horizon (10x the slowest closed-loop time constant)",
    "freq_max_diff": "max over a log grid up to freq_omega_max of |T_d(e^{jw dt}) - T_c(jw)| "
    "divided by max |T_c(jw)| on the grid",
    "passed": "T_d stable, |overshoot_d - overshoot_c| <= overshoot_atol, "
    "|rise_time_d - rise_time_c| <= rise_time_rtol * rise_time_c, freq_max_diff <= freq_tol",
}


def discrete_loop_check(
    G_plant_c: control.LTI,
    K_c: control.LTI,
    fs: float,
    *,
    method: str = "tustin",
    prewarp: float | None = None,
    max_fraction: float = DEFAULT_MAX_FRACTION,
    overshoot_atol: float = DEFAULT_OVERSHOOT_ATOL,
    rise_time_rtol: float = DEFAULT_RISE_TIME_RTOL,
    freq_tol: float = DEFAULT_FREQ_TOL,
    n_points: int = 1000,
) -> DiscreteLoopCheck:
    """Compare the sampled-data loop with the continuous loop.

    The loop is ``u = K e``, ``e = r - y``, ``y = G u`` (unity negative
    feedback; fold fixed blocks such as ``Kt Gs Gf`` into ``G_plant_c``). The
    discrete loop uses the ZOH equivalent of ``G`` (exact at the samples for a
    DAC holding ``u`` over each period) and :func:`discretize` of ``K``.

    Parameters
    ----------
    G_plant_c, K_c : control.LTI
        Continuous SISO plant and controller; the continuous loop must be stable.
    fs : float
        Sample rate (Hz).
    method, prewarp
        Passed to :func:`discretize`.
    max_fraction : float
        Compared band: up to this fraction of Nyquist.
    overshoot_atol, rise_time_rtol, freq_tol : float
        Tolerances (see ``definitions["passed"]``).
    n_points : int
        Frequency grid size.

    Returns
    -------
    DiscreteLoopCheck

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> c = discrete_loop_check(zpk(1.0, [], [0.0, -10.0]), zpk(50.0, [], []), 1000.0)
    >>> c.passed, round(c.overshoot_c, 4), abs(c.overshoot_d - c.overshoot_c) < 5e-3
    (True, 0.0432, True)
    """
    fs = _fs(fs)
    tol = {
        "overshoot_atol": check_positive("overshoot_atol", overshoot_atol),
        "rise_time_rtol": check_positive("rise_time_rtol", rise_time_rtol),
        "freq_tol": check_positive("freq_tol", freq_tol),
    }
    max_fraction = _check_fraction(max_fraction)
    n_points = _check_points(n_points)
    G = _siso_ct("G_plant_c", G_plant_c)
    Kc = _siso_ct("K_c", K_c)
    dt = 1.0 / fs
    Kd = discretize(Kc, fs, method=method, prewarp=prewarp)
    Gd = control.sample_system(G, dt, method="zoh") if G.nstates else control.ss(G.D, dt=dt)
    Gd = control.ss(Gd.A, Gd.B, Gd.C, Gd.D, dt)
    T_c = ssbal(control.feedback(control.series(Kc, G), 1))
    T_d = ssbal(control.feedback(control.series(Kd, Gd), 1))
    mc = step_metrics(T_c)
    nan = math.nan
    stable = is_stable(T_d)
    yf_d = ov_d = tr_d = nan
    if stable:
        yf_d = float((T_d.D + T_d.C @ la.solve(np.eye(T_d.nstates) - T_d.A, T_d.B))[0, 0])
        n = min(int(math.ceil(mc.horizon * fs)) + 1, MAX_STEP_SAMPLES)
        y = discrete_step(T_d, n)
        t = np.arange(n) * dt
        tr_d, ov_d = sampled_step_metrics(t, y / yf_d)
    w_hi = max_fraction * math.pi * fs
    w = _grid([T_c], w_hi, n_points)
    tc = frequency_response(T_c, w)
    td = frequency_response(T_d, w)
    diff = np.abs(td - tc) / float(np.max(np.abs(tc)))
    k = int(np.argmax(diff))
    passed = bool(
        stable
        and abs(ov_d - mc.overshoot) <= tol["overshoot_atol"]
        and abs(tr_d - mc.rise_time) <= tol["rise_time_rtol"] * mc.rise_time
        and float(diff[k]) <= tol["freq_tol"]
    )
    return DiscreteLoopCheck(
        fs=fs,
        method=method,
        prewarp=prewarp,
        nyquist_ratio=nyquist_ratio(Kc, fs),
        stable=stable,
        final_value_c=mc.final_value,
        final_value_d=yf_d,
        overshoot_c=mc.overshoot,
        overshoot_d=ov_d,
        rise_time_c=mc.rise_time,
        rise_time_d=tr_d,
        freq_max_diff=float(diff[k]),
        freq_omega_at_max=float(w[k]),
        freq_omega_max=w_hi,
        tolerances={**tol, "max_fraction": max_fraction},
        passed=passed,
        T_c=T_c,
        T_d=T_d,
        definitions={
            **_LOOP_DEFS,
            "overshoot_c": mc.definitions["overshoot"],
            "rise_time_c": mc.definitions["rise_time"],
        },
    )
