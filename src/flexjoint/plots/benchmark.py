"""Figure of benchmark runs: tool position and controller torque over time.

Examples
--------
>>> import numpy as np
>>> t = np.arange(11) * 0.1
>>> fig = benchmark_plot({"run": (t, np.sin(t), np.cos(t[:-1]))})
>>> len(fig.axes)
2
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InputError
from ._common import new_figure, style_axes

if TYPE_CHECKING:  # pragma: no cover - typing only
    from matplotlib.figure import Figure

__all__ = ["benchmark_plot"]


def _signals(label: str, run: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if isinstance(run, tuple) and len(run) == 3:
        t, z, u = run
    else:
        t, z, u = getattr(run, "t", None), getattr(run, "z", None), getattr(run, "u", None)
    if t is None or z is None or u is None:
        raise InputError(f"runs[{label!r}]", "must have t, z, u (a SimResult or a 3-tuple)")
    t, z, u = (np.asarray(v, dtype=float) for v in (t, z, u))
    if len(z) != len(t) or len(u) not in (len(t), len(t) - 1):
        raise InputError(
            f"runs[{label!r}]", "need len(z) = len(t) and len(u) in {len(t), len(t)-1}"
        )
    return t, z, u


def benchmark_plot(runs: Mapping[str, Any], *, title: str | None = None) -> Figure:
    """Tool position ``z`` [mm] (top) and held torque ``u`` [N m] (bottom).

    Parameters
    ----------
    runs : mapping
        ``{label: run}`` with ``run`` a benchmark ``SimResult`` or a tuple
        ``(t, z, u)``; ``u`` may have one sample less than ``t`` (held values).
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        Two axes sharing the time axis [s]; one line per run in each.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 1.0, 11)
    >>> fig = benchmark_plot({"a": (t, 2.0 * t, np.zeros(10)), "b": (t, t, np.ones(11))},
    ...                      title="demo")
    >>> [ax.get_ylabel() for ax in fig.axes], [len(ax.get_lines()) for ax in fig.axes]
    (['tool position z [mm]', 'torque u [N m]'], [2, 2])
    >>> fig.get_suptitle()
    'demo'
    """
    if not isinstance(runs, Mapping) or not runs:
        raise InputError("runs", "must be a non-empty mapping {label: run}")
    fig, axes = new_figure(2, 1, figsize=(9.0, 6.0), sharex=True)
    az, au = axes[0, 0], axes[1, 0]
    for label, run in runs.items():
        t, z, u = _signals(str(label), run)
        az.plot(t, z, lw=0.7, label=str(label))
        tu = t[: len(u)]
        au.step(tu, u, where="post", lw=0.5, label=str(label))
    style_axes(az, ylabel="tool position z [mm]")
    style_axes(au, xlabel="time [s]", ylabel="torque u [N m]")
    if len(runs) <= 12:
        az.legend(fontsize="small", ncol=2)
    if title:
        fig.suptitle(title)
    return fig
