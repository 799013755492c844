"""The scheduled fallback: the splitting logic (fast, with a stand-in search) and, slow,
a real two-piece schedule written and frozen-checked from its files.

No spec was found for which the search meets the specs at each end of the range
alone but not over the whole range.  Tried, on the built-in problem: rise time 0.1,
0.12, 0.15 s; overshoot 0.1, 0.2 %; load recovery 0.3, 0.5 s; peak motor error
3e-5 to 5e-4 rad; phase margins 60 deg (either loop, and velocity with rise 0.15 s);
Jl_max 5000 kg m^2 (also with the noise ceilings x10); Jl_min 10 kg m^2; with and
without the box.  In each case either one controller met the specs over the range
or the Jl_max end failed alone as well.  The branch where both ends pass is covered
by the stand-in search below."""

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import pytest

from flexjoint.autodesign import scheduled
from flexjoint.autodesign.scheduled import (
    HYSTERESIS,
    autodesign_scheduled,
    piece_spec,
    split_range,
)
from flexjoint.autodesign.spec import default_autodesign
from flexjoint.errors import InputError


def test_split_range_geometric_middle_of_failed_pieces_only():
    parts = split_range(100.0, 1600.0)
    assert parts == [(100.0, 400.0), (400.0, 1600.0)]
    parts = split_range(100.0, 1600.0, [(100.0, 400.0)], parts)
    np.testing.assert_allclose([a for a, _ in parts], [100.0, 200.0, 400.0], rtol=1e-12)
    # contiguous and covering the range
    assert parts[0][0] == 100.0 and parts[-1][1] == 1600.0
    assert all(parts[i][1] == parts[i + 1][0] for i in range(len(parts) - 1))


def test_split_range_bad_input():
    with pytest.raises(InputError, match="range"):
        split_range(200.0, 100.0)
    with pytest.raises(InputError, match="failed"):
        split_range(100.0, 400.0, [(1.0, 2.0)])


def test_piece_spec_widened_by_hysteresis_inside_the_range():
    s = default_autodesign()
    m = math.sqrt(s.jl_min * s.jl_max)
    lo, hi = piece_spec(s, s.jl_min, m), piece_spec(s, m, s.jl_max)
    np.testing.assert_allclose(lo.jl_max, m * HYSTERESIS, rtol=1e-12)
    np.testing.assert_allclose(hi.jl_min, m / HYSTERESIS, rtol=1e-12)
    assert lo.jl_min == s.jl_min and hi.jl_max == s.jl_max  # never outside the range
    one = piece_spec(s, s.jl_max, s.jl_max)
    assert one.jl_min == one.jl_max == s.jl_max and one.params.Jl == s.jl_max
    assert lo.limits() == s.limits() and lo.box == s.box  # same specs, same box


@dataclass
class _Fake:
    met: bool
    statement: str
    search: SimpleNamespace


def _fake_search(max_ratio):
    """A stand-in search: the specs are met on a piece no wider than ``max_ratio``."""
    calls = []

    def run(spec, seed=0, progress=None):
        calls.append((spec.jl_min, spec.jl_max))
        ok = spec.jl_max / spec.jl_min <= max_ratio
        return _Fake(ok, "met" if ok else "INFEASIBLE: rise_time", SimpleNamespace(runs=2))

    return run, calls


def test_scheduled_splits_until_pieces_meet(monkeypatch):
    run, calls = _fake_search(4.0)  # the range 122..1648 is 13.5x: two halves of 3.67x
    monkeypatch.setattr(scheduled, "autodesign", run)
    r = autodesign_scheduled(default_autodesign())
    assert r.met and len(r.pieces) == 2
    # whole range, the two ends alone, then the two halves: 5 searches of 2 runs
    assert len(calls) == 5 and r.runs == 10
    assert set(r.pointwise) == {"Jl_min", "Jl_max"}


def test_scheduled_refuses_when_an_end_alone_fails(monkeypatch):
    run, _ = _fake_search(0.5)  # nothing is ever met, not even one inertia
    monkeypatch.setattr(scheduled, "autodesign", run)
    r = autodesign_scheduled(default_autodesign())
    assert not r.met and not r.pieces and "not met even at Jl_min" in r.statement


def test_scheduled_stops_at_max_pieces(monkeypatch):
    run, _ = _fake_search(1.5)  # needs 8 pieces of 1.38x
    monkeypatch.setattr(scheduled, "autodesign", run)
    r = autodesign_scheduled(default_autodesign(), max_pieces=4)
    assert not r.met and r.statement.startswith("INFEASIBLE") and len(r.pieces) == 4
    with pytest.raises(InputError, match="max_pieces"):
        autodesign_scheduled(default_autodesign(), max_pieces=1)


def test_scheduled_single_controller_kept_when_met(monkeypatch):
    run, calls = _fake_search(100.0)
    monkeypatch.setattr(scheduled, "autodesign", run)
    r = autodesign_scheduled(default_autodesign())
    assert r.met and not r.pieces and len(calls) == 1


