"""The studio's Bokeh figures and their data sources (what the page receives).

:func:`build_figures` makes the figures on named column data sources (the
browser test reads them by name); :func:`_put` updates a source by sending only
the columns that changed, so that an update carries the new curves and not the
fixed frequency grid, the unchanged loci or an unchanged corner.

The axis ranges are set by the server (:func:`fit_range`), not computed by the
page: whole decades on a logarithmic axis, multiples of a 1-2-5 step on a
linear one. A small change of the data then leaves the range, the tick labels
and the axes' sizes as they were, and BokehJS repaints the curves without laying
the plot out again. With ranges the page fits to the data (``DataRange1d``) every
update changed the tick labels, and laying out the five velocity-loop plots took
about two thirds of the page's ~300 ms per update (the studio's browser test).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from bokeh.models import ColumnDataSource, HoverTool, PointDrawTool, Range1d
from bokeh.plotting import figure

from . import compute

__all__ = ["LEGENDS", "MAX_TIME_POINTS", "build_figures", "fit_range", "legend_html", "nice_limits"]

_FIG = {"height": 260, "sizing_mode": "stretch_width", "toolbar_location": "above"}
_COLORS = {"S": "#1f77b4", "T": "#d62728", "bound": "#555555", "lin": "#1f77b4", "sat": "#ff7f0e"}


def _finite(y: np.ndarray, positive: bool = False) -> np.ndarray:
    y = np.array(y, dtype=float)  # a contiguous copy
    bad = ~np.isfinite(y) | ((y <= 0) if positive else False)
    y[bad] = np.nan
    return y


#: The curves of each figure: ``name -> [(label, colour, dash), ...]``. Drawn as
#: HTML under the figure (:func:`legend_html`), not as Bokeh legends: the page
#: measures a Bokeh legend's text at every paint (about 30 ms of the page's work per
#: velocity update for the three legends, measured in the browser test's page);
#: HTML that never changes costs nothing.
LEGENDS: dict[str, list[tuple[str, str, str]]] = {
    "S": [
        ("|S|", _COLORS["S"], "solid"),
        ("1/|W1|", "black", "dashed"),
        ("gamma/|W1mod|", "gray", "dotted"),
        ("omega1 corner (drag)", "#2ca02c", "dot"),
    ],
    "T": [
        ("|T|", _COLORS["T"], "solid"),
        ("1/|WT|", "black", "dashed"),
        ("gamma/|W2|", "gray", "dotted"),
        ("omega3 corner (drag)", "#2ca02c", "dot"),
    ],
    "nichols": [("L", "#9467bd", "solid"), ("constant |S|, |T| loci", "gray", "dashed")],
    "step": [("linear", _COLORS["lin"], "solid"), ("torque limit", _COLORS["sat"], "solid")],
}


def legend_html(name: str) -> str:
    """The legend of figure ``name`` as one line of HTML (empty without one).

    Parameters
    ----------
    name : str
        A key of :data:`LEGENDS` (``"S"``, ``"T"``, ``"nichols"``, ``"step"``).

    Returns
    -------
    str

    Examples
    --------
    >>> "1/|W1|" in legend_html("S"), legend_html("load")
    (True, '')
    """
    items = []
    for label, colour, dash in LEGENDS.get(name, []):
        key = (
            f"<span style='display:inline-block;width:9px;height:9px;border-radius:50%;"
            f"background:{colour};margin-right:4px'></span>"
            if dash == "dot"
            else f"<span style='display:inline-block;width:22px;margin:0 4px 3px 0;"
            f"border-top:2px {dash} {colour}'></span>"
        )
        items.append(f"<span style='margin-right:12px;white-space:nowrap'>{key}{label}</span>")
    return f"<div class='fj-legend' style='font-size:8pt'>{''.join(items)}</div>" if items else ""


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


#: Margin added on each side of a linear range's data before it is rounded out.
LINEAR_PAD = 0.02


def _nice_step(x: float) -> float:
    """The smallest 1, 2 or 5 times a power of ten that is at least ``x > 0``."""
    e = math.floor(math.log10(x))
    for m in (1.0, 2.0, 5.0, 10.0):
        if m * 10.0**e >= x * (1.0 - 1e-12):
            return m * 10.0**e
    return 10.0 ** (e + 1)  # pragma: no cover - the loop always returns


#: Decades added on each side of an ``exact`` logarithmic range (markers at its ends).
EXACT_LOG_PAD = 0.05
#: A logarithmic range stays within 10^-307 .. 10^307 (normal doubles).
LOG_DECADES_MAX = 307


def nice_limits(values: Any, log: bool, exact: bool = False) -> tuple[float, float] | None:
    """Axis limits covering the finite values, rounded out to stable values.

    On a logarithmic axis the limits are whole decades around the positive
    values; on a linear one the data's range, widened by :data:`LINEAR_PAD` of
    its span on each side, rounded out to a multiple of a 1-2-5 step of about
    an eighth of the span. Data that moves a little gives the same limits.
    ``exact`` (for data that does not move: a time grid, the sampled inertias)
    gives the data's own limits, a log axis widened by :data:`EXACT_LOG_PAD`.
    Data constant to 1e-9 of its size gets a range around it; data whose
    linear range is not finite gives ``None`` (the axis keeps its range).

    Parameters
    ----------
    values : array_like or list of array_like
        The plotted values (NaN, inf and, on a log axis, values <= 0 ignored).
    log : bool
        Logarithmic axis.
    exact : bool
        The data's own limits, not rounded.

    Returns
    -------
    tuple of float or None
        ``(start, end)``, or ``None`` without a usable value.

    Examples
    --------
    >>> nice_limits([0.003, 2.5], log=True)
    (0.001, 10.0)
    >>> nice_limits([0.0, 1.004, 0.97], log=False)
    (-0.2, 1.2)
    >>> nice_limits([0.0, 0.15, 0.3], log=False, exact=True)
    (0.0, 0.3)
    """
    parts = values if isinstance(values, list) else [values]
    v = np.concatenate([np.asarray(x, dtype=float).ravel() for x in parts] or [np.empty(0)])
    v = v[np.isfinite(v) & (v > 0)] if log else v[np.isfinite(v)]
    if not v.size:
        return None
    lo, hi = float(v.min()), float(v.max())
    if log:  # decades within the doubles' normal range
        if exact and hi > lo:
            k = 10.0**EXACT_LOG_PAD
            return max(lo / k, 10.0**-LOG_DECADES_MAX), min(hi * k, 10.0**LOG_DECADES_MAX)
        a = min(max(math.floor(math.log10(lo)), -LOG_DECADES_MAX), LOG_DECADES_MAX - 1)
        b = min(max(math.ceil(math.log10(hi)), a + 1), LOG_DECADES_MAX)
        return 10.0**a, 10.0**b
    if exact and hi > lo:
        return lo, hi
    scale = max(abs(lo), abs(hi))
    span = hi - lo
    if not span > 1e-9 * scale:  # constant, or constant to round-off: a range around it
        span = scale or 1.0
    lo, hi = lo - LINEAR_PAD * span, hi + LINEAR_PAD * span
    width = hi - lo
    if not (math.isfinite(width) and width / 8.0 > 1e-300):
        return None  # beyond what an axis can show: the range stays as it is
    step = _nice_step(width / 8.0)
    ka, kb = math.floor(lo / step), math.ceil(hi / step)
    kb = max(kb, ka + 1)
    nd = max(0, 2 - math.floor(math.log10(step)))  # digits below the step: no 6 * 0.2 noise
    return round(ka * step, nd), round(kb * step, nd)


#: A range is kept while the data's rounded limits fill at least this share of it
#: (of its decades on a log axis): it grows at once and shrinks only by half or more.
KEEP_FILL = 0.5


def fit_range(rng: Range1d, values: Any, log: bool, exact: bool = False) -> bool:
    """Set ``rng`` to :func:`nice_limits` of ``values`` (the reset tool returns
    to them too), unless its current limits hold them and they fill at least
    :data:`KEEP_FILL` of it: a range grows at once and shrinks only when the data
    shrank to half of it, so that data moving to and fro keeps one range.

    Parameters
    ----------
    rng : bokeh.models.Range1d
        A figure's ``x_range`` or ``y_range``.
    values : array_like or list of array_like
        The plotted values.
    log : bool
        Logarithmic axis.
    exact : bool
        The data's own limits (:func:`nice_limits`).

    Returns
    -------
    bool
        Whether the range changed (an update the page must lay out again).

    Examples
    --------
    >>> r = Range1d(0.0, 1.0)
    >>> fit_range(r, [0.0, 2.0], log=False), (r.start, r.end)
    (True, (-0.5, 2.5))
    >>> fit_range(r, [0.01, 1.99], log=False)  # the same limits
    False
    >>> fit_range(r, [0.3, 1.7], log=False)  # fills (0.2, 1.8) of (-0.5, 2.5): kept
    False
    >>> fit_range(r, [0.9, 1.1], log=False), (r.start, r.end)
    (True, (0.85, 1.15))
    """
    lim = nice_limits(values, log, exact)
    cur = (rng.reset_start, rng.reset_end)
    if lim is None or lim == cur:
        return False
    if not exact and None not in cur and cur[0] <= lim[0] and lim[1] <= cur[1]:
        f = math.log10 if log else float
        if f(lim[1]) - f(lim[0]) >= KEEP_FILL * (f(cur[1]) - f(cur[0])):
            return False
    rng.update(start=lim[0], end=lim[1], reset_start=lim[0], reset_end=lim[1])
    return True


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

    def ranges(x: tuple[float, float], y: tuple[float, float]) -> dict[str, Range1d]:
        # set by the server (fit_range): the page never refits them to the data
        return {
            "x_range": Range1d(*x, reset_start=x[0], reset_end=x[1]),
            "y_range": Range1d(*y, reset_start=y[0], reset_end=y[1]),
        }

    wr = (float(w[0]), float(w[-1]))
    opts = dict(x_axis_type="log", y_axis_type="log", x_axis_label="rad/s", **_FIG)
    fS = figure(title="|S| and its bounds", **ranges(wr, (1e-6, 1e2)), **opts)
    fS.line("x", "y", source=S["S"], color=_COLORS["S"], line_width=2)
    fS.line("x", "a", source=S["bounds_S"], color="black", line_dash="dashed")
    fS.line(
        "x",
        "b",
        source=S["bounds_S"],
        color="gray",
        line_dash="dotted",
    )
    fT = figure(title="|T| and its bounds", **ranges(wr, (1e-6, 1e2)), **opts)
    fT.line("x", "y", source=S["T"], color=_COLORS["T"], line_width=2)
    fT.line("x", "a", source=S["bounds_T"], color="black", line_dash="dashed")
    fT.line(
        "x",
        "b",
        source=S["bounds_T"],
        color="gray",
        line_dash="dotted",
    )
    for f, key in ((fS, "handles_S"), (fT, "handles_T")):
        r = f.scatter("x", "y", source=S[key], size=13, color="#2ca02c", alpha=0.8)
        tool = PointDrawTool(renderers=[r], add=False, drag=True)
        f.add_tools(tool)
        f.toolbar.active_drag = tool
        f.toolbar.active_tap = tool
        S[key].on_change("data", dragged)
    fN = figure(
        title="Nichols: L with constant |S| and |T| loci",
        x_axis_label="phase (deg)",
        y_axis_label="dB",
        **ranges((-360.0, 0.0), (-40.0, 40.0)),
        **_FIG,
    )
    fN.multi_line("xs", "ys", source=S["loci"], color="gray", line_dash="dashed")
    fN.line("x", "y", source=S["nyq"], color="#9467bd", line_width=2)
    fStep = figure(
        title="step: linear and under the torque limit",
        x_axis_label="s",
        **ranges((0.0, 1.0), (0.0, 1.0)),
        **_FIG,
    )
    fStep.line("x", "y", source=S["step_lin"], color=_COLORS["lin"])
    fStep.line("x", "y", source=S["step_sat"], color=_COLORS["sat"])
    fLoad = figure(
        title="load-disturbance response (velocity: speed; position: link-angle change)",
        x_axis_label="s",
        **ranges((0.0, 1.0), (-1.0, 1.0)),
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
        **ranges((1.0, 1e3), (0.0, 1.0)),
        **_FIG,
    )
    fOs.scatter("Jl", "overshoot", source=S["envelope"], color="color", size=5)
    fOs.add_tools(hover)
    fTr = figure(
        title="envelope: rise time (s)",
        x_axis_label="Jl",
        x_axis_type="log",
        **ranges((1.0, 1e3), (0.0, 1.0)),
        **_FIG,
    )
    fTr.scatter("Jl", "rise_time", source=S["envelope"], color="color", size=5)
    figs.update(S=fS, T=fT, nichols=fN, step=fStep, load=fLoad, env_os=fOs, env_tr=fTr)
    return figs
