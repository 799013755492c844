"""Sweeps on Dask (flexjoint.robustness.distributed): identical results, clean errors, no leaks.

One LocalCluster (2 worker processes, 1 thread each) serves the whole module.
The reference of every comparison is the in-process run of the same code
(:func:`flexjoint.robustness.batch.evaluate` without an executor, or
``flexjoint analyze`` without ``--workers``): the chunk boundaries do not depend
on the executor, so the results must be bitwise identical, NaN where unstable.
"""

import argparse
import ast
import importlib
import json
import os
import socket
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from flexjoint.cli import analyze as cli_analyze
from flexjoint.design.config import default_config_text
from flexjoint.errors import InputError
from flexjoint.models import load_parameter_set
from flexjoint.robustness import UncertainBox, batch_loop_margins, evaluate, latin_hypercube
from flexjoint.robustness import distributed as fd
from flexjoint.study.printed import printed_tf

distributed = pytest.importorskip("distributed")
psutil = pytest.importorskip("psutil")  # a dependency of distributed; after it, not before

#: Start-up allowance of a worker on a loaded 2-core machine (seconds).
START_TIMEOUT = 120.0
#: Chunked vs one-chunk margins: bisection on other array lengths (last digits only).
CHUNK_RTOL = 1e-12

UNC = """
[uncertainty]
method = "lhs"
samples = 40
chunk = 50
worst_case = true
[uncertainty.parameters]
Kr = {rel = 0.10}
Jl = {rel = 0.05}
Kt = {rel = 0.30}
[uncertainty.controllers]
velocity = "4.13"
position = "4.23"
"""


@pytest.fixture(scope="module")
def client():
    """One LocalCluster for the module; closed in teardown (workers must not leak)."""
    t0 = time.perf_counter()
    with fd._environ_kept():  # the nannies write worker settings into os.environ
        cluster = distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
        )
    try:
        c = distributed.Client(cluster, set_as_default=False)
        try:
            c.wait_for_workers(2, timeout=START_TIMEOUT)
            t1 = time.perf_counter()
            c.run(importlib.import_module, "flexjoint.robustness.batch")  # warm the workers
            t2 = time.perf_counter()
            print(
                f"\nLocalCluster(2 workers) start-up: {t1 - t0:.2f} s, "
                f"flexjoint import on the workers: {t2 - t1:.2f} s"
            )
            yield c
        finally:
            c.close()
    finally:
        cluster.close()


def _values(n=300, seed=1):
    # Kt down to 0.1 destabilises some samples (NaN metrics): equal_nan matters
    box = UncertainBox.from_spec(
        load_parameter_set("comau_axis1"),
        1.0536,
        {
            "Kt": {"low": 0.1, "high": 300.0},
            "Kr": {"rel": 0.3},
            "K": {"rel": 0.5},
            "d": {"rel": 0.9},
        },
    )
    return latin_hypercube(box, n, seed).values


def _closed_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _analyze(tmp_path, name, *extra):
    cfg = tmp_path / "c.toml"
    if not cfg.exists():
        cfg.write_text(default_config_text() + UNC)
    p = argparse.ArgumentParser(prog="flexjoint")
    cli_analyze.add_parser(p.add_subparsers(dest="command"))
    out = tmp_path / name
    a = p.parse_args(["analyze", str(cfg), "--out", str(out), "-q", "--no-figures", *extra])
    t0 = time.perf_counter()
    rc = a.func(a)
    return rc, out, time.perf_counter() - t0


def _csv(path):
    lines = path.read_text().splitlines()
    head = lines[0].split(",")
    data = np.array([[float(x) for x in ln.split(",")] for ln in lines[1:]])
    return head, data


def _numbers(obj):
    """Every number of a JSON document, in document order (NaN/inf as floats)."""
    if isinstance(obj, dict):
        return [x for v in obj.values() for x in _numbers(v)]
    if isinstance(obj, list):
        return [x for v in obj for x in _numbers(v)]
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return []
    return [float(obj)]


