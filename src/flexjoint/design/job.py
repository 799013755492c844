"""The main job: physical joint + loop specs -> verified nested H-infinity controller.

:func:`design_nested` runs, for the velocity loop and then the position loop:

1. the synthesis plant (velocity: ``Kt Gs Gf Gp``; position: ``T_v / s``),
2. the mixed-sensitivity synthesis with ``W1mod = W1 s^k/(s+lambda)^k`` (1.27)
   and ``W2`` (1.28), verified by :mod:`flexjoint.synthesis` (re-measured
   ``||Tzw||inf`` and internal stability),
3. the study's post-processing steps (docs/method.md#post-processing), each re-verified,
4. the gain ``Kc``: given, or searched as the largest gain that meets the loop's
   requirements (overshoot, rise time, stability margins),
5. the loop's metrics from the state-space closed loop with the physical blocks.

Every decision is recorded in :attr:`LoopDesign.log`, so a reviewer can see what
was tried and why the design stopped.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from ..analysis.loops import Loop, LoopBlocks, NestedLoop, integrator, nested_loop, velocity_loop
from ..analysis.metrics import LoopMargins, StepMetrics, loop_margins, step_metrics
from ..errors import FlexjointError, InputError, SynthesisError, VerificationError
from ..lti import Zpk, minreal_ss
from ..synthesis import HinfResult, mixsyn
from ..synthesis.simplify import SimplifyResult, simplify_controller
from .kc_batch import GainBatch, GainValues
from .schema import DesignConfig, LoopSpec, PostProcessing

__all__ = [
    "Evaluator",
    "LoopDesign",
    "NestedDesign",
    "design_loop",
    "design_nested",
    "design_velocity",
]

Progress = Callable[[str], None]
#: Bisection steps refining Kc between two grid points (ratio^(1/2^8) precision).
KC_BISECT_STEPS = 8
#: Bisection steps whose possible midpoints (2^k - 1) are batched in one call.
BISECT_LEVELS = 4
#: Stated stability margin of every loop the design job outputs: no closed-loop
#: pole closer to the imaginary axis than this (rad/s).  The synthesis loop of
#: the central solver may sit at −δ (the shift of an integrator plant); the
#: post-processed loops must not.
AXIS_MARGIN = 1e-3


@dataclass(frozen=True)
class LoopDesign:
    """One designed loop: synthesis, post-processing, final controller, metrics."""

    name: str
    synthesis: HinfResult
    simplify: SimplifyResult
    kc: float
    controller: Zpk
    loop: Loop
    metrics: StepMetrics
    margins: LoopMargins
    requirements: dict[str, dict[str, Any]]
    log: tuple[str, ...]

    @property
    def passed(self) -> bool:
        """All requirements met and the loop internally stable."""
        return self.loop.stable and all(r["passed"] for r in self.requirements.values())


@dataclass(frozen=True)
class NestedDesign:
    """The nested design: both loops, the full nested loop and the link output."""

    config: DesignConfig
    velocity: LoopDesign
    position: LoopDesign
    nested: NestedLoop
    link_metrics: StepMetrics | None

    @property
    def passed(self) -> bool:
        """Both loops meet their requirements; the nested loop is internally stable."""
        return self.velocity.passed and self.position.passed and self.nested.stable


def _steps(post: PostProcessing, K: Zpk) -> list[tuple[str, dict[str, Any]]]:
    steps: list[tuple[str, dict[str, Any]]] = []
    if post.cancel_rtol is not None:
        steps.append(("cancel_coincident_pairs", {"rtol": post.cancel_rtol}))
    if post.remove_pairs_below is not None:
        steps.append(("remove_low_frequency_pairs", {"omega_max": post.remove_pairs_below}))
    if post.integrator:
        steps.append(("integrator_from_lowest_pole", {}))
    if post.fast_pole is not None:
        real = [abs(p) for p in K.poles if p.imag == 0 and p.real < 0]
        fastest = max(real, default=0.0)
        if fastest > post.fast_pole:
            steps.append(("replace_fast_pole", {"old": fastest, "new": post.fast_pole}))
    return steps


#: Builds the loop(s) a candidate controller is judged on: ``K -> (loop, link)``, or a
#: list of such pairs (several plants at once; the first is the reported one).
Evaluator = Callable[
    [Zpk], tuple[Loop, control.StateSpace | None] | list[tuple[Loop, control.StateSpace | None]]
]


@dataclass(frozen=True)
class _Eval:
    loop: Loop
    metrics: StepMetrics | None
    margins: LoopMargins | None
    link: StepMetrics | None


def _evaluate_all(make_loop: Evaluator, K: Zpk) -> list[_Eval]:
    """Evaluate one loop, or several (an evaluator may return a list: the first
    is the reference, e.g. the nominal plant; every one must meet the requirements)."""
    r = make_loop(K)
    return [_evaluate_pair(loop, link) for loop, link in (r if isinstance(r, list) else [r])]


def _evaluate(make_loop: Evaluator, K: Zpk) -> _Eval:
    return _evaluate_all(make_loop, K)[0]


def _evaluate_pair(loop: Loop, link: control.StateSpace | None) -> _Eval:
    if not loop.stable:
        return _Eval(loop, None, None, None)
    try:
        # metrics are input-output properties: evaluate them on minimal
        # realisations (internal stability was judged on the full loop above)
        m, mg = step_metrics(minreal_ss(loop.T)), loop_margins(minreal_ss(loop.L))
        ml = step_metrics(minreal_ss(link)) if link is not None else None
    except FlexjointError:
        return _Eval(loop, None, None, None)
    return _Eval(loop, m, mg, ml)


def _checks(spec: LoopSpec, ev: _Eval, scale: float = 1.0) -> dict[str, dict[str, Any]]:
    assert ev.metrics is not None
    out = spec.requirements.check(ev.metrics, scale)
    if spec.link_requirements is not None and ev.link is not None:
        out.update(
            {f"link_{k}": v for k, v in spec.link_requirements.check(ev.link, scale).items()}
        )
    return out


def _search_kc(
    make_loop: Evaluator,
    K: Zpk,
    spec: LoopSpec,
    log: list[str],
    spec_name: str = "loop",
    batch: GainBatch | None = None,
) -> tuple[float, list[_Eval] | None]:
    """The largest grid gain meeting the requirements, refined by bisection, and
    the exact evaluation of the chosen gain where the search made one.

    With ``batch``, every gain is first judged on the batched values
    (:mod:`flexjoint.design.kc_batch`); a gain they cannot decide is judged
    on the exact path, and the chosen gain is always confirmed on it."""
    s = spec.post.kc_search
    assert s is not None
    grid = np.geomspace(s.lo, s.hi, s.points)

    def verdict(m: Any, mg: Any, link: Any) -> tuple[bool, str]:
        ev = _Eval(None, m, mg, link)  # type: ignore[arg-type]
        checks = _checks(spec, ev, s.safety)
        gm_db = 20 * math.log10(mg.gain_margin) if 0 < mg.gain_margin < math.inf else math.inf
        good = all(c["passed"] for c in checks.values())
        good &= mg.phase_margin >= s.phase_margin_min and gm_db >= s.gain_margin_min_db
        why = (
            f"overshoot {100 * m.overshoot:.3f} %, tr {m.rise_time:.4g} s, "
            f"PM {mg.phase_margin:.1f} deg, GM {gm_db:.1f} dB"
        )
        if link is not None:
            why += f", link overshoot {100 * link.overshoot:.3f} %"
        return bool(good), why

    def ok_one(ev: _Eval) -> tuple[bool, str]:
        if ev.metrics is None or ev.margins is None:
            return False, "unstable"
        return verdict(ev.metrics, ev.margins, ev.link)

    def fast(v: GainValues) -> tuple[bool, str] | None:
        """The verdict from the batched values, or None where they cannot decide it:
        the verdict and its printed digits must not change with the values moved
        by their guards (kc_batch.GUARDS; the batched values agree with the exact
        ones far closer)."""
        if not v.certain:
            return None
        if not v.stable:
            return False, "unstable"
        got = {verdict(w.metrics, w.margins, w.link) for w in (v, v.moved(-1.0), v.moved(1.0))}
        return got.pop() if len(got) == 1 else None

    exact: dict[float, list[_Eval]] = {}

    def ok(kc: float, v: GainValues | None = None) -> tuple[bool, str]:
        if batch is not None:
            v = v if v is not None else _batched(batch, [kc])[0]
            got = fast(v) if v is not None else None
            if got is not None:
                return got
        return ok_exact(kc)

    def ok_exact(kc: float) -> tuple[bool, str]:
        evs = exact[kc] = _evaluate_all(make_loop, Zpk(K.gain * kc, K.zeros, K.poles))
        results = [ok_one(ev) for ev in evs]
        if len(results) == 1:
            return results[0]
        bad = [f"plant {i}: {why}" for i, (good, why) in enumerate(results) if not good]
        if bad:
            return False, f"{len(bad)} of {len(results)} plants miss; " + "; ".join(bad[:2])
        return True, f"all {len(results)} plants; plant 0: {results[0][1]}"

    n_log = len(log)
    best = None
    values = _batched(batch, grid) if batch is not None else [None] * grid.size
    for kc, v in zip(grid, values, strict=True):
        good, why = ok(float(kc), v)
        log.append(f"Kc = {kc:.4g}: {'meets' if good else 'misses'} the requirements ({why})")
        if good:
            best = float(kc)
    if best is None:
        tried = [line for line in log if line.startswith("Kc = ") and "unstable" not in line]
        shown = "; ".join(tried[:: max(1, len(tried) // 6)][:6]) or "every gain tried was unstable"
        raise FlexjointError(
            f"{spec_name}.post.kc_search: no Kc in [{s.lo:g}, {s.hi:g}] meets "
            f"{spec.requirements.describe(s.safety)}"
            + (
                f" and link {spec.link_requirements.describe(s.safety)}"
                if spec.link_requirements
                else ""
            )
            + f" (the limits times safety = {s.safety:g})"
            + f" with PM >= {s.phase_margin_min:g} deg and GM >= {s.gain_margin_min_db:g} dB; "
            f"tried {len(grid)} gains, e.g. {shown}"
        )
    # refine between the best grid point and the next one by bisection
    i = int(np.searchsorted(grid, best))
    if i + 1 < grid.size:
        lo, hi = best, float(grid[i + 1])
        steps = KC_BISECT_STEPS
        while steps:
            # with a batch: the midpoints of the next BISECT_LEVELS steps, whichever
            # way they go, in one call (the same floating-point midpoints as below)
            k = min(steps, BISECT_LEVELS) if batch is not None else steps
            pending: dict[float, GainValues] = {}
            if batch is not None:
                level, pts = [(lo, hi)], []
                for _ in range(k):
                    pts += [math.sqrt(a * b) for a, b in level]
                    level = [
                        p for a, b in level for p in ((a, math.sqrt(a * b)), (math.sqrt(a * b), b))
                    ]
                pending = dict(zip(pts, _batched(batch, pts), strict=True))
            for _ in range(k):
                mid = math.sqrt(lo * hi)
                if ok(mid, pending.get(mid))[0]:
                    lo = mid
                else:
                    hi = mid
            steps -= k
        best = lo
    if batch is not None and best not in exact and not ok_exact(best)[0]:
        # the batched values chose a gain the exact path rejects (never seen; a
        # safety net): the whole search again, one exact evaluation per gain
        del log[n_log:]
        return _search_kc(make_loop, K, spec, log, spec_name)
    log.append(
        f"Kc = {best:.6g} chosen: the largest gain found meeting every requirement "
        f"at {100 * s.safety:g} % of its limit"
    )
    return best, exact.get(best)


def _batched(batch: GainBatch, gains: Any) -> list[GainValues | None]:
    """``batch.evaluate(gains)``, or ``None`` per gain where the batched path
    fails numerically (the search then judges those gains on the exact path)."""
    try:
        return list(batch.evaluate(gains))
    except (FlexjointError, ArithmeticError, ValueError, np.linalg.LinAlgError):
        return [None] * len(gains)


def _in_loop(exc: FlexjointError, where: str) -> FlexjointError:
    """``exc`` with ``where`` prefixed to its message, of the same class where
    the class takes one message (:class:`SynthesisError`,
    :class:`VerificationError`), so callers can still catch it by type; any
    other error becomes a plain :class:`FlexjointError` as before."""
    cls = type(exc) if type(exc) in (SynthesisError, VerificationError) else FlexjointError
    return cls(f"{where}: {exc}")


def design_loop(
    name: str,
    Gsyn: control.StateSpace,
    make_loop: Evaluator,
    spec: LoopSpec,
    cfg: DesignConfig,
    progress: Progress | None = None,
    gain_batch: Callable[[Zpk], GainBatch] | None = None,
) -> LoopDesign:
    """One loop: H∞ synthesis on ``Gsyn``, the study's post-processing, then ``Kc``.

    Parameters
    ----------
    name : str
        ``"velocity"`` or ``"position"`` (names fields in messages).
    Gsyn : control.StateSpace
        The synthesis plant (velocity: ``Kt Gs Gf Gp``; position: ``T_v/s``).
    make_loop : callable
        :data:`Evaluator`: builds the loop(s) a candidate controller is judged on;
        a list judges several plants at once (the Kc search then needs every
        one to meet the requirements; the reported metrics are the first's,
        the requirement checks the worst's).
    spec : LoopSpec
        Weights, post-processing and requirements.
    cfg : DesignConfig
        The solver and its ``relax``.
    progress : callable, optional
        Called with a short message before each stage.
    gain_batch : callable, optional
        ``K -> GainBatch`` (:mod:`flexjoint.design.kc_batch`) for the
        post-processed controller ``K``: the same loop as ``make_loop`` for
        every candidate gain at once, so the ``Kc`` search judges its grid in
        one batched call (same result; undecided gains and the chosen one
        are evaluated by ``make_loop``).

    Returns
    -------
    LoopDesign

    Examples
    --------
    >>> from flexjoint.design.config import default_config
    >>> from flexjoint.analysis.loops import velocity_loop
    >>> cfg = default_config()
    >>> Gp = cfg.velocity_plant()
    >>> Gv = minreal_ss(control.ss(Gp) * cfg.blocks.loop_gain)
    >>> v = design_loop("velocity", Gv, lambda K: (velocity_loop(Gp, K.to_ss(), cfg.blocks), None),
    ...                 cfg.velocity, cfg)
    >>> round(v.synthesis.gamma, 4)
    0.9724
    """
    progress = progress or (lambda _msg: None)
    log: list[str] = []
    progress(f"{name} loop: H-infinity synthesis ({cfg.solver})")
    W1m = spec.w1mod()
    try:
        # the study's W2 weights T and its W3 weights KS: python-control's w3, w2 slots
        res = mixsyn(Gsyn, W1m, spec.W3, spec.W2, solver=cfg.solver, relax=cfg.relax)
    except FlexjointError as exc:
        raise _in_loop(exc, f"{name} loop synthesis ({cfg.solver})") from exc
    log.append(
        f"synthesis ({res.solver}): gamma_opt = {res.gamma_opt:.6g}, achieved "
        f"||Tzw||inf = {res.gamma:.6g} (re-measured), closed loop internally stable"
    )
    log.extend(f"solver note: {n}" for n in res.notes)
    K0 = Zpk.from_lti(res.controller).canonical()
    progress(f"{name} loop: post-processing")
    try:
        simp = simplify_controller(K0, Gsyn, _steps(spec.post, K0))
    except FlexjointError as exc:
        raise FlexjointError(f"{name}.post: post-processing failed: {exc}") from exc
    for st in simp.steps:
        log.append(f"step {st.name}: {st.note}")
    fp = spec.post.fast_pole
    if fp is not None and not any(st.name == "replace_fast_pole" for st in simp.steps):
        fastest = max((abs(p) for p in K0.poles if p.imag == 0 and p.real < 0), default=0.0)
        log.append(
            f"post.fast_pole = {fp:g} not applied: the controller's fastest real pole "
            f"({fastest:.6g} rad/s) is not faster"
        )
    K = simp.controller
    if spec.post.kc_search is not None:
        progress(f"{name} loop: searching Kc")
        try:
            batch = gain_batch(K) if gain_batch is not None else None
        except (FlexjointError, ArithmeticError, ValueError, np.linalg.LinAlgError):
            batch = None  # the exact path judges every gain (same result, slower)
        kc, evs = _search_kc(make_loop, K, spec, log, name, batch)
    else:
        kc, evs = spec.post.kc, None
        log.append(f"Kc = {kc:g} (given)")
    Kf = Zpk(K.gain * kc, K.zeros, K.poles)
    if evs is None:
        evs = _evaluate_all(make_loop, Kf)
    for ev in evs:
        if ev.metrics is None or ev.margins is None:
            ev.loop.require_stable(f"{name} loop")
            raise FlexjointError(f"{name} loop: metrics could not be computed")
    ev = evs[0]
    _check_axis_margin(name, ev.loop, res, log)
    return LoopDesign(
        name=name,
        synthesis=res,
        simplify=simp,
        kc=kc,
        controller=Kf,
        loop=ev.loop,
        metrics=ev.metrics,
        margins=ev.margins,
        requirements=_worst_checks(spec, evs),
        log=tuple(log),
    )


def _check_axis_margin(name: str, loop: Loop, res: HinfResult, log: list[str]) -> None:
    """Log the loops' distance to the axis; refuse an output loop inside :data:`AXIS_MARGIN`."""
    v = res.verification
    log.append(
        f"synthesis closed loop: slowest pole at Re = {-getattr(v, 'axis_distance', np.nan):.3g} "
        f"rad/s ({getattr(v, 'stability_method', 'eigenvalues')})"
    )
    d = float(-np.max(loop.poles.real)) if loop.poles.size else math.inf
    log.append(
        f"{name} loop: slowest closed-loop pole at Re = {-d:.4g} rad/s "
        f"(stated margin {AXIS_MARGIN:g} rad/s)"
    )
    if d < AXIS_MARGIN:
        raise VerificationError(
            f"{name} loop: a closed-loop pole at Re = {-d:.3g} rad/s is closer to the imaginary "
            f"axis than the stated margin {AXIS_MARGIN:g} rad/s (design.job.AXIS_MARGIN); the "
            "post-processing left a near-cancellation: check the post steps or the weights"
        )


def _worst_checks(spec: LoopSpec, evs: list[_Eval]) -> dict[str, dict[str, Any]]:
    """The requirement checks of the worst evaluated loop, requirement by requirement."""
    out = _checks(spec, evs[0])
    for ev in evs[1:]:
        for k, v in _checks(spec, ev).items():
            if v["value"] > out[k]["value"]:
                out[k] = v
    return out


def design_nested(
    cfg: DesignConfig | None = None,
    progress: Progress | None = None,
    *,
    plant: control.LTI | None = None,
    velocity: LoopSpec | None = None,
    position: LoopSpec | None = None,
    blocks: LoopBlocks | None = None,
    link: control.LTI | None = None,
    solver: str = "central",
    relax: float = 1.02,
) -> NestedDesign:
    """Design the velocity loop, then the position loop around it.

    Either from a config (:func:`flexjoint.design.config.load_config` or
    :func:`~flexjoint.design.config.default_config`), or directly from a
    python-control ``plant`` (torque -> motor speed) and the two loops'
    :class:`~flexjoint.design.schema.LoopSpec`, without a TOML file.

    Parameters
    ----------
    cfg : DesignConfig, optional
        The whole design problem; give it, or ``plant``, ``velocity`` and ``position``.
    progress : callable, optional
        Called with a short message before each stage.
    plant : control.LTI, optional
        Torque [N m] -> motor speed [rad/s] plant (instead of ``cfg``).
    velocity, position : LoopSpec, optional
        The loops' weights, post-processing and requirements (with ``plant``).
    blocks : LoopBlocks, optional
        Loop blocks (with ``plant``; default ``LoopBlocks(Kt=1.0)``).
    link : control.LTI, optional
        Motor angle -> link angle (with ``plant``), for the link metrics.
    solver : str
        Synthesis solver (with ``plant``).
    relax : float
        The controller is built at ``relax`` times γ_opt (with ``plant``).

    Returns
    -------
    NestedDesign

    Raises
    ------
    SynthesisError
        A loop's H-infinity synthesis failed (e.g. no feasible γ); the message
        starts with the loop and solver, e.g. ``"velocity loop synthesis
        (central): ..."``.
    VerificationError
        A loop's controller failed its independent verification (same prefix).
    FlexjointError
        Any other failure of a stage (post-processing, metrics, bad weights).

    Examples
    --------
    >>> from flexjoint.design.config import default_config
    >>> d = design_nested(default_config())  # doctest: +SKIP
    >>> d.passed  # doctest: +SKIP
    True

    From a plant and loop specs (here the default's, on its own physics plant):

    >>> cfg = default_config()
    >>> d = design_nested(plant=cfg.velocity_plant(), velocity=cfg.velocity,
    ...                   position=cfg.position, blocks=cfg.blocks)  # doctest: +SKIP
    >>> round(d.position.kc, 3)  # doctest: +SKIP
    3.315
    """
    direct = (plant, velocity, position, blocks, link)
    if cfg is None:
        if plant is None or velocity is None or position is None:
            raise InputError("plant", "give a DesignConfig, or plant, velocity and position")
        cfg = DesignConfig(
            params=None,
            blocks=blocks if blocks is not None else LoopBlocks(Kt=1.0),
            velocity=velocity,
            position=position,
            solver=solver,
            relax=relax,
            plant=plant,
            link=link,
        )
    elif any(x is not None for x in direct):
        raise InputError("cfg", "give either a DesignConfig or plant/velocity/position, not both")
    elif not isinstance(cfg, DesignConfig):
        raise InputError("cfg", f"must be a DesignConfig, got {type(cfg).__name__}")
    return _design(cfg, progress)


def design_velocity(cfg: DesignConfig, progress: Progress | None = None) -> LoopDesign:
    """The velocity loop of :func:`design_nested` alone (synthesis, post-processing, Kc).

    Parameters
    ----------
    cfg : DesignConfig
        The design problem (its velocity loop and plant).
    progress : callable, optional
        Called with a short message before each stage.

    Returns
    -------
    LoopDesign

    Examples
    --------
    >>> from flexjoint.design.config import default_config
    >>> v = design_velocity(default_config())
    >>> v.kc, v.passed
    (1.2, True)
    """
    say = progress or (lambda _msg: None)
    Gp = cfg.velocity_plant()
    b = cfg.blocks
    Gv = minreal_ss(control.ss(Gp) * b.loop_gain)
    return design_loop(
        "velocity",
        Gv,
        lambda K: (velocity_loop(Gp, K.to_ss(), b), None),
        cfg.velocity,
        cfg,
        say,
    )


def _design(cfg: DesignConfig, progress: Progress | None) -> NestedDesign:
    say = progress or (lambda _msg: None)
    Gp = cfg.velocity_plant()
    b = cfg.blocks
    vel = design_velocity(cfg, say)
    Tv = minreal_ss(vel.loop.T)
    Gpos = control.series(Tv, integrator())
    Gpl = cfg.link_plant()
    scale = cfg.link_gain()
    Kv = vel.controller.to_ss()

    def full_loop(K: Zpk) -> tuple[Loop, control.StateSpace | None]:
        # position metrics from the full nested loop on the physics plant
        nl = nested_loop(Gp, Kv, K.to_ss(), b, Gpl=Gpl, link_scale=scale)
        return nl.position, nl.link if nl.stable else None

    Tv_full = vel.loop.T  # the velocity loop inside full_loop's nested loop
    link_block = (
        None if Gpl is None else control.series(control.ss(Gpl), control.ss([], [], [], [[scale]]))
    )

    def gain_batch(K: Zpk) -> GainBatch:
        # full_loop for every candidate gain at once (the Kc search's grid)
        return GainBatch(control.series(Tv_full, integrator()), K, link=link_block)

    pos = design_loop("position", Gpos, full_loop, cfg.position, cfg, say, gain_batch)
    say("nested loop: full state-space closed loop and link output")
    nl = nested_loop(Gp, Kv, pos.controller.to_ss(), b, Gpl=Gpl, link_scale=scale)
    link_m = step_metrics(nl.link) if nl.link is not None and nl.stable else None
    return NestedDesign(config=cfg, velocity=vel, position=pos, nested=nl, link_metrics=link_m)
