"""Benchmark: the 55 s four-mass benchmark scenario, example PID, nominal plant.

Times flexjoint's exact piecewise-linear stepping (``flexjoint.robot_benchmark.simulate``)
against a straightforward ``scipy.integrate.solve_ivp`` implementation of the
same run (``simulate_ivp``: one solve_ivp call per 0.5 ms ZOH interval on the
nonlinear model with ``gear_torque``, same disturbances, noise and delay), in
one process; prints seconds, real-time factors, the speed ratio and the largest
difference of the tool position between the two.

Also times the per-step reference loop (``method="step"``) and the whole
benchmark (``run_benchmark``: nominal, both model sets, both stability checks,
23 runs) for the example PID and, with ``--hinf``, for flexjoint's 14-state
H-infinity controller; wall and process time (``time.process_time``, this
process only: worker processes are reported separately).

Run: ``python benchmarks/simulate.py [--repeat N] [--ivp-duration S] [--rtol R]
[--hinf] [--no-benchmark]``. The solve_ivp run takes minutes for the full 55 s;
``--ivp-duration`` runs it (and the comparison) on the first S seconds only and
says so.
"""

from __future__ import annotations

import argparse
import resource
import statistics
import time

import numpy as np

from flexjoint.robot_benchmark.controllers import example_pid
from flexjoint.robot_benchmark.ivp import simulate_ivp
from flexjoint.robot_benchmark.scenario import make_scenario
from flexjoint.robot_benchmark.scoring import run_benchmark
from flexjoint.robot_benchmark.simulate import nominal_model, simulate


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _time_runs(K, m, sc, repeat: int, method: str) -> tuple[float, float, object]:
    """Median wall and process time of ``repeat`` runs, and the last result."""
    walls, procs = [], []
    for _ in range(repeat):
        t0, p0 = time.perf_counter(), time.process_time()
        r = simulate(K, m, sc, method=method)
        walls.append(time.perf_counter() - t0)
        procs.append(time.process_time() - p0)
    return statistics.median(walls), statistics.median(procs), r


def _time_benchmark(K, label: str) -> None:
    t0, p0, c0 = time.perf_counter(), time.process_time(), _children_cpu()
    r = run_benchmark(K)
    wall, proc, child = time.perf_counter() - t0, time.process_time() - p0, _children_cpu() - c0
    n_runs = len(r.stability_checks) + sum(len(g.models) for g in r.groups.values())
    total = f"{r.total:.2f}" if r.total is not None else "none"
    print(
        f"whole benchmark: {label}, {n_runs} runs in {wall:.2f} s wall "
        f"(process {proc:.2f} s + workers {child:.2f} s), total {total}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="repeats of the exact simulator")
    ap.add_argument("--ivp-duration", type=float, default=55.0, help="seconds for solve_ivp")
    ap.add_argument("--rtol", type=float, default=1e-8, help="solve_ivp rtol (atol = rtol/1000)")
    ap.add_argument(
        "--hinf", action="store_true", help="also time the H-inf controller's benchmark"
    )
    ap.add_argument("--no-benchmark", action="store_true", help="skip the whole-benchmark timing")
    args = ap.parse_args()
    K, m = example_pid(), nominal_model()
    full = make_scenario(0)
    simulate(K, m, make_scenario(0, duration=0.1))  # generate the stepping loop once
    simulate(K, m, make_scenario(0, duration=0.1), method="step")
    t_fast, p_fast, fast = _time_runs(K, m, full, args.repeat, "block")
    print(
        f"exact stepping : {full.duration:.0f} s scenario in {t_fast:.3f} s "
        f"(median of {args.repeat}; process {p_fast:.3f} s) "
        f"= {full.duration / t_fast:.0f}x real time"
    )
    t_step, p_step, step = _time_runs(K, m, full, max(1, args.repeat // 2), "step")
    dz_step = float(np.max(np.abs(fast.z - step.z)) / np.max(np.abs(step.z)))
    print(
        f"per-step loop  : {full.duration:.0f} s scenario in {t_step:.3f} s "
        f"(process {p_step:.3f} s; the reference, method='step'); "
        f"max |dz| / max |z| vs block stepping: {dz_step:.1e}"
    )
    sc = (
        full if args.ivp_duration >= full.duration else make_scenario(0, duration=args.ivp_duration)
    )
    t0 = time.perf_counter()
    ref = simulate_ivp(K, m, sc, rtol=args.rtol, atol=args.rtol * 1e-3, method="DOP853")
    t_ivp = time.perf_counter() - t0
    print(
        f"solve_ivp      : {sc.duration:.0f} s scenario in {t_ivp:.2f} s "
        f"(DOP853, rtol {args.rtol:g}) = {sc.duration / t_ivp:.2f}x real time"
    )
    per_fast, per_ivp = t_fast / full.duration, t_ivp / sc.duration
    print(f"speed ratio (per simulated second): {per_ivp / per_fast:.0f}x faster than solve_ivp")
    n = sc.n_steps + 1
    dz = float(np.max(np.abs(fast.z[:n] - ref.z)))
    print(
        f"max |z_exact - z_ivp| over {sc.duration:.0f} s: {dz:.3e} mm "
        f"(max |z| {np.abs(ref.z).max():.3f} mm)"
    )
    if not args.no_benchmark:
        _time_benchmark(K, "example PID")
        if args.hinf:
            from flexjoint.robot_benchmark.hinf_design import design_benchmark_controller

            _time_benchmark(
                design_benchmark_controller().controller, "H-inf loop shaping (14 states)"
            )


if __name__ == "__main__":
    main()
