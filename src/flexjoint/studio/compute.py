"""State -> every plot's data and the verdicts (no UI import; the app draws what this returns).

Two stages, so that the velocity loop is interactive on its own:

* :func:`compute_velocity` — the velocity loop of the state's config exactly as
  ``flexjoint design`` designs it (:func:`flexjoint.design.job.design_velocity`:
  synthesis, its independent verification, post-processing, Kc), then ``|S|``,
  ``|T|`` against the inverse weights, the Nichols curve with the constant-|S|
  and constant-|T| loci of the overshoot requirement, the speed step linear and
  under the torque limit and the load-disturbance response (:mod:`.timeresp`),
  margins and requirement checks;
* :func:`provisional_envelope` — right after stage 1, the envelope of the new
  velocity loop with the previous position controller (when only the velocity
  loop changed), replaced by the exact one of the next stage;
* :func:`compute_position` — the position loop and the nested loop
  (:func:`flexjoint.design.job.design_nested`) and the robustness envelope
  (:mod:`.envelope`, batch engine), shown as soon as they are there;
* :func:`compute_nested` — then the nested step linear and under the torque
  limit and with a load step (:func:`flexjoint.simulate.nested.simulate_nested`).

``cancelled`` (a callable returning ``True`` when a newer input arrived) is
polled between stages; a stale computation then raises :class:`Cancelled`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np

from ..analysis.nichols_loci import s_locus_curve, t_locus_curve
from ..errors import FlexjointError
from ..lti import frequency_response, minreal_ss
from ..shaping.specs import Specs, constraints, loci_peaks
from .envelope import Envelope, robustness_envelope
from .state import StudioState, design_config
from .timeresp import VelocityRun, velocity_run, velocity_step_runs

__all__ = [
    "Cancelled",
    "Check",
    "LoopView",
    "NestedResult",
    "OMEGA",
    "PositionResult",
    "VelocityResult",
    "compute_nested",
    "compute_position",
    "compute_velocity",
    "loop_view",
    "provisional_envelope",
    "nested_design",
]

#: Frequency grid of the Bode and Nichols plots (rad/s).
OMEGA = np.logspace(-5.0, 4.0, 361)
#: Duration of the velocity-loop runs (s) and of the nested runs with a load step.
VELOCITY_DURATION = 0.3
LOAD_DURATION = 1.0
VELOCITY_LOAD_DURATION = 0.5

Cancel = Callable[[], bool]


class Cancelled(Exception):
    """A newer input superseded this computation."""


def _poll(cancelled: Cancel | None) -> None:
    if cancelled is not None and cancelled():
        raise Cancelled


@dataclass(frozen=True)
class Check:
    """One row of the pass/fail table: what, the measured value, the limit, the verdict.

    ``required`` rows make the design's verdict (the requirements ``flexjoint design``
    checks); the others (the torque-limited run, the envelope) inform it.
    """

    group: str
    name: str
    value: float
    limit: float | None
    passed: bool
    note: str = ""
    required: bool = True


@dataclass(frozen=True)
class LoopView:
    """Plot data of one designed loop (magnitudes absolute, phases in degrees).

    ``bounds`` holds the inverse weights on the grid :data:`OMEGA`
    (``"1/|W1|"``, ``"gamma/|W1mod|"``, ``"gamma/|W2|"``, ``"1/|WT|"``);
    ``handles`` the draggable corners ``name -> (omega, magnitude)``;
    ``loci`` the Nichols loci ``label -> (phase, gain_dB)``.
    """

    name: str
    design: Any
    omega: np.ndarray
    S: np.ndarray
    T: np.ndarray
    bounds: dict[str, np.ndarray]
    nichols_phase: np.ndarray
    nichols_gain_db: np.ndarray
    loci: dict[str, tuple[np.ndarray, np.ndarray]]
    handles: dict[str, tuple[float, float]]
    derived: dict[str, Any]
    checks: tuple[Check, ...]

    @property
    def gamma(self) -> float:
        """Achieved (re-measured) ``||Tzw||inf`` of the synthesis."""
        return float(self.design.synthesis.gamma)

    @property
    def verified(self) -> bool:
        """The synthesis passed its independent verification."""
        return bool(self.design.synthesis.verification.passed)


@dataclass(frozen=True)
class VelocityResult:
    """Stage 1: the velocity loop's view and its time responses."""

    state: StudioState
    view: LoopView
    step_linear: VelocityRun
    step_saturated: VelocityRun
    load: VelocityRun
    seconds: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class PositionResult:
    """Stage 2a: the position loop (nested design) and the robustness envelope."""

    state: StudioState
    design: Any
    view: LoopView
    envelope: Envelope
    checks: tuple[Check, ...]
    seconds: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class NestedResult:
    """Stage 2: the position loop, the nested runs and the robustness envelope."""

    state: StudioState
    design: Any
    view: LoopView
    step_linear: Any
    step_saturated: Any
    load: Any
    envelope: Envelope
    checks: tuple[Check, ...]
    seconds: dict[str, float] = field(default_factory=dict)


