"""Shared helpers of the plotting modules: figures, frequency grids, responses,
atomic saving.

matplotlib is imported only inside functions (never at module import), and
figures are built from :class:`matplotlib.figure.Figure` directly, without
pyplot, so no backend or global state is involved.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import control
import numpy as np

from ..errors import InputError
from ..fileio import atomic_open
from ..lti import frequency_response  # noqa: F401  (re-exported)

if TYPE_CHECKING:  # pragma: no cover - typing only
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "SAVE_FORMATS",
    "TITLE_Y",
    "figure_svg",
    "frequency_grid",
    "frequency_response",
    "new_figure",
    "save_figure",
    "unwrapped_phase_deg",
]

#: File suffixes :func:`save_figure` accepts, mapped to matplotlib formats.
SAVE_FORMATS = {".svg": "svg", ".png": "png"}
#: Points per decade of the automatic frequency grid.
POINTS_PER_DECADE = 200
#: Poles/zeros with damping below this get a dense local grid around them.
RESONANCE_DAMPING = 0.3
#: Roots with modulus below this times the largest root modulus count as roots at
#: the origin (a double integrator's realisation has poles of order sqrt(eps)).
ZERO_ROOT_RTOL = 1e-7
#: Salt for matplotlib's SVG element ids, so saved SVGs are reproducible.
SVG_HASHSALT = "flexjoint"


#: Margins of the ``"fixed"`` layout of :func:`new_figure` in inches: left (tick
#: labels and y label), right, bottom (tick labels and x label), top (a title),
#: and the gaps between rows and columns of axes.
FIXED_MARGINS = {"left": 0.9, "right": 0.25, "bottom": 0.65, "top": 0.45, "hgap": 0.3, "wgap": 0.9}
#: Title position (axes fraction) of the plot functions: fixed, because their
#: axes have no tick labels on top, and the automatic placement measures every
#: tick of the axes at each draw (a tenth of the drawing time).
TITLE_Y = 1.0
#: Layouts :func:`new_figure` accepts.
LAYOUTS = ("constrained", "fixed")


def new_figure(
    nrows: int = 1,
    ncols: int = 1,
    *,
    figsize: tuple[float, float] = (7.0, 4.5),
    layout: str = "constrained",
    **kw: Any,
) -> tuple[Figure, np.ndarray]:
    """A pyplot-free figure with a grid of axes (always returned as an array).

    Parameters
    ----------
    nrows, ncols : int
        Grid of axes.
    figsize : (float, float)
        Width and height in inches.
    layout : str
        ``"constrained"`` (matplotlib's constrained layout, recomputed at every
        draw: adapts to any label, costs about as much as the drawing itself)
        or ``"fixed"`` (the :data:`FIXED_MARGINS` in inches, computed once; for
        figures whose labels are known to fit, e.g. the design figures).
    **kw
        Passed to :meth:`matplotlib.figure.Figure.subplots` (``sharex`` ...).

    Returns
    -------
    (Figure, numpy.ndarray)
        The figure and its axes, shape ``(nrows, ncols)``.

    Examples
    --------
    >>> fig, axes = new_figure(2, 1)
    >>> len(fig.axes), axes.shape
    (2, (2, 1))
    >>> new_figure(layout="fixed")[0].get_layout_engine() is None
    True
    """
    from matplotlib.figure import Figure

    if layout not in LAYOUTS:
        raise InputError("layout", f"must be one of {list(LAYOUTS)}, got {layout!r}")
    if layout == "constrained":
        fig = Figure(figsize=figsize, layout="constrained")
        return fig, fig.subplots(nrows, ncols, squeeze=False, **kw)
    w, h = figsize
    m = FIXED_MARGINS
    fig = Figure(figsize=figsize)
    axes = fig.subplots(
        nrows,
        ncols,
        squeeze=False,
        gridspec_kw={
            "left": m["left"] / w,
            "right": 1.0 - m["right"] / w,
            "bottom": m["bottom"] / h,
            "top": 1.0 - m["top"] / h,
            # the gaps as fractions of the mean axes width / height
            "wspace": m["wgap"] * ncols / max(w - m["left"] - m["right"] - m["wgap"], 1e-3),
            "hspace": m["hgap"] * nrows / max(h - m["bottom"] - m["top"] - m["hgap"], 1e-3),
        },
        **kw,
    )
    return fig, axes


def check_systems(field: str, systems: Any) -> dict[str, Any]:
    """Validate a ``{label: value}`` mapping (non-empty, string labels)."""
    if not isinstance(systems, Mapping) or len(systems) == 0:
        raise InputError(field, "must be a non-empty dict {label: system}")
    for label in systems:
        if not isinstance(label, str):
            raise InputError(field, f"labels must be strings, got {label!r}")
    return dict(systems)


def check_siso(field: str, sys: Any) -> control.LTI:
    """Return ``sys`` if it is a SISO python-control LTI object."""
    if not isinstance(sys, control.LTI):
        raise InputError(field, f"must be a control.StateSpace or TransferFunction, got {sys!r}")
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise InputError(field, f"must be SISO, got {sys.noutputs}x{sys.ninputs}")
    return sys


def _is_discrete(sys: control.LTI) -> bool:
    return bool(sys.isdtime(strict=True))


def _roots(sys: control.LTI) -> np.ndarray:
    """Poles and zeros as continuous-time (s-plane) equivalents."""
    roots = [np.atleast_1d(sys.poles())]
    try:
        roots.append(np.atleast_1d(sys.zeros()))
    except Exception:  # noqa: BLE001 - zeros are only a hint for the grid
        pass
    r = np.concatenate(roots).astype(complex)
    r = r[np.isfinite(r)]
    if _is_discrete(sys):
        r = r[np.abs(r) > 0]
        r = np.log(r) / float(sys.dt)
    return r


def frequency_grid(
    systems: Sequence[control.LTI], *, points_per_decade: int = POINTS_PER_DECADE
) -> np.ndarray:
    """Logarithmic frequency grid (rad/s) covering all poles and zeros.

    The grid spans from one decade below the smallest non-zero pole/zero modulus
    to one decade above the largest (whole decades), and adds a dense local grid
    around every lightly damped pole or zero so resonances and notches are
    resolved. For discrete-time systems (z-plane roots mapped by ``log(z)/dt``)
    the grid stops at the smallest Nyquist frequency ``pi/dt``.

    Examples
    --------
    >>> w = frequency_grid([control.tf([1.0], [1.0, 0.2, 1.0])])
    >>> float(w[0]), float(w[-1]), bool(np.any(np.isclose(w, 1.0)))
    (0.1, 10.0, True)
    """
    roots = np.concatenate([_roots(s) for s in systems]) if systems else np.array([])
    mods = np.abs(roots)
    scale = max(1.0, float(np.max(mods))) if mods.size else 1.0
    nz = mods[mods > ZERO_ROOT_RTOL * scale]
    if nz.size:
        lo = np.floor(np.log10(nz.min())) - 1.0
        hi = np.ceil(np.log10(nz.max())) + 1.0
    else:
        lo, hi = -2.0, 2.0
    lo = min(lo, hi - 2.0)
    n = int(round((hi - lo) * points_per_decade)) + 1
    parts = [np.logspace(lo, hi, n)]
    for r in roots:
        wn = abs(r)
        if wn <= ZERO_ROOT_RTOL * scale:
            continue
        zeta = -r.real / wn
        if abs(zeta) < RESONANCE_DAMPING:
            width = max(abs(zeta), 1e-4)
            local = wn * (1.0 + width * np.linspace(-6.0, 6.0, 121))
            parts.append(local[local > 0])
            parts.append([wn])
    w = np.unique(np.concatenate(parts))
    nyq = [np.pi / float(s.dt) for s in systems if _is_discrete(s)]
    if nyq:
        w = w[w < min(nyq)]
        w = np.append(w, min(nyq))
    return w


def check_omega(omega: Any, systems: Sequence[control.LTI]) -> np.ndarray:
    """The user's frequency grid, validated, or an automatic one."""
    if omega is None:
        return frequency_grid(systems)
    w = np.asarray(omega, dtype=float)
    if w.ndim != 1 or w.size < 2 or not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise InputError("omega", "must be a 1-D array of at least 2 finite frequencies > 0 rad/s")
    if np.any(np.diff(w) <= 0):
        raise InputError("omega", "must be strictly increasing")
    return w