@pytest.mark.slow
def test_two_piece_schedule_written_and_frozen_checked_from_files(tmp_path):
    """Two real pieces (the built-in problem without its box, halved), written and read back."""
    import json
    from dataclasses import replace

    from flexjoint.autodesign.job import autodesign
    from flexjoint.autodesign.scheduled import ScheduledResult, write_scheduled

    spec = replace(default_autodesign(), box={})
    parts = split_range(spec.jl_min, spec.jl_max)
    pieces = tuple((p, autodesign(piece_spec(spec, *p, i))) for i, p in enumerate(parts))
    assert all(r.met for _, r in pieces), [r.statement for _, r in pieces]
    sr = ScheduledResult(pieces[0][1], pieces, {}, True, "two pieces", 0)
    write_scheduled(spec, sr, tmp_path, plots=False)
    rec = json.loads((tmp_path / "autoschedule.json").read_text())
    frozen = rec["frozen_check"]
    # 200 inertias, those in the 2 % overlap checked with both pieces
    assert frozen["stable"] and frozen["covered"] and frozen["loops"] > 200
    assert rec["met"] and [p["directory"] for p in rec["pieces"]] == ["piece0", "piece1"]
    lo, hi = rec["pieces"][0]["designed_on"], rec["pieces"][1]["designed_on"]
    np.testing.assert_allclose(lo[1] / hi[0], HYSTERESIS**2, rtol=1e-12)  # the overlap
    # the piece that holds Jl is what `flexjoint schedule evaluate` writes
    from flexjoint.autodesign.scheduled import autoschedule_controller_file
    from flexjoint.controller_file import read_controller_file

    jl = 0.5 * (hi[0] + hi[1])
    cf = autoschedule_controller_file(tmp_path / "autoschedule.json", jl)
    own = read_controller_file(tmp_path / "piece1" / "controller.json")
    assert cf.velocity.zpk == own.velocity.zpk and cf.position.zpk == own.position.zpk
    assert cf.plant.parameters["Jl"] == jl


def _fake_autoschedule(tmp_path, pieces=((100.0, 300.0), (290.0, 900.0))):
    import json

    from flexjoint.controller_file import ControllerFile, LoopController, write_controller_file
    from flexjoint.zpk import Zpk

    entries = []
    for i, (a, b) in enumerate(pieces):
        loops = {loop: LoopController(loop, Zpk(float(i + 1), [], [-1.0 - i]))
                 for loop in ("velocity", "position")}  # fmt: skip
        write_controller_file(ControllerFile(name=f"p{i}", loops=loops),
                              tmp_path / f"piece{i}" / "controller.json")  # fmt: skip
        entries.append({"range": [a, b], "directory": f"piece{i}"})
    rec = {"format": "flexjoint.autoschedule", "version": 1, "name": "x", "pieces": entries}
    (tmp_path / "autoschedule.json").write_text(json.dumps(rec))
    return tmp_path / "autoschedule.json"


def test_autoschedule_controller_file_selects_the_piece_holding_jl(tmp_path):
    from flexjoint.autodesign.scheduled import autoschedule_controller_file

    path = _fake_autoschedule(tmp_path)
    assert autoschedule_controller_file(path, 150.0).velocity.zpk.gain == 1.0
    assert autoschedule_controller_file(path, 295.0).velocity.zpk.gain == 1.0  # overlap: lower
    cf = autoschedule_controller_file(path, 500.0)
    assert cf.velocity.zpk.gain == 2.0 and "piece 1 (piece1)" in cf.conventions["schedule"]
    with pytest.raises(InputError, match=r"--jl: must lie in the schedule's range \[100, 900\]"):
        autoschedule_controller_file(path, 1000.0)


def test_autoschedule_controller_file_bad_files(tmp_path):
    import json

    from flexjoint.autodesign.scheduled import autoschedule_controller_file

    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "flexjoint.schedule", "version": 1}))
    with pytest.raises(InputError, match="path.format: must be 'flexjoint.autoschedule'"):
        autoschedule_controller_file(bad, 200.0)
    bad.write_text(json.dumps({"format": "flexjoint.autoschedule", "version": 1, "pieces": [{}]}))
    with pytest.raises(InputError, match=r"path.pieces\[0\]: needs range"):
        autoschedule_controller_file(bad, 200.0)
    bad.write_text("{")
    with pytest.raises(InputError, match="path: not a JSON file"):
        autoschedule_controller_file(bad, 200.0)


def test_cli_schedule_evaluate_reads_an_autoschedule(tmp_path, capsys):
    from flexjoint.cli.main import main
    from flexjoint.controller_file import read_controller_file

    path = _fake_autoschedule(tmp_path)
    out = tmp_path / "ev"
    assert main(["schedule", "evaluate", str(path), "--jl", "500", "--out", str(out)]) == 0
    assert read_controller_file(out / "controller.json").position.zpk.gain == 2.0
    assert main(["schedule", "evaluate", str(path), "--jl", "5000", "--out", str(out / "x")]) == 2
    assert "--jl: must lie in the schedule's range" in capsys.readouterr().err
    assert not (out / "x").exists()
