"""Benchmark: the stages of ``flexjoint schedule`` on the built-in default.

Times, in one process: the grid design (velocity designs at the study's three
inertias, the standard form, the position loop judged over the range, the
robust gain over the Table 5.1 box), the frozen check at 500 inertias with the
batch engine against the per-point python-control reference on the same
``--reference-points`` inertias (ratio printed), the box check, the
moving-inertia certificate, the moving-inertia runs, and the whole
``run_schedule``.

Run: ``python benchmarks/schedule.py [--reference-points N]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from flexjoint.robustness.uncertain import UncertainBox
from flexjoint.schedule.closed_loop import certify_schedule
from flexjoint.schedule.design import design_schedule
from flexjoint.schedule.frozen import frozen_check, frozen_check_reference
from flexjoint.schedule.job import (
    CERTIFICATE_GRID,
    CERTIFICATE_RTOL,
    TABLE51_BOX,
    robust_position_gain,
    run_schedule,
)


def _t(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference-points", type=int, default=40)
    args = ap.parse_args()
    sched, t_design = _t(lambda: design_schedule(None))
    print(f"grid design (3 velocity designs, standard form, position Kc): {t_design:.2f} s")
    box = UncertainBox.from_spec(sched.config.params, sched.config.blocks.Kt, TABLE51_BOX)
    sched, t_rob = _t(lambda: robust_position_gain(sched, box))
    print(f"robust position gain over the box: {t_rob:.2f} s (Kc = {sched.position.kc:.5g})")
    lo, hi = sched.settings.range
    jl = np.geomspace(lo, hi, args.reference_points)
    _, t_ref = _t(lambda: frozen_check_reference(sched, jl))
    _, t_b = _t(lambda: frozen_check(sched, jl))
    print(
        f"frozen check, {jl.size} inertias: batch {t_b:.3f} s, per-point python-control "
        f"reference {t_ref:.2f} s: ratio {t_ref / t_b:.1f}x"
    )
    f500, t500 = _t(lambda: frozen_check(sched))
    print(
        f"frozen check, 500 inertias (batch): {t500:.2f} s "
        f"({1e3 * t500 / 500:.2f} ms/inertia vs {1e3 * t_ref / jl.size:.1f} ms per-point)"
    )
    _, t_box = _t(lambda: frozen_check(sched, box=box))
    print(f"frozen check over the box, 64 corners x 9 inertias: {t_box:.2f} s")
    guess = (1 / lo - 1 / hi) / 4.0
    cert, t_cert = _t(
        lambda: certify_schedule(
            sched, rtol=CERTIFICATE_RTOL, curve=(0.0, 1.0), start=guess, grid=CERTIFICATE_GRID
        )
    )
    print(
        f"certificate: {t_cert:.2f} s ({cert.rate.solves if cert.rate else 1} LMI solves), "
        f"certified |p'| <= {cert.p_rate:.4g}, |dJl/dt| <= {cert.inertia_rate:.4g} kg m^2/s"
    )
    run, t_all = _t(run_schedule)
    stages = ", ".join(f"{k} {v:.1f} s" for k, v in run.timings.items())
    print(f"whole run_schedule: {t_all:.1f} s ({stages}); every check met: {run.passed}")
    del f500


if __name__ == "__main__":
    main()
