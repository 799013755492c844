"""Benchmark: robustness sweep through the batch engine vs a plain per-sample loop.

The COMAU nested loop with the study's printed controllers (4.13)/(4.23),
``Kt = 1.0536`` (implied by (4.15)), and Jm ± 5 %, Jl ± 5 %, Kr ± 10 %,
d ± 30 % uncertain (Table 5.1 ranges), uniform random samples (seed 0).

1. ``--samples`` (default 10,000) samples through
   :func:`flexjoint.robustness.batch.evaluate`;
2. the plain loop — ``flexjoint.analysis.loops.nested_loop`` (python-control
   interconnection) + ``flexjoint.analysis.metrics.step_metrics`` per sample — on the
   same samples (about 3 minutes for 10,000; ``--loop-samples M`` times only
   the first M and extrapolates linearly, printed as such); the largest
   relative difference of every metric between the two;
3. ``--million`` (default 1,000,000; 0 skips) samples, chunked, generated
   block by block, with the peak resident set size (``resource.getrusage``).

Run: ``python benchmarks/sweep.py [--samples N] [--loop-samples M] [--million K] [--threads T]``
(about 4 minutes in all on 2 cores).
"""

from __future__ import annotations

import argparse
import os
import resource
import time

import numpy as np

from flexjoint.analysis.loops import LoopBlocks, nested_loop
from flexjoint.analysis.metrics import step_metrics
from flexjoint.models import load_parameter_set, motorlink_ss
from flexjoint.robustness import UncertainBox, random_samples
from flexjoint.robustness.batch import evaluate
from flexjoint.study.printed import printed_tf

KT = 1.0536
SPEC = {"Jm": {"rel": 0.05}, "Jl": {"rel": 0.05}, "Kr": {"rel": 0.10}, "d": {"rel": 0.30}}
PLANT = ("Jm", "Jl", "fm", "f", "K", "Kr", "d")


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: kB


