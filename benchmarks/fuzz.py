"""Fuzz the H-infinity solvers with random but plausible mixed-sensitivity problems.

Each problem is a low-order SISO plant (stable, unstable, integrator, double
integrator, lightly damped or undamped resonance, non-minimum-phase zero,
biproper, two-mass flexible joint) with a near-integrator ``W1`` and, at
random, a constant or proper high-pass ``W2`` (on ``K S``) and ``W3`` (on
``T``); about 15 % are deliberately invalid (improper or unstable weights, an
improper, MIMO, discrete-time or non-finite plant, a hidden unstable mode,
...) and must be refused with a ``FlexjointError``.  Every solver is called
through ``flexjoint.synthesis.mixsyn`` in a worker process under a per-call
deadline (a hang is counted, then the worker is replaced), and every returned
controller is judged by ``benchmarks/fuzzcheck.py``, which shares no code with
flexjoint.  The problems come from ``benchmarks/fuzzgen.py``: problem ``i`` of
seed ``S`` depends only on ``(S, i)``, so a smaller ``--n`` is a prefix of a
larger one.

Run: ``python benchmarks/fuzz.py --n 1000 --seed 0 --solvers central,lmi,lmi-central,riccati
--timeout 60 [--workers 1] [--json out.json]``.  ``riccati`` is skipped (and said
so) without Slycot.  The table printed per solver:

verified
    returned controller judged correct by the independent check;
refused invalid / accepted invalid
    invalid problems refused with a FlexjointError / answered with a controller;
clear error
    a FlexjointError on a valid problem;
wrong
    measured norm above ``(1 + 1e-3)`` times the reported γ, or an unstable loop;
crash
    any other exception; ``timeout``: no answer within ``--timeout`` s;
lb > achieved
    the solver's lower bound (``gamma_lower`` when the result has it, else
    ``gamma_opt``) above ``(1 + 1e-3)`` times a verified achieved norm of any
    solver (its own included) on the same problem.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import multiprocessing as mp
import os
import signal
import sys
import time
import traceback
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fuzzcheck  # noqa: E402
from fuzzgen import (  # noqa: E402
    PLANT_KINDS,
    Problem,
    build,
    check_zpk,
    generate,
    make_problem,
)

__all__ = [
    "ALL_SOLVERS",
    "FuzzRun",
    "Problem",
    "Worker",
    "format_table",
    "generate",
    "make_problem",
    "merge_runs",
    "recheck",
    "run_fuzz",
]

ALL_SOLVERS = ("central", "lmi", "lmi-central", "riccati")
#: Relative tolerance of "lower bound above an achieved norm".
LB_RTOL = 1e-3
STARTUP_TIMEOUT = 300.0


# --------------------------------------------------------------------------- worker


def _finite(x: Any) -> float | None:
    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def solve_one(pb: dict, solver: str) -> dict:
    """Call ``mixsyn`` on one problem (in the worker); a plain-data outcome."""
    import warnings

    from flexjoint.errors import FlexjointError
    from flexjoint.synthesis import mixsyn

    t0 = time.perf_counter()
    out: dict[str, Any] = {"solver": solver}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            args = [build(pb[k]) for k in ("G", "w1", "w2", "w3")]
            r = mixsyn(*args, solver=solver)
    except FlexjointError as exc:
        out.update(status="error", error=type(exc).__name__, message=str(exc).splitlines()[0])
    except Exception as exc:  # noqa: BLE001 - a crash is what we are counting
        tb = traceback.extract_tb(exc.__traceback__)
        where = f"{os.path.basename(tb[-1].filename)}:{tb[-1].lineno}" if tb else "?"
        out.update(
            status="crash",
            error=type(exc).__name__,
            message=f"{str(exc).splitlines()[0] if str(exc) else ''} [{where}]",
        )
    else:
        K = r.controller
        out.update(
            status="ok",
            K=[np.asarray(M, dtype=float).tolist() for M in (K.A, K.B, K.C, K.D)],
            gamma=float(r.gamma),
            gamma_opt=float(r.gamma_opt),
            gamma_lower=_finite(getattr(r, "gamma_lower", r.gamma_opt)),
            has_gamma_lower=hasattr(r, "gamma_lower"),
            gamma_lower_method=str(getattr(r, "gamma_lower_method", "")),
            notes=list(r.notes),
        )
    out["time"] = time.perf_counter() - t0
    return out


def _worker_main(conn: Any) -> None:
    import warnings

    warnings.simplefilter("ignore")
    import flexjoint.synthesis  # noqa: F401  (import cost paid before the first deadline)

    conn.send("ready")
    while True:
        try:
            msg = conn.recv()
        except EOFError:
            return
        if msg is None:
            return
        pb, solver = msg
        conn.send(solve_one(pb, solver))


class Worker:
    """A persistent solver process; :meth:`call` enforces a per-call deadline
    and replaces the process after a timeout or a death."""

    def __init__(self) -> None:
        self._ctx = mp.get_context("spawn")
        self.proc: Any = None
        self.conn: Any = None
        self._start()

    def _start(self) -> None:
        parent, child = self._ctx.Pipe()
        self.proc = self._ctx.Process(target=_worker_main, args=(child,), daemon=True)
        self.proc.start()
        child.close()
        self.conn = parent
        try:
            ok = parent.poll(STARTUP_TIMEOUT) and parent.recv() == "ready"
        except EOFError:
            ok = False
        if not ok:
            raise RuntimeError(
                "fuzz worker did not start (a script calling run_fuzz needs an "
                "`if __name__ == '__main__':` guard: workers are spawned)"
            )

    def _kill(self) -> None:
        if self.proc is not None and self.proc.is_alive():
            self.proc.kill()
        if self.proc is not None:
            self.proc.join(5)
        self.conn.close()

    def call(self, pb: dict, solver: str, timeout: float) -> dict:
        """``solve_one(pb, solver)`` in the worker, or a timeout/died record."""
        t0 = time.perf_counter()
        try:
            self.conn.send((pb, solver))
            ready = self.conn.poll(timeout)
            if ready:
                return self.conn.recv()
            status, msg = "timeout", f"no answer within {timeout:g} s"
        except (EOFError, OSError, BrokenPipeError) as exc:
            status, msg = "crash", f"worker process died ({type(exc).__name__})"
        self._kill()
        self._start()
        return {
            "solver": solver,
            "status": status,
            "error": status,
            "message": msg,
            "time": time.perf_counter() - t0,
        }

    def close(self) -> None:
        """Stop the process."""
        try:
            self.conn.send(None)
        except (OSError, BrokenPipeError):
            pass
        if self.proc is not None:
            self.proc.join(5)
        self._kill()


# --------------------------------------------------------------------------- runner


def _judge(pb: Problem, out: dict) -> dict:
    """Outcome category and the independent check of one call."""
    st = out["status"]
    if st in ("timeout", "crash"):
        return {**out, "outcome": st}
    if pb.invalid:
        if st == "error":
            return {**out, "outcome": "refused"}
        return {**out, "outcome": "accepted-invalid", "message": f"returned γ = {out['gamma']:.6g}"}
    if st == "error":
        return {**out, "outcome": "clear-error"}
    try:
        c = fuzzcheck.check_controller(
            check_zpk(pb.G),
            check_zpk(pb.w1),
            check_zpk(pb.w2),
            check_zpk(pb.w3),
            tuple(np.array(M, dtype=float) for M in out["K"]),
            out["gamma"],
        )
    except Exception as exc:  # noqa: BLE001 - a checker failure is reported, not hidden
        return {**out, "outcome": "check-failed", "check": f"{type(exc).__name__}: {exc}"}
    rec = {**out, "outcome": c.verdict, "check": asdict(c)}
    return rec


def run_problem(
    pb: Problem,
    solvers: tuple[str, ...],
    timeout: float,
    worker: Worker,
    limits: dict[str, int] | None = None,
) -> dict:
    """All solvers on one problem, judged; lower bounds compared across solvers.

    ``limits[solver] = m`` runs that solver only on problems with index < m.
    """
    pd = asdict(pb)
    res: dict[str, dict] = {}
    for s in solvers:
        if limits and s in limits and pb.index >= limits[s]:
            continue
        res[s] = _judge(pb, worker.call(pd, s, timeout))
    _lower_bounds(res)
    return {"problem": pd, "results": res}


def _lower_bounds(res: dict) -> None:
    """Mark each result whose lower bound exceeds a verified achieved norm."""
    achieved = [r["check"]["norm"] for r in res.values() if r["outcome"] == "verified"]
    best = min(achieved) if achieved else math.inf
    for r in res.values():
        lb = r.get("gamma_lower")
        r["lb_violation"] = bool(
            r["outcome"] in ("verified", "wrong") and lb is not None and lb > (1.0 + LB_RTOL) * best
        )
        r.pop("lb_ratio", None)
        if r["lb_violation"]:
            r["lb_ratio"] = lb / best


def recheck(run: FuzzRun, rerun: tuple[str, ...] = (), timeout: float = 60.0) -> FuzzRun:
    """Judge every stored controller again with the current checker, and solve
    again (current flexjoint, fresh worker) the problems where a solver had an
    outcome in ``rerun`` (e.g. ``("crash", "wrong")``).

    Parameters
    ----------
    run : FuzzRun
        Records with their controllers (``--json`` output).
    rerun : tuple of str
        Outcomes whose problems are solved again.
    timeout : float
        Per-call deadline of the re-solved calls (s).

    Returns
    -------
    FuzzRun
        The updated records; each re-solved one has ``"resolved": true``.
    """
    worker = None
    out = []
    try:
        for rec in run.records:
            pb = Problem(**rec["problem"])
            if any(r["outcome"] in rerun for r in rec["results"].values()):
                worker = worker or Worker()
                new = run_problem(pb, tuple(rec["results"]), timeout, worker)
                new["resolved"] = True
                out.append(new)
                continue
            res = {}
            for s, r in rec["results"].items():
                res[s] = _judge(pb, r) if "K" in r else r
            _lower_bounds(res)
            out.append({**rec, "results": res})
    finally:
        if worker is not None:
            worker.close()
    return FuzzRun(out, run.solvers, run.skipped, run.elapsed)


@dataclass
class FuzzRun:
    """Records of a fuzz run and the per-solver counts.

    Attributes
    ----------
    records : list of dict
        One per problem: ``{"problem": ..., "results": {solver: ...}}``.
    solvers : tuple of str
        Solvers run.
    skipped : dict
        Solver -> why it was not run.
    elapsed : float
        Wall time (s), measured under whatever load the machine had.
    """

    records: list
    solvers: tuple
    skipped: dict = field(default_factory=dict)
    elapsed: float = 0.0

    def counts(self, solver: str) -> Counter:
        """Outcome counts of one solver (plus ``lb``: lower-bound violations,
        ``n_valid`` and ``n_invalid``: the problems it was run on)."""
        c: Counter = Counter()
        for rec in self.records:
            r = rec["results"].get(solver)
            if r is None:
                continue
            c["n_invalid" if rec["problem"]["invalid"] else "n_valid"] += 1
            c[r["outcome"]] += 1
            c["lb"] += int(r.get("lb_violation", False))
        return c

    @property
    def n_invalid(self) -> int:
        """Number of invalid problems."""
        return sum(1 for r in self.records if r["problem"]["invalid"])

    def solved_by(self, solver: str) -> set:
        """Indices of the problems whose controller from ``solver`` was verified."""
        return {
            rec["problem"]["index"]
            for rec in self.records
            if rec["results"].get(solver, {}).get("outcome") == "verified"
        }

    def lmi_rate(self) -> tuple[int, int]:
        """(problems central and lmi both verified, problems central verified)."""
        ran = {rec["problem"]["index"] for rec in self.records if "lmi" in rec["results"]}
        c = self.solved_by("central") & ran
        return len(c & self.solved_by("lmi")), len(c)

    def failures(self, solver: str, outcomes: tuple[str, ...]) -> list[dict]:
        """Records of ``solver`` with an outcome in ``outcomes``."""
        out = []
        for rec in self.records:
            r = rec["results"].get(solver)
            if r is not None and r["outcome"] in outcomes:
                out.append({"problem": rec["problem"], **r})
        return out


def run_fuzz(
    n: int,
    seed: int = 0,
    solvers: tuple[str, ...] = ALL_SOLVERS,
    timeout: float = 60.0,
    workers: int = 1,
    problems: list[Problem] | None = None,
    progress: Any = None,
    limits: dict[str, int] | None = None,
) -> FuzzRun:
    """Run the fuzz set: ``n`` problems of ``seed`` (or the given ``problems``).

    Parameters
    ----------
    n, seed : int
        Size and seed of the set.
    solvers : tuple of str
        Solver names passed to ``mixsyn``; ``riccati`` is skipped without Slycot.
    timeout : float
        Per-call deadline (s).
    workers : int
        Worker processes (each runs whole problems).
    problems : list of Problem, optional
        Run these instead of ``generate(n, seed)``.
    progress : callable, optional
        Called with ``(done, total, partial)`` after each problem; ``partial``
        is a :class:`FuzzRun` whose unfinished records are ``None``.
    limits : dict, optional
        ``{solver: m}``: run that solver on the problems of index < m only.

    Returns
    -------
    FuzzRun
    """
    skipped = {}
    run = tuple(solvers)
    if "riccati" in run and importlib.util.find_spec("slycot") is None:
        skipped["riccati"] = "Slycot not installed"
        run = tuple(s for s in run if s != "riccati")
    pbs = problems if problems is not None else generate(n, seed)
    t0 = time.perf_counter()
    pool = [Worker() for _ in range(max(1, workers))]
    records: list = [None] * len(pbs)
    partial = FuzzRun(records, run, skipped)
    try:
        if len(pool) == 1:
            for i, pb in enumerate(pbs):
                records[i] = run_problem(pb, run, timeout, pool[0], limits)
                if progress:
                    partial.elapsed = time.perf_counter() - t0
                    progress(i + 1, len(pbs), partial)
        else:
            free = list(pool)
            import threading

            lock = threading.Lock()
            done = [0]

            def task(i: int) -> None:
                with lock:
                    w = free.pop()
                try:
                    records[i] = run_problem(pbs[i], run, timeout, w, limits)
                finally:
                    with lock:
                        free.append(w)
                        done[0] += 1
                        if progress:
                            partial.elapsed = time.perf_counter() - t0
                            progress(done[0], len(pbs), partial)

            with ThreadPoolExecutor(len(pool)) as ex:
                list(ex.map(task, range(len(pbs))))
    finally:
        for w in pool:
            w.close()
    return FuzzRun(records, run, skipped, time.perf_counter() - t0)


# --------------------------------------------------------------------------- report

COLUMNS = (
    ("verified", "verified"),
    ("refused", "refused invalid"),
    ("accepted-invalid", "accepted invalid"),
    ("clear-error", "clear error on valid"),
    ("wrong", "wrong"),
    ("crash", "crash"),
    ("timeout", "timeout"),
    ("lb", "lb > achieved"),
    ("check-failed", "check failed"),
)


def format_table(run: FuzzRun) -> str:
    """The per-solver table (markdown) and the notable failures."""
    n = len(run.records)
    ni = run.n_invalid
    lines = [
        f"{n} problems ({n - ni} valid, {ni} invalid), seed "
        f"{run.records[0]['problem']['seed'] if run.records else '-'}; "
        f"{run.elapsed:.0f} s wall (measured under load)",
        "",
        "| solver | " + " | ".join(h for _, h in COLUMNS) + " |",
        "|---|" + "---|" * len(COLUMNS),
    ]
    for s in run.solvers:
        c = run.counts(s)
        cells = []
        for key, _ in COLUMNS:
            v = c.get(key, 0)
            if key == "verified":
                cells.append(f"{v} of {c['n_valid']}")
            elif key == "refused":
                cells.append(f"{v} of {c['n_invalid']}")
            else:
                cells.append(str(v))
        lines.append(f"| {s} | " + " | ".join(cells) + " |")
    for s, why in run.skipped.items():
        lines.append(f"| {s} | skipped: {why} |" + " |" * (len(COLUMNS) - 1))
    if "central" in run.solvers and "lmi" in run.solvers:
        both, nc = run.lmi_rate()
        pct = 100.0 * both / nc if nc else float("nan")
        lines += ["", f"lmi verified on {both} of the {nc} problems central verified ({pct:.1f} %)"]
    for s in run.solvers:
        errs = Counter()
        for r in run.failures(s, ("clear-error",)):
            errs[f"{r['error']}: {r['message'][:90]}"] += 1
        if errs:
            lines += ["", f"{s}: most frequent errors on valid problems"]
            lines += [f"  {k:4d} x {m}" for m, k in errs.most_common(5)]
        bad = run.failures(s, ("wrong", "crash", "timeout", "accepted-invalid", "check-failed"))
        for r in bad[:10]:
            pbd = r["problem"]
            what = r.get("message") or (r.get("check") or {}).get("reason", r.get("check"))
            lines.append(
                f"  {s} {r['outcome']}: problem {pbd['index']} ({pbd['kind']}"
                f"{', invalid ' + pbd['invalid'] if pbd['invalid'] else ''}): {what}"
            )
        lbs = [r for r in run.failures(s, ("verified", "wrong")) if r.get("lb_violation")]
        for r in lbs[:5]:
            lines.append(
                f"  {s} lower bound {r['gamma_lower']:.6g} = {r['lb_ratio']:.4g} x the best "
                f"verified achieved norm: problem {r['problem']['index']} ({r['problem']['kind']})"
            )
    by_kind: dict = {}
    for rec in run.records:
        if rec["problem"]["invalid"]:
            continue
        row = by_kind.setdefault(rec["problem"]["kind"], Counter())
        row["n"] += 1
        for s, r in rec["results"].items():
            row[s] += int(r["outcome"] == "verified")
    lines += [
        "",
        "verified per plant class: | class | valid | " + " | ".join(run.solvers) + " |",
    ]
    for kind in PLANT_KINDS:
        if kind in by_kind:
            row = by_kind[kind]
            lines.append(
                f"| {kind} | {row['n']} | " + " | ".join(str(row[s]) for s in run.solvers) + " |"
            )
    return "\n".join(lines)


def _jsonable(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    return x


def main(argv: list[str] | None = None) -> int:
    """Command line (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000, help="number of problems (default 1000)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the problem set (default 0)")
    ap.add_argument("--start", type=int, default=0, help="index of the first problem (default 0)")
    ap.add_argument(
        "--merge",
        nargs="+",
        metavar="JSON",
        help="print the table of the records in these --json files (no solving)",
    )
    ap.add_argument(
        "--recheck",
        metavar="OUTCOMES",
        default=None,
        help="with --merge: judge the stored controllers again with the current checker and "
        "solve again the problems with these outcomes (e.g. crash,wrong; '' for none)",
    )
    ap.add_argument("--solvers", default=",".join(ALL_SOLVERS), help="comma-separated solvers")
    ap.add_argument("--timeout", type=float, default=60.0, help="per-call deadline in s")
    ap.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    ap.add_argument("--json", default=None, help="write the per-problem records here")
    ap.add_argument("--quiet", action="store_true", help="no progress lines")
    a = ap.parse_args(argv)
    if a.merge:
        run = merge_runs(a.merge)
        if a.recheck is not None:
            rerun = tuple(x for x in a.recheck.split(",") if x)
            run = recheck(run, rerun, a.timeout)
        print(format_table(run))
        if a.json:
            _write_json(a.json, run)
        return 0
    solvers = tuple(s.strip() for s in a.solvers.split(",") if s.strip())
    bad = [s for s in solvers if s not in ALL_SOLVERS]
    if bad or not solvers:
        ap.error(f"--solvers: unknown {bad}; choose from {','.join(ALL_SOLVERS)}")
    if a.n < 1 or a.timeout <= 0 or a.workers < 1 or a.start < 0:
        ap.error("--n and --workers must be >= 1, --start >= 0 and --timeout > 0")
    pbs = [make_problem(a.seed, i) for i in range(a.start, a.start + a.n)]

    last: list = [None]

    def progress(done: int, total: int, partial: FuzzRun) -> None:
        last[0] = partial
        if done % 25 == 0 or done == total:
            if not a.quiet:
                print(f"  {done}/{total} problems", file=sys.stderr, flush=True)
            if a.json:  # checkpoint: an interrupted run keeps what it did
                _write_json(a.json, _done(partial))

    def stop(_sig: int, _frame: Any) -> None:
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, stop)
    try:
        run = run_fuzz(a.n, a.seed, solvers, a.timeout, a.workers, problems=pbs, progress=progress)
    except KeyboardInterrupt:
        if last[0] is None:
            raise
        run = _done(last[0])
        print(f"interrupted: the first {len(run.records)} problems", file=sys.stderr)
    print(format_table(run))
    if a.json:
        _write_json(a.json, run)
    return 0


