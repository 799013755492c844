"""Weighting functions and the checks built on them (docs/method.md#weights).

* :func:`ws_weight` — Butterworth-shaped sensitivity weight (1.12) with
  ``ω2 = sqrt(ω1 Sp0 / a)`` (1.15), see :func:`ws_omega2`;
* :func:`wt_weight` — complementary weight (1.17) or the second-order form (1.16);
* :func:`wu_weight` — first-order multiplicative-uncertainty weight;
* :func:`w1mod`, :func:`w2mod` — the synthesis copies (1.27), (1.28);
* :func:`weights_from_constraints` — all of the above from
  :class:`~flexjoint.shaping.specs.Constraints`;
* :func:`check_weight_peaks` (1.18), :func:`check_ws_disturbance` (1.20),
  :func:`check_wt_noise` (1.22) and :func:`np_rs_rp` (1.23)–(1.25).

Weights are python-control ``TransferFunction`` objects. ``WS`` has a pole at 0
and ``WT`` is improper (a polynomial), as in the study; the checks therefore
evaluate products such as ``WS·S`` point-wise in frequency (the closed loops
``S``, ``T`` themselves are formed in state space) and refine the grid maximum
with a bounded scalar search, so the reported peaks are the exact maxima to
numerical precision, not grid values.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import control
import numpy as np
import scipy.optimize as opt

from ..errors import FlexjointError, InputError, check_positive
from ..lti import as_ss, frequency_response, hinf_norm, is_stable, ssbal, to_zpk, zpk
from .specs import Constraints

__all__ = [
    "BoundCheck",
    "NpRsRp",
    "PeakCheck",
    "Weights",
    "check_weight_peaks",
    "check_ws_disturbance",
    "check_wt_noise",
    "np_rs_rp",
    "w1mod",
    "w2mod",
    "weights_from_constraints",
    "ws_omega2",
    "ws_weight",
    "wt_weight",
    "wu_weight",
]

#: Number of log-spaced points of the frequency grids used by the checks.
GRID_POINTS = 4000


# --------------------------------------------------------------------------- weights
def ws_omega2(a: float, omega1: float, Sp0: float) -> float:
    """Second corner ``ω2 = sqrt(ω1 Sp0 / a)`` of the sensitivity weight (1.15).

    With this choice the high-frequency gain of ``WS⁻¹`` equals ``Sp0``.

    Parameters
    ----------
    a : float
        Bound on ``|S*(0)|`` (1.13), ``> 0``.
    omega1 : float
        Lower corner ``ω1`` [rad/s], ``> 0``.
    Sp0 : float
        Sensitivity peak bound, ``> 0``.

    Returns
    -------
    float
        ``ω2`` [rad/s].

    Examples
    --------
    >>> round(ws_omega2(1e-4, 3e-4, 1.3611), 4)
    2.0207
    """
    a = check_positive("a", a)
    w1 = check_positive("omega1", omega1)
    sp0 = check_positive("Sp0", Sp0)
    return math.sqrt(w1 * sp0 / a)


def ws_weight(a: float, omega1: float, Sp0: float, *, c: float = 1.414) -> control.TransferFunction:
    """Sensitivity weight (1.12) ``WS = (1 + c s/ω2 + s²/ω2²) / (a s (1 + s/ω1))``.

    Parameters
    ----------
    a : float
        Bound on ``|S*(0)|`` (1.13), ``> 0``.
    omega1 : float
        Lower corner ``ω1 > 0`` (free design parameter).
    Sp0 : float
        Sensitivity peak bound, ``> 0``; fixes ``ω2`` by (1.15).
    c : float, optional
        Middle coefficient of the Butterworth numerator. (1.12) prints
        ``1.414`` and the study's numbers (2.30) use it (``1.414·2.0207 = 2.857``);
        pass ``math.sqrt(2)`` for an exact Butterworth shape.

    Examples
    --------
    >>> WS = ws_weight(1e-4, 3e-4, 1.3611)
    >>> Winv = 1 / WS
    >>> [round(float(c), 3) for c in Winv.den[0][0] / Winv.den[0][0][0]]
    [1.0, 2.857, 4.083]
    """
    a = check_positive("a", a)
    w1 = check_positive("omega1", omega1)
    w2 = ws_omega2(a, w1, Sp0)
    c = check_positive("c", c)
    num = [1.0 / w2**2, c / w2, 1.0]
    den = [a / w1, a, 0.0]
    return control.tf(num, den)


def wt_weight(omega3: float, Tp0: float, form: str = "1.17") -> control.TransferFunction:
    """Complementary-sensitivity weight (improper polynomial).

    * ``form="1.17"`` (preferred by the study): ``WT = (1 + s/ω3)² / Tp0``;
    * ``form="1.16"``: the second-order Butterworth form
      ``WT = (1 + √2 s/ω3 + s²/ω3²) / Tp0``. (1.16) is not transcribed here;
      this is our reading of "second-order form", with the same corner and
      DC value as (1.17).

    Parameters
    ----------
    omega3 : float
        Corner frequency ``ω3`` [rad/s], ``> 0``.
    Tp0 : float
        Complementary-sensitivity peak bound, ``> 0``; ``1/WT(0) = Tp0``.
    form : {"1.17", "1.16"}
        Which form of the weight (see above).

    Returns
    -------
    control.TransferFunction
        A polynomial of degree 2 (improper); its inverse is the bound on ``|T|``.

    Examples
    --------
    >>> WT = wt_weight(10.0, 1.0487)
    >>> round(float(abs(1 / WT(0.0))), 4)
    1.0487
    """
    w3 = check_positive("omega3", omega3)
    tp0 = check_positive("Tp0", Tp0)
    if form == "1.17":
        num = np.polymul([1.0 / w3, 1.0], [1.0 / w3, 1.0]) / tp0
    elif form == "1.16":
        num = np.array([1.0 / w3**2, math.sqrt(2.0) / w3, 1.0]) / tp0
    else:
        raise InputError("form", f"must be '1.17' or '1.16', got {form!r}")
    return control.tf(num, [1.0])


def wu_weight(omega0: float, r0: float, rinf: float) -> control.TransferFunction:
    """First-order multiplicative uncertainty weight.

    ``WU(s) = (s/ω0 + r0) / (s/(ω0 r∞) + 1)``: relative uncertainty ``r0`` at
    low frequency, ``r∞`` at high frequency, reaching 100 % near ``ω0``
    (for ``r0 < 1 < r∞``). This is the standard form of Skogestad & Postlethwaite.

    Parameters
    ----------
    omega0 : float
        Frequency (rad/s) where the relative uncertainty is about 1, ``> 0``.
    r0, rinf : float
        Low- and high-frequency relative uncertainty, ``> 0``.

    Examples
    --------
    >>> WU = wu_weight(100.0, 0.1, 2.0)
    >>> round(float(abs(WU(0.0))), 6), round(float(abs(WU(1e9j))), 6)
    (0.1, 2.0)
    """
    w0 = check_positive("omega0", omega0)
    r0 = check_positive("r0", r0)
    ri = check_positive("rinf", rinf)
    return control.tf([1.0 / w0, r0], [1.0 / (w0 * ri), 1.0])


def _polys(name: str, W: control.LTI) -> tuple[np.ndarray, np.ndarray]:
    if not isinstance(W, control.LTI) or W.ninputs != 1 or W.noutputs != 1:
        raise InputError(name, "must be a SISO python-control LTI object")
    if isinstance(W, control.StateSpace):
        W = control.tf(W)
    num = np.trim_zeros(np.atleast_1d(np.squeeze(W.num[0][0])).astype(float), "f")
    den = np.trim_zeros(np.atleast_1d(np.squeeze(W.den[0][0])).astype(float), "f")
    if num.size == 0:
        num = np.array([0.0])
    return num, den


def w1mod(W1: control.LTI, order: int, lam: float) -> control.TransferFunction:
    """Synthesis copy ``W1mod = W1 · s^k / (s + λ)^k`` of ``W1`` (1.27).

    The ``k`` poles of ``W1`` at the origin are cancelled exactly (removed from
    its pole list) and replaced by ``k`` poles at ``-λ``; poles within
    ``1e-12 (1 + max|p|)`` of 0 count as at the origin. If ``W1`` has fewer
    than ``k`` such poles the remaining ``s`` factors are kept as zeros.

    Parameters
    ----------
    W1 : control.LTI
        The sensitivity weight (e.g. :func:`ws_weight`), SISO.
    order : int
        ``k``, the number of poles at the origin to move, ``>= 0`` (the system
        type).
    lam : float
        ``λ`` [rad/s], ``> 0``: where the moved poles go.

    Returns
    -------
    control.TransferFunction

    Examples
    --------
    >>> W1 = ws_weight(1e-4, 3e-4, 1.3611)
    >>> W = w1mod(W1, 1, 0.2439)
    >>> Wz = to_zpk(W)
    >>> round(Wz.gain, 4), sorted(np.round(-Wz.poles.real, 4).tolist())
    (0.7347, [0.0003, 0.2439])
    """
    if isinstance(order, bool) or not isinstance(order, int) or order < 0:
        raise InputError("order", f"must be an integer >= 0, got {order!r}")
    lam = check_positive("lam", lam)
    _polys("W1", W1)
    W1z = to_zpk(W1)
    k, z, p = W1z.gain, W1z.zeros, W1z.poles
    tol = 1e-12 * (1.0 + float(np.max(np.abs(p), initial=0.0)))
    p = list(p)
    zeros = list(z)
    for _ in range(order):
        idx = [i for i, pi in enumerate(p) if abs(pi) <= tol]
        if idx:
            p.pop(idx[0])
        else:
            zeros.append(0.0)
    p.extend([-lam] * order)
    return zpk(k, zeros, p)


def w2mod(Tp0: float) -> control.TransferFunction:
    """Synthesis copy ``W2mod = 1 / Tp0`` (1.28), a static weight.

    Parameters
    ----------
    Tp0 : float
        Complementary-sensitivity peak bound, ``> 0``.

    Returns
    -------
    control.TransferFunction
        The constant ``1 / Tp0``.

    Examples
    --------
    >>> round(float(w2mod(1.0487)(0.0).real), 4)
    0.9536
    """
    return control.tf([1.0 / check_positive("Tp0", Tp0)], [1.0])


@dataclass(frozen=True)
class Weights:
    """Verification weights ``WS``, ``WT`` and synthesis weights ``W1mod``, ``W2mod``."""

    WS: control.TransferFunction
    WT: control.TransferFunction
    W1mod: control.TransferFunction
    W2mod: control.TransferFunction
    a: float
    omega1: float
    omega2: float
    omega3: float
    lam: float
    order: int


def weights_from_constraints(
    constraints: Constraints,
    omega1: float,
    omega3: float,
    lam_factor: float = 0.1,
    *,
    a: float | None = None,
    wt_form: str = "1.17",
) -> Weights:
    """Build ``WS``, ``WT``, ``W1mod = WS·s^k/(s+λ)^k`` and ``W2mod = 1/Tp0``.

    ``a`` defaults to the constraint's ``|S*(0)|`` bound, ``k`` is the system
    type and ``λ = lam_factor · ωc`` (the study's prints: 0.01 in chapters 2–3, 0.1 in
    chapters 4–5, docs/inconsistencies.md#lambda-fraction).

    Parameters
    ----------
    constraints : Constraints
        From :func:`flexjoint.shaping.specs.constraints`.
    omega1 : float
        Lower corner of ``WS`` [rad/s] (free design parameter).
    omega3 : float
        Corner of ``WT`` [rad/s] (free design parameter).
    lam_factor : float
        ``λ / ωc``, ``> 0``.
    a : float, optional
        Bound on ``|S*(0)|``; by default ``constraints.S0_bound``.
    wt_form : {"1.17", "1.16"}
        Form of ``WT`` (see :func:`wt_weight`).

    Returns
    -------
    Weights

    Examples
    --------
    >>> from flexjoint.shaping.specs import Specs, constraints
    >>> c = constraints(Specs(0.1, 0.5, 1.5, ramp_error=1e-4))
    >>> w = weights_from_constraints(c, omega1=3e-4, omega3=15.0)
    >>> round(w.omega2, 4), round(w.lam, 4)
    (2.0207, 0.2439)
    """
    if not isinstance(constraints, Constraints):
        raise InputError("constraints", "must be a flexjoint.shaping.specs.Constraints instance")
    if a is None:
        if constraints.S0_bound is None:
            raise InputError(
                "a",
                "no |S*(0)| bound in the constraints (needs a ramp_error spec with a "
                "type-1 loop); pass a > 0 explicitly",
            )
        a = constraints.S0_bound
    lf = check_positive("lam_factor", lam_factor)
    WS = ws_weight(a, omega1, constraints.Sp0)
    WT = wt_weight(omega3, constraints.Tp0, wt_form)
    lam = lf * constraints.omega_c
    k = constraints.system_type
    return Weights(
        WS=WS,
        WT=WT,
        W1mod=w1mod(WS, k, lam),
        W2mod=w2mod(constraints.Tp0),
        a=float(a),
        omega1=float(omega1),
        omega2=ws_omega2(a, omega1, constraints.Sp0),
        omega3=float(omega3),
        lam=lam,
        order=k,
    )


# --------------------------------------------------------------------------- helpers
def _inverse_ss(name: str, W: control.LTI) -> control.StateSpace:
    """State space of ``1/W``; InputError if it is improper or unstable."""
    num, den = _polys(name, W)
    if np.all(num == 0):
        raise InputError(name, "is identically zero; its inverse does not exist")
    if den.size > num.size:
        raise InputError(
            name,
            "is strictly proper, so its inverse is improper (infinite peak); "
            "use a biproper or improper weight",
        )
    inv = control.tf(den, num)
    ss = as_ss(inv)
    if not is_stable(ss):
        raise InputError(
            name,
            "has zeros in the closed right half-plane or on the imaginary axis, "
            "so its inverse is unstable (unbounded peak)",
        )
    return ss


def _roots_scale(*polys: np.ndarray) -> tuple[float, float]:
    r = np.concatenate([np.roots(p) for p in polys if p.size > 1] or [np.array([])])
    r = np.abs(r[np.abs(r) > 0])
    if r.size == 0:
        return 1e-3, 1e3
    return float(np.min(r)), float(np.max(r))


def _grid(lo: float, hi: float, extra: np.ndarray | None = None) -> np.ndarray:
    w = np.logspace(np.log10(lo), np.log10(hi), GRID_POINTS)
    if extra is not None and extra.size:
        extra = extra[(extra >= lo) & (extra <= hi)]
        w = np.unique(np.concatenate([w, extra]))
    return w


def _refined_max(f: Callable[[np.ndarray], np.ndarray], w: np.ndarray) -> tuple[float, float]:
    """Maximum of ``f`` over ``[w[0], w[-1]]``: grid maximum refined by a bounded
    scalar search in ``log ω`` between the neighbouring grid points."""
    vals = f(w)
    k = int(np.argmax(vals))
    best, wbest = float(vals[k]), float(w[k])
    if 0 < k < w.size - 1:
        lo, hi = np.log10(w[k - 1]), np.log10(w[k + 1])
        res = opt.minimize_scalar(
            lambda x: -float(f(np.array([10.0**x]))[0]),
            bounds=(lo, hi),
            method="bounded",
            options={"xatol": 1e-12},
        )
        if -res.fun > best:
            best, wbest = float(-res.fun), float(10.0**res.x)
    return best, wbest


def _freq(sys: control.LTI, w: np.ndarray) -> np.ndarray:
    return frequency_response(sys, w)


# --------------------------------------------------------------------------- (1.18)
@dataclass(frozen=True)
class PeakCheck:
    """Result of (1.18): measured peaks of ``|WS⁻¹|``, ``|WT⁻¹|`` against bounds."""

    ws_inv_peak: float
    wt_inv_peak: float
    Sp0: float
    Tp0: float
    ws_ok: bool
    wt_ok: bool

    @property
    def passed(self) -> bool:
        """Both bounds hold."""
        return self.ws_ok and self.wt_ok


def check_weight_peaks(
    WS: control.LTI, WT: control.LTI, Sp0: float, Tp0: float, *, rtol: float = 1e-6
) -> PeakCheck:
    """Check (1.18): ``max|WS⁻¹(jω)| <= Sp0`` and ``max|WT⁻¹(jω)| <= Tp0``.

    The peaks are the H∞ norms of the (stable, proper) inverse weights
    (:func:`flexjoint.lti.hinf_norm`). A bound counts as met within ``rtol``
    (the study's weights hit their bounds exactly at ``ω → ∞`` or ``ω = 0``).

    Parameters
    ----------
    WS, WT : control.LTI
        Sensitivity and complementary-sensitivity weights.
    Sp0, Tp0 : float
        Peak bounds on ``|S|`` and ``|T|`` (absolute), ``> 0``.
    rtol : float
        Relative slack allowed on each bound.

    Returns
    -------
    PeakCheck

    Raises
    ------
    InputError
        If an inverse weight is improper or unstable (names the weight).

    Examples
    --------
    >>> chk = check_weight_peaks(ws_weight(1e-4, 3e-4, 1.3611), wt_weight(10.0, 1.0487),
    ...                          1.3611, 1.0487)
    >>> chk.passed, round(chk.ws_inv_peak, 4), round(chk.wt_inv_peak, 4)
    (True, 1.3611, 1.0487)
    """
    sp0 = check_positive("Sp0", Sp0)
    tp0 = check_positive("Tp0", Tp0)
    ws_peak = hinf_norm(_inverse_ss("WS", WS)).value
    wt_peak = hinf_norm(_inverse_ss("WT", WT)).value
    return PeakCheck(
        ws_inv_peak=ws_peak,
        wt_inv_peak=wt_peak,
        Sp0=sp0,
        Tp0=tp0,
        ws_ok=bool(ws_peak <= sp0 * (1.0 + rtol)),
        wt_ok=bool(wt_peak <= tp0 * (1.0 + rtol)),
    )


# --------------------------------------------------------------------------- (1.20), (1.22)
@dataclass(frozen=True)
class BoundCheck:
    """Result of a disturbance / noise bound check over a frequency range."""

    weight: str
    bound: float
    peak: float
    omega_peak: float
    omega_range: tuple[float, float]
    passed: bool


def check_ws_disturbance(WS: control.LTI, rho_p: float, a_p: float, omega_p: float) -> BoundCheck:
    """Check (1.20): ``|WS⁻¹(jω)| <= ρp / ap`` for all ``0 <= ω <= ωp⁺``.

    Parameters
    ----------
    WS : control.LTI
        Sensitivity weight.
    rho_p : float
        Allowed output error due to the disturbance, ``> 0``.
    a_p : float
        Amplitude of the disturbance, ``> 0``.
    omega_p : float
        Upper end ``ωp⁺`` of the disturbance band [rad/s], ``> 0``.

    Returns
    -------
    BoundCheck
        The peak of ``|WS⁻¹|`` on the band, where it occurs and the verdict.

    Examples
    --------
    >>> WS = ws_weight(1e-4, 3e-4, 1.3611)
    >>> chk = check_ws_disturbance(WS, rho_p=0.01, a_p=1.0, omega_p=0.01)
    >>> chk.passed, round(chk.peak, 6)
    (True, 3.3e-05)
    """
    bound = check_positive("rho_p", rho_p) / check_positive("a_p", a_p)
    wp = check_positive("omega_p", omega_p)
    inv = _inverse_ss("WS", WS)
    num, den = _polys("WS", WS)
    lo, _ = _roots_scale(num, den)
    w = _grid(min(lo, wp) * 1e-4, wp, np.abs(np.roots(num).imag))
    f = lambda x: np.abs(_freq(inv, x))  # noqa: E731
    peak, wpk = _refined_max(f, w)
    dc = float(abs(_freq(inv, np.array([0.0]))[0]))
    if dc > peak:
        peak, wpk = dc, 0.0
    return BoundCheck("WS", bound, peak, wpk, (0.0, wp), bool(peak <= bound))


def check_wt_noise(WT: control.LTI, rho_s: float, a_s: float, omega_s: float) -> BoundCheck:
    """Check (1.22): ``|WT⁻¹(jω)| <= ρs / as`` for all ``ω >= ωs⁻``.

    Parameters
    ----------
    WT : control.LTI
        Complementary-sensitivity weight.
    rho_s : float
        Allowed output error due to sensor noise, ``> 0``.
    a_s : float
        Amplitude of the noise, ``> 0``.
    omega_s : float
        Lower end ``ωs⁻`` of the noise band [rad/s], ``> 0``.

    Returns
    -------
    BoundCheck
        The peak of ``|WT⁻¹|`` on the band, where it occurs and the verdict.

    Examples
    --------
    >>> chk = check_wt_noise(wt_weight(10.0, 1.0487), rho_s=0.02, a_s=1.0, omega_s=100.0)
    >>> chk.passed, round(chk.peak, 6)
    (True, 0.010383)
    """
    bound = check_positive("rho_s", rho_s) / check_positive("a_s", a_s)
    ws = check_positive("omega_s", omega_s)
    inv = _inverse_ss("WT", WT)
    num, den = _polys("WT", WT)
    _, hi = _roots_scale(num, den)
    w = _grid(ws, max(hi, ws) * 1e6, np.abs(np.roots(num).imag))
    f = lambda x: np.abs(_freq(inv, x))  # noqa: E731
    peak, wpk = _refined_max(f, w)
    hf = float(abs(inv.D[0, 0]))
    if hf > peak:
        peak, wpk = hf, math.inf
    return BoundCheck("WT", bound, peak, wpk, (ws, math.inf), bool(peak <= bound))


# --------------------------------------------------------------------------- (1.23)-(1.25)
@dataclass(frozen=True)
class NpRsRp:
    """Nominal performance, robust stability and robust performance (1.23)–(1.25).

    Norms are ``inf`` when a weighted closed loop is unbounded; ``None`` when
    the weight was not given.
    """

    ws_s: float
    wt_t: float | None
    wu_t: float | None
    rp: float | None
    omega_ws_s: float
    np_ok: bool
    rs_ok: bool | None
    rp_ok: bool | None


def _check_weight_for_product(name: str, W: control.LTI, rel_deg_X: int) -> None:
    num, den = _polys(name, W)
    excess = num.size - den.size
    if excess > rel_deg_X:
        raise InputError(
            name,
            f"is improper by {excess} while the closed loop it weights has relative "
            f"degree {rel_deg_X}: the weighted closed loop is improper (infinite norm)",
        )
    poles = np.roots(den) if den.size > 1 else np.array([])
    scale = 1.0 + float(np.max(np.abs(poles), initial=0.0))
    if np.any(poles.real > 1e-9 * scale):
        raise InputError(name, "is unstable (poles in the open right half-plane)")


def _rel_degree(X: control.StateSpace) -> int:
    return to_zpk(X).relative_degree


def np_rs_rp(
    L: control.LTI,
    WS: control.LTI,
    WT: control.LTI | None = None,
    WU: control.LTI | None = None,
) -> NpRsRp:
    """Evaluate (1.23)–(1.25) for the open loop ``L``.

    ``S = 1/(1+L)`` and ``T = L/(1+L)`` are formed in state space with
    ``control.feedback``. The weighted norms ``‖WS S‖∞``, ``‖WT T‖∞``,
    ``‖WU T‖∞`` and ``‖ |WS S| + |WU T| ‖∞`` are maxima over ``ω > 0`` of the
    point-wise products on a dense log grid (plus the resonance frequencies),
    refined by a bounded scalar search; the ``ω → ∞`` limit is included.
    Weight poles on the imaginary axis (the integrator of ``WS``) give a
    finite product only where ``S`` has a zero; otherwise the norm is ``inf``.

    Parameters
    ----------
    L : control.LTI
        SISO open loop.
    WS : control.LTI
        Sensitivity (performance) weight.
    WT : control.LTI, optional
        Complementary-sensitivity weight (nominal ``‖WT T‖∞ < 1``).
    WU : control.LTI, optional
        Multiplicative uncertainty weight (robust stability and performance).

    Returns
    -------
    NpRsRp
        The weighted norms and verdicts; entries of weights not given are ``None``.

    Raises
    ------
    FlexjointError
        If the closed loop is unstable (the unstable poles are listed).
    InputError
        If a weight is unstable or too improper for the loop (names the weight).

    Examples
    --------
    >>> L = zpk(50.0, [], [0.0, -10.0])
    >>> r = np_rs_rp(L, ws_weight(0.5, 0.01, 1.5), wt_weight(30.0, 1.2))
    >>> r.np_ok, round(r.ws_s, 4), round(r.wt_t, 4)
    (True, 0.848, 0.8346)
    """
    Lss = ssbal(control.ss(L))
    if Lss.ninputs != 1 or Lss.noutputs != 1:
        raise InputError("L", "must be a SISO open loop")
    S = control.feedback(control.ss([], [], [], [[1.0]]), Lss)
    T = control.feedback(Lss, 1)
    if not is_stable(S):
        ev = np.linalg.eigvals(S.A)
        bad = ev[ev.real >= -1e-10 * (1 + np.abs(ev))]
        raise FlexjointError(f"the closed loop is unstable; unstable poles: {np.round(bad, 6)}")
    rT = _rel_degree(T)
    _check_weight_for_product("WS", WS, 0)
    if WT is not None:
        _check_weight_for_product("WT", WT, rT)
    if WU is not None:
        _check_weight_for_product("WU", WU, rT)

    polys = [_polys("WS", WS)[0], _polys("WS", WS)[1]]
    ev = np.linalg.eigvals(S.A) if S.nstates else np.array([])
    for W in (WT, WU):
        if W is not None:
            polys.extend(_polys("W", W))
    lo, hi = _roots_scale(*polys, np.poly(ev) if ev.size else np.array([1.0]))
    extra = np.abs(ev.imag)
    w = _grid(lo * 1e-3, hi * 1e3, extra)

    def mag(W: control.LTI, X: control.StateSpace, x: np.ndarray) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            v = np.abs(_freq(W, x) * _freq(X, x))
        return np.where(np.isfinite(v), v, np.inf)

    def weighted(W: control.LTI, X: control.StateSpace) -> tuple[float, float]:
        f = lambda x: mag(W, X, x)  # noqa: E731
        peak, wpk = _refined_max(f, w)
        far = float(f(np.array([hi * 1e6]))[0])
        if far > peak:
            peak, wpk = far, hi * 1e6
        return peak, wpk

    ws_s, w_ws = weighted(WS, S)
    wt_t = weighted(WT, T)[0] if WT is not None else None
    wu_t = weighted(WU, T)[0] if WU is not None else None
    rp = None
    if WU is not None:
        f = lambda x: mag(WS, S, x) + mag(WU, T, x)  # noqa: E731
        rp, _ = _refined_max(f, w)
        rp = max(rp, float(f(np.array([hi * 1e6]))[0]))
    np_ok = bool(ws_s < 1.0 and (wt_t is None or wt_t < 1.0))
    return NpRsRp(
        ws_s=ws_s,
        wt_t=wt_t,
        wu_t=wu_t,
        rp=rp,
        omega_ws_s=w_ws,
        np_ok=np_ok,
        rs_ok=None if wu_t is None else bool(wu_t < 1.0),
        rp_ok=None if rp is None else bool(rp < 1.0),
    )
