"""The ``flexjoint`` parser and entry point; each subcommand lives in its own module.

    flexjoint design [CONFIG.toml] [--out DIR]
    flexjoint reproduce [--out DIR]
    flexjoint export CONTROLLER.json --fs HZ --format json|c [--loop ...] [--method tustin|zoh]
    flexjoint benchmark [CONTROLLER.json | --pid] [--out DIR]
    flexjoint analyze CONFIG.toml [--samples N] [--out DIR]
    flexjoint simulate [CONFIG.toml] [--controller controller.json] [--out DIR] [--mode ...]
    flexjoint studio [CONFIG.toml] [--port N]   (interactive designer, flexjoint[studio])
    flexjoint autodesign [CONFIG.toml] [--out DIR] [--seed N]
    flexjoint config [--autodesign]  (print the built-in default config)

Exit status: 0 success; 1 the design ran but missed a requirement (outputs are
written and say which); 2 bad input or an infeasible design, printed as one
line ``error: <field>: <message>`` (a bad option too, and a run too large
for the machine's memory); 3 an internal error (one line; set
``FLEXJOINT_DEBUG=1`` for the traceback). What each kind of bad input gets is
listed in docs/errors.md.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from ..errors import FlexjointError

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line, like every other error."""

    def error(self, message: str) -> None:  # type: ignore[override]
        """Print ``error: <command>: <message> (see <command> --help)`` and exit 2."""
        print(f"error: {self.prog}: {message} (see `{self.prog} --help`)", file=sys.stderr)
        sys.exit(2)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for documentation and tests)."""
    p = _Parser(
        prog="flexjoint",
        description="Robust H-infinity control of flexible robot joints.",
    )
    p.add_argument("--version", action="version", version=f"flexjoint {_version()}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    from . import (
        analyze,
        autodesign,
        benchmark,
        config,
        design,
        export,
        reproduce,
        schedule,
        simulate,
        studio,
    )

    design.add_parser(sub)
    reproduce.add_parser(sub)
    config.add_parser(sub)
    export.add_parser(sub)
    benchmark.add_parser(sub)
    analyze.add_parser(sub)
    simulate.add_parser(sub)
    schedule.add_parser(sub)
    studio.add_parser(sub)
    autodesign.add_parser(sub)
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
    except MemoryError:
        # a request too large for this machine (each size option is bounded, but
        # the bounds cannot know the free memory): one line, exit 2
        print(
            f"error: {args.command}: ran out of memory; reduce the size of the run "
            "(--samples, --chunk, grid or check points)",
            file=sys.stderr,
        )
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
