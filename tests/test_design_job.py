"""The main job end to end: the built-in default design, checked independently.

The position-loop requirement (tr <= 0.2 s, overshoot <= 1 %) is verified from
``controller.json`` alone by an independent computation: the plant is rebuilt
from the COMAU parameters with its own matrices (not flexjoint.models), the
controllers from their zpk data with scipy.signal, the nested closed loop is
assembled by hand in state space and its step response computed with expm.
"""

from __future__ import annotations

import json
from pathlib import Path

import control
import numpy as np
import pytest
import scipy.linalg as la
import scipy.signal as sig
from numpy.testing import assert_allclose

from flexjoint.cli import main
from flexjoint.errors import FlexjointError, InputError

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("design")
    rc = main(["design", "--out", str(out), "--quiet"])
    return rc, out


def _ss_from_zpk(rec):
    z = [complex(a, b) for a, b in rec["zeros"]]
    p = [complex(a, b) for a, b in rec["poles"]]
    mats = sig.zpk2ss(z, p, rec["gain"])
    for m in mats:  # conjugate pairs give real polynomials up to rounding
        assert np.max(np.abs(np.imag(m)), initial=0.0) <= 1e-9 * max(1.0, np.max(np.abs(m)))
    return tuple(np.atleast_2d(np.real(m)) for m in mats)


def _plant(par):
    # (4.1)-(4.2): states [qm, qm', q, q'], input um
    Jm, Jl, fm, f, K, Kr, d = (par[k] for k in ("Jm", "Jl", "fm", "f", "K", "Kr", "d"))
    A = np.array(
        [
            [0, 1, 0, 0],
            [-K / (Kr**2 * Jm), -(fm + d / Kr**2) / Jm, K / (Kr * Jm), d / (Kr * Jm)],
            [0, 0, 0, 1],
            [K / (Kr * Jl), d / (Kr * Jl), -K / Jl, -(f + d) / Jl],
        ]
    )
    B = np.array([[0.0], [1 / Jm], [0], [0]])
    return A, B


def _nested(ctrl):
    """Closed loop r -> (qm, q) with every state: plant, Gc_v, Gc_p."""
    par = ctrl["plant"]["parameters"]
    Ap, Bp = _plant(par)
    Av, Bv, Cv, Dv = _ss_from_zpk(ctrl["velocity"]["zpk"])
    Aq, Bq, Cq, Dq = _ss_from_zpk(ctrl["position"]["zpk"])
    b = ctrl["blocks"]
    kt, h = b["Kt"], b["Gs"] * b["Gf"]
    cm = np.array([[1.0, 0, 0, 0]])  # qm
    cw = np.array([[0, 1.0, 0, 0]])  # qm'
    cl = np.array([[0, 0, 1.0, 0]])  # q
    n1, n2, n3 = Ap.shape[0], Av.shape[0], Aq.shape[0]
    # r_v = Cq xq + Dq (r - qm);  e_v = Gr r_v - h qm';  u = kt (Cv xv + Dv e_v)
    # write e_v = Ev_x x + Ev_r r with x = [xp, xv, xq]
    Gr = b["Gr"]
    rv_x = np.hstack([-Dq @ cm, np.zeros((1, n2)), Cq])
    rv_r = Dq
    ev_x = Gr * rv_x - h * np.hstack([cw, np.zeros((1, n2 + n3))])
    ev_r = Gr * rv_r
    u_x = kt * (np.hstack([np.zeros((1, n1)), Cv, np.zeros((1, n3))]) + Dv @ ev_x)
    u_r = kt * Dv @ ev_r
    A = np.zeros((n1 + n2 + n3, n1 + n2 + n3))
    Bm = np.zeros((n1 + n2 + n3, 1))
    A[:n1] = Bp @ u_x
    A[:n1, :n1] += Ap
    Bm[:n1] = Bp @ u_r
    A[n1 : n1 + n2] = Bv @ ev_x
    A[n1 : n1 + n2, n1 : n1 + n2] += Av
    Bm[n1 : n1 + n2] = Bv @ ev_r
    A[n1 + n2 :] = -Bq @ np.hstack([cm, np.zeros((1, n2 + n3))])
    A[n1 + n2 :, n1 + n2 :] += Aq
    Bm[n1 + n2 :] = Bq
    C_qm = np.hstack([cm, np.zeros((1, n2 + n3))])
    C_q = np.hstack([cl, np.zeros((1, n2 + n3))]) * par["Kr"]
    return A, Bm, C_qm, C_q


