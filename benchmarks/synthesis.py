"""Benchmark: one mixed-sensitivity design on the chapter-4 velocity problem.

Times (a) flexjoint's LMI solver (its γ-minimisation SDP alone, and the whole
verified design: γ refinement, controller reconstruction, verification),
(b) flexjoint's central (Glover–Doyle) controller on SciPy and its Riccati
solver via Slycot, and (c) python-control's ``hinfsyn`` (SLICOT
SB10AD, on the ε-regularised plant since it needs a regular problem), each
repeated a few times in one process; prints the median seconds, γ, and ratios
against python-control's ``hinfsyn``.

Run: ``python benchmarks/synthesis.py [--repeat N]``.  (b) and (c) are skipped
with a message when Slycot is missing.
"""

from __future__ import annotations

import argparse
import statistics
import time

import control
import numpy as np

from flexjoint.backends import have_slycot
from flexjoint.synthesis import hinfsyn, mixsyn_plant
from flexjoint.synthesis.riccati import DEFAULT_EPSILON, regularize


def ch4_plant():
    """G = 1.0536·Gp(4.3), W1mod, W2mod of (4.9), no control weight (docs/method.md#synthesis)."""
    Gp = control.tf(
        73.529 * np.array([1.0, 58.18, 1.455e4]), np.polymul([1.0, 0.3794], [1.0, 112.7, 2.808e4])
    )
    W1 = 0.73472 * control.tf([1.0, 2.857, 4.083], np.polymul([1.0, 0.0003], [1.0, 0.2439]))
    return mixsyn_plant(1.0536 * Gp, W1, None, 1 / 1.0487)


def _time(fn, repeat: int):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="repetitions per method (median)")
    args = ap.parse_args()
    P = ch4_plant()
    rows = []
    from flexjoint.synthesis import lmi

    def gamma_only():
        return lmi._gamma_lmi(lmi._scale(P), None)[0]

    t, g = _time(gamma_only, args.repeat)
    rows.append(("flexjoint LMI, gamma step only", t, g, float("nan")))
    t, r = _time(lambda: hinfsyn(P, solver="lmi"), args.repeat)
    rows.append(("flexjoint LMI (verified)", t, r.gamma_opt, r.gamma))
    t, r = _time(lambda: hinfsyn(P, solver="central"), args.repeat)
    rows.append(("flexjoint central, SciPy (verified)", t, r.gamma_opt, r.gamma))
    if not have_slycot():
        print("Slycot not installed: skipping the Riccati solver and python-control hinfsyn")
    else:
        t, r = _time(lambda: hinfsyn(P, solver="riccati"), args.repeat)
        rows.append(("flexjoint Riccati (verified)", t, r.gamma_opt, r.gamma))
        Pr, _ = regularize(P, DEFAULT_EPSILON)
        t, (_, cl, gam, _) = _time(lambda: control.hinfsyn(Pr.P, 1, 1), args.repeat)
        rows.append(("python-control hinfsyn (eps=1e-3)", t, gam, float("nan")))
    base = rows[-1][1] if rows[-1][0].startswith("python-control") else None
    print(f"chapter-4 velocity problem, {P.nstates} states, D12 = 0; median of {args.repeat}")
    print(f"{'method':36s} {'seconds':>9s} {'gamma_opt':>11s} {'achieved':>10s} {'ratio':>7s}")
    for name, t, g, ga in rows:
        ratio = f"{t / base:7.2f}" if base else "    n/a"
        print(f"{name:36s} {t:9.4f} {g:11.7f} {ga:10.6f} {ratio}")


if __name__ == "__main__":
    main()
