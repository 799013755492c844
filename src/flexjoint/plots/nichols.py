"""Nichols chart of open loops with the constant-|T| and constant-|S| loci.

The loci come from :mod:`flexjoint.analysis.nichols_loci` (pure computation); this
module only evaluates open-loop frequency responses and draws. Many loops
(e.g. hundreds of samples of an uncertainty box) are drawn as one
:class:`~matplotlib.collections.LineCollection` per label.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import control
import numpy as np

from ..analysis.nichols_loci import gain_db, s_locus_curve, t_locus_curve
from ..errors import InputError
from ._common import (
    TITLE_Y,
    check_omega,
    check_siso,
    check_systems,
    frequency_response,
    new_figure,
    style_axes,
    unwrapped_phase_deg,
)

if TYPE_CHECKING:  # pragma: no cover - typing only
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["LOCUS_GID_S", "LOCUS_GID_T", "nichols_curve", "nichols_plot"]

#: ``gid`` of the drawn constant-|T| / constant-|S| locus lines (for tests, SVG ids).
LOCUS_GID_T = "locus-T"
LOCUS_GID_S = "locus-S"
#: ``gid`` of the critical-point marker.
CRITICAL_GID = "critical-point"
#: The automatic axis limits only consider loop points with gains in this
#: window (dB), so very low / very high frequencies do not squash the region
#: around the critical point; pass ``gain_lim`` / ``phase_lim`` to override.
GAIN_WINDOW_DB = (-80.0, 80.0)


def nichols_curve(L: control.LTI, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Open-loop Nichols curve: continuous phase (deg) and gain (dB) on ``omega``.

    Parameters
    ----------
    L : control.LTI
        SISO open loop.
    omega : numpy.ndarray
        Frequencies in rad/s, increasing.

    Returns
    -------
    phase_deg, gain_db : numpy.ndarray
        Phase unwrapped along ``omega`` [deg] and gain [dB].

    Examples
    --------
    >>> L = control.tf([1.0], [1.0, 1.0, 0.0])
    >>> ph, g = nichols_curve(L, np.array([1e-3, 1.0, 1e3]))
    >>> [round(float(x)) for x in ph], [round(float(x)) for x in g]
    ([-90, -135, -180], [60, -3, -120])
    """
    resp = frequency_response(L, omega)
    return unwrapped_phase_deg(resp), gain_db(resp)


def _check_peak(field: str, M: float | None) -> float | None:
    if M is None:
        return None
    if isinstance(M, bool) or not np.isfinite(M) or M <= 0:
        raise InputError(field, f"must be a finite peak value > 0 (linear, not dB), got {M!r}")
    return float(M)


def _check_lim(field: str, lim: Sequence[float] | None) -> tuple[float, float] | None:
    if lim is None:
        return None
    try:
        lo, hi = (float(x) for x in lim)
    except (TypeError, ValueError):
        raise InputError(field, f"must be a pair (low, high), got {lim!r}") from None
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
        raise InputError(field, f"must be finite with low < high, got {lim!r}")
    return lo, hi


def _flatten(loops: Mapping[str, object]) -> dict[str, list[control.LTI]]:
    out: dict[str, list[control.LTI]] = {}
    for label, val in check_systems("loops", loops).items():
        members = list(val) if isinstance(val, Sequence) else [val]
        if not members:
            raise InputError(f"loops[{label!r}]", "must hold at least one system")
        out[label] = [check_siso(f"loops[{label!r}]", s) for s in members]
    return out


def _shifts(lo: float, hi: float) -> list[float]:
    """Multiples of 360° that move a [-360, 0] band over the phases [lo, hi]."""
    k_lo = int(np.floor(lo / 360.0))
    k_hi = int(np.ceil(hi / 360.0))
    return [360.0 * (k + 1) for k in range(k_lo, k_hi)] or [0.0]


