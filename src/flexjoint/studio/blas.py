"""One BLAS thread for the studio's velocity stage, and a lock that keeps it to that stage.

The velocity loop's synthesis makes about a hundred LAPACK calls on matrices of
a few rows (``scipy.linalg.solve`` of the Riccati equations' ``R``, the Schur
forms of the Hamiltonians). With two OpenBLAS threads each such call wakes the
second thread (``getrs`` of a 3 x 3 system takes ~0.2 ms instead of ~2 us), and
on a loaded machine waits for it: the velocity stage costs about twice the CPU
time and wall time it costs on one thread. On these small matrices OpenBLAS
computes the same bits on one thread as on two (the matrices are below its
threading thresholds; ``tests/test_studio_blas.py`` checks the velocity design
bit for bit), so the studio runs its velocity stage on one thread. The position
stage is not limited: its larger matrices are split between the threads and
its controller moves at round-off (about 1e-7 relative) with the thread count,
and the studio must compute what ``flexjoint design`` computes.

The limit is process-wide (OpenBLAS has one thread count), so every other
computation of a studio process (exports, the report) takes :data:`LOCK` while
it runs; the velocity stage runs with the default thread count when the lock is
taken (the same numbers, only slower).
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

__all__ = ["LOCK", "one_thread", "with_default_threads"]

#: Held while the thread count is limited, and by every other computation of the process.
LOCK = threading.Lock()
_HELD = threading.local()  # how deep this thread is in with_default_threads
_CONTROLLER: list[Any] = []  # the threadpoolctl controller, made once (or None without it)

T = TypeVar("T")


def _controller() -> Any:
    if not _CONTROLLER:
        try:
            import scipy.linalg  # noqa: F401 - its OpenBLAS loaded before the controller looks
            from threadpoolctl import ThreadpoolController

            _CONTROLLER.append(ThreadpoolController())
        except ImportError:  # pragma: no cover - threadpoolctl comes with the studio extra
            _CONTROLLER.append(None)
    return _CONTROLLER[0]


@contextlib.contextmanager
def one_thread() -> Iterator[bool]:
    """Run the block with one BLAS thread if no other computation holds :data:`LOCK`.

    Yields whether the limit is in force (``False``: the lock was taken, or
    threadpoolctl is missing; the block then runs with the default thread count).

    Parameters
    ----------
    None

    Examples
    --------
    >>> import numpy as np
    >>> with one_thread() as limited:
    ...     x = np.linalg.solve(np.eye(3), np.ones(3))
    >>> x.tolist(), limited in (True, False)
    ([1.0, 1.0, 1.0], True)
    """
    ctl = _controller()
    if ctl is None or not LOCK.acquire(blocking=False):
        yield False
        return
    try:
        with ctl.limit(limits=1, user_api="blas"):
            yield True
    finally:
        LOCK.release()


def with_default_threads(fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
    """Call ``fn(*args, **kwargs)`` with the default BLAS thread count (waits for a
    running velocity stage, a fraction of a second).

    Parameters
    ----------
    fn : callable
        The computation (an export, the report).
    *args, **kwargs
        Its arguments.

    Returns
    -------
    object
        What ``fn`` returns.

    Examples
    --------
    >>> with_default_threads(sum, [1, 2, 3])
    6
    """
    depth = getattr(_HELD, "depth", 0)
    if depth:  # nested: this thread holds the lock already
        return fn(*args, **kwargs)
    with LOCK:
        _HELD.depth = 1
        try:
            return fn(*args, **kwargs)
        finally:
            _HELD.depth = 0
