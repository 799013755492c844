"""The ``flexjoint analyze`` subcommand: robustness of a nested design over an uncertainty box.

    flexjoint analyze CONFIG.toml [--samples N] [--method M] [--seed S] [--out DIR]
        [--threads T] [--processes P | --workers W | --scheduler ADDRESS]
        [--chunk C] [--no-figures] [-q]

Where the batch engine runs (:func:`flexjoint.robustness.distributed.open_executor`,
the same for the sample sweep and the worst-case search; the results are
identical whichever way): in-process (default; ``--threads T`` threads), a
pool of ``--processes P`` worker processes, a Dask ``LocalCluster`` of
``--workers W`` worker processes started for the run, or an existing Dask
cluster ``--scheduler tcp://host:port`` (its workers need the same flexjoint,
numpy, scipy and python-control). Dask is optional: ``pip install "flexjoint[dask]"``.

The job itself is :func:`flexjoint.robustness.analyze.analyze`; this module is
the command line (options, progress, printing, exit status).

``CONFIG.toml`` is a design config (:func:`flexjoint.design.config.parse_config`, see
``flexjoint config``) plus an ``[uncertainty]`` table
(:mod:`flexjoint.robustness.config`; without one, as in the ``flexjoint config``
template, the study's Table 5.1 box with the defaults, said in a progress line)::

    [uncertainty]
    method = "lhs"        # "lhs" (default), "random", "corners" or "grid"
    samples = 1000        # lhs / random: number of samples (--samples overrides)
    seed = 0              # lhs / random
    points = 11           # grid: points per parameter (one Table 5.1 row each)
    chunk = 2000          # samples per batch chunk (bounds memory)
    threads = 1
    worst_case = true     # also search the worst overshoot over the box

    [uncertainty.parameters.Kr]      # one table per uncertain parameter:
    rel = 0.10                       #   relative range (± 10 %), or
    # low = 172.0, high = 211.0      #   an absolute range
    # distribution = "normal"        #   "uniform" (default) or truncated "normal"
    # sigma = 5.0                    #   normal only (default: range / 4)

    [uncertainty.controllers]        # optional: fixed controllers instead of a design
    velocity = "4.13"                # a printed equation of the study, or a factored
    position = "4.23"                # transfer function such as "2 (s+1) / (s (s+10))"
    # json = "out/controller.json"   # or the controller.json of `flexjoint design`

Uncertain names: ``Jm, Jl, fm, f, K, Kr, d`` (motor-link parameters) and
``Kt`` (actuator gain). Without ``[uncertainty.controllers]`` the controllers
come from :func:`flexjoint.design.job.design_nested` on the config. Every sample's
nested loop is evaluated by :func:`flexjoint.robustness.batch.evaluate`
(internal stability, exact overshoot / rise time / settling time), its position
loop margins by :func:`flexjoint.robustness.distributed.map_margins` (same chunks),
and checked against ``[position.requirements]``.

Outputs in ``--out``, written as one atomic set
(:func:`flexjoint.robustness.analysis_output.write_analysis`): ``samples.csv``
(one row per sample; a grid: ``samples_<parameter>.csv`` per row),
``summary.json`` (box, controllers, table rows with definitions, worst case,
requirement pass counts), ``table.txt`` and, unless ``--no-figures``,
``nichols.svg`` (open loops ``L_p`` of up to 40 samples), ``histograms.svg``,
``scatter.svg`` (metrics against the uncertain parameters) and ``report.html``. Exit status: 0 when
every sample is stable and meets the requirements, 1 otherwise, 2 on bad input.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..robustness.config import METHODS
from .progress import Progress

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the ``analyze`` subcommand on ``subparsers``.

    Examples
    --------
    >>> p = argparse.ArgumentParser(prog="flexjoint")
    >>> a = add_parser(p.add_subparsers(dest="command"))
    >>> ns = p.parse_args(["analyze", "c.toml", "--samples", "500"])
    >>> ns.samples, ns.method, str(ns.out), ns.workers, ns.scheduler
    (500, None, 'flexjoint-analyze', None, None)
    """
    a = subparsers.add_parser(
        "analyze",
        help="robustness of a nested design over an uncertainty box (batch engine)",
        description="Design (or load) the nested controllers of CONFIG, sample the "
        "[uncertainty] box, evaluate every sample's nested closed loop (stability, exact "
        "step metrics) in batch and write samples.csv, summary.json, table.txt and a "
        "Nichols chart. The batch runs in-process (default), on --processes worker "
        "processes, on a local Dask cluster (--workers) or on an existing one "
        "(--scheduler); the results are identical whichever way.",
    )
    a.add_argument(
        "config",
        type=Path,
        metavar="CONFIG.toml",
        help="design config + [uncertainty] (default box: the study's Table 5.1)",
    )
    a.add_argument("--samples", type=int, default=None, help="number of samples (lhs / random)")
    a.add_argument("--method", choices=METHODS, default=None, help="sampling method")
    a.add_argument("--seed", type=int, default=None, help="random seed")
    a.add_argument("--threads", type=int, default=None, help="worker threads (in-process)")
    where = a.add_mutually_exclusive_group()
    where.add_argument(
        "--processes", type=int, default=None, metavar="P", help="a pool of P worker processes"
    )
    where.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="W",
        help="run on a local Dask cluster of W worker processes (needs flexjoint[dask])",
    )
    where.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run on the existing Dask cluster at ADDRESS, e.g. tcp://host:8786",
    )
    a.add_argument("--chunk", type=int, default=None, help="samples per batch chunk")
    a.add_argument("--out", type=Path, default=Path("flexjoint-analyze"), help="output directory")
    a.add_argument("--no-figures", action="store_true", help="skip the Nichols chart")
    a.add_argument("-q", "--quiet", action="store_true", help="no progress messages")
    a.set_defaults(func=run)
    return a


def run(args: argparse.Namespace) -> int:
    """Run ``flexjoint analyze``; returns the exit status (0 / 1; bad input raises).

    The job is :func:`flexjoint.robustness.analyze.analyze`; this layer maps the
    options, prints progress (unless ``-q``), the table and the verdict line.
    """
    from ..fileio import check_output_dir
    from ..robustness.analyze import analyze
    from ..study.printed import printed_tf

    check_output_dir(args.out)  # before the design and the samples
    say = Progress(args.quiet)
    r = analyze(
        args.config,
        samples=args.samples,
        method=args.method,
        seed=args.seed,
        chunk=args.chunk,
        threads=args.threads,
        processes=getattr(args, "processes", None),
        workers=getattr(args, "workers", None),
        scheduler=getattr(args, "scheduler", None),
        out_dir=args.out,
        figures=not args.no_figures,
        progress=say,
        field_prefix="--",
        lookup=printed_tf,
    )
    print(r.table)
    total = r.n_samples
    print(
        f"{r.n_stable}/{total} samples stable, {r.n_passed}/{total} meet the position "
        f"requirements ({r.requirements}); evaluated {r.executor}; wrote {args.out}/"
    )
    return 0 if r.passed else 1
