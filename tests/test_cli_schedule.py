"""`flexjoint schedule evaluate` (flexjoint.cli.schedule): a schedule frozen at one inertia."""

from __future__ import annotations

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.cli import main
from flexjoint.controller_file import (
    BlocksRecord,
    LoopController,
    PlantRecord,
    read_controller_file,
)
from flexjoint.models import load_parameter_set, motorlink_ss
from flexjoint.schedule.file import ScheduleFile, read_schedule_file, write_schedule_file
from flexjoint.schedule.standard_form import StandardForm
from flexjoint.zpk import Zpk, to_zpk

JL = (122.082355609927, 463.214956910686, 1647.77302847327)


def _schedule(tmp_path):
    p = load_parameter_set("comau_axis1")
    form = StandardForm((-0.689438,), (0.0, -800.0, -0.2439), JL, (20857.3, 20857.3, 20857.4))
    pos = Zpk(22420.0, [-28.0089, -771.534], [-150.70 + 158.52j, -150.70 - 158.52j, -778.25])
    sf = ScheduleFile(
        name="test",
        family="standard",
        range=(JL[0], JL[-1]),
        form=form,
        position=LoopController("position", pos, kc=1.8),
        blocks=BlocksRecord(Kt=1.0536, Gs=1 / (2 * np.pi), Gf=2 * np.pi, Gr=1.0, Kd=1.0),
        plant=PlantRecord(
            parameters={k: getattr(p, k) for k in ("Jm", "Jl", "fm", "f", "K", "Kr", "d")}
        ),
    )
    return write_schedule_file(sf, tmp_path / "schedule.json"), sf, p


def test_evaluate_writes_the_frozen_controllers(tmp_path, capsys):
    path, sf, p = _schedule(tmp_path)
    Jl = 1000.0
    rc = main(["schedule", "evaluate", str(path), "--jl", str(Jl), "--out", str(tmp_path / "o")])
    assert rc == 0 and "frozen at Jl = 1000" in capsys.readouterr().out
    cf = read_controller_file(tmp_path / "o" / "controller.json")
    assert cf.version == 1 and cf.plant.parameters["Jl"] == Jl
    # independent check of the velocity controller: the standard form (6.6) by its
    # definition, K (s - z)/(s (s - p1)(s - p2)) times the inverse of the plant at Jl
    from dataclasses import replace

    G = to_zpk(motorlink_ss(replace(p, Jl=Jl), "qm_dot"))
    K = cf.velocity.zpk
    s = 1j * np.array([0.1, 3.0, 50.0, 2000.0])
    ref = 20857.3 * (s + 0.689438) / (s * (s + 800.0) * (s + 0.2439)) / G(s)
    #: the gain table's linear interpolation in 1/Jl moves K by < 5e-6 between the points
    GAIN_TABLE_RTOL = 5e-6
    assert_allclose(K(s), ref, rtol=GAIN_TABLE_RTOL)
    assert cf.position.zpk == sf.position.zpk


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["evaluate"], "usage"),
        (["evaluate", "SCHED", "x.json"], "usage"),
    ],
)
def test_evaluate_bad_usage_names_the_argument(tmp_path, capsys, argv, match):
    path, _, _ = _schedule(tmp_path)
    argv = [str(path) if a == "SCHED" else a for a in argv]
    assert main(["schedule", *argv, "--jl", "500", "--out", str(tmp_path / "o")]) == 2
    assert match in capsys.readouterr().err


def test_evaluate_errors_name_the_field(tmp_path, capsys):
    path, _, _ = _schedule(tmp_path)
    assert main(["schedule", "evaluate", str(path)]) == 2
    assert "error: --jl: missing" in capsys.readouterr().err
    assert main(["schedule", "evaluate", str(path), "--jl", "5000"]) == 2
    assert "error: --jl: must lie in the scheduled range" in capsys.readouterr().err
    rec = json.loads(path.read_text())
    rec["standard_form"]["gains"][1] = "x"
    path.write_text(json.dumps(rec))
    assert main(["schedule", "evaluate", str(path), "--jl", "500"]) == 2
    assert "standard_form.gains[1]" in capsys.readouterr().err


def test_schedule_file_round_trip(tmp_path):
    path, sf, _ = _schedule(tmp_path)
    back = read_schedule_file(path)
    assert back.form == sf.form and back.range == sf.range and back.version == 1
    assert back.position.zpk == sf.position.zpk and back.blocks.Kt == sf.blocks.Kt


@pytest.mark.parametrize(
    ("sets", "field"),
    [
        (["--set", "schedule.box_jl_points=0"], "schedule.box_jl_points"),
        (["--set", "schedule.bogus=1"], "schedule.bogus"),
        (["--set", "solver.relax=x"], "solver.relax"),
    ],
)
def test_schedule_bad_set_exits_2_naming_the_field(tmp_path, capsys, sets, field):
    out = tmp_path / "o"
    assert main(["schedule", "-q", "--no-figures", "--out", str(out), *sets]) == 2
    assert f"error: {field}" in capsys.readouterr().err
    assert not out.exists()


def test_schedule_set_reaches_the_config():
    from flexjoint.schedule.config import load_schedule_config

    c = load_schedule_config(None, ["schedule.box_jl_points=4", "position.post.kc=0.9"])
    assert (c.box_jl_points, c.design.position.post.kc) == (4, 0.9)


def test_evaluate_refuses_set(tmp_path, capsys):
    path, _, _ = _schedule(tmp_path)
    argv = ["schedule", "evaluate", str(path), "--jl", "500", "--set", "solver.relax=1.1"]
    assert main(argv) == 2
    assert "error: --set" in capsys.readouterr().err
