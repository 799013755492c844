"""Fuzz of the H-infinity solvers (benchmarks/fuzz.py) on a seeded subset, and its checker.

The generator is benchmarks/fuzzgen.py; the checker (benchmarks/fuzzcheck.py)
shares no code with flexjoint, and its own tests here use closed-form
references.  The subset is the first :data:`N_SUBSET` problems of seed 0 (a
prefix of ``python benchmarks/fuzz.py --n 1000``), the central solver on all of
them and the LMI solver on the first :data:`N_LMI`; every call runs in a worker
process under :data:`TIMEOUT`.
"""

from __future__ import annotations

import math
import sys
from collections import Counter
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import fuzz  # noqa: E402
import fuzzcheck as fc  # noqa: E402
import fuzzgen  # noqa: E402

N_SUBSET = 100
N_LMI = 20
TIMEOUT = 60.0
SEED = 0

_K0 = (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)))


def _static(k: float) -> tuple:
    return (*_K0, np.array([[k]]))


# --------------------------------------------------------------------------- the checker


def test_checker_static_loop_norm_is_the_closed_form():
    # G = 1/(s+1), K = 2, W1 = 0.5/(s+1): W1 S = 0.5/(s+3), norm 1/6 at w = 0
    c = fc.check_controller(
        fc.Zpk((), (-1.0,), 1.0), fc.Zpk((), (-1.0,), 0.5), None, None, _static(2.0), 1 / 6
    )
    assert c.verdict == "verified" and c.stable
    assert_allclose(c.norm, 1 / 6, rtol=1e-9)  # closed form
    # the same controller with a reported gamma 1 % too low is wrong
    c = fc.check_controller(
        fc.Zpk((), (-1.0,), 1.0), fc.Zpk((), (-1.0,), 0.5), None, None, _static(2.0), 0.99 / 6
    )
    assert c.verdict == "wrong" and "exceeds" in c.reason


def test_checker_finds_a_sharp_resonance_peak():
    # G = wn^2/(s (s + 2 zeta wn)), K = 1: T = wn^2/(s^2 + 2 zeta wn s + wn^2),
    # peak |T| = 1/(2 zeta sqrt(1 - zeta^2)) at wn sqrt(1 - 2 zeta^2) (closed form);
    # zeta = 1e-3 makes it 0.2 % wide, narrower than the grid spacing at 1e3 rad/s
    wn, zeta = 1e3, 1e-3
    peak = 1.0 / (2 * zeta * math.sqrt(1 - zeta**2))
    G = fc.Zpk((), (0.0, -2 * zeta * wn), wn**2)
    w1 = fc.Zpk((), (), 1e-9)  # negligible against the peak (1e-9 x |S| <= 2e-9)
    c = fc.check_controller(G, w1, None, fc.Zpk((), (), 1.0), _static(1.0), peak)
    assert c.verdict == "verified"
    assert_allclose(c.norm, peak, rtol=1e-9)
    assert_allclose(c.peak_frequency, wn * math.sqrt(1 - 2 * zeta**2), rtol=1e-6)


def test_checker_marginal_loop_is_unstable_in_extended_precision():
    # G = 1/s, K = 0: the loop's pole is exactly 0, decided in 60 digits
    c = fc.check_controller(
        fc.Zpk((), (0.0,), 1.0), fc.Zpk((), (-1e-3,), 1.0), None, None, _static(0.0), 1e3
    )
    assert c.verdict == "wrong" and not c.stable
    assert c.stability_method == f"mpmath-{fc.MP_DPS}"
    # undamped plant 1/(s^2 + 1), K = 0: poles +-j
    c = fc.check_controller(
        fc.Zpk((), (1j, -1j), 1.0), fc.Zpk((), (-1e-3,), 1.0), None, None, _static(0.0), 1e3
    )
    assert c.verdict == "wrong" and "unstable" in c.reason


