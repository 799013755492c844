"""`flexjoint schedule` end to end, its scheduled loop checked independently at 500 inertias.

The acceptance test of the schedule: across Jl in [122.08, 1647.77] on 500
log-spaced inertias the scheduled nested loop is stable with position overshoot
<= 1 %, link overshoot <= 1 % and position rise time <= 0.2 s, checked from the
controllers written by ``flexjoint schedule evaluate`` by a computation that
shares nothing with flexjoint: the plant rebuilt from the parameters in the
file with its own matrices, the controllers from their zpk data with
scipy.signal, the nested loop assembled by hand, the step response by expm.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.linalg as la
import scipy.signal as sig

from flexjoint.cli import main

pytestmark = pytest.mark.slow

JL_MIN, JL_MAX = 122.082355609927, 1647.77302847327
#: Inertias of the independent check (the issue asks for >= 500).
N_CHECK = 500
#: The position requirements of the default config and the link requirement.
OVERSHOOT_MAX, RISE_TIME_MAX, LINK_OVERSHOOT_MAX = 0.01, 0.2, 0.01


@pytest.fixture(scope="module")
def schedule_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("schedule")
    rc = main(["schedule", "--out", str(out), "--no-figures", "--quiet"])
    return rc, out


def _ss_from_zpk(rec):
    z = [complex(a, b) for a, b in rec["zeros"]]
    p = [complex(a, b) for a, b in rec["poles"]]
    mats = sig.zpk2ss(z, p, rec["gain"])
    return tuple(np.atleast_2d(np.real(m)) for m in mats)


def _nested(ctrl):
    """r -> (qm, Kr q): motor-link plant (4.1)-(4.2) in [qm, qm', q, q'], Gc_v, Gc_p."""
    par = ctrl["plant"]["parameters"]
    Jm, Jl, fm, f, K, Kr, d = (par[k] for k in ("Jm", "Jl", "fm", "f", "K", "Kr", "d"))
    Ap = np.array(
        [
            [0, 1, 0, 0],
            [-K / (Kr**2 * Jm), -(fm + d / Kr**2) / Jm, K / (Kr * Jm), d / (Kr * Jm)],
            [0, 0, 0, 1],
            [K / (Kr * Jl), d / (Kr * Jl), -K / Jl, -(f + d) / Jl],
        ]
    )
    Bp = np.array([[0.0], [1 / Jm], [0], [0]])
    Av, Bv, Cv, Dv = _ss_from_zpk(ctrl["velocity"]["zpk"])
    Aq, Bq, Cq, Dq = _ss_from_zpk(ctrl["position"]["zpk"])
    b = ctrl["blocks"]
    kt, h, gr = b["Kt"], b["Gs"] * b["Gf"], b["Gr"]
    n1, n2, n3 = 4, Av.shape[0], Aq.shape[0]
    n = n1 + n2 + n3
    cm = np.zeros((1, n))
    cm[0, 0] = 1.0
    cw = np.zeros((1, n))
    cw[0, 1] = 1.0
    xq = np.zeros((n3, n))
    xq[:, n1 + n2 :] = np.eye(n3)
    xv = np.zeros((n2, n))
    xv[:, n1 : n1 + n2] = np.eye(n2)
    # r_v = Cq xq + Dq (r - qm); e_v = Gr r_v - h qm'; u = Cv xv + Dv e_v; um = Kt u
    rv_x, rv_r = Cq @ xq - Dq @ cm, Dq
    ev_x, ev_r = gr * rv_x - h * cw, gr * rv_r
    u_x, u_r = Cv @ xv + Dv @ ev_x, Dv @ ev_r
    A = np.zeros((n, n))
    B = np.zeros((n, 1))
    A[:n1] = kt * Bp @ u_x
    A[:n1, :n1] += Ap
    B[:n1] = kt * Bp @ u_r
    A[n1 : n1 + n2] = Bv @ ev_x + Av @ xv
    B[n1 : n1 + n2] = Bv @ ev_r
    A[n1 + n2 :] = -Bq @ cm + Aq @ xq
    B[n1 + n2 :] = Bq
    C_link = np.zeros((1, n))
    C_link[0, 2] = Kr
    return A, B, cm, C_link


def _step(A, B, Cs, t_end=6.0, n=12001):
    _, (scale, _) = la.matrix_balance(A, permute=False, separate=True)
    A, B = A * scale[None, :] / scale[:, None], B / scale[:, None]
    Cs = [C * scale[None, :] for C in Cs]
    dt = t_end / (n - 1)
    M = la.expm(np.block([[A, B], [np.zeros((1, A.shape[0] + 1))]]) * dt)
    Phi, Gam = M[:-1, :-1], M[:-1, -1:]
    X = np.zeros((A.shape[0], n))
    x = np.zeros((A.shape[0], 1))
    for k in range(1, n):
        x = Phi @ x + Gam
        X[:, k] = x[:, 0]
    t = np.linspace(0.0, t_end, n)
    out = []
    for C in Cs:
        y = (C @ X)[0]
        yf = float(-(C @ la.solve(A, B))[0, 0])
        i90 = int(np.argmax(y >= 0.9 * yf))
        t10 = np.interp(0.1 * yf, y[: i90 + 1], t[: i90 + 1])
        t90 = np.interp(0.9 * yf, y[: i90 + 1], t[: i90 + 1])
        out.append((yf, max(0.0, (y.max() - yf) / yf), t90 - t10))
    return out


def test_schedule_default_run_meets_every_check(schedule_run):
    rc, out = schedule_run
    assert rc == 0
    rec = json.loads((out / "schedule.json").read_text())
    assert rec["format"] == "flexjoint.schedule" and rec["version"] == 1
    assert all(rec["verification"]["checks"].values())
    rows = (out / "frozen_check.csv").read_text().splitlines()
    assert len(rows) == 1 + 500


def test_scheduled_loop_meets_the_specs_at_500_inertias_independently(schedule_run, tmp_path):
    rc, out = schedule_run
    worst = {"overshoot": 0.0, "rise_time": 0.0, "link_overshoot": 0.0}
    for i, jl in enumerate(np.geomspace(JL_MIN, JL_MAX, N_CHECK)):
        d = tmp_path / f"e{i}"
        argv = ["schedule", "evaluate", str(out / "schedule.json"), "--jl", repr(float(jl))]
        assert main([*argv, "--out", str(d)]) == 0
        ctrl = json.loads((d / "controller.json").read_text())
        A, B, C_qm, C_link = _nested(ctrl)
        assert np.max(np.linalg.eigvals(A).real) < 0, f"unstable at Jl = {jl}"
        (yf, os_, tr), (lf, los, _) = _step(A, B, [C_qm, C_link])
        np.testing.assert_allclose([yf, lf], 1.0, rtol=1e-6)  # type 1: unit final values
        worst = {
            "overshoot": max(worst["overshoot"], os_),
            "rise_time": max(worst["rise_time"], tr),
            "link_overshoot": max(worst["link_overshoot"], los),
        }
    print(f"independent check over {N_CHECK} inertias: worst {worst}")
    assert worst["overshoot"] <= OVERSHOOT_MAX
    assert worst["rise_time"] <= RISE_TIME_MAX
    assert worst["link_overshoot"] <= LINK_OVERSHOOT_MAX
