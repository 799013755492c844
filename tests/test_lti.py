"""Slycot-free LTI helpers: realisations, minimality, stability, H-inf norm."""

from __future__ import annotations

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import InputError
from flexjoint.lti import (
    HinfNorm,
    Zpk,
    as_ss,
    dcgain,
    frequency_response,
    hinf_norm,
    is_stable,
    minreal_ss,
    to_zpk,
    zpk,
    zpk_ss,
)
from flexjoint.zpk import CONJUGATE_RTOL

# Roots spanning nine decades, as in the study's controllers ((4.20): 4e-5 ... 1.2e4).
STIFF_Z = [-0.3299, -0.8697, -12.58, -786.8, -5e-4]
STIFF_P = [-4.28e-5, -0.2439, -0.8279, -136.9, -510.1, -1.19e4]


def _direct(gain, zeros, poles, w):
    s = 1j * w
    return gain * np.prod([s - z for z in zeros], axis=0) / np.prod([s - p for p in poles], axis=0)


def test_zpk_ss_matches_factored_response_on_stiff_controller():
    w = np.logspace(-6, 6, 400)
    G = zpk_ss(1.079e6, STIFF_Z, STIFF_P)
    # reference: the product of factors evaluated directly (no realisation at all)
    assert_allclose(frequency_response(G, w), _direct(1.079e6, STIFF_Z, STIFF_P, w), rtol=1e-9)


def test_to_zpk_recovers_gain_and_roots_of_stiff_state_space():
    Gz = to_zpk(zpk_ss(1.079e6, STIFF_Z, STIFF_P))
    k, z, p = Gz.gain, Gz.zeros, Gz.poles
    assert_allclose(k, 1.079e6, rtol=1e-8)  # gain from the response, not Markov parameters
    assert_allclose(np.sort(z.real), np.sort(STIFF_Z), rtol=1e-7)
    assert_allclose(np.sort(p.real), np.sort(STIFF_P), rtol=1e-7)


def test_zpk_ss_rejects_improper():
    with pytest.raises(InputError, match="zeros: improper model"):
        zpk_ss(1.0, [-1.0, -2.0], [-3.0])


def test_minreal_removes_cancelled_mode_siso_and_mimo():
    G = control.series(control.ss(zpk(1.0, [-1.0], [-5.0])), control.ss(zpk(2.0, [], [-1.0])))
    assert G.nstates == 2
    assert minreal_ss(G).nstates == 1
    # MIMO: an uncontrollable state appended to a 1-state system
    A = np.diag([-1.0, -2.0])
    B = np.array([[1.0, 0.0], [0.0, 0.0]])
    C = np.array([[1.0, 1.0], [0.0, 1.0]])
    M = minreal_ss(control.ss(A, B, C, np.zeros((2, 2))))
    assert M.nstates == 1


def test_is_stable_sees_hidden_unstable_mode():
    # (s-1)/(s-1) * 1/(s+1): input-output stable, internally unstable
    G = control.series(control.ss(zpk(1.0, [1.0], [-2.0])), control.ss(zpk(1.0, [], [1.0])))
    assert not is_stable(G)
    assert is_stable(minreal_ss(G))


def test_hinf_norm_second_order_peak_is_analytic():
    zeta, wn = 0.1, 3.0
    G = control.ss(control.tf([wn**2], [1.0, 2 * zeta * wn, wn**2]))
    h = hinf_norm(G)
    n, w = h.value, h.peak_frequency
    # analytic resonance peak 1/(2 zeta sqrt(1-zeta^2)) at wn sqrt(1-2 zeta^2)
    assert_allclose(n, 1 / (2 * zeta * np.sqrt(1 - zeta**2)), rtol=1e-8)
    assert_allclose(w, wn * np.sqrt(1 - 2 * zeta**2), rtol=1e-4)


def test_hinf_norm_non_square_and_unstable():
    # outputs 1/(s+1) and 2/(s+2) of one input, built in state space (a MIMO
    # transfer-function conversion would need Slycot)
    G = control.ss(np.diag([-1.0, -2.0]), [[1.0], [1.0]], np.diag([1.0, 2.0]), [[0.0], [0.0]])
    assert_allclose(hinf_norm(G).value, np.sqrt(2.0), rtol=1e-9)  # both channels peak at DC: 1, 1
    assert hinf_norm(control.ss(zpk(1.0, [], [1.0]))).value == np.inf


