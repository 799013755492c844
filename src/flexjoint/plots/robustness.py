"""Figures of robustness sweeps: metric histograms and metric-vs-parameter scatter.

Both take the flat columns of a batch result (``BatchResult.columns()``: one
``(N,)`` array per parameter and per metric) and plot only finite values
(unstable samples have NaN metrics and are counted in the titles instead).

Examples
--------
>>> import numpy as np
>>> cols = {"Kr": np.linspace(170, 210, 50), "overshoot": np.linspace(0, 0.02, 50),
...         "rise_time": np.full(50, 0.06)}
>>> len(metric_histograms(cols, ("overshoot", "rise_time")).axes)
2
>>> len(metric_scatter(cols, ("Kr",), ("overshoot",)).axes)
1
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InputError
from ._common import new_figure, style_axes

if TYPE_CHECKING:  # pragma: no cover - typing only
    from matplotlib.figure import Figure

__all__ = ["METRIC_LABELS", "metric_histograms", "metric_scatter"]

#: Axis labels (with units and scaling) of the metrics a sweep reports.
METRIC_LABELS = {
    "overshoot": ("overshoot [%]", 100.0),
    "rise_time": ("rise time 10-90 % [s]", 1.0),
    "settling_time_5%": ("settling time 5 % [s]", 1.0),
    "settling_time_2%": ("settling time 2 % [s]", 1.0),
    "peak_time": ("peak time [s]", 1.0),
    "spectral_abscissa": ("max Re(pole) [1/s]", 1.0),
}
#: Scatter plots show at most this many points (evenly strided), to keep SVGs small.
MAX_SCATTER_POINTS = 4000


def _column(columns: Mapping[str, Any], name: str) -> np.ndarray:
    if name not in columns:
        raise InputError("columns", f"has no column {name!r}; available: {sorted(columns)}")
    return np.asarray(columns[name], dtype=float).reshape(-1)


def _label(name: str) -> tuple[str, float]:
    return METRIC_LABELS.get(name, (name, 1.0))


def metric_histograms(
    columns: Mapping[str, Any],
    metrics: Sequence[str] = ("overshoot", "rise_time", "settling_time_5%"),
    *,
    bins: int = 40,
    title: str | None = None,
) -> Figure:
    """One histogram per metric over the samples (finite values only).

    Parameters
    ----------
    columns : mapping
        Column name -> ``(N,)`` values (``BatchResult.columns()``).
    metrics : sequence of str
        Columns to plot, one axes each.
    bins : int
        Histogram bins (>= 1).
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        One axes per metric, titled with the count of finite samples.

    Examples
    --------
    >>> import numpy as np
    >>> cols = {"overshoot": np.array([0.01, 0.02, np.nan]),
    ...         "rise_time": np.array([0.05, 0.06, 0.07])}
    >>> fig = metric_histograms(cols, ("overshoot", "rise_time"), bins=5)
    >>> [ax.get_xlabel() for ax in fig.axes]
    ['overshoot [%]', 'rise time 10-90 % [s]']
    >>> [ax.get_title() for ax in fig.axes]
    ['2 of 3 finite', '3 of 3 finite']
    """
    if not metrics:
        raise InputError("metrics", "give at least one metric column")
    if isinstance(bins, bool) or not isinstance(bins, int) or bins < 1:
        raise InputError("bins", f"must be an integer >= 1, got {bins!r}")
    fig, axes = new_figure(1, len(metrics), figsize=(3.6 * len(metrics), 3.4))
    for ax, name in zip(axes[0], metrics, strict=True):
        label, scale = _label(name)
        x = _column(columns, name)
        ok = np.isfinite(x)
        if ok.any():
            ax.hist(scale * x[ok], bins=bins, color="C0", alpha=0.85)
        ax.set_xlabel(label)
        ax.set_ylabel("samples")
        ax.set_title(f"{int(ok.sum())} of {x.size} finite", fontsize=9)
        style_axes(ax)
    if title:
        fig.suptitle(title)
    return fig


def metric_scatter(
    columns: Mapping[str, Any],
    parameters: Sequence[str],
    metrics: Sequence[str] = ("overshoot", "rise_time", "settling_time_5%"),
    *,
    title: str | None = None,
) -> Figure:
    """Every metric against every uncertain parameter (rows: metrics, columns: parameters).

    At most :data:`MAX_SCATTER_POINTS` samples are drawn (evenly strided).

    Parameters
    ----------
    columns : mapping
        Column name -> ``(N,)`` values (``BatchResult.columns()``), all of the
        same length.
    parameters : sequence of str
        Parameter columns, one axes column each (x axes).
    metrics : sequence of str
        Metric columns, one axes row each (y axes, scaled as in
        :data:`METRIC_LABELS`, e.g. overshoot in %).
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        ``len(metrics) x len(parameters)`` axes; non-finite points are left out.

    Examples
    --------
    >>> import numpy as np
    >>> cols = {"Kr": np.linspace(170.0, 210.0, 4), "Jl": np.linspace(1.0, 2.0, 4),
    ...         "overshoot": np.array([0.01, np.nan, 0.02, 0.03]), "rise_time": np.full(4, 0.06)}
    >>> fig = metric_scatter(cols, ("Kr", "Jl"), ("overshoot", "rise_time"))
    >>> len(fig.axes), fig.axes[2].get_xlabel()
    (4, 'Kr')
    >>> fig.axes[0].get_lines()[0].get_ydata().tolist()  # overshoot in %, NaN dropped
    [1.0, 2.0, 3.0]
    """
    if not parameters or not metrics:
        raise InputError("parameters", "give at least one parameter and one metric")
    fig, axes = new_figure(
        len(metrics),
        len(parameters),
        figsize=(2.9 * len(parameters) + 0.8, 2.4 * len(metrics) + 0.6),
    )
    n = _column(columns, parameters[0]).size
    stride = max(1, int(np.ceil(n / MAX_SCATTER_POINTS)))
    for i, name in enumerate(metrics):
        label, scale = _label(name)
        y = _column(columns, name)[::stride]
        for j, par in enumerate(parameters):
            ax = axes[i, j]
            x = _column(columns, par)[::stride]
            ok = np.isfinite(x) & np.isfinite(y)
            ax.plot(x[ok], scale * y[ok], ".", ms=2.0, alpha=0.5, color="C0")
            if i == len(metrics) - 1:
                ax.set_xlabel(par)
            if j == 0:
                ax.set_ylabel(label, fontsize=8)
            style_axes(ax)
    if title:
        fig.suptitle(title)
    return fig
