"""Robustness tables in the study's form, CSV and JSON outputs (docs/method.md#robustness).

A table row summarises one sample set (a Table 5.1 row, a corner set, a random
set): the parameter ranges, how many samples are internally stable, and the
overshoot, rise-time (10–90 %) and settling-time (5 %) ranges over the stable
samples. Files are written atomically through :mod:`flexjoint.fileio`.

Examples
--------
>>> from flexjoint.models import load_parameter_set
>>> from flexjoint.robustness import UncertainBox, grid
>>> from flexjoint.robustness.batch import evaluate
>>> from flexjoint.study.printed import printed_tf
>>> box = UncertainBox.from_spec(load_parameter_set("comau_axis1"), 1.0536, {"Kt": {"rel": 0.05}})
>>> s = grid(box, "Kt", 3)
>>> row = summary_row(s, evaluate(s.values, printed_tf("4.13"), printed_tf("4.23")))
>>> row["parameters"], row["stable"], row["n"]
('Kt in [1.00092, 1.10628]', 3, 3)
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..fileio import atomic_write_json, atomic_write_text
from .batch import BatchResult
from .sweep import Samples

__all__ = ["DEFINITIONS", "csv_text", "format_table", "summary_row", "write_csv", "write_json"]

#: What every summary column means.
DEFINITIONS = {
    "stable": "samples whose nested closed loop (and velocity loop) is internally stable",
    "overshoot": "(max y - y_final)/y_final of the position step, y_final = DC gain; "
    "range over the stable samples",
    "rise_time": "10 % -> 90 % of the final value, first crossings (s)",
    "settling_time": "last exit from the 5 % band (s); inf if outside at the horizon",
    "fallback": "samples computed by the per-sample expm path (ill-conditioned modes)",
    "omega_c": "gain crossover of the position open loop L_p (rad/s), as control.stability_margins",
    "phase_margin": "180 deg + arg L_p(j omega_c) (deg), smallest |PM| over the crossovers",
    "gain_margin": "1/|L_p(j omega_180)| (absolute), smallest |log| over the phase crossovers",
    "stability_margin": "min over omega of |1 + L_p(j omega)|",
}


def _range(x: np.ndarray) -> list[float]:
    x = x[~np.isnan(x)]
    if x.size == 0:
        return [math.nan, math.nan]
    return [float(np.min(x)), float(np.max(x))]


def summary_row(
    samples: Samples,
    result: BatchResult,
    label: str | None = None,
    margins: Mapping[str, np.ndarray] | None = None,
) -> dict[str, Any]:
    """One table row: ranges of the metrics over ``samples`` evaluated as ``result``
    (and, with ``margins`` from :func:`flexjoint.robustness.margins.batch_loop_margins`,
    of the crossover frequency, phase and gain margins).

    The ranges are over the stable samples only (nested and velocity loop);
    ``[nan, nan]`` when none is stable.

    Parameters
    ----------
    samples : Samples
        The sample set (its varied parameters give the ``parameters`` text).
    result : BatchResult
        Its evaluation (:func:`flexjoint.robustness.batch.evaluate`).
    label : str, optional
        Row label (default ``samples.label``).
    margins : mapping, optional
        Per-sample ``omega_c``, ``phase_margin``, ``gain_margin`` and
        ``stability_margin`` arrays.

    Returns
    -------
    dict
        ``label``, ``kind``, ``parameters``, ``n``, ``stable``, the
        ``[min, max]`` ranges ``overshoot`` (fraction), ``rise_time`` and
        ``settling_time`` [s], ``fallback``, ``max_spectral_abscissa``
        (1/s) and, with ``margins``, their ranges (:data:`DEFINITIONS`).

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.robustness import UncertainBox, corners
    >>> from flexjoint.robustness.batch import evaluate
    >>> from flexjoint.study.printed import printed_tf
    >>> p = load_parameter_set("comau_axis1")
    >>> box = UncertainBox.from_spec(p, 1.0536, {"Kr": {"rel": 0.1}})
    >>> s = corners(box)
    >>> row = summary_row(s, evaluate(s.values, printed_tf("4.13"), printed_tf("4.23")), "Kr")
    >>> row["label"], row["kind"], row["stable"], row["overshoot"][0] <= row["overshoot"][1]
    ('Kr', 'corners', 2, True)
    """
    ok = result.stable & result.velocity_stable
    pars = [
        f"{n} in [{np.min(samples.values[n]):.6g}, {np.max(samples.values[n]):.6g}]"
        for n in samples.box.names
        if np.ptp(samples.values[n]) > 0
    ]
    row = {
        "label": label if label is not None else samples.label,
        "kind": samples.kind,
        "parameters": "; ".join(pars) if pars else "nominal",
        "n": int(result.n),
        "stable": int(ok.sum()),
        "overshoot": _range(np.where(ok, result.overshoot, np.nan)),
        "rise_time": _range(np.where(ok, result.rise_time, np.nan)),
        "settling_time": _range(np.where(ok, result.settling_time, np.nan)),
        "fallback": int(result.fallback.sum()),
        "max_spectral_abscissa": float(np.max(result.spectral_abscissa)),
    }
    if margins is not None:
        for key in ("omega_c", "phase_margin", "gain_margin", "stability_margin"):
            row[key] = _range(np.where(ok, margins[key], np.nan))
    return row


def _fmt_range(r: Sequence[float], pct: bool = False) -> str:
    if any(math.isnan(v) for v in r):
        return "-"
    if pct:
        return f"{100 * r[0]:.3g} .. {100 * r[1]:.3g} %"
    return f"{r[0]:.4g} .. {r[1]:.4g}"


def format_table(rows: Iterable[Mapping[str, Any]]) -> str:
    """Plain-text table: parameter range -> stable, overshoot, rise and settling ranges.

    A phase-margin column is added when every row has ``phase_margin``; a
    range with NaN prints as ``-``.

    Parameters
    ----------
    rows : iterable of mapping
        Rows of :func:`summary_row` (at least ``parameters``, ``n``,
        ``stable``, ``overshoot``, ``rise_time``, ``settling_time``).

    Returns
    -------
    str
        The table, one header line and one line per row, no trailing newline.

    Examples
    --------
    >>> print(format_table([{"parameters": "Kt in [1, 2]", "n": 2, "stable": 2,
    ...   "overshoot": [0.0, 0.01], "rise_time": [0.05, 0.06], "settling_time": [0.1, 0.2]}]))
    parameters    | stable  | overshoot  | rise time (s)  | settling 5 % (s)
    Kt in [1, 2]  | 2/2     | 0 .. 1 %   | 0.05 .. 0.06   | 0.1 .. 0.2
    """
    rows = list(rows)
    pm = bool(rows) and all("phase_margin" in r for r in rows)
    head = ["parameters", "stable", "overshoot", "rise time (s)", "settling 5 % (s)"]
    if pm:
        head.append("phase margin (deg)")
    body = [
        [
            str(r["parameters"]),
            f"{r['stable']}/{r['n']}",
            _fmt_range(r["overshoot"], pct=True),
            _fmt_range(r["rise_time"]),
            _fmt_range(r["settling_time"]),
        ]
        + ([_fmt_range(r["phase_margin"])] if pm else [])
        for r in rows
    ]
    widths = [max(len(x) for x in col) + 1 for col in zip(head, *body, strict=True)]
    lines = [" | ".join(h.ljust(w) for h, w in zip(head, widths, strict=True)).rstrip()]
    for b in body:
        lines.append(" | ".join(x.ljust(w) for x, w in zip(b, widths, strict=True)).rstrip())
    return "\n".join(lines)


def write_csv(path: str | Path, result: BatchResult) -> Path:
    """Every sample as one CSV row (parameters, stability, metrics), atomically.

    Parameters
    ----------
    path : str or pathlib.Path
        The CSV file (replaced atomically).
    result : BatchResult
        The evaluated samples.

    Returns
    -------
    pathlib.Path
        The file written.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.robustness import UncertainBox, corners
    >>> from flexjoint.robustness.batch import evaluate
    >>> from flexjoint.study.printed import printed_tf
    >>> p = load_parameter_set("comau_axis1")
    >>> box = UncertainBox.from_spec(p, 1.0536, {"Kr": {"rel": 0.1}})
    >>> r = evaluate(corners(box).values, printed_tf("4.13"), printed_tf("4.23"))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     header = write_csv(pathlib.Path(d) / "s.csv", r).read_text().splitlines()[0]
    >>> header.split(",")[:3]
    ['Jm', 'Jl', 'fm']
    """
    return atomic_write_text(path, csv_text(result))


def csv_text(result: BatchResult) -> str:
    """The CSV text of :func:`write_csv` (header, then one row per sample).

    Booleans are written as ``1`` / ``0``, numbers with ``repr`` (round-trip
    exact).

    Parameters
    ----------
    result : BatchResult
        The evaluated samples (its :meth:`~BatchResult.columns`).

    Returns
    -------
    str
        The CSV text with LF line ends.

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.robustness import UncertainBox, corners
    >>> from flexjoint.robustness.batch import evaluate
    >>> from flexjoint.study.printed import printed_tf
    >>> p = load_parameter_set("comau_axis1")
    >>> box = UncertainBox.from_spec(p, 1.0536, {"Kr": {"rel": 0.1}})
    >>> r = evaluate(corners(box).values, printed_tf("4.13"), printed_tf("4.23"))
    >>> len(csv_text(r).splitlines())
    3
    """
    cols = result.columns()
    names = list(cols)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(names)
    arrays = [np.asarray(cols[k]) for k in names]
    for i in range(result.n):
        row = []
        for a in arrays:
            v = a[i]
            if a.dtype == bool:
                row.append("1" if v else "0")
            else:
                row.append(repr(float(v)))
        w.writerow(row)
    return buf.getvalue()


def write_json(path: str | Path, obj: Any) -> Path:
    """JSON (NaN/inf as null), atomically — :func:`flexjoint.fileio.atomic_write_json`.

    Parameters
    ----------
    path : str or pathlib.Path
        The JSON file (replaced atomically).
    obj : object
        JSON-ready content (numpy arrays and scalars are converted).

    Returns
    -------
    pathlib.Path
        The file written.

    Examples
    --------
    >>> import json, pathlib, tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     text = write_json(pathlib.Path(d) / "s.json", {"n": 2, "x": float("nan")}).read_text()
    >>> json.loads(text)
    {'n': 2, 'x': None}
    """
    return atomic_write_json(path, obj)
