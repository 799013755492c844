"""`flexjoint analyze` (flexjoint.cli.analyze): config schema, outputs, exit status."""

import argparse
import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.analysis.loops import LoopBlocks, nested_loop
from flexjoint.analysis.metrics import step_metrics
from flexjoint.cli import analyze as cli_analyze
from flexjoint.design.config import default_config_text
from flexjoint.errors import InputError
from flexjoint.models import load_parameter_set, motorlink_ss
from flexjoint.study.printed import printed_tf

UNC = """
[uncertainty]
method = "{method}"
samples = 40
points = 3
worst_case = false
[uncertainty.parameters]
Kr = {{rel = 0.10}}
Jl = {{rel = 0.05}}
[uncertainty.controllers]
velocity = "4.13"
position = "4.23"
"""


def _run(tmp_path, text, *extra):
    cfg = tmp_path / "c.toml"
    cfg.write_text(default_config_text() + text)
    p = argparse.ArgumentParser(prog="flexjoint")
    cli_analyze.add_parser(p.add_subparsers(dest="command"))
    a = p.parse_args(["analyze", str(cfg), "--out", str(tmp_path / "out"), "-q", *extra])
    return a.func(a), tmp_path / "out"


def test_analyze_lhs_writes_outputs_and_exit_status(tmp_path, capsys):
    rc, out = _run(tmp_path, UNC.format(method="lhs"), "--no-figures", "--samples", "30")
    # default position requirements: overshoot <= 1 %; the Kr range exceeds it somewhere
    summ = json.loads((out / "summary.json").read_text())
    checks = summ["requirements"]["checks"][0]
    assert rc == (0 if checks["all_passed"] == 30 else 1)
    lines = (out / "samples.csv").read_text().splitlines()
    assert len(lines) == 31
    assert summ["rows"][0]["stable"] == 30
    assert all(np.isfinite(summ["rows"][0]["phase_margin"]))  # batched margins in the row
    assert "stable" in capsys.readouterr().out
    # one sample recomputed independently: nested_loop + step_metrics
    head = lines[0].split(",")
    row = dict(zip(head, lines[1].split(","), strict=True))
    p = load_parameter_set("comau_axis1").replace(Kr=float(row["Kr"]), Jl=float(row["Jl"]))
    nl = nested_loop(motorlink_ss(p), printed_tf("4.13"), printed_tf("4.23"), LoopBlocks(Kt=1.0536))
    m = step_metrics(nl.position.T)
    assert_allclose(float(row["rise_time"]), m.rise_time, rtol=1e-6)  # batch tolerance
    assert_allclose(float(row["overshoot"]), m.overshoot, rtol=1e-6)


def test_analyze_grid_one_file_per_parameter_with_nichols(tmp_path):
    rc, out = _run(tmp_path, UNC.format(method="grid"))
    # the grid's low-Kr point (0.9 Kr) overshoots the default 1 % limit; recomputed
    # independently (nested_loop + step_metrics), so the exit status must be 1
    row = (out / "samples_Kr.csv").read_text().splitlines()
    rec = dict(zip(row[0].split(","), row[1].split(","), strict=True))
    q = load_parameter_set("comau_axis1")
    assert_allclose(float(rec["Kr"]), 0.9 * q.Kr, rtol=1e-12)
    nl = nested_loop(
        motorlink_ss(q.replace(Kr=0.9 * q.Kr)),
        printed_tf("4.13"),
        printed_tf("4.23"),
        LoopBlocks(Kt=1.0536),
    )
    assert step_metrics(nl.position.T).overshoot > 0.01
    assert rc == 1
    assert (out / "samples_Kr.csv").exists() and (out / "samples_Jl.csv").exists()
    assert (out / "nichols.svg").read_text().lstrip().startswith("<?xml")
    rows = json.loads((out / "summary.json").read_text())["rows"]
    assert [r["n"] for r in rows] == [3, 3]


