"""Benchmark: fixed-structure H-infinity against full order, wall time and gamma ratio.

Two problems, each tuned on several plants at once with
:func:`flexjoint.synthesis.structured.hinfstruct` and compared with the
full-order optimum ``gamma_opt`` of every plant (a lower bound for any
controller; the ratio ``gamma / max_i gamma_opt,i`` is printed):

1. the COMAU velocity loop (chapter-4 weights (4.9): ``W1mod`` on ``S``,
   ``1/Tp0`` on ``T``) at the three inertias of chapter 6, one PI x low-pass
   controller for all three, 10 seeded restarts (acceptance: ratio <= 1.25 in
   under 20 s).  The problem is singular (no weight on ``K S``): its infimum
   is approached by ever higher gain, and so the free tuner drives the
   low-pass corner to its bound; the second row bounds the corner at 800
   rad/s (the fast pole of (4.13)), the controller a drive can run;
2. the four-mass benchmark's four-block loop-shaping problem
   (``flexjoint.robot_benchmark.hinf_design``: the shaped plant
   ``Pade G_qm W1`` with the example-PID shaping weight) at three design gear
   stiffnesses (``k1_low = k1/6``, the design's ``0.4 k1``, ``k1``): a PID
   with derivative filter (the total controller ``-K_inf W1`` is the PID
   itself) against the 14-state full-order design there.

The full-order reference runs in the same process (the LMI solver on the
COMAU problem; the central solver on the four-block problem, where the LMI
solver does not converge).  Wall times are measured under whatever load the
machine carries; the CPU time of the tuning is printed beside them.

With ``--score`` the tuned PID, the example PID and the full-order design are
also scored by the benchmark itself (``flexjoint.robot_benchmark.scoring``).

Run: ``python benchmarks/structured.py [--restarts N] [--skip-fourmass] [--score]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from flexjoint.design.config import default_config
from flexjoint.design.structure import velocity_plants
from flexjoint.lti import hinf_norm
from flexjoint.robot_benchmark.hinf_design import DEFAULTS, PID_GAINS
from flexjoint.robot_benchmark.structured_design import K1_FACTORS, design_structured_pid
from flexjoint.synthesis import closed_loop, mixsyn_plant
from flexjoint.synthesis.structured import hinfstruct
from flexjoint.synthesis.tunable import PI, LowPass, Structure, series


def _row(name: str, r, wall: float) -> str:
    return (
        f"{name:44s} {r.gamma:9.5f} {max(r.gamma_opt):9.5f} {r.ratio:7.4f} "
        f"{wall:8.2f} {r.solve_time:8.2f} {r.solve_cpu_time:8.2f}  {r.structure.describe(r.x)}"
    )


def comau(restarts: int) -> list[str]:
    """PI x low-pass on the velocity loop at the three inertias of chapter 6."""
    cfg = default_config()
    jl, G, _ = velocity_plants(cfg)
    v = cfg.velocity
    plants = [mixsyn_plant(g, v.w1mod(), v.W3, v.W2) for g in G]
    rows = [f"COMAU velocity loop, weights (4.9), Jl = {', '.join(f'{j:.6g}' for j in jl)}"]
    for name, st in (
        ("PI x low-pass (free)", series(PI(), LowPass())),
        (
            "PI x low-pass, corner <= 800 rad/s",
            Structure(series(PI(), LowPass()), bounds={"lowpass.wc": (1.0, 800.0)}),
        ),
    ):
        t0 = time.perf_counter()
        r = hinfstruct(plants, st, restarts=restarts, seed=0)
        rows.append(_row(name, r, time.perf_counter() - t0))
        rows.append(
            f"{'':44s} per inertia gamma {', '.join(f'{g:.5f}' for g in r.gammas)}; "
            f"gamma_opt {', '.join(f'{g:.5f}' for g in r.gamma_opt)}; verified stable: "
            f"{all(x.stable for x in r.verifications)}; full order {r.compare_time:.2f} s"
        )
    return rows


def fourmass(restarts: int, score: bool) -> list[str]:
    """PID (total controller) in the benchmark's four-block problem at three stiffnesses."""
    t0 = time.perf_counter()
    d = design_structured_pid(restarts=restarts, seed=0)
    wall = time.perf_counter() - t0
    r = d.result
    rows = [
        "four-mass benchmark, four-block loop shaping (shaped by the example PID x "
        f"{DEFAULTS['gain']:g}), k1 x {', '.join(f'{f:.3g}' for f in K1_FACTORS)}"
    ]
    rows.append(_row("PID with derivative filter (4 parameters)", r, wall))
    st = r.structure
    c, g = DEFAULTS["gain"], PID_GAINS
    x0 = np.array([c * g["KP"], c * g["KI"], c * g["KD"], 1 / g["tau"]])
    K0 = st.controller(st.to_x(x0))
    g0 = [hinf_norm(closed_loop(P, K0)).value for P in r.plants]
    rows.append(
        f"{'':44s} per stiffness gamma {', '.join(f'{v:.4f}' for v in r.gammas)}; full-order "
        f"gamma_opt {', '.join(f'{v:.4f}' for v in r.gamma_opt)} (central; the full-order "
        f"design has 14 states); verified stable: {all(v.stable for v in r.verifications)}"
    )
    rows.append(
        f"{'':44s} the untuned example PID x {c:g} (restart 0's start): worst gamma "
        f"{max(g0):.4f}; {len(r.restarts)} restarts, spread 2 around it"
    )
    if score:
        from flexjoint.robot_benchmark.controllers import example_pid
        from flexjoint.robot_benchmark.hinf_design import design_benchmark_controller
        from flexjoint.robot_benchmark.scoring import run_benchmark

        d2 = design_structured_pid(
            restarts=restarts,
            seed=0,
            compare=False,
            delays=(0.75e-3, 2.25e-3),
            damping_factor=1.0,
            wd_max=1400.0,
        )
        rows.append(
            f"{'':44s} variant for the score: true damping, delays 0.75 and 2.25 ms, "
            f"wd <= 1400 rad/s: worst gamma {d2.result.gamma:.4f} over 6 plants, "
            + ", ".join(f"{k} = {v:.4g}" for k, v in d2.gains.items())
        )
        for name, K in (
            ("example PID", example_pid()),
            ("full-order H-infinity (14 states)", design_benchmark_controller().controller),
            ("tuned PID (structured)", d.controller),
            ("tuned PID, variant", d2.controller),
        ):
            t1 = time.perf_counter()
            b = run_benchmark(K)
            total = (
                f"n/a (missed: {'; '.join(b.misses[:3])})" if b.total is None else f"{b.total:.2f}"
            )
            rows.append(
                f"{'':44s} benchmark score, {name}: total {total}, passed {b.passed} "
                f"({time.perf_counter() - t1:.0f} s)"
            )
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--restarts", type=int, default=10, help="seeded restarts (default 10)")
    ap.add_argument("--fourmass-restarts", type=int, default=3, help="restarts, four-mass")
    ap.add_argument("--skip-fourmass", action="store_true", help="only the COMAU problem")
    ap.add_argument(
        "--score", action="store_true", help="also score the PIDs and the H-infinity design"
    )
    args = ap.parse_args()
    head = (
        f"{'problem / structure':44s} {'gamma':>9s} {'max gopt':>9s} {'ratio':>7s} "
        f"{'wall s':>8s} {'tune s':>8s} {'cpu s':>8s}  controller"
    )
    print(head)
    print("-" * len(head))
    for line in comau(args.restarts):
        print(line, flush=True)
    if not args.skip_fourmass:
        for line in fourmass(args.fourmass_restarts, args.score):
            print(line, flush=True)
    print(
        "gamma: worst case over the plants, re-measured (flexjoint.lti.hinf_norm on the "
        "state-space closed loop); ratio = gamma / max full-order gamma_opt; wall = tuning + "
        "full-order comparison, tune = the restarts alone (measured under load)"
    )


if __name__ == "__main__":
    main()
