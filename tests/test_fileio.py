"""Atomic output files and JSON encodings."""

from __future__ import annotations

import json
import os
import stat

import numpy as np
import pytest

from flexjoint.fileio import atomic_open, atomic_write_json, json_ready, lti_to_dict
from flexjoint.lti import zpk


def test_atomic_open_failure_keeps_previous_file(tmp_path):
    p = tmp_path / "a.json"
    p.write_text("old")
    with pytest.raises(RuntimeError, match="boom"), atomic_open(p) as fh:
        fh.write(b"new, half")
        raise RuntimeError("boom")
    assert p.read_text() == "old"
    assert [f.name for f in tmp_path.iterdir()] == ["a.json"]  # no temp file left


def test_atomic_write_respects_umask(tmp_path):
    old = os.umask(0o022)
    try:
        p = atomic_write_json(tmp_path / "m.json", {"x": 1})
    finally:
        os.umask(old)
    assert stat.S_IMODE(p.stat().st_mode) == 0o644


def test_json_ready_is_strict_json():
    obj = {"a": np.float64(np.nan), "b": [1 + 2j], "c": np.arange(2), "d": np.bool_(True)}
    text = json.dumps(json_ready(obj), allow_nan=False)
    assert json.loads(text) == {"a": None, "b": [[1.0, 2.0]], "c": [0, 1], "d": True}


def test_lti_to_dict_zpk_and_ss_describe_the_same_system():
    G = zpk(3.0, [-1.0], [-2.0, complex(-1, 5), complex(-1, -5)])
    d = lti_to_dict(G)
    A, B, C, D = (np.array(d["ss"][k]) for k in "ABCD")
    for w in (0.1, 3.0, 50.0):
        ss_val = (C @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B) + D)[0, 0]
        np.testing.assert_allclose(ss_val, G(1j * w), rtol=1e-10)  # exact, two realisations
    poles = np.sort_complex([complex(a, b) for a, b in d["zpk"]["poles"]])
    ref = np.sort_complex([-2.0, complex(-1, -5), complex(-1, 5)])
    np.testing.assert_allclose(poles, ref, rtol=1e-10)  # the zpk record lists the true poles


def test_atomic_write_files_refuses_directory_target_before_writing(tmp_path):
    from flexjoint.errors import InputError
    from flexjoint.fileio import atomic_write_files

    (tmp_path / "a.txt").write_text("old")
    (tmp_path / "b.txt").mkdir()
    with pytest.raises(InputError, match=r"--out: .*b\.txt is a directory"):
        atomic_write_files(tmp_path, {"a.txt": b"new", "b.txt": b"new"})
    assert (tmp_path / "a.txt").read_text() == "old"  # nothing of the set was written
    assert not list(tmp_path.glob(".*.tmp"))


def test_input_error_survives_pickling_with_field_and_message():
    # errors raised in worker processes are pickled back to the caller
    import pickle

    from flexjoint.errors import InputError

    e = pickle.loads(pickle.dumps(InputError("controller.dt", "must be discrete")))
    assert isinstance(e, InputError)
    assert (e.field, e.message, str(e)) == (
        "controller.dt",
        "must be discrete",
        "controller.dt: must be discrete",
    )


def test_check_output_dir_creates_nothing_and_names_out(tmp_path):
    from flexjoint.errors import InputError
    from flexjoint.fileio import check_output_dir

    target = tmp_path / "a" / "b"
    assert check_output_dir(target) == target
    assert not (tmp_path / "a").exists()  # checked, not created
    assert list(tmp_path.iterdir()) == []  # and the probe was removed
    (tmp_path / "afile").write_text("x")
    with pytest.raises(InputError, match=r"^--out: .*afile exists and is not a directory"):
        check_output_dir(tmp_path / "afile" / "x")
    with pytest.raises(InputError, match=r"^--dir: .*afile exists and is not a directory"):
        check_output_dir(tmp_path / "afile", field="--dir")