def test_dcgain_of_stiff_model():
    # reference: k prod(-z) / prod(-p), the factored form at s = 0
    assert_allclose(
        dcgain(zpk_ss(1.079e6, STIFF_Z, STIFF_P)),
        1.079e6 * np.prod(np.negative(STIFF_Z)) / np.prod(np.negative(STIFF_P)),
        rtol=1e-8,
    )


# --------------------------------------------------------------------- the Zpk type
#: Round trips through a realisation are exact up to rounding of a few
#: balanced sections (roots of O(1)..O(1e4)); the stiff case uses the
#: tolerance of test_to_zpk_recovers_gain_and_roots_of_stiff_state_space.
ROUND_TRIP_RTOL = 1e-9


def _sorted(roots) -> np.ndarray:
    r = np.asarray(roots, dtype=complex)
    return r[np.lexsort((r.imag, r.real))]


def test_zpk_stores_read_only_complex_arrays_in_given_order():
    K = Zpk(2, [-1.0], (0.0, -10.0))
    assert isinstance(K.gain, float) and K.gain == 2.0
    assert K.zeros.dtype == complex and K.poles.tolist() == [0j, -10 + 0j]
    with pytest.raises(ValueError):
        K.poles[0] = 1.0  # the arrays of a frozen value are read-only
    src = np.array([-1.0, -2.0], dtype=complex)
    Zpk(1.0, [], src)
    src[0] = 5.0  # the caller's array is copied, not frozen
    assert Zpk(1.0, [], []).zeros.shape == (0,) and Zpk(1.0, -1.0, []).zeros.shape == (1,)
    assert K.relative_degree == 1 and Zpk(1.0, [-1.0, -2.0], [-3.0]).relative_degree == -1


@pytest.mark.parametrize(
    ("args", "field"),
    [
        ((float("nan"), [], [-1.0]), "gain"),
        ((float("inf"), [], [-1.0]), "gain"),
        ((1 + 1j, [], [-1.0]), "gain"),
        (("2", [], [-1.0]), "gain"),
        ((1.0, [np.nan], [-1.0]), "zeros"),
        ((1.0, [], [-1.0, np.inf]), "poles"),
        ((1.0, [1j], []), "zeros"),
        ((1.0, [], [-1 + 2j, -1 - 2.1j]), "poles"),
        ((1.0, [], [-1 + 2j, -1 + 2j]), "poles"),
        ((1.0, [[-1.0]], []), "zeros"),
        ((1.0, ["x"], []), "zeros"),
    ],
)
def test_zpk_validation_names_the_field(args, field):
    with pytest.raises(InputError, match=f"^{field}: "):
        Zpk(*args)


def test_zpk_conjugate_check_tolerates_rounding_only():
    w = -3.0 + 4.0j  # |w| = 5
    ok = Zpk(1.0, [], [w, np.conj(w) + 0.5 * CONJUGATE_RTOL * 5.0j])
    assert ok.poles.size == 2
    with pytest.raises(InputError, match="poles: complex roots must come in conjugate pairs"):
        Zpk(1.0, [], [w, np.conj(w) + 10 * CONJUGATE_RTOL * 5.0j])
    # imaginary parts below CONJUGATE_RTOL * |r| count as real (numerically split roots)
    assert Zpk(1.0, [-32.0 + 1e-9j], []).zeros.size == 1


def test_zpk_equality_is_exact_and_order_sensitive_canonical_is_not():
    a = Zpk(2.0, [-1.0], [-10.0, 0.0])
    b = Zpk(2.0, [-1.0], [0.0, -10.0])
    assert a == Zpk(2.0, (-1.0,), np.array([-10.0, 0.0]))
    assert a != b and a.canonical() == b.canonical() == b
    assert b.canonical() is b  # already canonical: the same object
    assert a != Zpk(2.0 + 1e-15, [-1.0], [-10.0, 0.0]) and a != (2.0, [-1.0], [-10.0, 0.0])
    assert Zpk(1.0, [], [-0.0]) == Zpk(1.0, [], [0.0])
    assert len({a, Zpk(2.0, [-1.0], [-10.0, 0.0]), b}) == 2  # equal values hash equally
    c = Zpk(1.0, [], [-10.0, -1.0 + 1e-12j, -1.0 - 1e-12j, 1e-16]).canonical()
    assert c.poles.tolist() == [0j, -1 + 0j, -1 + 0j, -10 + 0j]


