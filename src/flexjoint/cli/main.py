"""Command line: a thin layer over the public API (no math here).

    flexjoint design [CONFIG.toml] [--out DIR]
    flexjoint reproduce [--out DIR]
    flexjoint export CONTROLLER.json --fs HZ --format json|c [--loop ...] [--method tustin|zoh]
    flexjoint benchmark [CONTROLLER.json | --pid] [--out DIR]
    flexjoint analyze CONFIG.toml [--samples N] [--out DIR]
    flexjoint simulate [CONFIG.toml] [--controller controller.json] [--out DIR] [--mode ...]
    flexjoint config            (print the built-in default config)

Exit status: 0 success; 1 the design ran but missed a requirement (outputs are
written and say which); 2 bad input or an infeasible design, printed as one
line ``error: <field>: <message>``; 3 an internal error (one line; set
``FLEXJOINT_DEBUG=1`` for the traceback).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from ..errors import FlexjointError

__all__ = ["main"]


class _Progress:
    """Prints ``[ t s] message`` lines to stderr (a progress indication)."""

    def __init__(self, quiet: bool) -> None:
        self.quiet = quiet
        self.t0 = time.perf_counter()

    def __call__(self, msg: str) -> None:
        if not self.quiet:
            print(f"[{time.perf_counter() - self.t0:6.1f} s] {msg}", file=sys.stderr, flush=True)


def _design(args: argparse.Namespace) -> int:
    from ..design.config import default_config, load_config
    from ..design.job import design_nested
    from ..design.output import write_design
    from ..fileio import prepare_output_dir

    say = _Progress(args.quiet)
    prepare_output_dir(args.out)  # fail now, not after the design
    if args.config is None:
        say("no config given: the built-in default (COMAU axis 1, chapter-4 nested design)")
        cfg = default_config()
    else:
        cfg = load_config(args.config)
    say(f"Kt = {cfg.blocks.Kt:g}: {cfg.blocks.Kt_note}")
    d = design_nested(cfg, progress=say)
    say(f"writing results to {args.out}")
    paths = write_design(d, args.out, figures=not args.no_figures)
    for ld in (d.velocity, d.position):
        m = ld.metrics
        print(
            f"{ld.name:9s} loop: gamma = {ld.synthesis.gamma:.5g}, Kc = {ld.kc:.4g}, "
            f"overshoot = {100 * m.overshoot:.3f} %, rise time (10-90 %) = {m.rise_time:.4g} s, "
            f"settling (5 %) = {m.settling_time:.4g} s, PM = {ld.margins.phase_margin:.1f} deg"
        )
    missed = [
        f"{ld.name} {name} = {r['value']:.4g} > {r['limit']:.4g}"
        for ld in (d.velocity, d.position)
        for name, r in ld.requirements.items()
        if not r["passed"]
    ]
    verdict = (
        "met" if d.passed else "MISSED (" + "; ".join(missed or ["nested loop unstable"]) + ")"
    )
    print(f"requirements {verdict}; wrote {', '.join(sorted(paths))}")
    return 0 if d.passed else 1


def _reproduce(args: argparse.Namespace) -> int:
    from ..study.reproduce import reproduce

    say = _Progress(args.quiet)
    r = reproduce(args.out, progress=say)
    counts = ", ".join(f"{n} {k}" for k, n in r.summary.items())
    print(f"{len(r.claims)} claims: {counts}; wrote {args.out}/claims.json and report.html")
    return 0


def _config(_args: argparse.Namespace) -> int:
    from ..design.config import default_config_text

    sys.stdout.write(default_config_text())
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for documentation and tests)."""
    p = argparse.ArgumentParser(
        prog="flexjoint",
        description="Robust H-infinity control of flexible robot joints.",
    )
    p.add_argument("--version", action="version", version=f"flexjoint {_version()}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    d = sub.add_parser(
        "design",
        help="design a verified nested velocity/position controller",
        description="Design a nested velocity/position H-infinity controller from a TOML "
        "config (default: the built-in COMAU axis-1 design of the study's chapter 4) and "
        "write controller.json, metrics.json, figures and report.html. Exit status: 0 met, "
        "1 a requirement missed, 2 bad input or infeasible design, 3 internal error.",
    )
    d.add_argument(
        "config", nargs="?", type=Path, help="TOML design config (see `flexjoint config`)"
    )
    d.add_argument(
        "--out",
        type=Path,
        default=Path("flexjoint-out"),
        help="output directory (default: %(default)s)",
    )
    d.add_argument("--no-figures", action="store_true", help="skip figures (faster)")
    d.add_argument("-q", "--quiet", action="store_true", help="no progress messages")
    d.set_defaults(func=_design)
    r = sub.add_parser(
        "reproduce",
        help="re-run the source study's chapters 2-5 claim by claim",
        description="Recompute the study's plants, specs, weights, syntheses and closed "
        "loops from physics and write claims.json and report.html.",
    )
    r.add_argument("--out", type=Path, default=Path("flexjoint-reproduce"), help="output directory")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress messages")
    r.set_defaults(func=_reproduce)
    c = sub.add_parser(
        "config",
        help="print the built-in default design config (TOML)",
        description="Print the built-in default design config, a template.",
    )
    c.set_defaults(func=_config)
    from . import analyze, benchmark, export, simulate

    export.add_parser(sub)
    benchmark.add_parser(sub)
    analyze.add_parser(sub)
    simulate.add_parser(sub)
    return p


def _version() -> str:
    from .. import __version__

    return __version__


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``flexjoint`` command.

    Examples
    --------
    >>> main(["config"]) == 0  # doctest: +ELLIPSIS
    # Built-in default design...
    True
    """
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except FlexjointError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file that cannot be read or written
        where = getattr(exc, "filename", None) or "file"
        print(f"error: {where}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except Exception as exc:  # noqa: BLE001 - last resort: one line, not a traceback
        print(
            f"error: internal: {type(exc).__name__}: {exc} (please report this with the "
            "config that triggered it; rerun with FLEXJOINT_DEBUG=1 for the traceback)",
            file=sys.stderr,
        )
        if os.environ.get("FLEXJOINT_DEBUG"):
            raise
        return 3
    except KeyboardInterrupt:  # pragma: no cover
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