def unwrapped_phase_deg(resp: np.ndarray) -> np.ndarray:
    """Continuous phase in degrees of a frequency response (low to high frequency).

    The phase is unwrapped along the grid, then shifted by a multiple of 360°
    so that its first (lowest-frequency) value lies in (-270°, 90°]: an
    integrator starts at -90°, a double integrator at -180°.

    Examples
    --------
    >>> L = control.tf([1.0], [1.0, 1.0, 0.0, 0.0])  # 1/(s^2 (s+1))
    >>> ph = unwrapped_phase_deg(frequency_response(L, np.logspace(-3, 3, 50)))
    >>> round(float(ph[0])), round(float(ph[-1]))
    (-180, -270)
    """
    ph = np.rad2deg(np.unwrap(np.angle(resp)))
    if ph.size:
        k = np.ceil((ph[0] - 90.0) / 360.0)
        ph = ph - 360.0 * k
    return ph


def save_figure(fig: Figure, path: str | os.PathLike[str], *, dpi: int = 150) -> Path:
    """Save a figure as SVG or PNG (by the suffix), atomically.

    The figure is written to a temporary file in the destination directory and
    moved into place with :func:`os.replace`, so a failure never leaves a
    partial file behind. SVG element ids use a fixed salt and no date is
    stored, so two identically built figures give byte-identical SVG files.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : path-like
        Destination, ending in ``.svg`` or ``.png`` (case-insensitive).
    dpi : int
        Resolution of PNG output.

    Returns
    -------
    pathlib.Path
        The path written.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> fig, _ = new_figure()
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = save_figure(fig, pathlib.Path(d) / "empty.svg")
    ...     p.read_text()[:5]
    '<?xml'
    """
    import matplotlib

    target = Path(path)
    fmt = SAVE_FORMATS.get(target.suffix.lower())
    if fmt is None:
        raise InputError(
            "path", f"suffix must be one of {sorted(SAVE_FORMATS)}, got {target.name!r}"
        )
    if not target.parent.is_dir():
        raise InputError("path", f"directory does not exist: {str(target.parent)!r}")
    metadata = {"Date": None} if fmt == "svg" else {"Software": None}
    with atomic_open(target) as fh, matplotlib.rc_context({"svg.hashsalt": SVG_HASHSALT}):
        fig.savefig(fh, format=fmt, dpi=dpi, metadata=metadata)
    return target


