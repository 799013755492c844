"""Nested designs on a grid of link inertias, scheduled with the standard form (6.6).

:func:`design_schedule` runs, for a design config and a grid of ``Jl`` values
(default: the study's three poses of chapter 6):

1. the design job's velocity loop at every grid inertia
   (:func:`flexjoint.design.job.design_velocity`: synthesis, post-processing,
   ``Kc``, each verified as in the design job);
2. the standard form (6.6) *measured* on those designs
   (:func:`~flexjoint.schedule.standard_form.fit_standard_form`), with ``K(Jl)``
   tabulated; the scheduled velocity controller is the form at the current
   inertia (the plant inverse at that ``Jl``);
3. one position controller by the design job's synthesis on the position plant
   ``T_v/s`` (the same at every inertia with the plant inverse in the loop), its
   ``Kc`` searched so that the nested loop meets the position *and link*
   requirements at ``kc_points`` log-spaced inertias across the range at once.

Judging the result between and beyond the grid points is
:mod:`flexjoint.schedule.frozen`'s job (frozen checks on hundreds of inertias).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np

from ..analysis.loops import NestedLoop, integrator, nested_loop, velocity_loop
from ..design.job import LoopDesign, design_loop, design_velocity
from ..design.schema import DesignConfig
from ..errors import FlexjointError, InputError, check_positive, with_context
from ..lti import minreal_ss
from ..models import MotorLinkParams, motor_to_link_ss, motorlink_ss
from ..zpk import Zpk
from .interpolated import InterpolatedFamily, fit_interpolated
from .standard_form import INTERPOLATIONS, StandardForm, fit_standard_form

__all__ = [
    "FAMILIES",
    "JL_STUDY",
    "ScheduleSettings",
    "ScheduledDesign",
    "design_schedule",
]

Progress = Callable[[str], None]
#: The study's three poses of axis 1 (chapter 6): Jl,min, Jl,med, Jl,max [kg m^2].
JL_STUDY = (122.082355609927, 463.214956910686, 1647.77302847327)
#: Scheduled families: the study's standard form (6.6) (the default: the plant
#: inverse exact at every inertia, no fit) and the general interpolated family
#: (point designs' coefficients affine in 1/Jl, :mod:`.interpolated`). On the
#: default config they agree to 3.4e-5 relative in frequency response; the
#: interpolated fit leaves a 4.5e-6 coefficient residual at the grid.
FAMILIES = ("standard", "interpolated")


@dataclass(frozen=True)
class ScheduleSettings:
    """How the inertia schedule is designed and checked.

    Parameters
    ----------
    grid : tuple of float
        Design inertias [kg m^2] (at least one; sorted on construction).
    jl_range : tuple of float, optional
        The operating range ``(Jl_min, Jl_max)``; default the grid's ends. It
        must lie inside the grid's span (the gain table does not extrapolate).
    family : str
        The scheduled controller family (:data:`FAMILIES`).
    interpolation : str
        How ``K(Jl)`` is interpolated
        (:data:`~flexjoint.schedule.standard_form.INTERPOLATIONS`).
    kc_points : int
        Inertias (log-spaced over the range, ends included) at which the
        position Kc search requires every position and link requirement.
    check_points : int
        Inertias of the frozen check (:mod:`flexjoint.schedule.frozen`).
    position_remove_pairs_below : float, optional
        Overrides the position loop's ``post.remove_pairs_below`` (rad/s): the
        synthesised position controller's slow lag pairs make a slow overshoot
        tail; ``None`` keeps the config's value.

    Examples
    --------
    >>> ScheduleSettings().grid
    (122.082355609927, 463.214956910686, 1647.77302847327)
    >>> ScheduleSettings(grid=(500.0, 200.0)).range
    (200.0, 500.0)
    """

    grid: tuple[float, ...] = JL_STUDY
    jl_range: tuple[float, float] | None = None
    family: str = "standard"
    interpolation: str = "linear-inv"
    kc_points: int = 3
    check_points: int = 500
    position_remove_pairs_below: float | None = 1.0

    def __post_init__(self) -> None:
        try:
            grid = tuple(sorted(float(x) for x in self.grid))
        except (TypeError, ValueError):
            raise InputError(
                "schedule.grid", f"must be a list of inertias, got {self.grid!r}"
            ) from None
        if not grid:
            raise InputError("schedule.grid", "needs at least one inertia")
        for i, x in enumerate(grid):
            check_positive(f"schedule.grid[{i}]", x)
        if len(set(grid)) != len(grid):
            raise InputError("schedule.grid", "inertias must be distinct")
        object.__setattr__(self, "grid", grid)
        if self.jl_range is not None:
            lo, hi = (float(x) for x in self.jl_range)
            if not (grid[0] * (1 - 1e-12) <= lo < hi <= grid[-1] * (1 + 1e-12)):
                raise InputError(
                    "schedule.jl_range",
                    f"must satisfy {grid[0]:g} <= low < high <= {grid[-1]:g} (the grid's span)",
                )
            object.__setattr__(self, "jl_range", (lo, hi))
        if self.family not in FAMILIES:
            raise InputError("schedule.family", f"must be one of {list(FAMILIES)}")
        if self.interpolation not in INTERPOLATIONS:
            raise InputError("schedule.interpolation", f"must be one of {list(INTERPOLATIONS)}")
        for name, lo, hi in (("kc_points", 1, 200), ("check_points", 2, 1_000_000)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise InputError(f"schedule.{name}", f"must be an integer in [{lo}, {hi}]")
        if self.position_remove_pairs_below is not None:
            check_positive("schedule.position_remove_pairs_below", self.position_remove_pairs_below)

    @property
    def range(self) -> tuple[float, float]:
        """The operating range ``(Jl_min, Jl_max)`` [kg m^2]."""
        return self.jl_range if self.jl_range is not None else (self.grid[0], self.grid[-1])

    def kc_inertias(self) -> np.ndarray:
        """The inertias the position Kc search judges (log-spaced, ends included)."""
        lo, hi = self.range
        return np.geomspace(lo, hi, self.kc_points) if self.kc_points > 1 else np.array([lo])


@dataclass(frozen=True)
class ScheduledDesign:
    """A nested design that follows the link inertia.

    Parameters
    ----------
    config : DesignConfig
        The nominal design config (its ``params.Jl`` is the reference inertia).
    settings : ScheduleSettings
        The grid, the family, the interpolation.
    points : tuple of LoopDesign
        The velocity designs at the grid inertias (verified).
    form : StandardForm
        The scheduled velocity controller.
    position : LoopDesign
        The position controller (one for the whole range).
    log : tuple of str
        What was designed and decided.

    Examples
    --------
    >>> s = design_schedule(None)  # doctest: +SKIP
    >>> s.nested_at(1000.0).stable  # doctest: +SKIP
    True
    """

    config: DesignConfig
    settings: ScheduleSettings
    points: tuple[LoopDesign, ...]
    form: StandardForm
    position: LoopDesign
    log: tuple[str, ...] = field(default_factory=tuple)
    interpolated: InterpolatedFamily | None = None

    @property
    def velocity_family(self) -> StandardForm | InterpolatedFamily:
        """The scheduled velocity controller of the chosen family (both give
        ``controller(params)`` and ``affine_controller(params)``)."""
        if self.settings.family == "interpolated":
            assert self.interpolated is not None
            return self.interpolated
        return self.form

    def with_position_gain(self, factor: float, note: str = "") -> ScheduledDesign:
        """The same schedule with the position controller's gain times ``factor``.

        The position loop's reported metrics, margins and requirement checks are
        recomputed on the nested loop at the reference inertia.

        Parameters
        ----------
        factor : float
            Gain factor (> 0).
        note : str, optional
            Why (appended to the position loop's log).

        Returns
        -------
        ScheduledDesign

        Examples
        --------
        >>> s = design_schedule(None)  # doctest: +SKIP
        >>> s.with_position_gain(0.9).position.kc / s.position.kc  # doctest: +SKIP
        0.9
        """
        from ..analysis.metrics import loop_margins, step_metrics

        f = check_positive("factor", factor)
        K = self.position.controller
        Kf = Zpk(K.gain * f, K.zeros, K.poles)
        pos = dataclasses.replace(self.position, controller=Kf, kc=self.position.kc * f)
        new = dataclasses.replace(self, position=pos)
        Jref = self.config.params.Jl
        lo, hi = self.settings.range
        nl = new.nested_at(Jref if lo <= Jref <= hi else math.sqrt(lo * hi))
        m = step_metrics(minreal_ss(nl.position.T))
        spec = self.config.position
        req = spec.requirements.check(m)
        if spec.link_requirements is not None and nl.link is not None:
            lm = step_metrics(minreal_ss(nl.link))
            req.update({f"link_{k}": v for k, v in spec.link_requirements.check(lm).items()})
        pos = dataclasses.replace(
            pos,
            loop=nl.position,
            metrics=m,
            margins=loop_margins(minreal_ss(nl.position.L)),
            requirements=req,
            log=pos.log + ((f"Kc x {f:.6g} = {pos.kc:.6g}: {note}",) if note else ()),
        )
        log = self.log + ((f"position Kc x {f:.6g} = {pos.kc:.6g}: {note}",) if note else ())
        return dataclasses.replace(new, position=pos, log=log)

    def params_at(self, Jl: float) -> MotorLinkParams:
        """The nominal joint at inertia ``Jl`` [kg m^2] (inside the scheduled range)."""
        lo, hi = self.settings.range
        Jl = check_positive("Jl", Jl)
        if not lo * (1 - 1e-9) <= Jl <= hi * (1 + 1e-9):
            raise InputError("Jl", f"must lie in the scheduled range [{lo:g}, {hi:g}] kg m^2")
        return dataclasses.replace(self.config.params, Jl=float(Jl))

    def velocity_controller(self, Jl: float) -> Zpk:
        """The frozen scheduled velocity controller at ``Jl`` (Kc included)."""
        return self.velocity_family.controller(self.params_at(Jl))

    def nested_at(self, Jl: float, params: MotorLinkParams | None = None) -> NestedLoop:
        """The nested loop with the controllers frozen at ``Jl``.

        ``params`` (default: the nominal joint at ``Jl``) is the plant the loop is
        closed on, e.g. a corner of an uncertainty box; the controller still
        follows ``Jl``.
        """
        p = params if params is not None else self.params_at(Jl)
        return nested_loop(
            motorlink_ss(p, "qm_dot"),
            self.velocity_controller(Jl).to_ss(),
            self.position.controller.to_ss(),
            self.config.blocks,
            Gpl=motor_to_link_ss(p),
            link_scale=p.Kr,
        )


def _position_plant(cfg: DesignConfig, form: Any, Jl: float) -> control.StateSpace:
    p = dataclasses.replace(cfg.params, Jl=Jl)
    Gp = motorlink_ss(p, "qm_dot")
    Tv = minreal_ss(velocity_loop(Gp, form.controller(p).to_ss(), cfg.blocks).T)
    return control.series(Tv, integrator())


def design_schedule(
    cfg: DesignConfig | None,
    settings: ScheduleSettings | None = None,
    progress: Progress | None = None,
) -> ScheduledDesign:
    """Design the velocity loop on an inertia grid, schedule it, design one position loop.

    Parameters
    ----------
    cfg : DesignConfig or None
        The design config (``None``: the built-in default,
        :func:`flexjoint.design.config.default_config`). Its ``params.Jl`` is the
        reference inertia of the position design and must lie in the range.
    settings : ScheduleSettings, optional
        Grid, family, interpolation, Kc-search inertias.
    progress : callable, optional
        Called with a short message before each stage.

    Returns
    -------
    ScheduledDesign

    Raises
    ------
    InputError
        Bad settings or a reference inertia outside the range.
    FlexjointError
        A point design failed (the message names the inertia), the designs do
        not share the standard form, or no position gain meets the
        requirements over the range.

    Examples
    --------
    >>> s = design_schedule(None)  # doctest: +SKIP
    >>> [round(g) for g in s.form.gains]  # doctest: +SKIP
    [20857, 20857, 20857]
    """
    from ..design.config import default_config

    say = progress or (lambda _msg: None)
    cfg = default_config() if cfg is None else cfg
    st = settings or ScheduleSettings()
    if cfg.params is None:
        raise InputError("plant", "the schedule needs the physical joint parameters")
    lo, hi = st.range
    Jref = cfg.params.Jl
    if not lo <= Jref <= hi:
        Jref = math.sqrt(lo * hi)
    log = [f"operating range Jl in [{lo:g}, {hi:g}] kg m^2; design grid {list(st.grid)}"]
    points = []
    for Jl in st.grid:
        say(f"velocity loop at Jl = {Jl:g} kg m^2")
        ci = dataclasses.replace(cfg, params=dataclasses.replace(cfg.params, Jl=Jl))
        try:
            points.append(design_velocity(ci))
        except FlexjointError as exc:
            raise with_context(exc, f"velocity design at Jl = {Jl:g} kg m^2") from exc
        log.append(f"velocity at Jl = {Jl:g}: gamma = {points[-1].synthesis.gamma:.6g}")
    pairs = [
        (dataclasses.replace(cfg.params, Jl=Jl), d.controller)
        for Jl, d in zip(st.grid, points, strict=True)
    ]
    form = fit_standard_form(pairs, interpolation=st.interpolation)
    interp = fit_interpolated(pairs)
    family = interp if st.family == "interpolated" else form
    g = np.asarray(form.gains)
    log.append(
        "standard form (6.6) measured on the point designs: zero "
        f"{list(np.round(form.zeros, 6))}, poles {list(np.round(form.poles, 6))}, "
        f"K = {[float(f'{x:.6g}') for x in g]} (spread {(g.max() - g.min()) / g.mean():.2e})"
    )
    log.append(
        f"interpolated family: coefficients affine in 1/Jl, fit residual {interp.residual:.2e} "
        f"(relative, at the grid); scheduled family: {st.family}"
    )
    spec = cfg.position
    if st.position_remove_pairs_below is not None:
        spec = dataclasses.replace(
            spec,
            post=dataclasses.replace(spec.post, remove_pairs_below=st.position_remove_pairs_below),
        )
    Gpos = _position_plant(cfg, family, Jref)
    inertias = [Jref] + [float(x) for x in st.kc_inertias()]
    plants = []
    for Jl in inertias:
        p = dataclasses.replace(cfg.params, Jl=Jl)
        Gp = motorlink_ss(p, "qm_dot")
        plants.append((p, Gp, family.controller(p).to_ss(), motor_to_link_ss(p)))

    def loops(K: Zpk) -> list:
        out = []
        for p, Gp, Kv, Gpl in plants:
            nl = nested_loop(Gp, Kv, K.to_ss(), cfg.blocks, Gpl=Gpl, link_scale=p.Kr)
            out.append((nl.position, nl.link if nl.stable else None))
        return out

    say(f"position loop on T_v/s, Kc judged at {len(inertias)} inertias")
    pos = design_loop("position", Gpos, loops, spec, cfg, say)
    log.append(
        f"position loop: gamma = {pos.synthesis.gamma:.6g}, Kc = {pos.kc:.6g}, judged at "
        f"Jl = {[float(f'{x:.6g}') for x in inertias]} (the first is the reference)"
    )
    return ScheduledDesign(
        config=cfg,
        settings=st,
        points=tuple(points),
        form=form,
        position=pos,
        log=tuple(log),
        interpolated=interp,
    )
