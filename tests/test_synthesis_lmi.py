"""Tests of the LMI H-infinity solver (Gahinet–Apkarian), SPEC §5."""

from __future__ import annotations

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import InputError, SynthesisError, VerificationError
from flexjoint.lti import zpk
from flexjoint.synthesis import GeneralizedPlant, hinfsyn, mixsyn, mixsyn_plant
from flexjoint.synthesis import lmi as lmi_mod
from flexjoint.synthesis.result import SolverSolution
from flexjoint.synthesis.verify import NORM_RTOL

#: γ_opt of the chapter-4 velocity problem from prototyping (SPEC §5 notes, given
#: to 5 digits there: 0.95356); the LMI solver's accuracy is ~1e-7 relative.
CH4_GAMMA = 0.95356
GAMMA_RTOL = 1e-4


def test_lmi_ch4_singular_gamma_and_verification(ch4_problem):
    G, W1, W2 = ch4_problem
    r = mixsyn(G, W1, None, W2, solver="lmi", relax=1.02)
    print(
        f"\nLMI ch4: gamma_opt = {r.gamma_opt:.7f}, achieved = {r.gamma:.7f}, "
        f"solve {r.solve_time:.3f} s"
    )
    assert_allclose(r.gamma_opt, CH4_GAMMA, rtol=GAMMA_RTOL)  # SPEC §5 notes
    assert r.verification.stable and r.verification.passed
    # achieved norm (independent re-measurement) lies in [γ_opt, relax·γ_opt]
    assert r.gamma_opt * (1 - GAMMA_RTOL) <= r.gamma <= 1.02 * r.gamma_opt * (1 + NORM_RTOL)
    assert r.controller.nstates == 5  # full order n_K = n_P
    assert r.solver == "lmi"


@pytest.mark.parametrize("relax", [1.01, 1.05])
def test_lmi_ch4_relax_bounds_the_achieved_norm(relax, ch4_problem):
    G, W1, W2 = ch4_problem
    r = mixsyn(G, W1, None, W2, relax=relax)
    assert r.gamma <= relax * r.gamma_opt * (1 + NORM_RTOL)
    assert r.verification.gamma_bound == pytest.approx(relax * r.gamma_opt, rel=1e-12)


def test_lmi_user_gamma_below_optimum_raises(ch4_problem):
    G, W1, W2 = ch4_problem
    with pytest.raises(SynthesisError, match=r"no controller achieves ‖Tzw‖∞ < γ = 0.9"):
        mixsyn(G, W1, None, W2, gamma=0.9)


def test_lmi_user_gamma_above_optimum_meets_it(ch4_problem):
    G, W1, W2 = ch4_problem
    r = mixsyn(G, W1, None, W2, gamma=1.1)
    assert r.gamma <= 1.1 * (1 + NORM_RTOL)
    assert r.verification.passed


def test_hinfsyn_unstabilisable_plant_raises():
    # x' = x + w (unstable, not reachable from u); z = [x; u]; y = x + w
    P = GeneralizedPlant.from_ss(
        control.ss([[1.0]], [[1.0, 0.0]], [[1.0], [0.0], [1.0]], [[0, 0], [0, 1], [1, 0]]),
        nmeas=1,
        ncon=1,
    )
    with pytest.raises(SynthesisError, match="not stabilisable: the mode at 1"):
        hinfsyn(P)


def test_hinfsyn_bad_arguments_raise(ch4_problem):
    G, W1, W2 = ch4_problem
    P = mixsyn_plant(G, W1, None, W2)
    with pytest.raises(InputError, match=r"relax: must lie in \[1.0005, 2\]"):
        hinfsyn(P, relax=1.0)
    with pytest.raises(InputError, match="solver: must be 'lmi' or 'riccati'"):
        hinfsyn(P, solver="are")
    with pytest.raises(InputError, match="P: must be a GeneralizedPlant"):
        hinfsyn(P.P)


def test_lmi_biproper_plant_d22_nonzero():
    # G = (s + 2)/(s + 1) has D = 1, so D22 = -1; the solver absorbs it exactly
    G = zpk(1.0, [-2.0], [-1.0])
    W1 = zpk(0.5, [-1.0], [-1e-2])
    P = mixsyn_plant(G, W1, None, 0.5)
    assert P.partition()["D22"][0, 0] == -1.0
    r = hinfsyn(P)
    assert r.verification.passed
    assert any("D22" in n for n in r.notes)


