"""`flexjoint simulate` and the optional [simulation] config table."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.analysis.loops import LoopBlocks
from flexjoint.cli import main
from flexjoint.design.config import default_config_text, parse_config, parse_simulation
from flexjoint.errors import InputError
from flexjoint.fileio import lti_to_dict
from flexjoint.models import load_parameter_set
from flexjoint.simulate.nested import NestedControllers, SimulationSettings, simulate_nested
from flexjoint.simulate.output import CSV_COLUMNS, load_controllers
from flexjoint.study.printed import printed_tf

FILES = {"simulation.json", "simulation.csv", "simulation.svg"}


def _study_controllers() -> NestedControllers:
    # the study's printed chapter-4 pair (4.13)/(4.23), Kt = 1.0536 (SPEC §2.4, §6)
    return NestedControllers(
        load_parameter_set("comau_axis1"), LoopBlocks(Kt=1.0536), printed_tf("4.13"),
        printed_tf("4.23"), name="study",
    )  # fmt: skip


@pytest.fixture
def controller_json(tmp_path):
    """A controller.json in the layout of `flexjoint design` (zpk + ss, blocks, plant)."""
    c = _study_controllers()
    p = c.params
    rec = {
        "name": "study",
        "velocity": lti_to_dict(printed_tf("4.13")),
        "position": lti_to_dict(printed_tf("4.23")),
        "blocks": {"Kt": 1.0536, "Gs": c.blocks.Gs, "Gf": c.blocks.Gf, "Gr": 1.0, "Kd": 1.0},
        "plant": {
            "parameters": {k: getattr(p, k) for k in ("Jm", "Jl", "fm", "f", "K", "Kr", "d")}
        },
    }
    path = tmp_path / "controller.json"
    path.write_text(json.dumps(rec))
    return path


def _read(out):
    rec = json.loads((out / "simulation.json").read_text())
    lines = (out / "simulation.csv").read_text().splitlines()
    return rec, lines


# --------------------------------------------------------------------------- CLI
def test_simulate_with_controller_writes_files_exit_0(tmp_path, controller_json, capsys):
    out = tmp_path / "out"
    rc = main(["simulate", "--controller", str(controller_json), "--out", str(out),
               "--amplitude", "0.01", "-q"])  # fmt: skip
    assert rc == 0  # the small step meets the default config's position/link requirements
    assert {p.name for p in out.iterdir()} == FILES
    rec, lines = _read(out)
    assert lines[0] == ",".join(n for n, _, _ in CSV_COLUMNS)
    data = np.loadtxt(lines[1:], delimiter=",")
    assert data.shape == (rec["samples"], len(CSV_COLUMNS))
    # reference: the same simulation through the Python API (controllers from the file)
    api = simulate_nested(load_controllers(controller_json), SimulationSettings(amplitude=0.01))
    assert_allclose(data[:, 4], api.q, rtol=1e-15, atol=1e-17)  # %.17g round trip
    assert_allclose(rec["metrics"]["link"]["overshoot"], api.link_metrics.overshoot, rtol=1e-15)
    assert rec["settings"]["amplitude"] == 0.01 and rec["settings"]["torque_limit"] == 25.0
    assert "saturation" in rec["conventions"] and rec["run"]["requirements"]
    assert "requirements met" in capsys.readouterr().out


def test_simulate_saturated_step_misses_overshoot_exit_1(tmp_path, controller_json, capsys):
    out = tmp_path / "out"
    rc = main(["simulate", "--controller", str(controller_json), "--out", str(out), "--no-figures",
               "-q"])  # fmt: skip
    text = capsys.readouterr().out
    print(text)
    assert rc == 1  # unit step, 25 N m: link overshoot 1.06 % > 1 % (overshoot_max = 0.01)
    assert "MISSED" in text and "link_overshoot" in text
    rec, _ = _read(out)
    assert {p.name for p in out.iterdir()} == {"simulation.json", "simulation.csv"}
    m = rec["metrics"]
    assert m["max_abs_torque"] <= 25.0 < m["max_abs_torque_command"]
    assert m["time_in_saturation"] > 0 and m["saturation_switchings"] >= 2
    assert rec["run"]["requirements"]["link_overshoot"]["passed"] is False


def test_simulate_antiwindup_flag_meets_what_the_plain_run_misses(
    tmp_path, controller_json, capsys
):
    argv = ["simulate", "--controller", str(controller_json), "--no-figures", "-q"]
    assert main([*argv, "--out", str(tmp_path / "none")]) == 1  # link overshoot 1.06 % > 1 %
    assert main([*argv, "--out", str(tmp_path / "aw"), "--antiwindup", "auto"]) == 0
    text = capsys.readouterr().out
    assert "anti-windup: auto -> conditioning" in text
    rec, _ = _read(tmp_path / "aw")
    assert rec["settings"]["antiwindup"] == "auto"
    assert rec["metrics"]["antiwindup"]["scheme"] == "conditioning"
    assert rec["metrics"]["link"]["overshoot"] < 0.01


def test_simulate_config_table_and_flags_override(tmp_path, controller_json):
    cfg = tmp_path / "c.toml"
    sim = '\n[simulation]\nmode = "discrete"\nfs = 4000\namplitude = 0.02\nduration = 0.3\n'
    cfg.write_text(default_config_text() + sim)
    out = tmp_path / "out"
    argv = ["simulate", str(cfg), "--controller", str(controller_json), "--out", str(out)]
    assert main([*argv, "--fs", "8000", "--no-figures", "-q"]) == 0
    s = _read(out)[0]["settings"]
    assert (s["mode"], s["fs"], s["amplitude"], s["duration"]) == ("discrete", 8000.0, 0.02, 0.3)


def test_simulate_torque_limit_inf_from_flag(tmp_path, controller_json):
    out = tmp_path / "out"
    argv = ["simulate", "--controller", str(controller_json), "--out", str(out), "--no-figures"]
    assert main([*argv, "--torque-limit", "inf", "-q"]) == 0  # the linear loop meets them
    rec = _read(out)[0]
    assert rec["settings"]["torque_limit"] is None  # JSON null: no saturation
    assert rec["metrics"]["time_in_saturation"] == 0.0


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        (["--torque-limit", "-1"], "simulation.torque_limit: must be > 0"),
        (["--mode", "discrete", "--fs", "100"], "simulation.fs: position controller: 100 Hz"),
        (["--duration", "nan"], "simulation.duration"),
        (
            ["--load-time", "2", "--load-step", "10"],
            r"simulation.load_time: must lie in \[0, 0.5\)",
        ),
    ],
)
def test_simulate_bad_input_exit_2(tmp_path, controller_json, capsys, extra, match):
    rc = main(["simulate", "--controller", str(controller_json), "--out", str(tmp_path / "o"),
               "-q", *extra])  # fmt: skip
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("error: ") and len(err.strip().splitlines()) == 1
    assert pytest.importorskip("re").search(match, err)


def test_simulate_bad_controller_and_config_exit_2(tmp_path, capsys):
    assert main(["simulate", "--controller", str(tmp_path / "none.json"), "-q"]) == 2
    assert "cannot read" in capsys.readouterr().err
    bad = tmp_path / "c.json"
    bad.write_text(json.dumps({"velocity": {"zpk": {"gain": 1, "zeros": [], "poles": []}}}))
    assert main(["simulate", "--controller", str(bad), "--out", str(tmp_path / "o"), "-q"]) == 2
    assert "position" in capsys.readouterr().err
    cfg = tmp_path / "c.toml"
    cfg.write_text(default_config_text() + '\n[simulation]\nmodes = "discrete"\n')
    assert main(["simulate", str(cfg), "--out", str(tmp_path / "o"), "-q"]) == 2
    assert "simulation.modes: unknown key" in capsys.readouterr().err


# ------------------------------------------------------------------ with `flexjoint design`
@pytest.fixture(scope="module")
def designed(tmp_path_factory):
    """controller.json written by `flexjoint design` (the built-in default config)."""
    out = tmp_path_factory.mktemp("design")
    assert main(["design", "--out", str(out), "--no-figures", "-q"]) == 0
    return out / "controller.json"


@pytest.mark.slow
def test_simulate_reads_controller_json_of_flexjoint_design(tmp_path, designed, capsys):
    out = tmp_path / "out"
    rc = main(["simulate", "--controller", str(designed), "--out", str(out), "-q"])
    text = capsys.readouterr().out
    print(text)
    assert {p.name for p in out.iterdir()} == FILES
    rec = _read(out)[0]
    assert rec["name"] == "comau_axis1_ch4"
    assert rec["metrics"]["max_abs_torque"] <= 25.0
    assert rc == (1 if "MISSED" in text else 0)


@pytest.mark.slow
def test_default_design_meets_overshoot_with_antiwindup_only(tmp_path, designed, capsys):
    # issue 11: the default design's unit step under +-25 N m overshoots 1.6 % without
    # anti-windup (requirement 1 %); with it, motor and link meet the 1 %
    argv = ["simulate", "--controller", str(designed), "--no-figures", "-q"]
    assert main([*argv, "--out", str(tmp_path / "none")]) == 1
    assert "MISSED (motor_overshoot" in capsys.readouterr().out
    assert main([*argv, "--out", str(tmp_path / "aw"), "--antiwindup", "auto"]) == 0
    rec = _read(tmp_path / "aw")[0]
    assert rec["metrics"]["motor"]["overshoot"] < 0.01
    assert rec["metrics"]["link"]["overshoot"] < 0.01
    assert rec["metrics"]["max_abs_torque"] == 25.0  # the limit is active


@pytest.mark.slow
def test_simulate_without_controller_designs_first(tmp_path, designed, capsys):
    out = tmp_path / "out"
    rc = main(["simulate", "--out", str(out), "--amplitude", "0.01", "--no-figures", "-q"])
    assert rc == 0
    # reference: the same design written by `flexjoint design` and read back
    ref = simulate_nested(load_controllers(designed), SimulationSettings(amplitude=0.01))
    rec = _read(out)[0]
    assert_allclose(rec["metrics"]["link"]["overshoot"], ref.link_metrics.overshoot, rtol=1e-6)
    assert_allclose(rec["metrics"]["link"]["rise_time"], ref.link_metrics.rise_time, rtol=1e-6)


# --------------------------------------------------------------------------- [simulation] table
def test_parse_simulation_defaults_and_values():
    assert parse_simulation(None) == SimulationSettings()
    s = parse_simulation({"amplitude": 2, "torque_limit": math.inf, "load_step": -5.0,
                          "load_time": 0.1, "substeps": 2, "method": "zoh"})  # fmt: skip
    assert (s.amplitude, s.torque_limit, s.load_step, s.load_time, s.substeps, s.method) == (
        2.0, math.inf, -5.0, 0.1, 2, "zoh"
    )  # fmt: skip


@pytest.mark.parametrize(
    ("table", "match"),
    [
        ({"amplitude": "big"}, "simulation.amplitude: must be a number"),
        ({"mode": 3}, "simulation.mode: must be a string"),
        ({"mode": "hybrid"}, "simulation.mode: must be one of continuous, discrete"),
        ({"fs": -1.0}, r"simulation.fs: must lie in \(0, 1e\+07\]"),
        ({"substeps": 1.5}, "simulation.substeps: must be an integer"),
        ({"duration": True}, "simulation.duration: must be a number"),
        ({"foo": 1}, "simulation.foo: unknown key"),
        ("x", "simulation: must be a table"),
    ],
)
def test_parse_simulation_bad_values(table, match):
    with pytest.raises(InputError, match=match):
        parse_simulation(table)


def test_parse_config_validates_simulation_table():
    import tomllib

    data = tomllib.loads(default_config_text())
    parse_config({**data, "simulation": {"amplitude": 0.5}})  # accepted
    with pytest.raises(InputError, match="simulation.torque_limit: must be > 0"):
        parse_config({**data, "simulation": {"torque_limit": 0.0}})
