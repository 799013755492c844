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

from typing import Any

from ..controller_file import BlocksRecord, LoopController, PlantRecord, PostStep, SynthesisRecord
from ..design.job import LoopDesign
from .design import ScheduledDesign
from .file import ScheduleFile

__all__ = ["schedule_file"]


def _loop_controller(name: str, ld: LoopDesign) -> LoopController:
    return LoopController(
        loop=name,
        zpk=ld.controller,
        kc=ld.kc,
        synthesis=SynthesisRecord(
            solver=ld.synthesis.solver,
            gamma_opt=ld.synthesis.gamma_opt,
            gamma_achieved=ld.synthesis.gamma,
            order=ld.synthesis.controller.nstates,
            notes=tuple(ld.synthesis.notes),
        ),
        post_processing=tuple(PostStep(s.name, s.note) for s in ld.simplify.steps),
    )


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
        position=_loop_controller("position", sched.position),
        blocks=BlocksRecord(Kt=b.Kt, Kt_note=b.Kt_note, Gs=b.Gs, Gf=b.Gf, Gr=b.Gr, Kd=b.Kd),
        plant=PlantRecord(
            model=(
                "motor-link model (4.1-4.2); Jl is the scheduling variable (this value: the "
                "reference inertia of the position design)"
            ),
            parameter_set=cfg.parameter_set,
            parameters={k: getattr(p, k) for k in ("Jm", "Jl", "fm", "f", "K", "Kr", "d")},
        ),
        points=tuple(
            (float(jl), _loop_controller("velocity", d))
            for jl, d in zip(sched.settings.grid, sched.points, strict=True)
        ),
        verification=dict(verification or {}),
    )
