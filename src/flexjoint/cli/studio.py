"""The ``flexjoint studio`` subcommand (thin: the app is :mod:`flexjoint.studio.app`)."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the subcommand on ``subparsers`` and return its parser."""
    d = subparsers.add_parser(
        "studio",
        help="interactive H-infinity designer in the browser (needs flexjoint[studio])",
        description="Serve the flexjoint studio, a local web app (Panel/Bokeh) to shape the "
        "weights of both loops and watch the controller, its verification, time responses "
        "and robustness envelope update live; starts from CONFIG.toml (a design config, "
        "e.g. one the studio downloaded) or the studio's default. Needs the optional extra "
        "flexjoint[studio].",
    )
    d.add_argument("config", nargs="?", type=Path, help="TOML design config to start from")
    d.add_argument("--port", type=int, default=5006, help="TCP port (default: %(default)s)")
    d.add_argument("--address", default=None, help="address to listen on (default: localhost)")
    d.add_argument("--no-browser", action="store_true", help="do not open a browser")
    d.set_defaults(func=run)
    return d


def run(args: argparse.Namespace) -> int:
    """Run ``flexjoint studio``: read the config, serve until interrupted.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of the subcommand.

    Returns
    -------
    int
        The exit status (bad input raises; :func:`flexjoint.cli.main` maps it to 2).
    """
    from ..errors import InputError
    from ..studio.state import default_state, design_config, state_from_toml

    if not 0 <= args.port <= 65535:
        raise InputError("--port", f"must be in [0, 65535], got {args.port}")
    if args.config is None:
        state = default_state()
    else:
        try:
            text = args.config.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise InputError("config", f"file not found: {args.config}") from None
        state = state_from_toml(text)
    design_config(state)  # bad input fails now, with the field named
    try:
        from ..studio.app import serve
    except ImportError as exc:
        raise InputError(
            "studio", f"needs the optional extra: pip install 'flexjoint[studio]' ({exc})"
        ) from None
    print(f"flexjoint studio on http://localhost:{args.port}/ (Ctrl-C stops it)", flush=True)
    serve(state, port=args.port, show=not args.no_browser, address=args.address)
    return 0