def _assert_same_outputs(ref, out):
    # numbers of summary.json and samples.csv, compared exactly (bitwise, NaN == NaN)
    js_ref = json.loads((ref / "summary.json").read_text())
    js_out = json.loads((out / "summary.json").read_text())
    a, b = np.array(_numbers(js_ref)), np.array(_numbers(js_out))
    assert a.size > 50 and a.shape == b.shape
    assert np.array_equal(a, b, equal_nan=True)
    assert js_ref["worst_case_overshoot"]["point"] == js_out["worst_case_overshoot"]["point"]
    h_ref, d_ref = _csv(ref / "samples.csv")
    h_out, d_out = _csv(out / "samples.csv")
    assert h_ref == h_out and d_ref.shape == (200, len(h_ref))
    assert np.array_equal(d_ref, d_out, equal_nan=True)
    # and the files themselves are byte-identical (no execution details in them)
    for f in ("summary.json", "samples.csv", "table.txt"):
        assert (ref / f).read_bytes() == (out / f).read_bytes(), f


# --------------------------------------------------------------------------- (a) evaluate
def test_evaluate_on_local_cluster_bitwise_identical(client):
    v = _values()
    Kv, Kp = printed_tf("4.13"), printed_tf("4.23")
    ref = evaluate(v, Kv, Kp, chunk=50, keep_poles=True)
    assert (~ref.stable).any()  # the comparison covers NaN metrics
    t0 = time.perf_counter()
    with distributed.get_task_stream(client=client) as ts:
        got = evaluate(v, Kv, Kp, chunk=50, keep_poles=True, executor=fd.DaskMap(client))
    print(f"\n300 samples on the cluster: {time.perf_counter() - t0:.2f} s")
    # six chunks, all run by the cluster's workers
    assert len(ts.data) == 6
    assert {t["worker"] for t in ts.data} <= set(client.nthreads())
    for k, x in ref.columns().items():
        assert np.array_equal(x, got.columns()[k], equal_nan=True), k
    assert np.array_equal(ref.poles, got.poles)


def test_map_margins_one_chunk_is_batch_loop_margins():
    # same frequency grid as the default of batch_loop_margins (computed from the whole set)
    v = _values(120)
    Kv, Kp = printed_tf("4.13"), printed_tf("4.23")
    ref = batch_loop_margins(v, Kv, Kp, Kd=1.2, Gr=0.9)
    got = fd.map_margins(v, Kv, Kp, Kd=1.2, Gr=0.9, chunk=500)
    for k in ref:
        assert np.array_equal(ref[k], got[k], equal_nan=True), k


def test_map_margins_on_local_cluster_bitwise_identical(client):
    v = _values()
    Kv, Kp = printed_tf("4.13"), printed_tf("4.23")
    ref = fd.map_margins(v, Kv, Kp, chunk=50)
    got = fd.map_margins(v, Kv, Kp, chunk=50, executor=fd.DaskMap(client))
    assert np.isfinite(ref["phase_margin"]).sum() > 250
    for k in ref:
        assert np.array_equal(ref[k], got[k], equal_nan=True), k
    # chunking moves the refined frequencies only in the last digits (reference:
    # the one-chunk call); omega_sm is the argument of a flat minimum
    full = batch_loop_margins(v, Kv, Kp)
    for k in ("omega_c", "phase_margin", "gain_margin", "omega_pc", "stability_margin"):
        np.testing.assert_allclose(ref[k], full[k], rtol=CHUNK_RTOL, err_msg=k)


def test_daskmap_keeps_order_with_small_window(client):
    # the first item finishes last: results must still come back in input order
    def slow_first(x):
        time.sleep(0.5 if x == 0 else 0.0)
        return x * x

    assert list(fd.DaskMap(client, window=3).map(slow_first, range(10))) == [
        x * x for x in range(10)
    ]


def test_daskmap_reraises_worker_error(client):
    def boom(x):
        raise ValueError(f"bad chunk {x}")

    with pytest.raises(ValueError, match="bad chunk 0"):
        list(fd.DaskMap(client).map(boom, range(3)))


def test_open_executor_external_scheduler_is_not_closed(client):
    addr = client.scheduler.address
    with fd.open_executor(scheduler=addr, timeout=30) as ex:
        assert ex.mode == "dask-scheduler" and ex.workers == 2
        assert "2 worker(s)" in ex.description
    # the module's cluster still runs tasks after the context closed its own client
    assert client.submit(abs, -3, pure=False).result(timeout=START_TIMEOUT) == 3


