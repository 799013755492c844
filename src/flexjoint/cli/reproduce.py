"""The ``flexjoint reproduce`` subcommand (thin: the job is :func:`flexjoint.reproduce`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from .progress import Progress

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the subcommand on ``subparsers`` and return its parser."""
    r = subparsers.add_parser(
        "reproduce",
        help="re-run the source study's chapters 2-6 claim by claim",
        description="Recompute the study's plants, specs, weights, syntheses and closed "
        "loops from physics and write claims.json and report.html. Exit status: 0 when every "
        "claim is reproduced, explained, informational, or differs with a known cause; 1 when "
        "a differing claim has no known cause (they are listed).",
    )
    r.add_argument("--out", type=Path, default=Path("flexjoint-reproduce"), help="output directory")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress messages")
    r.set_defaults(func=run)
    return r


def run(args: argparse.Namespace) -> int:
    """Run ``flexjoint reproduce``: the study's chapters claim by claim.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of the subcommand.

    Returns
    -------
    int
        0 when no differing claim lacks a cause, 1 when some do (bad input
        raises; :func:`flexjoint.cli.main` maps it to 2).
    """
    from ..fileio import check_output_dir
    from ..study.claims import unexplained
    from ..study.reproduce import reproduce

    check_output_dir(args.out)  # before the chapters run
    say = Progress(args.quiet)
    r = reproduce(args.out, progress=say)
    counts = ", ".join(f"{n} {k}" for k, n in r.summary.items())
    print(f"{len(r.claims)} claims: {counts}; wrote {args.out}/claims.json and report.html")
    bad = unexplained(r.claims)
    if bad:
        names = ", ".join(f"({c.eq}) {c.quantity}" for c in bad[:10])
        more = f" and {len(bad) - 10} more" if len(bad) > 10 else ""
        print(f"{len(bad)} differing claim(s) without a known cause: {names}{more}")
        return 1
    return 0