def nichols_plot(
    loops: Mapping[str, control.LTI | Sequence[control.LTI]],
    Tp0: float | None = None,
    Sp0: float | None = None,
    *,
    omega: np.ndarray | None = None,
    ax: Axes | None = None,
    phase_lim: tuple[float, float] | None = None,
    gain_lim: tuple[float, float] | None = None,
    title: str | None = None,
) -> Figure:
    """Nichols chart of open loops with constant-magnitude loci.

    Parameters
    ----------
    loops : dict[str, control.LTI or sequence of control.LTI]
        Label -> open loop ``L``. A single system is one line; a sequence
        (e.g. sampled plants) is one ``LineCollection`` with one legend entry.
    Tp0 : float, optional
        Peak of ``|T|`` (linear); its constant-|T| locus is drawn (dashed).
    Sp0 : float, optional
        Peak of ``|S|`` (linear); its constant-|S| locus is drawn (dash-dot).
    omega : array_like, optional
        Frequencies (rad/s); default from the poles/zeros of all loops.
    ax : Axes, optional
        Draw into this axes instead of a new figure.
    phase_lim, gain_lim : (float, float), optional
        Axis limits in degrees and dB (default: from the data and the loci).
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure

    Notes
    -----
    The phase is unwrapped along the frequency grid and starts in (-270°, 90°].
    The loci are repeated every 360° over the plotted phase range; the
    critical point (-180°, 0 dB) (and its 360° copies in range) is marked.
    Loop curves stay outside the closed |T| = Tp0 / |S| = Sp0 loci exactly
    when the corresponding peak is below the limit.

    Examples
    --------
    >>> L = control.tf([4.0], [1.0, 2.0, 0.0])
    >>> fig = nichols_plot({"L": L}, Tp0=1.0487, Sp0=1.3611)
    >>> sorted(l.get_label() for l in fig.axes[0].get_lines())
    ['L', 'critical point (-180°, 0 dB)', '|S| = 2.68 dB', '|T| = 0.41 dB']
    """
    from matplotlib.collections import LineCollection
    from matplotlib.ticker import MultipleLocator

    fam = _flatten(loops)
    Tp0 = _check_peak("Tp0", Tp0)
    Sp0 = _check_peak("Sp0", Sp0)
    phase_lim = _check_lim("phase_lim", phase_lim)
    gain_lim = _check_lim("gain_lim", gain_lim)
    allsys = [s for members in fam.values() for s in members]
    w = check_omega(omega, allsys)
    if ax is None:
        fig, axs = new_figure(figsize=(7.5, 5.5), layout="fixed")
        ax = axs[0, 0]
    fig = ax.figure

    ph_all: list[np.ndarray] = []
    g_all: list[np.ndarray] = []
    for i, (label, members) in enumerate(fam.items()):
        color = f"C{i % 10}"
        curves = [nichols_curve(s, w) for s in members]
        for ph, g in curves:
            vis = np.isfinite(g) & (g >= GAIN_WINDOW_DB[0]) & (g <= GAIN_WINDOW_DB[1])
            if not np.any(vis):
                vis = np.isfinite(g)
            ph_all.append(ph[vis])
            g_all.append(g[vis])
        if len(members) == 1 and not isinstance(loops[label], Sequence):
            ph, g = curves[0]
            ax.plot(ph, g, color=color, linewidth=1.6, label=label)
        else:
            segs = [np.column_stack([ph, g]) for ph, g in curves]
            alpha = 1.0 if len(segs) < 10 else max(0.15, 10.0 / len(segs))
            lc = LineCollection(segs, colors=color, linewidths=1.0, alpha=alpha, label=label)
            ax.add_collection(lc)

    phases = np.concatenate(ph_all)
    p_lo, p_hi = float(np.min(phases)), float(np.max(phases))
    lo = min(p_lo, -270.0) if phase_lim is None else phase_lim[0]
    hi = max(p_hi, -90.0) if phase_lim is None else phase_lim[1]
    shifts = _shifts(lo, hi)

    loci = (
        (Tp0, t_locus_curve, "|T|", LOCUS_GID_T, "--", "k"),
        (Sp0, s_locus_curve, "|S|", LOCUS_GID_S, "-.", "0.45"),
    )
    for M, curve, name, gid, style, color in loci:
        if M is None:
            continue
        lph, lg = curve(M)
        for j, sh in enumerate(shifts):
            ax.plot(
                lph + sh,
                lg,
                linestyle=style,
                color=color,
                linewidth=1.3,
                gid=gid,
                label=f"{name} = {20.0 * np.log10(M):.2f} dB" if j == 0 else "_nolegend_",
            )
    for j, sh in enumerate(shifts):
        ax.plot(
            [-180.0 + sh],
            [0.0],
            marker="+",
            markersize=12,
            markeredgewidth=2.0,
            color="k",
            linestyle="none",
            gid=CRITICAL_GID,
            label="critical point (-180°, 0 dB)" if j == 0 else "_nolegend_",
        )

    # limits: phases rounded out to 45 deg, gains to 10 dB (data in GAIN_WINDOW_DB)
    if phase_lim is None:
        phase_lim = (45.0 * np.floor(lo / 45.0), 45.0 * np.ceil(hi / 45.0))
    if gain_lim is None:
        g = np.concatenate(g_all)
        g_lo = min(float(np.min(g)), -20.0)
        g_hi = max(float(np.max(g)), 20.0)
        gain_lim = (10.0 * np.floor(g_lo / 10.0), 10.0 * np.ceil(g_hi / 10.0))
    ax.set_xlim(*phase_lim)
    ax.set_ylim(*gain_lim)
    span = phase_lim[1] - phase_lim[0]
    ax.xaxis.set_major_locator(MultipleLocator(45.0 if span <= 360.0 else 90.0))
    style_axes(ax, xlabel="Open-loop phase [deg]", ylabel="Open-loop gain [dB]")
    ax.legend(loc="best", fontsize="small")
    if title:
        ax.set_title(title, y=TITLE_Y)
    return fig
