"""One BLAS thread while the benchmark simulates.

The simulation does many small matrix operations (16 x 16 matrix
exponentials, 8 x 8 eigenproblems, products of a few hundred rows). The
OpenBLAS libraries bundled with numpy and scipy start worker threads for some
of them; on a busy machine the hand-off to those threads costs milliseconds
per call (``scipy.linalg.expm`` of a 16 x 16 matrix: 6-8 ms instead of 30 us
measured on the project's 2-core machine under load) and the idle threads
spin on the other core. :func:`single_blas_thread` sets both libraries to one
thread and restores the previous setting afterwards, best effort: if the
libraries are not the bundled OpenBLAS builds it does nothing.
"""

from __future__ import annotations

import ctypes
import glob
import os
import threading
import types
from collections.abc import Iterator
from contextlib import contextmanager
from functools import lru_cache

import numpy as np

__all__ = ["set_blas_threads", "single_blas_thread"]

_lock = threading.Lock()
# process-wide nesting count and saved thread counts (run-time state: an object,
# not a module-level container, so the Dask code fingerprint does not see it)
_state = types.SimpleNamespace(depth=0, saved=[])

# (file pattern next to the numpy package, (get, set) symbol names)
_LIBS = (
    (
        "numpy.libs/*openblas*",
        ("scipy_openblas_get_num_threads64_", "scipy_openblas_set_num_threads64_"),
    ),
    ("scipy.libs/*openblas*", ("scipy_openblas_get_num_threads", "scipy_openblas_set_num_threads")),
    ("numpy.libs/*openblas*", ("openblas_get_num_threads", "openblas_set_num_threads")),
    ("scipy.libs/*openblas*", ("openblas_get_num_threads", "openblas_set_num_threads")),
)


@lru_cache(maxsize=1)
def _controls() -> tuple:
    """``(get, set)`` function pairs of the OpenBLAS libraries found."""
    site = os.path.dirname(os.path.dirname(np.__file__))
    found, seen = [], set()
    for pattern, (get_name, set_name) in _LIBS:
        for path in sorted(glob.glob(os.path.join(site, pattern))):
            if path in seen:
                continue
            try:
                lib = ctypes.CDLL(path)
            except OSError:
                continue
            get_fn, set_fn = getattr(lib, get_name, None), getattr(lib, set_name, None)
            if get_fn is not None and set_fn is not None:
                get_fn.restype = ctypes.c_int
                found.append((get_fn, set_fn))
                seen.add(path)
    return tuple(found)


def set_blas_threads(n: int) -> None:
    """Set every bundled OpenBLAS to ``n`` threads (no-op if none is found)."""
    for _, set_fn in _controls():
        set_fn(int(n))


@contextmanager
def single_blas_thread() -> Iterator[None]:
    """Run the body with one BLAS thread, then restore the previous counts.

    Safe to use from several threads at once and nested: the process-wide
    setting is saved by the first entry and restored by the last exit.

    Examples
    --------
    >>> with single_blas_thread():
    ...     x = np.ones((2, 2)) @ np.ones((2, 2))
    >>> x.tolist()
    [[2.0, 2.0], [2.0, 2.0]]
    """
    ctl = _controls()
    with _lock:  # the setting is process-wide: nest by counting, restore once
        if _state.depth == 0:
            _state.saved = [get_fn() for get_fn, _ in ctl]
            for _, set_fn in ctl:
                set_fn(1)
        _state.depth += 1
    try:
        yield
    finally:
        with _lock:
            _state.depth -= 1
            if _state.depth == 0:
                for (_, set_fn), n in zip(ctl, _state.saved, strict=True):
                    set_fn(n)
