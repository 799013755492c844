"""Where the batch engine runs: in-process, a process pool or a Dask cluster.

:func:`open_executor` is a context manager that yields an :class:`Execution`
whose ``executor`` goes straight into the ``executor=`` argument of
:func:`flexjoint.robustness.batch.evaluate` (``None``: evaluate's own serial
loop). The ways to run, in order of precedence:

* ``scheduler="tcp://host:port"`` — an existing Dask cluster
  (``distributed.Client(address)``; connecting gives up after ``timeout``
  seconds, and so does waiting for the first worker). The cluster is *not*
  closed on exit, only the client;
* ``workers=N`` — a Dask ``LocalCluster`` of ``N`` worker processes with one
  thread each, started here and closed on exit (also on error);
* ``processes=N`` — one ``concurrent.futures.ProcessPoolExecutor`` reused by
  every evaluate call of the run (evaluate's own ``processes=`` starts a pool
  per call);
* ``threads=N`` — one ``ThreadPoolExecutor``;
* nothing — in-process and serial (the default; Dask is not imported).

Dask is an optional dependency (``pip install "flexjoint[dask]"``), imported
only when ``workers`` or ``scheduler`` is given. Chunk boundaries of evaluate
do not depend on the executor, and every executor here returns the chunks in
order, so the results are bitwise identical whichever way it runs — provided
the workers run the same numpy, scipy, python-control and flexjoint as the
client, and the same flexjoint *code*: on connection the package versions of
an external cluster are compared, and on every Dask cluster a fingerprint of
the flexjoint code each worker has loaded
(:func:`~flexjoint.robustness.fingerprint.code_fingerprint`) is compared with the client's,
so a worker left running on older code is refused (an
:class:`~flexjoint.errors.InputError`) instead of giving other numbers. Dask
tasks are submitted through a bounded window (:class:`DaskMap`), so a campaign
of millions of samples does not queue all its chunks on the scheduler at once.

:func:`map_margins` runs :func:`~flexjoint.robustness.margins.batch_loop_margins`
the same way, chunk by chunk on one frequency grid chosen from the whole
sample set (bounded memory: the grid response is ``chunk × W`` complex values).

Examples
--------
>>> from flexjoint.models import load_parameter_set
>>> from flexjoint.robustness import UncertainBox, evaluate, latin_hypercube
>>> from flexjoint.study.printed import printed_tf
>>> box = UncertainBox.from_spec(load_parameter_set("comau_axis1"), 1.0536, {"Kr": {"rel": 0.1}})
>>> s = latin_hypercube(box, 6, seed=0)
>>> Kv, Kp = printed_tf("4.13"), printed_tf("4.23")
>>> with open_executor(threads=2) as ex:
...     r = evaluate(s.values, Kv, Kp, chunk=2, executor=ex.executor)
>>> ex.description
'in-process, 2 threads'
>>> bool(np.array_equal(r.overshoot, evaluate(s.values, Kv, Kp).overshoot))
True
"""

from __future__ import annotations

import importlib
import math
import os
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Mapping
from concurrent.futures import Executor, ProcessPoolExecutor, ThreadPoolExecutor
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, replace
from typing import Any
from urllib.parse import urlsplit

import numpy as np

from ..errors import InputError
from .fingerprint import code_fingerprint

__all__ = [
    "CONNECT_TIMEOUT",
    "INSTALL_HINT",
    "DaskMap",
    "Execution",
    "check_executor_options",
    "check_scheduler_address",
    "map_margins",
    "open_executor",
]

#: Seconds to wait for an external scheduler (and for its first worker).
CONNECT_TIMEOUT = 5.0
#: How to install the optional Dask dependency.
INSTALL_HINT = 'pip install "flexjoint[dask]"'
#: Address schemes Dask's communication layer understands.
SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")
#: Packages whose versions must agree between the client and external workers
#: for the results to be identical (the numerics are theirs).
SAME_VERSIONS = ("numpy", "scipy", "control", "flexjoint")
#: Chunks in flight per worker thread in :class:`DaskMap`.
WINDOW_PER_THREAD = 2
#: Seconds allowed for every worker to import flexjoint and fingerprint its code.
WARMUP_TIMEOUT = 120.0
#: Modules the tasks run (imported on the workers before the code check).
WORK_MODULES = ("flexjoint.robustness.batch", "flexjoint.robustness.margins")