def test_zpk_repr_is_readable_and_evaluates_back():
    K = Zpk(2.5, [-1 + 2j, -1 - 2j], [0.0, -3.0])
    assert repr(K) == "Zpk(gain=2.5, zeros=[(-1+2j), (-1-2j)], poles=[0.0, -3.0])"
    assert eval(repr(K), {"Zpk": Zpk}) == K


def test_zpk_conversions_round_trip():
    K = Zpk(1.079e6, STIFF_Z, STIFF_P)
    w = np.logspace(-6, 6, 200)
    # reference: the product of factors evaluated directly (no realisation)
    direct = _direct(1.079e6, STIFF_Z, STIFF_P, w)
    assert_allclose(K(1j * w), direct, rtol=ROUND_TRIP_RTOL)
    assert_allclose(frequency_response(K.to_ss(), w), direct, rtol=ROUND_TRIP_RTOL)
    back = Zpk.from_lti(K.to_ss())
    assert_allclose(back.gain, K.gain, rtol=1e-8)  # as test_to_zpk_recovers_gain_...
    assert_allclose(_sorted(back.poles), _sorted(K.poles), rtol=1e-7)
    assert_allclose(_sorted(back.zeros), _sorted(K.zeros), rtol=1e-7)
    # transfer function: polynomials of a well-spread model are exact to rounding
    M = Zpk(3.0, [-1 + 2j, -1 - 2j], [-0.5, -4.0, -7.0])
    tf_back = to_zpk(M.to_tf())
    assert_allclose(tf_back.gain, 3.0, rtol=ROUND_TRIP_RTOL)
    assert_allclose(_sorted(tf_back.zeros), _sorted(M.zeros), rtol=ROUND_TRIP_RTOL)
    assert_allclose(_sorted(tf_back.poles), _sorted(M.poles), rtol=ROUND_TRIP_RTOL)
    assert Zpk.from_lti(M) is M
    assert Zpk.from_dict(M.to_dict()).canonical() == M.canonical()  # JSON record is exact
    assert M.to_dict()["zeros"] == [[-1.0, -2.0], [-1.0, 2.0]]


def test_zpk_conversion_errors():
    with pytest.raises(InputError, match="zeros: improper model"):
        Zpk(1.0, [-1.0, -2.0], [-3.0]).to_ss()
    with pytest.raises(InputError, match="sys: must be a Zpk or a python-control LTI"):
        Zpk.from_lti("1/s")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="sys: to_zpk needs a SISO system"):
        Zpk.from_lti(control.ss(-np.eye(2), np.eye(2), np.eye(2), np.zeros((2, 2))))
    with pytest.raises(InputError, match="rec: must be a record"):
        Zpk.from_dict({"gain": 1.0, "zeros": [[1.0]]}, field="rec")
    static = to_zpk(control.ss([], [], [], [[4.0]]))
    assert static == Zpk(4.0, [], []) and static.to_ss().nstates == 0


def test_hinf_norm_result_is_named_and_says_how_it_was_measured():
    h = hinf_norm(control.tf([1.0], [1.0, 0.2, 1.0]))
    assert isinstance(h, HinfNorm) and h.method == "agree"
    with pytest.raises(AttributeError):
        h.value = 1.0  # type: ignore[misc]
    u = hinf_norm(control.ss(zpk(1.0, [], [1.0])))
    assert (u.value, u.method) == (np.inf, "unstable") and np.isnan(u.peak_frequency)
    static = hinf_norm(control.ss([], [], [], [[-3.0]]))
    assert (static.value, static.method) == (3.0, "static")


def test_to_zpk_drops_the_spurious_ring_of_a_high_relative_degree():
    # a 14-state nested loop (reference -> link angle of the scheduled COMAU loop at
    # Jl = 1478 kg m^2, relative degree 5): the pencil's 5-fold infinite eigenvalue
    # split into 5 spurious "finite" zeros near 3e5, so to_zpk saw 14 zeros for 14
    # poles, took the biproper path (gain = D = 0) and minreal_ss returned a zero
    # system. Reference: the exact frequency response C (jw - A)^-1 B.
    import pathlib

    d = np.load(pathlib.Path(__file__).parent / "data" / "stiff_link_loop.npz")
    L = control.ss(d["A"], d["B"], d["C"], d["D"])
    K = to_zpk(L, cancel_rtol=0.0)
    assert len(K.zeros) == 14 - 5
    w = np.array([1e-6, 1.0, 30.0, 100.0])
    ref = np.array([(L.C @ np.linalg.solve(1j * x * np.eye(14) - L.A, L.B))[0, 0] for x in w])
    #: the minimal realisation reproduces the response to round-off of a 14-state solve
    RESPONSE_RTOL = 1e-8
    assert_allclose(frequency_response(minreal_ss(L), w), ref, rtol=RESPONSE_RTOL)


