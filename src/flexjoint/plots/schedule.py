"""Figures of an inertia schedule: metrics against ``Jl`` and the certificate's rate curve.

Both draw arrays a computation returned (:mod:`flexjoint.schedule.frozen`,
:mod:`flexjoint.schedule.closed_loop`); neither computes a loop.

Examples
--------
>>> import numpy as np
>>> jl = np.geomspace(122.0, 1648.0, 20)
>>> fig = schedule_metrics_plot(jl, {"overshoot": np.zeros(20), "link_overshoot": 0.005 + 0 * jl,
...                                  "rise_time": 0.15 + 0 * jl},
...                             limits={"overshoot": 0.01, "rise_time": 0.2})
>>> len(fig.axes)
2
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InputError
from ._common import new_figure, style_axes

if TYPE_CHECKING:  # pragma: no cover - typing only
    from matplotlib.figure import Figure

__all__ = ["rate_curve_plot", "schedule_metrics_plot"]

_PERCENT = {"overshoot", "link_overshoot"}


def schedule_metrics_plot(
    jl: Any,
    series: Mapping[str, Any],
    *,
    limits: Mapping[str, float] | None = None,
    grid: Sequence[float] = (),
    title: str | None = None,
) -> Figure:
    """Overshoots (top, %) and times (bottom, s) against the link inertia.

    Parameters
    ----------
    jl : array
        Inertias [kg m^2], ``(N,)``.
    series : mapping
        Name -> ``(N,)`` values; names containing ``overshoot`` go to the top
        axes (fractions, drawn in %), the others (times, s) to the bottom.
    limits : mapping, optional
        Name -> requirement, drawn as a dashed line.
    grid : sequence of float, optional
        Design inertias, marked on both axes.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import numpy as np
    >>> fig = schedule_metrics_plot(np.array([100.0, 1000.0]),
    ...                             {"rise_time": np.array([0.1, 0.15])}, grid=(463.0,))
    >>> fig.axes[1].get_xscale()
    'log'
    """
    x = np.asarray(jl, dtype=float).reshape(-1)
    if x.size == 0 or np.any(~np.isfinite(x)) or np.any(x <= 0):
        raise InputError("jl", "must be positive finite inertias")
    fig, grid_axes = new_figure(2, 1, sharex=True, figsize=(6.4, 5.2))
    axes = list(grid_axes[:, 0])
    ax_o, ax_t = axes
    for name, v in series.items():
        y = np.asarray(v, dtype=float).reshape(-1)
        if y.shape != x.shape:
            raise InputError(f"series.{name}", f"expected {x.size} values, got {y.size}")
        pct = "overshoot" in name
        ax = ax_o if pct else ax_t
        ax.plot(x, 100 * y if pct else y, label=name.replace("_", " "))
        lim = (limits or {}).get(name)
        if lim is not None:
            ax.axhline(100 * lim if pct else lim, ls="--", lw=0.8, color="0.3")
    for g in grid:
        for ax in axes:
            ax.axvline(g, ls=":", lw=0.8, color="0.5")
    for ax in axes:
        ax.set_xscale("log")
        if any(not ln.get_label().startswith("_") for ln in ax.lines):
            ax.legend(fontsize="small")
    style_axes(ax_o, ylabel="overshoot [%]")
    style_axes(ax_t, xlabel="link inertia Jl [kg m^2]", ylabel="time [s]")
    if title:
        fig.suptitle(title)
    return fig


def rate_curve_plot(
    rates: Any,
    gains: Any,
    *,
    frozen_max: float | None = None,
    certified_rate: float | None = None,
    xlabel: str = "|dJl/dt| [kg m^2/s]",
    title: str | None = None,
) -> Figure:
    """The certified L2 gain against the rate of variation of the inertia.

    Parameters
    ----------
    rates : array
        Rates (``(M,)``, the inertia's or ``p``'s, as ``xlabel`` says).
    gains : array
        Certified L2 gains at those rates (NaN: not certified).
    frozen_max : float, optional
        The largest frozen-inertia H∞ norm (a lower bound), drawn dashed.
    certified_rate : float, optional
        The largest certified rate, drawn as a vertical line.
    xlabel : str
        Label of the rate axis.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> fig = rate_curve_plot([0.0, 10.0, 100.0], [1.0, 1.1, 1.5], frozen_max=1.0,
    ...                       certified_rate=100.0)
    >>> len(fig.axes[0].lines)
    3
    """
    r = np.asarray(rates, dtype=float).reshape(-1)
    g = np.asarray(gains, dtype=float).reshape(-1)
    if r.shape != g.shape or r.size == 0:
        raise InputError("gains", "one gain per rate")
    fig, grid_axes = new_figure(1, 1, figsize=(6.4, 3.6))
    ax = grid_axes[0, 0]
    ax.plot(r, g, marker="o", label="certified L2 gain")
    if frozen_max is not None:
        ax.axhline(frozen_max, ls="--", lw=0.8, color="0.3", label="max frozen H-inf norm")
    if certified_rate is not None:
        ax.axvline(certified_rate, ls=":", color="C3", label="largest certified rate")
    ax.legend(fontsize="small")
    style_axes(ax, xlabel=xlabel, ylabel="L2 gain")
    if title:
        fig.suptitle(title)
    return fig
