"""Figures of the automatic design: the search path, the loop shapes against the
weights, the Nichols chart of the checked plants, the rated step under the torque
limit, the load-torque step and the margins over the inertia range.

Every function draws arrays that :mod:`flexjoint.autodesign.report_data`
computed (plain mappings, so this module imports nothing of the design); none
forms a loop or simulates.  Fixed layouts (no constrained-layout passes), one
figure per call.

Examples
--------
>>> import numpy as np
>>> fig = path_plot({"run": np.arange(3), "violation": np.array([2.0, 0.5, -0.1]),
...                  "gamma_v": np.ones(3), "gamma_p": np.ones(3),
...                  "binding": ["rise_time", "overshoot", "overshoot"]})
>>> len(fig.axes)
2
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InputError
from ._common import TITLE_Y, new_figure, style_axes

if TYPE_CHECKING:  # pragma: no cover - typing only
    from matplotlib.figure import Figure

__all__ = [
    "load_step_plot",
    "loop_shapes_plot",
    "margins_plot",
    "nichols_family_plot",
    "path_plot",
    "rated_step_plot",
]

#: Line styles of the bound curves (the plain bound, then the bound times gamma).
_BOUND_STYLES = ("--", ":")
#: Colours of the groups of checked plants in :func:`margins_plot`.
_GROUP_COLORS = {"nominal box": "C0", "box corners": "C1", "worst-case search": "C3"}
#: Legend entries longer than this are cut (plant labels can be long).
_LABEL_CHARS = 60


def _short(label: str) -> str:
    return label if len(label) <= _LABEL_CHARS else label[: _LABEL_CHARS - 1] + "…"


def _arr(field: str, v: Any, n: int | None = None) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if n is not None and a.size != n:
        raise InputError(field, f"expected {n} values, got {a.size}")
    return a


def path_plot(path: Mapping[str, Any], *, title: str | None = None) -> Figure:
    """The search path: each run's worst-case violation (binding spec written beside
    it) and the γ of both loops.

    Parameters
    ----------
    path : mapping
        ``run``, ``violation`` (``<= 0``: every spec met on the search set;
        ``inf``: synthesis failed), ``gamma_v``, ``gamma_p`` arrays and
        ``binding`` (one name per run).
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        Two axes: violation (symmetric-log scale), γ.

    Examples
    --------
    >>> fig = path_plot({"run": [0, 1], "violation": [np.inf, 0.3], "gamma_v": [np.nan, 1.1],
    ...                  "gamma_p": [np.nan, 1.4], "binding": ["synthesis", "rise_time"]})
    >>> fig.axes[0].get_yscale()
    'symlog'
    """
    run = _arr("path.run", path["run"])
    n = run.size
    viol = _arr("path.violation", path["violation"], n)
    gv, gp = _arr("path.gamma_v", path["gamma_v"], n), _arr("path.gamma_p", path["gamma_p"], n)
    binding = list(path["binding"])
    if len(binding) != n:
        raise InputError("path.binding", f"expected {n} names, got {len(binding)}")
    fig, axes = new_figure(2, 1, figsize=(7.5, 5.6), layout="fixed", sharex=True)
    ax, axg = axes[0, 0], axes[1, 0]
    ok = np.isfinite(viol)
    ax.plot(run[ok], viol[ok], color="0.6", lw=0.8)
    met = ok & (viol <= 0)
    ax.plot(run[ok & ~met], viol[ok & ~met], "o", color="C3", label="a spec missed")
    ax.plot(run[met], viol[met], "o", color="C2", label="every spec met (search set)")
    top = float(np.nanmax(np.where(ok, viol, np.nan))) if ok.any() else 1.0
    fail = ~ok
    ax.plot(run[fail], np.full(fail.sum(), max(top, 1.0)), "x", color="k",
            label="no controller (synthesis failed)")  # fmt: skip
    for x, y, b in zip(run, np.where(ok, viol, max(top, 1.0)), binding, strict=True):
        ax.annotate(b.replace("_", " "), (x, y), xytext=(3, 4), textcoords="offset points",
                    fontsize=6, rotation=30)  # fmt: skip
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_yscale("symlog", linthresh=0.01)
    lo = float(np.nanmin(np.where(ok, viol, np.nan))) if ok.any() else -1.0
    ax.set_ylim(min(lo * 3.0, -0.03), max(top, 1.0) * 30.0)  # room for the annotations
    ax.legend(fontsize="small", loc="lower left")
    style_axes(ax, ylabel="worst violation (limit = 0)")
    axg.plot(run, gv, "s-", ms=4, label="γ velocity loop")
    axg.plot(run, gp, "^-", ms=4, label="γ position loop")
    axg.legend(fontsize="small")
    style_axes(axg, xlabel="synthesis run", ylabel="γ (re-measured)")
    ax.set_title(title or "Search path", y=TITLE_Y)
    return fig


def loop_shapes_plot(
    omega: Any, loops: Mapping[str, Mapping[str, Any]], *, title: str | None = None
) -> Figure:
    """``|S|``, ``|T|``, ``|K S|`` of every loop (rows) against their weight bounds.

    Parameters
    ----------
    omega : array
        Frequencies [rad/s].
    loops : mapping
        Loop name -> ``{"curves": {"S"|"T"|"KS": {label: magnitudes}}, "bounds":
        {"S"|"T"|"KS": {label: magnitudes}}}`` (the first curve solid and thick,
        bounds dashed then dotted).
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        ``len(loops) x 3`` axes.

    Examples
    --------
    >>> w = np.logspace(-1, 2, 5)
    >>> fig = loop_shapes_plot(w, {"position": {"curves": {"S": {"nominal": w / (1 + w)}},
    ...                                         "bounds": {"S": {"|W1|^-1": 2 * w}}}})
    >>> len(fig.axes), fig.axes[0].get_xscale()
    (3, 'log')
    """
    w = _arr("omega", omega)
    if not loops:
        raise InputError("loops", "needs at least one loop")
    from matplotlib.ticker import LogLocator, NullLocator

    fig, axes = new_figure(len(loops), 3, figsize=(12.0, 3.4 * len(loops)), layout="fixed")
    names = {"S": "|S|", "T": "|T|", "KS": "|K S|"}
    for r, (loop, data) in enumerate(loops.items()):
        for c, key in enumerate(("S", "T", "KS")):
            ax = axes[r, c]
            for k, (label, mag) in enumerate(data.get("curves", {}).get(key, {}).items()):
                ax.loglog(w, _arr(f"loops.{loop}.{key}", mag, w.size), lw=1.8 if k == 0 else 1.0,
                          color=f"C{k}", label=_short(label))  # fmt: skip
            for k, (label, mag) in enumerate(data.get("bounds", {}).get(key, {}).items()):
                ax.loglog(w, _arr(f"loops.{loop}.bounds", mag, w.size), color="k", lw=1.0,
                          ls=_BOUND_STYLES[k % 2], label=label)  # fmt: skip
            if not data.get("bounds", {}).get(key):
                ax.text(0.02, 0.03, f"no weight on {names[key]}", transform=ax.transAxes,
                        fontsize=7, color="0.4")  # fmt: skip
            # decades only on the magnitude axes: minor log ticks are most of the drawing time
            ax.yaxis.set_major_locator(LogLocator(numticks=6))
            ax.yaxis.set_minor_locator(NullLocator())
            if ax.lines:
                # where the curves are not: low |S| at low, low |T| at high frequencies
                where = {"S": "upper left", "T": "lower left", "KS": "lower center"}[key]
                ax.legend(fontsize=6, loc=where)
            style_axes(ax, xlabel="ω [rad/s]" if r == len(loops) - 1 else None,
                       ylabel=f"{names[key]} ({loop})")  # fmt: skip
    axes[0, 0].set_title(title or "Loop shapes against the synthesis weights", y=TITLE_Y,
                         loc="left")  # fmt: skip
    return fig


def _locus_shifts(lo: float, hi: float) -> list[float]:
    k_lo, k_hi = int(np.floor(lo / 360.0)), int(np.ceil(hi / 360.0))
    return [360.0 * (k + 1) for k in range(k_lo, k_hi)] or [0.0]


def nichols_family_plot(
    nichols: Mapping[str, Mapping[str, Any]],
    *,
    gain_lim: tuple[float, float] = (-40.0, 40.0),
    title: str | None = None,
) -> Figure:
    """Nichols charts of the open loops (one axes per loop): a family of checked
    plants (thin), named curves (thick) and the constant-``|S|``/``|T|`` loci.

    Parameters
    ----------
    nichols : mapping
        Loop -> ``{"family": (phase (M, W), gain (M, W)), "family_label": str,
        "curves": {label: (phase, gain)}, "loci": {label: (phase, gain) over
        [-360°, 0°]}}`` [deg, dB]; the loci are repeated every 360° in range.
    gain_lim : (float, float)
        Gain axis [dB].
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> ph = np.linspace(-100.0, -250.0, 5)
    >>> g = np.linspace(30.0, -30.0, 5)
    >>> fig = nichols_family_plot({"position": {"family": (ph[None], g[None]),
    ...                            "curves": {"nominal": (ph, g)},
    ...                            "loci": {"|T| = 0.4 dB": (ph, 0 * g)}}})
    >>> len(fig.axes)
    1
    """
    from matplotlib.collections import LineCollection

    if not nichols:
        raise InputError("nichols", "needs at least one loop")
    fig, axes = new_figure(1, len(nichols), figsize=(6.0 * len(nichols), 5.0), layout="fixed")
    for c, (loop, data) in enumerate(nichols.items()):
        ax = axes[0, c]
        phases = []
        fam = data.get("family")
        if fam is not None:
            fph, fg = np.atleast_2d(fam[0]), np.atleast_2d(fam[1])
            segs = [np.column_stack([p, g]) for p, g in zip(fph, fg, strict=True)]
            ax.add_collection(LineCollection(segs, colors="0.6", linewidths=0.6, alpha=0.6,
                                             label=data.get("family_label", "plants")))  # fmt: skip
            phases.append(fph[(fg >= gain_lim[0]) & (fg <= gain_lim[1])])
        for k, (label, (ph0, g0)) in enumerate(data.get("curves", {}).items()):
            ph, g = _arr("curves.phase", ph0), _arr("curves.gain", g0)
            ax.plot(ph, g, color=f"C{k}", lw=1.6, label=_short(label))
            phases.append(ph[(g >= gain_lim[0]) & (g <= gain_lim[1])])
        allph = np.concatenate([np.ravel(p) for p in phases]) if phases else np.zeros(0)
        allph = allph[np.isfinite(allph)]
        lo = min(float(allph.min()) if allph.size else -270.0, -270.0)
        hi = max(float(allph.max()) if allph.size else -90.0, -90.0)
        lo, hi = 45.0 * np.floor(lo / 45.0), 45.0 * np.ceil(hi / 45.0)
        for k, (label, (lph, lg)) in enumerate(data.get("loci", {}).items()):
            for j, sh in enumerate(_locus_shifts(lo, hi)):
                ax.plot(np.asarray(lph) + sh, lg, ls="--" if k == 0 else "-.", lw=1.1,
                        color="k" if k == 0 else "0.45",
                        label=label if j == 0 else "_nolegend_")  # fmt: skip
        for j, sh in enumerate(_locus_shifts(lo, hi)):
            ax.plot([-180.0 + sh], [0.0], "+", ms=11, mew=2, color="k",
                    label="critical point" if j == 0 else "_nolegend_")  # fmt: skip
        ax.set_xlim(lo, hi)
        ax.set_ylim(*gain_lim)
        ax.legend(fontsize=6, loc="lower left")
        style_axes(ax, xlabel="open-loop phase [deg]", ylabel="open-loop gain [dB]")
        ax.set_title(f"{loop} loop" if title is None else f"{title}: {loop} loop", y=TITLE_Y)
    return fig


def rated_step_plot(
    steps: Mapping[str, Mapping[str, Any]], torque_limit: float, *, title: str | None = None
) -> Figure:
    """The rated step with the torque limit: angles per unit of the step (top) and
    the motor torque against ``±torque_limit`` (bottom), one colour per plant.

    Parameters
    ----------
    steps : mapping
        Label -> ``{"t", "qm", "link", "torque"}`` arrays (entries with an
        ``"error"`` instead are listed in the title, not drawn).
    torque_limit : float
        N m (drawn dashed).
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> t = np.linspace(0, 1, 5)
    >>> fig = rated_step_plot({"nominal": {"t": t, "qm": t, "link": t, "torque": 10 * t}}, 25.0)
    >>> len(fig.axes), len(fig.axes[1].lines)
    (2, 3)
    """
    fig, axes = new_figure(2, 1, figsize=(7.5, 6.0), layout="fixed", sharex=True)
    ax, axt = axes[0, 0], axes[1, 0]
    failed = []
    k = 0
    for label, s in steps.items():
        if "error" in s:
            failed.append(label)
            continue
        t = _arr("steps.t", s["t"])
        ax.plot(t, _arr("steps.qm", s["qm"], t.size), color=f"C{k}", lw=1.4,
                label=_short(f"qm: {label}"))  # fmt: skip
        ax.plot(t, _arr("steps.link", s["link"], t.size), color=f"C{k}", lw=0.9, ls="--",
                label="Kr q (link)" if k == 0 else "_nolegend_")  # fmt: skip
        axt.plot(t, _arr("steps.torque", s["torque"], t.size), color=f"C{k}", lw=1.2)
        k += 1
    ax.axhline(1.0, color="0.4", lw=0.7)
    for sgn in (1.0, -1.0):
        axt.axhline(sgn * torque_limit, color="k", ls="--", lw=0.9,
                    label=f"±{torque_limit:g} N m limit" if sgn > 0 else "_nolegend_")  # fmt: skip
    ax.legend(fontsize=6, loc="lower right")
    axt.legend(fontsize="small", loc="upper right")
    style_axes(ax, ylabel="angle / step amplitude")
    style_axes(axt, xlabel="t [s]", ylabel="motor torque um [N m]")
    head = title or "Rated step under the torque limit (saturated simulation)"
    if failed:
        head += f"; not simulated: {len(failed)}"
    ax.set_title(head, y=TITLE_Y)
    return fig


def load_step_plot(
    load: Mapping[str, Mapping[str, Any]], band: float = 0.02, *, title: str | None = None
) -> Figure:
    """Motor-angle error after a load-torque step, with the recovery band of the
    first entry (``±band`` times its peak) and every entry's recovery time.

    Parameters
    ----------
    load : mapping
        Label -> ``{"t", "error", "peak", "recovery"}``.
    band : float
        Recovery band as a fraction of the peak.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> t = np.linspace(0, 3, 31)
    >>> e = t * np.exp(-5 * t)
    >>> fig = load_step_plot({"worst": {"t": t, "error": e, "peak": e.max(), "recovery": 1.2}})
    >>> len(fig.axes)
    1
    """
    if not load:
        raise InputError("load", "needs at least one response")
    fig, axes = new_figure(1, 1, figsize=(7.5, 4.2), layout="fixed")
    ax = axes[0, 0]
    for k, (label, s) in enumerate(load.items()):
        t = _arr("load.t", s["t"])
        ax.plot(t, _arr("load.error", s["error"], t.size), color=f"C{k}", lw=1.3,
                label=_short(f"{label} (recovery {s['recovery']:.3g} s)"))  # fmt: skip
        if np.isfinite(s["recovery"]):
            ax.axvline(s["recovery"], color=f"C{k}", ls=":", lw=0.9)
        if k == 0:
            text = f"±{100 * band:g} % of the peak"
            for sgn in (1.0, -1.0):
                ax.axhline(sgn * band * s["peak"], color="k", ls="--", lw=0.8,
                           label=text if sgn > 0 else "_nolegend_")  # fmt: skip
    ax.legend(fontsize=6, loc="upper right")
    style_axes(ax, xlabel="t [s]", ylabel="motor-angle error [rad]")
    ax.set_title(title or "1 N m load-torque step on the link (reference at rest)", y=TITLE_Y)
    return fig


def margins_plot(margins: Mapping[str, Any], *, title: str | None = None) -> Figure:
    """Phase and gain margins of both loops against the link inertia, one colour per
    group of checked plants, with the spec floors dashed.

    Parameters
    ----------
    margins : mapping
        ``Jl`` and ``group`` (one name per plant), ``velocity_phase_margin``,
        ``velocity_gain_margin``, ``position_phase_margin``,
        ``position_gain_margin`` arrays (or ``None``), ``limits`` (name -> floor).
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        ``2 x 2`` axes (rows: loops; columns: phase, gain margin).

    Examples
    --------
    >>> m = {"Jl": [122.0, 1647.0], "group": ["nominal box", "box corners"],
    ...      "velocity_phase_margin": [50.0, 48.0], "velocity_gain_margin": [20.0, np.inf],
    ...      "position_phase_margin": [80.0, 70.0], "position_gain_margin": [30.0, 30.0],
    ...      "limits": {"velocity_phase_margin": 45.0}}
    >>> len(margins_plot(m).axes)
    4
    """
    jl = _arr("margins.Jl", margins["Jl"])
    group = np.asarray(list(margins["group"]), dtype=object)
    if group.size != jl.size:
        raise InputError("margins.group", f"expected {jl.size} names, got {group.size}")
    fig, axes = new_figure(2, 2, figsize=(10.0, 6.4), layout="fixed", sharex=True)
    keys = (("velocity_phase_margin", "velocity_gain_margin"),
            ("position_phase_margin", "position_gain_margin"))  # fmt: skip
    for r, row in enumerate(keys):
        for c, key in enumerate(row):
            ax = axes[r, c]
            v = margins.get(key)
            if v is not None:
                v = _arr(f"margins.{key}", v, jl.size)
                for g, color in _GROUP_COLORS.items():
                    sel = np.flatnonzero((group == g) & np.isfinite(v))
                    if sel.size:
                        sel = sel[np.argsort(jl[sel], kind="stable")]
                        # the nominal box is a grid over the inertia: a line, not markers
                        ax.plot(jl[sel], v[sel], "-" if g == "nominal box" else ".", ms=3,
                                color=color, label=f"{g} ({sel.size})")  # fmt: skip
                inf = np.isinf(v) & (v > 0)
                if inf.any():
                    ax.text(0.02, 0.95, f"{int(inf.sum())} plants without a crossing (inf)",
                            transform=ax.transAxes, fontsize=6, va="top")  # fmt: skip
            lim = margins.get("limits", {}).get(key)
            if lim is not None:
                ax.axhline(lim, color="k", ls="--", lw=0.9, label=f"floor {lim:g}")
            ax.set_xscale("log")
            if ax.lines:
                ax.legend(fontsize=6, loc="lower right")
            unit = "deg" if "phase" in key else "dB"
            style_axes(ax, xlabel="link inertia Jl [kg m^2]" if r == 1 else None,
                       ylabel=f"{key.replace('_', ' ')} [{unit}]")  # fmt: skip
    axes[0, 0].set_title(title or "Margins over the checked plants", y=TITLE_Y, loc="left")
    return fig