def test_analyze_worst_case_in_summary(tmp_path):
    text = UNC.format(method="corners").replace("worst_case = false", "worst_case = true")
    _, out = _run(tmp_path, text, "--no-figures")
    wc = json.loads((out / "summary.json").read_text())["worst_case_overshoot"]
    # worst overshoot is not below the worst corner (search starts from the corners)
    rows = json.loads((out / "summary.json").read_text())["rows"]
    assert wc["value"] >= rows[0]["overshoot"][1] - 1e-12
    assert np.isfinite(wc["value"]) and not wc["unstable"]


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("\n[uncertainty]\nmethod = 'sobol'\n", r"uncertainty\.parameters: missing"),
        ("\n[uncertainty]\nmethod = 'lhs'\n", r"uncertainty\.parameters: missing"),
        (UNC.format(method="sobol"), r"uncertainty\.method: must be one of"),
        (UNC.format(method="lhs").replace("points = 3", "pts = 3"), r"uncertainty\.pts: unknown"),
        (UNC.format(method="lhs").replace("samples = 40", "samples = 0"), r"uncertainty\.samples"),
        (UNC.format(method="lhs").replace("rel = 0.10", "rel = 2.0"), r"uncertainty\.Kr\.rel"),
        (UNC.format(method="lhs").replace('"4.23"', '"4.99"'), r"eq: no printed"),
    ],
)
def test_analyze_bad_config_names_field(tmp_path, text, match):
    with pytest.raises(InputError, match=match):
        _run(tmp_path, text, "--no-figures")


def test_analyze_controllers_from_design_json_with_nichols(tmp_path):
    # a controller.json in the layout of `flexjoint design` (zpk roots as [re, im])
    from flexjoint.lti import to_zpk

    rec = {}
    for loop, eq in (("velocity", "4.13"), ("position", "4.23")):
        Gz = to_zpk(printed_tf(eq))
        k, z, p = Gz.gain, Gz.zeros, Gz.poles
        rec[loop] = {
            "zpk": {
                "gain": k,
                "zeros": [[x.real, x.imag] for x in z],
                "poles": [[x.real, x.imag] for x in p],
            }
        }
    (tmp_path / "controller.json").write_text(json.dumps(rec))
    text = UNC.format(method="corners").replace(
        'velocity = "4.13"\nposition = "4.23"', 'json = "controller.json"'
    )
    rc, out = _run(tmp_path, text)
    summ = json.loads((out / "summary.json").read_text())
    assert summ["controllers"]["origin"].startswith("loaded from")
    assert (out / "nichols.svg").exists()
    # same controllers as the printed ones: same rise-time range as the printed run
    rc2, out2 = _run(
        tmp_path, UNC.format(method="corners"), "--no-figures", "--out", str(tmp_path / "o2")
    )
    rows2 = json.loads((tmp_path / "o2" / "summary.json").read_text())["rows"]
    assert_allclose(summ["rows"][0]["rise_time"], rows2[0]["rise_time"], rtol=1e-9)
    assert rc == rc2


def test_analyze_writes_histograms_scatter_and_report(tmp_path):
    rc, out = _run(tmp_path, UNC.format(method="lhs"), "--samples", "24")
    # exit 1 exactly when a sample misses the default position requirements
    # (overshoot <= 1 %, rise time <= 0.2 s) or is unstable, read from samples.csv
    lines = (out / "samples.csv").read_text().splitlines()
    head = lines[0].split(",")
    rows = [dict(zip(head, ln.split(","), strict=True)) for ln in lines[1:]]
    assert len(rows) == 24
    miss = any(
        r["stable"] != "1" or float(r["overshoot"]) > 0.01 or float(r["rise_time"]) > 0.2
        for r in rows
    )
    assert rc == (1 if miss else 0)
    for name in ("nichols.svg", "histograms.svg", "scatter.svg"):
        assert (out / name).read_text().lstrip().startswith("<?xml"), name
    html = (out / "report.html").read_text()
    assert "Uncertainty box" in html and "Ranges over the samples" in html
    assert html.count("<svg") >= 3  # the three figures are inlined
    # the report's table is the same text as table.txt
    first = (out / "table.txt").read_text().splitlines()[0].split()[0]
    assert first in html


def test_analyze_output_set_is_not_half_written_on_failure(tmp_path, monkeypatch):
    # a figure that fails leaves no file of the set behind (all-or-nothing write)
    import flexjoint.plots.robustness as pr

    def boom(*a, **k):
        raise RuntimeError("figure failed")

    monkeypatch.setattr(pr, "metric_scatter", boom)
    with pytest.raises(RuntimeError, match="figure failed"):
        _run(tmp_path, UNC.format(method="lhs"), "--samples", "12")
    out = tmp_path / "out"
    assert not out.exists() or not any(out.iterdir())
