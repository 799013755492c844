"""The studio's Bokeh figures and their data sources (what the page receives).

:func:`build_figures` makes the figures on named column data sources (the
browser test reads them by name); :func:`_put` updates a source by sending only
the columns that changed, so that an update carries the new curves and not the
fixed frequency grid, the unchanged loci or an unchanged corner.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from bokeh.models import ColumnDataSource, HoverTool, PointDrawTool
from bokeh.plotting import figure

from . import compute

__all__ = ["MAX_TIME_POINTS", "build_figures"]

_FIG = {"height": 260, "sizing_mode": "stretch_width", "toolbar_location": "above"}
_COLORS = {"S": "#1f77b4", "T": "#d62728", "bound": "#555555", "lin": "#1f77b4", "sat": "#ff7f0e"}


def _finite(y: np.ndarray, positive: bool = False) -> np.ndarray:
    y = np.array(y, dtype=float)  # a contiguous copy
    bad = ~np.isfinite(y) | ((y <= 0) if positive else False)
    y[bad] = np.nan
    return y


#: Most points sent for one time response (the runs are computed on finer grids).
MAX_TIME_POINTS = 600


def _thin(t: np.ndarray, *ys: np.ndarray) -> dict[str, np.ndarray]:
    """``{"x": t, "y": y}`` on at most :data:`MAX_TIME_POINTS` points (first and last kept)."""
    idx = np.unique(np.linspace(0, t.size - 1, min(t.size, MAX_TIME_POINTS)).astype(int))
    return {"x": np.asarray(t)[idx], "y": np.asarray(ys[0])[idx]}


def _src(src_name: str, /, **cols: Any) -> ColumnDataSource:
    return ColumnDataSource({k: list(v) for k, v in cols.items()}, name=src_name)


def _same(a: Any, b: Any) -> bool:
    """Equal column values (NaN equal to NaN), for lists of arrays too."""
    if isinstance(a, list) or isinstance(b, list):
        return (
            isinstance(a, list)
            and isinstance(b, list)
            and len(a) == len(b)
            and all(_same(x, y) for x, y in zip(a, b, strict=True))
        )
    try:
        x, y = np.asarray(a), np.asarray(b)
        if x.dtype.kind in "fc" and y.dtype.kind in "fc":
            return x.shape == y.shape and bool(np.array_equal(x, y, equal_nan=True))
        return x.shape == y.shape and bool(np.all(x == y))
    except (TypeError, ValueError):  # pragma: no cover - ragged values
        return False


def _put(src: ColumnDataSource, cols: dict[str, Any]) -> None:
    """Send only the columns that changed: one partial update when the column
    lengths stay those of the source, the whole data otherwise."""
    old = src.data
    if set(cols) != set(old):
        src.data = cols
        return
    changed = {k: v for k, v in cols.items() if not _same(old[k], v)}
    if not changed:
        return
    lengths = {len(v) for v in cols.values()} | {len(old[k]) for k in old}
    if len(lengths) == 1:
        src.data.update(changed)  # a ColumnDataChanged event with these columns only
    else:
        src.data = cols


def build_figures(
    S: dict[str, ColumnDataSource], dragged: Callable[[str, Any, Any], None]
) -> dict[str, Any]:
    """The studio's figures on new named data sources (stored into ``S``).

    Parameters
    ----------
    S : dict
        Filled with the data sources by name (``"S"``, ``"T"``, ``"bounds_S"``, ...).
    dragged : callable
        Bokeh ``on_change("data")`` callback of the draggable corners.

    Returns
    -------
    dict
        ``name -> bokeh figure`` (``S``, ``T``, ``nichols``, ``step``, ``load``,
        ``env_os``, ``env_tr``).

    Examples
    --------
    >>> S = {}
    >>> sorted(build_figures(S, lambda attr, old, new: None))[:3], "handles_S" in S
    (['S', 'T', 'env_os'], True)
    """
    w = compute.OMEGA
    empty = {"x": [], "y": []}
    for name in ("S", "T", "nyq", "step_lin", "step_sat", "load", "torque_sat"):
        S[name] = _src(name, **empty)
    for name in ("bounds_S", "bounds_T"):
        S[name] = _src(name, x=w, a=np.full(w.size, np.nan), b=np.full(w.size, np.nan))
    S["loci"] = _src("loci", xs=[], ys=[], label=[])
    for name in ("handles_S", "handles_T"):
        S[name] = _src(name, x=[], y=[], param=[])
    S["envelope"] = _src("envelope", Jl=[], overshoot=[], rise_time=[], color=[])
    figs: dict[str, Any] = {}
    opts = dict(x_axis_type="log", y_axis_type="log", x_axis_label="rad/s", **_FIG)
    fS = figure(title="|S| and its bounds", **opts)
    fS.line("x", "y", source=S["S"], color=_COLORS["S"], line_width=2, legend_label="|S|")
    fS.line(
        "x", "a", source=S["bounds_S"], color="black", line_dash="dashed", legend_label="1/|W1|"
    )
    fS.line(
        "x",
        "b",
        source=S["bounds_S"],
        color="gray",
        line_dash="dotted",
        legend_label="gamma/|W1mod|",
    )
    fT = figure(title="|T| and its bounds", **opts)
    fT.line("x", "y", source=S["T"], color=_COLORS["T"], line_width=2, legend_label="|T|")
    fT.line(
        "x", "a", source=S["bounds_T"], color="black", line_dash="dashed", legend_label="1/|WT|"
    )
    fT.line(
        "x",
        "b",
        source=S["bounds_T"],
        color="gray",
        line_dash="dotted",
        legend_label="gamma/|W2|",
    )
    for f, key in ((fS, "handles_S"), (fT, "handles_T")):
        r = f.scatter("x", "y", source=S[key], size=13, color="#2ca02c", alpha=0.8)
        tool = PointDrawTool(renderers=[r], add=False, drag=True)
        f.add_tools(tool)
        f.toolbar.active_drag = tool
        f.toolbar.active_tap = tool
        f.legend.location = "bottom_right" if key == "handles_S" else "bottom_left"
        f.legend.label_text_font_size = "8pt"
        f.legend.background_fill_alpha = 0.6
        S[key].on_change("data", dragged)
    fN = figure(
        title="Nichols: L with constant |S| and |T| loci",
        x_axis_label="phase (deg)",
        y_axis_label="dB",
        **_FIG,
    )
    fN.multi_line("xs", "ys", source=S["loci"], color="gray", line_dash="dashed")
    fN.line("x", "y", source=S["nyq"], color="#9467bd", line_width=2)
    fN.x_range.start, fN.x_range.end = -360, 0
    fN.y_range.start, fN.y_range.end = -40, 40
    fStep = figure(title="step: linear and under the torque limit", x_axis_label="s", **_FIG)
    fStep.line("x", "y", source=S["step_lin"], color=_COLORS["lin"], legend_label="linear")
    fStep.line("x", "y", source=S["step_sat"], color=_COLORS["sat"], legend_label="torque limit")
    fLoad = figure(
        title="load-disturbance response (velocity: speed; position: link-angle change)",
        x_axis_label="s",
        **_FIG,
    )
    fLoad.line("x", "y", source=S["load"], color="#8c564b")
    hover = HoverTool(
        tooltips=[("Jl", "@Jl"), ("overshoot %", "@overshoot"), ("rise time", "@rise_time")]
    )
    fOs = figure(
        title="envelope: overshoot (%) over the box and Jl",
        x_axis_label="Jl",
        x_axis_type="log",
        **_FIG,
    )
    fOs.scatter("Jl", "overshoot", source=S["envelope"], color="color", size=5)
    fOs.add_tools(hover)
    fTr = figure(title="envelope: rise time (s)", x_axis_label="Jl", x_axis_type="log", **_FIG)
    fTr.scatter("Jl", "rise_time", source=S["envelope"], color="color", size=5)
    for f in (fStep,):
        f.legend.location = "bottom_right"
    figs.update(S=fS, T=fT, nichols=fN, step=fStep, load=fLoad, env_os=fOs, env_tr=fTr)
    return figs
