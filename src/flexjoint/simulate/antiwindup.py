"""Anti-windup for a controller whose output is saturated (the torque limit).

Every scheme here is a *static gain on the saturation deficit*: the
controller ``x' = A x + B y, u = C x + D y`` (or ``x[k+1] = ...`` in discrete
time) is run as::

    x' = A x + B y + Lambda (u_applied - u)          u_applied = sat(u)

so that nothing changes while the limit is not reached (``u_applied = u``)
and, while it is, the controller states are pulled towards values consistent
with the torque actually applied. The schemes differ in how ``Lambda`` is
chosen:

``"back-calculation"``
    For controllers with integral action (PI/PID, or any controller with
    poles at ``s = 0`` / ``z = 1``): only the integrator modes are fed back,
    each so that its contribution to ``u`` tracks the deficit with the
    *tracking time* ``Tt`` (Åström and Hägglund; default ``Tt = Ti`` of a PI,
    the integrator's own time constant ``|C_i| / |B_i|`` otherwise).
``"conditioning"``
    Hanus' conditioning technique (the *realisable reference*):
    ``Lambda = B_r / D_r`` for the conditioned input ``r``. The controller
    then becomes ``A - B_r C / D_r`` while saturated (the inverse of its
    ``r -> u`` channel), which needs that channel minimum phase. A strictly
    proper controller (``D_r = 0``, e.g. every central H-infinity controller)
    uses the regularised ``D_r = delta`` (``delta``: :func:`conditioning_gain`).
``"observer"``
    Observer form: ``Lambda`` makes ``A - Lambda C`` (the controller running
    as an observer of its own output) Hurwitz / Schur with a Riccati (Kalman
    dual) design; works for any detectable controller of any order, strictly
    proper or not. ``rho`` weighs the output correction against the state
    noise ``B B^T + eps I``: smaller ``rho``, faster recovery.
``"lmi"``
    A static gain certified by Lyapunov with the sector condition on the
    dead-zone (:mod:`flexjoint.simulate.antiwindup_lmi`); reports when no such
    gain exists.

A controller with anti-windup is the two-input system
``[y, u_applied] -> u`` of :meth:`AntiWindup.apply`:
``A - Lambda C``, ``[B - Lambda D, Lambda]``, ``C``, ``[D, 0]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np
import scipy.linalg as la
from scipy.optimize import brentq

from ..errors import InputError, check_positive

__all__ = [
    "SCHEMES",
    "AntiWindup",
    "back_calculation_gain",
    "conditioning_gain",
    "integrator_modes",
    "observer_gain",
    "stable_matrix",
]

#: Scheme names accepted by ``--antiwindup`` and the simulators (``auto``: resolved per loop).
SCHEMES = ("none", "back-calculation", "conditioning", "observer", "lmi", "auto")
#: An eigenvalue within this distance of ``0`` (continuous) or ``1`` (discrete),
#: relative to ``max(1, ||A||)``, counts as an integrator.
INTEGRATOR_TOL = 1e-7
#: Default regularisation of the conditioning technique: the conditioned
#: controller may be at most this many times faster than the controller itself.
SPEED_FACTOR = 2.0


def stable_matrix(A: np.ndarray, dt: float = 0.0) -> bool:
    """Whether ``A`` is Hurwitz (``dt == 0``) or Schur (``dt > 0``), strictly.

    Parameters
    ----------
    A : numpy.ndarray
        Square matrix.
    dt : float
        Sample time (s); 0 for continuous time.

    Returns
    -------
    bool

    Examples
    --------
    >>> stable_matrix(np.array([[-1.0]])), stable_matrix(np.array([[0.5]]), dt=0.001)
    (True, True)
    >>> stable_matrix(np.zeros((1, 1)))
    False
    """
    A = np.atleast_2d(np.asarray(A, float))
    if A.size == 0:
        return True
    ev = la.eigvals(A)
    return bool(np.max(np.abs(ev)) < 1.0) if dt > 0 else bool(np.max(ev.real) < 0.0)


@dataclass(frozen=True)
class AntiWindup:
    """A static anti-windup gain: ``x' (or x[k+1]) += gain (u_applied - u_command)``.

    Parameters
    ----------
    scheme : str
        One of :data:`SCHEMES` (never ``"auto"``: that is resolved to one of the others).
    gain : numpy.ndarray
        ``Lambda``, one entry per controller state (zeros for ``"none"``).
    dt : float
        Sample time of the controller it belongs to (s); 0: continuous.
    note : str
        How the gain was chosen, in one sentence.
    details : dict
        Scheme data (tracking time, regularisation, certificate, ...).

    Examples
    --------
    >>> aw = AntiWindup("back-calculation", np.array([2.0]), 0.0, "PI, Tt = 0.5 s")
    >>> K = control.ss([[0.0]], [[1.0]], [[1.0]], [[2.0]])  # PI 2 + 1/s
    >>> Kaw = aw.apply(K)
    >>> Kaw.ninputs, Kaw.A.tolist(), Kaw.B.tolist()
    (2, [[-2.0]], [[-3.0, 2.0]])
    """

    scheme: str
    gain: np.ndarray
    dt: float
    note: str
    details: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.scheme not in SCHEMES or self.scheme == "auto":
            raise InputError("antiwindup.scheme", f"must be one of {SCHEMES[:-1]}")
        g = np.asarray(self.gain, float).reshape(-1)
        if not np.all(np.isfinite(g)):
            raise InputError("antiwindup.gain", "must be finite")
        object.__setattr__(self, "gain", g)

    @property
    def active(self) -> bool:
        """Whether the gain is not zero (``"none"`` and an all-zero gain are inactive)."""
        return bool(np.any(self.gain != 0.0))

    def apply(self, K: control.StateSpace) -> control.StateSpace:
        """The controller with anti-windup, inputs ``[y..., u_applied]``, output ``u``.

        Parameters
        ----------
        K : control.StateSpace
            The controller this gain was designed for (single output).

        Returns
        -------
        control.StateSpace
            ``A - gain C``, ``[B - gain D, gain]``, ``C``, ``[D, 0]``, same ``dt``.
        """
        A, B, C, D = (np.atleast_2d(np.asarray(M, float)) for M in (K.A, K.B, K.C, K.D))
        n = A.shape[0]
        if self.gain.size != n or C.shape[0] != 1:
            raise InputError(
                "antiwindup.gain",
                f"has {self.gain.size} entries for a controller with {n} states and "
                f"{C.shape[0]} outputs (needs one output and one entry per state)",
            )
        lam = self.gain.reshape(n, 1)
        Bn = np.hstack([B - lam @ D, lam])
        Dn = np.hstack([D, np.zeros((1, 1))])
        return control.ss(A - lam @ C, Bn, C, Dn, K.dt)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly form (``gain`` as a list)."""
        return {
            "scheme": self.scheme,
            "gain": self.gain.tolist(),
            "dt": self.dt,
            "note": self.note,
            "details": self.details,
        }