def _step_metrics(A, B, C, t_end=3.0, n=30001):
    # diagonal similarity (LAPACK gebal) so the stiff hand-built loop is well scaled
    _, (scale, _) = la.matrix_balance(A, permute=False, separate=True)
    A, B, C = A * scale[None, :] / scale[:, None], B / scale[:, None], C * scale[None, :]
    t = np.linspace(0, t_end, n)
    dt = t[1] - t[0]
    # exact ZOH-free step: x(k+1) = Phi x(k) + Gamma, from the augmented expm
    M = la.expm(np.block([[A, B], [np.zeros((1, A.shape[0] + 1))]]) * dt)
    Phi, Gam = M[: A.shape[0], : A.shape[0]], M[: A.shape[0], A.shape[0] :]
    x = np.zeros((A.shape[0], 1))
    y = np.empty(n)
    for k in range(n):
        y[k] = (C @ x)[0, 0]
        x = Phi @ x + Gam
    yf = float(-(C @ la.solve(A, B))[0, 0])
    overshoot = max(0.0, (y.max() - yf) / yf)
    t10 = np.interp(0.1 * yf, y[: np.argmax(y >= 0.9 * yf) + 1], t[: np.argmax(y >= 0.9 * yf) + 1])
    t90 = np.interp(0.9 * yf, y[: np.argmax(y >= 0.9 * yf) + 1], t[: np.argmax(y >= 0.9 * yf) + 1])
    return yf, overshoot, t90 - t10


def test_default_design_exits_zero_and_writes_outputs(default_run):
    rc, out = default_run
    assert rc == 0
    for name in (
        "controller.json",
        "metrics.json",
        "report.html",
        "step.svg",
        "nichols_position.svg",
    ):
        assert (out / name).is_file(), name
    assert not list(out.glob(".*.tmp"))  # atomic writes leave no temp files


def test_default_design_position_loop_meets_specs_independently(default_run):
    _, out = default_run
    ctrl = json.loads((out / "controller.json").read_text())
    A, B, C_qm, C_q = _nested(ctrl)
    ev = la.eigvals(A)
    assert np.all(ev.real < 0), "nested closed loop not internally stable"
    yf, overshoot, tr = _step_metrics(A, B, C_qm)
    np.testing.assert_allclose(yf, 1.0, rtol=1e-6)  # type-1 loop: unit final value
    assert tr <= 0.2, f"rise time {tr:.4f} s > 0.2 s"
    assert overshoot <= 0.01, f"overshoot {100 * overshoot:.3f} % > 1 %"
    # the independent numbers agree with what metrics.json reports
    met = json.loads((out / "metrics.json").read_text())
    # rtol 2e-3: the independent grid has 0.1 ms steps and linear interpolation
    np.testing.assert_allclose(tr, met["position"]["rise_time"], rtol=2e-3)
    np.testing.assert_allclose(overshoot, met["position"]["overshoot"], atol=2e-4)


def test_default_design_metrics_json_has_definitions_and_margins(default_run):
    _, out = default_run
    met = json.loads((out / "metrics.json").read_text())
    for loop in ("velocity", "position"):
        m = met[loop]
        for key in (
            "overshoot",
            "rise_time",
            "settling_time_5pct",
            "settling_time_2pct",
            "gamma",
            "crossover_frequency",
            "gain_margin_dB",
            "phase_margin_deg",
        ):
            assert key in m, (loop, key)
        assert m["passed"] is True
    assert "rise_time" in met["definitions"]
    assert "10 %" in met["definitions"]["rise_time"] or "10%" in met["definitions"]["rise_time"]
    # the position loop's fast_pole = 900 is not applied (its fastest pole is slower): said
    assert any("post.fast_pole = 900 not applied" in line for line in met["position"]["log"])


