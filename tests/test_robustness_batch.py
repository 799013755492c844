"""Batch engine (flexjoint.robustness.batch) against per-sample flexjoint computations.

Reference for every number: flexjoint.analysis.loops.nested_loop on the physics plant
(flexjoint.models.motorlink_ss of the sample's parameters) and
flexjoint.analysis.metrics.step_metrics on its position closed loop — an independent
path (python-control interconnection, ssbal realisation, expm discretisation).
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import flexjoint.analysis.modal as modal_mod
import flexjoint.robustness.batch as batch
from flexjoint.analysis.loops import LoopBlocks, nested_loop
from flexjoint.analysis.metrics import step_metrics
from flexjoint.errors import InputError
from flexjoint.models import load_parameter_set, motorlink_ss
from flexjoint.robustness import UncertainBox, corners, random_samples
from flexjoint.robustness.batch import evaluate
from flexjoint.study.printed import printed_tf

P = load_parameter_set("comau_axis1")
KT = 1.0536  # implied by (4.15), see the default config
#: Required agreement with the per-sample computation (task brief: 1e-6 relative).
METRIC_RTOL = 1e-6
#: Eigenvalues of two realisations of the same loop agree to rounding.
POLE_RTOL = 1e-8
SPEC = {"Jm": {"rel": 0.05}, "Jl": {"rel": 0.3}, "Kr": {"rel": 0.1}, "d": {"rel": 0.3}}


def _reference(values, i, Kv, Kp):
    q = P.replace(**{k: float(values[k][i]) for k in ("Jm", "Jl", "fm", "f", "K", "Kr", "d")})
    return nested_loop(motorlink_ss(q), Kv, Kp, LoopBlocks(Kt=float(values["Kt"][i])))


def _check_against_reference(values, res, Kv, Kp):
    for i in range(res.n):
        nl = _reference(values, i, Kv, Kp)
        assert nl.stable == bool(res.stable[i] and res.velocity_stable[i]), i
        if not nl.stable:
            assert math.isnan(res.overshoot[i])
            continue
        m = step_metrics(nl.position.T)
        assert_allclose(res.final_value[i], m.final_value, rtol=METRIC_RTOL)
        # overshoot is a small difference (peak - 1); compare it relative to itself
        assert_allclose(res.overshoot[i], m.overshoot, rtol=METRIC_RTOL, atol=1e-12)
        assert_allclose(res.rise_time[i], m.rise_time, rtol=METRIC_RTOL)
        for b in (0.05, 0.02):
            assert_allclose(res.settling_times[b][i], m.settling_times[b], rtol=METRIC_RTOL)


@pytest.mark.parametrize(
    ("kv", "kp", "n"),
    [
        ("4.13", "4.23", 120),
        ("5.2", "5.3", 25),
        pytest.param("4.13", "4.23", 400, marks=pytest.mark.slow),
        pytest.param("5.2", "5.3", 300, marks=pytest.mark.slow),
    ],
)
def test_batch_metrics_equal_per_sample_reference(kv, kp, n):
    Kv, Kp = printed_tf(kv), printed_tf(kp)
    box = UncertainBox.from_spec(P, KT, {**SPEC, "Kt": {"rel": 0.3}})
    s = random_samples(box, n, seed=11)
    res = batch.evaluate(s.values, Kv, Kp, chunk=50)
    assert res.stable.all()
    _check_against_reference(s.values, res, Kv, Kp)


def test_batch_poles_equal_nested_loop_poles():
    Kv, Kp = printed_tf("4.13"), printed_tf("4.23")
    box = UncertainBox.from_spec(P, KT, {"Kr": {"rel": 0.1}, "Kt": {"rel": 0.3}})
    c = corners(box)
    res = batch.evaluate(c.values, Kv, Kp, keep_poles=True)
    for i in range(c.n):
        ref = np.linalg.eigvals(_reference(c.values, i, Kv, Kp).position.T.A)
        got = res.poles[i]
        for p in ref:  # every reference pole has a batch pole next to it
            assert np.min(np.abs(got - p)) <= POLE_RTOL * (1 + abs(p))


def test_batch_reports_unstable_printed_solution_two():
    # (5.6)/(5.7) with Kt = 1.0536 on the physics plant: the per-sample nested loop
    # has a right-half-plane pair; the batch engine must say so, with NaN metrics
    Kv, Kp = printed_tf("5.6"), printed_tf("5.7")
    box = UncertainBox.from_spec(P, KT, {"Kt": {"rel": 0.05}})
    vals = box.fill({}, 1)
    res = batch.evaluate(vals, Kv, Kp, keep_poles=True)
    ref = _reference(vals, 0, Kv, Kp)
    assert not ref.stable and not res.stable[0]
    assert_allclose(res.spectral_abscissa[0], np.max(ref.position.poles.real), rtol=POLE_RTOL)
    assert math.isnan(res.overshoot[0]) and math.isnan(res.rise_time[0])


def test_fallback_path_equals_modal_path(monkeypatch):
    Kv, Kp = printed_tf("4.13"), printed_tf("4.23")
    box = UncertainBox.from_spec(P, KT, SPEC)
    s = random_samples(box, 6, seed=3)
    modal = batch.evaluate(s.values, Kv, Kp)
    monkeypatch.setattr(modal_mod, "MODAL_COND_MAX", 0.0)  # force the expm path
    fb = batch.evaluate(s.values, Kv, Kp)
    assert fb.fallback.all() and not modal.fallback.any()
    for key in ("overshoot", "rise_time", "settling_time", "final_value"):
        assert_allclose(getattr(fb, key), getattr(modal, key), rtol=METRIC_RTOL, atol=1e-12)


def test_chunks_and_threads_do_not_change_results():
    Kv, Kp = printed_tf("4.13"), printed_tf("4.23")
    box = UncertainBox.from_spec(P, KT, SPEC)
    s = random_samples(box, 40, seed=5)
    a = batch.evaluate(s.values, Kv, Kp, chunk=40)
    b = batch.evaluate(s.values, Kv, Kp, chunk=7, threads=2)
    c = batch.evaluate(s.values, Kv, Kp, chunk=7, processes=2)
    assert np.array_equal(b.rise_time, c.rise_time)  # same chunks: identical arithmetic
    # same arithmetic except the common time grid of each chunk
    assert_allclose(b.rise_time, a.rise_time, rtol=1e-10)
    assert_allclose(b.overshoot, a.overshoot, rtol=1e-8, atol=1e-13)
    assert_allclose(b.settling_time, a.settling_time, rtol=1e-10)


def test_first_order_batch_step_metrics_closed_form():
    # 1/(s/a + 1): rise time ln(9)/a, settling 5 % ln(20)/a, no overshoot
    a = np.array([1.0, 3.0, 50.0])
    m = batch.batch_step_metrics(-a[:, None, None], a[:, None], np.array([1.0]))
    assert_allclose(m.rise_time, np.log(9.0) / a, rtol=1e-12)
    assert_allclose(m.settling_times[0.05], np.log(20.0) / a, rtol=1e-12)
    assert np.all(m.overshoot == 0.0)


def test_second_order_overshoot_closed_form():
    # wn^2/(s^2 + 2 zeta wn s + wn^2): overshoot exp(-pi zeta / sqrt(1 - zeta^2))
    z, wn = np.array([0.2, 0.5, 0.7]), 10.0
    A = np.zeros((3, 2, 2))
    A[:, 0, 1] = 1.0
    A[:, 1, 0] = -(wn**2)
    A[:, 1, 1] = -2 * z * wn
    B = np.tile([0.0, wn**2], (3, 1))
    m = batch.batch_step_metrics(A, B, np.array([1.0, 0.0]))
    assert_allclose(m.overshoot, np.exp(-np.pi * z / np.sqrt(1 - z**2)), rtol=1e-10)
    assert_allclose(m.peak_time, np.pi / (wn * np.sqrt(1 - z**2)), rtol=1e-10)


def test_bad_inputs_name_the_field():
    Kv, Kp = printed_tf("4.13"), printed_tf("4.23")
    box = UncertainBox.from_spec(P, KT, SPEC)
    vals = box.fill({}, 2)
    with pytest.raises(InputError, match="values.Kt: missing"):
        batch.evaluate({k: v for k, v in vals.items() if k != "Kt"}, Kv, Kp)
    with pytest.raises(InputError, match="values.Jq: unknown parameter"):
        batch.evaluate({**vals, "Jq": vals["Jm"]}, Kv, Kp)
    bad = dict(vals, Jm=np.array([0.0136, -1.0]))
    with pytest.raises(InputError, match="values: sample 1 is not physical"):
        batch.evaluate(bad, Kv, Kp)
    with pytest.raises(InputError, match="chunk: must be an integer >= 1"):
        batch.evaluate(vals, Kv, Kp, chunk=0)
    with pytest.raises(InputError, match="Gc_v: must be"):
        batch.evaluate(vals, "K", Kp)


def test_lightly_damped_sample_takes_per_sample_path():
    # zeta = 1e-4 at 100 rad/s: ringing lasts ~1.6e3 s -> too long for the common grid
    z, wn = np.array([0.5, 1e-4]), 100.0
    A = np.zeros((2, 2, 2))
    A[:, 0, 1] = 1.0
    A[:, 1, 0] = -(wn**2)
    A[:, 1, 1] = -2 * z * wn
    B = np.tile([0.0, wn**2], (2, 1))
    m = batch.batch_step_metrics(A, B, np.array([1.0, 0.0]), max_horizon=2.0)
    assert m.fallback.tolist() == [False, True]
    # closed-form overshoot exp(-pi zeta / sqrt(1 - zeta^2)) for both paths
    assert_allclose(m.overshoot, np.exp(-np.pi * z / np.sqrt(1 - z**2)), rtol=1e-9)


def test_settling_excursion_between_grid_points_is_found():
    # regression: this sample's response peaks at 1.0500026 (t = 0.178 s), 2.6e-6
    # above the 5 % band between two grid points; the true 5 % settling time is
    # the exit after that peak (reference: per-sample step_metrics, finer grid)
    Kv, Kp = printed_tf("4.13"), printed_tf("4.23")
    box = UncertainBox.from_spec(P, KT, {**SPEC, "Kt": {"rel": 0.3}})
    s = random_samples(box, 400, seed=11)
    vals = {k: v[100:150] for k, v in s.values.items()}
    res = batch.evaluate(vals, Kv, Kp, chunk=50)
    m = step_metrics(_reference(vals, 28, Kv, Kp).position.T)
    assert m.overshoot > 0.05  # the excursion is real
    assert_allclose(res.settling_times[0.05][28], m.settling_times[0.05], rtol=METRIC_RTOL)
    assert_allclose(res.overshoot[28], m.overshoot, rtol=METRIC_RTOL)


def test_evaluate_executor_gives_identical_results():
    # any executor with map(); chunk boundaries are fixed, so results are bitwise equal
    from concurrent.futures import ThreadPoolExecutor

    p = load_parameter_set("comau_axis1")
    box = UncertainBox.from_spec(p, 1.0536, {"Jl": {"rel": 0.05}, "Kr": {"rel": 0.1}})
    s = random_samples(box, 120, seed=3)
    a = evaluate(s.values, printed_tf("4.13"), printed_tf("4.23"), chunk=50)
    with ThreadPoolExecutor(2) as ex:
        b = evaluate(s.values, printed_tf("4.13"), printed_tf("4.23"), chunk=50, executor=ex)
    for key in ("stable", "overshoot", "rise_time", "final_value"):
        assert np.array_equal(getattr(a, key), getattr(b, key), equal_nan=True), key


def test_evaluate_executor_without_map_rejected():
    p = load_parameter_set("comau_axis1")
    box = UncertainBox.from_spec(p, 1.0536, {"Jl": {"rel": 0.05}})
    s = random_samples(box, 4, seed=0)
    with pytest.raises(InputError, match="executor"):
        evaluate(s.values, printed_tf("4.13"), printed_tf("4.23"), executor=object())


def test_residues_from_open_loop_poles_equal_eigenvector_residues():
    # the nested loop opened at qm is block triangular: its poles are the position
    # controller's, the velocity loop's and 0; residues from poles alone (matrix
    # determinant lemma) must give the metrics of the eigenvector path
    Kv, Kp = printed_tf("4.13"), printed_tf("4.23")
    box = UncertainBox.from_spec(P, KT, {**SPEC, "Kt": {"rel": 0.3}})
    s = random_samples(box, 60, seed=7)
    M = batch.nested_matrices(s.values, Kv, Kp)
    mu = np.concatenate(
        [np.linalg.eigvals(M.Av), np.broadcast_to(M.fixed_poles, (60, M.fixed_poles.size))], axis=1
    )
    # the poles of A + B C are exactly these (independent check with eigvals)
    direct = np.linalg.eigvals(M.A + M.B[:, :, None] * M.C[None, None, :])
    for i in range(0, 60, 15):
        assert_allclose(np.sort_complex(direct[i]), np.sort_complex(mu[i]), rtol=1e-7, atol=1e-9)
    a = batch.batch_step_metrics(M.A, M.B, M.C, M.D)
    b = batch.batch_step_metrics(M.A, M.B, M.C, M.D, open_loop_poles=mu)
    assert not a.fallback.any() and not b.fallback.any()
    RTOL = 1e-8  # both are exact formulas; residue round-off differs (~1e-9 measured)
    for key in ("final_value", "overshoot", "rise_time", "peak_time"):
        assert_allclose(getattr(b, key), getattr(a, key), rtol=RTOL, atol=1e-13, err_msg=key)
    for band in (0.05, 0.02):
        assert_allclose(b.settling_times[band], a.settling_times[band], rtol=RTOL)


def test_residues_from_poles_first_order_closed_form():
    # integrator a/s in unity feedback: T = a/(s + a), open-loop pole 0
    a = np.array([2.0, 5.0])
    m = batch.batch_step_metrics(
        -a[:, None, None], a[:, None], np.array([1.0]), open_loop_poles=np.zeros((2, 1))
    )
    assert_allclose(m.rise_time, np.log(9.0) / a, rtol=1e-12)  # ln 9 / a
    assert not m.fallback.any()


def test_residues_from_wrong_open_loop_poles_fall_back():
    # poles that are not those of A + B C fail the DC-gain check -> per-sample path
    a = np.array([2.0, 5.0])
    m = batch.batch_step_metrics(
        -a[:, None, None], a[:, None], np.array([1.0]), open_loop_poles=np.full((2, 1), -0.5)
    )
    assert m.fallback.all()
    assert_allclose(m.rise_time, np.log(9.0) / a, rtol=1e-6)  # still exact via expm


def test_peak_of_ringing_response_does_not_depend_on_the_chunk():
    # regression (review): r = 1 - e^{-t} + A e^{-σt} sin(ωt) with a small overshoot
    # but strong ringing; batched with a second sample whose faster ringing sets the
    # grid, the higher hump read more than 0.1 x overshoot low on the grid and was
    # not refined. Reference: the closed form on a 25 us grid (peak error < 1e-8).
    def metrics(ws, As):
        ws, As = np.array(ws), np.array(As)
        s, N = 0.02 * ws, len(ws)
        lam = np.stack([-np.ones(N), -s + 1j * ws, -s - 1j * ws], 1)
        a = np.stack([-np.ones(N) + 0j, -0.5j * As, 0.5j * As], 1)
        return modal_mod._metrics_modal(lam, a, np.ones(N), np.full(N, 10.0), (0.05,))

    w0, A0 = 38.7285, 0.3808
    t = np.linspace(0.0, 10.0, 400001)
    r = 1 - np.exp(-t) + A0 * np.exp(-0.02 * w0 * t) * np.sin(w0 * t)
    alone = metrics([w0], [A0])
    paired = metrics([w0, 39.865], [A0, 0.290])
    assert_allclose(alone["overshoot"][0], r.max() - 1, rtol=1e-6)
    assert_allclose(paired["overshoot"][0], alone["overshoot"][0], rtol=1e-10)
    assert_allclose(paired["peak_time"][0], alone["peak_time"][0], rtol=1e-10)


def test_batch_step_metrics_bad_inputs_name_the_field():
    A = np.array([[[-1.0]], [[-2.0]]])
    B = np.array([[1.0], [2.0]])
    C = np.array([1.0])
    with pytest.raises(InputError, match=r"^A: sample 1 is not stable"):
        batch.batch_step_metrics(np.array([[[-1.0]], [[1.0]]]), B, C)
    with pytest.raises(InputError, match=r"^max_horizon"):
        batch.batch_step_metrics(A, B, C, max_horizon=float("nan"))
    with pytest.raises(InputError, match=r"^max_horizon"):
        batch.batch_step_metrics(A, B, C, max_horizon=0.0)
    with pytest.raises(InputError, match=r"^A: must be finite"):
        batch.batch_step_metrics(np.array([[[np.nan]], [[-2.0]]]), B, C)
    with pytest.raises(InputError, match=r"^B: must have shape"):
        batch.batch_step_metrics(A, B[:1], C)
    with pytest.raises(InputError, match=r"^settling_bands"):
        batch.batch_step_metrics(A, B, C, settling_bands=(1.5,))