def test_checker_unstable_loop_is_wrong():
    # G = 1/(s - 1), K = 0.5: pole at 1 - 0.5 = +0.5
    c = fc.check_controller(
        fc.Zpk((), (1.0,), 1.0), fc.Zpk((), (-1.0,), 1.0), None, None, _static(0.5), 1e6
    )
    assert c.verdict == "wrong" and not c.stable
    assert_allclose(c.max_real, 0.5, rtol=1e-12)


def test_checker_realisation_matches_the_product_form():
    f = fc.Zpk((-3 + 4j, -3 - 4j, 5.0), (0.0, -1.0, -2 + 1j, -2 - 1j), 3.0)
    A, B, C, D = fc.realize(f)
    assert A.shape == (4, 4)
    for s in (0.3j, 1.7j, 40j):
        h = (C @ np.linalg.solve(s * np.eye(4) - A, B) + D)[0, 0]
        assert_allclose(h, f(s), rtol=1e-12)  # same rational function, two ways


#: The lmi-central controller of seed 0 problem 143 (undamped plant, W1 only): its
#: closed loop has poles -6.4e-6 +- 263.49818j beside the plant's axis poles, and a
#: peak 1e-8 wide that flexjoint's verification missed (it reported 0.5829).
K143 = (
    [
        [-4271.554348214776, -2191.981528316746, -1259.4060546218543, 2141.7186248358757],
        [4095.9999999999995, -1e-05, 0.0, 0.0],
        [0.0, 2047.9999999999998, -63.80494284726786, 0.0],
        [0.0, 0.0, 5.576985032485951e-14, -0.05844952017862906],
    ],
    [[0.0], [0.0], [0.0], [1624.2535995332955]],
    [[447.927707317222, 228.08007617556652, 132.06501005532354, -224.58689211999237]],
    [[0.0]],
)


def test_verify_and_checker_agree_on_the_narrow_peak_of_problem_143():
    import control

    from flexjoint.synthesis import mixsyn_plant, verify

    pb = fuzzgen.make_problem(0, 143)
    assert pb.kind == "undamped" and pb.w2 is None and pb.w3 is None
    K = tuple(np.array(M) for M in K143)
    c = fc.check_controller(
        fuzzgen.check_zpk(pb.G), fuzzgen.check_zpk(pb.w1), None, None, K, 0.5829
    )
    assert c.verdict == "wrong" and c.stable
    assert c.norm > 0.8 and abs(c.peak_frequency - 263.498186) < 1e-5
    v = verify(mixsyn_plant(fuzzgen.build(pb.G), fuzzgen.build(pb.w1)), control.ss(*K), 0.5829)
    assert v.stable and not v.passed
    # two independent measurements (product-form response here, flexjoint's
    # state-space grid there) of a peak 1e-8 wide
    assert_allclose(v.hinf_norm, c.norm, rtol=1e-6)


# --------------------------------------------------------------------------- the generator


def test_generator_is_seeded_and_prefix_stable():
    a = fuzzgen.generate(30, seed=3)
    b = fuzzgen.generate(60, seed=3)[:30]
    assert [asdict(p) for p in a] == [asdict(p) for p in b]
    assert asdict(fuzzgen.make_problem(4, 7)) != asdict(fuzzgen.make_problem(3, 7))


def test_generator_covers_every_class_and_about_15_percent_invalid():
    pbs = fuzzgen.generate(1000, seed=SEED)
    kinds = Counter(p.kind for p in pbs)
    invalid = Counter(p.invalid for p in pbs if p.invalid)
    assert set(kinds) == set(fuzzgen.PLANT_KINDS)
    assert set(invalid) == set(fuzzgen.INVALID_KINDS)
    # binomial(1000, 0.15): mean 150, sigma 11.3
    assert 110 <= sum(invalid.values()) <= 190
    # every valid weight is stable and proper, every plant proper (the checker's premise)
    for p in pbs:
        if p.invalid:
            continue
        for spec in (p.G, p.w1, p.w2, p.w3):
            f = fuzzgen.check_zpk(spec)
            if f is not None:
                assert len(f.z) <= len(f.p)
        for spec in (p.w1, p.w2, p.w3):
            f = fuzzgen.check_zpk(spec)
            if f is not None:
                assert all(complex(x).real < 0 for x in f.p)