def _mag(W: Any, w: np.ndarray) -> np.ndarray:
    return np.abs(frequency_response(control.tf(W), w))


def _derived(state: StudioState, loop: str, spec: Any) -> dict[str, Any]:
    out: dict[str, Any] = {"lambda": float(spec.lam)}
    if state.mode(loop) == "from_specs":
        sp = dict(state.get(f"{loop}.specs", {}))
        c = constraints(Specs(**sp))
        w2 = math.sqrt(float(state.get(f"{loop}.omega1")) * c.Sp0 / c.S0_bound)
        out.update(
            zeta=c.zeta,
            Tp0=c.Tp0,
            Sp0=c.Sp0,
            Tp0_dB=c.Tp0_dB,
            Sp0_dB=c.Sp0_dB,
            omega_n=c.omega_n,
            omega_c=c.omega_c,
            S0_bound=c.S0_bound,
            system_type=c.system_type,
            omega2=w2,
            W2="1/Tp0 (1.28)",
        )
    return out


def _requirement_checks(group: str, reqs: dict[str, dict[str, Any]]) -> list[Check]:
    return [
        Check(group, name, float(r["value"]), float(r["limit"]), bool(r["passed"]))
        for name, r in reqs.items()
    ]


def loop_view(state: StudioState, loop: str, ld: Any, cfg: Any = None) -> LoopView:
    """Plot data and checks of one designed loop.

    Parameters
    ----------
    state : StudioState
        The state the loop was designed from.
    loop : {"velocity", "position"}
    ld : flexjoint.design.job.LoopDesign
        The designed loop.
    cfg : DesignConfig, optional
        ``design_config(state)`` when already at hand.

    Returns
    -------
    LoopView

    Examples
    --------
    >>> from flexjoint.design.job import design_velocity
    >>> from flexjoint.studio.state import default_state, design_config
    >>> s = default_state()
    >>> v = loop_view(s, "velocity", design_velocity(design_config(s)))
    >>> round(v.gamma, 4), v.verified, sorted(v.handles)
    (0.9724, True, ['omega1', 'omega3'])
    """
    cfg = design_config(state) if cfg is None else cfg
    spec = getattr(cfg, loop)
    w = OMEGA
    S = np.abs(frequency_response(ld.loop.S, w))
    Tm = np.abs(frequency_response(ld.loop.T, w))
    L = frequency_response(ld.loop.L, w)
    gamma = float(ld.synthesis.gamma)
    with np.errstate(divide="ignore"):
        bounds = {
            "1/|W1|": 1.0 / _mag(spec.W1, w),
            "gamma/|W1mod|": gamma / _mag(spec.w1mod(), w),
            "gamma/|W2|": gamma / _mag(spec.W2, w),
        }
        if spec.WT is not None:
            bounds["1/|WT|"] = 1.0 / _mag(spec.WT, w)
    phase = np.degrees(np.unwrap(np.angle(L)))
    # the branch of the Nichols chart: the phase at the gain crossover in (-360, 0]
    gain_db = 20.0 * np.log10(np.maximum(np.abs(L), 1e-300))
    ic = int(np.argmin(np.abs(gain_db)))
    phase -= 360.0 * math.ceil(phase[ic] / 360.0)
    over = spec.requirements.overshoot_max
    if state.mode(loop) == "from_specs":
        over = state.get(f"{loop}.specs.overshoot", over)
    Tp0, Sp0 = loci_peaks(over)
    loci = {}
    if Tp0 is not None and Sp0 is not None:
        loci[f"|T| = {Tp0:.4g}"] = t_locus_curve(Tp0)
        loci[f"|S| = {Sp0:.4g}"] = s_locus_curve(Sp0)
    handles: dict[str, tuple[float, float]] = {}
    if state.mode(loop) == "from_specs":
        w1 = float(state.get(f"{loop}.omega1"))
        w3 = float(state.get(f"{loop}.omega3"))
        handles["omega1"] = (w1, float(1.0 / _mag(spec.W1, np.array([w1]))[0]))
        handles["omega3"] = (w3, float(1.0 / _mag(spec.WT, np.array([w3]))[0]))
    ver = ld.synthesis.verification
    checks = [
        Check(
            loop,
            "synthesis verified",
            float(ver.hinf_norm),
            float(ver.gamma_bound),
            bool(ver.passed),
            ver.message,
        ),
        Check(loop, "internally stable", float(ld.loop.stable), None, bool(ld.loop.stable)),
        *_requirement_checks(loop, ld.requirements),
    ]
    ks = spec.post.kc_search
    if ks is not None:
        gm = ld.margins.gain_margin
        gm_db = 20 * math.log10(gm) if 0 < gm < math.inf else math.inf
        checks.append(
            Check(
                loop,
                "phase margin",
                ld.margins.phase_margin,
                ks.phase_margin_min,
                ld.margins.phase_margin >= ks.phase_margin_min,
            )
        )
        checks.append(
            Check(
                loop,
                "gain margin (dB)",
                gm_db,
                ks.gain_margin_min_db,
                gm_db >= ks.gain_margin_min_db,
            )
        )
    return LoopView(
        name=loop,
        design=ld,
        omega=w,
        S=S,
        T=Tm,
        bounds=bounds,
        nichols_phase=phase,
        nichols_gain_db=gain_db,
        loci=loci,
        handles=handles,
        derived=_derived(state, loop, spec),
        checks=tuple(checks),
    )


