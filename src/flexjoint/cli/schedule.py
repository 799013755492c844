"""The ``flexjoint schedule`` subcommand (thin: the job is ``flexjoint.schedule.job``).

    flexjoint schedule [CONFIG.toml] [--out DIR]
    flexjoint schedule evaluate SCHEDULE.json --jl VALUE [--out DIR]

The first designs the nested loop on an inertia grid, schedules it over the
operating range, verifies it between the grid points (frozen inertias, the
uncertainty box), certifies it for a moving inertia and writes
``schedule.json``, ``frozen_check.csv``, figures and ``report.html``. The second
writes the controllers frozen at one inertia as a ``controller.json`` in the
design job's format (read by ``simulate``, ``export`` and ``analyze``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError
from .progress import Progress

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the subcommand on ``subparsers`` and return its parser."""
    s = subparsers.add_parser(
        "schedule",
        help="controllers that follow the link inertia, verified and certified",
        description="Design nested controllers on a grid of link inertias, schedule them over "
        "the operating range (the study's standard form (6.6)), check them at frozen inertias "
        "between the grid points and over the uncertainty box, certify them for a moving "
        "inertia, and write schedule.json, frozen_check.csv, figures and report.html. "
        "`flexjoint schedule evaluate SCHEDULE.json --jl VALUE` writes the controllers frozen at "
        "one inertia as a controller.json (also the piece in use of an autoschedule.json of "
        "`flexjoint autodesign --schedule`). Exit status: 0 every check met, 1 a check missed, "
        "2 bad input, 3 internal error.",
    )
    s.add_argument(
        "items",
        nargs="*",
        metavar="[CONFIG.toml] | evaluate SCHEDULE.json",
        help="a design config with an optional [schedule] table, or `evaluate SCHEDULE.json`",
    )
    s.add_argument("--jl", type=float, default=None, help="link inertia [kg m^2] (evaluate)")
    s.add_argument("--out", type=Path, default=None, help="output directory")
    s.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="TABLE.KEY=VALUE",
        help="override a config field (repeatable; VALUE in TOML syntax), validated like the "
        "file, e.g. schedule.box_jl_points=3",
    )
    s.add_argument("--no-figures", action="store_true", help="skip figures and the report")
    s.add_argument("-q", "--quiet", action="store_true", help="no progress messages")
    s.set_defaults(func=run)
    return s


def _is_autoschedule(path: str) -> bool:
    """An ``autoschedule.json`` (``autodesign --schedule``), not a ``schedule.json``."""
    import json

    try:
        head = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False  # the schedule reader reports it
    return isinstance(head, dict) and head.get("format") == "flexjoint.autoschedule"


def _evaluate(args: argparse.Namespace) -> int:
    from ..controller_file import write_controller_file
    from ..fileio import check_output_dir
    from ..schedule.file import frozen_controller_file, read_schedule_file

    if len(args.items) != 2:
        raise InputError(
            "SCHEDULE.json", "usage: flexjoint schedule evaluate SCHEDULE.json --jl VALUE"
        )
    if args.set:
        raise InputError("--set", "not with `flexjoint schedule evaluate`")
    if args.jl is None:
        raise InputError("--jl", "missing: the link inertia [kg m^2] to evaluate at")
    out = args.out if args.out is not None else Path("flexjoint-schedule-evaluate")
    check_output_dir(out, field="--out")
    if _is_autoschedule(args.items[1]):
        from ..autodesign.scheduled import autoschedule_controller_file

        cf = autoschedule_controller_file(args.items[1], args.jl, field="SCHEDULE.json")
    else:
        sf = read_schedule_file(args.items[1], field="SCHEDULE.json")
        cf = frozen_controller_file(sf, args.jl)
    path = write_controller_file(cf, out / "controller.json")
    print(f"controllers frozen at Jl = {args.jl:g} kg m^2; wrote {path}")
    return 0


def run(args: argparse.Namespace) -> int:
    """Run ``flexjoint schedule`` (or ``flexjoint schedule evaluate``).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of the subcommand.

    Returns
    -------
    int
        0 when every check is met, 1 when one is missed.
    """
    if args.items[:1] == ["evaluate"]:
        return _evaluate(args)
    if len(args.items) > 1:
        raise InputError("CONFIG.toml", f"one config file at most, got {args.items}")
    if args.jl is not None:
        raise InputError("--jl", "only with `flexjoint schedule evaluate`")
    from ..fileio import check_output_dir
    from ..schedule.config import load_schedule_config
    from ..schedule.job import run_schedule
    from ..schedule.output import write_schedule

    say = Progress(args.quiet)
    out = args.out if args.out is not None else Path("flexjoint-schedule")
    check_output_dir(out, field="--out")  # nothing is created until the results are written
    cfg = load_schedule_config(args.items[0] if args.items else None, args.set)
    if not args.items:
        say("no config given: the built-in default (COMAU axis 1 over its inertia range)")
    r = run_schedule(cfg, progress=say)
    paths = write_schedule(r, out, figures=not args.no_figures)
    for line in r.summary():
        print(line)
    verdict = "every check met" if r.passed else "a check MISSED"
    print(f"{verdict}; wrote {', '.join(sorted(paths))}")
    return 0 if r.passed else 1
