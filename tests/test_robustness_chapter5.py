"""Chapter-5 reproduction (flexjoint.robustness.chapter5) and the output tables."""

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import InputError
from flexjoint.loops import LoopBlocks, nested_loop
from flexjoint.metrics import step_metrics
from flexjoint.models import load_parameter_set, motorlink_ss
from flexjoint.robustness import UncertainBox, corners
from flexjoint.robustness.batch import evaluate
from flexjoint.robustness.chapter5 import reproduce_chapter5, table51_rows
from flexjoint.robustness.tables import summary_row, write_csv, write_json
from flexjoint.study.printed import printed_tf

P = load_parameter_set("comau_axis1")
METRIC_RTOL = 1e-6  # batch engine vs per-sample step_metrics (task requirement)


@pytest.fixture(scope="module")
def ch5():
    return reproduce_chapter5(points=3)


def test_claims_are_the_printed_kr_bounds(ch5):
    # SPEC §6 chapter 5 prints 172.215 <= Kr <= 210.485 for Kr ± 10 %
    got = {c.quantity: c for c in ch5.claims}
    assert set(got) == {"kr_low", "kr_high"}
    assert all(c.status == "reproduced" for c in ch5.claims)
    assert_allclose(got["kr_low"].computed, 0.9 * P.Kr, rtol=1e-15)


def test_solution_two_reported_unstable_with_poles(ch5):
    # independent check: the per-sample nested loop of (5.6)/(5.7) at Kt = 1.0536
    nl = nested_loop(motorlink_ss(P), printed_tf("5.6"), printed_tf("5.7"), LoopBlocks(Kt=1.0536))
    bad = nl.position.poles[nl.position.poles.real >= 0]
    assert not nl.stable and bad.size == 2
    rep = ch5.pairs["solution II"]
    assert not rep.nominal_stable
    assert "NOT internally stable" in rep.nominal_note
    assert f"{bad[0].real:.6g}" in rep.nominal_note
    assert all(r["stable"] == 0 for r in rep.rows)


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


def test_reproduce_rejects_bad_points():
    with pytest.raises(InputError, match="points: must be an integer >= 2"):
        reproduce_chapter5(points=1)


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
