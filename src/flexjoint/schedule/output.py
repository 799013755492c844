"""The output set of ``flexjoint schedule``, written atomically as one set.

``schedule.json`` (the scheduled controller and the verification summaries),
``frozen_check.csv`` (every inertia of the frozen check) and
``frozen_check_box.csv`` (box corners × inertias), and with figures
``metrics_vs_jl.svg``, ``nichols.svg`` (the position open loops across the
range against the constant-|S| and constant-|T| loci), ``certificate.svg`` (the
certified L2 gain against the inertia's rate), and ``report.html``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..fileio import atomic_write_files
from ..shaping.specs import loci_peaks
from .file import schedule_file_bytes
from .job import ScheduleRun, schedule_file

__all__ = ["schedule_figures", "write_schedule"]

#: Inertias of the Nichols family (log-spaced over the range, ends included).
NICHOLS_LOOPS = 5


def schedule_figures(run: ScheduleRun) -> dict[str, Any]:
    """The figures of a schedule run (matplotlib figures, by file stem).

    Parameters
    ----------
    run : ScheduleRun
        A run of :func:`flexjoint.schedule.job.run_schedule`.

    Returns
    -------
    dict of str to matplotlib.figure.Figure

    Examples
    --------
    >>> from flexjoint.schedule.job import run_schedule
    >>> sorted(schedule_figures(run_schedule()))  # doctest: +SKIP
    ['certificate', 'metrics_vs_jl', 'nichols']
    """
    from .. import plots
    from ..plots.schedule import rate_curve_plot, schedule_metrics_plot

    d, f = run.design, run.frozen
    req = d.config.position.requirements
    link = d.config.position.link_requirements
    limits = {"overshoot": req.overshoot_max, "rise_time": req.rise_time_max}
    if link is not None:
        limits["link_overshoot"] = link.overshoot_max
    figs = {
        "metrics_vs_jl": schedule_metrics_plot(
            f.jl,
            {
                "overshoot": f.overshoot,
                "link_overshoot": f.link_overshoot,
                "rise_time": f.rise_time,
                "link_rise_time": f.link_rise_time,
            },
            limits={k: v for k, v in limits.items() if v is not None},
            grid=d.settings.grid,
            title="Frozen-inertia check of the scheduled nested loop",
        )
    }
    lo, hi = d.settings.range
    loops = {
        f"Jl = {jl:.4g}": d.nested_at(jl).position.L for jl in np.geomspace(lo, hi, NICHOLS_LOOPS)
    }
    Tp0, Sp0 = loci_peaks(d.config.position.requirements.overshoot_max)
    figs["nichols"] = plots.nichols_plot(
        loops, Tp0=Tp0, Sp0=Sp0, title="Position open loops across the range"
    )
    g = run.certificate.gains
    if g is not None:
        figs["certificate"] = rate_curve_plot(
            np.asarray(g.rates) * lo**2,
            g.gammas,
            frozen_max=float(g.frozen_max),
            certified_rate=run.certificate.inertia_rate
            if np.isfinite(run.certificate.inertia_rate)
            else None,
            title="Certified L2 gain, load torque -> link angle, against |dJl/dt|",
        )
    return figs


def _report_html(run: ScheduleRun, figs: dict[str, Any]) -> str:
    from ..report import Report

    d = run.design
    r = Report(f"flexjoint schedule: {d.config.name}")
    r.add_paragraph(
        "A nested controller that follows the link inertia: velocity controllers "
        "designed at the grid inertias, scheduled with the standard form (6.6), one "
        "position controller for the range; checked at frozen inertias between the "
        "grid points and over the uncertainty box, certified for a moving inertia. "
        f"Verdict: {'every check met' if run.passed else 'A CHECK MISSED'}."
    )
    r.add_table(
        [[k, "met" if v else "MISSED"] for k, v in run.checks().items()],
        header=["check", "verdict"],
    )
    r.add_heading("What was designed", level=3)
    r.add_table([[line] for line in d.log], header=["step"])
    r.add_heading("Results", level=3)
    r.add_table([[line] for line in run.summary()], header=["line"])
    for stem, fig in figs.items():
        r.add_figure(fig, caption=stem.replace("_", " "))
    return r.to_html()


def write_schedule(
    run: ScheduleRun, out_dir: str | Path, *, figures: bool = True
) -> dict[str, Path]:
    """Write the schedule's output set atomically (all files or none).

    Parameters
    ----------
    run : ScheduleRun
        A run of :func:`flexjoint.schedule.job.run_schedule`.
    out_dir : str or pathlib.Path
        Output directory.
    figures : bool
        Also the SVG figures and ``report.html``.

    Returns
    -------
    dict of str to pathlib.Path
        The written files by name.

    Examples
    --------
    >>> import tempfile
    >>> from flexjoint.schedule.job import run_schedule
    >>> with tempfile.TemporaryDirectory() as out:  # doctest: +SKIP
    ...     sorted(write_schedule(run_schedule(), out, figures=False))
    ['frozen_check.csv', 'frozen_check_box.csv', 'schedule.json']
    """
    from ..plots._common import figure_svg

    files = {
        "schedule.json": schedule_file_bytes(schedule_file(run.design, run.verification())),
        "frozen_check.csv": run.frozen.table_csv().encode("utf-8"),
    }
    if run.box is not None:
        files["frozen_check_box.csv"] = run.box.table_csv().encode("utf-8")
    if figures:
        figs = schedule_figures(run)
        files.update({f"{stem}.svg": figure_svg(fig).encode("utf-8") for stem, fig in figs.items()})
        files["report.html"] = _report_html(run, figs).encode("utf-8")
    return atomic_write_files(Path(out_dir), files)
