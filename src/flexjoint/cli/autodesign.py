"""The ``flexjoint autodesign`` subcommand (thin: the job is :mod:`flexjoint.autodesign.job`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from .progress import Progress

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the subcommand on ``subparsers`` and return its parser."""
    d = subparsers.add_parser(
        "autodesign",
        help="design a nested controller from specs and the operating range (no weights)",
        description="Search weight shapes and gains until the specs hold over the inertia "
        "range and the uncertainty box (default: the built-in problem, see `flexjoint config "
        "--autodesign`); write controller.json, metrics.json, report.html, autodesign.json, "
        "autodesign.md and the report's figures autodesign_*.svg. Exit status: 0 every spec "
        "met, 1 infeasible (the closest result is written and the binding spec named), 2 bad "
        "input.",
    )
    d.add_argument("config", nargs="?", type=Path, help="TOML autodesign config")
    d.add_argument("--out", type=Path, default=Path("flexjoint-auto"), help="output directory")
    d.add_argument("--seed", type=int, default=0, help="seed of the search (default 0)")
    d.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="TABLE.KEY=VALUE",
        help="override a config field (repeatable), e.g. position.requirements.rise_time_max=0.3",
    )
    d.add_argument("--figures", action="store_true", help="also render the design figures (slower)")
    d.add_argument(
        "--schedule",
        action="store_true",
        help="if one controller cannot meet the specs over the range but they hold at each end "
        "alone, split the range and design one controller per piece (autoschedule.json, "
        "piece<i>/controller.json)",
    )
    d.add_argument(
        "--robot-benchmark",
        action="store_true",
        help="design for the four-mass robot-axis benchmark from its requirements instead "
        "(no config; writes benchmark_controller.json, read by `flexjoint benchmark`)",
    )
    d.add_argument(
        "--polish",
        type=int,
        default=0,
        metavar="N",
        help="--robot-benchmark: N more runs after the first design meeting every requirement, "
        "each kept only if the benchmark total drops (default 0)",
    )
    d.add_argument(
        "--no-plots",
        action="store_true",
        help="skip the autodesign report's figures (autodesign_*.svg; about 3 s)",
    )
    d.add_argument("-q", "--quiet", action="store_true", help="no progress messages")
    d.set_defaults(func=run)
    return d


def run(args: argparse.Namespace) -> int:
    """Run ``flexjoint autodesign``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of the subcommand.

    Returns
    -------
    int
        0 every spec met, 1 not met.
    """
    from ..autodesign.job import autodesign, write_autodesign
    from ..autodesign.spec import load_autodesign
    from ..fileio import prepare_output_dir

    say = Progress(args.quiet)
    prepare_output_dir(args.out)
    if getattr(args, "robot_benchmark", False):
        return _run_benchmark(args, say)
    if args.polish:
        from ..errors import InputError

        raise InputError("--polish", "only applies to --robot-benchmark")
    spec = load_autodesign(args.config, args.set)
    r = autodesign(spec, seed=args.seed, progress=say)
    if getattr(args, "schedule", False) and not r.met:
        return _run_scheduled(args, spec, r, say)
    paths = write_autodesign(spec, r, args.out, figures=args.figures, plots=not args.no_plots)
    for k, (v, where) in r.worst.items():
        print(f"{k:22s} worst {v:.4g} (limit {spec.limits()[k]:.4g}) at {where}")
    cpu = r.search.extra.get("cpu_seconds", float("nan"))
    print(
        f"{r.statement}; {r.search.runs} synthesis runs, search {r.search.seconds:.1f} s wall, "
        f"{cpu:.1f} s CPU"
    )
    print(f"wrote {', '.join(sorted(paths))}")
    return 0 if r.met else 1


def _run_scheduled(args: argparse.Namespace, spec, single, say) -> int:
    """``--schedule`` after a single design that misses a spec."""
    from ..autodesign.scheduled import autodesign_scheduled, write_scheduled

    sr = autodesign_scheduled(spec, seed=args.seed, progress=say, single=single)
    paths = write_scheduled(spec, sr, args.out, plots=not args.no_plots)
    for (a, b), pr in sr.pieces:
        print(f"piece [{a:.6g}, {b:.6g}] kg m^2: {pr.statement}")
    print(f"{sr.statement}; {sr.runs} synthesis runs")
    print(f"wrote {', '.join(sorted(paths))}")
    met = sr.met
    if sr.pieces:
        import json

        met = json.loads((args.out / "autoschedule.json").read_text(encoding="utf-8"))["met"]
    return 0 if met else 1


def _run_benchmark(args: argparse.Namespace, say) -> int:
    """``--robot-benchmark``: the four-mass benchmark's requirements as the specs."""
    from ..autodesign.benchmark_case import (
        autodesign_benchmark,
        benchmark_specs,
        write_benchmark_autodesign,
    )
    from ..errors import InputError

    if args.config is not None or args.set or args.schedule:
        raise InputError("--robot-benchmark", "takes no CONFIG, --set or --schedule")
    if not 0 <= args.polish <= 100:
        raise InputError("--polish", f"must be an integer in [0, 100], got {args.polish}")
    runs = max(12, 1 + args.polish)
    r = autodesign_benchmark(benchmark_specs(max_runs=runs), seed=args.seed, progress=say,
                             polish_runs=args.polish)  # fmt: skip
    paths = write_benchmark_autodesign(r, args.out)
    print(f"{r.statement}; {r.runs} synthesis runs, {r.seconds:.1f} s wall")
    print(f"wrote {', '.join(sorted(paths))}")
    return 0 if r.met else 1