def _children():
    return {p.pid for p in psutil.Process().children(recursive=True)}


def _cmdline(p):
    try:
        return " ".join(p.cmdline())
    except psutil.Error:  # exited meanwhile
        return "resource_tracker"


def _no_new_children(before, timeout=15.0):
    """Wait for processes started since ``before`` to exit; return those still alive."""
    new = []
    for pid in _children() - before:
        try:
            new.append(psutil.Process(pid))
        except psutil.Error:
            pass
    _, alive = psutil.wait_procs(new, timeout)
    # multiprocessing's resource tracker is a long-lived helper, not a worker
    return [p for p in alive if "resource_tracker" not in _cmdline(p)]


def test_worker_with_other_code_is_refused(client, monkeypatch):
    # the client's code changes after the workers loaded theirs (an edit, a reinstall):
    # a stale worker would give other numbers, so connecting must fail and name the module
    from flexjoint.analysis import modal

    monkeypatch.setattr(modal, "MODAL_COND_MAX", 2 * modal.MODAL_COND_MAX)
    with pytest.raises(InputError, match=r"other flexjoint code .* flexjoint\.analysis\.modal"):
        with fd.open_executor(scheduler=client.scheduler.address, timeout=30):
            pass


@pytest.mark.slow  # its own LocalCluster, whose worker imports flexjoint: ~2-5 s
def test_open_executor_closes_local_cluster_on_error():
    before, env = _children(), dict(os.environ)
    with pytest.raises(RuntimeError, match="inside"), fd.open_executor(workers=1) as ex:
        own = ex.executor.client
        pids = list(own.run(lambda: __import__("os").getpid()).values())
        assert ex.mode == "dask-local" and len(pids) == 1 and pids[0] in _children()
        raise RuntimeError("inside")
    assert own.status == "closed"
    assert dict(os.environ) == env  # the nanny's worker settings did not stay here
    assert not _no_new_children(before)  # the worker (and its nanny) are gone


# --------------------------------------------------------------------------- (b) CLI
@pytest.mark.slow  # starts its own LocalCluster: ~4-8 s on 2 loaded cores
def test_cli_workers_2_same_files_as_in_process(tmp_path, capsys):
    rc0, ref, t_ref = _analyze(tmp_path, "inproc", "--samples", "200")
    out0 = capsys.readouterr().out
    before = _children()
    rc1, got, t_dask = _analyze(tmp_path, "dask", "--samples", "200", "--workers", "2")
    out1 = capsys.readouterr().out
    assert not _no_new_children(before)  # the run's cluster is closed
    print(
        f"\nanalyze 200 samples + worst case: in-process {t_ref:.2f} s, --workers 2 {t_dask:.2f} s"
    )
    assert rc0 == rc1
    assert "evaluated in-process, serial" in out0
    assert "evaluated on a local Dask cluster: 2 worker process(es)" in out1
    _assert_same_outputs(ref, got)


def test_cli_scheduler_same_files(tmp_path, client, capsys):
    _, ref, _ = _analyze(tmp_path, "inproc", "--samples", "200")
    _, got, t = _analyze(
        tmp_path, "sched", "--samples", "200", "--scheduler", client.scheduler.address
    )
    assert "on the Dask scheduler" in capsys.readouterr().out
    print(f"\nanalyze 200 samples on the module's cluster (--scheduler): {t:.2f} s")
    _assert_same_outputs(ref, got)


def test_cli_processes_same_files(tmp_path, capsys):
    _, ref, _ = _analyze(tmp_path, "inproc", "--samples", "200")
    _, got_p, t = _analyze(tmp_path, "procs", "--samples", "200", "--processes", "2")
    assert "evaluated on 2 local worker processes (concurrent.futures)" in capsys.readouterr().out
    print(f"\nanalyze 200 samples, --processes 2: {t:.2f} s")
    _assert_same_outputs(ref, got_p)