def test_hinf_norm_finds_a_peak_beside_a_nearly_cancelled_axis_pole():
    # regression (benchmarks/fuzz.py, seed 0 problem 143): a closed-loop pole pair
    # -6.4e-6 +- 263.49818j next to a zero pair on the axis at 263.49817; the peak
    # (one half-width beside Im p) is 1e-8 wide, and the grid, the pole-frequency
    # sample and python-control's Hamiltonian bisection all gave the level 0.6 seen
    # elsewhere. Reference: the closed form, maximised on a fine local grid.
    wz, wd, sg = 263.49817319, 263.49817924, 6.378e-6
    s = control.tf("s")
    H = control.ss(0.6 * (s**2 + wz**2) / (s**2 + 2 * sg * s + sg**2 + wd**2) * s / (s + 1))

    def mag(w):
        jw = 1j * w
        return np.abs(0.6 * (jw**2 + wz**2) / (jw**2 + 2 * sg * jw + sg**2 + wd**2) * jw / (jw + 1))

    w = wd + np.linspace(-60 * sg, 60 * sg, 200_001)
    ref = float(mag(w).max())
    assert ref > 0.8  # the peak (0.6 x 1.37), far above the level 0.6 elsewhere
    assert mag(np.array([wd]))[0] < 0.6  # the sample at Im p is below that level
    h = hinf_norm(H)
    assert_allclose(h.value, ref, rtol=1e-7)  # fine grid spacing 4e-11 rad/s
    assert_allclose(h.peak_frequency, w[int(np.argmax(mag(w)))], rtol=1e-9)


@pytest.mark.parametrize(
    "sys",
    [
        control.tf([np.nan], [1.0, 1.0]),
        control.tf([1.0], [1.0, np.inf]),
        control.ss([[np.nan]], [[1.0]], [[1.0]], [[0.0]]),
        float("inf"),
    ],
)
def test_as_ss_non_finite_coefficient_is_an_input_error(sys):
    # found by benchmarks/fuzz.py: mixsyn on such a plant or weight crashed with a
    # ValueError in the balancing (or in Slycot's conversion)
    with pytest.raises(InputError, match=r"^system: .*(non-finite|must be finite)"):
        as_ss(sys)


def test_hinf_norm_stable_pole_within_round_off_of_the_origin():
    # regression (benchmarks/fuzz.py with Slycot, seed 0 problems 92 and 109): a
    # stable loop whose A is singular to working precision at s = 0 (eigenvalues
    # -1.29e-9 and -1.31e-9, |entries| 1e3) made the DC evaluation raise LinAlgError
    A = np.array([[1e3 - 1.3e-9, 1e3], [-1e3, -1e3 - 1.3e-9]])
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.solve(A, np.ones(2))  # the premise: exactly singular LU
    sys = control.ss(A, [[1.0], [0.0]], [[1.0, 0.0]], [[0.0]])
    assert is_stable(sys)
    h = hinf_norm(sys)
    # H(s) = (s + 1e3 + 1.3e-9) / ((s + 1.29e-9)(s + 1.31e-9)) on a grid from 1 % of the
    # slowest pole: a finite, huge value (1e3 / (1.3e-9)^2 ~ 6e20 at DC)
    assert np.isfinite(h.value) and h.value > 1e20


def test_hinf_norm_of_a_very_slow_system_is_scale_free():
    # G = 2a/(s + a): norm 2 at DC for any a > 0 (analytic).  With a = 5e-9 every
    # Hamiltonian eigenvalue is below python-control's absolute axis tolerance
    # (1e-8), so its bisection doubles γ to overflow; the relative test decides.
    # Fuzz problem 297 of seed 0 crashed there (LinAlgError in eigvals).
    for a in (5e-9, 1.0, 5e6):
        h = hinf_norm(control.ss([[-a]], [[1.0]], [[2.0 * a]], [[0.0]]))
        assert_allclose(h.value, 2.0, rtol=1e-7)  # analytic; the bisections stop at 1e-8
        assert h.method in ("agree", "grid")