def test_hinfsyn_failed_verification_is_raised(monkeypatch, ch4_problem):
    # a solver that returns a destabilising controller must never get through
    G, W1, W2 = ch4_problem
    P = mixsyn_plant(G, W1, None, W2)
    bad = SolverSolution(
        controller=control.ss([], [], [], [[-100.0]]),
        gamma_opt=0.95,
        gamma_design=0.97,
        solver_time=0.0,
        notes=(),
    )
    monkeypatch.setattr(lmi_mod, "solve_lmi", lambda *a, **k: bad)
    with pytest.raises(VerificationError, match="failed its own verification"):
        hinfsyn(P)


def test_lmi_result_summary_mentions_gammas(ch4_problem):
    G, W1, W2 = ch4_problem
    text = mixsyn(G, W1, None, W2).summary()
    assert "gamma_opt = 0.9535" in text and "verification: stable" in text


#: Chapter-2 reference: no Riccati γ exists for the plant with its pole at 0
#: (SB10AD rejects the imaginary-axis mode, assumption A4), so the reference is
#: SB10AD on the same problem with that pole moved to -1e-3 (γ = 0.953574, an
#: independent computation; the LMI on the exact plant lands within 1e-4).
CH2_GAMMA_PERTURBED = 0.953574
CH2_RTOL = 1e-3


def test_lmi_ch2_plant_with_integrator():
    # plant (2.28), W1 of (2.33) made W1mod with λ = 0.01·ωc = 0.0179, W2mod = 1/1.0487
    G = zpk(200.0, np.roots([1.0, 40.5, 5e4]), [0.0, -1.0, -260.9, -268.3])
    W1 = 0.73472 * control.tf([1.0, 0.165, 0.01361], np.polymul([1.0, 0.0179], [1.0, 1e-6]))
    r = mixsyn(G, W1, None, 1 / 1.0487)
    print(f"\nLMI ch2: gamma_opt = {r.gamma_opt:.7f}, achieved = {r.gamma:.7f}")
    assert r.verification.stable and r.verification.passed
    assert_allclose(r.gamma_opt, CH2_GAMMA_PERTURBED, rtol=CH2_RTOL)
    assert r.gamma <= 1.02 * r.gamma_opt * (1 + NORM_RTOL)


