"""The scheduled nested loop as an affine LPV system in ``p = 1/Jl``, and its certificate.

:func:`scheduled_loop` writes the nested loop of
:func:`flexjoint.analysis.loops.nested_loop` (velocity loop inside the position
loop, the position loop closed on the motor angle) with

* the velocity plant (4.3) affine in ``p``
  (:func:`~flexjoint.schedule.standard_form.motorlink_affine`, states
  ``[qm/Kr - q, qm', q']``) and the motor angle ``qm`` as a fourth state;
* a load torque ``tau_l`` on the link, ``Jl q'' = ... + tau_l``: its input
  column ``[0, 0, p, 0]`` is affine in ``p`` too;
* the scheduled velocity controller, the standard form (6.6) with matrices
  affine in ``p`` (:meth:`~flexjoint.schedule.standard_form.StandardForm.affine_controller`);
* the one fixed position controller.

The interconnection is :func:`flexjoint.simulate.loop.interconnect` (the one
the saturated simulation uses), cut open at the motor torque ``um``: inputs
``[r, tau_l, um]``, outputs ``[um_cmd = Kt u_c, qm, qm', Kr q]``. ``Kr q`` is
the link angle in motor units, so a unit motor step reads as a unit link step.
The affine pieces come from :func:`flexjoint.schedule.lpv.from_frozen` (two
vertices and an affinity check at a third ``p``).

The gain table ``K(Jl)`` is affine in ``p`` only with two points (or points on
one line in ``p``). With more (the study's three poses) the affine form uses the
chord through the table's ends, exact at ``Jl,min`` and ``Jl,max``; its largest
relative departure from the table is reported (:attr:`ScheduledLoop.gain_departure`).

:func:`certify_schedule` runs the certificates of :mod:`.certificate` on it.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import numpy as np

from ..analysis.loops import LoopBlocks
from ..errors import InputError
from ..models import MotorLinkParams
from ..simulate.loop import LoopMatrices, interconnect, quad
from .certificate import (
    GainCurve,
    RateResult,
    StabilityCertificate,
    l2_gain_curve,
    max_certified_rate,
    quadratic_stability,
)
from .lpv import AffineLPV, from_frozen
from .standard_form import AffineController, StandardForm, motorlink_affine

__all__ = [
    "CURVE_FRACTIONS",
    "RATE_GRID",
    "ScheduleCertificate",
    "ScheduledLoop",
    "certify_schedule",
    "demo_schedule",
    "scheduled_loop",
]

#: Rates of the L2-gain curve of :func:`certify_schedule`, as fractions of the
#: certified rate (0: frozen ``p`` with one affine ``P(p)``).
CURVE_FRACTIONS = (0.0, 0.25, 0.5, 1.0)
#: The default design's schedule as ``design_schedule(None)`` prints it (for
#: :func:`demo_schedule`): the gain table at the study's three poses, the fixed
#: roots of the standard form, the position controller (Kc included).
_DEMO_GAINS = (20857.268835454208, 20857.291917900904, 20857.402633628528)
_DEMO_FORM = ((-0.6894384859684038,), (-800.0, -0.2439, 0.0))
_DEMO_POSITION = (
    22496.46889309233,
    (-28.008885837643124, -771.5339167751503),
    (-150.81882501625523 - 158.62430904298515j, -150.81882501625523 + 158.62430904298515j,
     -777.084412645389),
)  # fmt: skip
#: ``p`` points of the rate LMIs: with multi-convexity at the two vertices alone
#: Clarabel fails (NumericalError at every tolerance) on the 12-state loop of the
#: default design; 17 points with a bounded curvature are solved (re-checked on
#: 64 x 17 points).
RATE_GRID = 17
_PLANT_STATES = ("delta", "qm_dot", "q_dot", "qm")


def demo_schedule(
    jl: tuple[float, ...] | None = None, gains: tuple[float, ...] | None = None
) -> Any:
    """A stand-in for ``design_schedule(None)`` built from its printed numbers (no design run).

    Parameters
    ----------
    jl, gains : tuple of float, optional
        The gain table (default: the two ends of the study's range with the
        design's end gains, a table affine in ``p``).

    Returns
    -------
    ScheduledDesign
        With the default config, the standard form and the position controller;
        ``points`` is empty.

    Examples
    --------
    >>> s = demo_schedule()
    >>> s.settings.range == (122.082355609927, 1647.77302847327), s.nested_at(500.0).stable
    (True, True)
    """
    from ..design.config import default_config
    from ..zpk import Zpk
    from .design import JL_STUDY, ScheduledDesign, ScheduleSettings

    if jl is None:
        jl, gains = (JL_STUDY[0], JL_STUDY[-1]), (_DEMO_GAINS[0], _DEMO_GAINS[-1])
    elif gains is None:
        raise InputError("gains", "give the gains with the inertias")
    form = StandardForm(*_DEMO_FORM, tuple(jl), tuple(gains))
    K = Zpk(_DEMO_POSITION[0], list(_DEMO_POSITION[1]), list(_DEMO_POSITION[2]))
    return ScheduledDesign(
        default_config(), ScheduleSettings(grid=tuple(jl)), (), form, SimpleNamespace(controller=K)
    )


def _affine_form(form: StandardForm) -> tuple[StandardForm, float]:
    """The form with its gain table reduced to the chord through its ends, and the
    largest relative departure of that chord from the table at the grid points."""
    if form.interpolation != "linear-inv" and len(form.jl) > 1:
        raise InputError(
            "interpolation", "the affine loop needs 'linear-inv' (K linear in p = 1/Jl)"
        )
    if len(form.jl) <= 2:
        return form, 0.0
    ends = dataclasses.replace(
        form, jl=(form.jl[0], form.jl[-1]), gains=(form.gains[0], form.gains[-1])
    )
    g = np.asarray(form.gains)
    dev = float(np.max(np.abs(np.asarray(ends.gain(np.asarray(form.jl))) - g) / g))
    return ends, dev


@dataclass(frozen=True)
class ScheduledLoop:
    """The scheduled nested loop, affine in ``p = 1/Jl``, cut open at the motor torque.

    Attributes
    ----------
    open : AffineLPV
        Inputs ``[r, tau_l, um]`` (rad, N m, N m), outputs
        ``[um_cmd, qm, qm', Kr q]`` (N m, rad, rad/s, rad); states
        ``[delta, qm', q', qm, x_position, x_velocity]``.
    params : MotorLinkParams
        The joint (all but ``Jl``).
    blocks : LoopBlocks
    jl_range : (float, float)
        ``(Jl_min, Jl_max)``; ``p`` runs over ``[1/Jl_max, 1/Jl_min]``.
    form : StandardForm
        The form the affine controller realises (two points when the table had more).
    gain_departure : float
        Largest relative departure of that form's ``K`` from the design's table
        at the table's points (0 when the table is affine in ``p``).
    controller : AffineController
        The affine velocity controller.
    """

    open: AffineLPV
    params: MotorLinkParams
    blocks: LoopBlocks
    jl_range: tuple[float, float]
    form: StandardForm
    gain_departure: float
    controller: AffineController

    @property
    def nstates(self) -> int:
        """Number of closed-loop states."""
        return self.open.nstates

    @property
    def p_range(self) -> tuple[float, float]:
        """``(p_lo, p_hi) = (1/Jl_max, 1/Jl_min)``."""
        return self.open.p_lo, self.open.p_hi

    def closed(self) -> AffineLPV:
        """The linear loop ``um = um_cmd``: inputs ``[r, tau_l]``, outputs
        ``[qm, qm', Kr q, um]``.

        Returns
        -------
        AffineLPV

        Examples
        --------
        >>> cl = scheduled_loop(demo_schedule()).closed()
        >>> cl.ninputs, cl.noutputs, cl.nstates
        (2, 4, 12)
        """
        o = self.open
        bu = o.B0[:, 2:3]
        if np.any(o.B1[:, 2]) or np.any(o.D0[:, 2]) or np.any(o.D1[:, 2]):
            raise InputError("open", "the torque input must enter through a constant column")
        U0, U1, V0, V1 = o.C0[:1], o.C1[:1], o.D0[:1, :2], o.D1[:1, :2]
        C0 = np.vstack([o.C0[1:], U0])
        C1 = np.vstack([o.C1[1:], U1])
        D0 = np.vstack([o.D0[1:, :2], V0])
        D1 = np.vstack([o.D1[1:, :2], V1])
        return AffineLPV(
            o.A0 + bu @ U0, o.A1 + bu @ U1, o.B0[:, :2] + bu @ V0, o.B1[:, :2] + bu @ V1,
            C0, C1, D0, D1, o.p_lo, o.p_hi, state_names=o.state_names,
        )  # fmt: skip

    def channel(self, name: str) -> AffineLPV:
        """One channel of the linear loop.

        Parameters
        ----------
        name : {"reference", "load"}
            ``"reference"``: ``r -> [qm, Kr q]`` (motor angle and link angle in
            motor units); ``"load"``: ``tau_l -> Kr q``, the link deviation (r = 0)
            in motor units per N m on the link.

        Returns
        -------
        AffineLPV

        Examples
        --------
        >>> load = scheduled_loop(demo_schedule()).channel("load")
        >>> A, B, C, D = load.at(1.0 / 500.0)
        >>> float(B[2, 0]) == 1.0 / 500.0  # Jl q'' = ... + tau_l
        True
        """
        cl = self.closed()
        if name == "reference":
            i, rows = 0, [0, 2]
        elif name == "load":
            i, rows = 1, [2]
        else:
            raise InputError("channel", f"must be 'reference' or 'load', got {name!r}")
        return AffineLPV(
            cl.A0, cl.A1, cl.B0[:, i : i + 1], cl.B1[:, i : i + 1], cl.C0[rows], cl.C1[rows],
            cl.D0[rows, i : i + 1], cl.D1[rows, i : i + 1], cl.p_lo, cl.p_hi,
            state_names=cl.state_names,
        )  # fmt: skip

    def matrices_at(self, p: float) -> LoopMatrices:
        """The cut-open loop at ``p`` as :class:`flexjoint.simulate.loop.LoopMatrices`
        (``w = [r, tau_l]``, ``y = [qm, qm', Kr q]``).

        Parameters
        ----------
        p : float
            ``1/Jl`` [1/(kg m^2)].

        Returns
        -------
        LoopMatrices

        Examples
        --------
        >>> lm = scheduled_loop(demo_schedule()).matrices_at(1.0 / 500.0)
        >>> lm.Ax.shape, lm.n_plant
        ((12, 12), 4)
        """
        A, B, C, D = self.open.at(p)
        return LoopMatrices(Ax=A, Bw=B[:, :2], bu=B[:, 2], U=C[0], V=D[0, :2], Cy=C[1:], n_plant=4)


def _plant_at(params: MotorLinkParams, p: float) -> SimpleNamespace:
    """The 4-state plant ``[delta, qm', q', qm]`` at ``p``, inputs ``[um, tau_l]``,
    outputs ``[qm, qm', q]`` (the layout :func:`~flexjoint.simulate.loop.interconnect` reads)."""
    A0, A1, B, _ = motorlink_affine(params)
    A = np.zeros((4, 4))
    A[:3, :3] = A0 + p * A1
    A[3, 1] = 1.0  # qm' = qm_dot
    Bm = np.zeros((4, 2))
    Bm[:3, 0] = B[:, 0]
    Bm[2, 1] = p  # Jl q'' = ... + tau_l
    C = np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 1.0, 0.0, 0.0], [-1.0, 0.0, 0.0, 1.0 / params.Kr]])
    return SimpleNamespace(A=A, B=Bm, C=C)


def scheduled_loop(sched: Any) -> ScheduledLoop:
    """The nested loop of a :class:`~flexjoint.schedule.design.ScheduledDesign`, affine in ``p``.

    Parameters
    ----------
    sched : ScheduledDesign
        Read: ``config.params``, ``config.blocks``, ``settings.range``, ``form``
        (``"linear-inv"``) and ``position.controller`` (a :class:`~flexjoint.zpk.Zpk`).

    Returns
    -------
    ScheduledLoop

    Raises
    ------
    InputError
        The form is not ``"linear-inv"``, or the loop is not affine in ``p``.

    Examples
    --------
    >>> loop = scheduled_loop(demo_schedule())
    >>> loop.nstates, loop.open.state_names[:4]
    (12, ('delta', 'qm_dot', 'q_dot', 'qm'))
    """
    params, blocks = sched.config.params, sched.config.blocks
    if params is None:
        raise InputError("plant", "the scheduled loop needs the physical joint parameters")
    lo, hi = (float(x) for x in sched.settings.range)
    form, dev = _affine_form(sched.form)
    Kaff = form.affine_controller(params)
    Kp = quad(sched.position.controller.to_ss())
    nkp, nkv = Kp[0].shape[0], Kaff.A0.shape[0]

    def frozen(p: float) -> SimpleNamespace:
        Kv = (
            Kaff.A0 + p * Kaff.A1,
            (Kaff.B0 + p * Kaff.B1)[:, 0],
            (Kaff.C0 + p * Kaff.C1)[0],
            float(Kaff.D),
        )
        lp = interconnect(_plant_at(params, p), Kp, Kv, blocks)
        Cy = lp.Cy.copy()
        Cy[2] *= params.Kr
        C = np.vstack([lp.U, Cy])
        D = np.zeros((4, 3))
        D[0, :2] = lp.V
        return SimpleNamespace(A=lp.Ax, B=np.column_stack([lp.Bw, lp.bu]), C=C, D=D)

    names = (
        _PLANT_STATES + tuple(f"xp{i}" for i in range(nkp)) + tuple(f"xv{i}" for i in range(nkv))
    )
    lpv = from_frozen(frozen, 1.0 / hi, 1.0 / lo, state_names=names)
    return ScheduledLoop(lpv, params, blocks, (lo, hi), form, dev, Kaff)


@dataclass(frozen=True)
class ScheduleCertificate:
    """The moving-inertia certificate of a scheduled loop.

    Attributes
    ----------
    jl_range : (float, float)
        ``(Jl_min, Jl_max)`` [kg m^2].
    p_range : (float, float)
        ``(1/Jl_max, 1/Jl_min)``.
    common : StabilityCertificate
        The common quadratic Lyapunov function (stability for any rate).
    rate : RateResult or None
        The largest certified ``|p'|`` (None when ``common`` holds).
    any_rate : bool
    p_rate : float
        Certified ``|p'|`` [1/(kg m^2 s)] (``inf``: any rate).
    inertia_rate : float
        Certified ``|dJl/dt| = |p'| Jl_min^2`` [kg m^2/s]: ``|dJl/dt| = |p'| Jl^2``,
        so the bound at ``Jl_min`` (the conservative end) keeps ``|p'|`` within the
        certified rate everywhere in the range.
    gains : GainCurve or None
        Certified L2-gain bounds of ``tau_l -> Kr q`` [rad per N m] against the rate,
        with the frozen H-infinity norms (a lower bound).
    gain_departure : float
        :attr:`ScheduledLoop.gain_departure` of the certified loop.
    nstates : int
    seconds : dict
        Wall-clock time of each stage [s].
    """

    jl_range: tuple[float, float]
    p_range: tuple[float, float]
    common: StabilityCertificate
    rate: RateResult | None
    any_rate: bool
    p_rate: float
    inertia_rate: float
    gains: GainCurve | None
    gain_departure: float
    nstates: int
    seconds: dict[str, float]

    @property
    def certified(self) -> bool:
        """Some rate (or any rate) is certified."""
        return self.p_rate > 0

    def summary(self) -> list[str]:
        """Report lines.

        Returns
        -------
        list of str
        """
        lo, hi = self.jl_range
        out = [
            f"scheduled loop, {self.nstates} states, affine in p = 1/Jl over "
            f"Jl in [{lo:.6g}, {hi:.6g}] kg m^2 (13.5x range: {hi / lo:.4g}); gain "
            f"table as the chord in p, departure {self.gain_departure:.2e} relative",
            self.common.summary(),
        ]
        if self.common.recheck is not None:
            out.append("  " + self.common.recheck.summary())
        if self.any_rate:
            out.append("stable for ANY rate of variation of Jl (common quadratic P)")
        elif self.rate is not None:
            out.append(self.rate.summary())
            c = self.rate.certificate
            if c.recheck is not None:
                out.append("  " + c.recheck.summary())
            out.append(
                f"certified |p'| <= {self.p_rate:.4g} 1/(kg m^2 s), i.e. |dJl/dt| <= "
                f"{self.inertia_rate:.4g} kg m^2/s (|p'| Jl^2 at Jl,min = {lo:.6g}, the "
                "conservative end)"
            )
        if self.gains is not None:
            g = self.gains
            for r, gam, c, b in zip(g.rates, g.gammas, g.certificates, g.borrowed, strict=True):
                dj = r * lo**2
                tag = " (from a larger rate)" if b else ""
                state = f"<= {gam:.5g}{tag}" if np.isfinite(gam) else "not certified"
                chk = f"; {c.recheck.summary()}" if c.recheck is not None else ""
                out.append(
                    f"  L2 gain tau_l -> Kr q at |dJl/dt| <= {dj:.4g} kg m^2/s: {state} rad/(N m)"
                    f"{chk}"
                )
            out.append(
                f"  frozen H-inf norms of tau_l -> Kr q: {g.frozen_hinf.min():.5g} .. "
                f"{g.frozen_max:.5g} rad/(N m) (lower bound of every L2 gain)"
            )
        out.append("times: " + ", ".join(f"{k} {v:.2f} s" for k, v in self.seconds.items()))
        return out


def certify_schedule(
    sched: Any,
    *,
    rate_max: float | None = None,
    curve: tuple[float, ...] = CURVE_FRACTIONS,
    grid: int = RATE_GRID,
    rtol: float = 0.1,
    loop: ScheduledLoop | None = None,
    start: float | None = None,
) -> ScheduleCertificate:
    """The moving-inertia certificate of a scheduled design.

    1. a common quadratic Lyapunov function at the vertices of the closed loop
       (:func:`~flexjoint.schedule.certificate.quadratic_stability`): stability
       for any ``Jl(t)`` in the range;
    2. otherwise the largest certified ``|p'|``
       (:func:`~flexjoint.schedule.certificate.max_certified_rate`), also as
       ``|dJl/dt|`` (``|p'| Jl_min^2``);
    3. the L2 gain of ``tau_l -> Kr q`` at ``curve`` fractions of the certified
       rate (:func:`~flexjoint.schedule.certificate.l2_gain_curve`) and the frozen
       H-infinity norms.

    Every certificate is re-checked in numpy (:mod:`.recheck`).

    Parameters
    ----------
    sched : ScheduledDesign
    rate_max : float, optional
        Upper end of the rate bisection, in ``|p'|`` units (default of
        :func:`~flexjoint.schedule.certificate.max_certified_rate`).
    curve : tuple of float
        Fractions of the certified rate for the gain curve (with ``any rate``:
        the common-``P`` gain only); empty: no gain curve.
    grid : int
        ``p`` points of the rate LMIs (:func:`~flexjoint.schedule.certificate.rate_certificate`;
        0: vertices with multi-convexity, infeasible or unsolvable on this loop).
    rtol : float
        Relative width of the final rate bracket.
    loop : ScheduledLoop, optional
        The affine loop if already built (:func:`scheduled_loop`).
    start : float, optional
        A first guess of the certified ``|p'|``: the search ladders from it
        (factor 4) and then bisects, in fewer LMI solves than bisecting the
        whole default bracket (:func:`~flexjoint.schedule.certificate.max_certified_rate`).

    Returns
    -------
    ScheduleCertificate

    Examples
    --------
    The rate bisection takes ~80 s on the default design (11 LMI solves):

    >>> cert = certify_schedule(demo_schedule())  # doctest: +SKIP
    >>> cert.any_rate, round(cert.p_rate, 5), round(cert.inertia_rate, 1)  # doctest: +SKIP
    (False, 0.00106, 15.9)
    """
    sec: dict[str, float] = {}
    t0 = time.perf_counter()
    loop = scheduled_loop(sched) if loop is None else loop
    cl = loop.closed()
    stab = AffineLPV.autonomous(cl.A0, cl.A1, cl.p_lo, cl.p_hi, state_names=cl.state_names)
    sec["loop"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    common = quadratic_stability(stab)
    sec["common P"] = time.perf_counter() - t0
    rate = None
    lo = loop.jl_range[0]
    if common.certified:
        p_rate = float("inf")
    else:
        t0 = time.perf_counter()
        rate = max_certified_rate(stab, rate_max=rate_max, rtol=rtol, grid=grid, start=start)
        sec["rate bisection"] = time.perf_counter() - t0
        p_rate = rate.rate
    gains = None
    if curve:
        t0 = time.perf_counter()
        rates = [float("inf")] if np.isinf(p_rate) else [f * p_rate for f in curve]
        if p_rate > 0:
            gains = l2_gain_curve(loop.channel("load"), rates)
        sec["L2 gain curve"] = time.perf_counter() - t0
    return ScheduleCertificate(
        jl_range=loop.jl_range,
        p_range=loop.p_range,
        common=common,
        rate=rate,
        any_rate=bool(common.certified),
        p_rate=p_rate,
        inertia_rate=p_rate * lo**2,
        gains=gains,
        gain_departure=loop.gain_departure,
        nstates=loop.nstates,
        seconds=sec,
    )
