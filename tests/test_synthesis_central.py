"""Tests of the Slycot-free central (Glover–Doyle) H-infinity solver.

References: the LMI solver (independent method, same optimum), SLICOT SB10AD
(same central-controller formulas; Slycot-marked), python-control's ``hinfsyn``,
and the study's chapter-4 design (SPEC §5, (4.3), (4.9)–(4.10)).
"""

from __future__ import annotations

import sys

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import InputError, SynthesisError, VerificationError
from flexjoint.lti import Zpk, is_stable
from flexjoint.synthesis import GeneralizedPlant, hinfsyn, mixsyn, mixsyn_plant
from flexjoint.synthesis.central import (
    DEFAULT_DELTA,
    central_controller,
    shift_marginal_modes,
    solve_central,
)
from flexjoint.synthesis.simplify import (
    integrator_from_lowest_pole,
    replace_fast_pole,
    scale,
)
from flexjoint.synthesis.verify import NORM_RTOL

#: Brief: central γ_opt within 1 % of the LMI γ_opt ...
GAMMA_AGREE_RTOL = 1e-2
#: ... aiming at 1e-4 (observed 1.7e-7 on chapter 4: the LMI γ is a feasible
#: point of a bisection with resolution 8e-5, see lmi.BISECT_SPAN).
GAMMA_AGREE_TIGHT = 1e-4
#: Same formulas as SB10AD, both bisecting to 1e-8: observed 4e-9.
SB10AD_GAMMA_RTOL = 1e-6
#: Controller frequency response against SB10AD at the same γ (same formulas;
#: observed 2e-7 on chapter 4, 4e-15 on the random plant).
SB10AD_RESPONSE_RTOL = 1e-5
#: Brief: the controller poles include the plant's resonant zeros to 1e-3 relative.
CANCEL_RTOL = 1e-3
#: Textbook problem: python-control's γ comes from SB10AD's bisection (rtol 1e-8).
REGULAR_RTOL = 1e-6
#: LMI γ on regular problems: bisection resolution 8e-5 plus solver accuracy.
LMI_RTOL = 2e-4
#: Position problem: γ_opt must not depend on δ (δ ≪ every weight pole) beyond this.
DELTA_GAMMA_RTOL = 1e-6


def ch4_weights():
    """W1mod of (4.9) and W2mod = 1/Tp0 = 1/1.0487 (SPEC §5)."""
    W1 = 0.73472 * control.tf([1.0, 2.857, 4.083], np.polymul([1.0, 0.0003], [1.0, 0.2439]))
    return W1, 1 / 1.0487


def ch4_plant(kind: str):
    """G = Kt·Gp with Kt = 1.0536: the printed (4.3) or the physics model."""
    if kind == "printed":
        Gp = control.tf(
            73.529 * np.array([1.0, 58.18, 1.455e4]),
            np.polymul([1.0, 0.3794], [1.0, 112.7, 2.808e4]),
        )
    else:
        from flexjoint.models import load_parameter_set, motorlink_ss

        Gp = motorlink_ss(load_parameter_set("comau_axis1"))
    return Gp


def textbook_problem():
    """Skogestad & Postlethwaite Example 2.11 (S/KS): D11 = 1/M ≠ 0, D12 = 1 (regular)."""
    G = control.tf([200.0], np.polymul([10.0, 1.0], np.polymul([0.05, 1.0], [0.05, 1.0])))
    M, wb, A = 1.5, 10.0, 1e-4
    return G, control.tf([1 / M, wb], [1.0, wb * A]), 1.0


