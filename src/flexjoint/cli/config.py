"""The ``flexjoint config`` subcommand: print the built-in default design config."""

from __future__ import annotations

import argparse
import sys

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the subcommand on ``subparsers`` and return its parser."""
    c = subparsers.add_parser(
        "config",
        help="print the built-in default design config (TOML)",
        description="Print the built-in default design config, a template.",
    )
    c.add_argument(
        "--autodesign", action="store_true", help="print the default autodesign config instead"
    )
    c.set_defaults(func=run)
    return c


def run(args: argparse.Namespace) -> int:
    """Run ``flexjoint config``: print the built-in default design config.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``--autodesign``: the autodesign default).

    Returns
    -------
    int
        Always 0.
    """
    if getattr(args, "autodesign", False):
        from ..autodesign.spec import DEFAULT_AUTODESIGN_TOML

        sys.stdout.write(DEFAULT_AUTODESIGN_TOML)
        return 0
    from ..design.config import default_config_text

    sys.stdout.write(default_config_text())
    return 0