def figure_svg(fig: Figure) -> str:
    """The figure rendered as SVG text (fixed id salt, no date), e.g. for inlining.

    Examples
    --------
    >>> fig, _ = new_figure()
    >>> figure_svg(fig).lstrip().startswith("<?xml")
    True
    """
    import io

    import matplotlib

    buf = io.StringIO()
    with matplotlib.rc_context({"svg.hashsalt": SVG_HASHSALT}):
        fig.savefig(buf, format="svg", metadata={"Date": None})
    return buf.getvalue()


def style_axes(ax: Axes, *, xlabel: str | None = None, ylabel: str | None = None) -> None:
    """Grid and labels in the house style.

    On a logarithmic x axis the minor grid (2..9 times every decade) is one
    line collection instead of one matplotlib tick object per line, and the
    decades are labelled ``10⁻³`` in plain text instead of mathtext: the same
    picture at a fraction of the drawing time. Call it after the data are
    plotted (the minor grid spans the x limits at that moment).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    xlabel, ylabel : str, optional
        Axis labels.

    Examples
    --------
    >>> fig, axes = new_figure()
    >>> ax = axes[0, 0]
    >>> _ = ax.semilogx([0.1, 100.0], [0.0, 1.0])
    >>> style_axes(ax, xlabel="ω")
    >>> ax.xaxis.get_major_formatter()(1e-3, 0), len(ax.collections)
    ('10⁻³', 1)
    """
    ax.grid(True, which="major", alpha=0.5)
    if ax.get_xscale() == "log":
        _log_x_grid(ax)
    else:
        ax.grid(True, which="minor", alpha=0.15)
    if xlabel is not None:
        ax.set_xlabel(xlabel)
    if ylabel is not None:
        ax.set_ylabel(ylabel)


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _decade_label(x: float, _pos: Any = None) -> str:
    """``10⁻³`` for a decade, ``%g`` otherwise (plain text, no mathtext)."""
    if not (np.isfinite(x) and x > 0):
        return ""
    e = float(np.log10(x))
    if abs(e - round(e)) < 1e-9:
        return "10" + str(int(round(e))).translate(_SUPERSCRIPT)
    return f"{x:g}"


def _log_x_grid(ax: Axes) -> None:
    import matplotlib
    from matplotlib.collections import LineCollection
    from matplotlib.ticker import FuncFormatter, NullLocator

    lo, hi = ax.get_xlim()
    ax.xaxis.set_major_formatter(FuncFormatter(_decade_label))
    ax.xaxis.set_minor_locator(NullLocator())
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo < hi):
        return
    d0, d1 = int(np.floor(np.log10(lo))), int(np.ceil(np.log10(hi)))
    x = np.array([k * 10.0**d for d in range(d0, d1) for k in range(2, 10)])
    x = x[(x > lo) & (x < hi)]
    segs = [[(xi, 0.0), (xi, 1.0)] for xi in x]
    lc = LineCollection(
        segs,
        colors=matplotlib.rcParams["grid.color"],  # not get_gridlines(): it builds every tick
        linewidths=0.8,
        alpha=0.15,
        transform=ax.get_xaxis_transform(),
        zorder=0.5,
    )
    ax.add_collection(lc, autolim=False)
