"""An H-infinity controller for the four-mass benchmark, designed with
flexjoint's own synthesis (:func:`flexjoint.synthesis.hinfsyn`).

Method: H-infinity loop shaping (McFarlane–Glover), with the benchmark's own
PID as the loop shape.

1. *Shaping.*  ``W1 = c (KP + KI/(s + eps) + KD s/(tau s + 1))`` is the
   continuous twin of the package's example PID (``KP = 12, KI = 30,
   KD = 1.2``; ``tau = 0.72 ms`` is the derivative filter pole ``z = FF = 0.5``
   at ``Ts = 0.5 ms``).  That PID is a collocated, damping controller that
   already meets every requirement, so it is a sound loop shape.
2. *Shaped plant.*  ``Gs = Pade(tau_d) G_qm W1``: ``G_qm`` is the linear
   model ``u -> qm`` (:func:`flexjoint.models.fourmass_linear`), ``Pade`` a
   Padé approximation of the loop delay plus half a sample of the zero-order
   hold (0.5 + 0.25 ms).
3. *Robust stabilisation.*  ``K_inf`` minimises the four-block norm
   ``|| [K_inf; I] (I - Gs K_inf)^-1 [Gs, I] ||_inf`` (input disturbance and
   output noise to control and output), posed as a generalised plant
   (inputs ``[w1, w2, u]``, outputs ``[u, y, y]`` with
   ``y = Gs (u + w1) + w2``) and solved with :func:`hinfsyn` (``"central"``,
   every result verified).  The controller is ``W1 K_inf``: it keeps the
   PID's shape where that is good and corrects it near crossover.
   Optionally (``tool_weight > 0``, :func:`tool_loop_shaping_plant`) the
   problem also sees the benchmark's regulator task: the tool disturbance
   as a third input and the tool position, weighted, as a third output
   (the benchmark record uses it, :mod:`.record`).
4. *Discretisation.*  Tustin at 2 kHz (``Ts = 0.5 ms``), no order reduction
   (14 states at the defaults).

Design model (the two tuning constants that matter, with why):

* ``k1_factor = 0.4``: the gear stiffness of the design model, between
  ``k1_low = k1/6`` (small deflections: settling, noise) and ``k1`` (large
  disturbances).  Designs at ``k1`` or ``k1_low`` destabilise the other.
* ``damping_factor = 50``: the internal dampings ``d1..d3`` of the design
  model are multiplied by 50.  The central controller places poles on the
  lightly damped anti-resonance zeros of ``u -> qm``; at the true damping
  these near-cancellations break under the model-set variations (with factor
  1, 9 of the 23 benchmark loops had a slightly unstable mode near 36 rad/s).
  With a well-damped design model, the controller's poles there are damped
  and every loop of the benchmark is stable.  Totals found: factor 20
  gives 168.68, 30 gives 156.59, 50 gives 154.28; at 80 a controller pole
  moves beyond the Nyquist frequency, so 50 is the default.
* ``gain = 1.35``: the PID shape scaled by 1.35 (totals at factor 50: gain
  1.0 -> 154.28, 1.2 -> 150.29, 1.35 -> 149.03, 1.5 -> 149.34; at 1.6 with
  factor 20, set 2 missed its 4 s settling time).  ``k1_factor`` 0.5 instead
  of 0.4 changes the total by 0.1.

With these defaults the benchmark gives (``run_benchmark``, seed 0):
K nominal 66.92, set 1 83.55, set 2 84.44, total 149.03, against 184.76 for
the example PID; every requirement is met.

Sign convention: the returned discrete controller maps ``e = r - qm`` to the
torque ``u`` (:mod:`.controllers`), i.e. it is ``-W1 K_inf``.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from ..discrete.discretise import DiscretisationWarning, discretize, nyquist_ratio
from ..errors import InputError, check_positive, check_range
from ..models import fourmass_linear, load_parameter_set
from ..synthesis import GeneralizedPlant, hinfsyn
from .scenario import SAMPLE_TIME

__all__ = [
    "DEFAULTS",
    "BenchmarkDesign",
    "design_benchmark_controller",
    "loop_shaping_plant",
    "shaping_weight",
    "tool_loop_shaping_plant",
]

#: Tuning constants of :func:`design_benchmark_controller` (module docstring).
DEFAULTS: dict[str, float] = {
    "gain": 1.35,  # c: scale of the PID shaping weight
    "k1_factor": 0.4,  # design stiffness k1_factor * k1
    "damping_factor": 50.0,  # d1..d3 multiplier of the design model
    "delay": 0.75e-3,  # loop delay 0.5 ms + half a ZOH sample 0.25 ms [s]
    "integrator_pole": 1e-3,  # W1's integrator at -eps [rad/s]
    "relax": 1.05,  # central controller built at relax * gamma_opt
}
#: The example PID's gains (docs/robot-benchmark.md#pid-reference) and its derivative filter time
#: constant -1/(ln(FF)/Ts) with FF = 0.5, Ts = 0.5 ms.
PID_GAINS = {"KP": 12.0, "KI": 30.0, "KD": 1.2, "tau": -SAMPLE_TIME / np.log(0.5)}


def shaping_weight(
    gain: float = 1.0,
    integrator_pole: float = 1e-3,
    pid_scale: tuple[float, float, float] = (1.0, 1.0, 1.0),
) -> control.StateSpace:
    """The loop-shaping weight ``W1 = c (KP + KI/(s + eps) + KD s/(tau s + 1))``.

    The continuous twin of the example PID (:data:`PID_GAINS`), each of
    ``KP, KI, KD`` optionally scaled by ``pid_scale``.

    Parameters
    ----------
    gain : float
        Scale ``c`` of the PID shape, > 0 (the design uses 1.35).
    integrator_pole : float
        ``eps`` [rad/s], > 0: the integrator moved slightly into the left
        half plane so that the shaped plant has no pole on the axis.
    pid_scale : tuple of float
        Factors (> 0) on ``KP``, ``KI``, ``KD`` (default: the example PID's shape).

    Returns
    -------
    control.StateSpace
        Two-state continuous SISO weight [rad -> N m].

    Examples
    --------
    >>> W1 = shaping_weight()
    >>> W1.nstates, round(float(abs(W1(1j * 1e7))))  # KP + KD/tau at high frequency
    (2, 1676)
    """
    c = check_positive("gain", gain)
    eps = check_positive("integrator_pole", integrator_pole)
    if len(pid_scale) != 3:
        raise InputError("pid_scale", f"must be 3 factors (KP, KI, KD), got {len(pid_scale)}")
    fp, fi, fd = (check_positive(f"pid_scale[{i}]", v) for i, v in enumerate(pid_scale))
    g = PID_GAINS
    W = (
        control.tf([fp * g["KP"]], [1.0])
        + control.tf([fi * g["KI"]], [1.0, eps])
        + control.tf([fd * g["KD"], 0.0], [g["tau"], 1.0])
    )
    return control.ss(c * W)


def loop_shaping_plant(Gs: control.StateSpace) -> GeneralizedPlant:
    """Generalised plant of the four-block (normalised coprime factor) problem
    for a SISO shaped plant ``Gs``: inputs ``[w1, w2, u]``, outputs
    ``[u, y, y]``, ``y = Gs (u + w1) + w2``.

    Parameters
    ----------
    Gs : control.StateSpace
        Continuous SISO shaped plant ``Pade G_qm W1`` (:func:`shaping_weight`).

    Returns
    -------
    GeneralizedPlant
        Two exogenous inputs ``[w1, w2]``, two performance outputs
        ``[u, y]``, one measurement and one control; the same states as
        ``Gs``.

    Raises
    ------
    InputError
        If ``Gs`` is not a SISO :class:`control.StateSpace`.

    Examples
    --------
    >>> P = loop_shaping_plant(control.ss(control.tf([1.0], [1.0, 1.0])))
    >>> P.nw, P.nz, P.nstates
    (2, 2, 1)
    """
    if not isinstance(Gs, control.StateSpace) or Gs.ninputs != 1 or Gs.noutputs != 1:
        raise InputError("Gs", "must be a SISO control.StateSpace")
    A, B, C, D = Gs.A, Gs.B, Gs.C, float(Gs.D[0, 0])
    n = A.shape[0]
    Bp = np.hstack([B, np.zeros((n, 1)), B])
    Cp = np.vstack([np.zeros((1, n)), C, C])
    Dp = np.array([[0.0, 0.0, 1.0], [D, 1.0, D], [D, 1.0, D]])
    return GeneralizedPlant.from_ss(control.ss(A, Bp, Cp, Dp), nmeas=1, ncon=1, z_names=("u", "y"))


def tool_loop_shaping_plant(
    W1: control.StateSpace,
    G: control.StateSpace,
    delay: control.StateSpace,
    tool_weight: float,
) -> GeneralizedPlant:
    """The four-block plant of :func:`loop_shaping_plant` with the tool's channels added.

    The benchmark is a regulator problem against a tool-side load: besides the
    shaped plant's input disturbance ``w1`` and output noise ``w2`` the plant
    has the tool disturbance ``w3`` [N m] (the model's input ``v``) as an
    exogenous input and the tool position ``rho z`` as a third performance
    output (``z`` in mm, ``rho = tool_weight``). With ``tool_weight -> 0`` the
    problem tends to the four-block one (the added input only reaches ``y``).

    Parameters
    ----------
    W1 : control.StateSpace
        Continuous SISO shaping weight (:func:`shaping_weight`).
    G : control.StateSpace
        Continuous four-mass model with inputs ``[u, w, v]`` and outputs
        ``[qm, z]`` (:func:`flexjoint.models.fourmass_linear`).
    delay : control.StateSpace
        Continuous SISO delay approximation on the measurement (a Padé term).
    tool_weight : float
        ``rho`` [1/mm], > 0.

    Returns
    -------
    GeneralizedPlant
        Inputs ``[w1, w2, w3, u]``, outputs ``[u, y, rho z, y]``, one
        measurement and one control.

    Raises
    ------
    InputError
        ``G`` without the three inputs and two outputs, or a bad ``tool_weight``.

    Examples
    --------
    >>> from flexjoint.models import fourmass_linear, load_parameter_set
    >>> G = fourmass_linear(load_parameter_set("benchmark_nominal"))
    >>> num, den = control.pade(0.75e-3, 2)
    >>> P = tool_loop_shaping_plant(shaping_weight(), G, control.ss(control.tf(num, den)), 0.1)
    >>> P.nw, P.nz, P.nstates
    (3, 3, 12)
    """
    rho = check_positive("tool_weight", tool_weight)
    if not isinstance(G, control.StateSpace) or G.ninputs != 3 or G.noutputs != 2:
        raise InputError("G", "must be a control.StateSpace with inputs [u, w, v], outputs [qm, z]")
    Aw, Bw, Cw, Dw = (np.asarray(M, float) for M in (W1.A, W1.B, W1.C, W1.D))
    Ag, Bg, Cg = (np.asarray(M, float) for M in (G.A, G.B, G.C))
    Ap, Bp, Cp, Dp = (np.asarray(M, float) for M in (delay.A, delay.B, delay.C, delay.D))
    nw, ng = Aw.shape[0], Ag.shape[0]
    n = nw + ng + Ap.shape[0]
    iw, ig, ip = slice(0, nw), slice(nw, nw + ng), slice(nw + ng, n)
    bu, bv, cq, cz = Bg[:, [0]], Bg[:, [2]], Cg[[0]], Cg[[1]]
    A = np.zeros((n, n))
    A[iw, iw] = Aw
    A[ig, iw], A[ig, ig] = bu @ Cw, Ag
    A[ip, ig], A[ip, ip] = Bp @ cq, Ap
    B = np.zeros((n, 4))  # [w1, w2, w3, u]; w1 and u both enter W1
    B[iw, 0:1] = B[iw, 3:4] = Bw
    B[ig, 0:1] = B[ig, 3:4] = bu * Dw[0, 0]
    B[ig, 2:3] = bv
    cy = np.zeros((1, n))
    cy[:, ig], cy[:, ip] = Dp @ cq, Cp
    cz_full = np.zeros((1, n))
    cz_full[:, ig] = rho * cz
    C = np.vstack([np.zeros((1, n)), cy, cz_full, cy])
    D = np.array([[0.0, 0, 0, 1], [0, 1, 0, 0], [0, 0, 0, 0], [0, 1, 0, 0]])
    return GeneralizedPlant.from_ss(
        control.ss(A, B, C, D), nmeas=1, ncon=1, z_names=("u", "y", "z")
    )


@dataclass(frozen=True)
class BenchmarkDesign:
    """Result of :func:`design_benchmark_controller`.

    ``controller``: discrete (``dt = 0.5 ms``), ``e = r - qm`` to ``u``;
    ``continuous``: the controller before discretisation; ``gamma`` (verified
    four-block norm), ``gamma_opt``, ``order`` (states), ``parameters`` (the
    design's arguments), ``design_time_s``, ``nyquist_ratio`` (fastest pole /
    Nyquist), ``notes`` and the ``method`` in words.
    """

    controller: control.StateSpace
    method: str
    gamma: float
    gamma_opt: float
    order: int
    continuous: control.StateSpace
    parameters: dict[str, Any]
    design_time_s: float
    nyquist_ratio: float
    notes: list[str]


def design_benchmark_controller(
    *,
    gain: float = DEFAULTS["gain"],
    k1_factor: float = DEFAULTS["k1_factor"],
    damping_factor: float = DEFAULTS["damping_factor"],
    delay: float = DEFAULTS["delay"],
    pade_order: int = 2,
    integrator_pole: float = DEFAULTS["integrator_pole"],
    relax: float = DEFAULTS["relax"],
    method: str = "tustin",
    pid_scale: tuple[float, float, float] = (1.0, 1.0, 1.0),
    tool_weight: float = 0.0,
) -> BenchmarkDesign:
    """Design the benchmark controller (method: module docstring).

    Parameters
    ----------
    gain : float
        Scale ``c`` of the PID shaping weight, > 0 (default 1.35).
    k1_factor : float
        Design gear stiffness as a fraction of ``k1``, in [1/6, 1] (``k1_low``
        to ``k1``).
    damping_factor : float
        Multiplier of the design model's dampings ``d1..d3``, in [1, 100].
    delay : float
        Delay [s] approximated in the design plant, in [0, 5e-3].
    pade_order : int
        Order of the Padé approximation, 1..4.
    integrator_pole, relax : float
        ``W1``'s integrator pole (rad/s, > 0) and the ``relax`` of
        :func:`hinfsyn`.
    method : {"tustin", "zoh"}
        Discretisation at ``Ts = 0.5 ms``.
    pid_scale : tuple of float
        Factors on the shaping weight's ``KP``, ``KI``, ``KD`` (:func:`shaping_weight`).
    tool_weight : float
        ``>= 0``; when positive, the tool disturbance and the tool position
        weighted by it [1/mm] join the four-block problem
        (:func:`tool_loop_shaping_plant`); 0 (default): the four-block problem.

    Returns
    -------
    BenchmarkDesign
        The discrete controller (ready for
        :func:`flexjoint.robot_benchmark.scoring.run_benchmark`), the
        continuous one, ``gamma``, ``gamma_opt``, ``order``, ``parameters``,
        ``design_time_s``, ``nyquist_ratio`` and ``notes``.

    Examples
    --------
    >>> d = design_benchmark_controller()
    >>> d.controller.dt, d.order, bool(1.0 < d.gamma < 2.0)
    (0.0005, 14, True)
    >>> design_benchmark_controller(k1_factor=2.0)
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: k1_factor: must lie in [0.166667, 1], got 2
    """
    t0 = time.perf_counter()
    k1_factor = check_range("k1_factor", k1_factor, 1.0 / 6.0, 1.0)
    damping_factor = check_range("damping_factor", damping_factor, 1.0, 100.0)
    delay = check_range("delay", delay, 0.0, 5e-3)
    if not isinstance(pade_order, int) or not 1 <= pade_order <= 4:
        raise InputError("pade_order", f"must be an integer in [1, 4], got {pade_order!r}")
    if method not in ("tustin", "zoh"):
        raise InputError("method", f"must be 'tustin' or 'zoh', got {method!r}")
    W1 = shaping_weight(gain, integrator_pole, tuple(pid_scale))
    p = load_parameter_set("benchmark_nominal")
    pd = p.replace(d1=p.d1 * damping_factor, d2=p.d2 * damping_factor, d3=p.d3 * damping_factor)
    tool_weight = check_range("tool_weight", tool_weight, 0.0, 10.0)
    G3 = fourmass_linear(pd, k1=p.k1 * k1_factor)
    G = G3[0, 0]
    Pd = control.ss([], [], [], [[1.0]])
    if delay > 0.0:
        num, den = control.pade(delay, pade_order)
        Pd = control.ss(control.tf(num, den))
        G = control.series(G, Pd)
    if tool_weight > 0.0:
        P = tool_loop_shaping_plant(W1, G3, Pd, tool_weight)
    else:
        P = loop_shaping_plant(control.ss(control.series(W1, G)))
    res = hinfsyn(P, solver="central", relax=relax)
    K_ct = -control.ss(control.series(res.controller, W1))
    notes = list(res.notes)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DiscretisationWarning)
        Kd = discretize(K_ct, 1.0 / SAMPLE_TIME, method)
    notes += [str(w.message) for w in caught if issubclass(w.category, DiscretisationWarning)]
    return BenchmarkDesign(
        controller=Kd,
        method="H-infinity loop shaping (four-block"
        + (", tool channels" if tool_weight > 0.0 else "")
        + "), PID shaping weight",
        gamma=float(res.gamma),
        gamma_opt=float(res.gamma_opt),
        order=int(Kd.nstates),
        continuous=K_ct,
        parameters={
            "gain": float(gain),
            "k1_factor": k1_factor,
            "damping_factor": damping_factor,
            "delay": delay,
            "pade_order": pade_order,
            "integrator_pole": float(integrator_pole),
            "relax": float(relax),
            "discretisation": method,
            "pid_scale": [float(v) for v in pid_scale],
            "tool_weight": tool_weight,
        },
        design_time_s=time.perf_counter() - t0,
        nyquist_ratio=float(nyquist_ratio(K_ct, 1.0 / SAMPLE_TIME)),
        notes=notes,
    )
