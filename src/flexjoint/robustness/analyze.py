"""The analyze job: robustness of a nested design over an uncertainty box.

:func:`analyze` runs the whole job behind ``flexjoint analyze``, in named steps:

1. :func:`~flexjoint.robustness.config.load_analyze_config` — the design config
   and the ``[uncertainty]`` settings (overridden by the keyword arguments);
2. :meth:`~flexjoint.robustness.UncertainBox.from_spec` — the uncertainty box;
3. :func:`resolve_controllers` — the fixed controllers of
   ``[uncertainty.controllers]`` (printed equations, factored transfer functions
   or a ``controller.json``), or a design of the config
   (:func:`flexjoint.design.job.design_nested`);
4. :func:`sample_sets` — the samples of the method (one set, or one per
   parameter for a grid);
5. :func:`evaluate_sets` — every sample's nested loop
   (:func:`flexjoint.robustness.batch.evaluate`: internal stability, exact
   overshoot / rise time / settling time) and position-loop margins
   (:func:`flexjoint.robustness.distributed.map_margins`), in chunks on the
   chosen executor (:func:`flexjoint.robustness.distributed.open_executor`; the
   results are identical whichever way), then optionally the worst overshoot
   over the box (:func:`flexjoint.robustness.worst_case`);
6. :func:`requirement_checks` against ``[position.requirements]`` and
   :func:`summary_record`;
7. with ``out_dir``, :func:`flexjoint.robustness.analysis_output.write_analysis`
   (``samples.csv``, ``summary.json``, ``table.txt``, figures, ``report.html``
   as one atomic set).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from .config import UncertaintySettings, load_analyze_config

__all__ = [
    "AnalysisResult",
    "analyze",
    "evaluate_sets",
    "requirement_checks",
    "resolve_controllers",
    "sample_sets",
    "summary_record",
]

Progress = Callable[[str], None]
#: Maps a controller name (e.g. a printed equation ``"4.13"``) to an LTI object.
Lookup = Callable[[str], Any]


def _quiet(msg: str) -> None:
    pass


@dataclass(frozen=True)
class AnalysisResult:
    """Outcome of :func:`analyze`.

    ``results`` pairs every sample set with its batch result, ``rows`` are the
    table rows (:func:`flexjoint.robustness.tables.summary_row`), ``checks``
    the requirement counts per set (:func:`requirement_checks`), ``summary``
    the content of ``summary.json``; ``executor`` says where the batch ran,
    ``paths`` the files written (empty without ``out_dir``).
    """

    config: str
    settings: UncertaintySettings
    box: Any
    origin: str
    velocity: Any = field(repr=False)
    position: Any = field(repr=False)
    results: tuple[tuple[Any, Any], ...] = field(repr=False)
    rows: tuple[dict[str, Any], ...] = field(repr=False)
    checks: tuple[dict[str, Any], ...]
    worst_case: Any
    requirements: str
    table: str = field(repr=False)
    summary: Mapping[str, Any] = field(repr=False)
    executor: str
    paths: Mapping[str, Path] = field(default_factory=dict)

    @property
    def n_samples(self) -> int:
        """Samples evaluated (over every set)."""
        return sum(s.n for s, _ in self.results)

    @property
    def n_stable(self) -> int:
        """Samples whose nested loop (and inner velocity loop) is stable."""
        return sum(c["stable"] for c in self.checks)

    @property
    def n_passed(self) -> int:
        """Samples that are stable and meet every position requirement."""
        return sum(c["all_passed"] for c in self.checks)

    @property
    def passed(self) -> bool:
        """True when every sample is stable and meets the requirements."""
        return self.n_passed == self.n_samples


# --------------------------------------------------------------------------- controllers
def _controller(where: str, v: Any, lookup: Lookup | None) -> Any:
    from ..factored import parse_factored

    if not isinstance(v, str):
        raise InputError(where, f"must be a printed equation or a factored TF, got {v!r}")
    if "s" in v:
        return parse_factored(v, where).tf()
    if lookup is None:
        raise InputError(
            where,
            f"{v!r} names a controller: pass lookup= (e.g. the study's printed controllers, "
            "flexjoint.study.printed.printed_tf, as the command line does) or give a factored "
            "transfer function",
        )
    return lookup(v)


def _from_json(where: str, path: Path) -> tuple[Any, Any]:
    from ..controller_file import read_controller_file
    from ..lti import Zpk

    try:
        cf = read_controller_file(path)
    except InputError as exc:
        raise InputError(where, f"controller JSON {path}: {exc}") from None
    out = []
    for loop in (cf.velocity, cf.position):
        z = loop.zpk
        out.append(Zpk(z.gain, z.zeros, z.poles).canonical())
    return out[0], out[1]


def resolve_controllers(
    cfg: Any,
    settings: UncertaintySettings,
    progress: Progress | None = None,
    lookup: Lookup | None = None,
) -> tuple[Any, Any, str]:
    """The velocity and position controllers of the analysis and where they come from.

    Parameters
    ----------
    cfg : flexjoint.design.config.DesignConfig
        The design config (designed when there is no ``[uncertainty.controllers]``).
    settings : UncertaintySettings
        ``controllers``: ``velocity`` and ``position`` (printed equations such
        as ``"4.13"`` or factored transfer functions), or ``json`` (a
        ``controller.json``, relative to ``settings.base_dir``).
    progress : callable, optional
        Receives progress messages.
    lookup : callable, optional
        Maps a controller name such as ``"4.13"`` to an LTI object (the command
        line passes the study's printed controllers,
        :func:`flexjoint.study.printed.printed_tf`); without it only factored
        transfer functions and ``json`` are accepted.

    Returns
    -------
    (Gc_v, Gc_p, origin)
        The controllers (python-control or :class:`flexjoint.zpk.Zpk`)
        and a one-line description of their origin.

    Examples
    --------
    >>> from flexjoint.robustness.config import parse_uncertainty
    >>> s = parse_uncertainty({"parameters": {}, "controllers": {"velocity": "4.13",
    ...                        "position": "2 (s+1) / (s+10)"}})
    >>> from flexjoint.study.printed import printed_tf
    >>> resolve_controllers(None, s, lookup=printed_tf)[2]
    "given: velocity '4.13', position '2 (s+1) / (s+10)'"
    """
    say = progress or _quiet
    c = settings.controllers
    if c is None:
        from ..design.job import design_nested

        say("designing the nested controllers (flexjoint.design.job.design_nested)")
        d = design_nested(cfg, progress=say)
        return d.velocity.controller, d.position.controller, "designed from the config"
    if not isinstance(c, dict):
        raise InputError("uncertainty.controllers", "must be a table")
    unknown = sorted(set(c) - {"velocity", "position", "json"})
    if unknown:
        raise InputError(
            f"uncertainty.controllers.{unknown[0]}",
            "unknown key; allowed: velocity, position, json",
        )
    if "json" in c:
        path = Path(c["json"])
        if not path.is_absolute():
            path = settings.base_dir / path
        Kv, Kp = _from_json("uncertainty.controllers.json", path)
        return Kv, Kp, f"loaded from {path}"
    for k in ("velocity", "position"):
        if k not in c:
            raise InputError(f"uncertainty.controllers.{k}", "missing")
    Kv = _controller("uncertainty.controllers.velocity", c["velocity"], lookup)
    Kp = _controller("uncertainty.controllers.position", c["position"], lookup)
    return Kv, Kp, f"given: velocity {c['velocity']!r}, position {c['position']!r}"


# --------------------------------------------------------------------------- samples
def sample_sets(box: Any, settings: UncertaintySettings) -> list[Any]:
    """The sample sets of ``settings.method``: one set (``lhs``, ``random``,
    ``corners``) or one per parameter (``grid``: Table 5.1 rows).

    Parameters
    ----------
    box : UncertainBox
        The uncertainty box.
    settings : UncertaintySettings
        ``method`` and its ``samples`` and ``seed`` (``lhs``, ``random``) or
        ``points`` (``grid``).

    Returns
    -------
    list of Samples
        One set, or one per uncertain parameter for ``grid``.

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.robustness import UncertainBox
    >>> from flexjoint.robustness.config import parse_uncertainty
    >>> s = parse_uncertainty({"parameters": {}, "method": "grid", "points": 3})
    >>> box = UncertainBox.from_spec(load_parameter_set("comau_axis1"), 1.0,
    ...                              {"Kr": {"rel": 0.1}, "Jm": {"rel": 0.05}})
    >>> [x.n for x in sample_sets(box, s)]
    [3, 3]
    """
    from . import corners, latin_hypercube, random_samples, table_rows

    m = settings.method
    if m == "lhs":
        return [latin_hypercube(box, settings.samples, settings.seed)]
    if m == "random":
        return [random_samples(box, settings.samples, settings.seed)]
    if m == "corners":
        return [corners(box)]
    return table_rows(box, settings.points)


# --------------------------------------------------------------------------- evaluation
def evaluate_sets(
    box: Any,
    sets: Sequence[Any],
    Kv: Any,
    Kp: Any,
    blocks: Any,
    settings: UncertaintySettings,
    ex: Any,
    progress: Progress | None = None,
) -> tuple[list[tuple[Any, Any]], list[dict[str, Any]], Any]:
    """Evaluate every sample set on the open executor ``ex``, then the worst case.

    Parameters
    ----------
    box : UncertainBox
        The uncertainty box (searched for the worst overshoot).
    sets : sequence of Samples
        The sample sets (:func:`sample_sets`).
    Kv, Kp : Zpk or LTI
        Velocity and position controllers.
    blocks : LoopBlocks-like
        ``Gs``, ``Kd``, ``Gr`` of the loops (``Kt`` comes from each sample).
    settings : UncertaintySettings
        ``chunk`` (samples per batch chunk) and ``worst_case``.
    ex : Execution
        The open executor (:func:`flexjoint.robustness.distributed.open_executor`).
    progress : callable, optional
        Receives progress messages.

    Returns
    -------
    (results, rows, worst)
        ``(samples, BatchResult)`` pairs, the table rows with the batched
        margins (:func:`flexjoint.robustness.tables.summary_row`), and the
        worst-overshoot search (:func:`flexjoint.robustness.worst_case`;
        ``None`` unless ``settings.worst_case``).

    Examples
    --------
    >>> from flexjoint.analysis.loops import LoopBlocks
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.robustness import UncertainBox
    >>> from flexjoint.robustness.config import parse_uncertainty
    >>> from flexjoint.robustness.distributed import open_executor
    >>> from flexjoint.study.printed import printed_tf
    >>> p = load_parameter_set("comau_axis1")
    >>> box = UncertainBox.from_spec(p, 1.0536, {"Kr": {"rel": 0.1}})
    >>> s = parse_uncertainty({"parameters": {}, "method": "corners", "worst_case": False})
    >>> with open_executor() as ex:
    ...     results, rows, worst = evaluate_sets(box, sample_sets(box, s), printed_tf("4.13"),
    ...                                          printed_tf("4.23"), LoopBlocks(Kt=1.0536), s, ex)
    >>> len(results), rows[0]["stable"], [round(x) for x in rows[0]["phase_margin"]], worst
    (1, 2, [73, 76], None)
    """
    from . import worst_case
    from .batch import evaluate
    from .distributed import map_margins
    from .tables import summary_row

    say = progress or _quiet
    b = blocks
    total = sum(s.n for s in sets)
    kw = dict(Gs=b.Gs, Kd=b.Kd, Gr=b.Gr, chunk=settings.chunk, executor=ex.executor)
    rows, results = [], []
    done = 0
    for s in sets:

        def report(k: int, n: int, base: int = done) -> None:
            say(f"evaluated {base + k}/{total} samples")

        r = evaluate(s.values, Kv, Kp, progress=report, **kw)
        done += s.n
        marg = map_margins(
            s.values, Kv, Kp, Kd=b.Kd, Gr=b.Gr, chunk=settings.chunk, executor=ex.executor
        )
        rows.append(summary_row(s, r, margins=marg))
        results.append((s, r))
    wc = None
    if settings.worst_case:
        say("worst-case overshoot search over the box (corners + compass search)")

        def ov(values):
            rr = evaluate(values, Kv, Kp, **kw)
            return np.where(rr.stable & rr.velocity_stable, rr.overshoot, np.nan)

        wc = worst_case(box, ov, maximize=True)
        say(
            f"worst overshoot {100 * wc.value:.4g} % at "
            + ", ".join(f"{k} = {v:.6g}" for k, v in wc.point.items())
            if not wc.unstable
            else "an unstable point exists in the box: " + str(wc.point)
        )
    return results, rows, wc


def requirement_checks(req: Any, res: Any) -> dict[str, Any]:
    """How many samples of a batch result are stable and meet each requirement.

    A sample counts only when its nested loop and its velocity loop are stable.

    Parameters
    ----------
    req : Requirements-like
        ``overshoot_max`` (fraction), ``rise_time_max`` and
        ``settling_time_max`` [s]; ``None``: not required.
    res : BatchResult-like
        Per-sample ``stable``, ``velocity_stable`` (bool), ``overshoot``,
        ``rise_time`` and ``settling_time`` arrays.

    Returns
    -------
    dict
        ``stable`` (count), per given requirement ``{"limit", "passed"}``, and
        ``all_passed`` (stable and meeting every given requirement).

    Examples
    --------
    >>> from types import SimpleNamespace as NS
    >>> res = NS(stable=np.array([True, True, False]), velocity_stable=np.array([True] * 3),
    ...          overshoot=np.array([0.0, 0.2, 0.0]), rise_time=np.ones(3),
    ...          settling_time=np.ones(3))
    >>> requirement_checks(NS(overshoot_max=0.1, rise_time_max=None, settling_time_max=None), res)
    {'stable': 2, 'overshoot_max': {'limit': 0.1, 'passed': 1}, 'all_passed': 1}
    """
    ok = res.stable & res.velocity_stable
    out: dict[str, Any] = {"stable": int(ok.sum())}
    passed = ok.copy()
    for name, arr in (
        ("overshoot_max", res.overshoot),
        ("rise_time_max", res.rise_time),
        ("settling_time_max", res.settling_time),
    ):
        lim = getattr(req, name)
        if lim is None:
            continue
        good = ok & (arr <= lim)
        out[name] = {"limit": lim, "passed": int(good.sum())}
        passed &= good
    out["all_passed"] = int(passed.sum())
    return out


def _zpk_rec(K: Any) -> dict[str, Any]:
    from ..lti import Zpk, to_zpk

    Kz = to_zpk(K.to_tf() if isinstance(K, Zpk) else K)
    return {"gain": Kz.gain, "zeros": Kz.zeros, "poles": Kz.poles}


def summary_record(
    config: str,
    box: Any,
    settings: UncertaintySettings,
    controllers: tuple[Any, Any, str],
    blocks: Any,
    req: Any,
    rows: Sequence[Mapping[str, Any]],
    checks: Sequence[Mapping[str, Any]],
    wc: Any,
) -> dict[str, Any]:
    """The content of ``summary.json``: box, controllers, table rows with
    definitions, requirement checks and the worst case.

    Parameters
    ----------
    config : str
        Path of the analyze config (recorded as given).
    box : UncertainBox
        The uncertainty box.
    settings : UncertaintySettings
        Its ``method`` is recorded.
    controllers : (Kv, Kp, origin)
        Velocity and position controllers and where they come from
        (:func:`resolve_controllers`); recorded as gain, zeros and poles.
    blocks : LoopBlocks-like
        ``Kt``, ``Kt_note``, ``Gs``, ``Kd``.
    req : Requirements
        The position requirements (``describe()`` is recorded).
    rows : sequence of dict
        Table rows (:func:`flexjoint.robustness.tables.summary_row`).
    checks : sequence of dict
        Requirement counts per set (:func:`requirement_checks`).
    wc : WorstCase or None
        The worst-overshoot search, if run.

    Returns
    -------
    dict
        JSON-ready once passed through :func:`flexjoint.fileio.json_ready`.

    Examples
    --------
    >>> from flexjoint.analysis.loops import LoopBlocks
    >>> from flexjoint.design.schema import Requirements
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.robustness import UncertainBox
    >>> from flexjoint.robustness.config import parse_uncertainty
    >>> from flexjoint.study.printed import printed_tf
    >>> p = load_parameter_set("comau_axis1")
    >>> box = UncertainBox.from_spec(p, 1.0536, {"Kr": {"rel": 0.1}})
    >>> s = parse_uncertainty({"parameters": {}, "method": "corners"})
    >>> Kv, Kp = printed_tf("4.13"), printed_tf("4.23")
    >>> rec = summary_record("a.toml", box, s, (Kv, Kp, "given"), LoopBlocks(Kt=1.0536),
    ...                      Requirements(overshoot_max=0.05), [], [], None)
    >>> rec["method"], sorted(rec["controllers"]["velocity"]), rec["requirements"]["position"]
    ('corners', ['gain', 'poles', 'zeros'], 'overshoot <= 5 %')
    """
    from .tables import DEFINITIONS

    Kv, Kp, origin = controllers
    b = blocks
    return {
        "config": config,
        "box": box.to_dict(),
        "method": settings.method,
        "controllers": {"origin": origin, "velocity": _zpk_rec(Kv), "position": _zpk_rec(Kp)},
        "blocks": {"Kt": b.Kt, "Kt_note": b.Kt_note, "Gs": b.Gs, "Kd": b.Kd},
        "rows": list(rows),
        "requirements": {"position": req.describe(), "checks": list(checks)},
        "worst_case_overshoot": wc.to_dict() if wc is not None else None,
        "definitions": DEFINITIONS,
    }


# --------------------------------------------------------------------------- the job
def analyze(
    config: str | Path,
    *,
    samples: int | None = None,
    method: str | None = None,
    seed: int | None = None,
    chunk: int | None = None,
    threads: int | None = None,
    processes: int | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    out_dir: str | Path | None = None,
    figures: bool = True,
    progress: Progress | None = None,
    field_prefix: str = "",
    lookup: Lookup | None = None,
) -> AnalysisResult:
    """Robustness of a nested design over the uncertainty box of an analyze config.

    Parameters
    ----------
    config : str or pathlib.Path
        A design config with an ``[uncertainty]`` table
        (:mod:`flexjoint.robustness.config`).
    samples, method, seed, chunk, threads : optional
        Override the ``[uncertainty]`` values (``None``: keep).
    processes, workers, scheduler : optional
        Where the batch runs (:func:`flexjoint.robustness.distributed.open_executor`):
        a pool of ``processes`` worker processes, a local Dask cluster of
        ``workers`` processes, or the Dask scheduler at ``scheduler``; default
        in-process (``threads`` threads). Checked before any long computation.
    out_dir : str or pathlib.Path, optional
        Write the output set there (nothing is written without it).
    figures : bool, optional
        With ``out_dir``: also the figures and ``report.html``.
    progress : callable, optional
        Receives one-line progress messages.
    field_prefix : str, optional
        Prefix of the field named by errors in the overrides (``"--"`` in the CLI).
    lookup : callable, optional
        Maps controller names in ``[uncertainty.controllers]`` (e.g. ``"4.13"``)
        to LTI objects (the command line passes
        :func:`flexjoint.study.printed.printed_tf`).

    Returns
    -------
    AnalysisResult

    Raises
    ------
    InputError
        Bad config or overrides, naming the field.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from flexjoint.design.config import default_config_text
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "a.toml"
    >>> _ = p.write_text(default_config_text() + '''
    ... [uncertainty]
    ... method = "corners"
    ... worst_case = false
    ... [uncertainty.parameters]
    ... Kr = {rel = 0.10}
    ... [uncertainty.controllers]
    ... velocity = "4.13"
    ... position = "4.23"
    ... ''')
    >>> from flexjoint.study.printed import printed_tf
    >>> r = analyze(p, lookup=printed_tf)
    >>> r.n_samples, r.n_stable, r.executor
    (2, 2, 'in-process, serial')
    """
    from .distributed import check_executor_options, open_executor
    from .tables import format_table
    from .uncertain import UncertainBox

    say = progress or _quiet
    cfg, settings = load_analyze_config(config)
    if settings.note:
        say(settings.note)
    settings = settings.override(
        samples=samples, seed=seed, threads=threads, chunk=chunk, field_prefix=field_prefix
    )
    where = {
        "workers": workers,
        "scheduler": scheduler,
        "processes": 1 if processes is None else processes,
        "threads": settings.threads,
    }
    check_executor_options(**where, field_prefix=field_prefix)  # fail before a long design
    settings = settings.override(method=method, field_prefix=field_prefix)
    b = cfg.blocks
    box = UncertainBox.from_spec(cfg.params, b.Kt, settings.parameters)
    for line in box.describe():
        say(f"uncertain: {line}")
    controllers = resolve_controllers(cfg, settings, say, lookup)
    Kv, Kp, origin = controllers
    sets = sample_sets(box, settings)
    total = sum(s.n for s in sets)
    with open_executor(**where, field_prefix=field_prefix) as ex:
        say(
            f"{total} samples ({settings.method}), chunks of {settings.chunk}, "
            f"running {ex.description}"
        )
        results, rows, wc = evaluate_sets(box, sets, Kv, Kp, b, settings, ex, say)
    req = cfg.position.requirements
    checks = [requirement_checks(req, r) for _, r in results]
    table = format_table(rows)
    summary = summary_record(str(config), box, settings, controllers, b, req, rows, checks, wc)
    paths: dict[str, Path] = {}
    if out_dir is not None:
        from .analysis_output import write_analysis

        if figures:
            say("figures (Nichols chart, histograms, scatter) and report.html")
        paths = write_analysis(
            out_dir, results, summary, table, figures=figures, Gc_v=Kv, Gc_p=Kp, blocks=b
        )
    return AnalysisResult(
        config=str(config),
        settings=settings,
        box=box,
        origin=origin,
        velocity=Kv,
        position=Kp,
        results=tuple(results),
        rows=tuple(rows),
        checks=tuple(checks),
        worst_case=wc,
        requirements=req.describe(),
        table=table,
        summary=summary,
        executor=ex.description,
        paths=paths,
    )
