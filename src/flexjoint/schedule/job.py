"""The schedule job: design on the inertia grid, verify between the points, certify, write.

:func:`run_schedule` is what ``flexjoint schedule`` runs:

1. :func:`~flexjoint.schedule.design.design_schedule` (point designs, the
   standard form (6.6), one position controller judged over the range);
2. the frozen-inertia check on ``check_points`` log-spaced inertias, and over
   the uncertainty box (:mod:`.frozen`);
3. the moving-inertia certificate (:mod:`.closed_loop`: a common Lyapunov
   function, else the largest certified rate; the L2 gain from the load torque);
4. time runs with ``Jl`` moving at the certified rate during a step and a ramp,
   torque limit on (:mod:`.moving`).

:func:`schedule_file` turns the result into the ``schedule.json`` content.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ..controller_file import PLANT_PARAMETERS, BlocksRecord, PlantRecord
from ..design.output import loop_controller
from ..design.schema import Requirements
from .config import ScheduleConfig
from .design import ScheduledDesign, design_schedule
from .file import ScheduleFile

__all__ = [
    "TABLE51_BOX",
    "ScheduleRun",
    "robust_position_gain",
    "run_schedule",
    "schedule_file",
]

Progress = Callable[[str], None]
#: The uncertainty box of the frozen check: Table 5.1 without its Jl row (the
#: schedule covers Jl) and without the wide Kt ± 30 % row.
TABLE51_BOX = {
    "Jm": {"rel": 0.05},
    "Kt": {"rel": 0.05},
    "Kr": {"rel": 0.10},
    "d": {"rel": 0.30},
    "fm": {"rel": 0.10},
    "f": {"low": 0.05, "high": 0.1},
}
#: Step amplitude [rad] and ramp speed [rad/s] of the moving-inertia runs: a unit
#: step, for which the linear loop asks more than the ±25 N m the motor gives, so
#: the run crosses the range with the torque limit active.
MOVING_STEP = 1.0
#: Relative width of the certified-rate bracket (each step is an LMI solve of a
#: few seconds; the result is the bracket's certified lower end).
CERTIFICATE_RTOL = 0.5
#: p points of the rate LMIs in the job (the re-check then covers 64 points per
#: grid step with the curvature bound): 5 points certified |p'| <= 4.7e-4 in
#: 17 s, 17 points 6.7e-4 in 30-40 s on the default design; the job takes the
#: faster, more conservative certificate to stay within its time budget.
CERTIFICATE_GRID = 5
#: The certificate's first guess: p = 1/Jl crossing its range in this many seconds.
CERTIFICATE_GUESS_S = 4.0
#: Longest moving-inertia run [s] (a slower certified rate sweeps part of the range).
MAX_MOVING_DURATION = 60.0
#: Inertias of the quick nominal check inside the robust Kc refinement.
ROBUST_NOMINAL_POINTS = 40
#: Halvings of the log-gain bracket in the robust Kc refinement.
ROBUST_STEPS = 6
MOVING_RAMP_SPEED = 0.5


@dataclass(frozen=True)
class ScheduleRun:
    """Everything ``flexjoint schedule`` computed.

    Parameters
    ----------
    config : ScheduleConfig
        The design config and its ``[schedule]`` table.
    design : ScheduledDesign
        The scheduled design.
    frozen : FrozenCheck
        The frozen check on the nominal joint at ``check_points`` inertias.
    box : FrozenCheck or None
        The frozen check over the uncertainty box (corners × inertias).
    certificate : ScheduleCertificate
        The moving-inertia certificate.
    moving : tuple of MovingRun
        Time runs with ``Jl`` moving (step, ramp).
    timings : dict
        Wall-clock seconds per stage.

    Examples
    --------
    >>> r = run_schedule()  # doctest: +SKIP
    >>> r.passed  # doctest: +SKIP
    True
    """

    config: ScheduleConfig
    design: ScheduledDesign
    frozen: Any
    box: Any
    certificate: Any
    moving: tuple[Any, ...] = ()
    timings: dict[str, float] = field(default_factory=dict)

    def checks(self) -> dict[str, bool]:
        """Each verdict: frozen nominal, frozen box, certificate, moving runs."""
        lim = 25.0
        out = {
            "frozen check (nominal joint)": bool(self.frozen.passed()),
            "certificate (moving inertia)": bool(self.certificate.certified),
        }
        if self.box is not None:
            out["frozen check (uncertainty box)"] = bool(self.box.passed())
        for m in self.moving:
            out[f"moving-inertia {m.reference} run"] = bool(
                m.bounded and m.peak_torque <= lim * (1 + 1e-9)
            )
        return out

    @property
    def passed(self) -> bool:
        """Every check met."""
        return all(self.checks().values())

    def summary(self) -> list[str]:
        """The lines ``flexjoint schedule`` prints."""
        d = self.design
        f = d.form
        lo, hi = d.settings.range
        out = [
            f"schedule over Jl in [{lo:.6g}, {hi:.6g}] kg m^2 ({hi / lo:.3g}x), "
            f"{len(d.points)} velocity designs, family {d.settings.family}",
            f"standard form (6.6): zero {list(f.zeros)}, poles {list(f.poles)}, "
            f"K = {[float(f'{g:.6g}') for g in f.gains]}; position Kc = {d.position.kc:.5g}",
        ]
        out += [f"frozen (nominal): {line}" for line in self.frozen.summary()]
        if self.box is not None:
            out += [f"frozen (box): {line}" for line in self.box.summary()]
        out += [f"certificate: {line}" for line in self.certificate.summary()]
        for m in self.moving:
            out += [f"moving: {line}" for line in m.summary()]
        t = ", ".join(f"{k} {v:.1f} s" for k, v in self.timings.items())
        out.append(f"timings: {t}")
        for name, ok in self.checks().items():
            out.append(f"check {name}: {'met' if ok else 'MISSED'}")
        return out

    def verification(self) -> dict[str, Any]:
        """The summaries written into ``schedule.json`` (information)."""
        return {
            "frozen_check": self.frozen.summary(),
            "frozen_check_box": self.box.summary() if self.box is not None else None,
            "certificate": self.certificate.summary(),
            "moving": [line for m in self.moving for line in m.summary()],
            "checks": self.checks(),
        }


def schedule_file(
    sched: ScheduledDesign, verification: dict[str, Any] | None = None
) -> ScheduleFile:
    """The ``schedule.json`` content of a scheduled design.

    Parameters
    ----------
    sched : ScheduledDesign
        The design (:func:`~flexjoint.schedule.design.design_schedule`).
    verification : dict, optional
        Summaries of the checks (frozen check, certificate, moving runs).

    Returns
    -------
    ScheduleFile

    Examples
    --------
    >>> from flexjoint.schedule.design import design_schedule
    >>> sf = schedule_file(design_schedule(None))  # doctest: +SKIP
    >>> sf.range  # doctest: +SKIP
    (122.082355609927, 1647.77302847327)
    """
    cfg = sched.config
    b = cfg.blocks
    p = cfg.params
    return ScheduleFile(
        name=cfg.name,
        family=sched.settings.family,
        range=sched.settings.range,
        form=sched.form,
        position=loop_controller(sched.position),
        blocks=BlocksRecord(Kt=b.Kt, Kt_note=b.Kt_note, Gs=b.Gs, Gf=b.Gf, Gr=b.Gr, Kd=b.Kd),
        plant=PlantRecord(
            model=(
                "motor-link model (4.1-4.2); Jl is the scheduling variable (this value: the "
                "reference inertia of the position design)"
            ),
            parameter_set=cfg.parameter_set,
            parameters={k: getattr(p, k) for k in PLANT_PARAMETERS},
        ),
        points=tuple(
            (float(jl), loop_controller(d))
            for jl, d in zip(sched.settings.grid, sched.points, strict=True)
        ),
        verification=dict(verification or {}),
    )


def run_schedule(
    config: ScheduleConfig | None = None, *, progress: Progress | None = None
) -> ScheduleRun:
    """Design, verify, certify and simulate a schedule over the inertia range.

    Parameters
    ----------
    config : ScheduleConfig, optional
        From :func:`flexjoint.schedule.config.load_schedule_config`; default the
        built-in config over the study's inertia range.
    progress : callable, optional
        Called with a short message before each stage.

    Returns
    -------
    ScheduleRun

    Examples
    --------
    >>> r = run_schedule()  # doctest: +SKIP
    >>> r.certificate.certified  # doctest: +SKIP
    True
    """
    from ..robustness.uncertain import UncertainBox
    from .closed_loop import certify_schedule
    from .config import load_schedule_config
    from .frozen import frozen_check
    from .moving import p_ramp_profile, ramp_profile, simulate_moving

    say = progress or (lambda _msg: None)
    cfg = config if config is not None else load_schedule_config()
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    sched = design_schedule(cfg.design, cfg.settings, say)
    b = None
    if cfg.box:
        b = UncertainBox.from_spec(cfg.design.params, cfg.design.blocks.Kt, TABLE51_BOX)
        sched = robust_position_gain(sched, b, cfg.box_jl_points, say)
    timings["design"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    say(f"frozen check at {cfg.settings.check_points} inertias")
    frozen = frozen_check(sched)
    box = None
    if b is not None:
        say(f"frozen check over the uncertainty box x {cfg.box_jl_points} inertias")
        box = frozen_check(sched, box=b, box_jl_points=cfg.box_jl_points)
    timings["frozen check"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    say("moving-inertia certificate")
    lo, hi = sched.settings.range
    # first guess of |p'|: the whole range of p in CERTIFICATE_GUESS_S seconds
    guess = (1 / lo - 1 / hi) / CERTIFICATE_GUESS_S
    cert = certify_schedule(
        sched, rtol=CERTIFICATE_RTOL, curve=(0.0, 1.0), start=guess, grid=CERTIFICATE_GRID
    )
    timings["certificate"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    runs: list[Any] = []
    if cfg.moving_rate > 0:  # a stated |dJl/dt|, Jl linear in time
        prof = ramp_profile(hi, lo, cfg.moving_rate, 0.0, back=True)
        travel = (hi - lo) / cfg.moving_rate
    elif cert.certified:
        # at the certified |p'| (p = 1/Jl linear in time); any rate: across in 0.5 s
        p_rate = cert.p_rate if math.isfinite(cert.p_rate) else (1 / lo - 1 / hi) / 0.5
        prof = p_ramp_profile(hi, lo, p_rate, 0.0, back=True)
        travel = (1 / lo - 1 / hi) / p_rate
    else:
        prof = None
    if prof is not None:
        say(f"moving inertia: {prof.description}")
        duration = 2 * travel + 1.0
        if duration > MAX_MOVING_DURATION:  # a very slow certified rate: a partial sweep
            duration = MAX_MOVING_DURATION
            say(f"  the sweep at that rate takes {2 * travel:.3g} s; simulating {duration:g} s")
        for ref, amp in (("step", MOVING_STEP), ("ramp", MOVING_RAMP_SPEED)):
            runs.append(
                simulate_moving(sched, prof, reference=ref, amplitude=amp, duration=duration)
            )
    timings["moving runs"] = time.perf_counter() - t0
    return ScheduleRun(cfg, sched, frozen, box, cert, tuple(runs), timings)


def robust_position_gain(
    sched: ScheduledDesign, box: Any, box_jl_points: int = 9, progress: Progress | None = None
) -> ScheduledDesign:
    """Lower the position gain until the frozen check passes over the box too.

    The Kc search of :func:`~flexjoint.schedule.design.design_schedule` judges the
    nominal joint; with the other parameters uncertain (``box``) the link can
    overshoot more at the heavy end. If the box check fails, the position gain
    is bisected (in log, :data:`ROBUST_STEPS` halvings of ``[0.25, 1]`` x Kc) for
    the largest factor whose batched frozen check passes on every box corner x
    ``box_jl_points`` inertias *and* on :data:`ROBUST_NOMINAL_POINTS` nominal
    inertias; the verdicts of the full checks come afterwards, from
    :func:`run_schedule`.

    Parameters
    ----------
    sched : ScheduledDesign
        The nominal design.
    box : UncertainBox
        The other parameters' box (no ``Jl`` row).
    box_jl_points : int
        Inertias per corner.
    progress : callable, optional
        Receives progress messages.

    Returns
    -------
    ScheduledDesign
        ``sched`` itself when the box already passes, else the refined design
        (its log says so). If no factor in the bracket passes, the smallest tried.

    Examples
    --------
    >>> from flexjoint.robustness.uncertain import UncertainBox
    >>> s = design_schedule(None)  # doctest: +SKIP
    >>> b = UncertainBox.from_spec(s.config.params, 1.0536, TABLE51_BOX)  # doctest: +SKIP
    >>> robust_position_gain(s, b).position.kc <= s.position.kc  # doctest: +SKIP
    True
    """
    import numpy as np

    from .frozen import frozen_check

    say = progress or (lambda _msg: None)
    lo_jl, hi_jl = sched.settings.range
    nominal = np.geomspace(lo_jl, hi_jl, ROBUST_NOMINAL_POINTS)

    spec = sched.config.position
    over = Requirements(overshoot_max=spec.requirements.overshoot_max)
    link_over = (
        Requirements(overshoot_max=spec.link_requirements.overshoot_max)
        if spec.link_requirements is not None
        else None
    )

    def ok(s: ScheduledDesign, only_overshoot: bool = False) -> tuple[bool, list[str]]:
        req = (over, link_over) if only_overshoot else (None, None)
        fb = frozen_check(s, box=box, box_jl_points=box_jl_points)
        fn = frozen_check(s, nominal)
        why = fb.failures(*req) + fn.failures(*req)
        return not why, why

    good, why = ok(sched)
    if good:
        return sched
    say(f"position Kc: the box check fails ({'; '.join(why)[:120]}); lowering Kc")
    # a lower gain lowers every overshoot and lengthens the rise time: bisect for the
    # largest factor whose overshoots pass everywhere; the full checks follow
    lo, hi = 0.25, 1.0
    best = None
    if ok(sched.with_position_gain(lo), True)[0]:
        best = lo
        for _ in range(ROBUST_STEPS):
            mid = math.sqrt(lo * hi)
            if ok(sched.with_position_gain(mid), True)[0]:
                lo = best = mid
            else:
                hi = mid
    f = best if best is not None else 1.0
    note = (
        "lowered so that every overshoot passes over the uncertainty box "
        f"(every corner x {box_jl_points} inertias) and the range"
        if best is not None
        else "no factor >= 0.25 makes the overshoots pass over the box; Kc kept"
    )
    return sched.with_position_gain(f, note)
