"""One progress printer for every subcommand: ``[ t s] message`` lines on stderr."""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


class Progress:
    """Prints ``[ t s] message`` lines to stderr (a progress indication).

    Parameters
    ----------
    quiet : bool
        Print nothing when true.

    Examples
    --------
    >>> say = Progress(quiet=True)
    >>> say("synthesis")  # prints nothing when quiet
    """

    def __init__(self, quiet: bool) -> None:
        self.quiet = quiet
        self.t0 = time.perf_counter()

    def __call__(self, msg: str) -> None:
        if not self.quiet:
            print(f"[{time.perf_counter() - self.t0:6.1f} s] {msg}", file=sys.stderr, flush=True)
