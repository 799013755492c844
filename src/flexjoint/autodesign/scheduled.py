"""The scheduled fallback: one verified controller per inertia sub-interval.

When one nested controller cannot meet the specs over the whole operating
range but the specs can be met at each inertia on its own, the range is split
and a controller is searched for each piece with the same search
(:func:`flexjoint.autodesign.job.autodesign` on the sub-range):

1. the single-controller search runs on the whole range; if it meets every
   spec, that is the result;
2. otherwise the specs are tried at the two ends of the range alone (a
   degenerate range, box kept): if one end cannot be met, no schedule can help
   and the single result stands, with that end named;
3. otherwise the range is split at its geometric middle and each half
   designed; a half that still misses a spec is split again, up to
   ``max_pieces`` pieces (:func:`split_range`).

Neighbouring pieces overlap by the hysteresis factor :data:`HYSTERESIS` (each
piece is designed and checked on its interval widened by it), so a scheduler
that switches with that hysteresis always runs a controller verified at the
current inertia.  Each piece is verified by the job's own check (every box
corner at its ends and middle and 200 log-spaced inertias); the scheduled loop
is then checked the way the schedule package's frozen check does it
(:mod:`flexjoint.schedule.frozen`): at :data:`SCHEDULE_CHECK_INERTIAS`
log-spaced inertias over the whole range, each with the controller the schedule
selects there (both where two overlap), read back from the written files, the
closed-loop poles of the state-space loop must lie in the left half plane.
That is frozen-inertia stability (a slowly varying inertia); stability while
the inertia moves quickly across a switch is not certified.

The pieces' nested controllers have different structures, so they do not fit
the standard form (6.6) of ``schedule.json`` (one position controller, a
velocity controller that contains the plant inverse).  The output is a
directory per piece with the design job's files (``controller.json``, read by
``flexjoint simulate``, ``export`` and ``analyze``) and ``autoschedule.json``
(``"format": "flexjoint.autoschedule"``): the pieces' inertia intervals, their
directories, the hysteresis, the verdicts and the frozen check.
:func:`autoschedule_controller_file` returns the piece in use at an inertia as a
``controller.json`` (``flexjoint schedule evaluate autoschedule.json --jl``), as
:func:`flexjoint.schedule.file.frozen_controller_file` does for a ``schedule.json``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from dataclasses import replace as dc_replace
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.loops import LoopBlocks
from ..controller_file import read_controller_file
from ..errors import InputError
from ..fileio import atomic_write_files, json_ready
from .evaluate import evaluate_controllers, plant_set
from .job import AutodesignResult, autodesign, write_autodesign
from .spec import AutodesignSpec

__all__ = [
    "HYSTERESIS",
    "SCHEDULE_CHECK_INERTIAS",
    "ScheduledResult",
    "AUTOSCHEDULE_FORMAT",
    "autodesign_scheduled",
    "autoschedule_controller_file",
    "frozen_schedule_check",
    "piece_spec",
    "split_range",
    "write_scheduled",
]

#: Overlap of neighbouring pieces: each piece covers ``[lo / h, hi * h]`` inside the range.
HYSTERESIS = 1.02
#: Log-spaced inertias of the scheduled loop's frozen check.
SCHEDULE_CHECK_INERTIAS = 200
#: ``format`` of an ``autoschedule.json``.
AUTOSCHEDULE_FORMAT = "flexjoint.autoschedule"
#: Most pieces of a schedule.
MAX_PIECES = 4


def split_range(
    jl_min: float, jl_max: float, failed: list[tuple[float, float]] | None = None,
    pieces: list[tuple[float, float]] | None = None,
) -> list[tuple[float, float]]:  # fmt: skip
    """Split the failed pieces at their geometric middles (all of ``[jl_min, jl_max]`` if none).

    Parameters
    ----------
    jl_min, jl_max : float
        The operating range [kg m^2], ``0 < jl_min < jl_max``.
    failed : list of (float, float), optional
        The pieces that missed a spec (default: the whole range).
    pieces : list of (float, float), optional
        The current partition (default: the whole range as one piece).

    Returns
    -------
    list of (float, float)
        The new partition, increasing, contiguous, covering the range.

    Raises
    ------
    InputError
        If the range is empty or a failed piece is not in the partition.

    Examples
    --------
    >>> split_range(100.0, 1600.0)
    [(100.0, 400.0), (400.0, 1600.0)]
    >>> split_range(100.0, 1600.0, [(400.0, 1600.0)], [(100.0, 400.0), (400.0, 1600.0)])
    [(100.0, 400.0), (400.0, 800.0), (800.0, 1600.0)]
    """
    if not (0 < jl_min < jl_max and math.isfinite(jl_max)):
        raise InputError("range", f"needs 0 < Jl_min < Jl_max, got [{jl_min:g}, {jl_max:g}]")
    pieces = list(pieces) if pieces is not None else [(jl_min, jl_max)]
    failed = list(failed) if failed is not None else list(pieces)
    for f in failed:
        if f not in pieces:
            raise InputError("failed", f"piece {f} is not in the partition")
    out: list[tuple[float, float]] = []
    for a, b in pieces:
        if (a, b) in failed:
            m = math.sqrt(a * b)
            out += [(a, m), (m, b)]
        else:
            out.append((a, b))
    return out


def piece_spec(spec: AutodesignSpec, lo: float, hi: float, index: int = 0) -> AutodesignSpec:
    """The problem on one piece ``[lo, hi]`` widened by :data:`HYSTERESIS` inside the range.

    Parameters
    ----------
    spec : AutodesignSpec
        The whole problem.
    lo, hi : float
        The piece [kg m^2] (``lo == hi``: one inertia).
    index : int
        Names the piece (``name_piece<index>``).

    Returns
    -------
    AutodesignSpec
        Same specs, box and search settings; the nominal ``Jl`` the piece's
        geometric middle.

    Examples
    --------
    >>> from flexjoint.autodesign.spec import default_autodesign
    >>> s = piece_spec(default_autodesign(), 122.082355609927, 400.0, 1)
    >>> round(s.jl_min, 3), round(s.jl_max, 1), s.name
    (122.082, 408.0, 'comau_axis1_auto_piece1')
    """
    if not 0 < lo <= hi:
        raise InputError("piece", f"needs 0 < lo <= hi, got [{lo:g}, {hi:g}]")
    if lo == hi:  # one inertia: no overlap to cover
        a = b = lo
    else:
        a = max(spec.jl_min, lo / HYSTERESIS) if lo > spec.jl_min else lo
        b = min(spec.jl_max, hi * HYSTERESIS) if hi < spec.jl_max else hi
    return dc_replace(
        spec,
        jl_min=a,
        jl_max=b,
        params=spec.params.replace(Jl=math.sqrt(a * b)),
        name=f"{spec.name}_piece{index}",
    )


@dataclass(frozen=True)
class ScheduledResult:
    """The single-controller result, the pieces (empty if not scheduled) and the verdict.

    ``pieces`` pairs each inertia interval (without the hysteresis) with its
    :class:`~flexjoint.autodesign.job.AutodesignResult`; ``pointwise`` the
    results at the range's ends alone; ``frozen`` the scheduled loop's frozen
    check (after :func:`write_scheduled`, from the files); ``runs`` counts every
    synthesis run.
    """

    single: AutodesignResult
    pieces: tuple[tuple[tuple[float, float], AutodesignResult], ...]
    pointwise: dict[str, AutodesignResult]
    met: bool
    statement: str
    runs: int
    frozen: dict[str, Any] = field(default_factory=dict)


def _runs(r: AutodesignResult) -> int:
    return int(r.search.runs)


def autodesign_scheduled(
    spec: AutodesignSpec,
    *,
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
    max_pieces: int = MAX_PIECES,
    single: AutodesignResult | None = None,
) -> ScheduledResult:
    """One controller if it meets the specs over the range, else a schedule of pieces.

    Parameters
    ----------
    spec : AutodesignSpec
        The problem.
    seed : int
        Seed of every search.
    progress : callable, optional
        Progress lines.
    max_pieces : int
        Most pieces, in [2, 16].
    single : AutodesignResult, optional
        The single-controller result if already computed (for ``spec`` and ``seed``).

    Returns
    -------
    ScheduledResult

    Examples
    --------
    Each piece is a full search (seconds to tens of seconds); see
    tests/test_autodesign_scheduled.py:

    >>> from flexjoint.autodesign.spec import default_autodesign
    >>> r = autodesign_scheduled(default_autodesign())  # doctest: +SKIP
    """
    if (
        isinstance(max_pieces, bool)
        or not isinstance(max_pieces, int)
        or not (2 <= max_pieces <= 16)
    ):
        raise InputError("max_pieces", f"must be an integer in [2, 16], got {max_pieces!r}")
    say = progress or (lambda _m: None)
    one = single if single is not None else autodesign(spec, seed=seed, progress=say)
    runs = _runs(one)
    if one.met or spec.jl_min >= spec.jl_max:
        return ScheduledResult(one, (), {}, one.met, one.statement, runs)
    pointwise: dict[str, AutodesignResult] = {}
    for label, jl in (("Jl_min", spec.jl_min), ("Jl_max", spec.jl_max)):
        say(f"schedule: are the specs met at {label} = {jl:.6g} alone?")
        r = autodesign(piece_spec(spec, jl, jl), seed=seed, progress=say)
        runs += _runs(r)
        pointwise[label] = r
        if not r.met:
            text = (f"{one.statement}. No schedule: the specs are not met even at {label} = "
                    f"{jl:.6g} kg m^2 alone ({r.statement})")  # fmt: skip
            return ScheduledResult(one, (), pointwise, False, text, runs)
    parts = [(spec.jl_min, spec.jl_max)]
    done: dict[tuple[float, float], AutodesignResult] = {}
    failed = list(parts)
    while failed:
        new = split_range(spec.jl_min, spec.jl_max, failed, parts)
        if len(new) > max_pieces:
            break
        parts = new
        failed = []
        for i, (a, b) in enumerate(parts):
            if (a, b) in done:
                continue
            say(f"schedule: designing piece {i} on [{a:.6g}, {b:.6g}] kg m^2")
            r = autodesign(piece_spec(spec, a, b, i), seed=seed, progress=say)
            runs += _runs(r)
            done[(a, b)] = r
            if not r.met:
                failed.append((a, b))
    pieces = tuple(((a, b), done[(a, b)]) for a, b in parts)
    ok = all(r.met for _, r in pieces) and len(pieces) > 1
    if ok:
        text = (f"one controller cannot cover the range ({one.statement}); scheduled: "
                f"{len(pieces)} pieces, every spec met at every check plant of each "
                "piece")  # fmt: skip
    else:
        miss = [f"[{a:.6g}, {b:.6g}]: {r.statement}" for (a, b), r in pieces if not r.met]
        text = (f"INFEASIBLE: one controller cannot cover the range ({one.statement}), nor "
                f"{len(pieces)} pieces (at most {max_pieces}); missed on "
                f"{'; '.join(miss)}")  # fmt: skip
    return ScheduledResult(one, pieces if ok or len(pieces) > 1 else (), pointwise, ok, text, runs)


def frozen_schedule_check(
    spec: AutodesignSpec, out_dir: str | Path, n: int = SCHEDULE_CHECK_INERTIAS
) -> dict[str, Any]:
    """Frozen-inertia stability of the written schedule, from its files.

    At ``n`` log-spaced inertias over the range (nominal box), every piece whose
    widened interval holds the inertia is read back from its ``controller.json``
    and the nested loop's state-space closed-loop poles are checked.

    Parameters
    ----------
    spec : AutodesignSpec
        The whole problem.
    out_dir : str or Path
        The directory :func:`write_scheduled` wrote.
    n : int
        Inertias of the check.

    Returns
    -------
    dict
        ``stable`` (every checked loop), ``inertias``, ``loops`` (checked
        pairs), ``unstable`` (``[Jl, piece]`` of unstable loops), ``slowest_pole``.

    Examples
    --------
    >>> r = None  # needs a written schedule; see tests/test_autodesign_scheduled.py
    """
    rec = json.loads((Path(out_dir) / "autoschedule.json").read_text(encoding="utf-8"))
    jl = np.geomspace(spec.jl_min, spec.jl_max, n)
    unstable, loops, slowest = [], 0, -math.inf
    for pc in rec["pieces"]:
        lo, hi = pc["designed_on"]
        sel = jl[(jl >= lo * (1 - 1e-12)) & (jl <= hi * (1 + 1e-12))]
        if sel.size == 0:
            continue
        cf = read_controller_file(Path(out_dir) / pc["directory"] / "controller.json")
        ps = plant_set(spec.params, spec.kt, sel, None)
        wc = evaluate_controllers(ps, cf.velocity.zpk.to_ss(), cf.position.zpk.to_ss(),
                                  LoopBlocks(Kt=spec.kt))  # fmt: skip
        loops += sel.size
        slowest = max(slowest, float(np.max(wc.slowest_pole)))
        unstable += [[float(j), pc["directory"]] for j, s in zip(sel, wc.stable, strict=True)
                     if not s]  # fmt: skip
    covered = all(any(p["designed_on"][0] * (1 - 1e-12) <= j <= p["designed_on"][1] * (1 + 1e-12)
                      for p in rec["pieces"]) for j in jl)  # fmt: skip
    return {"stable": not unstable and covered and loops > 0, "covered": covered,
            "inertias": n, "loops": loops, "unstable": unstable,
            "slowest_pole": slowest}  # fmt: skip


def write_scheduled(
    spec: AutodesignSpec, r: ScheduledResult, out_dir: str | Path, *, plots: bool = True
) -> dict[str, Path]:
    """Write the result: the single design, or one directory per piece plus ``autoschedule.json``.

    Without pieces the single design is written as by
    :func:`flexjoint.autodesign.job.write_autodesign`.  With pieces, each goes to
    ``piece<i>/`` and ``autoschedule.json`` lists them; the frozen check
    (:func:`frozen_schedule_check`) then runs on the written files and is added
    to ``autoschedule.json``.

    Parameters
    ----------
    spec : AutodesignSpec
        The whole problem.
    r : ScheduledResult
        Of :func:`autodesign_scheduled`.
    out_dir : str or Path
        Output directory.
    plots : bool
        Draw each design's report figures (:func:`~flexjoint.autodesign.job.write_autodesign`).

    Returns
    -------
    dict of str to Path

    Examples
    --------
    >>> r = None  # a run takes tens of seconds; see tests/test_autodesign_scheduled.py
    """
    out = Path(out_dir)
    if not r.pieces:
        return write_autodesign(spec, r.single, out, plots=plots)
    paths: dict[str, Path] = {}
    entries = []
    for i, ((a, b), pr) in enumerate(r.pieces):
        ps = piece_spec(spec, a, b, i)
        sub = f"piece{i}"
        for k, v in write_autodesign(ps, pr, out / sub, plots=plots).items():
            paths[f"{sub}/{k}"] = v
        entries.append({"range": [a, b], "designed_on": [ps.jl_min, ps.jl_max],
                        "directory": sub, "met": pr.met, "statement": pr.statement,
                        "synthesis_runs": pr.search.runs})  # fmt: skip
    rec: dict[str, Any] = {
        "format": AUTOSCHEDULE_FORMAT,
        "version": 1,
        "name": spec.name,
        "range": [spec.jl_min, spec.jl_max],
        "hysteresis": HYSTERESIS,
        "selection": "the piece whose range holds Jl; inside an overlap keep the current piece",
        "met": r.met,
        "statement": r.statement,
        "synthesis_runs": r.runs,
        "single_controller": {"met": r.single.met, "statement": r.single.statement},
        "pieces": entries,
    }
    name = "autoschedule.json"
    paths.update(atomic_write_files(out, {name: _json(rec)}))
    frozen = frozen_schedule_check(spec, out)
    rec["frozen_check"] = frozen
    rec["met"] = bool(r.met and frozen["stable"])
    if r.met and not frozen["stable"]:
        rec["statement"] = f"{r.statement}; but the frozen check FAILED: {frozen['unstable'][:3]}"
    paths.update(atomic_write_files(out, {name: _json(rec)}))
    return paths


def autoschedule_controller_file(path: str | Path, Jl: float, *, field: str = "path") -> Any:
    """The controllers an ``autoschedule.json`` runs at ``Jl``, as a ``controller.json``.

    The piece whose range holds ``Jl`` is selected (in an overlap, the lower
    piece: a scheduler coming from below keeps it); its ``controller.json`` is
    read and its plant record set to ``Jl``, so that ``simulate``, ``export``
    and ``analyze`` read it like a design (``flexjoint schedule evaluate``).

    Parameters
    ----------
    path : str or Path
        The ``autoschedule.json``.
    Jl : float
        Link inertia [kg m^2] inside the schedule's range.
    field : str
        Name of the file in error messages.

    Returns
    -------
    ControllerFile

    Raises
    ------
    InputError
        Not an autoschedule file, a malformed piece list, or ``Jl`` outside the range.

    Examples
    --------
    >>> autoschedule_controller_file("missing.json", 500.0)
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: path: cannot read 'missing.json' (No such file or directory)
    """
    src = Path(path)
    try:
        rec = json.loads(src.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(field, f"cannot read {str(src)!r} ({exc.strerror})") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(field, f"not a JSON file ({exc})") from None
    if not isinstance(rec, dict) or rec.get("format") != AUTOSCHEDULE_FORMAT:
        raise InputError(f"{field}.format", f"must be {AUTOSCHEDULE_FORMAT!r}")
    if rec.get("version") != 1:
        raise InputError(f"{field}.version", f"must be 1, got {rec.get('version')!r}")
    pieces = rec.get("pieces")
    if not isinstance(pieces, list) or not pieces:
        raise InputError(f"{field}.pieces", "must be a non-empty list")
    jl = float(Jl)
    spans = []
    for i, pc in enumerate(pieces):
        try:
            lo, hi = (float(x) for x in pc["range"])
            directory = str(pc["directory"])
        except (KeyError, TypeError, ValueError):
            raise InputError(f"{field}.pieces[{i}]", "needs range [lo, hi] and directory") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi):
            raise InputError(
                f"{field}.pieces[{i}].range", f"must be 0 < lo <= hi, got {pc['range']}"
            )
        spans.append((lo, hi, directory))
    lo_all, hi_all = min(sp[0] for sp in spans), max(sp[1] for sp in spans)
    if not math.isfinite(jl) or not lo_all <= jl <= hi_all:
        raise InputError(
            "--jl", f"must lie in the schedule's range [{lo_all:.6g}, {hi_all:.6g}], got {Jl!r}"
        )
    i, (_, _, directory) = next((i, sp) for i, sp in enumerate(spans) if sp[0] <= jl <= sp[1])
    cf = read_controller_file(src.parent / directory / "controller.json",
                              field=f"{field}.pieces[{i}]")  # fmt: skip
    values = dict(cf.plant.parameters) if cf.plant is not None else {}
    values["Jl"] = jl
    plant = dc_replace(cf.plant, parameters=values) if cf.plant is not None else None
    conv = dict(cf.conventions)
    conv["schedule"] = (
        f"piece {i} ({directory}) of {rec.get('name') or 'an autoschedule'} "
        f"at Jl = {jl:.12g} kg m^2"
    )
    return dc_replace(cf, name=f"{cf.name}@Jl={jl:.6g}", conventions=conv, plant=plant, path=None)


def _json(rec: dict[str, Any]) -> bytes:
    return (json.dumps(json_ready(rec), indent=2, allow_nan=False) + "\n").encode()