def _mats(A: Any, C: Any) -> tuple[np.ndarray, np.ndarray]:
    A = np.atleast_2d(np.asarray(A, float))
    C = np.asarray(C, float).reshape(1, -1)
    if A.shape[0] != A.shape[1] or C.shape[1] != A.shape[0]:
        raise InputError("antiwindup", f"A {A.shape} must be square and C {C.shape} match it")
    return A, C


def integrator_modes(A: Any, dt: float = 0.0) -> np.ndarray:
    """Indices of the eigenvalues of ``A`` at ``s = 0`` (``z = 1`` when ``dt > 0``).

    Parameters
    ----------
    A : array_like
        Controller state matrix.
    dt : float
        Sample time (s); 0 for continuous time.

    Returns
    -------
    numpy.ndarray
        Indices into ``scipy.linalg.eigvals(A)``.

    Examples
    --------
    >>> integrator_modes(np.diag([0.0, -3.0])).tolist()
    [0]
    >>> integrator_modes(np.diag([1.0, 0.5]), dt=0.001).tolist()
    [0]
    """
    A = np.atleast_2d(np.asarray(A, float))
    ev = la.eigvals(A)
    at = 1.0 if dt > 0 else 0.0
    tol = INTEGRATOR_TOL * max(1.0, float(np.linalg.norm(A, 1)))
    return np.flatnonzero(np.abs(ev - at) <= tol)


