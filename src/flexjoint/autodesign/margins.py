"""Loop margins and noise gains of a nested controller over many plants at once.

For every plant of a :class:`~flexjoint.autodesign.evaluate.PlantSet` the
motor-speed response ``Gw(jw)`` (torque to ``qm'``, the 4-state model
(4.1)-(4.2)) is computed on a log frequency grid by batched solves, and with
the controllers' responses ``Kv(jw)``, ``Kp(jw)`` and the static blocks of
:func:`flexjoint.simulate.loop.interconnect` (``e_p = r - qm``, ``e_v = Gr
Kp e_p - Gs Gf qm'``, ``um = Kt Kv e_v``):

* velocity loop (position loop open): ``L_v = Kt Kv Gs Gf Gw``;
* position loop (velocity loop closed, broken at ``qm``): ``L_p = L_pu / (1 +
  L_v)`` with ``L_pu = Kt Kv Gr Kp Gw / (jw)``;
* noise gains: with ``D = 1 + L_v + L_pu``, the torque per unit noise on the
  motor-angle measurement ``|um / n_q| = |Kt Kv Gr Kp / D|`` (N m/rad) and on
  the motor-speed measurement ``|um / n_w| = |Kt Kv Gs Gf / D|`` (N m s/rad);
  their peaks over frequency are the noise-sensitivity metrics (``K S`` at the
  torque).

Margins (per plant, the distance of the loop to the critical point): the phase
margin is ``min (180 deg - |arg L|)`` over every gain crossover ``|L| = 1`` and
the gain margin ``min |20 log10 |L||`` over every phase crossover (``Im L = 0``,
``Re L < 0``), so a loop that is only conditionally stable is judged by its
nearest crossing in either direction; both are ``inf`` without a crossing.
Crossings are interpolated between grid points (``log |L|`` and the phase linear
between them).
Closed-loop stability is checked separately (from the state-space closed loop).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from ..analysis.loops import LoopBlocks
from ..models.motorlink import motorlink_matrices

__all__ = ["FREQUENCIES", "LoopMarginSet", "crossing_margins", "loop_margin_set"]

#: Frequency grid [rad/s]: 1e-3 to 1e5, 120 points per decade.
FREQUENCIES = np.logspace(-3.0, 5.0, 961)


@dataclass(frozen=True)
class LoopMarginSet:
    """Per-plant margins [deg, dB] and noise peaks (arrays over the plant set).

    Parameters
    ----------
    velocity_pm, velocity_gm_db, position_pm, position_gm_db : numpy.ndarray
        Phase margins [deg] and gain margins [dB] of the two loops.
    noise_position, noise_velocity : numpy.ndarray
        ``max_w |um / n_q|`` [N m/rad] and ``max_w |um / n_w|`` [N m s/rad].
    """

    velocity_pm: np.ndarray
    velocity_gm_db: np.ndarray
    position_pm: np.ndarray
    position_gm_db: np.ndarray
    noise_position: np.ndarray
    noise_velocity: np.ndarray


def _frac(f0: np.ndarray, f1: np.ndarray) -> np.ndarray:
    """Where between two grid points a sampled function crosses zero (linear)."""
    den = np.where(f1 != f0, f1 - f0, 1.0)
    return np.clip(np.where(f1 != f0, (0.0 - f0) / den, 0.0), 0.0, 1.0)


def crossing_margins(L: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Phase margins [deg] and gain margins [dB] of loops sampled on a grid (module
    docstring).

    Parameters
    ----------
    L : numpy.ndarray
        ``(N, W)`` complex responses on an increasing frequency grid.

    Returns
    -------
    pm, gm_db : numpy.ndarray
        ``(N,)`` each (``inf`` without a crossing).

    Examples
    --------
    >>> w = np.logspace(-2, 2, 2001)
    >>> s = 1j * w
    >>> pm, gm = crossing_margins((1.0 / (s * (s + 1.0)))[None, :])
    >>> round(float(pm[0]), 2), float(gm[0])  # loop_margins gives 51.83 deg
    (51.83, inf)
    >>> pm, gm = crossing_margins((4.0 / (s + 1.0) ** 3)[None, :])
    >>> round(float(gm[0]), 2)  # 8 / 4: 20 log10 2 = 6.02 dB
    6.02
    """
    N, W = L.shape
    pm = np.full(N, np.inf)
    gm = np.full(N, np.inf)
    g = np.log(np.maximum(np.abs(L), 1e-300))
    ii, kk = np.nonzero(np.sign(g[:, :-1]) * np.sign(g[:, 1:]) < 0)
    if ii.size:
        f = _frac(g[ii, kk], g[ii, kk + 1])
        # the phase interpolated between the grid points (the step is below 180 deg)
        ph = np.angle(L[ii, kk]) + f * np.angle(L[ii, kk + 1] / L[ii, kk])
        ph = np.angle(np.exp(1j * ph))
        np.minimum.at(pm, ii, 180.0 - np.degrees(np.abs(ph)))
    im = L.imag
    ii, kk = np.nonzero(np.sign(im[:, :-1]) * np.sign(im[:, 1:]) < 0)
    if ii.size:
        f = _frac(im[ii, kk], im[ii, kk + 1])
        Lc = L[ii, kk] + f * (L[ii, kk + 1] - L[ii, kk])
        neg = Lc.real < 0
        db = np.abs(20.0 * np.log10(np.maximum(np.abs(Lc[neg]), 1e-300)))
        np.minimum.at(gm, ii[neg], db)
    return pm, gm