@dataclass(frozen=True)
class Execution:
    """How a sweep runs: the executor to pass to ``evaluate`` and what it is.

    Attributes
    ----------
    executor : object or None
        ``None`` (in-process, serial) or an object whose ``map(fn, iterable)``
        yields results in order.
    mode : str
        ``"in-process"``, ``"threads"``, ``"processes"``, ``"dask-local"`` or
        ``"dask-scheduler"``.
    workers : int
        Worker threads / processes (Dask: worker processes at start-up).
    address : str or None
        Dask scheduler address (``None`` without Dask).
    description : str
        One line saying which way it runs (for progress messages).
    """

    executor: Any
    mode: str
    workers: int
    address: str | None
    description: str


#: Most local worker processes, Dask workers or threads a run may start (more
#: than the machine can hold: a --processes 100000 tried to start them all).
MAX_WORKERS = 256


def _count(field: str, v: Any, hi: int | None = None) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
        raise InputError(field, f"must be an integer >= 1, got {v!r}")
    if hi is not None and v > hi:
        raise InputError(field, f"must be an integer in [1, {hi}], got {v:,}")
    return int(v)


def check_scheduler_address(address: Any, field: str = "scheduler") -> str:
    """Validated Dask scheduler address ``scheme://host:port`` (``tcp://`` if no scheme).

    Only the form is checked (scheme of :data:`SCHEMES`, a host, a port in
    1..65535, required for ``tcp`` and ``tls``, no path or query); nothing is
    contacted.

    Parameters
    ----------
    address : str
        The address as given, e.g. ``"tcp://10.0.0.5:8786"`` or
        ``"localhost:8786"``.
    field : str
        Field named in the error (the CLI passes ``"--scheduler"``).

    Returns
    -------
    str
        The address with its scheme, without a trailing ``/``.

    Raises
    ------
    InputError
        If the address is empty, malformed or has an unknown scheme.

    Examples
    --------
    >>> check_scheduler_address("localhost:8786")
    'tcp://localhost:8786'
    >>> check_scheduler_address("tcp://")
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: scheduler: must look like tcp://host:port, got 'tcp://'
    """
    if not isinstance(address, str) or not address.strip():
        raise InputError(
            field, f"must be a non-empty address like tcp://host:port, got {address!r}"
        )
    a = address.strip()
    if "://" not in a:
        a = "tcp://" + a
    bad = InputError(field, f"must look like tcp://host:port, got {address!r}")
    try:
        u = urlsplit(a)
        port = u.port
    except ValueError:
        raise bad from None
    if u.scheme not in SCHEMES:
        raise InputError(field, f"unknown scheme {u.scheme!r}; allowed: {list(SCHEMES)}")
    if not u.hostname or u.path not in ("", "/") or u.query or u.fragment or u.username:
        raise bad
    if port is not None and port == 0:
        raise InputError(field, f"port must be in 1..65535, got {address!r}")
    if port is None and u.scheme in ("tcp", "tls"):  # Dask refuses it after a long design
        raise InputError(
            field, f"needs a port, e.g. {u.scheme}://{u.hostname}:8786, got {address!r}"
        )
    return a.rstrip("/")


def _import_distributed(field: str) -> Any:
    try:
        return importlib.import_module("distributed")
    except ImportError as exc:
        raise InputError(
            field, f"needs the optional Dask dependency ({exc}); install it with: {INSTALL_HINT}"
        ) from None


class DaskMap:
    """Ordered ``map`` over a Dask client with a bounded number of tasks in flight.

    ``map(fn, iterable)`` submits at most ``window`` tasks ahead of the one
    whose result is yielded next (default ``2 ×`` the cluster's worker
    threads, at least 4), yields results in input order and lets each result
    go as soon as it is yielded; closing the generator early cancels what is
    still queued. Remote exceptions are re-raised in the caller.

    Parameters
    ----------
    client : distributed.Client
    window : int, optional
        Tasks in flight.

    Examples
    --------
    >>> from distributed import Client, LocalCluster              # doctest: +SKIP
    >>> with LocalCluster(n_workers=2) as lc, Client(lc) as c:      # doctest: +SKIP
    ...     list(DaskMap(c, window=2).map(abs, [-1, -2, -3]))
    [1, 2, 3]
    """

    def __init__(self, client: Any, window: int | None = None) -> None:
        self.client = client
        self.window = None if window is None else _count("window", window)

    def _window(self) -> int:
        if self.window is not None:
            return self.window
        threads = sum(self.client.nthreads().values())
        return max(4, WINDOW_PER_THREAD * threads)

    def map(self, fn: Callable[[Any], Any], iterable: Iterable[Any]) -> Iterator[Any]:
        """Results of ``fn(x)`` for every ``x`` of ``iterable``, in order."""
        items = iter(iterable)
        window = self._window()
        pending: deque[Any] = deque()

        def fill() -> None:
            while len(pending) < window:
                try:
                    x = next(items)
                except StopIteration:
                    return
                pending.append(self.client.submit(fn, x, pure=False))

        def results() -> Iterator[Any]:
            try:
                fill()
                while pending:
                    fut = pending.popleft()
                    out = fut.result()
                    fill()  # keep the workers busy while the caller consumes `out`
                    del fut
                    yield out
            finally:
                if pending:
                    self.client.cancel(list(pending))
                    pending.clear()

        return results()


