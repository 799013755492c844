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
    c.set_defaults(func=run)
    return c


def run(_args: argparse.Namespace) -> int:
    """Run ``flexjoint config``: print the built-in default design config.

    Parameters
    ----------
    _args : argparse.Namespace
        The parsed command line (unused).

    Returns
    -------
    int
        Always 0.
    """
    from ..design.config import default_config_text

    sys.stdout.write(default_config_text())
    return 0
