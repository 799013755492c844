"""The benchmark record's recipe, run with its search log and timings.

Runs ``flexjoint.robot_benchmark.record.best_record`` (rule-based start, a
deterministic coordinate search of the eight design constants against the
benchmark total, the final design; the recipe is the module docstring of
``flexjoint.robot_benchmark.record``), prints every design it scores, the
start's and the record's totals, the example PID's total of the same run and
the ratio. ``flexjoint benchmark --best`` runs the same recipe and writes the
controller file. Slow (about eleven minutes at the default budget under load):

    python benchmarks/benchmark_record.py [--budget 120] [--seed 0]
"""

from __future__ import annotations

import argparse
import time

from flexjoint.robot_benchmark.controllers import example_pid
from flexjoint.robot_benchmark.record import BUDGET, best_record
from flexjoint.robot_benchmark.scoring import run_benchmark


def main() -> None:
    """Run the recipe (arguments: module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--budget", type=int, default=BUDGET, help="designs scored at most")
    ap.add_argument("--seed", type=int, default=0, help="measurement-noise seed")
    a = ap.parse_args()
    t0 = time.perf_counter()
    pid = run_benchmark(example_pid(), seed=a.seed).total
    rec, s = best_record(budget=a.budget, seed=a.seed, progress=lambda m: print(m, flush=True))
    total = s.result.total
    ks = {k: round(g.K, 2) for k, g in s.result.groups.items()}
    print(f"start total {s.start_total:.2f}; record {total:.2f} {ks}")
    print(f"example PID total {pid:.2f}; record / PID = {total / pid:.4f} (goal <= 0.70)")
    print(f"constants: {rec.parameters}")
    print(f"{s.evals} designs on the active set, {s.full_runs} full benchmarks")
    print(f"{time.perf_counter() - t0:.0f} s (measured under load)")


if __name__ == "__main__":
    main()