def _check_code(client: Any, address: str, field: str) -> None:
    import time

    workers = sorted(client.nthreads())
    futs = {
        w: client.submit(
            code_fingerprint, WORK_MODULES, workers=[w], allow_other_workers=False, pure=False
        )
        for w in workers
    }
    try:
        end = time.monotonic() + WARMUP_TIMEOUT
        theirs = {w: f.result(timeout=max(0.0, end - time.monotonic())) for w, f in futs.items()}
    except TimeoutError:
        raise InputError(
            field, f"the workers of {address} did not load flexjoint within {WARMUP_TIMEOUT:g} s"
        ) from None
    except Exception as exc:  # e.g. flexjoint cannot be imported on a worker
        raise InputError(field, f"a worker of {address} cannot run flexjoint: {exc!r}") from None
    finally:
        client.cancel(list(futs.values()))
    mine = code_fingerprint(WORK_MODULES)
    for w, fp in theirs.items():
        diff = sorted(m for m in set(fp) & set(mine) if fp[m] != mine[m])
        if diff:
            raise InputError(
                field,
                f"worker {w} of {address} runs other flexjoint code than this process in "
                f"{', '.join(diff)} (edited or reinstalled since it started?): the results would "
                "not be identical; restart the workers",
            )


def _versions(packages: dict[str, Any]) -> dict[str, Any]:
    return {k: packages.get(k) for k in SAME_VERSIONS}


def _check_workers(client: Any, address: str, field: str) -> None:
    info = client.get_versions(check=False, packages=["scipy", "control", "flexjoint"])
    mine = _versions(info["client"]["packages"])
    for w, rec in sorted(info.get("workers", {}).items()):
        theirs = _versions(rec["packages"])
        if theirs["flexjoint"] is None:
            raise InputError(field, f"worker {w} of {address} cannot import flexjoint; install it")
        diff = [f"{k} {theirs[k]} (here {mine[k]})" for k in SAME_VERSIONS if theirs[k] != mine[k]]
        if diff:
            raise InputError(
                field,
                f"worker {w} of {address} runs {', '.join(diff)}: the results would not be "
                "identical to an in-process run; use the same environment on every worker",
            )


def _dask_scheduler(stack: ExitStack, address: str, timeout: float, field: str) -> Execution:
    distributed = _import_distributed(field)
    try:
        client = distributed.Client(address, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise InputError(
            field, f"cannot reach the Dask scheduler at {address} within {timeout:g} s ({exc})"
        ) from None
    stack.callback(client.close)
    try:
        client.wait_for_workers(1, timeout=timeout)
    except (OSError, TimeoutError):
        raise InputError(
            field, f"no worker joined the Dask scheduler at {address} within {timeout:g} s"
        ) from None
    _check_workers(client, address, field)
    _check_code(client, address, field)
    nt = client.nthreads()
    return Execution(
        executor=DaskMap(client),
        mode="dask-scheduler",
        workers=len(nt),
        address=address,
        description=(
            f"on the Dask scheduler {address}: {len(nt)} worker(s), {sum(nt.values())} thread(s)"
        ),
    )


@contextmanager
def _environ_kept() -> Iterator[None]:
    # Dask's nannies write their worker settings (OMP_NUM_THREADS=1, PYTHONHASHSEED,
    # MALLOC_TRIM_THRESHOLD_, ...) into THIS process's os.environ before spawning;
    # put it back so later subprocesses of the caller are not affected
    before = dict(os.environ)
    try:
        yield
    finally:
        for k in set(os.environ) - set(before):
            del os.environ[k]
        for k, v in before.items():
            if os.environ.get(k) != v:
                os.environ[k] = v


def _dask_local(stack: ExitStack, workers: int, field: str) -> Execution:
    distributed = _import_distributed(field)
    with _environ_kept():
        cluster = distributed.LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0"
        )
    stack.callback(cluster.close)
    client = distributed.Client(cluster, set_as_default=False)
    stack.callback(client.close)
    client.wait_for_workers(workers)
    address = cluster.scheduler_address
    _check_code(client, address, field)  # also warms the workers up
    return Execution(
        executor=DaskMap(client),
        mode="dask-local",
        workers=workers,
        address=address,
        description=(
            f"on a local Dask cluster: {workers} worker process(es) x 1 thread "
            f"(scheduler {address})"
        ),
    )


