"""The position stage in a second process, started with the velocity stage.

The velocity stage runs on one BLAS thread (:mod:`.blas`); the position stage
must keep the default thread count (its controller moves at round-off with it),
and the thread count is process-wide. So a server's studio sessions share one
helper process (``spawn``ed) that computes
:func:`~flexjoint.studio.compute.compute_position` around a designed velocity
loop *while* the session's own worker draws that loop (plots, time responses,
the provisional envelope): the worker hands the velocity loop over as soon as
it is designed (pickled by value with cloudpickle: python-control systems hold
lambdas; arrays exactly), and the helper designs the position loop, the nested
loop and the robustness envelope with the default thread count, exactly as the
worker would. Its result comes back the same way; a newer input of the same
session stops a stale job at its next check (a shared generation slot per
session). The helper ends when its server process ends.

Opt-in (``FLEXJOINT_STUDIO_OFFLOAD=1`` for ``flexjoint studio``): on the
two-core test machine under load it made every stage later (the helper competes
with the velocity stage, the page and the other processes for the cores); it
can only pay where a core is idle while the page is drawn. Without cloudpickle,
or where a process cannot be started, the session computes the position stage
in its own worker.
"""

from __future__ import annotations

import itertools
import multiprocessing as mp
import os
import threading
import time
from concurrent.futures import Future, ProcessPoolExecutor
from typing import Any

from .state import StudioState

__all__ = ["PositionProcess", "shared_process"]

#: Generation slots of the sessions (a session's slot is its number modulo this).
SLOTS = 256
#: Added to the helper's niceness (0: the position stage is as urgent as in the worker).
NICE = 0

_GEN: list[Any] = []  # in the helper: the shared generation slots


def _init(gen: Any) -> None:
    _GEN.append(gen)
    parent = os.getppid()

    def watch() -> None:  # the helper ends with its server (however that ended)
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(0)

    threading.Thread(target=watch, name="fj-parent-watch", daemon=True).start()
    if NICE:
        os.nice(NICE)
    from . import compute  # noqa: F401 - import the design code once, at start


def _warm() -> int:
    return os.getpid()


def _position_job(state: StudioState, slot: int, gen: int, velocity: bytes) -> bytes | None:
    """In the helper: ``compute_position`` of ``state`` around the pickled velocity
    loop (``None`` when stale)."""
    import pickle

    import cloudpickle

    from . import compute
    from .state import design_config

    def cancelled() -> bool:
        return bool(_GEN) and _GEN[0][slot] != gen

    try:
        compute._poll(cancelled)
        ld = pickle.loads(velocity)
        pr = compute.compute_position(state, cancelled, velocity=ld, cfg=design_config(state))
    except compute.Cancelled:
        return None
    return cloudpickle.dumps(pr)


class PositionProcess:
    """One helper process for the position stage of every session of a server.

    Examples
    --------
    >>> PositionProcess.available() in (True, False)
    True
    """

    def __init__(self) -> None:
        ctx = mp.get_context("spawn")
        self._gen = ctx.Array("q", SLOTS, lock=False)
        self._pool = ProcessPoolExecutor(
            max_workers=1, mp_context=ctx, initializer=_init, initargs=(self._gen,)
        )
        self._slots = itertools.count()
        self._ready = self._pool.submit(_warm)

    @staticmethod
    def available() -> bool:
        """cloudpickle (the results' transport) is importable.

        Parameters
        ----------
        None

        Examples
        --------
        >>> isinstance(PositionProcess.available(), bool)
        True
        """
        try:
            import cloudpickle  # noqa: F401
        except ImportError:
            return False
        return True

    def slot(self) -> int:
        """A generation slot for a new session.

        Parameters
        ----------
        None

        Examples
        --------
        >>> PositionProcess.slot  # doctest: +ELLIPSIS
        <function PositionProcess.slot at ...>
        """
        return next(self._slots) % SLOTS

    def ready(self) -> bool:
        """The helper has started and imported the design code.

        Parameters
        ----------
        None

        Examples
        --------
        >>> PositionProcess.ready  # doctest: +ELLIPSIS
        <function PositionProcess.ready at ...>
        """
        return self._ready.done() and self._ready.exception() is None

    def submit(self, state: StudioState, slot: int, gen: int, velocity: Any) -> Future:
        """Start ``compute_position(state)`` around ``velocity``; an earlier job of
        ``slot`` stops.

        Parameters
        ----------
        state : StudioState
        slot : int
            The session's slot (:meth:`slot`).
        gen : int
            The session's generation of ``state``.
        velocity : flexjoint.design.job.LoopDesign
            ``design_velocity(design_config(state))`` (pickled by value here).

        Returns
        -------
        concurrent.futures.Future
            Of the pickled :class:`~flexjoint.studio.compute.PositionResult`
            (``None`` when a newer generation stopped it); see :func:`result`.

        Examples
        --------
        >>> PositionProcess.submit  # doctest: +ELLIPSIS
        <function PositionProcess.submit at ...>
        """
        import cloudpickle

        self._gen[slot] = gen
        return self._pool.submit(_position_job, state, slot, gen, cloudpickle.dumps(velocity))

    def cancel(self, slot: int, gen: int) -> None:
        """Mark generation ``gen`` of ``slot`` as the newest (stops older jobs).

        Parameters
        ----------
        slot, gen : int

        Examples
        --------
        >>> PositionProcess.cancel  # doctest: +ELLIPSIS
        <function PositionProcess.cancel at ...>
        """
        self._gen[slot] = gen

    @staticmethod
    def result(fut: Future) -> Any:
        """The :class:`~flexjoint.studio.compute.PositionResult` of a job, or ``None``.

        Parameters
        ----------
        fut : concurrent.futures.Future
            From :meth:`submit`.

        Examples
        --------
        >>> from concurrent.futures import Future
        >>> f = Future(); f.set_result(None)
        >>> PositionProcess.result(f) is None
        True
        """
        import pickle

        data = fut.result()
        return None if data is None else pickle.loads(data)


_SHARED: list[PositionProcess | None] = []
_LOCK = threading.Lock()


def shared_process() -> PositionProcess | None:
    """The server's helper process (started on the first call), or ``None``
    where it cannot run (no cloudpickle, no process).

    Parameters
    ----------
    None

    Examples
    --------
    >>> shared_process  # doctest: +ELLIPSIS
    <function shared_process at ...>
    """
    with _LOCK:
        if not _SHARED:
            proc = None
            if PositionProcess.available():
                try:
                    proc = PositionProcess()
                except (OSError, ValueError):  # pragma: no cover - no processes here
                    proc = None
            _SHARED.append(proc)
        return _SHARED[0]
