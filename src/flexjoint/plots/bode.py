"""Bode diagrams and the weighting-function comparison figures.

Frequency responses are evaluated with python-control (``sys(j omega)``);
drawing uses matplotlib, imported lazily via :mod:`flexjoint.plots._common`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import control
import numpy as np

from ..analysis.nichols_loci import gain_db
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

__all__ = ["bode_plot", "weights_plot"]

FREQ_LABEL = "Frequency ω [rad/s]"


def _axes_pair(axes: Sequence[Axes] | None, field: str) -> tuple[Figure, Axes, Axes]:
    if axes is None:
        fig, ax = new_figure(2, 1, figsize=(7.0, 6.0), sharex=True, layout="fixed")
        return fig, ax[0, 0], ax[1, 0]
    try:
        a0, a1 = axes
    except (TypeError, ValueError):
        raise InputError(field, "must be a pair of matplotlib Axes (top, bottom)") from None
    return a0.figure, a0, a1


def bode_plot(
    systems: Mapping[str, control.LTI],
    omega: np.ndarray | None = None,
    *,
    axes: Sequence[Axes] | None = None,
    title: str | None = None,
) -> Figure:
    """Bode diagram (magnitude in dB, continuous phase in degrees) of SISO systems.

    Parameters
    ----------
    systems : dict[str, control.LTI]
        Label -> SISO system; one line per system in each axes.
    omega : array_like, optional
        Frequencies in rad/s (increasing, > 0). Default: an automatic grid
        covering all poles and zeros (:func:`~flexjoint.plots._common.frequency_grid`).
    axes : pair of Axes, optional
        Draw into these (magnitude, phase) axes instead of a new figure.
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> G = control.tf([200.0], [1.0, 1.0, 0.0])
    >>> fig = bode_plot({"G": G})
    >>> [ax.get_ylabel() for ax in fig.axes]
    ['Magnitude [dB]', 'Phase [deg]']
    """
    sysd = check_systems("systems", systems)
    for label, sys in sysd.items():
        check_siso(f"systems[{label!r}]", sys)
    w = check_omega(omega, list(sysd.values()))
    fig, ax_mag, ax_ph = _axes_pair(axes, "axes")
    for label, sys in sysd.items():
        resp = frequency_response(sys, w)
        (line,) = ax_mag.semilogx(w, gain_db(resp), label=label)
        ax_ph.semilogx(w, unwrapped_phase_deg(resp), color=line.get_color(), label=label)
    style_axes(ax_mag, ylabel="Magnitude [dB]")
    style_axes(ax_ph, xlabel=FREQ_LABEL, ylabel="Phase [deg]")
    _phase_ticks(ax_ph)
    ax_mag.legend(loc="best")
    if title:
        ax_mag.set_title(title, y=TITLE_Y)
    return fig


def _phase_ticks(ax: Axes) -> None:
    from matplotlib.ticker import MultipleLocator

    lo, hi = ax.get_ylim()
    step = 45.0 if hi - lo <= 360.0 else 90.0 if hi - lo <= 720.0 else 180.0
    ax.yaxis.set_major_locator(MultipleLocator(step))


def _as_family(field: str, value: Any) -> dict[str, control.LTI]:
    """A single LTI (labelled ``field``) or a ``{label: LTI}`` mapping."""
    if isinstance(value, control.LTI):
        return {field: check_siso(field, value)}
    fam = check_systems(field, value)
    for label, sys in fam.items():
        check_siso(f"{field}[{label!r}]", sys)
    return fam


def weights_plot(
    S: control.LTI | Mapping[str, control.LTI],
    T: control.LTI | Mapping[str, control.LTI],
    WS_inv: control.LTI,
    WT_inv: control.LTI,
    omega: np.ndarray | None = None,
    *,
    Sp0: float | None = None,
    Tp0: float | None = None,
    axes: Sequence[Axes] | None = None,
    title: str | None = None,
) -> Figure:
    """Closed-loop magnitudes against their weight bounds (the study's figures).

    Top axes: ``|S|`` (solid) against ``|WS⁻¹|`` (dashed black); bottom axes:
    ``|T|`` against ``|WT⁻¹|``. Nominal performance (1.23) holds where each
    solid curve stays below its dashed bound.

    Parameters
    ----------
    S, T : control.LTI or dict[str, control.LTI]
        Sensitivity and complementary sensitivity; a dict overlays several
        designs (same labels in both is recommended).
    WS_inv, WT_inv : control.LTI
        Inverse weights, the bounds of (1.18).
    omega : array_like, optional
        Frequencies in rad/s; default from the poles/zeros of all systems.
    Sp0, Tp0 : float, optional
        Peak limits (linear, e.g. ``Tp0``, ``Sp0`` of (1.11)) drawn as dotted horizontal lines.
    axes : pair of Axes, optional
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> L = control.tf([2.0], [1.0, 1.0, 0.0])
    >>> S, T = control.feedback(1, L), control.feedback(L, 1)
    >>> WS_inv = control.tf([1.3611, 0.0], [1.0, 1.0])
    >>> WT_inv = control.tf([10.0], [1.0, 10.0])
    >>> fig = weights_plot(S, T, WS_inv, WT_inv, Sp0=1.3611, Tp0=1.0487)
    >>> [len(ax.get_lines()) for ax in fig.axes]
    [3, 3]
    """
    fam_S = _as_family("S", S)
    fam_T = _as_family("T", T)
    check_siso("WS_inv", WS_inv)
    check_siso("WT_inv", WT_inv)
    for field, lim in (("Sp0", Sp0), ("Tp0", Tp0)):
        if lim is not None and not (np.isfinite(lim) and lim > 0):
            raise InputError(field, f"must be a finite number > 0 (linear), got {lim!r}")
    allsys = [*fam_S.values(), *fam_T.values(), WS_inv, WT_inv]
    w = check_omega(omega, allsys)
    fig, ax_s, ax_t = _axes_pair(axes, "axes")
    panels = (
        (ax_s, fam_S, WS_inv, "|S|", r"$|W_S^{-1}|$", Sp0, r"$S_{p0}$"),
        (ax_t, fam_T, WT_inv, "|T|", r"$|W_T^{-1}|$", Tp0, r"$T_{p0}$"),
    )
    for ax, fam, bound, name, bname, peak, pname in panels:
        for label, sys in fam.items():
            tag = name if len(fam) == 1 and label in ("S", "T") else f"{name} {label}"
            ax.semilogx(w, gain_db(frequency_response(sys, w)), label=tag)
        ax.semilogx(w, gain_db(frequency_response(bound, w)), "k--", linewidth=1.5, label=bname)
        if peak is not None:
            pdb = 20.0 * np.log10(peak)
            ax.axhline(pdb, color="0.4", linestyle=":", label=f"{pname} = {pdb:.2f} dB")
        style_axes(ax, ylabel=f"{name} [dB]")
        ax.legend(loc="best")
    ax_t.set_xlabel(FREQ_LABEL)
    if title:
        ax_s.set_title(title, y=TITLE_Y)
    return fig
