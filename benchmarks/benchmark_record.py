"""The search behind the benchmark record's constants (flexjoint.robot_benchmark.record.RECORD).

Seeded random search over the record's recipe (H-infinity loop shaping with the
example PID's shape, the controller's own torque limit, conditioning
anti-windup): each candidate is designed with
``flexjoint.robot_benchmark.record.design_record`` and scored on the nominal
model; those below ``--nominal-cut`` are scored on the whole benchmark. With
``--refine N``, N rounds of a coordinate search follow from the best point
(each constant multiplied or divided by :data:`STEPS`, the first improvement
kept), as was done for the record's constants. Prints one line per candidate
and the best total with the example PID's total of the same run and their
ratio. Slow (a full benchmark is 23 closed-loop runs of 55 s; about a minute
each under load):

    python benchmarks/benchmark_record.py --seed 7 --candidates 40 --refine 2
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from flexjoint.errors import FlexjointError
from flexjoint.robot_benchmark.controllers import example_pid
from flexjoint.robot_benchmark.record import RECORD, design_record
from flexjoint.robot_benchmark.scoring import run_benchmark

#: Search box: (low, high, log scale) per recipe constant.
BOX = {
    "gain": (1.0, 1.8, True),
    "ki_scale": (3.0, 12.0, True),
    "kp_scale": (0.7, 1.5, True),
    "kd_scale": (0.7, 1.2, True),
    "k1_factor": (0.25, 0.8, False),
    "damping_factor": (20.0, 80.0, True),
    "torque_limit": (7.6, 9.0, False),
}


#: Multiplicative steps of the coordinate search.
STEPS = {
    "gain": 1.1,
    "ki_scale": 1.15,
    "kp_scale": 1.1,
    "kd_scale": 1.08,
    "k1_factor": 1.08,
    "damping_factor": 1.2,
    "torque_limit": 1.025,
}


def candidate(rng: np.random.Generator) -> dict[str, float]:
    """One point of :data:`BOX`."""
    out = {}
    for k, (lo, hi, log) in BOX.items():
        out[k] = float(np.exp(rng.uniform(np.log(lo), np.log(hi))) if log else rng.uniform(lo, hi))
    return out


def score(p: dict[str, float], full: bool) -> tuple[float | None, dict]:
    """Nominal K (or the total with ``full``) of a candidate; None when it misses."""
    rec = design_record(**p)
    groups = ("nominal", "set1", "set2") if full else ("nominal",)
    r = run_benchmark(
        rec.controller,
        groups=groups,
        antiwindup=rec.antiwindup.gain,
        torque_limit=rec.torque_limit,
    )
    ks = {k: g.K for k, g in r.groups.items()}
    return (r.total if full else ks["nominal"]), {"K": ks, "misses": r.misses[:2]}


def main() -> None:
    """Run the search (arguments: module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--candidates", type=int, default=40)
    ap.add_argument("--nominal-cut", type=float, default=58.5)
    ap.add_argument("--refine", type=int, default=0, help="rounds of the coordinate search")
    a = ap.parse_args()
    rng = np.random.default_rng(a.seed)
    t0 = time.perf_counter()
    pid = run_benchmark(example_pid()).total
    best = (None, None)
    base = {k: RECORD[k] for k in BOX}
    for p in [base] + [candidate(rng) for _ in range(a.candidates)]:
        try:
            kn, info = score(p, full=False)
            total = None
            if kn is not None and (kn < a.nominal_cut or p is base):
                total, info = score(p, full=True)
        except FlexjointError as exc:  # e.g. a controller pole beyond Nyquist
            print(json.dumps(p), "rejected:", str(exc)[:80], flush=True)
            continue
        print(json.dumps({k: round(v, 4) for k, v in p.items()}), kn, total, info, flush=True)
        if total is not None and (best[0] is None or total < best[0]):
            best = (total, p)
    for _ in range(a.refine if best[1] is not None else 0):
        for k, f0 in STEPS.items():
            for f in (f0, 1.0 / f0):
                q = {**best[1], k: best[1][k] * f}
                if q["k1_factor"] > 1.0 or q["torque_limit"] > 20.0:
                    continue
                try:
                    total, info = score(q, full=True)
                except FlexjointError as exc:
                    print(json.dumps(q), "rejected:", str(exc)[:80], flush=True)
                    continue
                print(" refine", k, round(q[k], 4), total, info, flush=True)
                if total is not None and total < best[0]:
                    best = (total, q)
                    break
    print(f"example PID total {pid:.2f}; best {best[0]} ({best[0] / pid:.4f} x): {best[1]}")
    print(f"{time.perf_counter() - t0:.0f} s (measured under load)")


if __name__ == "__main__":
    main()
