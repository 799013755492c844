"""Figure of a nested-loop simulation: positions and motor torque against the limit.

matplotlib is imported only inside the functions (via :func:`._common.new_figure`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InputError
from ._common import new_figure, style_axes

if TYPE_CHECKING:  # pragma: no cover - typing only
    from matplotlib.figure import Figure

__all__ = ["simulation_plot"]


def simulation_plot(result: Any, *, title: str | None = None) -> Figure:
    """Positions (top) and motor torque (bottom) of a simulated nested loop.

    The positions are drawn on the link side, as the study plots them: the
    reference ``r / Kr``, the motor angle ``qm / Kr`` (the output the position
    loop controls, divided by the gear ratio) and the link angle ``q``, in
    degrees. The torque panel shows the command ``Kt u_c``, the saturated
    motor torque ``um`` (held values drawn as steps in the discrete mode) and
    the limit lines ``+-torque_limit``.

    Parameters
    ----------
    result : flexjoint.simulate.nested.SimulationResult
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> from flexjoint.analysis.loops import LoopBlocks
    >>> from flexjoint.lti import zpk
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.simulate.nested import NestedControllers, SimulationSettings, simulate_nested
    >>> c = NestedControllers(load_parameter_set("comau_axis1"), LoopBlocks(Kt=1.0),
    ...                       zpk(0.5, [-1.0], [0.0]), 20.0)
    >>> res = simulate_nested(c, SimulationSettings(amplitude=2.0, duration=0.5))
    >>> fig = simulation_plot(res)
    >>> len(fig.axes), [l.get_label() for l in fig.axes[1].get_lines()][:3]
    (2, ['torque command Kt u_c', 'motor torque um (saturated)', 'limit +-25 N m'])
    """
    for name in ("t", "r", "qm", "q", "torque", "torque_command", "settings", "gear_ratio"):
        if not hasattr(result, name):
            raise InputError("result", f"must be a SimulationResult (missing {name!r})")
    t = np.asarray(result.t, dtype=float)
    kr = float(result.gear_ratio)
    deg = 180.0 / math.pi
    st = result.settings
    fig, axes = new_figure(2, 1, figsize=(7.5, 6.0), sharex=True)
    ax_p, ax_u = axes[0, 0], axes[1, 0]
    ax_p.plot(t, deg * np.asarray(result.r) / kr, "k--", linewidth=1.0, label="reference r / Kr")
    ax_p.plot(t, deg * np.asarray(result.qm) / kr, color="C0", label="motor angle qm / Kr")
    ax_p.plot(t, deg * np.asarray(result.q), color="C1", label="link angle q")
    style_axes(ax_p, ylabel="link-side angle (deg)")
    ax_p.legend(loc="best", fontsize="small")
    steps = "steps-post" if st.mode == "discrete" else "default"
    ax_u.plot(
        t,
        result.torque_command,
        color="C2",
        linewidth=1.0,
        drawstyle=steps,
        label="torque command Kt u_c",
    )
    ax_u.plot(t, result.torque, color="C3", drawstyle=steps, label="motor torque um (saturated)")
    lim = st.torque_limit
    if math.isfinite(lim):
        ax_u.axhline(lim, color="k", linestyle=":", linewidth=1.0, label=f"limit +-{lim:g} N m")
        ax_u.axhline(-lim, color="k", linestyle=":", linewidth=1.0)
        cmd = np.abs(np.asarray(result.torque_command))
        if cmd.size and float(cmd.max()) > 4 * lim:  # keep the saturated torque readable
            ax_u.set_ylim(-2.5 * lim, 2.5 * lim)
    style_axes(ax_u, xlabel="time (s)", ylabel="torque (N m)")
    ax_u.legend(loc="best", fontsize="small")
    unit = "rad" if st.reference == "step" else "rad/s"
    what = f"{st.reference} {st.amplitude:g} {unit} (motor side)"
    mode = st.mode if st.mode == "continuous" else f"discrete {st.fs:g} Hz, {st.method}"
    ax_p.set_title(title or f"Nested loop, torque saturation: {what}, {mode}", fontsize="medium")
    return fig
