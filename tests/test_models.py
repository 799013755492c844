"""Joint models: transfer functions derived from physics vs the study's prints."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import InputError
from flexjoint.lti import to_zpk
from flexjoint.models import (
    fourmass_linear,
    gear_breakpoints,
    gear_torque,
    load_parameter_set,
    motor_to_link_ss,
    motorlink_ss,
    params_from_dict,
    twomass_ss,
)

# The study prints 4-5 significant digits; 4 digits means rel. error < 5e-4.
PRINTED_4DIGITS = 5e-4


def _sorted_roots(r):
    r = np.asarray(r, dtype=complex)
    return r[np.lexsort((r.imag, r.real))]


def _quadratic(pair):
    # monic s^2 + b s + c of a complex pair
    return np.real(np.poly(pair))[1:]


def test_twomass_angle_plant_matches_2_19():
    # (2.19): 200 (s^2 + 40.5 s + 5e4) / (s (s + 1)(s^2 + 56.7 s + 7e4))
    Gz = to_zpk(twomass_ss(load_parameter_set("benchmark_nominal").reduced(), "angle"))
    k, z, p = Gz.gain, Gz.zeros, Gz.poles
    assert_allclose(k, 200.0, rtol=PRINTED_4DIGITS)
    assert_allclose(_quadratic(z), [40.5, 5e4], rtol=PRINTED_4DIGITS)
    p = _sorted_roots(p)
    complex_pair = p[np.abs(p.imag) > 1]
    real = np.sort(p[np.abs(p.imag) <= 1].real)
    assert_allclose(_quadratic(complex_pair), [56.7, 7e4], rtol=PRINTED_4DIGITS)
    assert_allclose(real, [-1.0, 0.0], atol=1e-5)  # printed: poles 0 and -1


def test_twomass_resonance_matches_2_24():
    # (2.20-2.24): zeros -20.25 +- 222.69j; poles -28.35 +- 263.05j; zeta 0.1072, wn 264.5751
    Gz = to_zpk(twomass_ss(load_parameter_set("benchmark_nominal").reduced(), "angle"))
    z, p = Gz.zeros, Gz.poles
    zz = z[z.imag > 0][0]
    pp = p[p.imag > 1][0]
    assert_allclose([zz.real, zz.imag], [-20.25, 222.69], rtol=PRINTED_4DIGITS)
    assert_allclose([pp.real, pp.imag], [-28.35, 263.05], rtol=PRINTED_4DIGITS)
    assert_allclose(abs(pp), 264.5751, rtol=1e-6)
    assert_allclose(-pp.real / abs(pp), 0.1072, rtol=PRINTED_4DIGITS)


def test_twomass_speed_plant_is_minimal_and_drops_integrator():
    G = twomass_ss(load_parameter_set("benchmark_nominal").reduced(), "speed")
    assert G.nstates == 3
    p = to_zpk(G).poles
    assert np.all(p.real < 0)


def test_motorlink_link_transfer_matches_4_26():
    # (4.26): Gpl = 0.30406 (s + 250) / (s^2 + 58.18 s + 1.455e4)
    Gz = to_zpk(motor_to_link_ss(load_parameter_set("comau_axis1")))
    k, z, p = Gz.gain, Gz.zeros, Gz.poles
    assert_allclose(k, 0.30406, rtol=PRINTED_4DIGITS)
    assert_allclose(-z.real, [250.0], rtol=PRINTED_4DIGITS)
    assert_allclose(_quadratic(p), [58.18, 1.455e4], rtol=PRINTED_4DIGITS)


def test_motorlink_velocity_plant_physics_differs_from_printed_4_3_real_pole():
    # (4.3) prints the real pole at -0.3794; the physics (and the study's own
    # roots list (4.5)) give -0.0666 (SPEC §12); the zeros are those of (4.26).
    Gz = to_zpk(motorlink_ss(load_parameter_set("comau_axis1")))
    k, z, p = Gz.gain, Gz.zeros, Gz.poles
    assert_allclose(k, 73.529, rtol=PRINTED_4DIGITS)
    assert_allclose(_quadratic(z), [58.18, 1.455e4], rtol=PRINTED_4DIGITS)
    real = p[np.abs(p.imag) < 1e-9].real
    assert_allclose(real, [-0.0666], rtol=1e-3)
    assert_allclose(_quadratic(p[np.abs(p.imag) > 1]), [112.37, 2.808e4], rtol=PRINTED_4DIGITS)


def test_motorlink_velocity_plant_with_larger_friction_gives_printed_pole():
    # SPEC §12: a motor friction of ~0.00996 reproduces the printed -0.3794.
    p = load_parameter_set("comau_axis1").replace(fm=0.00996)
    poles = to_zpk(motorlink_ss(p)).poles
    real = poles[np.abs(poles.imag) < 1e-9].real
    assert_allclose(real, [-0.3794], rtol=5e-3)


def test_motorlink_all_outputs_consistent_with_speed_model():
    p = load_parameter_set("comau_axis1")
    w = np.array([0.3, 3.0, 30.0, 300.0])
    full = motorlink_ss(p, "all")
    speed = motorlink_ss(p, "qm_dot")
    gf = np.array([full(1j * x)[1, 0] for x in w])
    gs = np.array([speed(1j * x) for x in w]).ravel()
    assert_allclose(gf, gs, rtol=1e-9)  # same physics, two realisations
    gl = np.array([full(1j * x)[2, 0] / full(1j * x)[0, 0] for x in w])
    gpl = np.array([motor_to_link_ss(p)(1j * x) for x in w]).ravel()
    assert_allclose(gl, gpl, rtol=1e-9)


def test_fourmass_modes_match_benchmark():
    # BENCHMARK.md: modes ~ 12.4, 19.1, 54.7 Hz (k1 high), 8.8, 14.4, 41.6 Hz (k1 low)
    p = load_parameter_set("benchmark_nominal")
    for k1, ref in ((p.k1, [12.4, 19.1, 54.7]), (p.k1_low, [8.8, 14.4, 41.6])):
        ev = np.linalg.eigvals(fourmass_linear(p, k1=k1).A)
        hz = np.sort(np.abs(ev[ev.imag > 1e-6])) / (2 * np.pi)
        assert_allclose(hz, ref, rtol=0.01)  # printed to 3 digits


def test_gear_spring_slopes_and_continuity():
    p = load_parameter_set("benchmark_nominal")
    x, tau = gear_breakpoints(p)
    assert_allclose(x, [0, 0.016, 0.032, 0.048, 0.064, 0.080], atol=1e-15)
    slopes = np.diff(tau) / np.diff(x)
    assert_allclose(slopes, [100 / 6, 37.5, 58.333333, 79.166667, 100.0], rtol=1e-6)
    # beyond the last breakpoint the slope is k1
    assert_allclose((gear_torque(0.2, p) - gear_torque(0.1, p)) / 0.1, p.k1, rtol=1e-12)


def test_params_negative_inertia_is_rejected():
    with pytest.raises(InputError, match=r"motorlink\.Jl: must be > 0"):
        load_parameter_set("comau_axis1").replace(Jl=-1.0)


def test_params_nan_is_rejected():
    with pytest.raises(InputError, match=r"twomass\.k: must be a number, got NaN"):
        params_from_dict("twomass", dict(Jm=1, J=1, k=float("nan"), d=0, fm=0, f=0))


def test_params_unknown_name_is_rejected():
    with pytest.raises(InputError, match=r"parameters\.Jx: unknown parameter"):
        params_from_dict("twomass", dict(Jm=1, J=1, k=1, d=0, fm=0, f=0, Jx=3))


def test_params_missing_name_is_rejected():
    with pytest.raises(InputError, match=r"parameters\.k: missing parameter"):
        params_from_dict("twomass", dict(Jm=1, J=1, d=0, fm=0, f=0))


def test_unknown_parameter_set_is_rejected():
    with pytest.raises(InputError, match=r"parameter_set: unknown parameter set 'nope'"):
        load_parameter_set("nope")
