"""Random but plausible mixed-sensitivity problems for ``benchmarks/fuzz.py``.

Problem ``i`` of seed ``S`` (:func:`make_problem`) depends only on ``(S, i)``:
a plant of one of :data:`PLANT_KINDS` around a random frequency, a near-integrator
``W1``, a constant or proper high-pass ``W2`` (on ``K S``) and ``W3`` (on
``T``), each present at random; a fraction :data:`INVALID_FRACTION` is then
made invalid in one of the :data:`INVALID_KINDS` ways.  The LTI data are plain
JSON-able specs; :func:`build` turns one into the python-control object given to
flexjoint, :func:`check_zpk` into the independent checker's own
:class:`fuzzcheck.Zpk`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import fuzzcheck
import numpy as np

__all__ = [
    "INVALID_FRACTION",
    "INVALID_KINDS",
    "PLANT_KINDS",
    "Problem",
    "build",
    "check_zpk",
    "generate",
    "make_problem",
]

PLANT_KINDS = (
    "stable",
    "unstable",
    "integrator",
    "double-integrator",
    "lightly-damped",
    "undamped",
    "nmp",
    "biproper",
    "flexible",
)
INVALID_KINDS = (
    "improper-w2",
    "improper-w3",
    "improper-plant",
    "w1-integrator",
    "w1-unstable",
    "w3-unstable",
    "zero-w2",
    "zero-w1-tf",
    "nan-plant",
    "inf-weight",
    "mimo-plant",
    "discrete-plant",
    "string-weight",
    "hidden-unstable-mode",
)
INVALID_FRACTION = 0.15

# --------------------------------------------------------------------------- problems


@dataclass
class Problem:
    """One fuzz problem; the LTI data are plain JSON-able specs (see :func:`build`).

    Attributes
    ----------
    index, seed : int
        The problem is ``make_problem(seed, index)``.
    kind : str
        Plant class (one of :data:`PLANT_KINDS`).
    invalid : str
        ``""`` for a valid problem, else the invalid kind (:data:`INVALID_KINDS`).
    G, w1, w2, w3 : dict or None
        Specs: ``{"zpk": [zeros, poles, k]}`` (complex numbers as ``[re, im]``),
        ``{"const": x}``, ``{"tf": [num, den]}``, ``{"tf_dt": [num, den, dt]}``,
        ``{"mimo": true}``, ``{"ss": [A, B, C, D]}``, ``{"str": s}``.
    """

    index: int
    seed: int
    kind: str
    invalid: str
    G: dict
    w1: dict
    w2: dict | None
    w3: dict | None


def _c(x: complex) -> list[float]:
    return [float(np.real(x)), float(np.imag(x))]


def _zpk(z: list, p: list, k: float) -> dict:
    return {"zpk": [[_c(x) for x in z], [_c(x) for x in p], float(k)]}


def _pair(w: float, zeta: float) -> list[complex]:
    re = -zeta * w
    im = w * math.sqrt(max(1.0 - zeta**2, 0.0))
    return [complex(re, im), complex(re, -im)]


def _plant(rng: np.random.Generator, kind: str, w0: float) -> tuple[list, list]:
    """Zeros and poles of a plant of the given class around ``w0`` rad/s."""

    def lhp(lo: float = -1.0, hi: float = 1.0) -> float:
        return -w0 * 10.0 ** rng.uniform(lo, hi)

    z: list = []
    p: list = []
    if kind == "stable":
        p = [lhp() for _ in range(rng.integers(1, 4))]
        if rng.random() < 0.4:
            p += _pair(w0 * 10 ** rng.uniform(-0.5, 0.5), rng.uniform(0.2, 0.9))
        if rng.random() < 0.4:
            z = [lhp(-0.5, 1.5)]
    elif kind == "unstable":
        p = [w0 * 10.0 ** rng.uniform(-1.0, 0.3)] + [lhp() for _ in range(rng.integers(1, 3))]
        if rng.random() < 0.3:
            z = [lhp(0.0, 1.5)]
    elif kind == "integrator":
        p = [0.0] + [lhp() for _ in range(rng.integers(1, 3))]
    elif kind == "double-integrator":
        p = [0.0, 0.0] + ([lhp(0.5, 1.5)] if rng.random() < 0.5 else [])
        if rng.random() < 0.4:
            z = [lhp(-1.0, 0.0)]
    elif kind == "lightly-damped":
        p = _pair(w0 * 10 ** rng.uniform(-0.5, 0.5), 10 ** rng.uniform(-3.0, -1.3))
        if rng.random() < 0.5:
            p += [lhp()]
        if rng.random() < 0.3:
            p += [0.0]
    elif kind == "undamped":
        p = _pair(w0 * 10 ** rng.uniform(-0.5, 0.5), 0.0)
        if rng.random() < 0.6:
            p += [lhp()]
    elif kind == "nmp":
        z = [w0 * 10.0 ** rng.uniform(-0.3, 1.0)]
        p = [lhp() for _ in range(rng.integers(2, 4))]
        if rng.random() < 0.3:
            p[0] = 0.0
    elif kind == "biproper":
        m = int(rng.integers(1, 3))
        p = [lhp() for _ in range(m)]
        z = [lhp(-1.0, 1.0) for _ in range(m)]
        if rng.random() < 0.3:
            p[0] = 0.0
    elif kind == "flexible":
        wa = w0 * 10 ** rng.uniform(-0.5, 0.3)
        wr = wa * 10 ** rng.uniform(0.1, 0.6)
        za, zr = 10 ** rng.uniform(-3, -1), 10 ** rng.uniform(-3, -1)
        z = _pair(wa, za)
        p = [0.0] + _pair(wr, zr)
        if rng.random() < 0.4:
            p += [lhp(1.0, 2.0)]
    else:
        raise ValueError(kind)
    return z, p


def _w1(rng: np.random.Generator, w0: float) -> dict:
    """Near-integrator weight on S: ``((s/M + wb)/(s + wb·A))^m``."""
    wb = w0 * 10 ** rng.uniform(-1.5, 0.3)
    M = rng.uniform(1.2, 3.0)
    A = 10 ** rng.uniform(-6.0, -2.0)
    if rng.random() < 0.7:
        return _zpk([-wb * M], [-wb * A], 1.0 / M)
    Ms, As = math.sqrt(M), math.sqrt(A)
    return _zpk([-wb * Ms, -wb * Ms], [-wb * As, -wb * As], 1.0 / M)


def _highpass(rng: np.random.Generator, w0: float, c: float) -> dict:
    """Proper PD-type weight ``c·(s/z + 1)/(s/fp + 1)`` (order 1 or 2)."""
    zc = w0 * 10 ** rng.uniform(-0.5, 1.0)
    fp = zc * 10 ** rng.uniform(1.2, 3.0)
    m = 1 if rng.random() < 0.7 else 2
    return _zpk([-zc] * m, [-fp] * m, c * (fp / zc) ** m)


def _w2(rng: np.random.Generator, w0: float) -> dict | None:
    r = rng.random()
    if r < 0.35:
        return None
    c = 10 ** rng.uniform(-3.0, -0.5)
    return {"const": c} if r < 0.7 else _highpass(rng, w0, c)


def _w3(rng: np.random.Generator, w0: float) -> dict | None:
    r = rng.random()
    if r < 0.45:
        return None
    c = 10 ** rng.uniform(-1.0, 0.0)
    return {"const": c} if r < 0.7 else _highpass(rng, w0, c)


def _invalidate(rng: np.random.Generator, pb: Problem) -> None:
    kind = INVALID_KINDS[int(rng.integers(len(INVALID_KINDS)))]
    pb.invalid = kind
    if kind == "improper-w2":
        pb.w2 = {"tf": [[0.01, 1.0], [1.0]]}
    elif kind == "improper-w3":
        pb.w3 = {"tf": [[1.0 / 50.0, 1.0], [1.0]]}
    elif kind == "improper-plant":
        pb.G = {"tf": [[1.0, 2.0, 1.0], [1.0, 3.0]]}
    elif kind == "w1-integrator":
        pb.w1 = _zpk([-1.0], [0.0], 0.5)
    elif kind == "w1-unstable":
        pb.w1 = _zpk([-1.0], [0.01], 0.5)
    elif kind == "w3-unstable":
        pb.w3 = _zpk([], [1.0], 1.0)
    elif kind == "zero-w2":
        pb.w2 = {"const": 0.0}
    elif kind == "zero-w1-tf":
        pb.w1 = {"tf": [[0.0], [1.0, 1.0]]}
    elif kind == "nan-plant":
        pb.G = {"tf": [[float("nan")], [1.0, 1.0]]}
    elif kind == "inf-weight":
        pb.w3 = {"tf": [[float("inf"), 1.0], [1.0, 10.0]]}
    elif kind == "mimo-plant":
        pb.G = {"mimo": True}
    elif kind == "discrete-plant":
        pb.G = {"tf_dt": [[1.0], [1.0, -0.5], 0.01]}
    elif kind == "string-weight":
        pb.w2 = {"str": "1/s"}
    elif kind == "hidden-unstable-mode":
        # an uncontrollable mode at +1 next to a controllable stable one
        pb.G = {"ss": [[[1.0, 0.0], [0.0, -2.0]], [[0.0], [1.0]], [[1.0, 1.0]], [[0.0]]]}


def make_problem(seed: int, index: int) -> Problem:
    """Problem ``index`` of the fuzz set ``seed`` (depends on nothing else).

    Parameters
    ----------
    seed, index : int
        Seed of the set and position in it.

    Returns
    -------
    Problem
    """
    rng = np.random.default_rng([int(seed), int(index)])
    kind = PLANT_KINDS[int(rng.integers(len(PLANT_KINDS)))]
    w0 = 10 ** rng.uniform(-1.0, 2.5)
    z, p = _plant(rng, kind, w0)
    k = 10 ** rng.uniform(-1.5, 1.5) * (w0 ** (len(p) - len(z)))
    if rng.random() < 0.2:
        k = -k
    pb = Problem(index, seed, kind, "", _zpk(z, p, k), _w1(rng, w0), _w2(rng, w0), _w3(rng, w0))
    if rng.random() < INVALID_FRACTION:
        _invalidate(rng, pb)
    return pb


def generate(n: int, seed: int = 0) -> list[Problem]:
    """The first ``n`` problems of the set ``seed``."""
    return [make_problem(seed, i) for i in range(n)]


def _roots(lst: list) -> tuple:
    return tuple(complex(a, b) for a, b in lst)


def check_zpk(spec: dict | None) -> fuzzcheck.Zpk | None:
    """The checker's own :class:`fuzzcheck.Zpk` of a valid spec."""
    if spec is None:
        return None
    if "const" in spec:
        return fuzzcheck.Zpk((), (), float(spec["const"]))
    z, p, k = spec["zpk"]
    return fuzzcheck.Zpk(_roots(z), _roots(p), float(k))


def build(spec: dict | None) -> Any:
    """The python-control object (or number, or junk) a spec stands for."""
    import control

    if spec is None:
        return None
    if "const" in spec:
        return float(spec["const"])
    if "zpk" in spec:
        z, p, k = spec["zpk"]
        zz, pp = np.array(_roots(z), dtype=complex), np.array(_roots(p), dtype=complex)
        num = np.real(np.poly(zz)) * k if zz.size else np.array([float(k)])
        den = np.real(np.poly(pp)) if pp.size else np.array([1.0])
        return control.tf(num, den)
    if "tf" in spec:
        return control.tf(*spec["tf"])
    if "tf_dt" in spec:
        return control.tf(*spec["tf_dt"])
    if "mimo" in spec:
        return control.tf([[[1.0], [1.0]], [[1.0], [2.0]]], [[[1, 1], [1, 2]], [[1, 3], [1, 4]]])
    if "ss" in spec:
        return control.ss(*(np.array(m, dtype=float) for m in spec["ss"]))
    if "str" in spec:
        return spec["str"]
    raise ValueError(f"unknown spec {spec}")
