"""The ``flexjoint export`` job: discretise the loops of a ``controller.json`` and export them.

* :func:`export_controller` — read the loops
  (:func:`flexjoint.controller_file.read_controller_file`), discretise
  (:func:`flexjoint.discrete.discretise.discretize`), check
  (:func:`~flexjoint.discrete.discretise.compare_discrete`), build the sections
  (:func:`flexjoint.discrete.sections.to_sos`) and write one file per loop: the
  ``flexjoint-sos`` JSON (:func:`flexjoint.controller_file.sos_record`) or the C99
  header (:func:`flexjoint.discrete.cheader.c_header_text`);
* :func:`export_schedule` — the same for a ``schedule.json`` (a controller that follows
  the link inertia): one file with the scheduling table
  (:mod:`flexjoint.discrete.scheduled`) and the fixed position controller;
  :func:`file_format` tells the two inputs apart;
* :func:`export_json`, :func:`load_sos_json` — the ``flexjoint-sos`` JSON of one
  :class:`~flexjoint.discrete.sections.SOS` (through :mod:`flexjoint.controller_file`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..controller_file import (
    LOOPS,
    SOS_FORMAT,
    read_controller_file,
    read_sos_file,
    sos_record,
    write_sos_file,
)
from ..errors import InputError
from ..fileio import atomic_write_text
from .cheader import c_header_text
from .sections import SOS, sos_filter, to_sos

__all__ = [
    "FORMAT_NAME",
    "FORMATS",
    "LOOPS",
    "ExportResult",
    "ScheduleExportResult",
    "export_controller",
    "export_schedule",
    "export_json",
    "file_format",
    "load_sos_json",
    "sos_filter",
    "unstable_remark",
]

#: ``format`` field of the exported JSON (:data:`flexjoint.controller_file.SOS_FORMAT`).
FORMAT_NAME = SOS_FORMAT


def export_json(sos: SOS, meta: dict[str, Any], path: str | Path) -> Path:
    """Write the sections and ``meta`` as a ``flexjoint-sos`` JSON file (atomically).

    Layout (``docs/controller-file.md``): ``format``, ``version``, ``form``,
    ``difference_equation``, ``dt``, ``fs``, ``n_sections``, ``sos`` (rows
    ``[b0, b1, b2, 1, a1, a2]``, floats written with round-trip precision),
    ``pairing`` and ``meta``.

    Parameters
    ----------
    sos : SOS
        The sections.
    meta : dict
        Free metadata (JSON-ready after :func:`flexjoint.fileio.json_ready`).
    path : str or pathlib.Path
        Target file.

    Returns
    -------
    pathlib.Path
        ``path``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> import numpy as np
    >>> s = SOS(np.array([[0.5, 0.5, 0.0, 1.0, -0.5, 0.0]]), dt=0.01)
    >>> p = export_json(s, {"loop": "velocity"}, pathlib.Path(tempfile.mkdtemp()) / "k.json")
    >>> load_sos_json(p).sections.tolist() == s.sections.tolist()
    True
    """
    if not isinstance(sos, SOS):
        raise InputError("sos", f"must be an SOS, got {type(sos).__name__}")
    if not isinstance(meta, dict):
        raise InputError("meta", f"must be a dict, got {type(meta).__name__}")
    return write_sos_file(sos, meta, path)


def load_sos_json(path: str | Path) -> SOS:
    """The sections of a ``flexjoint-sos`` file (:func:`flexjoint.controller_file.read_sos_file`).

    Parameters
    ----------
    path : str or pathlib.Path
        A file written by :func:`export_json` or ``flexjoint export --format json``.

    Returns
    -------
    SOS

    Examples
    --------
    >>> load_sos_json("/nonexistent.json")
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: path: cannot read /nonexistent.json: No such file or directory
    """
    f = read_sos_file(path)
    return SOS(f.sections, f.dt, pairing=f.pairing)


# --------------------------------------------------------------------------- job
#: Output formats of :func:`export_controller`.
FORMATS = ("json", "c")


@dataclass(frozen=True)
class ExportResult:
    """One exported loop: file, sections and the discretisation checks."""

    loop: str
    path: Path
    sos: SOS
    nyquist_ratio: float
    comparison: Any  # flexjoint.discrete.discretise.FrequencyComparison
    meta: dict[str, Any] = field(repr=False)


def export_controller(
    path: str | Path,
    fs: float,
    fmt: str = "json",
    *,
    loops: tuple[str, ...] = LOOPS,
    method: str = "tustin",
    prewarp: float | None = None,
    out: str | Path = ".",
    max_fraction: float = 0.2,
    allow_fast_poles: bool = False,
) -> list[ExportResult]:
    """Discretise the loop controllers of a ``controller.json`` and export them.

    For each loop: :func:`flexjoint.controller_file.read_controller_file`,
    :func:`flexjoint.discrete.discretise.discretize`,
    :func:`flexjoint.discrete.discretise.compare_discrete` up to ``max_fraction`` of
    Nyquist, :func:`~flexjoint.discrete.sections.to_sos`, then
    ``<out>/flexjoint_<loop>.json`` (``fmt="json"``) or ``<out>/flexjoint_<loop>.h``
    with C prefix ``flexjoint_<loop>`` (``fmt="c"``).
    ``allow_fast_poles`` is passed to :func:`~flexjoint.discrete.discretise.discretize`.
    Every file is rendered before the first is written.

    Parameters
    ----------
    path : str or pathlib.Path
        The ``controller.json`` to read (as written by ``flexjoint design``).
    fs : float
        Sampling frequency in Hz.
    fmt : {"json", "c"}
        Output format: JSON sections or a C99 header.
    loops : tuple of str
        Which loops to export, a non-empty selection of ``("velocity", "position")``.
    method : {"tustin", "zoh"}
        Discretisation method.
    prewarp : float, optional
        Tustin prewarping frequency in rad/s.
    out : str or pathlib.Path
        Output directory.
    max_fraction : float
        Compare continuous and discrete responses up to this fraction of Nyquist.
    allow_fast_poles : bool
        Accept controller poles at or above Nyquist (with a warning).

    Returns
    -------
    list of ExportResult
        One per loop, in the order of ``loops``: the file path, the sections and
        the comparison.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "c.json").write_text(
    ...     '{"velocity": {"zpk": {"gain": 50.0, "zeros": [[-1, 0]], "poles": [[0, 0], [-80, 0]]}}}'
    ... )
    >>> r = export_controller(d / "c.json", 1000.0, "c", loops=("velocity",), out=d)
    >>> r[0].path.name, r[0].sos.n_sections
    ('flexjoint_velocity.h', 1)
    """
    from .. import __version__
    from .discretise import compare_discrete, discretize, nyquist_ratio

    if fmt not in FORMATS:
        raise InputError("format", f"must be one of {', '.join(FORMATS)}, got {fmt!r}")
    if isinstance(loops, str) or not loops or any(lp not in LOOPS for lp in loops):
        raise InputError("loop", f"must be a non-empty selection of {', '.join(LOOPS)}")
    out = Path(out)
    results: list[ExportResult] = []
    texts: list[tuple[Path, str]] = []
    cf = read_controller_file(path, loops=tuple(loops))
    for loop in loops:
        c = cf.loop(loop)
        Kd = discretize(c.K, fs, method=method, prewarp=prewarp, allow_fast_poles=allow_fast_poles)
        cmp = compare_discrete(c.K, Kd, max_fraction)
        sos = to_sos(Kd)
        meta = {
            "flexjoint_version": __version__,
            "source": str(path),
            "design_name": cf.name,
            "loop": loop,
            "signals": "input: loop error e; output: controller output u",
            "convention": cf.conventions.get(loop, ""),
            "fs_hz": sos.fs,
            "dt_s": sos.dt,
            "method": method,
            "prewarp_rad_s": prewarp,
            "continuous_zpk": {
                "gain": c.zpk.gain,
                "zeros": c.zpk.zeros.tolist(),
                "poles": c.zpk.poles.tolist(),
                "kc": c.kc,
                "note": "gain includes kc",
            },
            "nyquist_ratio": nyquist_ratio(c.K, fs),
            "frequency_check": cmp.to_dict(),
        }
        remark = unstable_remark(c.zpk.poles)
        if remark:
            meta["remark"] = remark
        name = f"flexjoint_{loop}"
        if fmt == "json":
            target = out / f"{name}.json"
            text = json.dumps(sos_record(sos, meta), indent=2, allow_nan=False)
        else:
            target = out / f"{name}.h"
            text = c_header_text(sos, meta, name)
        texts.append((target, text.rstrip("\n") + "\n"))
        results.append(ExportResult(loop, target, sos, meta["nyquist_ratio"], cmp, meta))
    for target, text in texts:
        atomic_write_text(target, text)
    return results


def unstable_remark(poles: Any) -> str:
    """A remark for a controller with right-half-plane poles (``""`` for none).

    Such a controller is unstable on its own: it may only run closed inside the
    loop it was designed for (the design verified that loop), and its states
    grow while the loop is open (start-up, saturation, a broken sensor).

    Parameters
    ----------
    poles : array_like of complex
        The continuous controller's poles (rad/s).

    Returns
    -------
    str
        One sentence naming the poles, or ``""``.

    Examples
    --------
    >>> unstable_remark([-1.0, 2.0 + 0j])
    'unstable controller: 1 right-half-plane pole(s) at [2] rad/s; it is stable only inside \
the closed loop it was designed for: never run it open (start-up, saturation, a lost sensor)'
    >>> unstable_remark([-1.0, 0.0])
    ''
    """
    p = np.asarray(poles, dtype=complex).ravel()
    bad = p[p.real > 1e-9 * np.maximum(1.0, np.abs(p))]
    if not bad.size:
        return ""
    shown = ", ".join(f"{z.real:.4g}" if z.imag == 0 else f"{z:.4g}" for z in bad)
    return (
        f"unstable controller: {bad.size} right-half-plane pole(s) at [{shown}] rad/s; it is "
        "stable only inside the closed loop it was designed for: never run it open (start-up, "
        "saturation, a lost sensor)"
    )


# --------------------------------------------------------------------------- schedule
def file_format(path: str | Path) -> str:
    """The ``format`` of a controller file: ``"flexjoint.controller"`` (also for the
    legacy layout without ``format``) or ``"flexjoint.schedule"``, or another name.

    Parameters
    ----------
    path : str or pathlib.Path
        A JSON file.

    Returns
    -------
    str

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "s.json"
    >>> _ = p.write_text('{"format": "flexjoint.schedule", "version": 1}')
    >>> file_format(p)
    'flexjoint.schedule'
    """
    from .. import _jsonfields as jf
    from ..controller_file import CONTROLLER_FORMAT

    rec = jf.read_json_object(path, "controller")
    fmt = rec.get("format", CONTROLLER_FORMAT)
    return fmt if isinstance(fmt, str) else repr(fmt)


@dataclass(frozen=True)
class ScheduleExportResult:
    """The exported schedule: file and the table (with its measured checks)."""

    path: Path
    table: Any  # flexjoint.discrete.scheduled.ScheduledTable
    meta: dict[str, Any] = field(repr=False)


def export_schedule(
    sf: Any,
    fs: float,
    fmt: str = "c",
    *,
    points: int = 17,
    method: str = "tustin",
    prewarp: float | None = None,
    out: str | Path = ".",
    max_fraction: float = 0.2,
    allow_fast_poles: bool = False,
    source: str = "",
) -> ScheduleExportResult:
    """Discretise a ``schedule.json`` into a scheduling table and export it.

    The schedule as read by :func:`flexjoint.schedule.file.read_schedule_file`
    (the CLI reads it; this package does not import :mod:`flexjoint.schedule`,
    which imports the design job), then
    :func:`flexjoint.discrete.scheduled.scheduled_table`, then
    ``<out>/flexjoint_schedule.h``
    (:func:`flexjoint.discrete.cheader_scheduled.scheduled_header_text`, C prefix
    ``flexjoint_schedule``) or ``<out>/flexjoint_schedule.json``
    (:func:`flexjoint.discrete.scheduled.write_scheduled_table`).

    Parameters
    ----------
    sf : flexjoint.schedule.file.ScheduleFile
        The schedule.
    fs : float
        Sample rate [Hz].
    fmt : {"json", "c"}
        Output format.
    points : int
        Table rows (uniform in ``1/Jl``, ends included).
    method, prewarp, max_fraction, allow_fast_poles
        As :func:`export_controller`.
    out : str or pathlib.Path
        Output directory.
    source : str
        Where the schedule came from (written into the metadata).

    Returns
    -------
    ScheduleExportResult

    Examples
    --------
    >>> export_schedule(object(), 2000.0)
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: schedule: must be a ScheduleFile, got object
    """
    from .. import __version__
    from .cheader_scheduled import scheduled_header_text
    from .scheduled import scheduled_table, scheduled_table_bytes

    if fmt not in FORMATS:
        raise InputError("format", f"must be one of {', '.join(FORMATS)}, got {fmt!r}")
    tab = scheduled_table(
        sf,
        fs,
        method=method,
        prewarp=prewarp,
        points=points,
        max_fraction=max_fraction,
        allow_fast_poles=allow_fast_poles,
    )
    meta = {
        "flexjoint_version": __version__,
        "source": source,
        "design_name": sf.name,
        "family": sf.family,
        "range_kg_m2": list(sf.range),
        "standard_form": {
            "zeros": list(sf.form.zeros),
            "poles": list(sf.form.poles),
            "jl": list(sf.form.jl),
            "gains": list(sf.form.gains),
            "interpolation": sf.form.interpolation,
        },
        "Kt": sf.blocks.Kt,
        "position_zpk": {
            "gain": sf.position.zpk.gain,
            "zeros": sf.position.zpk.zeros.tolist(),
            "poles": sf.position.zpk.poles.tolist(),
            "note": "gain includes kc",
        },
    }
    out = Path(out)
    if fmt == "json":
        target = out / "flexjoint_schedule.json"
        atomic_write_text(target, scheduled_table_bytes(tab, meta).decode("utf-8"))
    else:
        target = out / "flexjoint_schedule.h"
        atomic_write_text(target, scheduled_header_text(tab, meta, "flexjoint_schedule"))
    return ScheduleExportResult(target, tab, meta)