# --------------------------------------------------------------------------- the subset


@pytest.fixture(scope="module")
def subset():
    run = fuzz.run_fuzz(N_SUBSET, SEED, ("central", "lmi"), TIMEOUT, limits={"lmi": N_LMI})
    print("\n" + fuzz.format_table(run))
    return run


def _where(run, solver, outcomes):
    return [
        (r["problem"]["index"], r["problem"]["kind"], r["problem"]["invalid"], r.get("message"))
        for r in run.failures(solver, outcomes)
    ]


@pytest.mark.slow
def test_fuzz_subset_no_wrong_controller_and_no_timeout(subset):
    for s in subset.solvers:
        c = subset.counts(s)
        assert c["n_valid"] + c["n_invalid"] == (N_LMI if s == "lmi" else N_SUBSET)
        assert c["wrong"] == 0, _where(subset, s, ("wrong",))
        assert c["timeout"] == 0, _where(subset, s, ("timeout",))
        assert c["check-failed"] == 0, _where(subset, s, ("check-failed",))
    # the central solver solves most valid problems (measured 78 of 86 on the 100)
    c = subset.counts("central")
    assert c["verified"] >= 0.8 * c["n_valid"]
    both, nc = subset.lmi_rate()
    print(f"lmi verified on {both} of the {nc} problems central verified (first {N_LMI})")


@pytest.mark.slow
def test_fuzz_subset_no_crash(subset):
    for s in subset.solvers:
        assert subset.counts(s)["crash"] == 0, _where(subset, s, ("crash",))


@pytest.mark.slow
def test_fuzz_subset_every_invalid_problem_refused(subset):
    for s in subset.solvers:
        c = subset.counts(s)
        assert c["refused"] == c["n_invalid"], _where(subset, s, ("accepted-invalid", "crash"))


@pytest.mark.slow
def test_fuzz_subset_lower_bound_below_every_achieved_norm(subset):
    for s in subset.solvers:
        lbs = [
            (r["problem"]["index"], r.get("lb_ratio"))
            for r in subset.failures(s, ("verified", "wrong"))
            if r.get("lb_violation")
        ]
        assert lbs == [], (s, lbs)


def test_merge_joins_runs_of_different_solvers_and_judges_bounds_across_them(tmp_path):
    # two hand-made one-problem runs, one per solver: the merged record holds both
    # results, and a lower bound of one solver above the other's verified norm
    # (by more than LB_RTOL) is flagged only once they are joined
    pb = asdict(fuzzgen.make_problem(SEED, 0))

    def run(solver, outcome, norm, lower):
        res = {"solver": solver, "outcome": outcome, "gamma_lower": lower}
        if outcome == "verified":
            res["check"] = {"norm": norm}
        return {
            "solvers": [solver],
            "skipped": {},
            "elapsed": 1.0,
            "records": [{"problem": pb, "results": {solver: res}}],
        }

    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text(fuzz.json.dumps(run("central", "verified", 1.0, 0.5)))
    b.write_text(fuzz.json.dumps(run("lmi", "verified", 2.0, 1.5)))
    m = fuzz.merge_runs([str(a), str(b)])
    assert m.solvers == ("central", "lmi") and len(m.records) == 1
    res = m.records[0]["results"]
    assert set(res) == {"central", "lmi"}
    assert res["lmi"]["lb_violation"] is True  # 1.5 > (1 + LB_RTOL) x central's 1.0
    assert res["central"]["lb_violation"] is False
