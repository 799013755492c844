"""Benchmark: the 55 s four-mass benchmark scenario, example PID, nominal plant.

Times flexjoint's exact piecewise-linear stepping (``flexjoint.benchmark.simulate``)
against a straightforward ``scipy.integrate.solve_ivp`` implementation of the
same run (``simulate_ivp``: one solve_ivp call per 0.5 ms ZOH interval on the
nonlinear model with ``gear_torque``, same disturbances, noise and delay), in
one process; prints seconds, real-time factors, the speed ratio and the largest
difference of the tool position between the two.

Run: ``python benchmarks/simulate.py [--repeat N] [--ivp-duration S] [--rtol R]``.
The solve_ivp run takes minutes for the full 55 s; ``--ivp-duration`` runs it
(and the comparison) on the first S seconds only and says so.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from flexjoint.benchmark.controllers import example_pid
from flexjoint.benchmark.scenario import make_scenario
from flexjoint.benchmark.simulate import nominal_model, simulate, simulate_ivp


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="repeats of the exact simulator")
    ap.add_argument("--ivp-duration", type=float, default=55.0, help="seconds for solve_ivp")
    ap.add_argument("--rtol", type=float, default=1e-8, help="solve_ivp rtol (atol = rtol/1000)")
    args = ap.parse_args()
    K, m = example_pid(), nominal_model()
    full = make_scenario(0)
    simulate(K, m, make_scenario(0, duration=0.1))  # generate the stepping loop once
    times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        fast = simulate(K, m, full)
        times.append(time.perf_counter() - t0)
    t_fast = statistics.median(times)
    print(
        f"exact stepping : {full.duration:.0f} s scenario in {t_fast:.3f} s "
        f"(median of {args.repeat}) = {full.duration / t_fast:.0f}x real time"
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


if __name__ == "__main__":
    main()