def back_calculation_gain(
    A: Any,
    B: Any,
    C: Any,
    D: Any = 0.0,
    *,
    tracking_time: float | None = None,
    dt: float = 0.0,
) -> tuple[np.ndarray, float]:
    """Back-calculation: the deficit fed to the integrator modes only.

    In the controller's modal coordinates the integrator coordinate ``xi``
    contributes ``ci xi`` to ``u``; it gets ``xi' += (u_applied - u) / (ci Tt)``
    (discrete: ``xi[k+1] += dt (u_applied - u) / (ci Tt)``), so that ``ci xi``
    tracks the deficit with time constant ``Tt``. For a PI ``Kp + Ki/s`` in the
    usual form this is the textbook ``x_I' = Ki e + (u_applied - u) / Tt``.

    Parameters
    ----------
    A, B, C, D : array_like
        Controller matrices (single output; the first column of ``B`` and
        ``D`` is the input the default ``Tt`` is computed for).
    tracking_time : float, optional
        ``Tt`` (s), > 0. Default ``1 / w_i``: ``w_i`` the lowest frequency
        where the integral part ``Ki / w`` (``Ki = |ci bi|`` per second) falls
        to the gain of the rest of the controller, clipped to ``[1e-4, 10]``
        s; for a PI this is ``Ti = Kp / Ki``.
    dt : float
        Sample time (s); 0 for continuous time.

    Returns
    -------
    gain : numpy.ndarray
        ``Lambda`` in the given coordinates.
    tracking_time : float
        The ``Tt`` used (s).

    Raises
    ------
    InputError
        If the controller has no integrator (``antiwindup.scheme``).

    Examples
    --------
    PI ``2 + 4/s`` (``Ti = 0.5`` s): the textbook gain ``1 / Tt`` on the integrator state.

    >>> g, Tt = back_calculation_gain([[0.0]], [[4.0]], [[1.0]], [[2.0]])
    >>> g.tolist(), Tt
    ([2.0], 0.5)
    """
    A, C = _mats(A, C)
    n = A.shape[0]
    B = np.asarray(B, float).reshape(n, -1)
    d0 = float(np.asarray(D, float).reshape(-1)[0]) if np.size(D) else 0.0
    idx = integrator_modes(A, dt)
    if idx.size == 0:
        raise InputError(
            "antiwindup.scheme",
            "back-calculation needs a controller with integral action (a pole at "
            f"{'z = 1' if dt > 0 else 's = 0'}); use observer or conditioning",
        )
    ev, V = la.eig(A)
    W = la.inv(V)  # modal coordinates xi = W x
    Cm = (C @ V)[0]
    Bm = W @ B
    if tracking_time is None:
        rest = np.setdiff1d(np.arange(n), idx)
        ki = max(float(np.max(np.abs(Cm[idx] * Bm[idx, 0]))) / (dt if dt > 0 else 1.0), 1e-300)
        tracking_time = _integral_corner_time(ev[rest], Bm[rest, 0], Cm[rest], d0, ki, dt)
    Tt = check_positive("antiwindup.tracking_time", tracking_time)
    lam_m = np.zeros(n, dtype=complex)
    for i in idx:
        if abs(Cm[i]) > 0.0:
            lam_m[i] = (dt if dt > 0 else 1.0) / (Cm[i] * Tt)
    return np.real(V @ lam_m).astype(float), float(Tt)