def _pool(stack: ExitStack, kind: str, n: int) -> Execution:
    cls: type[Executor] = ProcessPoolExecutor if kind == "processes" else ThreadPoolExecutor
    ex = cls(max_workers=n)
    stack.callback(ex.shutdown, cancel_futures=True)
    what = (
        f"on {n} local worker processes (concurrent.futures)"
        if kind == "processes"
        else f"in-process, {n} threads"
    )
    return Execution(ex, kind, n, None, what)


def check_executor_options(
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    processes: int = 1,
    threads: int = 1,
    field_prefix: str = "",
) -> tuple[int | None, str | None, int, int]:
    """Validate the options of :func:`open_executor` without starting anything.

    Checks the counts, the address, that at most one of ``workers``,
    ``scheduler`` and ``processes > 1`` is given, and that Dask can be
    imported when it is needed (so a CLI can fail before a long design).

    Parameters
    ----------
    workers : int, optional
        Worker processes of a local Dask cluster, >= 1.
    scheduler : str, optional
        Address of a running Dask scheduler (:func:`check_scheduler_address`).
    processes : int
        Size of a local process pool, >= 1 (1: none).
    threads : int
        Size of a thread pool, >= 1 (1: none).
    field_prefix : str
        Prefix of the field names in errors (the CLI passes ``"--"``).

    Returns
    -------
    (workers, scheduler, processes, threads)
        The options normalised (counts as ``int``, the address with its
        scheme).

    Raises
    ------
    InputError
        A count below 1, a bad address, two exclusive options, or Dask not
        installed when ``workers`` or ``scheduler`` needs it.

    Examples
    --------
    >>> check_executor_options(processes=2)
    (None, None, 2, 1)
    >>> check_executor_options(workers=2, scheduler="tcp://h:8786", field_prefix="--")
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: --scheduler: give either --workers or --scheduler, not both
    """
    f = field_prefix
    processes = _count(f"{f}processes", processes, MAX_WORKERS)
    threads = _count(f"{f}threads", threads, MAX_WORKERS)
    if workers is not None:
        workers = _count(f"{f}workers", workers, MAX_WORKERS)
    if scheduler is not None:
        scheduler = check_scheduler_address(scheduler, f"{f}scheduler")
    if workers is not None and scheduler is not None:
        raise InputError(f"{f}scheduler", f"give either {f}workers or {f}scheduler, not both")
    dask_opt = "workers" if workers is not None else "scheduler" if scheduler else None
    if dask_opt and processes > 1:
        raise InputError(f"{f}processes", f"cannot be combined with {f}{dask_opt} (Dask)")
    if dask_opt:
        _import_distributed(f"{f}{dask_opt}")
    return workers, scheduler, processes, threads


