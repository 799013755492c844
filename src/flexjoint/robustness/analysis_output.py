"""Output files of a robustness sweep (``flexjoint analyze``), written as one set.

:func:`write_analysis` assembles every file in memory — the per-sample CSV(s),
``summary.json``, ``table.txt`` and, with figures, ``nichols.svg`` (open
loops of up to :data:`NICHOLS_SAMPLES` samples against the constant-|S| and
constant-|T| loci), ``histograms.svg`` (metric distributions),
``scatter.svg`` (every metric against every uncertain parameter) and a
self-contained ``report.html`` — and only then writes them with
:func:`flexjoint.fileio.atomic_write_files`: a failure midway leaves no partial set.

Examples
--------
>>> import tempfile
>>> from flexjoint.models import load_parameter_set
>>> from flexjoint.robustness import UncertainBox, corners
>>> from flexjoint.robustness.batch import evaluate
>>> from flexjoint.study.printed import printed_tf
>>> p = load_parameter_set("comau_axis1")
>>> box = UncertainBox.from_spec(p, 1.0536, {"Kr": {"rel": 0.1}})
>>> s = corners(box)
>>> r = evaluate(s.values, printed_tf("4.13"), printed_tf("4.23"))
>>> paths = write_analysis(tempfile.mkdtemp(), [(s, r)], {"rows": []}, "table", figures=False)
>>> sorted(paths)
['samples.csv', 'summary.json', 'table.txt']
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..fileio import atomic_write_files, json_ready
from .tables import csv_text

__all__ = ["NICHOLS_SAMPLES", "nichols_loops", "write_analysis"]

#: Open loops drawn in the Nichols chart (evenly spread over the samples).
NICHOLS_SAMPLES = 40
_PLANT = ("Jm", "Jl", "fm", "f", "K", "Kr", "d")


def nichols_loops(samples: Any, Gc_v: Any, Gc_p: Any, blocks: Any, n: int = NICHOLS_SAMPLES):
    """Position open loops ``L_p`` of up to ``n`` samples (state space, per sample).

    Parameters
    ----------
    samples : Samples
        The sample set (``.values``, ``.box.nominal``, ``.n``).
    Gc_v, Gc_p : Zpk or LTI
        Velocity and position controllers.
    blocks : LoopBlocks-like
        ``Gs``, ``Kd``, ``Gr`` (``Kt`` comes from each sample).
    n : int
        At most this many loops, evenly spread over the samples (first and
        last included).

    Returns
    -------
    list of control.StateSpace
        The position open loops ``L_p``, in sample order.

    Examples
    --------
    >>> from flexjoint.analysis.loops import LoopBlocks
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.robustness import UncertainBox, corners
    >>> from flexjoint.study.printed import printed_tf
    >>> p = load_parameter_set("comau_axis1")
    >>> box = UncertainBox.from_spec(p, 1.0536, {"Kr": {"rel": 0.1}})
    >>> loops = nichols_loops(corners(box), printed_tf("4.13"), printed_tf("4.23"),
    ...                       LoopBlocks(Kt=1.0536))
    >>> len(loops), loops[0].ninputs, loops[0].noutputs
    (2, 1, 1)
    """
    from ..analysis.loops import LoopBlocks, nested_loop
    from ..lti import Zpk
    from ..models import motorlink_ss

    Kv, Kp = (K.to_ss() if isinstance(K, Zpk) else K for K in (Gc_v, Gc_p))
    m = min(samples.n, int(n))
    idx = np.unique(np.linspace(0, samples.n - 1, m).astype(int))
    loops = []
    for i in idx:
        q = samples.box.nominal.replace(**{k: float(samples.values[k][i]) for k in _PLANT})
        b = LoopBlocks(Kt=float(samples.values["Kt"][i]), Gs=blocks.Gs, Kd=blocks.Kd, Gr=blocks.Gr)
        loops.append(nested_loop(motorlink_ss(q), Kv, Kp, b).position.L)
    return loops


def _figures(
    results: Sequence[tuple[Any, Any]], Gc_v: Any, Gc_p: Any, blocks: Any
) -> dict[str, Any]:
    from ..plots import nichols_plot
    from ..plots.robustness import metric_histograms, metric_scatter

    s0 = results[0][0]
    loops = nichols_loops(s0, Gc_v, Gc_p, blocks)
    figs = {
        "nichols.svg": nichols_plot(
            {f"L_p, {len(loops)} samples": loops}, title="position open loops over the box"
        )
    }
    parts = [r.columns() for _, r in results]
    cols = {k: np.concatenate([np.asarray(c[k], dtype=float) for c in parts]) for k in parts[0]}
    metrics = ("overshoot", "rise_time", "settling_time_5%")
    n = int(cols["stable"].size)
    figs["histograms.svg"] = metric_histograms(cols, metrics, title=f"{n} samples")
    names = list(s0.box.names)
    figs["scatter.svg"] = metric_scatter(cols, names, metrics, title="metrics against parameters")
    return figs


def _report(
    summary: Mapping[str, Any], table: str, figs: Mapping[str, Any], definitions: Mapping
) -> bytes:
    from ..report.html import Report

    rep = Report("flexjoint analyze: robustness over the uncertainty box")
    box = summary.get("box", {})
    params = box.get("parameters", []) if isinstance(box, Mapping) else []
    if params:
        rep.add_heading("Uncertainty box")
        rep.add_table([dict(p) for p in params])
    rep.add_heading("Ranges over the samples (the study's table form)")
    rep.add_table([[line] for line in table.splitlines()], header=["table"])
    req = summary.get("requirements")
    if req:
        rep.add_heading("Requirements")
        rep.add_paragraph(f"position loop: {req.get('position')}")
        rep.add_table([dict(c) for c in req.get("checks", [])] or [{"checks": "none"}])
    wc = summary.get("worst_case_overshoot")
    if wc:
        rep.add_heading("Worst-case overshoot search")
        rep.add_table([{k: v for k, v in wc.items() if not isinstance(v, (dict, list))}])
    rep.add_heading("Figures")
    captions = {
        "nichols.svg": "position open loops against the constant-|S| and constant-|T| loci",
        "histograms.svg": "metric distributions (finite values; unstable samples excluded)",
        "scatter.svg": "metrics against the uncertain parameters",
    }
    for name, fig in figs.items():
        rep.add_figure(fig, caption=captions.get(name, name))
    if definitions:
        rep.add_definitions(definitions, caption="Definitions")
    return rep.to_html().encode()


def write_analysis(
    out_dir: str | Path,
    results: Sequence[tuple[Any, Any]],
    summary: Mapping[str, Any],
    table: str,
    *,
    figures: bool = True,
    Gc_v: Any = None,
    Gc_p: Any = None,
    blocks: Any = None,
) -> dict[str, Path]:
    """Write the outputs of a sweep as one atomic set; returns ``name -> path``.

    Parameters
    ----------
    out_dir : path-like
        Output directory (created if missing).
    results : sequence of (Samples, BatchResult)
        One pair per sample set (a grid gives one per parameter row: one CSV
        ``samples_<parameter>.csv`` each; otherwise ``samples.csv``).
    summary : mapping
        ``summary.json`` content.
    table : str
        ``table.txt`` content.
    figures : bool
        Also the three SVG figures and ``report.html`` (needs ``Gc_v``,
        ``Gc_p`` and ``blocks`` for the Nichols chart).
    Gc_v, Gc_p : Zpk or LTI, optional
        Velocity and position controllers (figures only).
    blocks : LoopBlocks-like, optional
        Loop blocks of the Nichols chart (figures only).

    Returns
    -------
    dict of str to pathlib.Path
        File name -> path of every file written.

    Raises
    ------
    InputError
        If ``results`` is empty, or ``figures`` is set without the
        controllers and blocks.

    Examples
    --------
    >>> import tempfile
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.robustness import UncertainBox, corners
    >>> from flexjoint.robustness.batch import evaluate
    >>> from flexjoint.study.printed import printed_tf
    >>> p = load_parameter_set("comau_axis1")
    >>> box = UncertainBox.from_spec(p, 1.0536, {"Kr": {"rel": 0.1}})
    >>> s = corners(box)
    >>> r = evaluate(s.values, printed_tf("4.13"), printed_tf("4.23"))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     paths = write_analysis(d, [(s, r)], {"rows": []}, "table", figures=False)
    ...     lines = paths["samples.csv"].read_text().splitlines()
    >>> len(lines), paths["table.txt"].name  # header and one row per corner
    (3, 'table.txt')
    >>> write_analysis(".", [], {}, "")
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: results: nothing to write: no sample set was evaluated
    """
    if not results:
        raise InputError("results", "nothing to write: no sample set was evaluated")
    files: dict[str, bytes] = {}
    if len(results) == 1:
        files["samples.csv"] = csv_text(results[0][1]).encode()
    else:
        for s, r in results:
            files[f"samples_{s.label.split()[0]}.csv"] = csv_text(r).encode()
    files["summary.json"] = (
        json.dumps(json_ready(summary), indent=2, allow_nan=False) + "\n"
    ).encode()
    files["table.txt"] = (table + "\n").encode()
    if figures:
        if Gc_v is None or Gc_p is None or blocks is None:
            raise InputError("figures", "need Gc_v, Gc_p and blocks for the Nichols chart")
        from ..plots._common import figure_svg

        figs = _figures(results, Gc_v, Gc_p, blocks)
        for name, fig in figs.items():
            files[name] = figure_svg(fig).encode()
        files["report.html"] = _report(summary, table, figs, summary.get("definitions", {}))
    return atomic_write_files(out_dir, files)