def compute_velocity(
    state: StudioState, cancelled: Cancel | None = None, cfg: Any = None
) -> VelocityResult:
    """Stage 1: design and draw the velocity loop of ``state``.

    Parameters
    ----------
    state : StudioState
    cancelled : callable, optional
        Returns ``True`` when the result is no longer wanted (polled between steps).
    cfg : DesignConfig, optional
        ``design_config(state)`` when already at hand (parsing takes tens of ms).

    Returns
    -------
    VelocityResult

    Raises
    ------
    Cancelled
        When ``cancelled()`` turned true.
    FlexjointError
        Bad input (``InputError`` naming the field) or a failed synthesis.

    Examples
    --------
    >>> from flexjoint.studio.state import default_state
    >>> r = compute_velocity(default_state())
    >>> r.view.design.kc, r.view.design.passed, r.step_saturated.time_in_saturation > 0
    (1.2, True, True)
    """
    from ..design.job import design_velocity

    secs: dict[str, float] = {}
    t0 = time.perf_counter()
    cfg = design_config(state) if cfg is None else cfg
    _poll(cancelled)
    ld = design_velocity(cfg)
    secs["design"] = time.perf_counter() - t0
    _poll(cancelled)
    t1 = time.perf_counter()
    view = loop_view(state, "velocity", ld, cfg)
    secs["views"] = time.perf_counter() - t1
    _poll(cancelled)
    t1 = time.perf_counter()
    K = ld.controller.to_ss()
    p, b = cfg.params, cfg.blocks
    if p is None:
        raise FlexjointError("studio: the time responses need the physical joint ([plant])")
    amp = float(state.get("view.velocity_step"))
    lim = float(state.get("simulation.torque_limit", 25.0))
    common = {"duration": VELOCITY_DURATION}
    # one loop and one linear pass for both steps (the same runs as two velocity_run calls)
    lin, sat = velocity_step_runs(p, b, K, amplitude=amp, torque_limit=lim, **common)
    load = velocity_run(
        p,
        b,
        K,
        amplitude=0.0,
        load=float(state.get("view.velocity_load")),
        torque_limit=lim,
        duration=VELOCITY_LOAD_DURATION,
    )
    secs["runs"] = time.perf_counter() - t1
    secs["total"] = time.perf_counter() - t0
    return VelocityResult(state, view, lin, sat, load, secs)


