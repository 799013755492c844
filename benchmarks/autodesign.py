"""Wall time and synthesis runs of ``flexjoint autodesign``, beside the hand-tuned default.

(a) the chapter-4 specs at the nominal inertia only (no box), (b) the same over
the uncertainty box and the whole inertia range (the built-in problem).  The
four-mass benchmark (c) is not wired yet.  Times are measured under whatever
load the machine has, as wall and CPU time (the CPU time of this process is
the less load-dependent figure); the ratio to the hand-tuned design job (run in
the same process) is printed as well.

    PYTHONPATH=src python benchmarks/autodesign.py [--runs N]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

from flexjoint.analysis.loops import LoopBlocks
from flexjoint.autodesign.evaluate import evaluate_controllers
from flexjoint.autodesign.job import autodesign, check_set
from flexjoint.autodesign.search import objective
from flexjoint.autodesign.spec import default_autodesign
from flexjoint.design.config import default_config
from flexjoint.design.job import design_nested


def _line(name: str, worst: dict, seconds: float, cpu: float, runs: int | str) -> str:
    parts = ", ".join(f"{k} {v[0]:.3g}" for k, v in worst.items())
    return f"{name:28s} {seconds:7.1f} s wall {cpu:6.1f} s CPU  runs {runs!s:>3}  worst: {parts}"


def main() -> None:
    """Run the cases and print one line each."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=None, help="max synthesis runs per case")
    a = ap.parse_args()
    full = default_autodesign()
    if a.runs:
        full = replace(full, max_runs=a.runs)
    t, c = time.perf_counter(), time.process_time()
    d = design_nested(default_config())
    t_hand, c_hand = time.perf_counter() - t, time.process_time() - c
    wc = evaluate_controllers(
        check_set(full), d.velocity.controller.to_ss(), d.position.controller.to_ss(),
        LoopBlocks(Kt=full.kt),
    )  # fmt: skip
    viol, binding, worst = objective(full, wc)
    print(_line("hand-tuned default (design)", worst, t_hand, c_hand, 1) + f"  binding {binding}")
    nominal = replace(full, jl_min=full.params.Jl, jl_max=full.params.Jl, points=1, box={})
    for name, spec in (("(a) nominal inertia", nominal), ("(b) box + inertia range", full)):
        t, c = time.perf_counter(), time.process_time()
        r = autodesign(spec)
        dt, dc = time.perf_counter() - t, time.process_time() - c
        line = _line(f"autodesign {name}", r.worst, dt, dc, r.search.runs)
        print(line + f"  {r.statement[:60]}")
        print(f"{'':28s} ratio to the hand-tuned design job: {dt / t_hand:.2f} wall, "
              f"{dc / c_hand:.2f} CPU")  # fmt: skip
    print("(c) four-mass benchmark: not implemented")


if __name__ == "__main__":
    main()