def merge_runs(paths: list[str]) -> FuzzRun:
    """One :class:`FuzzRun` from the records of several ``--json`` files
    (sorted by problem index; the elapsed times added).  Files may hold
    different problem ranges or different solvers (e.g. one run per solver):
    the results of one problem are joined, and the lower bounds are judged
    again across every solver of the joined record.

    Parameters
    ----------
    paths : list of str
        Files written by ``--json``.

    Returns
    -------
    FuzzRun
    """
    recs: dict = {}
    solvers: list[str] = []
    skipped: dict = {}
    elapsed = 0.0
    for p in paths:
        with open(p) as f:
            d = json.load(f)
        solvers += [s for s in d["solvers"] if s not in solvers]
        skipped.update(d["skipped"])
        elapsed += float(d["elapsed"])
        for r in d["records"]:
            r["problem"] = _unjson(r["problem"])
            key = (r["problem"]["seed"], r["problem"]["index"])
            if key in recs:
                recs[key]["results"].update(r["results"])
            else:
                recs[key] = r
    for r in recs.values():
        _lower_bounds(r["results"])
    return FuzzRun([recs[k] for k in sorted(recs)], tuple(solvers), skipped, elapsed)


def _unjson(x: Any) -> Any:
    """Undo :func:`_jsonable` on a problem spec ("nan", "inf" back to floats)."""
    if isinstance(x, str) and x in ("nan", "inf", "-inf"):
        return float(x)
    if isinstance(x, dict):
        return {k: _unjson(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_unjson(v) for v in x]
    return x


def _done(run: FuzzRun) -> FuzzRun:
    """The finished part of a run (records up to the first unfinished one)."""
    recs = []
    for r in run.records:
        if r is None:
            break
        recs.append(r)
    return FuzzRun(recs, run.solvers, run.skipped, run.elapsed)


def _write_json(path: str, run: FuzzRun) -> None:
    """The records as JSON, written atomically."""
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        data = {
            "solvers": run.solvers,
            "skipped": run.skipped,
            "elapsed": run.elapsed,
            "records": run.records,
        }
        json.dump(_jsonable(data), f, indent=1)
    os.replace(tmp, path)


if __name__ == "__main__":
    sys.exit(main())