def _integral_corner_time(
    ev: np.ndarray, b: np.ndarray, c: np.ndarray, d: float, ki: float, dt: float
) -> float:
    """``1 / w_i``, ``w_i`` the lowest frequency where the integral part ``ki / w`` falls
    to the gain of the rest ``|d + sum c_i b_i / (s - ev_i)|`` (a PI: ``Ki / Kp``),
    clipped to ``[1e-4, 10]`` s."""
    top = math.pi / dt if dt > 0 else 100.0 * max(1.0, float(np.max(np.abs(ev), initial=1.0)))

    def gap(lw: Any) -> Any:  # log(ki / w) - log|rest(j w)|, decreasing through the corner
        w = np.exp(np.atleast_1d(lw))
        s = np.exp(1j * w * dt) if dt > 0 else 1j * w
        rest = d + (np.sum((c * b)[None, :] / (s[:, None] - ev[None, :]), axis=1) if ev.size else 0)
        return np.log(ki / w) - np.log(np.maximum(np.abs(rest), 1e-300))

    lw = np.linspace(math.log(1e-4), math.log(top), 800)
    g = gap(lw)
    below = np.flatnonzero(g <= 0.0)
    if below.size == 0:
        return 1e-4
    i = int(below[0])
    if i == 0:
        return 10.0
    root = brentq(
        lambda x: float(np.atleast_1d(gap(np.array([x])))[0]), lw[i - 1], lw[i], xtol=1e-14
    )
    return float(np.clip(math.exp(-root), 1e-4, 10.0))


def conditioning_gain(
    A: Any,
    B: Any,
    C: Any,
    D: Any,
    *,
    column: int = 0,
    delta: float | None = None,
    dt: float = 0.0,
) -> tuple[np.ndarray, float]:
    """Hanus' conditioning: ``Lambda = B[:, column] / D_r``, ``D_r = D[0, column]`` or ``delta``.

    Parameters
    ----------
    A, B, C, D : array_like
        Controller matrices (single output).
    column : int
        The conditioned input (the reference ``r``, or the controller's error input).
    delta : float, optional
        Regularised feedthrough used in place of ``D_r`` when ``|D_r|`` is
        below it (a strictly proper controller has ``D_r = 0``); default: the
        smallest value whose conditioned controller is stable and at most
        :data:`SPEED_FACTOR` times faster than the controller (discrete: no
        mode near the Nyquist frequency), with the sign of ``D_r`` (+ if 0).
    dt : float
        Sample time (s); 0 for continuous time.

    Returns
    -------
    gain : numpy.ndarray
    delta : float
        The feedthrough used (``D_r`` itself when it is large enough).

    Raises
    ------
    InputError
        ``antiwindup.conditioning``: ``A - Lambda C`` is not stable (the
        channel is not minimum phase at this ``delta``).

    Examples
    --------
    PI ``2 + 4/s`` written ``x' = e, u = 4 x + 2 e``: saturated, the integrator
    decays with rate ``Ki / Kp = 2`` (the given ``D_r = 2`` is used as it is).

    >>> g, d = conditioning_gain([[0.0]], [[1.0]], [[4.0]], [[2.0]], delta=1.0)
    >>> g.tolist(), d
    ([0.5], 2.0)
    """
    A, C = _mats(A, C)
    B = np.asarray(B, float).reshape(A.shape[0], -1)
    D = np.asarray(D, float).reshape(1, -1)
    if not 0 <= column < B.shape[1]:
        raise InputError("antiwindup.column", f"must lie in [0, {B.shape[1] - 1}], got {column}")
    b = B[:, column]
    d = float(D[0, column])
    if delta is None:
        delta = _default_delta(A, b, C[0], d, dt)
    delta = check_positive("antiwindup.delta", delta)
    use = math.copysign(max(abs(d), delta), d if d != 0.0 else 1.0)
    lam = b / use
    if not stable_matrix(A - np.outer(lam, C[0]), dt):
        ev = la.eigvals(A - np.outer(lam, C[0]))
        worst = ev[np.argmax(np.abs(ev) if dt > 0 else ev.real)]
        raise InputError(
            "antiwindup.conditioning",
            f"the conditioned controller A - B_r C / D_r is not stable (eigenvalue {worst:.4g} "
            f"with D_r = {use:.4g}): the channel is not minimum phase; use observer",
        )
    return lam, float(use)