def nested_design(cfg: Any, velocity: Any, progress: Callable[[str], None] | None = None) -> Any:
    """The position loop around a designed velocity loop, wired as
    :func:`flexjoint.design.job.design_nested` wires it (position plant ``T_v/s``,
    candidates judged on the full nested loop on the physics plant, the ``Kc``
    search on the batch engine), so that stage 2 does not design the velocity
    loop a second time.

    Parameters
    ----------
    cfg : DesignConfig
    velocity : flexjoint.design.job.LoopDesign
        ``design_velocity(cfg)``.
    progress : callable, optional
        Called with a short message before each stage.

    Returns
    -------
    flexjoint.design.job.NestedDesign

    Examples
    --------
    >>> from flexjoint.design.job import design_velocity
    >>> from flexjoint.studio.state import default_state, design_config
    >>> cfg = design_config(default_state())
    >>> d = nested_design(cfg, design_velocity(cfg))  # doctest: +SKIP
    >>> d.passed  # doctest: +SKIP
    True
    """
    from ..analysis.loops import integrator, nested_loop
    from ..analysis.metrics import step_metrics
    from ..design.job import NestedDesign, design_loop
    from ..design.kc_batch import GainBatch

    say = progress or (lambda _msg: None)
    Gp, b = cfg.velocity_plant(), cfg.blocks
    Gpos = control.series(minreal_ss(velocity.loop.T), integrator())
    Gpl, scale = cfg.link_plant(), cfg.link_gain()
    Kv = velocity.controller.to_ss()

    def full_loop(K: Any) -> tuple[Any, Any]:
        nl = nested_loop(Gp, Kv, K.to_ss(), b, Gpl=Gpl, link_scale=scale)
        return nl.position, nl.link if nl.stable else None

    link_block = (
        None if Gpl is None else control.series(control.ss(Gpl), control.ss([], [], [], [[scale]]))
    )

    def gain_batch(K: Any) -> Any:
        # the Kc search's grid in one batched call, wired as design_nested wires it
        return GainBatch(control.series(velocity.loop.T, integrator()), K, link=link_block)

    pos = design_loop("position", Gpos, full_loop, cfg.position, cfg, say, gain_batch)
    say("nested loop: full state-space closed loop and link output")
    nl = nested_loop(Gp, Kv, pos.controller.to_ss(), b, Gpl=Gpl, link_scale=scale)
    link_m = step_metrics(nl.link) if nl.link is not None and nl.stable else None
    return NestedDesign(config=cfg, velocity=velocity, position=pos, nested=nl, link_metrics=link_m)


def provisional_envelope(
    state: StudioState, cfg: Any, velocity: Any, previous: PositionResult | None
) -> Envelope | None:
    """The robustness envelope of the new velocity loop with the previous position
    controller, where the design allows it: shown right after stage 1, until the
    position loop is redesigned around the new velocity loop (its exact envelope
    then replaces this one).

    Parameters
    ----------
    state : StudioState
        The new state.
    cfg : DesignConfig
        ``design_config(state)``.
    velocity : flexjoint.design.job.LoopDesign
        The new velocity loop (stage 1).
    previous : PositionResult, optional
        Stage 2a of an earlier state.

    Returns
    -------
    Envelope or None
        ``None`` unless only the velocity loop changed (the plant, the position
        loop, the simulation and the envelope's samples are those of ``previous``).

    Examples
    --------
    >>> from flexjoint.studio.state import default_state
    >>> s = default_state()
    >>> provisional_envelope(s, design_config(s), None, None) is None
    True
    """
    if previous is None:
        return None

    def rest(st: StudioState) -> tuple[dict[str, Any], tuple[Any, Any]]:
        other = {k: v for k, v in st.config.items() if k != "velocity"}
        return other, (st.get("view.samples"), st.get("view.seed"))

    if rest(previous.state) != rest(state):
        return None
    return robustness_envelope(
        cfg.params,
        cfg.blocks,
        velocity.controller,
        previous.design.position.controller,
        cfg.position.requirements,
        samples=int(state.get("view.samples")),
        seed=int(state.get("view.seed")),
    )


