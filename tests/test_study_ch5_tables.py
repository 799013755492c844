"""Chapter-5 reproduction (flexjoint.study.ch5_tables) and the output tables."""

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.analysis.loops import LoopBlocks, nested_loop
from flexjoint.analysis.metrics import step_metrics
from flexjoint.errors import InputError
from flexjoint.models import load_parameter_set, motorlink_ss
from flexjoint.robustness import UncertainBox, corners
from flexjoint.robustness.batch import evaluate
from flexjoint.robustness.tables import summary_row, write_csv, write_json
from flexjoint.study.ch5_tables import reproduce_chapter5, table51_rows
from flexjoint.study.claims import STATUSES
from flexjoint.study.printed import printed_tf

P = load_parameter_set("comau_axis1")
METRIC_RTOL = 1e-6  # batch engine vs per-sample step_metrics (task requirement)
POLE_RTOL = 1e-9  # the same state-space closed loop, eigenvalues recomputed


@pytest.fixture(scope="module")
def ch5():
    return reproduce_chapter5(points=3)


def test_claims_include_the_printed_kr_bounds(ch5):
    # SPEC §6 chapter 5 prints 172.215 <= Kr <= 210.485 for Kr ± 10 %
    got = {(c.eq, c.quantity): c for c in ch5.claims}
    assert len(got) == len(ch5.claims)  # (eq, quantity) unique
    for q in ("kr_low", "kr_high"):
        assert got[("Table 5.1", q)].status == "reproduced"
    assert_allclose(got[("Table 5.1", "kr_low")].computed, 0.9 * P.Kr, rtol=1e-15)


def test_every_claim_has_a_status_and_a_note_when_not_reproduced(ch5):
    for c in ch5.claims:
        assert c.status in STATUSES
        if c.status != "reproduced":
            assert "criterion" in c.note or "NOT internally stable" in c.note, c


def test_solution_two_reported_unstable_with_poles(ch5):
    # independent check: the per-sample nested loop of (5.6)/(5.7) at Kt = 1.0536
    nl = nested_loop(motorlink_ss(P), printed_tf("5.6"), printed_tf("5.7"), LoopBlocks(Kt=1.0536))
    bad = nl.position.poles[nl.position.poles.real >= 0]
    assert not nl.stable and bad.size == 2
    print(f"\n(5.6)/(5.7) unstable closed-loop poles: {bad}")
    rep = ch5.pairs["solution II"]
    assert not rep.nominal_stable
    assert "NOT internally stable" in rep.nominal_note
    assert f"{bad[0].real:.6g}" in rep.nominal_note
    assert all(r["stable"] == 0 for r in rep.rows)
    assert_allclose(
        sorted(rep.verdicts["physics"].unstable_poles, key=lambda z: z.imag),
        sorted(bad, key=lambda z: z.imag),
        rtol=POLE_RTOL,
    )
    # the claims say so plainly: differs, with the poles in the note
    got = {(c.eq, c.quantity): c for c in ch5.claims}
    for q in ("nested_loop_stable", "nested_loop_stable_on_printed_plant"):
        c = got[("5.7", q)]
        assert c.status == "differs" and c.computed == 0.0 and c.thesis == 1.0
        assert "unstable closed-loop poles" in c.note
    assert f"{bad[0].real:.6g}" in got[("5.7", "nested_loop_stable")].note
    assert got[("5.6", "velocity_loop_stable")].status == "reproduced"  # inner loop is fine
    for q in ("robust_stability", "robust_in_rise_time", "rise_time_spread_below_chapter4"):
        c = got[("5.6–5.7", q)]
        assert c.status == "differs" and f"{bad[0].real:.6g}" in c.note


