"""flexjoint.controller_file: the versioned controller.json and flexjoint-sos files
(one writer, one reader each; validation errors name the field path)."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint import controller_file as cfm
from flexjoint.controller_file import (
    CONTROLLER_FORMAT,
    CONTROLLER_VERSION,
    LEGACY_VERSION,
    SOS_FORMAT,
    BlocksRecord,
    ControllerFile,
    LoopController,
    PlantRecord,
    PostStep,
    SsRecord,
    SynthesisRecord,
    controller_file_bytes,
    controller_file_record,
    read_controller_file,
    read_sos_file,
    write_controller_file,
    write_sos_file,
)
from flexjoint.discrete.sections import SOS
from flexjoint.errors import InputError
from flexjoint.fileio import lti_to_dict
from flexjoint.lti import frequency_response, zpk_ss
from flexjoint.zpk import Zpk

# (4.13) and (4.23) of the study, as in tests/test_discrete_export.py
K413 = (
    134.22,
    [-0.8279, -0.3794, *np.roots([1.0, 112.6, 2.808e4])],
    [0.0, -800.0, -0.2439, *np.roots([1.0, 58.18, 1.455e4])],
)
K423 = (1.4659e5, [-786.8, -12.58, -0.8697, -0.3299], [-510.1, -900.0, -136.9, -0.8279, -0.2439])
# the balanced cascade realisation reproduces the zpk to rounding (zpk_ss docstring)
ZPK_RTOL = 1e-9
PARS = dict(Jm=0.0136, Jl=463.2, fm=0.0017, f=0.0, K=6.7e6, Kr=191.35, d=26951.0)


def legacy_file(tmp_path, **edits):
    """A controller.json in the layout written before version 1 (no format/version)."""
    rec = {
        "name": "study_ch4",
        "conventions": {"velocity": "u = Gc_v e", "position": "r_v = Gc_p e"},
        "velocity": {**lti_to_dict(zpk_ss(*K413)), "kc": 1.2},
        "position": {**lti_to_dict(zpk_ss(*K423)), "kc": 1.8},
        "blocks": {"Kt": 1.0536, "Kt_note": "n", "Gs": 0.159, "Gf": 6.28, "Gr": 1.0, "Kd": 1.0},
        "plant": {"model": "m", "parameter_set": "comau_axis1", "parameters": PARS},
    }
    rec.update(edits)
    p = tmp_path / "controller.json"
    p.write_text(json.dumps(rec))
    return p


def versioned_file(tmp_path, **header):
    rec = json.loads(legacy_file(tmp_path).read_text())
    rec = {"format": CONTROLLER_FORMAT, "version": CONTROLLER_VERSION, **rec, **header}
    p = tmp_path / "controller.json"
    p.write_text(json.dumps(rec))
    return p


def _bad(tmp_path, mutate):
    rec = json.loads(versioned_file(tmp_path).read_text())
    mutate(rec)
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(rec))
    return p


def sample_file() -> ControllerFile:
    k, z, p = K413
    ss = lti_to_dict(zpk_ss(*K413))["ss"]
    vel = LoopController(
        "velocity",
        Zpk(k, z, p),
        ss=SsRecord(ss["A"], ss["B"], ss["C"], ss["D"]),
        kc=1.2,
        synthesis=SynthesisRecord("central", 0.95, 0.97, 5, ("a note",)),
        post_processing=(PostStep("input", "as given"), PostStep("replace_fast_pole", "800")),
    )
    pos = LoopController("position", Zpk(*K423), kc=None)
    return ControllerFile(
        name="x",
        conventions=cfm.CONVENTIONS,
        loops={"velocity": vel, "position": pos},
        blocks=BlocksRecord(Kt=1.0536, Kt_note="n", Gs=0.159, Gf=6.28, Gr=1.0, Kd=1.0),
        plant=PlantRecord("m", "comau_axis1", PARS),
    )


# --------------------------------------------------------------------------- write / read
def test_round_trip_is_exact_and_the_header_comes_first(tmp_path):
    cf = sample_file()
    p = write_controller_file(cf, tmp_path / "controller.json")
    rec = json.loads(p.read_text())
    assert list(rec)[:2] == ["format", "version"]
    assert (rec["format"], rec["version"]) == (CONTROLLER_FORMAT, CONTROLLER_VERSION)
    assert list(rec["velocity"]) == ["zpk", "ss", "kc", "synthesis", "post_processing"]
    back = read_controller_file(p)
    assert back == cf and back.version == CONTROLLER_VERSION
    # writing what was read gives the same bytes
    assert controller_file_bytes(back) == p.read_bytes()
    assert back.velocity.synthesis.notes == ("a note",)
    assert back.velocity.post_processing[1] == PostStep("replace_fast_pole", "800")


def test_loops_are_the_balanced_realisation_of_the_zpk(tmp_path):
    p = legacy_file(tmp_path)
    cf = read_controller_file(p)
    for loop, (k, z, poles) in (("velocity", K413), ("position", K423)):
        w = np.array([0.05, 3.0, 150.0, 2000.0])
        s = 1j * w
        ref = k * np.prod([s - zi for zi in z], axis=0) / np.prod([s - pi for pi in poles], axis=0)
        assert_allclose(frequency_response(cf.loop(loop).K, w), ref, rtol=ZPK_RTOL)
    assert cf.name == "study_ch4" and cf.position.kc == 1.8
    assert cf.conventions["velocity"] == "u = Gc_v e"


def test_legacy_file_is_read_as_version_0(tmp_path):
    cf = read_controller_file(legacy_file(tmp_path))
    assert cf.version == LEGACY_VERSION
    assert cf.blocks.Kt == 1.0536 and cf.plant.parameters["Kr"] == 191.35
    # hand-written: one loop, nothing else
    p = tmp_path / "one.json"
    p.write_text('{"velocity": {"zpk": {"gain": 2.0, "zeros": [], "poles": [[0, 0]]}}}')
    one = read_controller_file(p, loops=("velocity",))
    assert one.blocks is None and one.plant is None and one.name == ""
    with pytest.raises(InputError, match="^position: missing"):
        one.loop("position")
    with pytest.raises(InputError, match="^position: missing in"):
        read_controller_file(p)


def test_atomic_write_leaves_the_old_file_when_the_rename_fails(tmp_path, monkeypatch):
    p = write_controller_file(sample_file(), tmp_path / "controller.json")
    before = p.read_bytes()

    def fail(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", fail)
    changed = ControllerFile(name="other", loops={"position": sample_file().position})
    with pytest.raises(OSError, match="disk full"):
        write_controller_file(changed, p)
    assert p.read_bytes() == before
    assert sorted(f.name for f in tmp_path.iterdir()) == ["controller.json"]  # no temp file


def test_record_writes_non_finite_numbers_as_null():
    cf = ControllerFile(
        loops={"velocity": LoopController("velocity", Zpk(1.0, [], [-1.0]), kc=math.nan)}
    )
    assert controller_file_record(cf)["velocity"]["kc"] is None


# --------------------------------------------------------------------------- header
@pytest.mark.parametrize(
    ("header", "match"),
    [
        (
            {"format": "flexjoint-sos"},
            r"^format: must be 'flexjoint.controller', got 'flexjoint-sos'",
        ),
        ({"format": "other"}, r"^format: must be 'flexjoint.controller', got 'other'"),
        (
            {"version": 2},
            r"^version: unsupported flexjoint.controller version 2: .* reads versions 1",
        ),
        ({"version": "1"}, r"^version: must be an integer >= 1, got '1'"),
        ({"version": 0}, r"^version: must be an integer >= 1"),
        ({"version": True}, r"^version: must be an integer"),
    ],
)
def test_header_errors(tmp_path, header, match):
    with pytest.raises(InputError, match=match):
        read_controller_file(versioned_file(tmp_path, **header))


def test_header_half_present_is_refused(tmp_path):
    rec = json.loads(legacy_file(tmp_path).read_text())
    p = tmp_path / "h.json"
    p.write_text(json.dumps({"version": 1, **rec}))
    with pytest.raises(InputError, match=r"^format: missing \(must be 'flexjoint.controller'\)"):
        read_controller_file(p)
    p.write_text(json.dumps({"format": CONTROLLER_FORMAT, **rec}))
    with pytest.raises(InputError, match=r"^version: missing"):
        read_controller_file(p)


# --------------------------------------------------------------------------- fields
def _set(path, value):
    def mutate(rec):
        *head, last = path
        node = rec
        for k in head:
            node = node[k]
        if value is _DEL:
            node.pop(last) if isinstance(node, dict) else node.pop(last)
        else:
            node[last] = value

    return mutate


_DEL = object()


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (_set(["velocity"], _DEL), "^velocity: missing"),
        (_set(["velocity", "zpk"], _DEL), r"^velocity\.zpk: missing"),
        (_set(["velocity", "zpk", "gain"], _DEL), r"^velocity\.zpk\.gain: missing"),
        (_set(["velocity", "zpk", "zeros"], _DEL), r"^velocity\.zpk\.zeros: missing"),
        (_set(["velocity", "zpk", "gain"], None), r"^velocity\.zpk\.gain: must be a finite"),
        (_set(["velocity", "zpk", "gain"], "1"), r"^velocity\.zpk\.gain: must be a finite"),
        (_set(["velocity", "zpk", "zeros"], 3), r"^velocity\.zpk\.zeros: must be a list"),
        (_set(["velocity", "zpk", "poles", 3], [0.0]), r"^velocity\.zpk\.poles\[3\]: must be an"),
        (_set(["velocity", "zpk", "poles", 2], [0, "x"]), r"^velocity\.zpk\.poles\[2\]: must be a"),
        (_set(["velocity", "zpk", "poles", 1], _DEL), r"^velocity\.zpk\.poles: complex roots"),
        (_set(["velocity", "zpk", "zeros"], [[-1, 0]] * 6), r"^velocity\.zpk: improper"),
        (_set(["velocity", "zpk", "gain"], 200.0), r"^velocity\.ss: disagrees with velocity\.zpk"),
        (_set(["velocity", "ss", "A"], _DEL), r"^velocity\.ss: must be an object with A, B, C, D"),
        (_set(["velocity", "ss", "A"], "x"), r"^velocity\.ss: A, B, C, D must be numeric"),
        (_set(["velocity", "ss", "B"], [[1.0]]), r"^velocity\.ss: inconsistent matrix sizes"),
        (_set(["velocity", "kc"], "big"), r"^velocity\.kc: must be a finite number"),
        (_set(["position", "zpk", "poles", 0], [1, "x"]), r"^position\.zpk\.poles\[0\]: must be"),
        (_set(["velocity", "synthesis"], 3), r"^velocity\.synthesis: must be an object"),
        (_set(["velocity", "synthesis"], {"order": -1}), r"^velocity\.synthesis\.order: must"),
        (_set(["velocity", "synthesis"], {"notes": [1]}), r"^velocity\.synthesis\.notes\[0\]: "),
        (_set(["velocity", "synthesis"], {"gamma_opt": "g"}), r"\.synthesis\.gamma_opt: must"),
        (_set(["velocity", "post_processing"], {}), r"^velocity\.post_processing: must be a list"),
        (_set(["velocity", "post_processing"], [3]), r"^velocity\.post_processing\[0\]: must"),
        (_set(["blocks"], []), r"^blocks: must be an object"),
        (_set(["blocks", "Kt"], "x"), r"^blocks\.Kt: must be a finite number"),
        (_set(["blocks", "Gf"], math.inf), r"^blocks\.Gf: must be a finite number"),
        (_set(["blocks", "Kt_note"], 1), r"^blocks\.Kt_note: must be a string"),
        (_set(["plant"], 1), r"^plant: must be an object"),
        (_set(["plant", "parameters"], []), r"^plant\.parameters: must be an object"),
        (_set(["plant", "parameters", "Jm"], None), r"^plant\.parameters\.Jm: must be a finite"),
        (_set(["plant", "model"], 2), r"^plant\.model: must be a string"),
    ],
)
def test_malformed_field_is_named(tmp_path, mutate, match):
    with pytest.raises(InputError, match=match):
        read_controller_file(_bad(tmp_path, mutate))


def test_bad_file_and_loop(tmp_path):
    with pytest.raises(InputError, match="^path: cannot read"):
        read_controller_file(tmp_path / "nope.json")
    with pytest.raises(InputError, match="^--controller: cannot read"):
        read_controller_file(tmp_path / "nope.json", field="--controller")
    (tmp_path / "x.json").write_text("{not json")
    with pytest.raises(InputError, match="^path: .* is not valid JSON"):
        read_controller_file(tmp_path / "x.json")
    (tmp_path / "l.json").write_text("[1]")
    with pytest.raises(InputError, match="^path: .* must hold a JSON object, got list"):
        read_controller_file(tmp_path / "l.json")
    (tmp_path / "nan.json").write_text(
        '{"velocity": {"zpk": {"gain": NaN, "zeros": [], "poles": [[0, 0]]}}}'
    )
    with pytest.raises(InputError, match=r"^velocity\.zpk\.gain: must be a finite"):
        read_controller_file(tmp_path / "nan.json", loops=("velocity",))
    with pytest.raises(InputError, match="^loop: must be one of velocity, position"):
        read_controller_file(legacy_file(tmp_path), loops=("current",))
    with pytest.raises(InputError, match="^loop: must be one of velocity, position"):
        LoopController("current", Zpk(1.0, [], []))


# --------------------------------------------------------------------------- flexjoint-sos
def _sos() -> SOS:
    return SOS(np.array([[0.5, 0.5, 0.0, 1.0, -0.5, 0.0], [1.0, 0.0, 0.0, 1.0, -1.0, 0.0]]), 5e-4)


def test_sos_round_trip(tmp_path):
    p = write_sos_file(_sos(), {"loop": "velocity", "nan": math.nan}, tmp_path / "k.json")
    rec = json.loads(p.read_text())
    assert list(rec)[:2] == ["format", "version"] and rec["format"] == SOS_FORMAT
    assert rec["meta"]["nan"] is None and rec["n_sections"] == 2 and rec["fs"] == 2000.0
    back = read_sos_file(p)
    assert back.sections.tolist() == _sos().sections.tolist() and back.dt == 5e-4
    assert back.meta["loop"] == "velocity" and back.version == 1 and back.fs == 2000.0


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        ({"format": "flexjoint.controller"}, r"^format: must be 'flexjoint-sos'"),
        ({"format": None}, r"^format: must be 'flexjoint-sos', got None"),
        ({"version": 7}, r"^version: unsupported flexjoint-sos version 7"),
        ({"dt": 0.0}, r"^dt: must be finite and > 0"),
        ({"dt": "x"}, r"^dt: must be a finite number"),
        ({"sos": []}, r"^sos: must be a non-empty list"),
        ({"sos": [[1, 0, 0, 1, 0]]}, r"^sos\[0\]: must be a row of 6 numbers"),
        ({"sos": [[1, 0, 0, 1, 0, 0], [1, 0, "x", 1, 0, 0]]}, r"^sos\[1\]\[2\]: must be a finite"),
        ({"sos": [[1, 0, 0, 2, 0, 0]]}, r"^sos\[0\]\[3\]: a0 must be exactly 1"),
        ({"meta": 3}, r"^meta: must be an object"),
        ({"pairing": 3}, r"^pairing: must be a string"),
    ],
)
def test_sos_validation_names_the_field(tmp_path, edit, match):
    p = write_sos_file(_sos(), {}, tmp_path / "k.json")
    rec = {**json.loads(p.read_text()), **edit}
    p.write_text(json.dumps(rec))
    with pytest.raises(InputError, match=match):
        read_sos_file(p)


def test_sos_without_header_is_refused(tmp_path):
    p = write_sos_file(_sos(), {}, tmp_path / "k.json")
    rec = json.loads(p.read_text())
    del rec["format"], rec["version"]
    p.write_text(json.dumps(rec))
    with pytest.raises(InputError, match=r"^format: missing \(must be 'flexjoint-sos'\)"):
        read_sos_file(p)
    for key in ("sos", "dt"):
        p = write_sos_file(_sos(), {}, tmp_path / "k.json")
        rec = json.loads(p.read_text())
        del rec[key]
        p.write_text(json.dumps(rec))
        with pytest.raises(InputError, match=f"^{key}: missing"):
            read_sos_file(p)