# --------------------------------------------------------------------------- (c) bad input
@pytest.mark.parametrize(
    ("extra", "match"),
    [
        (("--workers", "0"), r"--workers: must be an integer >= 1, got 0"),
        (("--processes", "0"), r"--processes: must be an integer >= 1, got 0"),
        (("--scheduler", ""), r"--scheduler: must be a non-empty address"),
        (("--scheduler", "http://h:1"), r"--scheduler: unknown scheme 'http'"),
        (("--scheduler", "tcp://h:99999"), r"--scheduler: must look like tcp://host:port"),
    ],
)
def test_cli_bad_option_names_it(tmp_path, extra, match):
    with pytest.raises(InputError, match=match):
        _analyze(tmp_path, "bad", *extra)


def test_cli_workers_and_scheduler_exclusive(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        _analyze(tmp_path, "bad", "--workers", "2", "--scheduler", "tcp://127.0.0.1:8786")
    assert exc.value.code == 2
    assert "not allowed with argument" in capsys.readouterr().err
    with pytest.raises(InputError, match=r"^scheduler: give either workers or scheduler"):
        fd.check_executor_options(workers=2, scheduler="tcp://127.0.0.1:8786")
    with pytest.raises(InputError, match=r"^processes: cannot be combined with workers"):
        fd.check_executor_options(workers=2, processes=2)


# how fast these errors come is measured by benchmarks/failfast.py (no wall-clock
# assertion in the tests)
def test_unreachable_scheduler_is_an_input_error(tmp_path, monkeypatch):
    addr = f"tcp://127.0.0.1:{_closed_port()}"
    with pytest.raises(InputError, match=r"^scheduler: cannot reach the Dask scheduler at tcp://"):
        with fd.open_executor(scheduler=addr, timeout=1.0):
            pass
    monkeypatch.setattr(fd, "CONNECT_TIMEOUT", 1.0)
    with pytest.raises(InputError, match=r"--scheduler: cannot reach .* within 1 s"):
        _analyze(tmp_path, "bad", "--scheduler", addr)


def test_scheduler_without_workers_is_an_input_error():
    cluster = distributed.LocalCluster(n_workers=0, dashboard_address=":0")
    try:
        with pytest.raises(InputError, match=r"no worker joined the Dask scheduler"):
            with fd.open_executor(scheduler=cluster.scheduler_address, timeout=1.0):
                pass
    finally:
        cluster.close()


def test_dask_missing_names_option_and_install(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # `import distributed` now fails
    hint = r'pip install "flexjoint\[dask\]"'
    with pytest.raises(InputError, match=rf"^workers: needs the optional Dask .*{hint}"):
        with fd.open_executor(workers=2):
            pass
    with pytest.raises(InputError, match=rf"^--scheduler: needs the optional Dask .*{hint}"):
        _analyze(tmp_path, "bad", "--scheduler", "tcp://127.0.0.1:8786")
    # the default path never imports Dask
    with fd.open_executor() as ex:
        assert ex.executor is None and ex.mode == "in-process"


def test_open_executor_pools_and_precedence():
    # without Dask: one pool for the whole run; threads only when nothing else is asked for
    with fd.open_executor(threads=2) as ex:
        assert ex.mode == "threads"
        assert list(ex.executor.map(abs, [-1, -2])) == [1, 2]
    with fd.open_executor(processes=2, threads=3, field_prefix="--") as ex:
        assert ex.mode == "processes" and ex.workers == 2
        assert ex.description.endswith("(--threads 3 not used)")


def test_modules_import_dask_lazily():
    # no module-level import of dask / distributed (the default path must work without it)
    for mod in (fd, cli_analyze):
        tree = ast.parse(Path(mod.__file__).read_text())
        top = [n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))]
        names = [a.name for n in top if isinstance(n, ast.Import) for a in n.names]
        names += [n.module or "" for n in top if isinstance(n, ast.ImportFrom)]
        assert not [m for m in names if m.split(".")[0] in ("dask", "distributed")], mod


def test_worker_environment_mismatch_is_an_error():
    # a stub client whose worker runs another numpy: results could differ -> refuse
    class Stub:
        def get_versions(self, check, packages):
            mine = {"numpy": "2.0", "scipy": "1", "control": "0", "flexjoint": "1"}
            return {
                "client": {"packages": mine},
                "workers": {"tcp://w:1": {"packages": {**mine, "numpy": "1.26"}}},
            }

    with pytest.raises(InputError, match=r"tcp://w:1 .* runs numpy 1.26 \(here 2.0\)"):
        fd._check_workers(Stub(), "tcp://s:1", "scheduler")