def _speeds(ev: np.ndarray, dt: float) -> np.ndarray:
    """Continuous-time equivalents ``log(z) / dt`` of discrete eigenvalues (``dt > 0``)."""
    if dt <= 0:
        return ev
    with np.errstate(divide="ignore"):
        return np.log(ev.astype(complex)) / dt


def _default_delta(A: np.ndarray, b: np.ndarray, c: np.ndarray, d: float, dt: float) -> float:
    """The smallest regularised ``D_r`` (log grid, 8 points a decade) whose
    conditioned controller ``A - b c / D_r`` is stable and no faster than
    :data:`SPEED_FACTOR` times the controller itself (largest ``|s|`` of the
    eigenvalues, ``s = log(z) / dt`` in discrete time, so that no mode comes
    near the Nyquist frequency)."""
    ev0 = _speeds(la.eigvals(A), dt) if A.size else np.zeros(0)
    fastest = max(1.0, float(np.max(np.abs(ev0)))) if ev0.size else 1.0
    for delta in np.logspace(-6, 6, 97):
        if delta < abs(d):
            continue
        Ar = A - np.outer(b, c) / math.copysign(delta, d if d != 0.0 else 1.0)
        if stable_matrix(Ar, dt) and np.max(np.abs(_speeds(la.eigvals(Ar), dt))) <= (
            SPEED_FACTOR * fastest
        ):
            return float(delta)
    raise InputError(
        "antiwindup.conditioning",
        "no regularised D_r in [1e-6, 1e6] makes the conditioned controller stable: "
        "the channel is not minimum phase; use observer",
    )


def observer_gain(
    A: Any, B: Any, C: Any, *, rho: float = 1e-2, dt: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Observer form: ``Lambda`` from the Riccati equation of the Kalman dual.

    Continuous: ``A P + P A^T - P C^T C P / rho + Q = 0``, ``Lambda = P C^T / rho``;
    discrete: the DARE and ``Lambda = A P C^T (C P C^T + rho)^-1``; ``Q = B B^T / ||B||^2
    + 1e-6 I``.

    Parameters
    ----------
    A, B, C : array_like
        Controller matrices (single output).
    rho : float
        Weight of the output correction, > 0; smaller: faster recovery.
    dt : float
        Sample time (s); 0 for continuous time.

    Returns
    -------
    gain : numpy.ndarray
    poles : numpy.ndarray
        Eigenvalues of ``A - Lambda C`` (stable).

    Raises
    ------
    InputError
        ``antiwindup.observer``: ``(A, C)`` is not detectable.

    Examples
    --------
    >>> g, poles = observer_gain([[0.0]], [[1.0]], [[1.0]], rho=0.25)
    >>> g.round(6).tolist(), poles.real.round(6).tolist()  # P = sqrt(Q rho), Lambda = P / rho
    ([2.000001], [-2.000001])
    """
    A, C = _mats(A, C)
    n = A.shape[0]
    B = np.asarray(B, float).reshape(n, -1)
    rho = check_positive("antiwindup.rho", rho)
    Q = B @ B.T / max(float(np.sum(B * B)), 1e-300) + 1e-6 * np.eye(n)
    try:
        if dt > 0:
            P = la.solve_discrete_are(A.T, C.T, Q, np.array([[rho]]))
            lam = A @ P @ C.T / (float((C @ P @ C.T)[0, 0]) + rho)
        else:
            P = la.solve_continuous_are(A.T, C.T, Q, np.array([[rho]]))
            lam = P @ C.T / rho
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise InputError(
            "antiwindup.observer", f"no stabilising observer gain: (A, C) not detectable ({exc})"
        ) from None
    lam = lam[:, 0]
    poles = la.eigvals(A - np.outer(lam, C[0]))
    if not stable_matrix(A - np.outer(lam, C[0]), dt):
        raise InputError("antiwindup.observer", "the observer gain does not stabilise A - L C")
    return lam, poles