def loop_margin_set(
    params: tuple,
    kt: np.ndarray,
    Kv: control.LTI,
    Kp: control.LTI,
    blocks: LoopBlocks,
    w: np.ndarray = FREQUENCIES,
) -> LoopMarginSet:
    """Margins and noise peaks of the nested loop at every plant (module docstring).

    Parameters
    ----------
    params : tuple of MotorLinkParams
        The plants.
    kt : numpy.ndarray
        Actuator gain of each plant.
    Kv, Kp : control.LTI
        Velocity and position controllers (``Kc`` included).
    blocks : LoopBlocks
        Static ``Gs``, ``Gf``, ``Gr`` (``Kt`` comes from ``kt``).
    w : numpy.ndarray
        Frequency grid [rad/s].

    Returns
    -------
    LoopMarginSet

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> p = load_parameter_set("comau_axis1")
    >>> m = loop_margin_set((p,), np.array([1.0]), control.tf([0.5, 5.0], [1.0, 0.0]),
    ...                     control.tf([20.0], [1.0]), LoopBlocks(Kt=1.0))
    >>> bool(m.velocity_pm[0] > 0), bool(m.noise_position[0] >= 0.5 * 20)  # Kv(inf) Kp
    (True, True)
    """
    s = 1j * np.asarray(w, float)
    kv = np.asarray(control.frequency_response(Kv, w).complex).reshape(-1)
    kp = np.asarray(control.frequency_response(Kp, w).complex).reshape(-1)
    gw = np.empty((len(params), s.size), complex)
    eye = np.eye(4)
    for i, p in enumerate(params):
        A, b = motorlink_matrices(p)
        M = s[:, None, None] * eye - A  # (W, 4, 4)
        x = np.linalg.solve(M, np.broadcast_to(b[:, :1], (s.size, 4, 1)))
        gw[i] = x[:, 1, 0]
    gf, gr = blocks.Gs * blocks.Gf, blocks.Gr
    ktv = np.asarray(kt, float)[:, None] * kv[None, :]
    Lv = ktv * gf * gw
    Lpu = ktv * gr * kp[None, :] * gw / s[None, :]
    D = 1.0 + Lv + Lpu
    vpm, vgm = crossing_margins(Lv)
    ppm, pgm = crossing_margins(Lpu / (1.0 + Lv))
    nq = np.abs(ktv * gr * kp[None, :] / D).max(axis=1)
    nw = np.abs(ktv * gf / D).max(axis=1)
    return LoopMarginSet(vpm, vgm, ppm, pgm, nq, nw)