def test_default_design_controller_json_layout(default_run):
    _, out = default_run
    ctrl = json.loads((out / "controller.json").read_text())
    for loop in ("velocity", "position"):
        zpk = ctrl[loop]["zpk"]
        assert set(zpk) == {"gain", "zeros", "poles"}
        assert all(len(r) == 2 for r in zpk["zeros"] + zpk["poles"])
        ss = ctrl[loop]["ss"]
        assert set(ss) == {"A", "B", "C", "D"}
        # the ss and zpk records describe the same controller
        A, B, C, D = (np.array(ss[k], dtype=float) for k in "ABCD")
        Az, Bz, Cz, Dz = _ss_from_zpk(zpk)
        for w in (0.1, 10.0, 1000.0):
            g1 = (C @ la.solve(1j * w * np.eye(A.shape[0]) - A, B) + D)[0, 0]
            g2 = (Cz @ la.solve(1j * w * np.eye(Az.shape[0]) - Az, Bz) + Dz)[0, 0]
            np.testing.assert_allclose(g1, g2, rtol=1e-6)  # two realisations, one system
    assert ctrl["blocks"]["Kt"] == pytest.approx(1.0536)
    assert {"Kt", "Gs", "Gf"} <= set(ctrl["blocks"])


def test_default_design_link_output_settles_without_overshoot(default_run):
    _, out = default_run
    ctrl = json.loads((out / "controller.json").read_text())
    A, B, _, C_q = _nested(ctrl)
    yf, overshoot, tr = _step_metrics(A, B, C_q)
    np.testing.assert_allclose(yf, 1.0, rtol=1e-6)  # q = qm / Kr at rest
    assert overshoot <= 0.01


def test_design_nested_from_a_plant_equals_the_config_design():
    # the same problem given as a python-control plant and loop specs (no TOML,
    # no parameters) gives the same controllers as the config-driven design
    from flexjoint.design.config import default_config
    from flexjoint.design.job import design_nested

    cfg = default_config()
    a = design_nested(cfg)
    b = design_nested(
        plant=control.tf(cfg.velocity_plant()),
        velocity=cfg.velocity,
        position=cfg.position,
        blocks=cfg.blocks,
        link=cfg.link_plant(),
    )
    # link_scale defaults to 1 with a plant: give Gpl in motor units (x Kr)
    assert b.config.params is None and b.config.link_gain() == 1.0
    # same Kc to the bisection's resolution; same step metrics (rtol: the plant
    # passes through a transfer function and back, round-off level)
    assert_allclose(b.velocity.kc, a.velocity.kc, rtol=1e-9)
    assert_allclose(b.position.kc, a.position.kc, rtol=1e-6)
    assert_allclose(b.position.metrics.rise_time, a.position.metrics.rise_time, rtol=1e-5)
    assert_allclose(b.position.metrics.overshoot, a.position.metrics.overshoot, rtol=1e-4)


def test_design_nested_argument_errors():
    from flexjoint.design.config import default_config
    from flexjoint.design.job import design_nested

    cfg = default_config()
    with pytest.raises(InputError, match="plant"):
        design_nested()
    with pytest.raises(InputError, match="not both"):
        design_nested(cfg, plant=cfg.velocity_plant())
    with pytest.raises(InputError, match="plant: must be a python-control"):
        design_nested(plant="G", velocity=cfg.velocity, position=cfg.position)


#: A T-weight of 1e15 needs γ ≥ ~1e15 on the velocity loop, beyond the central
#: solver's γ search (2⁴⁰ times the feed-through bound): an infeasible design.
IMPOSSIBLE_W2 = "1e11"


def test_design_whose_synthesis_fails_raises_synthesis_error(tmp_path, capsys):
    import tomllib

    from flexjoint.design.config import default_config_text, parse_config
    from flexjoint.design.job import design_nested
    from flexjoint.errors import SynthesisError

    text = default_config_text().replace('W2 = "1/1.0487"', f'W2 = "{IMPOSSIBLE_W2}"', 1)
    assert IMPOSSIBLE_W2 in text
    # the type survives the loop context, so callers can catch it
    with pytest.raises(SynthesisError, match=r"^velocity loop synthesis \(central\): central: "):
        design_nested(parse_config(tomllib.loads(text)))
    # the CLI still prints one line and exits 2
    cfg = tmp_path / "impossible.toml"
    cfg.write_text(text, encoding="utf-8")
    rc = main(["design", str(cfg), "--out", str(tmp_path / "out"), "-q", "--no-figures"])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1
    assert err.startswith("error: velocity loop synthesis (central): central: no feasible γ")


#: metrics.json and controller.json of `flexjoint design` (the default), written
#: by the code of commit d30bbc652c99 (before the batched Kc search, the figures
#: drawn once and the lazy imports): the faster design must give the same numbers.
#: A later change that alters the design on purpose regenerates these two files
#: with `flexjoint design --out tests/data/design_default_baseline` and says so.
BASELINE_DIR = Path(__file__).parent / "data" / "design_default_baseline"


