"""Benchmark: how fast the Dask executor reports an unusable scheduler.

Measures the time from ``open_executor(scheduler=..., timeout=T)`` to its
``InputError`` for (a) an address where nothing listens and (b) a scheduler
with no worker, and prints each against the timeout ``T`` (the error should
come within ``T`` plus the start-up of a client, a few seconds).  These were
wall-clock assertions in ``tests/test_robustness_distributed.py``; the tests
now check the errors only.

Run: ``python benchmarks/failfast.py [--timeout T]`` (needs ``dask[distributed]``).
"""

from __future__ import annotations

import argparse
import socket
import time

from flexjoint.errors import InputError
from flexjoint.robustness import distributed as fd


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _time_error(address: str, timeout: float) -> tuple[float, str]:
    t0 = time.perf_counter()
    try:
        with fd.open_executor(scheduler=address, timeout=timeout):
            pass
    except InputError as exc:
        return time.perf_counter() - t0, str(exc)
    raise SystemExit(f"no error for {address}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timeout", type=float, default=1.0, help="open_executor timeout (s)")
    a = ap.parse_args()
    import distributed

    rows = [("unreachable scheduler", *_time_error(f"tcp://127.0.0.1:{_closed_port()}", a.timeout))]
    cluster = distributed.LocalCluster(n_workers=0, dashboard_address=":0")
    try:
        rows.append(
            ("scheduler without workers", *_time_error(cluster.scheduler_address, a.timeout))
        )
    finally:
        cluster.close()
    print(f"timeout {a.timeout:g} s (measured under load)")
    for name, dt, msg in rows:
        print(f"  {name:26s} {dt:6.2f} s = {dt / a.timeout:5.2f} x timeout   {msg[:70]}")


if __name__ == "__main__":
    main()
