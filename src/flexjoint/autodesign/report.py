"""The explaining part of ``autodesign.md`` and its figures.

Appended to the verdict, worst-case table and path table of
:mod:`flexjoint.autodesign.job`: the robustness engine's worst-case search
against the corners, every candidate's worst-case metrics and missed specs,
then one section per figure (search path, loop shapes against the weights,
Nichols chart, rated step under the torque limit, load-torque step, margins),
each with the numbers it shows.  The curves come from
:mod:`flexjoint.autodesign.report_data`, the drawing from
:mod:`flexjoint.plots.autodesign`; every figure is drawn once and written as
SVG next to ``autodesign.md``, which links it.  When the specs are not met the
same sections show the closest result (docs/autodesign.md#report).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from .report_data import ReportData, report_data
from .spec import MIN_SPECS, AutodesignSpec

__all__ = ["FIGURE_FILES", "render_report", "report_figures", "report_markdown"]

#: Figure stem -> what it shows (the files are ``<stem>.svg``).
FIGURE_FILES = {
    "autodesign_path": "search path: worst-case violation and γ of every candidate",
    "autodesign_loops": "|S|, |T|, |K S| at the nominal and the worst plant against the weights",
    "autodesign_nichols": "Nichols chart of both loops with the constant-|S| and |T| loci",
    "autodesign_step": "rated step at the worst plants, torque saturated at the limit",
    "autodesign_load": "1 N m load-torque step at the worst plants",
    "autodesign_margins": "phase and gain margins of both loops over the checked plants",
}
#: Specs shown per candidate in the path's metric table (short column names).
_PATH_COLUMNS = {
    "overshoot": "ov",
    "rise_time": "tr",
    "link_overshoot": "link ov",
    "load_recovery": "recovery",
    "peak_torque": "torque",
    "velocity_phase_margin": "PM v",
    "position_phase_margin": "PM p",
}


def report_figures(data: ReportData) -> dict[str, Any]:
    """The report's figures (matplotlib ``Figure`` by stem of :data:`FIGURE_FILES`),
    those the data allow (only the path without a design).

    Parameters
    ----------
    data : ReportData
        Of :func:`flexjoint.autodesign.report_data.report_data`.

    Returns
    -------
    dict

    Examples
    --------
    >>> import numpy as np
    >>> from flexjoint.autodesign.report_data import FIGURE_OMEGA
    >>> d = ReportData({"run": [0], "violation": [0.1], "gamma_v": [1.0], "gamma_p": [1.2],
    ...                 "binding": ["overshoot"]}, FIGURE_OMEGA)
    >>> sorted(report_figures(d))
    ['autodesign_path']
    """
    from ..plots import autodesign as pa

    figs: dict[str, Any] = {"autodesign_path": pa.path_plot(data.path)}
    if data.loops:
        figs["autodesign_loops"] = pa.loop_shapes_plot(data.omega, data.loops)
    if data.nichols:
        figs["autodesign_nichols"] = pa.nichols_family_plot(data.nichols)
    if any("error" not in s for s in data.steps.values()):
        figs["autodesign_step"] = pa.rated_step_plot(data.steps, data.torque_limit)
    if data.load:
        figs["autodesign_load"] = pa.load_step_plot(data.load)
    if data.margins:
        figs["autodesign_margins"] = pa.margins_plot(data.margins)
    return figs


def _g(v: Any) -> str:
    if v is None:
        return "-"
    v = float(v)
    return f"{v:.4g}" if math.isfinite(v) or math.isinf(v) else "nan"


def _search_section(spec: AutodesignSpec, r: Any) -> list[str]:
    ws = r.worst_case_search
    if ws is None:
        return ["## Worst-case search", "", "Nothing uncertain: no search.", ""]
    corners, every = ws.worst(spec, "corners"), ws.worst(spec, "all")
    out = [
        "## Worst-case search inside the box and the inertia range",
        "",
        f"The robustness engine's search (every corner of the box and the inertia range, "
        f"then a compass search from the worst corners on the worst spec violation, the "
        f"inertia on a log scale) evaluated {ws.evaluations} plants in {ws.iterations} "
        f"iterations ({ws.cpu_seconds:.1f} s CPU, {ws.seconds:.1f} s wall); every one of "
        f"them joins the check. Worst violation found: {_g(ws.value)}"
        + (" (an unstable closed loop)" if ws.unstable else "")
        + f" at {', '.join(f'{k}={v:.6g}' for k, v in ws.point.items())}.",
        "",
        "| spec | limit | check set (corners and grid) | search: corners | search: all | at |",
        "|---|---|---|---|---|---|",
    ]
    check = _check_only(spec, r)
    for k, lim in spec.limits().items():
        op = ">=" if k in MIN_SPECS else "<="
        v, where = every[k]
        out.append(
            f"| {k} | {op} {lim:.4g} | {_g(check.get(k, (math.nan, ''))[0])} | "
            f"{_g(corners[k][0])} | {_g(v)} | {where} |"
        )
    return out + [""]


def _check_only(spec: AutodesignSpec, r: Any) -> dict[str, tuple[float, str]]:
    """Worst values over the check set alone (the rows before the search's)."""
    import numpy as np

    from .worstcase import _rows, spec_worst

    n = len(r.check.labels) - (
        0 if r.worst_case_search is None else len(r.worst_case_search.plants)
    )
    return spec_worst(spec, _rows(r.check, np.arange(n)))


def _path_section(spec: AutodesignSpec, data: ReportData) -> list[str]:
    p = data.path
    lim = spec.limits()
    cols = [k for k in _PATH_COLUMNS if k in lim]
    out = [
        "## Candidates: worst-case metrics on the search set and the specs missed",
        "",
        "| run | gamma_v | gamma_p | violation | "
        + " | ".join(_PATH_COLUMNS[k] for k in cols)
        + " | missed |",
        "|---" * (5 + len(cols)) + "|",
    ]
    for i in range(len(p["run"])):
        w = p["worst"][i]
        missed = ", ".join(p["missed"][i]) or "none"
        out.append(
            f"| {p['run'][i]} | {_g(p['gamma_v'][i])} | {_g(p['gamma_p'][i])} | "
            f"{_g(p['violation'][i])} | "
            + " | ".join(_g(w.get(k)) for k in cols)
            + f" | {missed} |"
        )
    units = "ov: overshoot, tr: rise time [s], recovery [s], torque: linear peak on the rated step"
    return out + ["", f"({units} [N m], PM [deg].)", ""]


def _figure(stem: str, files: Mapping[str, str]) -> list[str]:
    if stem not in files:
        return [f"(No figure: {FIGURE_FILES[stem]} needs a stable design.)", ""]
    return [f"![{FIGURE_FILES[stem]}]({files[stem]})", ""]


def _loops_section(data: ReportData) -> list[str]:
    out = ["## Final weights against S and T", ""]
    out.append(
        "Per loop: |S|, |T| and |K S| at the nominal plant, at the checked plant with the "
        "largest ||S||inf, and their envelope over every stable checked plant (the loops of "
        "the physical plant), against the synthesis weights' bounds |W|^-1 and gamma |W|^-1 "
        "(what the synthesis guarantees on its reduced plant)."
    )
    out += ["", "| loop | gamma | ||S||inf nominal | ||S||inf worst | worst plant |",
            "|---|---|---|---|---|"]  # fmt: skip
    for name, lp in data.loops.items():
        peaks = lp["peaks"]
        out.append(
            f"| {name} | {lp['gamma']:.4g} | {peaks['nominal']:.4g} | "
            f"{peaks[lp['worst']]:.4g} | {lp['worst']} |"
        )
    return out + [""]


def _steps_section(spec: AutodesignSpec, data: ReportData) -> list[str]:
    out = [
        "## Rated step at the worst plants (torque limited)",
        "",
        f"Step of {spec.step_amplitude:g} rad on the motor-angle reference, motor torque "
        f"saturated at +-{spec.torque_limit:g} N m (exact switched simulation).",
        "",
        "| plant | overshoot | rise time [s] | max torque command [N m] | max torque [N m] | "
        "time in saturation [s] |",
        "|---|---|---|---|---|---|",
    ]
    for label, s in data.steps.items():
        if "error" in s:
            out.append(f"| {label} | not simulated: {s['error']} | | | | |")
            continue
        out.append(
            f"| {label} | {_g(s['overshoot'])} | {_g(s['rise_time'])} | "
            f"{_g(s['max_abs_torque_command'])} | {_g(s['max_abs_torque'])} | "
            f"{_g(s['time_in_saturation'])} |"
        )
    return out + [""]


def _load_section(data: ReportData) -> list[str]:
    out = [
        "## Load-torque step at the worst plants",
        "",
        "| plant | peak motor-angle error [rad] | recovery to 2 % of the peak [s] |",
        "|---|---|---|",
    ]
    for label, s in data.load.items():
        out.append(f"| {label} | {s['peak']:.4g} | {s['recovery']:.4g} |")
    return out + [""]


def report_markdown(
    spec: AutodesignSpec, r: Any, data: ReportData, files: Mapping[str, str]
) -> str:
    """The report sections appended to ``autodesign.md`` (module docstring).

    Parameters
    ----------
    spec : AutodesignSpec
        The problem.
    r : AutodesignResult
        The result.
    data : ReportData
        Its curves (:func:`flexjoint.autodesign.report_data.report_data`).
    files : mapping
        Figure stem -> file name written (figures missing from it are not linked).

    Returns
    -------
    str

    Examples
    --------
    >>> r = None  # needs a result; see tests/test_autodesign_report.py
    """
    out: list[str] = [""]
    if not r.met and r.design is not None:
        out += [
            "**The specs are not met: every section below shows the closest result** "
            f"(binding spec: {r.binding}).",
            "",
        ]
    if r.check is not None:
        out += _search_section(spec, r)
    out += _path_section(spec, data)
    out += ["## Search path", ""] + _figure("autodesign_path", files)
    if data.loops:
        out += _loops_section(data) + _figure("autodesign_loops", files)
        out += ["## Nichols chart", ""]
        out += [
            "Open loops of both loops (velocity: position loop open; position: velocity loop "
            "closed, broken at the motor angle) at the nominal plant, at the worst plant and "
            "for a strided family of the checked plants, with the constant-|T| and constant-|S| "
            "loci of the loop's overshoot target (1.11).",
            "",
        ] + _figure("autodesign_nichols", files)
    if data.steps:
        out += _steps_section(spec, data) + _figure("autodesign_step", files)
    if data.load:
        out += _load_section(data) + _figure("autodesign_load", files)
    if data.margins:
        out += ["## Margins", ""]
        lim = spec.limits()
        out += ["| margin | floor | worst | at |", "|---|---|---|---|"]
        for k in ("velocity_phase_margin", "velocity_gain_margin", "position_phase_margin",
                  "position_gain_margin"):  # fmt: skip
            if k in r.worst:
                v, w = r.worst[k]
                out.append(f"| {k} | {_g(lim.get(k))} | {_g(v)} | {w} |")
        out += [""] + _figure("autodesign_margins", files)
    return "\n".join(out) + "\n"


def render_report(
    spec: AutodesignSpec, r: Any, *, figures: bool = True
) -> tuple[str, dict[str, bytes]]:
    """The report sections and their SVG files (each figure drawn once).

    Parameters
    ----------
    spec : AutodesignSpec
        The problem.
    r : AutodesignResult
        The result.
    figures : bool
        Draw the figures (``False``: the tables only, no curves computed).

    Returns
    -------
    markdown : str
    files : dict
        ``<stem>.svg`` -> bytes.

    Examples
    --------
    >>> r = None  # needs a result; see tests/test_autodesign_report.py
    """
    if not figures:
        from .report_data import FIGURE_OMEGA, _path

        data = ReportData(_path(spec, r), FIGURE_OMEGA, torque_limit=spec.torque_limit)
        return report_markdown(spec, r, data, {}), {}
    from ..plots._common import figure_svg

    data = report_data(spec, r)
    svgs = {stem: figure_svg(fig) for stem, fig in report_figures(data).items()}
    names = {stem: f"{stem}.svg" for stem in svgs}
    files = {names[stem]: svg.encode("utf-8") for stem, svg in svgs.items()}
    return report_markdown(spec, r, data, names), files
