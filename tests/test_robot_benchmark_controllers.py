"""Tests of flexjoint.robot_benchmark.controllers: the example PID against the
benchmark's formula, and the JSON loader."""

from __future__ import annotations

import json

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import InputError
from flexjoint.robot_benchmark.controllers import controller_from_dict, example_pid, load_controller

TS = 0.5e-3
RTOL = 1e-8  # same rational function; z - 1 ~ 5e-5 at 0.1 rad/s costs ~4 digits


def _pid_formula(z):
    # BENCHMARK.md: KP + KI Ts z/(z-1) + (1-FF) z/(z-FF) (z-1)/(Ts z) KD
    KP, KI, KD, FF = 12.0, 30.0, 1.2, 0.5
    return KP + KI * TS * z / (z - 1) + (1 - FF) * z / (z - FF) * (z - 1) / (TS * z) * KD


def _resp(K, w):
    return np.array([complex(np.squeeze(K(np.exp(1j * wi * TS)))) for wi in w])


def test_example_pid_is_the_benchmark_formula():
    w = np.logspace(-1, np.log10(np.pi / TS) - 0.01, 25)
    K = example_pid()
    assert K.dt == TS and K.nstates == 2
    assert_allclose(_resp(K, w), _pid_formula(np.exp(1j * w * TS)), rtol=RTOL)


def test_json_ss_zpk_tf_give_the_same_controller():
    K = example_pid()
    w = np.logspace(0, 3.5, 10)
    ref = _resp(K, w)
    ss = {"A": K.A.tolist(), "B": K.B.tolist(), "C": K.C.tolist(), "D": K.D.tolist()}
    num, den = control.tfdata(control.tf(K))
    num, den = np.asarray(num[0][0]), np.asarray(den[0][0])
    z, p = np.roots(num), np.roots(den)
    zpk = {
        "gain": float(num[0] / den[0]),
        "zeros": [[float(v.real), float(v.imag)] for v in z],
        "poles": [float(v.real) for v in p],
    }
    for body in ({"ss": ss}, {"zpk": zpk}, {"tf": {"num": num.tolist(), "den": den.tolist()}}):
        assert_allclose(_resp(controller_from_dict({"dt": TS, **body}), w), ref, rtol=1e-8)


def test_load_controller_file_and_wrapper(tmp_path):
    p = tmp_path / "k.json"
    p.write_text(
        json.dumps({"controller": {"dt": TS, "zpk": {"gain": 3, "zeros": [], "poles": []}}})
    )
    K = load_controller(p)
    assert K.nstates == 0 and float(K.D[0, 0]) == 3.0


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ([], "controller"),
        ({"ss": {}}, "controller.dt"),
        ({"dt": 1e-3, "tf": {"num": [1], "den": [1]}}, "controller.dt"),
        ({"dt": TS}, "controller"),
        ({"dt": TS, "tf": {"num": [1], "den": [1]}, "zpk": {}}, "controller"),
        ({"dt": TS, "tf": {"num": [1, 0, 0], "den": [1, 0.5]}}, "controller.tf"),
        (
            {"dt": TS, "zpk": {"gain": 1, "zeros": [[0.1, 0.2]], "poles": [0.1, 0.2]}},
            "controller.zpk.zeros",
        ),
        ({"dt": TS, "zpk": {"gain": 1, "zeros": [0.1, 0.2], "poles": [0.3]}}, "controller.zpk"),
        ({"dt": TS, "ss": {"A": [[1.0]], "B": [[1.0]], "C": [[1.0]]}}, "controller.ss.D"),
        (
            {"dt": TS, "ss": {"A": [[1.0]], "B": [[1.0, 2.0]], "C": [[1.0]], "D": [[0]]}},
            "controller.ss.B",
        ),
    ],
)
def test_bad_controller_json_names_the_field(data, field):
    with pytest.raises(InputError, match=f"^{field}:"):
        controller_from_dict(data)


def test_bad_files(tmp_path):
    with pytest.raises(InputError, match="^controller: file not found"):
        load_controller(tmp_path / "none.json")
    p = tmp_path / "bad.json"
    p.write_text("{not json")
    with pytest.raises(InputError, match="not valid JSON"):
        load_controller(p)


def test_pid_bad_filter_pole():
    with pytest.raises(InputError, match="^pid.FF:"):
        example_pid(FF=1.0)


@pytest.mark.parametrize(
    ("tf", "match"),
    [
        ({"num": [float("nan"), 1.0], "den": [1.0, -0.5]}, r"controller\.tf\.num\[0\]: .*NaN"),
        ({"num": ["a"], "den": [1.0, -0.5]}, r"controller\.tf\.num\[0\]: must be a real number"),
        ({"num": [1.0], "den": [1.0, float("inf")]}, r"controller\.tf\.den\[1\]: must be finite"),
        ({"num": [], "den": [1.0]}, r"controller\.tf\.num: must be a non-empty list"),
        ({"num": [1.0], "den": [1.0] + [0.0] * 300}, r"controller\.tf\.den: at most 201"),
    ],
)
def test_bad_tf_coefficients_are_refused_before_simulating(tf, match):
    # a NaN used to surface as LinAlgError after 32 s of simulation, a string as ValueError
    with pytest.raises(InputError, match=match):
        controller_from_dict({"dt": 0.0005, "tf": tf})
