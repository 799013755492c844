"""Wall time and synthesis runs of ``flexjoint autodesign``, beside the hand-tuned default.

(a) the chapter-4 specs at the nominal inertia only (no box), (b) the same over
the uncertainty box and the whole inertia range (the built-in problem), (c)
the four-mass robot-axis benchmark with its requirements as specs
(:func:`flexjoint.autodesign.benchmark_case.autodesign_benchmark`), scored by
the benchmark scorer beside the hand-tuned H-infinity design and the example
PID.  Times are measured under whatever
load the machine has, as wall and CPU time (the CPU time of this process is
the less load-dependent figure); the ratio to the hand-tuned design job (run in
the same process) is printed as well.

    PYTHONPATH=src python benchmarks/autodesign.py [--runs N] [--only a,b,c] [--polish N]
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


def _scored(name: str, r, seconds: float, cpu: float, runs: int | str) -> str:
    g = {k: v.K for k, v in r.groups.items()}
    ts = {k: max(v.measures[f"Ts{i}"] for i in range(1, 5)) for k, v in r.groups.items()}
    noise = max(v.measures["torque_noise"] for v in r.groups.values())
    total = "none (a requirement missed)" if r.total is None else f"{r.total:.2f}"
    verdict = "all requirements met" if r.passed else "MISSED: " + "; ".join(r.misses[:3])
    return (
        f"{name:34s} {seconds:6.1f} s wall {cpu:6.1f} s CPU  runs {runs!s:>3}  total {total}  "
        + "K "
        + ", ".join(f"{k} {v:.2f}" if v is not None else f"{k} -" for k, v in g.items())
        + "  worst Ts "
        + ", ".join(f"{k} {v:.3g} s" for k, v in ts.items())
        + f"  torque noise {noise:.3g} N m  {verdict}"
    )


def _case_c(runs: int | None, polish: int) -> None:
    """(c): the four-mass benchmark, automatic beside hand-tuned and the example PID."""
    from flexjoint.autodesign.benchmark_case import autodesign_benchmark, benchmark_specs
    from flexjoint.robot_benchmark.controllers import example_pid
    from flexjoint.robot_benchmark.hinf_design import design_benchmark_controller
    from flexjoint.robot_benchmark.scoring import run_benchmark

    print("(c) four-mass benchmark (requirements: Ts < 3 s nominal/set 1, < 4 s set 2, "
          "torque noise < 5 N m, stable on all plants, +-20 N m saturation)")  # fmt: skip
    t, c = time.perf_counter(), time.process_time()
    pid = run_benchmark(example_pid())
    print(_scored("example PID (benchmark package)", pid, time.perf_counter() - t,
                  time.process_time() - c, 0))  # fmt: skip
    t, c = time.perf_counter(), time.process_time()
    hand = design_benchmark_controller()
    r_hand = run_benchmark(hand.controller)
    dt_h, dc_h = time.perf_counter() - t, time.process_time() - c
    print(_scored("hand-tuned H-inf (hinf_design)", r_hand, dt_h, dc_h, 1))
    t, c = time.perf_counter(), time.process_time()
    auto = autodesign_benchmark(benchmark_specs(max_runs=runs or 12), polish_runs=polish)
    dt, dc = time.perf_counter() - t, time.process_time() - c
    b = auto.best
    if b is not None and b.result is not None and b.stage == "full":
        print(_scored("autodesign (c)", b.result, dt, dc, auto.runs))
    print(f"{'':34s} {auto.statement}; runs to a requirement-meeting design "
          f"{auto.runs_to_met or 'none'}; ratio to the hand-tuned design + scoring: "
          f"{dt / dt_h:.2f} wall, {dc / max(dc_h, 1e-9):.2f} CPU")  # fmt: skip
    if b is not None:
        th = ", ".join(f"{k} {v:.4g}" for k, v in b.theta.items())
        print(f"{'':34s} shape {th}; gamma {b.gamma:.4g} (re-measured {b.gamma_check:.4g})")


def main() -> None:
    """Run the cases and print one line each."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=None, help="max synthesis runs per case")
    ap.add_argument("--only", default="a,b,c", help="cases to run, e.g. c")
    ap.add_argument("--polish", type=int, default=0, help="(c): runs after the first design "
                    "meeting every requirement, kept only if the total drops")  # fmt: skip
    a = ap.parse_args()
    cases = set(a.only.split(","))
    if "c" in cases:
        _case_c(a.runs, a.polish)
    if not cases & {"a", "b"}:
        return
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
        if name[1] not in cases:
            continue
        t, c = time.perf_counter(), time.process_time()
        r = autodesign(spec)
        dt, dc = time.perf_counter() - t, time.process_time() - c
        line = _line(f"autodesign {name}", r.worst, dt, dc, r.search.runs)
        print(line + f"  {r.statement[:60]}")
        print(f"{'':28s} ratio to the hand-tuned design job: {dt / t_hand:.2f} wall, "
              f"{dc / c_hand:.2f} CPU")  # fmt: skip
        if name[1] == "b" and r.design is not None:
            _wide_kt(spec, r.design)


def _wide_kt(spec, d) -> None:
    """The (b) controller on Table 5.1's wide Kt row (+-30 %), reported as measured.

    The built-in problem leaves that row out (Kt +-5 % instead); this checks the
    same written controllers on every corner of the box with Kt +-30 % at the
    range's ends and middle, plus the log-spaced inertias, and prints the
    worst value of every spec with its limit."""
    box = dict(spec.box)
    box["Kt"] = (0.7 * spec.kt, 1.3 * spec.kt)
    wide = replace(spec, box=box)
    ps = check_set(wide)
    wc = evaluate_controllers(ps, d.velocity.controller.to_ss(), d.position.controller.to_ss(),
                              LoopBlocks(Kt=spec.kt))  # fmt: skip
    viol, binding, worst = objective(wide, wc)
    verdict = "every spec met" if viol <= 0 else f"missed (binding {binding}, violation {viol:.3g})"
    print(f"{'':28s} Kt +-30 % row (as measured, {len(ps)} plants, linear checks): {verdict}")
    print(f"{'':28s}   " + ", ".join(f"{k} {v[0]:.4g}" for k, v in worst.items()))


if __name__ == "__main__":
    main()
