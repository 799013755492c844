"""Tests of flexjoint.discrete.export and the ``flexjoint export`` subcommand: the
export job (one file per loop, written only when every loop succeeds) and the
flexjoint-sos JSON of one set of sections."""

from __future__ import annotations

import argparse
import json
import math

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.cli import export as cli_export
from flexjoint.discrete.discretise import DiscretisationWarning, discretize
from flexjoint.discrete.export import export_controller, export_json, load_sos_json
from flexjoint.discrete.sections import to_sos
from flexjoint.errors import InputError
from flexjoint.fileio import lti_to_dict
from flexjoint.lti import zpk_ss

FS = 2000.0  # drive sample rate (Hz)

# (4.13): 134.22 (s+0.8279)(s+0.3794)(s^2+112.6s+2.808e4) /
#         (s (s+800)(s+0.2439)(s^2+58.18s+1.455e4))
K413 = (
    134.22,
    [-0.8279, -0.3794, *np.roots([1.0, 112.6, 2.808e4])],
    [0.0, -800.0, -0.2439, *np.roots([1.0, 58.18, 1.455e4])],
)
# (4.23): 1.4659e5 (s+786.8)(s+12.58)(s+0.8697)(s+0.3299) /
#         ((s+510.1)(s+900)(s+136.9)(s+0.8279)(s+0.2439))
K423 = (1.4659e5, [-786.8, -12.58, -0.8697, -0.3299], [-510.1, -900.0, -136.9, -0.8279, -0.2439])


def k413d(method: str = "tustin") -> control.StateSpace:
    return discretize(zpk_ss(*K413), FS, method=method)


def controller_file(tmp_path, **edits):
    """A controller.json like `flexjoint design` writes (lti_to_dict of the loops)."""
    rec = {
        "name": "study_ch4",
        "conventions": {"velocity": "u = Gc_v e", "position": "r_v = Gc_p e"},
        "velocity": {**lti_to_dict(zpk_ss(*K413)), "kc": 1.2},
        "position": {**lti_to_dict(zpk_ss(*K423)), "kc": 1.8},
    }
    rec.update(edits)
    p = tmp_path / "controller.json"
    p.write_text(json.dumps(rec))
    return p


# --------------------------------------------------------------------------- JSON
def test_export_json_round_trip(tmp_path):
    sos = to_sos(k413d())
    p = export_json(sos, {"loop": "velocity", "nan": math.nan}, tmp_path / "k.json")
    rec = json.loads(p.read_text())
    assert rec["format"] == "flexjoint-sos" and rec["n_sections"] == 3
    assert rec["meta"]["nan"] is None  # strict JSON
    back = load_sos_json(p)
    assert back.sections.tolist() == sos.sections.tolist() and back.dt == sos.dt


def _bad(tmp_path, mutate):
    rec = json.loads(controller_file(tmp_path).read_text())
    mutate(rec)
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(rec))
    return p


def test_export_bad_format_writes_nothing(tmp_path):
    with pytest.raises(InputError, match="^format: must be one of json, c"):
        export_controller(controller_file(tmp_path), FS, "xml", out=tmp_path)
    assert not list(tmp_path.glob("*.h")) and not list(tmp_path.glob("flexjoint_*"))


# --------------------------------------------------------------------------- job and CLI
def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="flexjoint")
    cli_export.add_parser(p.add_subparsers(dest="command", required=True))
    return p


def test_cli_export_writes_both_loops(tmp_path, capsys):
    src = controller_file(tmp_path)
    for fmt, ext in (("json", "json"), ("c", "h")):
        args = _parser().parse_args(
            ["export", str(src), "--fs", "2000", "--format", fmt, "--out", str(tmp_path / fmt)]
        )
        assert args.func(args) == 0
        files = sorted(f.name for f in (tmp_path / fmt).iterdir())
        assert files == [f"flexjoint_position.{ext}", f"flexjoint_velocity.{ext}"]
    out = capsys.readouterr().out
    assert "velocity  controller: 3 sections at 2000 Hz (tustin)" in out
    rec = json.loads((tmp_path / "json" / "flexjoint_velocity.json").read_text())
    assert (
        rec["meta"]["loop"] == "velocity" and rec["meta"]["frequency_check"]["max_rel_diff"] < 0.03
    )
    assert_allclose(rec["meta"]["nyquist_ratio"], 800.0 / (math.pi * FS), rtol=1e-9)


def test_cli_export_help_and_bad_prewarp(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        _parser().parse_args(["export", "--help"])
    assert exc.value.code == 0
    assert "--fs HZ" in capsys.readouterr().out
    args = _parser().parse_args(
        ["export", str(controller_file(tmp_path)), "--fs", "2000", "--format", "c"]
        + ["--method", "tustin", "--prewarp", "1e5", "--out", str(tmp_path / "o")]
    )
    with pytest.raises(InputError, match="^prewarp: must lie in"):
        args.func(args)
    assert not (tmp_path / "o").exists()
    # 100 Hz: the 800 rad/s pole is beyond Nyquist (314 rad/s): refused unless allowed
    base = ["export", str(controller_file(tmp_path)), "--fs", "100", "--format", "json"]
    args = _parser().parse_args([*base, "--loop", "velocity", "--out", str(tmp_path / "o")])
    with pytest.raises(InputError, match=r"^fs: .*2\.55 x the Nyquist"):
        args.func(args)
    args = _parser().parse_args(
        [*base, "--loop", "velocity", "--allow-fast-poles", "--out", str(tmp_path / "o")]
    )
    with pytest.warns(DiscretisationWarning):
        assert args.func(args) == 0
    assert (tmp_path / "o" / "flexjoint_velocity.json").is_file()


def test_export_controller_writes_nothing_if_one_loop_fails(tmp_path):
    src = _bad(tmp_path, lambda r: r["position"]["zpk"].update(gain=math.inf))
    with pytest.raises(InputError, match=r"^position\.zpk\.gain"):
        export_controller(src, FS, "c", out=tmp_path / "o")
    assert not (tmp_path / "o").exists()