def compute_position(
    state: StudioState, cancelled: Cancel | None = None, velocity: Any = None, cfg: Any = None
) -> PositionResult:
    """Stage 2a: the position loop around the velocity loop and the robustness
    envelope of the nested design (shown before the nested runs of stage 2b).

    Parameters
    ----------
    state : StudioState
    cancelled : callable, optional
        Returns ``True`` when the result is no longer wanted (polled before each
        design stage).
    velocity : flexjoint.design.job.LoopDesign, optional
        The velocity loop of stage 1 for the same state (designed here if omitted).
    cfg : DesignConfig, optional
        ``design_config(state)`` when already at hand.

    Returns
    -------
    PositionResult

    Raises
    ------
    Cancelled
        When ``cancelled()`` turned true.

    Examples
    --------
    >>> from flexjoint.studio.state import default_state
    >>> r = compute_position(default_state().set("view.samples", 16))  # doctest: +SKIP
    >>> r.design.position.kc, r.envelope.n  # doctest: +SKIP
    (3.3, 16)
    """
    from ..design.job import design_velocity

    secs: dict[str, float] = {}
    t0 = time.perf_counter()
    cfg = design_config(state) if cfg is None else cfg

    def progress(_msg: str) -> None:
        _poll(cancelled)

    if velocity is None:
        velocity = design_velocity(cfg, progress)
    d = nested_design(cfg, velocity, progress)
    secs["design"] = time.perf_counter() - t0
    _poll(cancelled)
    view = loop_view(state, "position", d.position, cfg)
    _poll(cancelled)
    t1 = time.perf_counter()
    env = robustness_envelope(
        cfg.params,
        cfg.blocks,
        d.velocity.controller,
        d.position.controller,
        cfg.position.requirements,
        samples=int(state.get("view.samples")),
        seed=int(state.get("view.seed")),
    )
    secs["envelope"] = time.perf_counter() - t1
    checks = list(view.checks)
    if cfg.position.link_requirements is not None and d.link_metrics is not None:
        for name, r in cfg.position.link_requirements.check(d.link_metrics).items():
            checks.append(Check("link", name, float(r["value"]), float(r["limit"]), r["passed"]))
    checks.append(
        Check("nested", "internally stable", float(d.nested.stable), None, d.nested.stable)
    )
    summ = env.summary()
    checks.append(
        Check(
            "envelope",
            "samples meeting the position requirements",
            summ["passed"],
            summ["samples"],
            summ["passed"] == summ["samples"],
            f"{summ['stable']} of {summ['samples']} stable",
            required=False,
        )
    )
    secs["total"] = time.perf_counter() - t0
    return PositionResult(state, d, view, env, tuple(checks), secs)


def compute_nested(
    state: StudioState,
    cancelled: Cancel | None = None,
    velocity: Any = None,
    cfg: Any = None,
    position: PositionResult | None = None,
) -> NestedResult:
    """Stage 2: the nested design, its runs and the robustness envelope.

    Parameters
    ----------
    state : StudioState
    cancelled : callable, optional
        Returns ``True`` when the result is no longer wanted (polled before each
        design stage and between the runs).
    velocity : flexjoint.design.job.LoopDesign, optional
        The velocity loop of stage 1 for the same state (designed here if omitted).
    cfg : DesignConfig, optional
        ``design_config(state)`` when already at hand.
    position : PositionResult, optional
        Stage 2a (:func:`compute_position`) for the same state (computed here if omitted).

    Returns
    -------
    NestedResult

    Raises
    ------
    Cancelled
        When ``cancelled()`` turned true.

    Examples
    --------
    >>> from flexjoint.studio.state import default_state
    >>> r = compute_nested(default_state().set("view.samples", 16))  # doctest: +SKIP
    >>> r.design.position.kc, r.envelope.n  # doctest: +SKIP
    (3.3, 16)
    """
    from ..design.config import parse_simulation
    from ..simulate.loop import controllers_from_design
    from ..simulate.nested import simulate_nested

    t0 = time.perf_counter()
    cfg = design_config(state) if cfg is None else cfg
    if position is None:
        position = compute_position(state, cancelled, velocity, cfg)
    _poll(cancelled)
    d = position.design
    secs = dict(position.seconds)
    t1 = time.perf_counter()
    c = controllers_from_design(d)
    sim = dict(state.get("simulation", {}))
    sat_st = parse_simulation(sim)
    lin_st = parse_simulation(sim, torque_limit=math.inf)
    lin = simulate_nested(c, lin_st)
    _poll(cancelled)
    sat = simulate_nested(c, sat_st)
    _poll(cancelled)
    load_st = parse_simulation(
        sim, duration=LOAD_DURATION, load_step=float(state.get("view.load_step")), load_time=0.5
    )
    load = simulate_nested(c, load_st)
    secs["runs"] = time.perf_counter() - t1
    checks = list(position.checks[:-1])  # the envelope row last, as before
    for name, r in sat.check_requirements(cfg.position.requirements).items():
        checks.append(
            Check(
                "torque limit",
                name,
                float(r["value"]),
                float(r["limit"]),
                bool(r["passed"]),
                f"nested step under +-{sat_st.torque_limit:g} N m",
                required=False,
            )
        )
    checks.append(position.checks[-1])
    secs["total"] = secs.get("total", 0.0) + time.perf_counter() - t0
    return NestedResult(
        state, d, position.view, lin, sat, load, position.envelope, tuple(checks), secs
    )