def random_regular_plant() -> GeneralizedPlant:
    """A general regular plant: 2 disturbances, 2 performance outputs (so the
    D1111 block of the formulas is not empty), random D11, D12, D21."""
    rng = np.random.default_rng(1)
    n, nw, nz = 4, 2, 2
    A = rng.standard_normal((n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + 1.0) * np.eye(n)
    B = rng.standard_normal((n, nw + 1))
    C = rng.standard_normal((nz + 1, n))
    D = 0.3 * rng.standard_normal((nz + 1, nw + 1))
    D[-1, -1] = 0.0
    return GeneralizedPlant.from_ss(control.ss(A, B, C, D), nmeas=1, ncon=1)


def _max_rel_response_error(K1, K2, w) -> float:
    r1 = np.asarray(K1(1j * w)).ravel()
    r2 = np.asarray(K2(1j * w)).ravel()
    return float(np.max(np.abs(r1 / r2 - 1.0)))


# ------------------------------------------------------------------ chapter 4
@pytest.mark.parametrize("kind", ["printed", "physics"])
def test_central_ch4_matches_lmi_and_has_the_study_structure(kind):
    Gp = ch4_plant(kind)
    W1, W2 = ch4_weights()
    P = mixsyn_plant(1.0536 * Gp, W1, None, W2)
    r_c = hinfsyn(P, solver="central")
    # "lmi-central": γ_opt from the LMI solver (independent method), then the
    # central controller at relax·γ_opt(LMI)
    r_l = hinfsyn(P, solver="lmi-central")
    K = r_c.controller
    print(
        f"\nch4 ({kind}): central gamma_opt = {r_c.gamma_opt:.8f} (achieved {r_c.gamma:.6f}, "
        f"{r_c.solve_time:.3f} s), LMI gamma_opt = {r_l.gamma_opt:.8f} "
        f"({r_l.solve_time:.3f} s), rel diff {abs(r_c.gamma_opt / r_l.gamma_opt - 1):.2e}\n"
        f"  K (central)     = {Zpk.from_lti(K).describe()}\n"
        f"  K (lmi-central) = {Zpk.from_lti(r_l.controller).describe()}"
    )
    assert_allclose(r_c.gamma_opt, r_l.gamma_opt, rtol=GAMMA_AGREE_RTOL)
    assert_allclose(r_c.gamma_opt, r_l.gamma_opt, rtol=GAMMA_AGREE_TIGHT)
    assert any("from the LMIs" in n for n in r_l.notes)
    for r in (r_c, r_l):
        assert r.verification.passed and r.verification.stable
        assert r.gamma <= 1.02 * r.gamma_opt * (1 + NORM_RTOL)
        assert is_stable(r.controller)  # the central controller is stable (the LMI one is not)
    # both built at relax·γ_opt, the γ_opt agreeing to ~2e-7: the same controller
    w = np.logspace(-4, 6, 60)
    assert _max_rel_response_error(r_l.controller, K, w) < GAMMA_AGREE_TIGHT
    poles = np.linalg.eigvals(K.A)
    # cancels the plant's resonant zeros s² + 58.18 s + 1.455e4 (printed (4.3))
    for z in np.roots([1.0, 58.18, 1.455e4]):
        assert np.min(np.abs(poles - z)) <= CANCEL_RTOL * abs(z)
    # contains the W1mod poles (s + 0.0003)(s + 0.2439) of (4.9)
    for p in (-0.0003, -0.2439):
        assert np.min(np.abs(poles - p)) <= CANCEL_RTOL * abs(p)
    assert any("ε u" in n for n in r_c.notes)  # the regularisation is reported


@pytest.mark.slycot
def test_central_ch4_matches_sb10ad_gamma_and_controller():
    from flexjoint.synthesis.riccati import solve_riccati

    W1, W2 = ch4_weights()
    P = mixsyn_plant(1.0536 * ch4_plant("physics"), W1, None, W2)
    s_c = solve_central(P)
    s_r = solve_riccati(P, gamma=s_c.gamma_design)  # same γ, same ε
    g_r = solve_riccati(P).gamma_opt
    err = _max_rel_response_error(s_c.controller, s_r.controller, np.logspace(-4, 6, 80))
    print(f"\nch4: central {s_c.gamma_opt:.10f}, SB10AD {g_r:.10f}; K response rel diff {err:.1e}")
    assert_allclose(s_c.gamma_opt, g_r, rtol=SB10AD_GAMMA_RTOL)
    assert err < SB10AD_RESPONSE_RTOL


def test_central_runs_without_slycot():
    # a fresh interpreter in which `import slycot` fails before anything is imported
    # (python-control decides at import time whether to use Slycot)
    import subprocess

    code = (
        "import sys; sys.modules['slycot'] = None\n"
        "import control, numpy as np\n"
        "from flexjoint.lti import is_stable\n"
        "from flexjoint.synthesis import mixsyn\n"
        "G = 1.0536 * control.tf(73.529 * np.array([1.0, 58.18, 1.455e4]),\n"
        "    np.polymul([1.0, 0.3794], [1.0, 112.7, 2.808e4]))\n"
        "W1 = 0.73472 * control.tf([1.0, 2.857, 4.083], np.polymul([1.0, 3e-4], [1.0, 0.2439]))\n"
        "r = mixsyn(G, W1, None, 1 / 1.0487, solver='central')\n"
        "assert r.verification.passed and is_stable(r.controller)\n"
        "print(f'ok {r.gamma_opt:.8f}')\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], check=False, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    g = float(out.stdout.split()[-1])
    # reference: the LMI γ_opt of this problem (test_synthesis_lmi / SPEC §5: 0.95356)
    assert_allclose(g, 0.95356, rtol=GAMMA_AGREE_TIGHT)


# ------------------------------------------------------------ regular problems
def test_central_textbook_regular_matches_lmi():
    G, W1, W3 = textbook_problem()
    r_c = mixsyn(G, W1, W3, solver="central")
    r_l = mixsyn(G, W1, W3, solver="lmi")
    print(f"\ntextbook: central {r_c.gamma_opt:.6f}, LMI {r_l.gamma_opt:.6f}")
    assert_allclose(r_c.gamma_opt, r_l.gamma_opt, rtol=LMI_RTOL)
    assert not any("rank deficient" in n for n in r_c.notes)  # no ε needed
    assert r_c.verification.passed


@pytest.mark.slycot
def test_central_textbook_regular_matches_python_control():
    from slycot import sb10ad

    G, W1, W3 = textbook_problem()
    P = mixsyn_plant(G, W1, W3)
    _, _, gam_pc, _ = control.hinfsyn(P.P, 1, 1)  # python-control + SB10AD
    s_c = solve_central(P)
    A, B, C, D = (np.asarray(M, dtype=float) for M in (P.P.A, P.P.B, P.P.C, P.P.D))
    g = s_c.gamma_design
    out = sb10ad(A.shape[0], B.shape[1], C.shape[0], 1, 1, g, A, B, C, D, job=4)
    K_ref = control.ss(out[1], out[2], out[3], out[4])  # SB10AD central controller at g
    err = _max_rel_response_error(s_c.controller, K_ref, np.logspace(-4, 4, 60))
    print(f"\ntextbook: python-control {gam_pc:.8f}, central {s_c.gamma_opt:.8f}; K diff {err:.1e}")
    assert_allclose(s_c.gamma_opt, gam_pc, rtol=REGULAR_RTOL)
    assert err < SB10AD_RESPONSE_RTOL


def test_central_general_d11_plant_matches_lmi():
    P = random_regular_plant()
    r_c = hinfsyn(P, solver="central")
    r_l = hinfsyn(P, solver="lmi")
    print(f"\nrandom plant (D11 full): central {r_c.gamma_opt:.6f}, LMI {r_l.gamma_opt:.6f}")
    assert_allclose(r_c.gamma_opt, r_l.gamma_opt, rtol=LMI_RTOL)
    assert r_c.verification.passed


@pytest.mark.slycot
def test_central_general_d11_controller_matches_sb10ad():
    from slycot import sb10ad

    P = random_regular_plant()
    g = 1.05 * solve_central(P).gamma_opt
    K = central_controller(P, g)
    A, B, C, D = (np.asarray(M, dtype=float) for M in (P.P.A, P.P.B, P.P.C, P.P.D))
    out = sb10ad(A.shape[0], B.shape[1], C.shape[0], 1, 1, g, A, B, C, D, job=4)
    err = _max_rel_response_error(K, control.ss(*out[1:5]), np.logspace(-3, 3, 40))
    assert err < SB10AD_RESPONSE_RTOL


# -------------------------------------------------------- position (pole at 0)
@pytest.fixture(scope="module")
def position_plant():
    """P = T_v/s with the velocity loop closed by the post-processed ch-4
    central controller (lowest pole → 0, fast pole → 800, ×1.2, SPEC §5)."""
    from flexjoint.analysis.loops import LoopBlocks, integrator, velocity_loop

    Gp = ch4_plant("physics")
    W1, W2 = ch4_weights()
    Kc = Zpk.from_lti(hinfsyn(mixsyn_plant(1.0536 * Gp, W1, None, W2), solver="central").controller)
    fast = max(abs(p) for p in Kc.poles)
    Kv = scale(replace_fast_pole(integrator_from_lowest_pole(Kc), fast, 800.0), 1.2)
    loop = velocity_loop(Gp, Kv.to_ss(), LoopBlocks(Kt=1.0536))
    assert loop.stable
    return control.series(loop.T, integrator()), Kv


def position_weights():
    W1 = 0.73472 * control.tf([1.0, 1.166, 0.6805], np.polymul([1.0, 5e-5], [1.0, 0.01]))
    return W1, 1 / 1.0487


def test_central_position_problem_via_delta_shift(position_plant):
    Gpos, Kv = position_plant
    W1, W2 = position_weights()
    P = mixsyn_plant(Gpos, W1, None, W2)
    assert np.min(np.abs(np.linalg.eigvals(P.P.A))) < 1e-9  # the integrator is there
    r = hinfsyn(P, solver="central")
    r_fine = hinfsyn(P, solver="central", delta=DEFAULT_DELTA / 10)
    print(
        f"\nposition: Kv = {Kv.describe()}\n"
        f"  gamma_opt = {r.gamma_opt:.8f} (δ = {DEFAULT_DELTA:g}), "
        f"{r_fine.gamma_opt:.8f} (δ = {DEFAULT_DELTA / 10:g}); achieved on the original plant "
        f"{r.gamma:.6f}, {r.solve_time:.3f} s\n  K = {Zpk.from_lti(r.controller).describe()}"
    )
    assert r.plant is P  # verified on the ORIGINAL plant (hinfsyn verifies r.plant)
    assert r.verification.passed and r.verification.stable
    assert any("shifted by −δ" in n for n in r.notes)
    assert is_stable(r.controller)
    assert_allclose(r.gamma_opt, r_fine.gamma_opt, rtol=DELTA_GAMMA_RTOL)


def test_central_position_large_delta_fails_verification_on_original_plant(position_plant):
    # δ = 1e-2 reaches the W1 pole at 0.01 rad/s: the controller meets the bound on
    # the shifted plant but not on the original one, which hinfsyn must refuse
    # (observed: ‖Tzw‖∞ = 0.97567 > bound 0.97518)
    Gpos, _ = position_plant
    W1, W2 = position_weights()
    with pytest.raises(VerificationError, match="central controller failed its own verification"):
        hinfsyn(mixsyn_plant(Gpos, W1, None, W2), solver="central", delta=1e-2)


def test_shift_marginal_modes_moves_the_integrator_in_a_and_in_a_minus_b1c2():
    # the Y-Riccati assumption concerns A − B1 D21⁻¹ C2 too (D21 = 1 here)
    from flexjoint.lti import zpk

    P = mixsyn_plant(zpk(5.0, [-2.0], [0.0, -1.0, -10.0]), zpk(0.5, [-1.0], [-1e-3]), None, 0.5)
    d = 1e-4
    Ps, notes = shift_marginal_modes(P, d)
    assert len(notes) == 1
    for Pk, lam0 in ((P, 0.0), (Ps, -d)):
        b = Pk.partition()
        for M in (b["A"], b["A"] - b["B1"] @ b["C2"] / b["D21"][0, 0]):
            ev = np.sort(np.linalg.eigvals(M).real)
            # reference: the plant poles {0, -1, -10} and the weight pole -1e-3, 0 → -δ
            assert_allclose(ev, np.sort([-10.0, -1.0, -1e-3, lam0]), atol=1e-9)


# ------------------------------------------------------------------ bad input
def test_central_gamma_below_optimum_raises():
    W1, W2 = ch4_weights()
    with pytest.raises(SynthesisError, match=r"no controller achieves ‖Tzw‖∞ < γ = 0.9"):
        mixsyn(1.0536 * ch4_plant("printed"), W1, None, W2, solver="central", gamma=0.9)


def test_central_delta_out_of_range_raises():
    W1, W2 = ch4_weights()
    P = mixsyn_plant(1.0536 * ch4_plant("printed"), W1, None, W2)
    with pytest.raises(InputError, match=r"delta: must lie in \[1e-08, 0.01\]"):
        hinfsyn(P, solver="central", delta=0.5)
    with pytest.raises(InputError, match=r"delta: must lie in"):
        shift_marginal_modes(P, delta=0.0)


def test_hinfsyn_unknown_solver_raises():
    W1, W2 = ch4_weights()
    P = mixsyn_plant(1.0536 * ch4_plant("printed"), W1, None, W2)
    with pytest.raises(
        InputError, match=r"solver: must be 'lmi' or 'riccati' \(or 'central', 'lmi-central'\)"
    ):
        hinfsyn(P, solver="glover")
