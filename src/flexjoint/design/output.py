"""Files of a design run: ``controller.json``, ``metrics.json``, figures, ``report.html``.

Everything is rendered in memory first, then written to temporary files which
are renamed into place only when all of them are complete
(:func:`flexjoint.fileio.atomic_write_files`): a failing run leaves the previous
set of files, never a half-written file or a mixed set.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import control

from ..analysis.loops import integrator
from ..controller_file import PLANT_PARAMETERS, LoopController
from ..fileio import atomic_write_files, json_ready, lti_to_dict
from ..lti import minreal_ss
from ..shaping.specs import loci_peaks
from .job import LoopDesign, NestedDesign

__all__ = [
    "controller_record",
    "design_figures",
    "loop_controller",
    "metrics_record",
    "write_design",
]


def loop_controller(ld: LoopDesign) -> LoopController:
    """One designed loop in the ``controller.json`` loop layout (Kc included).

    Parameters
    ----------
    ld : LoopDesign
        A loop of :func:`flexjoint.design.job.design_nested` (or of a schedule).

    Returns
    -------
    LoopController
        zpk, its balanced ``ss``, ``kc``, the synthesis record, the post-processing.

    Examples
    --------
    >>> from flexjoint.design.config import default_config
    >>> from flexjoint.design.job import design_velocity
    >>> loop_controller(design_velocity(default_config())).kc
    1.2
    """
    from ..controller_file import PostStep, SsRecord, SynthesisRecord

    K = ld.controller
    ss = lti_to_dict(K.to_ss())["ss"]
    return LoopController(
        loop=ld.name,
        zpk=K,
        ss=SsRecord(ss["A"], ss["B"], ss["C"], ss["D"]),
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


def controller_record(d: NestedDesign) -> dict[str, Any]:
    """The content of ``controller.json`` (:mod:`flexjoint.controller_file`, version 1).

    ``zpk`` holds the gain and the roots as ``[re, im]`` pairs, ``ss`` a
    minimal, diagonally scaled realisation; ``blocks`` the fixed loop blocks used.
    Schema: ``docs/controller-file.md``.

    Parameters
    ----------
    d : NestedDesign
        A design (:func:`flexjoint.design.job.design_nested`).

    Returns
    -------
    dict
        JSON-ready object, ``format`` and ``version`` first
        (:func:`flexjoint.controller_file.controller_file_record`).

    Examples
    --------
    A nested design takes several seconds, too slow for a doctest:

    >>> from flexjoint.design.config import default_config
    >>> from flexjoint.design.job import design_nested
    >>> rec = controller_record(design_nested(default_config()))  # doctest: +SKIP
    >>> rec["format"], "velocity" in rec, "position" in rec  # doctest: +SKIP
    ('flexjoint.controller', True, True)
    """
    from ..controller_file import (
        CONVENTIONS,
        BlocksRecord,
        ControllerFile,
        PlantRecord,
        controller_file_record,
    )

    b = d.config.blocks
    p = d.config.params
    cf = ControllerFile(
        name=d.config.name,
        conventions=CONVENTIONS,
        loops={"velocity": loop_controller(d.velocity), "position": loop_controller(d.position)},
        blocks=BlocksRecord(Kt=b.Kt, Kt_note=b.Kt_note, Gs=b.Gs, Gf=b.Gf, Gr=b.Gr, Kd=b.Kd),
        plant=None
        if p is None
        else PlantRecord(
            model=(
                "motor-link model (4.1-4.2): Jm qm'' = um - fm qm' - Tl/Kr, Jl q'' = -f q' + Tl, "
                "Tl = K (qm/Kr - q) + d (qm'/Kr - q'); K, d, f act on the link side; SI units "
                "(kg m^2, N m/rad, N m s/rad); input um [N m], velocity loop output qm' [rad/s], "
                "position loop output qm [rad], link angle q [rad]"
            ),
            parameter_set=d.config.parameter_set,
            parameters={k: getattr(p, k) for k in PLANT_PARAMETERS},
        ),
    )
    return controller_file_record(cf)


def _loop_metrics(ld: LoopDesign, T: control.LTI | None = None) -> dict[str, Any]:
    from ..analysis.metrics import step_metrics

    m = ld.metrics if T is None else step_metrics(T)
    mg = ld.margins.to_dict()
    return {
        "stable": ld.loop.stable,
        "step": m.to_dict(),
        "overshoot": m.overshoot,
        "rise_time": m.rise_time,
        "settling_time_5pct": m.settling_times.get(0.05),
        "settling_time_2pct": m.settling_times.get(0.02),
        "gamma": ld.synthesis.gamma,
        "gamma_opt": ld.synthesis.gamma_opt,
        "crossover_frequency": mg["omega_c"],
        "gain_margin_dB": mg["gain_margin_dB"],
        "phase_margin_deg": mg["phase_margin"],
        "margins": mg,
        "requirements": ld.requirements,
        "slowest_closed_loop_pole": _slowest(ld.loop.poles),
        "passed": ld.passed,
        "kc": ld.kc,
        "log": list(ld.log),
    }


def _slowest(poles: Any) -> list[float] | None:
    """The closed-loop pole closest to the imaginary axis, ``[re, im]``: a slow
    mode the reference step may hide (e.g. a cancelled plant pole that still
    shows in the response to a torque disturbance)."""
    import numpy as np

    p = np.asarray(poles, dtype=complex)
    if p.size == 0:
        return None
    k = int(np.argmax(p.real))
    return [float(p[k].real), float(p[k].imag)]


def metrics_record(d: NestedDesign) -> dict[str, Any]:
    """The content of ``metrics.json`` (per loop, with definitions).

    The position-loop step metrics are those of the full nested closed loop
    (every block's states, physics plant), not of a reduced model.

    Parameters
    ----------
    d : NestedDesign
        A design (:func:`flexjoint.design.job.design_nested`).

    Returns
    -------
    dict
        ``velocity`` and ``position`` (step metrics, γ, margins, requirement
        checks, design log), ``nested_stable``, ``passed``, ``definitions`` of
        every metric and, when the design has a link model, ``link`` (the link
        angle's step metrics).

    Examples
    --------
    A nested design takes several seconds, too slow for a doctest:

    >>> from flexjoint.design.config import default_config
    >>> from flexjoint.design.job import design_nested
    >>> rec = metrics_record(design_nested(default_config()))  # doctest: +SKIP
    >>> rec["passed"], rec["nested_stable"], rec["velocity"]["stable"]  # doctest: +SKIP
    (True, True, True)
    """
    rec = {
        "velocity": _loop_metrics(d.velocity),
        "position": _loop_metrics(d.position, d.nested.position.T),
        "nested_stable": d.nested.stable,
        "passed": d.passed,
        "definitions": {
            **d.velocity.metrics.definitions,
            **d.velocity.margins.definitions,
            "gamma": "achieved ||Tzw||inf of the synthesis closed loop, re-measured independently",
            "slowest_closed_loop_pole": "[re, im] of the closed-loop pole closest to the "
            "imaginary axis (full state-space loop); a mode cancelled in the reference "
            "response still shows in disturbance responses",
        },
    }
    if d.link_metrics is not None:
        rec["link"] = {
            "note": "link angle q times Kr (motor-side units) for a unit position step",
            "step": d.link_metrics.to_dict(),
            "overshoot": d.link_metrics.overshoot,
            "rise_time": d.link_metrics.rise_time,
            "settling_time_5pct": d.link_metrics.settling_times.get(0.05),
        }
    return rec


def design_figures(d: NestedDesign) -> dict[str, Any]:
    """Figures of a design (matplotlib ``Figure`` objects, by file stem).

    Parameters
    ----------
    d : NestedDesign
        A design (:func:`flexjoint.design.job.design_nested`).

    Returns
    -------
    dict
        matplotlib ``Figure`` by file stem: ``nichols_<loop>``, ``weights_<loop>``
        (loops with both ``WS`` and ``WT``), ``step``, ``bode_plants`` and
        ``bode_controllers``.

    Examples
    --------
    A nested design takes several seconds, too slow for a doctest:

    >>> from flexjoint.design.config import default_config
    >>> from flexjoint.design.job import design_nested
    >>> figs = design_figures(design_nested(default_config()))  # doctest: +SKIP
    >>> {"nichols_velocity", "nichols_position", "step"} <= set(figs)  # doctest: +SKIP
    True
    """
    from .. import plots

    figs: dict[str, Any] = {}
    for ld, spec in ((d.velocity, d.config.velocity), (d.position, d.config.position)):
        Tp0, Sp0 = loci_peaks(spec.requirements.overshoot_max)
        figs[f"nichols_{ld.name}"] = plots.nichols_plot(
            {f"L_{ld.name[0]}": ld.loop.L}, Tp0=Tp0, Sp0=Sp0, title=f"{ld.name} loop, Nichols chart"
        )
        if spec.WS is not None and spec.WT is not None:
            figs[f"weights_{ld.name}"] = plots.weights_plot(
                ld.loop.S,
                ld.loop.T,
                control.tf(1, 1) / control.tf(spec.WS),
                control.tf(1, 1) / control.tf(spec.WT),
                title=f"{ld.name} loop: |S|, |T| against the weight bounds",
            )
    steps = {"velocity T_v": d.nested.velocity.T, "position T_p": d.nested.position.T}
    if d.nested.link is not None:
        steps["link (x Kr)"] = d.nested.link
    figs["step"] = plots.step_plot(steps, title="Unit step responses (state-space closed loops)")
    plants = {
        "Gp: torque -> motor speed": d.config.velocity_plant(),
        "T_v/s: speed reference -> motor angle": control.series(
            minreal_ss(d.nested.velocity.T), integrator()
        ),
    }
    if d.config.link_plant() is not None:
        plants["Gpl: motor angle -> link angle"] = d.config.link_plant()
    figs["bode_plants"] = plots.bode_plot(
        plants,
        title="Plants (from the physical parameters)" if d.config.params is not None else "Plants",
    )
    figs["bode_controllers"] = plots.bode_plot(
        {"Gc_v": d.velocity.controller.to_tf(), "Gc_p": d.position.controller.to_tf()},
        title="Controllers",
    )
    return figs


def _report_html(d: NestedDesign, svgs: dict[str, str], metrics: dict[str, Any]) -> str:
    from ..factored import factored_from_lti
    from ..report import Report

    r = Report(f"flexjoint design: {d.config.name}")
    r.add_paragraph(
        f"Plant: parameter set {d.config.parameter_set!r}; Kt = {d.config.blocks.Kt:g} "
        f"({d.config.blocks.Kt_note}). Solver: {d.config.solver}. "
        f"Verdict: {'all requirements met' if d.passed else 'REQUIREMENTS MISSED'}."
    )
    rows = []
    for ld in (d.velocity, d.position):
        m = metrics[ld.name]
        rows.append(
            {
                "loop": ld.name,
                "controller": str(factored_from_lti(ld.controller.to_tf(), digits=5)),
                "gamma": m["gamma"],
                "overshoot_%": 100 * m["overshoot"],
                "rise_time_s": m["rise_time"],
                "settling_5%_s": m["settling_time_5pct"],
                "crossover_rad/s": m["crossover_frequency"],
                "PM_deg": m["phase_margin_deg"],
                "GM_dB": m["gain_margin_dB"],
                "passed": m["passed"],
            }
        )
    r.add_table(rows, caption="Designed loops (metrics from the state-space closed loops)")
    for ld in (d.velocity, d.position):
        r.add_heading(f"{ld.name} loop: what the designer did", level=3)
        r.add_table([[line] for line in ld.log], header=["step"])
    r.add_definitions(metrics["definitions"], caption="Definitions")
    for stem, svg in svgs.items():
        r.add_svg(svg, caption=stem.replace("_", " "))
    return r.to_html()


def write_design(d: NestedDesign, out_dir: str | Path, *, figures: bool = True) -> dict[str, Path]:
    """Write ``controller.json``, ``metrics.json``, figures (SVG) and ``report.html``.

    Returns the paths written, by name.

    Parameters
    ----------
    d : NestedDesign
        A design (:func:`flexjoint.design.job.design_nested`).
    out_dir : str or Path
        Output directory (created if missing); files of the same names in it
        are replaced atomically, all or none.
    figures : bool, default True
        Render the figures (``<stem>.svg``, embedded in the report); ``False``
        writes only the two JSON files and a report without figures.

    Returns
    -------
    dict of str to Path
        The written files by name (``controller.json``, ``metrics.json``,
        ``report.html``, the SVGs).

    Examples
    --------
    A nested design takes several seconds, too slow for a doctest:

    >>> import tempfile
    >>> from flexjoint.design.config import default_config
    >>> from flexjoint.design.job import design_nested
    >>> d = design_nested(default_config())  # doctest: +SKIP
    >>> with tempfile.TemporaryDirectory() as out:  # doctest: +SKIP
    ...     sorted(write_design(d, out, figures=False))
    ['controller.json', 'metrics.json', 'report.html']
    """
    from ..plots._common import figure_svg

    out = Path(out_dir)
    ctrl = json_ready(controller_record(d))
    raw_metrics = metrics_record(d)  # once (it re-measures the nested position step)
    metrics = json_ready(raw_metrics)
    figs = design_figures(d) if figures else {}
    # each figure is drawn once: the same SVG text is written and inlined in the report
    svgs = {stem: figure_svg(fig) for stem, fig in figs.items()}
    html = _report_html(d, svgs, raw_metrics)
    files = {
        "controller.json": _json_bytes(ctrl),
        "metrics.json": _json_bytes(metrics),
        **{f"{stem}.svg": svg.encode("utf-8") for stem, svg in svgs.items()},
        "report.html": html.encode("utf-8"),
    }
    return atomic_write_files(out, files)


def _json_bytes(obj: Any) -> bytes:
    return (json.dumps(obj, indent=2, allow_nan=False) + "\n").encode("utf-8")