def _same_json(a, b, path, rtol=1e-9, atol=1e-12):
    """Strings and structure equal, numbers to rtol/atol (the acceptance of issue 12)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and list(a) == list(b), path
        for k in a:
            _same_json(a[k], b[k], f"{path}.{k}", rtol, atol)
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _same_json(x, y, f"{path}[{i}]", rtol, atol)
    elif isinstance(a, (int, float)) and not isinstance(a, bool):
        assert isinstance(b, (int, float)) and not isinstance(b, bool), path
        assert abs(a - b) <= atol + rtol * max(abs(a), abs(b)), (path, a, b)
    else:
        assert a == b, (path, a, b)


#: Deliberate changes since the baseline commit, each with its reason.  Issue 13
#: (hardening): phase crossovers beyond 1e3 x the loop's fastest root are
#: round-off and no longer give a gain margin; the velocity loop's 307 dB at
#: 7e9 rad/s becomes "none below 8e+05 rad/s" (gain margin None = infinite), and
#: the margins record gains the crossover limit and its definition.
CHANGED_SINCE_BASELINE = {
    "metrics.json.velocity.gain_margin_dB",
    "metrics.json.velocity.margins.gain_margin_dB",
    "metrics.json.velocity.margins.gain_margin",
    "metrics.json.velocity.margins.omega_pc",
    "metrics.json.velocity.margins.definitions.gain_margin",
    "metrics.json.position.margins.definitions.gain_margin",
    "metrics.json.definitions.gain_margin",
}
ADDED_SINCE_BASELINE = {"phase_crossover", "omega_pc_limit"}
#: Issue 13 (closed loops with margin): each loop's log gains two lines, the
#: synthesis loop's slowest pole with how its stability was decided, and the
#: output loop's slowest pole against the stated margin.
ADDED_LOG_LINES = (
    "synthesis closed loop: slowest pole",
    "velocity loop: slowest closed-loop pole",
    "position loop: slowest closed-loop pole",
)


def _without_changes(new, path=""):
    """``new`` with the deliberately added keys removed (see CHANGED_SINCE_BASELINE)."""
    if isinstance(new, dict):
        return {
            k: _without_changes(v, f"{path}.{k}")
            for k, v in new.items()
            if not (k in ADDED_SINCE_BASELINE and path.endswith((".margins", ".definitions")))
        }
    return new


def _drop(d, paths, path):
    if isinstance(d, list) and path.endswith(".log"):
        return [x for x in d if not (isinstance(x, str) and x.startswith(ADDED_LOG_LINES))]
    if isinstance(d, dict):
        return {
            k: _drop(v, paths, f"{path}.{k}") for k, v in d.items() if f"{path}.{k}" not in paths
        }
    return d


def test_default_design_outputs_equal_the_baseline_code(default_run):
    _, out = default_run
    for name in ("metrics.json", "controller.json"):
        base = json.loads((BASELINE_DIR / name).read_text())
        new = json.loads((out / name).read_text())
        _same_json(
            _drop(base, CHANGED_SINCE_BASELINE, name),
            _drop(_without_changes(new, name), CHANGED_SINCE_BASELINE, name),
            name,
        )
    # the deliberate changes themselves
    m = json.loads((out / "metrics.json").read_text())
    base = json.loads((BASELINE_DIR / "metrics.json").read_text())
    for loop in ("velocity", "position"):
        added = [x for x in m[loop]["log"] if x.startswith(ADDED_LOG_LINES)]
        assert len(added) == 2 and "stated margin 0.001 rad/s" in added[1], added
    assert m["velocity"]["margins"]["gain_margin"] is None  # infinite: no crossover below the limit
    assert m["velocity"]["margins"]["phase_crossover"].startswith("none below")
    assert (
        base["velocity"]["margins"]["omega_pc"] > 1e3 * m["velocity"]["margins"]["omega_pc_limit"]
    )
    # the position loop's real crossover (189 rad/s) is unchanged
    assert_allclose(  # same code path as the baseline: to the design's own 1e-9
        m["position"]["margins"]["gain_margin"],
        base["position"]["margins"]["gain_margin"],
        rtol=1e-9,
    )


def _config(**changes):
    """The default config mapping with dotted keys set (``None`` deletes)."""
    import copy
    import tomllib

    from flexjoint.design.config import default_config_text

    data = copy.deepcopy(tomllib.loads(default_config_text()))
    for path, value in changes.items():
        *parents, last = path.split(".")
        node = data
        for key in parents:
            node = node.setdefault(key, {})
        if value is None:
            node.pop(last, None)
        else:
            node[last] = value
    return data


def test_design_nested_with_weights_from_specs_is_the_printed_weights_design():
    # the velocity loop's weights derived from its specs (overshoot 10 %, tr 0.5 s,
    # ts 1.5 s, ramp error 1e-4; omega1 = 3e-4, omega3 = 15) are the study's
    # printed (4.6)/(4.9) weights, so the design equals the explicit-weights one
    from flexjoint.design.config import parse_config
    from flexjoint.design.job import design_nested

    cfg = parse_config(
        _config(
            **{
                "velocity.weights": "from_specs",
                "velocity.W1": None,
                "velocity.W2": None,
                "velocity.lambda": None,
                "velocity.specs": {
                    "overshoot": 0.1,
                    "rise_time": 0.5,
                    "settling_time": 1.5,
                    "ramp_error": 1e-4,
                },
                "velocity.omega1": 3e-4,
                "velocity.omega3": 15.0,
            }
        )
    )
    # (4.6) as printed: WS = 0.73472 (s^2 + 2.857 s + 4.083) / (s (s + 0.0003)),
    # lambda = 0.2439, W2mod = 1/1.0487; printed to 4-5 digits
    s = 1j * np.logspace(-3, 3, 13)
    ws = 0.73472 * (s**2 + 2.857 * s + 4.083) / (s * (s + 0.0003))
    got = np.array([complex(np.squeeze(cfg.velocity.W1(si))) for si in s])
    assert_allclose(got, ws, rtol=2e-4)
    assert_allclose(cfg.velocity.lam, 0.2439, rtol=2e-4)
    d = design_nested(cfg)
    ref = design_nested(parse_config(_config()))
    assert d.passed and ref.passed
    # same problem up to the printed digits: gamma and the step metrics agree closely
    assert_allclose(d.velocity.synthesis.gamma, ref.velocity.synthesis.gamma, rtol=1e-3)
    assert_allclose(d.velocity.kc, ref.velocity.kc, rtol=1e-9)  # kc = 1.2 fixed by the post step
    assert_allclose(d.position.metrics.rise_time, ref.position.metrics.rise_time, rtol=1e-2)
    assert d.position.metrics.overshoot <= 0.01  # the position requirement


@pytest.mark.xfail(
    strict=True,
    raises=FlexjointError,
    reason="the LMI controller of the default velocity problem has an unstable pole near "
    "+3.1e-4 rad/s, so the post-processing step 'integrator' refuses it (issue 13 item 3)",
)
def test_design_nested_with_the_lmi_solver():
    from flexjoint.design.config import parse_config
    from flexjoint.design.job import design_nested

    d = design_nested(parse_config(_config(**{"solver.name": "lmi"})))
    assert d.passed
    assert d.velocity.synthesis.solver == d.position.synthesis.solver == "lmi"
    assert d.position.metrics.overshoot <= 0.01 and d.position.metrics.rise_time <= 0.2


@pytest.mark.slycot
def test_design_with_the_riccati_solver_velocity_equals_central_position_refused():
    # SLICOT SB10AD and flexjoint's SciPy central solver compute the same
    # Glover-Doyle central controller of the same eps-regularised velocity problem
    from flexjoint.design.config import parse_config
    from flexjoint.design.job import design_nested, design_velocity
    from flexjoint.errors import SynthesisError

    vr = design_velocity(parse_config(_config(**{"solver.name": "riccati"})))
    vc = design_velocity(parse_config(_config()))
    assert vr.passed and vr.synthesis.solver == "riccati"
    assert_allclose(vr.synthesis.gamma, vc.synthesis.gamma, rtol=1e-6)
    assert_allclose(
        np.sort_complex(vr.controller.poles), np.sort_complex(vc.controller.poles), atol=1e-4
    )
    # the position loop's synthesis plant T_v/s has an integrator: SB10AD's rank
    # condition on [A - jwI, B1; C2, D21] fails; a clear error names loop and solver
    with pytest.raises(SynthesisError, match=r"^position loop synthesis \(riccati\): "):
        design_nested(parse_config(_config(**{"solver.name": "riccati"})))