def test_solution_one_robust_in_overshoot_by_independent_corners(ch5):
    # the claim's criterion recomputed per sample with step_metrics on the (Kt ± 30 %, Kr ± 10 %)
    # corners: stable, overshoot <= 10 % (SPEC §3) and below the chapter-4 pair's worst case
    box = UncertainBox.from_spec(P, 1.0536, {"Kt": {"rel": 0.30}, "Kr": {"rel": 0.10}})
    c = corners(box)
    worst = {}
    for pair in (("5.2", "5.3"), ("4.13", "4.23")):
        ov = []
        for i in range(c.n):
            nl = nested_loop(
                motorlink_ss(P.replace(Kr=float(c.values["Kr"][i]))),
                printed_tf(pair[0]),
                printed_tf(pair[1]),
                LoopBlocks(Kt=float(c.values["Kt"][i])),
            )
            assert nl.stable
            ov.append(step_metrics(nl.position.T).overshoot)
        worst[pair] = max(ov)
    print(f"\nworst corner overshoot: {worst}")
    assert worst[("5.2", "5.3")] <= 0.1  # spec ŝ <= 0.1 (SPEC §3)
    assert worst[("5.2", "5.3")] < worst[("4.13", "4.23")]
    got = {(cl.eq, cl.quantity): cl for cl in ch5.claims}
    for q in ("robust_stability", "robust_in_overshoot", "overshoot_range_below_chapter4"):
        assert got[("5.2–5.3", q)].status == "reproduced", q
    assert "ŝ <= 0.1" in got[("5.2–5.3", "robust_in_overshoot")].note


def test_verdicts_on_three_plants(ch5):
    for rep in ch5.pairs.values():
        assert set(rep.verdicts) == {"physics", "fm_printed", "printed_plant"}
        assert rep.to_dict()["verdicts"]["physics"]["position_stable"] == rep.nominal_stable


def test_stable_pairs_rows_cover_table51_and_corners(ch5):
    n_rows = len(table51_rows(P, 1.0536)) + 4  # 8 Table 5.1 rows + 4 corner sets
    for name in ("chapter 4", "solution I"):
        rep = ch5.pairs[name]
        assert rep.nominal_stable and len(rep.rows) == n_rows
        assert [r["n"] for r in rep.rows[-4:]] == [4, 16, 4, 16]


def test_chapter4_kr_corner_row_matches_per_sample_metrics(ch5):
    # the (Kt ± 5 %, Kr ± 10 %) corner row, recomputed corner by corner with step_metrics
    box = UncertainBox.from_spec(P, 1.0536, {"Kt": {"rel": 0.05}, "Kr": {"rel": 0.10}})
    c = corners(box)
    ov, tr = [], []
    for i in range(c.n):
        q = P.replace(Kr=float(c.values["Kr"][i]))
        nl = nested_loop(
            motorlink_ss(q),
            printed_tf("4.13"),
            printed_tf("4.23"),
            LoopBlocks(Kt=float(c.values["Kt"][i])),
        )
        m = step_metrics(nl.position.T)
        ov.append(m.overshoot)
        tr.append(m.rise_time)
    row = ch5.pairs["chapter 4"].rows[-4]
    assert_allclose(row["overshoot"], [min(ov), max(ov)], rtol=METRIC_RTOL)
    assert_allclose(row["rise_time"], [min(tr), max(tr)], rtol=METRIC_RTOL)


def test_reproduce_rejects_bad_points_and_kt():
    with pytest.raises(InputError, match="points: must be an integer >= 2"):
        reproduce_chapter5(points=1)
    with pytest.raises(InputError, match="Kt: must be a positive number"):
        reproduce_chapter5(points=2, Kt=-1.0)


def test_csv_and_json_outputs_round_trip(tmp_path):
    box = UncertainBox.from_spec(P, 1.0536, {"Kr": {"rel": 0.1}, "Kt": {"rel": 0.3}})
    s = corners(box)
    r = evaluate(s.values, printed_tf("4.13"), printed_tf("4.23"))
    text = write_csv(tmp_path / "s.csv", r).read_text()
    lines = text.splitlines()
    head = lines[0].split(",")
    assert len(lines) == 1 + s.n and "overshoot" in head
    col = head.index("rise_time")
    assert_allclose([float(x.split(",")[col]) for x in lines[1:]], r.rise_time, rtol=1e-15)
    row = summary_row(s, r)
    data = json.loads(write_json(tmp_path / "t.json", {"rows": [row]}).read_text())
    assert_allclose(data["rows"][0]["overshoot"], [np.min(r.overshoot), np.max(r.overshoot)])
    assert not list(tmp_path.glob(".*.tmp"))  # atomic writes leave no temp files
