"""Batched loop margins of the position open loop over parameter samples.

The position open loop of the nested structure (docs/method.md#loops),
``L_p = Gc_p T_v / s`` with ``T_v = Gr Kt Gc_v Gp / (1 + Kt Gc_v Gp Gs Gf)``,
is evaluated on the imaginary axis for every sample at once: the motor-speed
plant has the closed form (from 4.1–4.2)

    Gp(s) = s / ( Jm s² + fm s + (K + d s)(Jl s² + f s) / (Kr² (Jl s² + (f + d) s + K)) ),

the controllers are evaluated from their gain, zeros and poles. On a log
frequency grid the gain crossovers (``|L| = 1``) and phase crossovers
(``Im L = 0`` with ``Re L < 0``) are bracketed, then refined by vectorised
bisection on the exact formula. The margins follow
``control.stability_margins`` (used by :func:`flexjoint.analysis.metrics.loop_margins`):
the phase margin ``remainder(arg L(jωc), 360°) − 180°`` of smallest modulus
over the gain crossovers, the gain margin ``1/|L(jω180)|`` of smallest
``|log|`` over the phase crossovers (``inf`` if none), and the stability margin
``min |1 + L(jω)|`` (grid minimum refined by golden-section search).

Examples
--------
>>> from flexjoint.models import load_parameter_set
>>> from flexjoint.robustness import UncertainBox
>>> from flexjoint.study.printed import printed_tf
>>> box = UncertainBox.from_spec(load_parameter_set("comau_axis1"), 1.0536, {"Kt": {"rel": 0.1}})
>>> m = batch_loop_margins(box.fill({}, 1), printed_tf("4.13"), printed_tf("4.23"))
>>> round(float(m["omega_c"][0]), 2), round(float(m["phase_margin"][0]), 2)
(23.99, 75.06)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from ..errors import InputError, check_positive
from ..lti import Zpk
from .batch import _values

__all__ = [
    "batch_loop_margins",
    "default_omega_range",
    "margins_from_response",
    "motor_speed_response",
    "position_open_loop_response",
]

#: Frequency grid points per decade for the bracketing.
POINTS_PER_DECADE = 60
#: Bisection steps of the refinement (bracket shrinks by 2^-60).
BISECT_STEPS = 60


def _zpk(name: str, K: Any) -> Zpk:
    if isinstance(K, (int, float, np.floating)) and not isinstance(K, bool):
        return Zpk(float(K), (), ())
    try:
        return Zpk.from_lti(K).canonical()
    except InputError:
        raise InputError(
            name, f"must be a Zpk, a python-control LTI or a number, got {K!r}"
        ) from None


def _eval_zpk(K: Zpk, s: np.ndarray) -> np.ndarray:
    out = np.full(s.shape, K.gain, dtype=complex)
    for z in K.zeros:
        out *= s - z
    for p in K.poles:
        out /= s - p
    return out


def motor_speed_response(values: Mapping[str, Any], s: np.ndarray) -> np.ndarray:
    """The motor-speed plant ``Gp(s)`` (torque -> ``qm'``) from its closed form, elementwise.

    Parameters
    ----------
    values : mapping
        ``Jm, Jl, fm, f, K, Kr, d`` -> arrays (or floats) that broadcast with ``s``.
    s : numpy.ndarray
        Complex frequencies (``1j * omega``).

    Returns
    -------
    numpy.ndarray

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set, motorlink_ss
    >>> from flexjoint.robustness import UncertainBox
    >>> p = load_parameter_set("comau_axis1")
    >>> v = UncertainBox.from_spec(p, 1.0, {"Kt": {"rel": 0.1}}).fill({}, 1)
    >>> bool(np.isclose(motor_speed_response(v, 2j)[0], motorlink_ss(p, "qm_dot")(2j)))
    True
    """
    Jm, Jl, fm, f, K, Kr, d = (values[k] for k in ("Jm", "Jl", "fm", "f", "K", "Kr", "d"))
    Dl = Jl * s**2 + (f + d) * s + K
    return s / (Jm * s**2 + fm * s + (K + d * s) * (Jl * s**2 + f * s) / (Kr**2 * Dl))


def position_open_loop_response(
    values: Mapping[str, np.ndarray],
    Kv: Zpk,
    Kp: Zpk,
    omega: np.ndarray,
    *,
    g: float = 1.0,
    Gr: float = 1.0,
) -> np.ndarray:
    """``L_p(jω)`` elementwise: ``values`` arrays and ``omega`` broadcast together.

    ``g = Gs Gf = 1/Kd`` is the measurement-path gain of the velocity loop.

    Parameters
    ----------
    values : mapping
        ``Jm, Jl`` [kg m²], ``fm, f, d`` [N m s/rad], ``K`` [N m/rad], ``Kr``
        [-] and ``Kt`` -> arrays (or floats) that broadcast with ``omega``.
    Kv, Kp : Zpk
        Velocity and position controllers (evaluated from their roots).
    omega : numpy.ndarray
        Frequencies [rad/s], > 0 (``L_p`` has an integrator).
    g : float
        Measurement-path gain ``Gs Gf`` of the velocity loop.
    Gr : float
        Reference filter of the velocity loop.

    Returns
    -------
    numpy.ndarray
        Complex ``L_p(jω)``, the broadcast shape of ``values`` and ``omega``.

    Examples
    --------
    At the crossover found by :func:`batch_loop_margins` the loop gain is 1
    and the phase is the phase margin minus 180°:

    >>> from flexjoint.lti import Zpk
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.robustness import UncertainBox
    >>> from flexjoint.study.printed import printed_tf
    >>> v = UncertainBox.from_spec(load_parameter_set("comau_axis1"), 1.0536,
    ...                            {"Kt": {"rel": 0.1}}).fill({}, 1)
    >>> Kv, Kp = (Zpk.from_lti(printed_tf(e)).canonical() for e in ("4.13", "4.23"))
    >>> m = batch_loop_margins(v, Kv, Kp)
    >>> L = position_open_loop_response(v, Kv, Kp, m["omega_c"])
    >>> phase = np.angle(L[0], deg=True) + 180.0
    >>> bool(abs(abs(L[0]) - 1.0) < 1e-9), bool(abs(phase - m["phase_margin"][0]) < 1e-6)
    (True, True)
    """
    s = 1j * np.asarray(omega, dtype=float)
    Gp = motor_speed_response(values, s)
    F = values["Kt"] * _eval_zpk(Kv, s) * Gp
    Tv = Gr * F / (1.0 + g * F)
    return _eval_zpk(Kp, s) * Tv / s


def _bisect(fun, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    flo = fun(lo)
    lo, hi = lo.copy(), hi.copy()
    for _ in range(BISECT_STEPS):
        mid = np.sqrt(lo * hi)  # frequencies: bisect in log
        fm = fun(mid)
        left = np.sign(fm) == np.sign(flo)
        lo = np.where(left, mid, lo)
        flo = np.where(left, fm, flo)
        hi = np.where(left, hi, mid)
    return np.sqrt(lo * hi)


def default_omega_range(values: Mapping[str, Any], Gc_v: Any, Gc_p: Any) -> tuple[float, float]:
    """Default frequency range of :func:`batch_loop_margins` (rad/s): ``1e-3``
    times the slowest to ``1e3`` times the fastest non-zero root of the
    controllers and of the plant's resonance ``sqrt(K/Jl)`` and ``d/Jl``
    (medians over the samples).

    Parameters
    ----------
    values : mapping
        Parameter name -> ``(N,)`` values; ``K`` [N m/rad], ``Jl``
        [kg m²] and ``d`` [N m s/rad] are used.
    Gc_v, Gc_p : Zpk, LTI or float
        Velocity and position controllers.

    Returns
    -------
    (float, float)
        Lowest and highest frequency [rad/s].

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.robustness import UncertainBox
    >>> box = UncertainBox.from_spec(load_parameter_set("comau_axis1"), 1.0, {"Jl": {"rel": 0.1}})
    >>> lo, hi = default_omega_range(box.fill({}, 1), 2.0, 1.0)
    >>> bool(lo < 1.0 < hi)
    True
    """
    v = {k: np.asarray(values[k], dtype=float) for k in ("K", "Jl", "d")}
    Kv, Kp = _zpk("Gc_v", Gc_v), _zpk("Gc_p", Gc_p)
    roots = np.abs(np.concatenate([Kv.zeros, Kv.poles, Kp.zeros, Kp.poles]))
    wn = math.sqrt(float(np.median(v["K"] / v["Jl"])))
    roots = np.concatenate([roots[roots > 0], [wn, float(np.median(v["d"] / v["Jl"]))]])
    return 1e-3 * float(roots.min()), 1e3 * float(roots.max())


def batch_loop_margins(
    values: Mapping[str, Any],
    Gc_v: Any,
    Gc_p: Any,
    *,
    Kd: float = 1.0,
    Gr: float = 1.0,
    omega_range: tuple[float, float] | None = None,
) -> dict[str, np.ndarray]:
    """Crossover frequency, phase, gain and stability margins of ``L_p`` per sample.

    Parameters
    ----------
    values : mapping
        Every parameter name -> ``(N,)`` values.
    Gc_v, Gc_p : Zpk, LTI or float
        Velocity and position controllers.
    Kd, Gr : float
        Loop blocks (``Gs Gf = 1/Kd``).
    omega_range : (float, float), optional
        Grid range (rad/s); default ``1e-3`` times the slowest to ``1e3`` times
        the fastest non-zero root of the controllers and the nominal plant.

    Returns
    -------
    dict
        ``omega_c`` (rad/s), ``phase_margin`` (deg), ``gain_margin``
        (absolute), ``omega_pc`` (rad/s), ``stability_margin``, ``omega_sm``
        (rad/s) — arrays ``(N,)``.

    Examples
    --------
    The corners of ``Kr ± 10 %`` (the study's 4.13 / 4.23 design):

    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.robustness import UncertainBox, corners
    >>> from flexjoint.study.printed import printed_tf
    >>> p = load_parameter_set("comau_axis1")
    >>> box = UncertainBox.from_spec(p, 1.0536, {"Kr": {"rel": 0.1}})
    >>> m = batch_loop_margins(corners(box).values, printed_tf("4.13"), printed_tf("4.23"))
    >>> m["phase_margin"].shape, bool(np.all(m["gain_margin"] > 1))
    ((2,), True)
    >>> np.round(m["phase_margin"]).tolist()
    [73.0, 76.0]
    """
    v, N = _values(values)
    Kv, Kp = _zpk("Gc_v", Gc_v), _zpk("Gc_p", Gc_p)
    g = 1.0 / check_positive("blocks.Kd", Kd)
    Gr = check_positive("blocks.Gr", Gr)
    if omega_range is None:
        lo, hi = default_omega_range(v, Kv, Kp)
    else:
        lo, hi = (check_positive("omega_range", x) for x in omega_range)
        if not hi > lo:
            raise InputError(
                "omega_range", f"must be (low, high) with low < high, got {omega_range}"
            )
    W = max(50, int(POINTS_PER_DECADE * math.log10(hi / lo)))
    w = np.logspace(math.log10(lo), math.log10(hi), W)

    def at(idx: np.ndarray, ww: np.ndarray) -> np.ndarray:
        return position_open_loop_response(
            {k: x[idx] for k, x in v.items()}, Kv, Kp, ww, g=g, Gr=Gr
        )

    return margins_from_response(at, w, N)


def margins_from_response(
    response: Callable[[np.ndarray, np.ndarray], np.ndarray], omega: np.ndarray, n: int
) -> dict[str, np.ndarray]:
    """Margins of ``n`` open loops given by their exact frequency response.

    The core of :func:`batch_loop_margins`, for any batch of SISO loops (e.g.
    with a controller per sample): crossovers bracketed on the grid ``omega``
    and refined by bisection on ``response``, definitions as there.

    Parameters
    ----------
    response : callable
        ``response(idx, w)`` -> complex ``L_idx(j w)`` for sample indices
        ``idx`` and frequencies ``w`` [rad/s] that broadcast together.
    omega : (W,) array
        Increasing log-spaced grid [rad/s], ``W >= 3``.
    n : int
        Number of loops.

    Returns
    -------
    dict
        As :func:`batch_loop_margins`.

    Examples
    --------
    >>> k = np.array([1.0, 4.0])
    >>> m = margins_from_response(lambda i, w: k[i] / (1j * w * (1j * w + 1)),
    ...                           np.logspace(-3, 3, 400), 2)
    >>> np.round(m["phase_margin"], 2).tolist()   # k/(s (s + 1))
    [51.83, 28.02]
    """
    w = np.asarray(omega, dtype=float)
    if w.ndim != 1 or w.size < 3 or np.any(w <= 0) or np.any(np.diff(w) <= 0):
        raise InputError("omega", "must be an increasing grid of >= 3 positive frequencies")
    N, W = int(n), w.size
    at = response
    L = at(np.arange(N)[:, None], w[None, :])  # (N, W)

    out = {
        "omega_c": np.full(N, np.nan),
        "phase_margin": np.full(N, np.inf),
        "gain_margin": np.full(N, np.inf),
        "omega_pc": np.full(N, np.nan),
        "stability_margin": np.full(N, np.nan),
        "omega_sm": np.full(N, np.nan),
    }
    # gain crossovers
    lm = np.log(np.abs(L))
    si, wi = np.nonzero(np.sign(lm[:, :-1]) * np.sign(lm[:, 1:]) < 0)
    if si.size:
        wc = _bisect(lambda x: np.log(np.abs(at(si, x))), w[wi], w[wi + 1])
        pm = np.remainder(np.angle(at(si, wc), deg=True), 360.0) - 180.0
        order = np.lexsort((np.abs(pm), si))  # per sample, smallest |PM| first
        first = np.ones(order.size, dtype=bool)
        first[1:] = si[order][1:] != si[order][:-1]
        sel = order[first]
        out["omega_c"][si[sel]] = wc[sel]
        out["phase_margin"][si[sel]] = pm[sel]
    # phase crossovers: Im L changes sign with Re L < 0
    im = L.imag
    si, wi = np.nonzero(np.sign(im[:, :-1]) * np.sign(im[:, 1:]) < 0)
    if si.size:
        w180 = _bisect(lambda x: at(si, x).imag, w[wi], w[wi + 1])
        r = at(si, w180)
        keep = r.real <= 0
        si, w180, r = si[keep], w180[keep], r[keep]
        with np.errstate(divide="ignore"):
            gm = 1.0 / np.abs(r)
        order = np.lexsort((np.abs(np.log(gm)), si))
        first = np.ones(order.size, dtype=bool)
        first[1:] = si[order][1:] != si[order][:-1]
        sel = order[first]
        out["gain_margin"][si[sel]] = gm[sel]
        out["omega_pc"][si[sel]] = w180[sel]
    # stability margin: grid minimum of |1 + L|, refined by golden section
    dist = np.abs(1.0 + L)
    k = np.clip(np.argmin(dist, axis=1), 1, W - 2)
    a, b = np.log(w[k - 1]), np.log(w[k + 1])
    rows = np.arange(N)
    gr = (math.sqrt(5.0) - 1.0) / 2.0
    for _ in range(BISECT_STEPS):
        c = b - gr * (b - a)
        d = a + gr * (b - a)
        fc = np.abs(1.0 + at(rows, np.exp(c)))
        fd = np.abs(1.0 + at(rows, np.exp(d)))
        left = fc < fd
        b = np.where(left, d, b)
        a = np.where(left, a, c)
    ws = np.exp(0.5 * (a + b))
    out["stability_margin"] = np.minimum(np.abs(1.0 + at(rows, ws)), dist.min(axis=1))
    out["omega_sm"] = ws
    return out
