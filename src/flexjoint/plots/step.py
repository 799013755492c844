"""Step-response figures with the final value and the time-domain spec markers."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import control
import numpy as np

from ..errors import InputError, check_finite
from ..lti import dcgain, is_stable
from ._common import TITLE_Y, check_siso, check_systems, new_figure, style_axes

if TYPE_CHECKING:  # pragma: no cover - typing only
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["step_plot"]

#: Samples of a simulated step response when no time vector is given.
DEFAULT_SAMPLES = 2000
#: Two final values closer than this (relative) share one "final value" line.
FINAL_VALUE_RTOL = 1e-9


def _check_spec(field: str, value: float | None, lo_open: float, hi: float | None) -> float | None:
    if value is None:
        return None
    ok = isinstance(value, (int, float, np.floating)) and not isinstance(value, bool)
    ok = ok and np.isfinite(value) and value > lo_open and (hi is None or value < hi)
    if not ok:
        rng = f"({lo_open:g}, {hi:g})" if hi is not None else f"> {lo_open:g}"
        raise InputError(field, f"must be a number in {rng}, got {value!r}")
    return float(value)


def _check_xy(label: str, data: Any) -> tuple[np.ndarray, np.ndarray]:
    field = f"responses[{label!r}]"
    try:
        t, y = data
        t = np.asarray(t, dtype=float)
        y = np.asarray(y, dtype=float).squeeze()
    except (TypeError, ValueError):
        raise InputError(field, "must be a control.LTI or a pair (t, y) of 1-D arrays") from None
    if t.ndim != 1 or y.ndim != 1 or t.size != y.size or t.size < 2:
        raise InputError(field, "t and y must be 1-D arrays of equal length >= 2")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
        raise InputError(field, "t and y must be finite")
    if np.any(np.diff(t) <= 0):
        raise InputError(field, "t must be strictly increasing")
    return t, y


def _simulate(
    systems: dict[str, control.LTI], t_final: float | None
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    if not systems:
        return {}
    if t_final is None:
        # python-control's automatic horizon; a two-point run gives it (the same
        # t_final as a full default run) without simulating every default sample
        t_final = max(float(control.step_response(s, T_num=2).time[-1]) for s in systems.values())
    t = np.linspace(0.0, t_final, DEFAULT_SAMPLES)
    out = {}
    for label, sys in systems.items():
        if sys.isdtime(strict=True):
            dt = float(sys.dt)
            td = np.arange(0.0, t_final + 0.5 * dt, dt)
            r = control.step_response(sys, T=td)
        else:
            r = control.step_response(sys, T=t)
        out[label] = (np.asarray(r.time), np.asarray(r.outputs).reshape(-1))
    return out


def step_plot(
    responses: Mapping[str, Any],
    spec_overshoot: float | None = None,
    spec_rise_time: float | None = None,
    *,
    spec_settling_time: float | None = None,
    settling_band: float = 0.05,
    final_value: float | None = None,
    t_final: float | None = None,
    ax: Axes | None = None,
    title: str | None = None,
    output_label: str = "Output",
    output_unit: str = "rad",
) -> Figure:
    """Step responses with the final-value line and optional spec markers.

    Parameters
    ----------
    responses : dict[str, control.LTI or (t, y)]
        Label -> a SISO system (its unit-step response is simulated) or a
        precomputed response ``(t, y)``.
    spec_overshoot : float, optional
        Allowed overshoot as a fraction of the final value, in (0, 1); drawn as
        a dashed horizontal line at ``(1 + spec_overshoot) * final``.
    spec_rise_time : float, optional
        Allowed 10-90 % rise time in seconds; drawn as a vertical line with a
        marker at (``spec_rise_time``, 90 % of the final value) that the
        response must have reached.
    spec_settling_time : float, optional
        Allowed settling time in seconds; drawn with the ``settling_band``
        (default 5 %, docs/method.md#metrics) around the final value.
    settling_band : float
        Relative half-width of the settling band, in (0, 1).
    final_value : float, optional
        Reference for the markers. Default: the DC gain for a stable system,
        the last sample for a ``(t, y)`` pair (see docs/method.md#metrics on why the DC gain
        is the better reference).
    t_final : float, optional
        Simulation horizon (s) for systems; default: python-control's choice
        for the slowest system.
    ax : Axes, optional
    title, output_label, output_unit : str, optional
        Axis annotation.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> T = control.tf([4.0], [1.0, 2.0, 4.0])
    >>> fig = step_plot({"T": T}, spec_overshoot=0.1, spec_rise_time=0.5, t_final=6.0)
    >>> labels = [l.get_label() for l in fig.axes[0].get_lines()]
    >>> labels[:3]
    ['T', 'final value', 'overshoot limit 10 %']
    """
    items = check_systems("responses", responses)
    spec_overshoot = _check_spec("spec_overshoot", spec_overshoot, 0.0, 1.0)
    spec_rise_time = _check_spec("spec_rise_time", spec_rise_time, 0.0, None)
    spec_settling_time = _check_spec("spec_settling_time", spec_settling_time, 0.0, None)
    settling_band = _check_spec("settling_band", settling_band, 0.0, 1.0)
    t_final = _check_spec("t_final", t_final, 0.0, None)
    if final_value is not None:
        final_value = check_finite("final_value", final_value)

    systems = {}
    data: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    finals: dict[str, float] = {}
    for label, val in items.items():
        if isinstance(val, control.LTI):
            systems[label] = check_siso(f"responses[{label!r}]", val)
        else:
            data[label] = _check_xy(label, val)
    sim = _simulate(systems, t_final)
    for label in items:
        if label in systems:
            sys = systems[label]
            stable = sys.isdtime(strict=True) or is_stable(control.ss(sys))
            if sys.isdtime(strict=True):
                finals[label] = float(np.real(control.dcgain(sys)))
            else:
                finals[label] = dcgain(sys) if stable else float(sim[label][1][-1])
        else:
            finals[label] = float(data[label][1][-1])
    data.update(sim)
    if final_value is not None:
        finals = dict.fromkeys(finals, final_value)

    if ax is None:
        fig, axs = new_figure(figsize=(7.0, 4.5), layout="fixed")
        ax = axs[0, 0]
    fig = ax.figure
    colors = {}
    for i, label in enumerate(items):
        t, y = data[label]
        drawstyle = "steps-post" if label in systems and systems[label].isdtime(True) else None
        (line,) = ax.plot(t, y, color=f"C{i % 10}", label=label, drawstyle=drawstyle or "default")
        colors[label] = line.get_color()

    vals = np.array(list(finals.values()))
    common = np.allclose(vals, vals[0], rtol=FINAL_VALUE_RTOL, atol=0.0)
    refs = {"": float(vals[0])} if common else finals
    for key, yf in refs.items():
        color = "k" if common else colors[key]
        suffix = "" if common else f" ({key})"
        ax.axhline(yf, color=color, linestyle=":", linewidth=1.0, label=f"final value{suffix}")
        if spec_overshoot is not None:
            ax.axhline(
                yf * (1.0 + spec_overshoot),
                color="tab:red" if common else color,
                linestyle="--",
                linewidth=1.0,
                label=f"overshoot limit {100 * spec_overshoot:g} %{suffix}",
            )
        if spec_rise_time is not None:
            ax.plot(
                [spec_rise_time],
                [0.9 * yf],
                marker="x",
                markersize=9,
                markeredgewidth=2.0,
                linestyle="none",
                color="tab:green" if common else color,
                label=f"90 % by rise-time limit{suffix}",
            )
        if spec_settling_time is not None:
            for sgn in (1.0, -1.0):
                ax.axhline(
                    yf * (1.0 + sgn * settling_band),
                    color="tab:purple" if common else color,
                    linestyle="-.",
                    linewidth=0.8,
                    label=f"±{100 * settling_band:g} % band{suffix}" if sgn > 0 else "_nolegend_",
                )
    if spec_rise_time is not None:
        ax.axvline(
            spec_rise_time,
            color="tab:green",
            linestyle="--",
            linewidth=1.0,
            label=f"rise-time limit {spec_rise_time:g} s",
        )
    if spec_settling_time is not None:
        ax.axvline(
            spec_settling_time,
            color="tab:purple",
            linestyle="--",
            linewidth=1.0,
            label=f"settling-time limit {spec_settling_time:g} s",
        )
    ax.set_xlim(0.0, max(float(data[k][0][-1]) for k in items))
    style_axes(ax, xlabel="Time t [s]", ylabel=f"{output_label} [{output_unit}]")
    ax.legend(loc="best", fontsize="small")
    if title:
        ax.set_title(title, y=TITLE_Y)
    return fig
