"""Tests of flexjoint.cli.benchmark (registered on a local parser, since cli.py
wiring is done separately)."""

from __future__ import annotations

import argparse
import json

import pytest

from flexjoint.cli.benchmark import add_parser, run
from flexjoint.errors import InputError


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="flexjoint")
    sub = p.add_subparsers(dest="command", required=True)
    add_parser(sub)
    return p


def test_help_exits_zero(capsys):
    with pytest.raises(SystemExit) as exc:
        _parser().parse_args(["benchmark", "--help"])
    assert exc.value.code == 0
    assert "--pid" in capsys.readouterr().out


def test_controller_or_pid_is_required():
    with pytest.raises(SystemExit):
        _parser().parse_args(["benchmark"])


def test_pid_nominal_only_writes_json(tmp_path, capsys):
    args = _parser().parse_args(
        ["benchmark", "--pid", "--nominal-only", "--out", str(tmp_path), "-q"]
    )
    assert run(args) == 0
    out = capsys.readouterr().out
    assert "nominal  K = " in out and "stability gain_x2.5: stable" in out
    data = json.loads((tmp_path / "benchmark.json").read_text())
    assert data["passed"] is True and data["groups"]["nominal"]["K"] > 0
    assert set(data["stability_checks"]) == {"gain_x2.5", "delay_x4"}


def test_controller_file_and_bad_input(tmp_path):
    p = tmp_path / "k.json"
    p.write_text(json.dumps({"dt": 0.001, "tf": {"num": [1], "den": [1]}}))
    args = _parser().parse_args(["benchmark", str(p), "--nominal-only", "-q"])
    with pytest.raises(InputError, match="^controller.dt:"):
        run(args)
    args = _parser().parse_args(["benchmark", "--pid", "--plots", "-q"])
    with pytest.raises(InputError, match="^--plots:"):
        run(args)


def test_destabilising_controller_reports_missed_requirement(tmp_path, capsys):
    # u = +50 qm_measured (positive feedback): unstable, the summary says so
    p = tmp_path / "k.json"
    p.write_text(json.dumps({"dt": 0.0005, "tf": {"num": [-50.0], "den": [1.0]}}))
    args = _parser().parse_args(["benchmark", str(p), "--nominal-only", "-q"])
    assert run(args) == 1
    assert "requirement missed: stability" in capsys.readouterr().out


def test_budget_needs_best_and_must_be_positive():
    with pytest.raises(InputError, match="^--budget: only with --best"):
        run(_parser().parse_args(["benchmark", "--pid", "--budget", "3", "-q"]))
    with pytest.raises(InputError, match="^--budget: must be an integer >= 1"):
        run(_parser().parse_args(["benchmark", "--best", "--budget", "0", "-q"]))


def test_hinf_option_designs_and_scores_nominal(tmp_path, capsys):
    from flexjoint.cli import main

    rc = main(["benchmark", "--hinf", "--nominal-only", "-q", "--out", str(tmp_path)])
    assert rc == 0
    out = capsys.readouterr().out
    assert "nominal  K = " in out
    assert (tmp_path / "benchmark.json").is_file()


@pytest.mark.slow
def test_best_writes_a_controller_that_rescores_identically(tmp_path, capsys):
    from flexjoint.cli import main

    out = tmp_path / "best"
    # the recipe on a reduced budget (one design scored after the start's full benchmark);
    # the default budget takes minutes (docs/robot-benchmark.md#record)
    rc = main(["benchmark", "--best", "--budget", "1", "--nominal-only", "-q", "--out", str(out)])
    assert rc == 0
    text = capsys.readouterr().out
    assert "example PID total" in text or "example PID: no total" in text
    assert "search: start total" in text and "after 1 designs" in text
    assert {p.name for p in out.iterdir()} == {
        "benchmark.json", "benchmark_controller.json", "benchmark_controller.h"
    }  # fmt: skip
    first = json.loads((out / "benchmark.json").read_text())
    # re-score the written file: the same controller, anti-windup gain and own limit
    again = tmp_path / "again"
    ctrl = str(out / "benchmark_controller.json")
    assert main(["benchmark", ctrl, "--nominal-only", "-q", "--out", str(again)]) == 0
    second = json.loads((again / "benchmark.json").read_text())
    assert second["groups"]["nominal"]["K"] == first["groups"]["nominal"]["K"]
    assert "own torque limit" in capsys.readouterr().out