def _loop(values, idx, Kv, Kp, p):
    out = {"overshoot": [], "rise_time": [], "settling_time": [], "final_value": [], "stable": []}
    for i in idx:
        q = p.replace(**{k: float(values[k][i]) for k in PLANT})
        nl = nested_loop(motorlink_ss(q), Kv, Kp, LoopBlocks(Kt=float(values["Kt"][i])))
        out["stable"].append(nl.stable)
        if not nl.stable:
            for k in ("overshoot", "rise_time", "settling_time", "final_value"):
                out[k].append(np.nan)
            continue
        m = step_metrics(nl.position.T)
        out["overshoot"].append(m.overshoot)
        out["rise_time"].append(m.rise_time)
        out["settling_time"].append(m.settling_times[0.05])
        out["final_value"].append(m.final_value)
    return {k: np.asarray(v) for k, v in out.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=10_000)
    ap.add_argument("--loop-samples", type=int, default=None, help="loop samples (default: all)")
    ap.add_argument("--million", type=int, default=1_000_000)
    ap.add_argument("--threads", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--chunk", type=int, default=2000)
    ap.add_argument(
        "--processes",
        type=int,
        default=1,
        help="worker processes for the 1e6 run (default: threads)",
    )
    args = ap.parse_args()

    p = load_parameter_set("comau_axis1")
    Kv, Kp = printed_tf("4.13"), printed_tf("4.23")
    box = UncertainBox.from_spec(p, KT, SPEC)
    print("box:", "; ".join(box.describe()))
    print(f"cpus: {os.cpu_count()}, threads used: {args.threads}, chunk: {args.chunk}")
    s = random_samples(box, args.samples, seed=0)

    evaluate({k: v[:50] for k, v in s.values.items()}, Kv, Kp)  # warm-up (imports, caches)
    t0 = time.perf_counter()
    r1 = evaluate(s.values, Kv, Kp, chunk=args.chunk, threads=1)
    tb1 = time.perf_counter() - t0
    t0 = time.perf_counter()
    r = evaluate(s.values, Kv, Kp, chunk=args.chunk, threads=args.threads)
    tb = time.perf_counter() - t0
    assert np.array_equal(r1.rise_time, r.rise_time, equal_nan=True)  # threads change nothing
    print(
        f"batch engine, {args.samples} samples: {tb1:.3f} s on 1 thread, "
        f"{tb:.3f} s on {args.threads} threads ({1e6 * tb / args.samples:.1f} us/sample); "
        f"stable {int(r.stable.sum())}/{r.n}, expm fallback {int(r.fallback.sum())}"
    )

    m = args.samples if args.loop_samples is None else min(args.loop_samples, args.samples)
    idx = np.arange(m)
    t0 = time.perf_counter()
    ref = _loop(s.values, idx, Kv, Kp, p)
    tl = time.perf_counter() - t0
    tl_full = tl * args.samples / m
    if m == args.samples:
        print(
            f"plain loop (nested_loop + step_metrics), {m} samples: {tl:.1f} s "
            f"({1e3 * tl / m:.2f} ms/sample)"
        )
    else:
        print(
            f"plain loop (nested_loop + step_metrics), timed on {m} samples: {tl:.3f} s "
            f"({1e3 * tl / m:.2f} ms/sample); EXTRAPOLATED to {args.samples}: {tl_full:.1f} s"
        )
    print(
        f"speed-up: {tl_full / tb1:.0f}x (1 thread), {tl_full / tb:.0f}x ({args.threads} threads)"
    )
    assert np.array_equal(ref["stable"], r.stable[idx] & r.velocity_stable[idx])
    got = {
        "overshoot": r.overshoot[idx],
        "rise_time": r.rise_time[idx],
        "settling_time": r.settling_time[idx],
        "final_value": r.final_value[idx],
    }
    for k, v in got.items():
        a, b = v, ref[k]
        ok = np.isfinite(b)
        rel = np.abs(a[ok] - b[ok]) / np.maximum(np.abs(b[ok]), 1e-300)
        print(f"  largest relative difference, {k}: {rel.max():.2e}")
    print(
        "ranges over the batch: overshoot "
        f"[{np.nanmin(r.overshoot):.4g}, {np.nanmax(r.overshoot):.4g}], rise time "
        f"[{np.nanmin(r.rise_time):.4g}, {np.nanmax(r.rise_time):.4g}] s, settling (5 %) "
        f"[{np.nanmin(r.settling_time):.4g}, {np.nanmax(r.settling_time):.4g}] s"
    )

    if args.million > 0:
        n = args.million
        block = 100_000
        t0 = time.perf_counter()
        worst_ov, rise_lo, rise_hi, fb, unstable = 0.0, np.inf, 0.0, 0, 0
        for b0 in range(0, n, block):
            sb = random_samples(box, min(block, n - b0), seed=1000 + b0 // block)
            rb = evaluate(
                sb.values,
                Kv,
                Kp,
                chunk=args.chunk,
                threads=args.threads,
                processes=args.processes,
            )
            worst_ov = max(worst_ov, float(np.nanmax(rb.overshoot)))
            rise_lo = min(rise_lo, float(np.nanmin(rb.rise_time)))
            rise_hi = max(rise_hi, float(np.nanmax(rb.rise_time)))
            fb += int(rb.fallback.sum())
            unstable += int((~rb.stable).sum())
        tm = time.perf_counter() - t0
        print(
            f"{n} samples (blocks of {block}, chunks of {args.chunk}, "
            f"{args.threads} threads, {args.processes} processes): "
            f"{tm:.1f} s ({1e6 * tm / n:.1f} us/sample); unstable {unstable}, fallback {fb}; "
            f"max overshoot {worst_ov:.4g}, rise time [{rise_lo:.4g}, {rise_hi:.4g}] s"
        )
    print(f"peak RSS (this process): {_rss_mb():.0f} MB")
    if args.processes > 1:
        kids = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
        print(f"peak RSS of the largest worker process: {kids:.0f} MB")


if __name__ == "__main__":
    main()
