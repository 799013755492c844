"""Worst-case metrics of a nested controller over many plants at once.

A candidate pair ``(Gc_v, Gc_p)`` is closed around every plant of a set (the
inertia grid times the corners of the uncertainty box) with the interconnection
of :func:`flexjoint.simulate.loop.interconnect` (inputs ``[r, tau_load]``: the
load torque acts on the link, ``Jl q'' = K (qm/Kr - q) + d (qm'/Kr - q') - f q' +
tau_l``).  All closed loops have the same order, so they are stacked and
integrated together: a fixed-step exact (zero-order-hold, inputs are steps)
discretisation ``expm([[A, B], [0, 0]] h)`` on the stacked arrays, on a fine
grid (rise time, overshoot, fast recovery) followed by coarser grids (slow
creep, slow recovery) up to a horizon set by the slowest closed-loop pole.

Measured per plant (definitions of docs/method.md#metrics): motor-angle step
overshoot (final value 1: the loop is type >= 1), 10-90 % rise time, link-angle
(``Kr q``) overshoot, peak linear torque of the rated step, steady-state ramp
error ``C A^-2 B R0`` (exact), and for a 1 N m load-torque step the peak
motor-angle and link-angle errors and the recovery time (the last time the
motor-angle error is above 2 % of its peak); the loop margins and noise peaks
of :mod:`flexjoint.autodesign.margins`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any

import control
import numpy as np

from ..analysis.loops import LoopBlocks
from ..models import MotorLinkParams
from ..models.motorlink import motorlink_matrices
from ..simulate.loop import interconnect, quad
from .margins import loop_margin_set

__all__ = [
    "PlantSet",
    "WorstCase",
    "evaluate_controllers",
    "expm_batch",
    "load_step_errors",
    "plant_set",
]

#: Fixed-step grids ``(step, end)`` [s]; the last grid is stretched to the horizon.
GRIDS = ((2e-3, 1.0), (1e-2, 4.0), (0.05, 30.0))
#: The horizon covers this many time constants of the slowest closed-loop pole.
TAU_COVER = 12.0
#: Longest horizon [s].
MAX_HORIZON = 600.0
#: Recovery band: the load error stays within this fraction of its peak.
RECOVERY_BAND = 0.02


@dataclass(frozen=True)
class PlantSet:
    """Plants a controller is judged on: parameter sets and their actuator gains.

    Parameters
    ----------
    params : tuple of MotorLinkParams
        One entry per plant.
    kt : numpy.ndarray
        Actuator gain ``Kt`` of each plant (the box varies it).
    labels : tuple of str
        A short description per plant (inertia and corner).
    """

    params: tuple[MotorLinkParams, ...]
    kt: np.ndarray
    labels: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.params)


def plant_set(
    base: MotorLinkParams,
    kt: float,
    inertias: Any,
    box: dict[str, tuple[float, float]] | None = None,
) -> PlantSet:
    """Every inertia of ``inertias`` times every corner of ``box``.

    Parameters
    ----------
    base : MotorLinkParams
        Nominal parameters.
    kt : float
        Nominal actuator gain.
    inertias : sequence of float
        Link inertias [kg m²].
    box : dict, optional
        ``name -> (low, high)`` absolute bounds of ``Jm, Kt, Kr, d, fm, f``; its
        ``2^k`` corners (the nominal plant when empty or ``None``).

    Returns
    -------
    PlantSet

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> ps = plant_set(load_parameter_set("comau_axis1"), 1.0536, [122.0, 1647.0],
    ...                {"Kr": (172.215, 210.485)})
    >>> len(ps), ps.labels[1]
    (4, 'Jl=122 Kr=210.485')
    """
    names = sorted((box or {}).keys())
    corners = [
        {n: box[n][(k >> i) & 1] for i, n in enumerate(names)} for k in range(2 ** len(names))
    ]
    params, kts, labels = [], [], []
    for jl in inertias:
        for c in corners:
            ch = {n: v for n, v in c.items() if n != "Kt"}
            params.append(base.replace(Jl=float(jl), **ch))
            kts.append(float(c.get("Kt", kt)))
            labels.append(" ".join([f"Jl={float(jl):.6g}"] + [f"{n}={c[n]:.6g}" for n in names]))
    return PlantSet(tuple(params), np.asarray(kts, float), tuple(labels))


@dataclass(frozen=True)
class WorstCase:
    """Per-plant metrics (arrays over the plant set) and their worst cases.

    ``stable`` is False where the closed loop has a pole with ``Re >= -1e-6``;
    the metrics of such plants are ``inf`` (margins ``-inf``). The margins [deg,
    dB] and noise peaks are those of :mod:`flexjoint.autodesign.margins`
    (``None`` when not computed).
    """

    labels: tuple[str, ...]
    stable: np.ndarray
    slowest_pole: np.ndarray
    overshoot: np.ndarray
    rise_time: np.ndarray
    link_overshoot: np.ndarray
    peak_torque_unit: np.ndarray
    ramp_error_unit: np.ndarray
    load_peak_motor: np.ndarray
    load_peak_link: np.ndarray
    load_recovery: np.ndarray
    extra: dict[str, Any] = field(default_factory=dict)
    velocity_pm: np.ndarray | None = None
    velocity_gm_db: np.ndarray | None = None
    position_pm: np.ndarray | None = None
    position_gm_db: np.ndarray | None = None
    noise_position: np.ndarray | None = None
    noise_velocity: np.ndarray | None = None

    def worst(self, name: str, lowest: bool = False) -> tuple[float, str]:
        """The largest (``lowest``: the smallest) value of metric ``name`` and its plant.

        Examples
        --------
        >>> a = np.array([0.1, 0.3])
        >>> wc = WorstCase(("a", "b"), a > 0, -a, a, a, a, a, a, a, a, a, velocity_pm=30 - a)
        >>> wc.worst("overshoot"), wc.worst("velocity_pm", lowest=True)
        ((0.3, 'b'), (29.7, 'b'))
        """
        v = np.asarray(getattr(self, name), float)
        if lowest:
            i = int(np.argmin(np.where(np.isnan(v), -np.inf, v)))
        else:
            i = int(np.argmax(np.where(np.isnan(v), np.inf, v)))
        return float(v[i]), self.labels[i]


def _closed_loops(
    ps: PlantSet, Kv: control.StateSpace, Kp: control.StateSpace, blocks: LoopBlocks
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    qv, qp = quad(Kv), quad(Kp)
    As, Bs, Cs, Ds = [], [], [], []
    for p, kt in zip(ps.params, ps.kt, strict=True):
        A, b = motorlink_matrices(p)
        B = np.column_stack([b[:, 0], [0.0, 0.0, 0.0, 1.0 / p.Jl]])
        P = SimpleNamespace(A=A, B=B, C=np.eye(3, 4))
        bl = LoopBlocks(Kt=float(kt), Gs=blocks.Gs, Kd=blocks.Kd, Gr=blocks.Gr)
        lp = interconnect(P, qp, qv, bl)
        # outputs: qm, link angle in motor units Kr q, torque um
        C = np.vstack([lp.Cy[0], p.Kr * lp.Cy[2], lp.U])
        D = np.vstack([np.zeros((2, 2)), lp.V])
        As.append(lp.A_closed)
        Bs.append(lp.B_closed)
        Cs.append(C)
        Ds.append(D)
    return np.array(As), np.array(Bs), np.array(Cs), np.array(Ds)


#: Numerator coefficients of the [13/13] Pade approximant of ``exp`` (Higham 2005).
_PADE13 = (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
           129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
           40840800.0, 960960.0, 16380.0, 182.0, 1.0)  # fmt: skip
#: Largest 1-norm for which the [13/13] approximant is accurate to double precision.
_THETA13 = 5.371920351148152


def expm_batch(M: np.ndarray) -> np.ndarray:
    """Matrix exponentials of stacked matrices ``(N, n, n)`` in one vectorised pass.

    Scaling and squaring with the [13/13] Pade approximant (Higham 2005, the
    method of :func:`scipy.linalg.expm`), one scaling for the whole stack
    (the largest 1-norm's); scipy's own ``expm`` loops over the stack.

    Parameters
    ----------
    M : numpy.ndarray
        ``(N, n, n)`` real matrices.

    Returns
    -------
    numpy.ndarray

    Examples
    --------
    >>> M = np.array([[[0.0, 1.0], [-4.0, -0.4]], [[-30.0, 2.0], [0.0, -1.0]]])
    >>> import scipy.linalg
    >>> bool(np.allclose(expm_batch(M), scipy.linalg.expm(M), rtol=1e-12, atol=1e-14))
    True
    """
    b = _PADE13
    norm = float(np.abs(M).sum(axis=-2).max()) if M.size else 0.0
    sq = max(0, math.ceil(math.log2(norm / _THETA13))) if norm > _THETA13 else 0
    A = M / 2.0**sq
    eye = np.broadcast_to(np.eye(M.shape[-1]), M.shape)
    A2 = A @ A
    A4 = A2 @ A2
    A6 = A4 @ A2
    U = A @ (A6 @ (b[13] * A6 + b[11] * A4 + b[9] * A2) + b[7] * A6 + b[5] * A4 + b[3] * A2
             + b[1] * eye)  # fmt: skip
    V = A6 @ (b[12] * A6 + b[10] * A4 + b[8] * A2) + b[6] * A6 + b[4] * A4 + b[2] * A2 + b[0] * eye
    R = np.linalg.solve(V - U, V + U)
    for _ in range(sq):
        R = R @ R
    return R


def _power(E: np.ndarray, k: int) -> np.ndarray:
    """``E^k`` of stacked matrices by binary powering (``k >= 1``)."""
    out = None
    while True:
        if k & 1:
            out = E if out is None else out @ E
        k >>= 1
        if not k:
            return out
        E = E @ E


def _simulate(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, horizon: float
) -> tuple[np.ndarray, np.ndarray]:
    """Step responses of both inputs: times ``(T,)`` and outputs ``(N, T, 3, 2)``.

    One exact discretisation ``E = expm([[A, B], [0, 0]] h0)`` (:func:`expm_batch`) at
    the finest step
    ``h0``; the coarser steps are integer multiples ``k h0`` whose transition
    matrices are the powers ``E^k`` (the same zero-order-hold solution, by
    matrix products instead of further matrix exponentials).
    """
    N, n, m = B.shape
    x = np.zeros((N, n, m))
    ts, ys = [0.0], [np.broadcast_to(D, (N, 3, m)).copy()]
    t = 0.0
    h0 = GRIDS[0][0]
    grids = [(round(h / h0), end) for h, end in GRIDS]
    grids[-1] = (grids[-1][0], max(grids[-1][1], horizon))
    if horizon > 60.0:
        grids[-1] = (grids[-1][0], 60.0)
        k = grids[-1][0] * math.ceil(horizon / 200.0 / (grids[-1][0] * h0))
        grids.append((k, 60.0 + k * h0 * math.ceil((horizon - 60.0) / (k * h0))))
    M = np.zeros((N, n + m, n + m))
    M[:, :n, :n] = A * h0
    M[:, :n, n:] = B * h0
    E0, E, k_prev = expm_batch(M), None, 1
    for k, end in grids:
        if end <= t + 1e-12:
            continue
        h = k * h0
        # each grid's step is a multiple of the previous one: power the previous E
        E = _power(E0, k) if E is None or k % k_prev else _power(E, k // k_prev)
        k_prev = k
        Phi, Gam = E[:, :n, :n], E[:, :n, n:]
        steps = int(round((end - t) / h))
        for _ in range(steps):
            x = Phi @ x + Gam
            t += h
            ts.append(t)
            ys.append(C @ x + D)
    return np.array(ts), np.stack(ys, axis=1)


def _crossing(t: np.ndarray, y: np.ndarray, level: float) -> np.ndarray:
    """First time each row of ``y`` reaches ``level`` (linear interpolation)."""
    above = y >= level
    k = np.argmax(above, axis=1)
    ok = above[np.arange(y.shape[0]), k]
    k0 = np.maximum(k - 1, 0)
    r = np.arange(y.shape[0])
    y0, y1 = y[r, k0], y[r, k]
    frac = np.where(y1 != y0, (level - y0) / np.where(y1 != y0, y1 - y0, 1.0), 0.0)
    out = t[k0] + np.clip(frac, 0.0, 1.0) * (t[k] - t[k0])
    return np.where(ok, out, np.inf)


def load_step_errors(
    ps: PlantSet,
    Kv: control.StateSpace,
    Kp: control.StateSpace,
    blocks: LoopBlocks,
    horizon: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """Motor-angle error after a 1 N m load-torque step on the link, per plant.

    The same closed loops and exact zero-order-hold simulation as
    :func:`evaluate_controllers` (the reference at rest, so the error is ``-qm``).

    Parameters
    ----------
    ps : PlantSet
        The plants.
    Kv, Kp : control.StateSpace
        Velocity and position controllers.
    blocks : LoopBlocks
        ``Gs``, ``Kd``, ``Gr`` of the nested loop (``Kt`` per plant from ``ps``).
    horizon : float
        Simulated time [s].

    Returns
    -------
    (t, error, peak, recovery) or None
        Times ``(T,)``, errors ``(N, T)`` [rad], their peaks ``(N,)`` and the
        recovery time into :data:`RECOVERY_BAND` of the peak ``(N,)`` [s];
        ``None`` when a loop is not stable.

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.lti import zpk
    >>> ps = plant_set(load_parameter_set("comau_axis1"), 1.0, [463.2])
    >>> Kp = control.ss([], [], [], [[20.0]])
    >>> t, e, peak, rec = load_step_errors(ps, zpk(0.5, [-1.0], [0.0]), Kp, LoopBlocks(Kt=1.0), 5.0)
    >>> e.shape[0], bool(peak[0] > 0), bool(0 < rec[0] < 5.0)
    (1, True, True)
    """
    A, B, C, D = _closed_loops(ps, control.ss(Kv), control.ss(Kp), blocks)
    if np.linalg.eigvals(A).real.max() >= 0:
        return None
    t, y = _simulate(A, B, C, D, horizon)
    e = -y[:, :, 0, 1]
    peak = np.abs(e).max(axis=1)
    return t, e, peak, _last_above(t, e, RECOVERY_BAND * peak)


def _last_above(t: np.ndarray, e: np.ndarray, level: np.ndarray) -> np.ndarray:
    """Last time ``|e|`` is above ``level`` (per row); ``inf`` if at the end."""
    above = np.abs(e) > level[:, None]
    rev = np.argmax(above[:, ::-1], axis=1)
    last = e.shape[1] - 1 - rev
    anyab = above.any(axis=1)
    end = last >= e.shape[1] - 1
    k1 = np.minimum(last + 1, e.shape[1] - 1)
    r = np.arange(e.shape[0])
    a0, a1 = np.abs(e[r, last]), np.abs(e[r, k1])
    frac = np.where(a0 != a1, (a0 - level) / np.where(a0 != a1, a0 - a1, 1.0), 0.0)
    out = t[last] + np.clip(frac, 0.0, 1.0) * (t[k1] - t[last])
    out = np.where(anyab, out, 0.0)
    return np.where(end & anyab, np.inf, out)


def evaluate_controllers(
    ps: PlantSet,
    Kv: control.LTI,
    Kp: control.LTI,
    blocks: LoopBlocks,
    *,
    ramp_speed: float = 1.0,
) -> WorstCase:
    """Close ``Gc_v``, ``Gc_p`` around every plant of ``ps`` and measure them.

    Parameters
    ----------
    ps : PlantSet
        The plants (:func:`plant_set`).
    Kv, Kp : control.LTI
        Velocity and position controllers (``Kc`` included).
    blocks : LoopBlocks
        Sensor and filter blocks (``Kt`` comes from ``ps``).
    ramp_speed : float
        Slope of the ramp reference [rad/s] for the ramp error.

    Returns
    -------
    WorstCase

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.lti import zpk
    >>> ps = plant_set(load_parameter_set("comau_axis1"), 1.0, [463.2])
    >>> wc = evaluate_controllers(ps, zpk(0.5, [-1.0], [0.0]), control.ss([], [], [], [[20.0]]),
    ...                           LoopBlocks(Kt=1.0))
    >>> bool(wc.stable[0]), round(float(wc.ramp_error_unit[0]), 4)  # type 1: 1/Kv = 1/20
    (True, 0.05)
    """
    Kv, Kp = control.ss(Kv), control.ss(Kp)
    A, B, C, D = _closed_loops(ps, Kv, Kp, blocks)
    N = A.shape[0]
    ev = np.linalg.eigvals(A)
    slow = ev.real.max(axis=1)
    stable = slow < -1e-6
    inf = np.full(N, np.inf)
    out: dict[str, np.ndarray] = {}
    if not stable.any():
        return WorstCase(ps.labels, stable, slow, inf, inf, inf, inf, inf, inf, inf, inf)
    idx = np.flatnonzero(stable)
    As, Bs, Cs, Ds = A[idx], B[idx], C[idx], D[idx]
    horizon = min(MAX_HORIZON, max(GRIDS[-1][1], TAU_COVER / max(1e-9, -slow[idx].max())))
    t, y = _simulate(As, Bs, Cs, Ds, horizon)
    qm, link, um = y[:, :, 0, 0], y[:, :, 1, 0], y[:, :, 2, 0]
    lq = y[:, :, 0, 1]
    lkl = y[:, :, 1, 1]
    # exact ramp error C A^-2 B R0 (e = r - qm), and the DC gain -C A^-1 B
    x1 = np.linalg.solve(As, Bs[:, :, :1])
    x2 = np.linalg.solve(As, x1)
    ramp = np.abs((Cs[:, :1] @ x2)[:, 0, 0]) * ramp_speed
    peak_m = np.abs(lq).max(axis=1)
    out["overshoot"] = np.maximum(qm.max(axis=1) - 1.0, 0.0)
    out["rise_time"] = _crossing(t, qm, 0.9) - _crossing(t, qm, 0.1)
    out["link_overshoot"] = np.maximum(link.max(axis=1) - 1.0, 0.0)
    out["peak_torque_unit"] = np.abs(um).max(axis=1)
    out["ramp_error_unit"] = ramp
    out["load_peak_motor"] = peak_m
    out["load_peak_link"] = np.abs(lkl).max(axis=1)
    out["load_recovery"] = _last_above(t, lq, RECOVERY_BAND * peak_m)
    mg = loop_margin_set(tuple(ps.params[i] for i in idx), ps.kt[idx], Kv, Kp, blocks)
    for k in ("velocity_pm", "velocity_gm_db", "position_pm", "position_gm_db"):
        out[k] = getattr(mg, k)
    out["noise_position"], out["noise_velocity"] = mg.noise_position, mg.noise_velocity
    full = {}
    for k, v in out.items():
        a = inf.copy() if "_pm" not in k and "_gm" not in k else -inf
        a[idx] = v
        full[k] = a
    return WorstCase(
        ps.labels, stable, slow, extra={"horizon": float(t[-1]), "points": int(t.size)}, **full
    )
