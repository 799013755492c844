"""Independent re-simulation of a benchmark controller file (numpy + scipy only).

Reads the controller JSON written by ``flexjoint benchmark --best`` (``dt``,
``ss``, optional ``antiwindup`` with ``gain`` and ``torque_limit``) with plain
``json`` and simulates the nominal four-mass robot axis with
``scipy.integrate.solve_ivp`` on the published equations and parameters of the
benchmark (Moberg, Öhr and Gunnarsson), written out here again: nothing is
imported from flexjoint, so the check does not share code with the scorer's
exact piecewise-linear simulator.

Loop: the measured motor angle delayed by 0.5 ms (one sample), no noise; the
controller ``x[k+1] = A x + B e + L (u_a - u)``, ``u = C x + D e``,
``e = -qm_measured``, ``u_a = clip(u, +-min(torque_limit, 20))``, held over the
sample. Measures: e1..e8 (peak-to-peak tool position, mm), Ts1..Ts4 (settling
into +-0.1 mm), max |u|, as defined by the benchmark.

    python benchmarks/benchmark_record_check.py CONTROLLER.json [--until 55]
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

TS = 0.5e-3
LIMIT = 20.0
# nominal parameters (motor-side radians)
JM, JA1, JA2, JA3 = 0.005, 0.002, 0.02, 0.02
K1, K2, K3 = 100.0, 110.0, 80.0
K1_LOW = K1 / 6.0
D1, D2, D3 = 0.08, 0.06, 0.08
FM, FA1, FA2, FA3 = 0.006, 0.001, 0.001, 0.001
BREAK = 0.064  # rad, where the gear reaches k1
WINDOWS = ((0, 5), (5, 10.5), (10.5, 16.5), (16.5, 25), (27, 32), (32, 37), (37, 43), (43, 55))
SETTLE = ((0.5, 5), (6, 10.5), (27.5, 32), (32.5, 37))


def gear(x: float) -> float:
    """Odd piecewise-linear gear torque: slopes k1_low .. k1 in 4 segments to BREAK, then k1."""
    a = abs(x)
    w = BREAK / 4.0
    tau, edge = 0.0, 0.0
    for i in range(4):
        slope = K1_LOW + i * (K1 - K1_LOW) / 4.0
        if a <= edge + w:
            return math.copysign(tau + slope * (a - edge), x)
        tau += slope * w
        edge += w
    return math.copysign(tau + K1 * (a - edge), x)


def _chirp(t: float, t1: float, t2: float) -> float:
    if not t1 <= t < t2:
        return 0.0
    s = t - t1
    return 1.5 * math.sin(s * (2 * math.pi * 15.0 + math.pi * (2.0 - 15.0) * s / (t2 - t1)))


def disturbances(t: float) -> tuple[float, float]:
    """Motor and tool disturbance torques of the 55 s scenario."""
    wm = 3.5 * (5 <= t < 5.5) + 3.5 * (6 <= t < 25) + 7.0 * (t >= 25) + 4.5 * (32 <= t < 32.5)
    wm += _chirp(t, 16.5, 21.5) + _chirp(t, 43.0, 48.0)
    wa = 5.0 * (0 <= t < 0.5) - 7.0 * (t >= 25) + 5.0 * (27 <= t < 27.5)
    wa += _chirp(t, 10.5, 15.5) + _chirp(t, 37.0, 42.0)
    return float(wm), float(wa)


def rhs(t: float, x: np.ndarray, u: float) -> list[float]:
    """The four-mass equations (positions qm, qa1, qa2, qa3, then their rates)."""
    qm, q1, q2, q3, vm, v1, v2, v3 = x
    wm, wa = disturbances(t)
    tg = gear(qm - q1) + D1 * (vm - v1)
    t2 = K2 * (q1 - q2) + D2 * (v1 - v2)
    t3 = K3 * (q2 - q3) + D3 * (v2 - v3)
    return [
        vm,
        v1,
        v2,
        v3,
        (u + wm - FM * vm - tg) / JM,
        (tg - FA1 * v1 - t2) / JA1,
        (t2 - FA2 * v2 - t3) / JA2,
        (t3 - FA3 * v3 + wa) / JA3,
    ]


def load(path: Path) -> dict:
    """Controller matrices, anti-windup gain and limit from the JSON file."""
    data = json.loads(Path(path).read_text(encoding="utf-8"))
    ss = data["ss"]
    A = np.array(ss["A"], float)
    n = A.shape[0]
    aw = data.get("antiwindup", {})
    return {
        "A": A,
        "B": np.array(ss["B"], float).reshape(n),
        "C": np.array(ss["C"], float).reshape(n),
        "D": float(np.array(ss["D"], float).reshape(-1)[0]),
        "L": np.array(aw.get("gain", [0.0] * n), float).reshape(n),
        "limit": min(float(aw.get("torque_limit", LIMIT)), LIMIT),
    }


def simulate(ctrl: dict, until: float = 55.0, rtol: float = 1e-9) -> dict[str, np.ndarray]:
    """Closed-loop run, one ``solve_ivp`` (RK45) per sample; signals on the sample grid."""
    n = int(round(until / TS))
    x = np.zeros(8)
    xc = np.zeros(ctrl["A"].shape[0])
    y_prev = 0.0  # qm one sample ago (the 0.5 ms loop delay)
    t = np.arange(n + 1) * TS
    z = np.zeros(n + 1)
    u_out = np.zeros(n)
    for k in range(n):
        e = -y_prev
        u = float(ctrl["C"] @ xc) + ctrl["D"] * e
        ua = min(max(u, -ctrl["limit"]), ctrl["limit"])
        xc = ctrl["A"] @ xc + ctrl["B"] * e + ctrl["L"] * (ua - u)
        y_prev = x[0]
        # a sample interval never straddles a disturbance switch (all on the grid)
        sol = solve_ivp(rhs, (t[k], t[k + 1]), x, args=(ua,), rtol=rtol, atol=1e-12, method="RK45")
        x = sol.y[:, -1]
        z[k + 1] = (20.0 * x[1] + 600.0 * x[2] + 1530.0 * x[3]) / 220.0
        u_out[k] = ua
    return {"t": t, "z": z, "u": u_out}


def measures(run: dict[str, np.ndarray], tol: float = 0.1) -> dict[str, float]:
    """e1..e8, Ts1..Ts4 and max |u| of a run (the windows it covers)."""
    t, z, u = run["t"], run["z"], run["u"]
    out: dict[str, float] = {}
    for i, (a, b) in enumerate(WINDOWS, 1):
        if t[-1] >= b:
            m = (t >= a - TS / 2) & (t < b - TS / 2)
            out[f"e{i}"] = float(z[m].max() - z[m].min())
    for i, (a, b) in enumerate(SETTLE, 1):
        if t[-1] >= b:
            m = (t >= a - TS / 2) & (t < b - TS / 2)
            ref = z[m][-1] if i > 2 else 0.0
            outside = np.flatnonzero(np.abs(z[m] - ref) > tol)
            out[f"Ts{i}"] = float(t[m][outside[-1] + 1] - a) if outside.size else 0.0
    out["max_torque"] = float(np.max(np.abs(u)))
    return out


def main() -> None:
    """Command line: print the measures of the re-simulated nominal run."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("controller", type=Path)
    p.add_argument("--until", type=float, default=55.0, help="simulated time (s)")
    a = p.parse_args()
    m = measures(simulate(load(a.controller), until=a.until))
    print(json.dumps(m, indent=1))


if __name__ == "__main__":
    main()