def test_lmi_path_needs_no_slycot():
    # a fresh interpreter in which `import slycot` fails before anything is imported
    import subprocess
    import sys

    code = (
        "import sys; sys.modules['slycot'] = None\n"
        "from flexjoint.lti import zpk\n"
        "from flexjoint.errors import FlexjointError\n"
        "from flexjoint.synthesis import mixsyn\n"
        "r = mixsyn(zpk(1.0, [], [-1.0]), zpk(0.5, [-1.0], [-1e-3]), None, 0.5)\n"
        "assert r.verification.passed\n"
        "try:\n"
        "    mixsyn(zpk(1.0, [], [-1.0]), zpk(0.5, [-1.0], [-1e-3]), None, 0.5, solver='riccati')\n"
        "except FlexjointError as e:\n"
        "    assert 'flexjoint[slicot]' in str(e)\n"
        "else:\n"
        "    raise SystemExit('riccati ran without slycot')\n"
        "print('ok')\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], check=False, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("ok")


def test_lmi_failed_step_is_retried_without_chordal_decomposition(monkeypatch):
    # Clarabel's NumericalError on one formulation of a step (seen with Clarabel
    # 0.11 on the chapter-4 conditioning step) must not end the synthesis
    import cvxpy as cp

    solve = cp.Problem.solve
    retried = []

    def flaky(self, *args, **kwargs):
        if "chordal_decomposition_enable" not in kwargs:
            raise cp.error.SolverError("Solver 'CLARABEL' failed (simulated)")
        retried.append(kwargs["chordal_decomposition_enable"])
        return solve(self, *args, **kwargs)

    monkeypatch.setattr(cp.Problem, "solve", flaky)
    P = mixsyn_plant(zpk(1.0, [], [-1.0]), zpk(0.5, [-1.0], [-1e-3]), None, 0.5)
    r = hinfsyn(P)
    assert r.verification.passed and retried and not any(retried)

    def broken(self, *args, **kwargs):
        raise cp.error.SolverError("Solver 'CLARABEL' failed (simulated)")

    monkeypatch.setattr(cp.Problem, "solve", broken)
    with pytest.raises(SynthesisError, match="retried without chordal decomposition"):
        hinfsyn(P)


def test_lmi_double_integrator_with_biproper_w1_is_solved() -> None:
    # issue 13 fuzz family: 28.77/s^2 with a biproper near-integrator W1 only; the
    # reconstruction used to fail ("closed-loop Lyapunov matrix is not positive
    # definite") although the central solver solves it (reaches 0.7228)
    G = zpk(28.76604512282172, [], [0.0, 0.0])
    w1 = zpk(0.6900829587776118, [-12.727066761628192], [-0.00047719963239034244])
    r = mixsyn(G, w1, solver="lmi")
    assert r.verification.passed
    # reference: the central solver's verified norm on the same problem (0.7228)
    assert r.gamma <= 0.7228 * 1.01
    assert r.gamma_lower <= r.gamma


@pytest.mark.slow
def test_lmi_lightly_damped_plant_with_pd_weight_is_solved() -> None:
    # a resonant plant with a near-integrator W1 and a high-pass w3: the gamma
    # minimisation failed in Clarabel in the plant's coordinates; solved in the
    # coordinates of the central controller's closed loop (issue 13 item 3)
    G = zpk(
        2.2140576658643005,
        [
            complex(-0.013354013429929416, 0.6677006714964707),
            complex(-0.013354013429929416, -0.6677006714964707),
        ],
        [
            complex(-0.003724646699923442, 1.4608330451676141),
            complex(-0.003724646699923442, -1.4608330451676141),
            -0.8303265487616528,
        ],
    )
    w1 = zpk(14.236722313503833, [], [-0.058529168728713415])
    w3 = zpk(100.0, [-199.26852623994134], [-19926.852623994135])
    r = mixsyn(G, w1, None, w3, solver="lmi")
    assert r.verification.passed and r.gamma_lower <= r.gamma


def _fuzz_tf(k: float, zeros: list[complex], poles: list[complex]) -> control.TransferFunction:
    """``k·Π(s − z)/Π(s − p)`` built from the polynomial coefficients, as the fuzz
    generator (benchmarks/fuzzgen.py) builds its plants and weights."""
    num = k * np.real(np.poly(zeros)) if zeros else np.array([k])
    return control.tf(num, np.real(np.poly(poles)) if poles else np.array([1.0]))


def test_lmi_integrator_plant_conditioning_failure_falls_back() -> None:
    # fuzz problem 8 of seed 0 (issue 13): 122359/(s (s+10.4)(s+7.42)) with a
    # near-integrator W1 and a high-pass w2; the conditioning step stopped with
    # "Solver 'CLARABEL' failed" at every γ (now: a strictly feasible point is used)
    G = _fuzz_tf(122359.00423308472, [], [0.0, -10.397995769492217, -7.42366704423872])
    w1 = _fuzz_tf(0.43860445664963604, [-56.59735383396904], [-0.01781317921048733])
    w2 = _fuzz_tf(5.218746982317377, [-305.4431677441781], [-149325.14688031984])
    r = mixsyn(G, w1, w2, solver="lmi")
    assert r.verification.passed and r.verification.stable
    # reference: the central solver's verified norm on this problem, 0.61995 (fuzz
    # record, judged by benchmarks/fuzzcheck.py); the LMI must come within 5 % (the
    # controller may be built one rung up the back-off ladder, 1.03·sqrt(1.02)·γ_opt)
    assert r.gamma <= 0.61995 * 1.05
    assert r.gamma_lower <= r.gamma


def test_lmi_controller_missing_its_bound_is_rebuilt() -> None:
    # fuzz problem 87 of seed 0: a flexible plant with a W1 pole at 1.6e-6 rad/s;
    # the controller built at relax·γ_opt measured 0.626693 > 0.625726 and was
    # refused by the verification (now: rebuilt at a larger γ and verified there)
    zr = complex(-0.018340588632976967, 0.30988542316551965)
    pr = complex(-0.041622736708560946, 0.9985116797312017)
    G = _fuzz_tf(0.08973164107933697, [zr, zr.conjugate()], [0.0, pr, pr.conjugate()])
    w1 = _fuzz_tf(0.6134570942056924, [-0.4653762053440958], [-1.620170162258592e-06])
    r = mixsyn(G, w1, None, 0.5438283508201688, solver="lmi")
    assert r.verification.passed
    # the verified norm is within the bound the controller was built for
    assert r.gamma <= r.verification.gamma_bound * (1 + NORM_RTOL)
    # reference: the central solver's verified norm, 0.62525 (fuzz record)
    assert r.gamma <= 0.62525 * 1.01


def test_lmi_nmp_integrator_plant_closed_loop_is_stable() -> None:
    # fuzz problem 51 of seed 0: 8.11 (s − 173.6)/(s (s+287.8)); the LMI closed loop
    # had a pole at +2.0e-7 rad/s and was refused (now stable, with its notes)
    G = _fuzz_tf(8.110456164290992, [173.63318302457546], [0.0, -287.8481107528708])
    w1 = _fuzz_tf(0.6841114282900921, [-212.509029322317] * 2, [-0.957295364452234] * 2)
    w3 = _fuzz_tf(25.775640769492437, [-88.97247476052534], [-5671.288433711097])
    r = mixsyn(G, w1, 0.0018404130658362689, w3, solver="lmi")
    assert r.verification.passed and r.verification.stable
    assert r.verification.axis_distance > 0
    # reference: the central solver's verified norm, 5.0539 (fuzz record)
    assert r.gamma <= 5.0539 * 1.01


def test_lmi_dual_bound_is_opt_in() -> None:
    # the LMI dual certificate costs one SDP: by default gamma_lower is the
    # frequency-wise Parrott bound, with lmi_dual_bound=True the dual is tried too
    G, w1 = zpk(1.0, [], [-1.0]), zpk(0.5, [-1.0], [-1e-3])
    r = mixsyn(G, w1, None, 0.5, solver="lmi")
    assert r.gamma_lower_method.startswith("frequency-wise Parrott bound")
    r2 = mixsyn(G, w1, None, 0.5, solver="lmi", lmi_dual_bound=True)
    assert r2.gamma_lower <= r2.gamma
    assert r2.gamma_lower >= r.gamma_lower or "LMI dual" in r2.gamma_lower_method
    with pytest.raises(InputError, match="lmi_dual_bound"):
        mixsyn(G, w1, None, 0.5, solver="lmi", lmi_dual_bound="yes")


def test_lmi_gamma_by_feasibility_brackets_the_minimised_gamma() -> None:
    # the fallback γ search (bracket by factors of 4 from γ = 1, 9 geometric
    # bisections) lands within its resolution (0.3 %) above the minimised γ
    P = mixsyn_plant(zpk(1.0, [], [-1.0]), zpk(0.5, [-1.0], [-1e-3]), None, 0.5)
    sc = lmi_mod._scale(P)
    g_min, _, _ = lmi_mod._gamma_lmi(sc, None)
    g_feas = lmi_mod._gamma_by_feasibility(sc, SynthesisError("simulated"))
    assert g_min * (1 - 1e-4) <= g_feas <= g_min * 1.004


def test_lmi_failed_gamma_minimisation_falls_back_to_bisection(monkeypatch) -> None:
    # fuzz problems 411/515 of seed 0: Clarabel failed in the γ minimisation in the
    # plant's coordinates; the solve goes on with a γ from feasibility problems
    real = lmi_mod._gamma_lmi
    calls = []

    def first_fails(sc, gamma):
        calls.append(gamma)
        if gamma is None and len(calls) == 1:
            raise SynthesisError("LMI solver failed in the gamma minimisation (simulated)")
        return real(sc, gamma)

    monkeypatch.setattr(lmi_mod, "_gamma_lmi", first_fails)
    r = mixsyn(zpk(1.0, [], [-1.0]), zpk(0.5, [-1.0], [-1e-3]), None, 0.5, solver="lmi")
    assert r.verification.passed
    assert any("bisected on feasibility problems" in n for n in r.notes)


def test_lmi_cut_short_gamma_search_is_repeated_from_the_central_controller(monkeypatch):
    # fuzz problems 118/134/72/88 of seed 0: a Clarabel failure ended the γ
    # refinement at 10-20x the optimum; the solve is then repeated in the central
    # controller's coordinates and the better verified controller is kept
    from flexjoint.synthesis import warmstart

    real, calls, warm_calls = lmi_mod._gamma_lmi, [], []

    def refine_fails(sc, gamma):
        calls.append(gamma)
        if gamma is None and len(calls) == 2:  # the first refinement round
            raise SynthesisError("LMI solver failed in the gamma minimisation (simulated)")
        return real(sc, gamma)

    real_ws = warmstart.warm_start

    def counting_ws(P, sc):
        warm_calls.append(1)
        return real_ws(P, sc)

    monkeypatch.setattr(lmi_mod, "_gamma_lmi", refine_fails)
    monkeypatch.setattr(warmstart, "warm_start", counting_ws)
    r = mixsyn(zpk(1.0, [], [-1.0]), zpk(0.5, [-1.0], [-1e-3]), None, 0.5, solver="lmi")
    assert r.verification.passed and warm_calls == [1]