@contextmanager
def open_executor(
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    processes: int = 1,
    threads: int = 1,
    timeout: float | None = None,
    field_prefix: str = "",
) -> Iterator[Execution]:
    """Executor for :func:`flexjoint.robustness.batch.evaluate`, closed on exit.

    Parameters
    ----------
    workers : int, optional
        Start a Dask ``LocalCluster`` with this many worker processes
        (one thread each).
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:port``); only the
        client is closed on exit. Exclusive with ``workers``.
    processes : int
        Without Dask: a process pool of this many workers when > 1.
    threads : int
        Without Dask and processes: a thread pool when > 1.
    timeout : float, optional
        Seconds to wait for an external scheduler and its first worker
        (default :data:`CONNECT_TIMEOUT`).
    field_prefix : str
        Prefix of the field names in errors (the CLI passes ``"--"``).

    Yields
    ------
    Execution

    Raises
    ------
    InputError
        Bad counts or address, both Dask options (or one with ``processes``),
        Dask not installed, a scheduler that cannot be reached in time, or
        workers whose environment differs from this one.

    Examples
    --------
    >>> with open_executor() as ex:
    ...     ex.executor is None, ex.description
    (True, 'in-process, serial')
    >>> with open_executor(workers=0):
    ...     pass
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: workers: must be an integer >= 1, got 0
    """
    f = field_prefix
    workers, scheduler, processes, threads = check_executor_options(
        workers=workers,
        scheduler=scheduler,
        processes=processes,
        threads=threads,
        field_prefix=f,
    )
    if timeout is None:
        timeout = CONNECT_TIMEOUT
    if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) or not timeout > 0:
        raise InputError("timeout", f"must be a positive number of seconds, got {timeout!r}")
    if not math.isfinite(timeout):
        raise InputError("timeout", "must be finite (a hang is not an error message)")
    with ExitStack() as stack:
        if scheduler is not None:
            ex = _dask_scheduler(stack, scheduler, float(timeout), f"{f}scheduler")
        elif workers is not None:
            ex = _dask_local(stack, workers, f"{f}workers")
        elif processes > 1:
            ex = _pool(stack, "processes", processes)
        elif threads > 1:
            ex = _pool(stack, "threads", threads)
        else:
            ex = Execution(None, "in-process", 1, None, "in-process, serial")
        if threads > 1 and ex.mode != "threads":
            ex = replace(ex, description=f"{ex.description} ({f}threads {threads} not used)")
        yield ex


# --------------------------------------------------------------------------- margins
def _margin_range(v: Mapping[str, np.ndarray], Kv: Any, Kp: Any) -> tuple[float, float]:
    # the default grid of batch_loop_margins, from the WHOLE sample set, so that
    # every chunk uses the same frequencies
    from .margins import default_omega_range

    return default_omega_range(v, Kv, Kp)


def _margins_work(job: tuple) -> dict[str, np.ndarray]:
    from .margins import batch_loop_margins

    part, Kv, Kp, Kd, Gr, rng = job
    return batch_loop_margins(part, Kv, Kp, Kd=Kd, Gr=Gr, omega_range=rng)


def map_margins(
    values: Mapping[str, Any],
    Gc_v: Any,
    Gc_p: Any,
    *,
    Kd: float = 1.0,
    Gr: float = 1.0,
    chunk: int = 2000,
    executor: Any = None,
) -> dict[str, np.ndarray]:
    """:func:`~flexjoint.robustness.margins.batch_loop_margins` chunk by chunk, on ``executor``.

    The frequency grid is the default one of ``batch_loop_margins`` for the
    whole set, so one chunk (``chunk >= N``) gives exactly its result; the
    chunk boundaries do not depend on ``executor``, so every executor gives
    identical results. Smaller chunks change the refined frequencies only in
    the last digits (the bisection and golden-section steps see other array
    lengths; ``omega_sm``, the argument of a flat minimum, by up to ~1e-7).

    Parameters
    ----------
    values : mapping
        Every parameter name -> ``(N,)`` values.
    Gc_v, Gc_p : Zpk, LTI or float
    Kd, Gr : float
        Loop blocks (``Gs Gf = 1/Kd``).
    chunk : int
        Samples per chunk.
    executor : object, optional
        ``map(fn, iterable)`` in order (see :func:`open_executor`); ``None``: serial.

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.robustness import UncertainBox, batch_loop_margins, latin_hypercube
    >>> from flexjoint.study.printed import printed_tf
    >>> p = load_parameter_set("comau_axis1")
    >>> v = latin_hypercube(UncertainBox.from_spec(p, 1.0536, {"Kr": {"rel": 0.1}}), 5).values
    >>> Kv, Kp = printed_tf("4.13"), printed_tf("4.23")
    >>> m = map_margins(v, Kv, Kp, chunk=10)
    >>> bool(np.array_equal(m["phase_margin"], batch_loop_margins(v, Kv, Kp)["phase_margin"]))
    True
    """
    from .batch import _values
    from .margins import _zpk

    v, N = _values(values)
    chunk = _count("chunk", chunk)
    Kv, Kp = _zpk("Gc_v", Gc_v), _zpk("Gc_p", Gc_p)
    rng = _margin_range(v, Kv, Kp)
    jobs = [
        ({k: x[s : s + chunk] for k, x in v.items()}, Kv, Kp, Kd, Gr, rng)
        for s in range(0, N, chunk)
    ]
    if executor is None:
        parts = [_margins_work(j) for j in jobs]
    else:
        if not callable(getattr(executor, "map", None)):
            raise InputError("executor", "must have a map(fn, iterable) method, or be None")
        parts = list(executor.map(_margins_work, jobs))
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
