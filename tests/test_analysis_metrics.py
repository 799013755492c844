"""Tests of flexjoint.analysis.metrics (SPEC §8, claims (2.38), (4.16))."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.analysis.metrics import loop_margins, ramp_error, step_metrics, step_response_exact
from flexjoint.errors import InputError
from flexjoint.lti import zpk

ANALYTIC_RTOL = 1e-6  # closed-form reference values
SIM_RTOL = 1e-6  # dense uniform-grid simulation (python-control step_response)
CLAIM_RTOL = 0.01  # the study's printed claims, 3 significant digits


def quad_roots(b: float, c: float) -> np.ndarray:
    return np.roots([1.0, b, c])


def t_2_37() -> control.TransferFunction:
    # (2.37): 1.1365e5 (s^2+40.5s+5e4) / ((s+93.46)(s+67.2)(s+18.09)(s^2+42.7s+5.002e4))
    poles = np.concatenate([[-93.46, -67.2, -18.09], quad_roots(42.7, 5.002e4)])
    return zpk(1.1365e5, quad_roots(40.5, 5e4), poles)


def t_4_14() -> control.TransferFunction:
    # (4.14): 10398 (s+0.8279) / ((s+786.8)(s+12.58)(s+0.8697))
    return zpk(10398.0, [-0.8279], [-786.8, -12.58, -0.8697])


def dense_overshoot(T, t_end: float, n: int = 20_001) -> float:
    """Independent reference: python-control's step response on a dense uniform grid,
    relative to the DC gain."""
    t = np.linspace(0.0, t_end, n)
    y = np.squeeze(control.step_response(control.ss(T), t).outputs)
    return max(0.0, float(y.max()) / float(control.dcgain(T)) - 1.0)


@pytest.mark.parametrize("zeta", [0.1, 0.3, 0.5912, 0.8])
def test_second_order_overshoot_and_peak_time_analytic(zeta):
    wn = 3.0
    m = step_metrics(control.tf([wn**2], [1.0, 2 * zeta * wn, wn**2]))
    # analytic: overshoot exp(-pi zeta / sqrt(1 - zeta^2)), peak at pi / omega_d
    assert_allclose(
        m.overshoot, math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)), rtol=ANALYTIC_RTOL
    )
    assert_allclose(m.peak_time, math.pi / (wn * math.sqrt(1 - zeta**2)), rtol=ANALYTIC_RTOL)
    assert_allclose(m.final_value, 1.0, rtol=1e-12)


def test_first_order_rise_and_settling_analytic():
    tau = 0.37
    m = step_metrics(control.tf([2.0], [tau, 1.0]))
    # analytic: 10-90 % rise tau ln 9, settling tau ln(1/band)
    assert_allclose(m.rise_time, tau * math.log(9.0), rtol=ANALYTIC_RTOL)
    assert_allclose(m.settling_times[0.05], tau * math.log(20.0), rtol=ANALYTIC_RTOL)
    assert_allclose(m.settling_times[0.02], tau * math.log(50.0), rtol=ANALYTIC_RTOL)
    assert m.settling_time == m.settling_times[0.05]
    assert m.overshoot == 0.0 and math.isnan(m.peak_time)
    assert_allclose(m.final_value, 2.0, rtol=1e-12)


def test_chapter2_closed_loop_claim_2_38():
    # claim (2.38): overshoot 0 %, tr = 0.132 s for the printed closed loop (2.37)
    m = step_metrics(t_2_37())
    print(f"(2.37): tr = {m.rise_time:.5f} s, overshoot = {m.overshoot:.3e}")
    assert_allclose(m.rise_time, 0.132, rtol=CLAIM_RTOL)
    assert m.overshoot < 1e-3


def test_chapter4_doublet_overshoot_needs_long_horizon():
    # SPEC §8: the true overshoot of (4.14) is about 3.3 % (printed (4.16): 2.18 %)
    m = step_metrics(t_4_14())
    print(f"(4.14): overshoot = {100 * m.overshoot:.3f} %, tr = {m.rise_time:.4f} s")
    assert_allclose(m.overshoot, dense_overshoot(t_4_14(), 5.0), rtol=SIM_RTOL)
    assert 0.032 < m.overshoot < 0.034
    # a short horizon measured against its last sample underestimates it
    t = np.linspace(0.0, 1.0, 10_001)
    y = np.squeeze(control.step_response(control.ss(t_4_14()), t).outputs)
    assert y.max() / y[-1] - 1.0 < m.overshoot - 0.01


@pytest.mark.parametrize("zslow", [0.8e-3, 1.2e-3])
def test_slow_doublet_settling_and_overshoot(zslow):
    # T = (s+z)/(s+p) * wn^2/(s^2+2 zeta wn s+wn^2), p = 1e-3: the slow tail of the step
    # response is exactly (p - z)/p * c * exp(-p t), c = wn^2 / (p^2 - 2 zeta wn p + wn^2)
    p, wn, zeta = 1e-3, 100.0, 0.5
    T = zpk(1.0, [-zslow], [-p]) * control.tf([wn**2], [1.0, 2 * zeta * wn, wn**2])
    m = step_metrics(T)
    c = wn**2 / (p**2 - 2 * zeta * wn * p + wn**2)
    for band in (0.05, 0.02):
        expected = math.log(abs(p - zslow) * c / (band * zslow)) / p
        assert_allclose(m.settling_times[band], expected, rtol=ANALYTIC_RTOL)
    assert_allclose(m.overshoot, dense_overshoot(T, 0.2), rtol=SIM_RTOL)
    assert m.horizon >= 10.0 / p * (1 - 1e-9)


def test_step_response_exact_matches_analytic():
    t, y = step_response_exact(control.tf([1.0], [0.5, 1.0]), t_final=4.0)
    assert_allclose(y, 1.0 - np.exp(-t / 0.5), rtol=0, atol=1e-12)
    assert t[-1] == pytest.approx(4.0)


def test_short_t_final_reports_not_settled():
    m = step_metrics(control.tf([1.0], [1.0, 1.0]), t_final=2.0)
    assert math.isinf(m.settling_times[0.05]) and m.horizon == 2.0


def test_definitions_and_to_dict():
    m = step_metrics(control.tf([1.0], [1.0, 1.0]))
    assert "10 % to 90 %" in m.definitions["rise_time"]
    assert "DC gain" in m.definitions["final_value"]
    assert set(m.definitions) >= {"overshoot", "settling_time_5%", "settling_time_2%"}
    d = m.to_dict()
    assert d["settling_times"]["5%"] == m.settling_times[0.05]
    assert d["definitions"] == m.definitions


def test_unstable_closed_loop_raises_with_poles():
    with pytest.raises(InputError, match=r"unstable.*2\."):
        step_metrics(zpk(1.0, [], [2.0, -1.0]))


def test_step_metrics_bad_input_raises():
    with pytest.raises(InputError, match="zero DC gain"):
        step_metrics(zpk(1.0, [0.0], [-1.0, -2.0]))
    with pytest.raises(InputError, match="settling_bands"):
        step_metrics(control.tf([1.0], [1.0, 1.0]), settling_bands=(1.5,))
    with pytest.raises(InputError, match="t_final"):
        step_metrics(control.tf([1.0], [1.0, 1.0]), t_final=-1.0)


def test_ramp_error_type1_open_and_closed_loop():
    # L = 10 / (s (s + 2)): Kv = 5, e = R0 Kd / Kv
    L = zpk(10.0, [], [0.0, -2.0])
    r = ramp_error(L)
    assert r.system_type == 1
    assert_allclose([r.velocity_constant, r.error], [5.0, 0.2], rtol=1e-12)
    rc = ramp_error(control.feedback(control.ss(L), 1), closed_loop=True)
    assert rc.system_type == 1
    assert_allclose(rc.error, 0.2, rtol=1e-9)
    assert_allclose(ramp_error(L, R0=2.0, Kd=3.0).error, 1.2, rtol=1e-12)
    assert "Kv" in r.definitions["velocity_constant"] and r.to_dict()["error"] == r.error


def test_ramp_error_type0_and_type2():
    L0 = zpk(10.0, [], [-1.0, -2.0])
    assert ramp_error(L0).error == math.inf and ramp_error(L0).system_type == 0
    assert ramp_error(control.feedback(control.ss(L0), 1), closed_loop=True).error == math.inf
    L2 = zpk(10.0, [-1.0], [0.0, 0.0, -5.0])
    assert ramp_error(L2).error == 0.0 and ramp_error(L2).system_type == 2
    assert ramp_error(control.feedback(control.ss(L2), 1), closed_loop=True).error == 0.0


def test_ramp_error_unstable_raises():
    with pytest.raises(InputError, match="unstable"):
        ramp_error(zpk(100.0, [], [0.0, -1.0, -2.0]))


def test_loop_margins_prototype_analytic():
    # L = wn^2 / (s (s + 2 zeta wn)): wc = wn sqrt(sqrt(1+4 zeta^4) - 2 zeta^2),
    # PM = atan(2 zeta / sqrt(sqrt(1+4 zeta^4) - 2 zeta^2)), no phase crossover
    zeta, wn = 0.5912, 2.4797
    m = loop_margins(control.tf([wn**2], [1.0, 2 * zeta * wn, 0.0]))
    x = math.sqrt(math.sqrt(1 + 4 * zeta**4) - 2 * zeta**2)
    assert_allclose(m.omega_c, wn * x, rtol=ANALYTIC_RTOL)
    assert_allclose(m.gain_crossovers, [wn * x], rtol=ANALYTIC_RTOL)
    assert_allclose(m.phase_margin, math.degrees(math.atan(2 * zeta / x)), rtol=ANALYTIC_RTOL)
    assert m.gain_margin == math.inf


def test_loop_margins_gain_margin_analytic():
    # L = 100 / (s (s+1)(s+20)): phase crossover at sqrt(20), GM = 1*20*21/100 = 4.2
    m = loop_margins(zpk(100.0, [], [0.0, -1.0, -20.0]))
    assert_allclose(m.omega_pc, math.sqrt(20.0), rtol=ANALYTIC_RTOL)
    assert_allclose(m.gain_margin, 4.2, rtol=ANALYTIC_RTOL)
    assert_allclose(m.to_dict()["gain_margin_dB"], 20 * math.log10(4.2), rtol=ANALYTIC_RTOL)


def test_loop_margins_type1_state_space_has_no_spurious_phase_crossover():
    # (4.15): L = 10398 (s+0.8279) / (s (s+0.2439)(s+800)); its phase tends to -180 deg
    # from above and never crosses it, so GM = inf, for TF and (balanced) SS input alike
    L = zpk(10398.0, [-0.8279], [0.0, -0.2439, -800.0])
    for sys in (L, control.ss(L)):
        m = loop_margins(sys)
        assert m.gain_margin == math.inf
        assert len(m.gain_crossovers) == 1
        # independent crossover (root finding) agrees with stability_margins
        assert_allclose(m.omega_c, m.gain_crossovers[0], rtol=1e-9)
        assert_allclose(abs(L(1j * m.omega_c)), 1.0, rtol=1e-9)


def test_step_metrics_peak_two_nearly_equal_humps_takes_the_higher():
    # regression (found by benchmarks/sweep.py on 10,000 samples): a COMAU nested
    # loop whose response has two humps 9e-10 apart (0.3409 s and 0.3782 s); the
    # grid maximum sat on the lower one. Reference: the exact response
    # (expm of the augmented matrix) maximised around each hump.
    import scipy.linalg as sla
    from scipy.optimize import minimize_scalar

    from flexjoint.analysis.loops import LoopBlocks, nested_loop
    from flexjoint.models import load_parameter_set, motorlink_ss
    from flexjoint.study.printed import printed_tf

    q = load_parameter_set("comau_axis1").replace(
        Jm=0.013668929516140302, Jl=454.5500636056728, Kr=195.5248660052639, d=19334.869896477143
    )
    T = nested_loop(motorlink_ss(q), printed_tf("4.13"), printed_tf("4.23"), LoopBlocks(Kt=1.0536))
    m = step_metrics(T.position.T)
    A, B, C = (np.asarray(x) for x in (T.position.T.A, T.position.T.B, T.position.T.C))
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n] = A, B[:, 0]
    yf = float((-C @ np.linalg.solve(A, B))[0, 0])

    def y(t):
        return float((C @ sla.expm(M * t)[:n, n])[0]) / yf

    peaks = [-minimize_scalar(lambda t: -y(t), bounds=(t0 - 0.01, t0 + 0.01), method="bounded",
                              options={"xatol": 1e-12}).fun for t0 in (0.341, 0.378)]  # fmt: skip
    assert peaks[0] > peaks[1]  # the earlier hump is the higher one
    assert_allclose(m.overshoot, peaks[0] - 1.0, rtol=1e-8)  # exact maximum, refined


def test_loop_margins_ignores_a_round_off_phase_crossover():
    # the default design's velocity loop (its controller as written to controller.json):
    # python-control finds a "phase crossover" near 7e9 rad/s where |L| ~ 1e-16 (a
    # 307 dB gain margin); 1e3 x the loop's fastest root (800 rad/s) bounds the search
    from flexjoint.analysis.loops import velocity_loop
    from flexjoint.design.config import default_config

    Kv = zpk(
        283.65917008345195,
        [-0.0665955010501745, -0.6894384859684038, -56.18354410229665 + 157.86279187490825j,
         -56.18354410229665 - 157.86279187490825j],
        [0.0, -0.24390000000001252, -29.09135180016964 - 117.0463159977292j,
         -29.09135180016964 + 117.0463159977292j, -800.0],
    )  # fmt: skip
    cfg = default_config()
    from flexjoint.lti import minreal_ss

    L = minreal_ss(velocity_loop(cfg.velocity_plant(), Kv, cfg.blocks).L)  # as design.job
    raw = control.stability_margins(L)
    m = loop_margins(L)
    assert_allclose(m.omega_pc_limit, 800e3, rtol=1e-9)
    assert raw[3] > 1e9 and 20 * math.log10(raw[0]) > 250  # the round-off crossover
    assert m.gain_margin == math.inf and math.isnan(m.omega_pc)
    d = m.to_dict()
    assert d["phase_crossover"] == "none below 8e+05 rad/s" and d["gain_margin_dB"] == math.inf
    # a genuine crossover below the limit is kept: k/(s (s+1)^2) crosses at 1 rad/s
    m2 = loop_margins(zpk(0.5, [], [0.0, -1.0, -1.0]))
    assert_allclose(m2.omega_pc, 1.0, rtol=1e-9)  # analytic: arg = -90 - 2 atan(w) = -180
    assert_allclose(m2.gain_margin, 4.0, rtol=1e-9)  # 1/|L(j)| = 2/0.5


def test_crossover_grid_modal_form_has_the_exact_signs():
    # the modal grid only brackets the crossovers: its sign of log|L| must be the
    # exact solve's at every point (reference: lti.frequency_response)
    from flexjoint.analysis.metrics import _log_gain_on_grid
    from flexjoint.lti import frequency_response

    w = np.logspace(-3, 4, 20000)
    loops = [
        control.ss(control.tf([50.0], [1.0, 0.02, 100.0, 0.0])),  # a resonance at 10 rad/s
        control.ss(control.tf([1.0, 1.0], [1.0, 2.0, 1.0, 0.0])),  # a double pole: κ(V) huge
    ]
    rng = np.random.default_rng(3)
    loops += [control.rss(int(rng.integers(1, 10)), 1, 1) * 30.0 for _ in range(20)]
    for L in loops:
        with np.errstate(divide="ignore"):
            exact = np.sign(np.log(np.abs(frequency_response(L, w))))
            assert np.array_equal(np.sign(_log_gain_on_grid(L, w)), exact)


def test_crossover_grid_defective_matrix_uses_the_exact_solve(monkeypatch):
    from flexjoint.analysis import metrics

    L = control.ss([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], [[2.0, 0.0]], [[0.0]])  # 2/s^2
    calls: list[int] = []
    exact = metrics.frequency_response
    monkeypatch.setattr(
        metrics, "frequency_response", lambda s, x: calls.append(np.size(x)) or exact(s, x)
    )
    w = np.logspace(-2, 2, 101)
    assert_allclose(metrics._log_gain_on_grid(L, w), np.log(2.0 / w**2), rtol=1e-12, atol=1e-12)
    assert calls == [101]  # the Jordan block's V is singular: the whole grid exactly
