"""Discrete controllers for the benchmark: the package's example PID and a
JSON loader.

JSON format (one object; ``dt`` in seconds, must equal the benchmark's 0.5 ms;
the controller maps ``e = r - qm_measured`` to the torque ``u``)::

    {"dt": 0.0005, "ss": {"A": [[...]], "B": [[...]], "C": [[...]], "D": [[...]]}}
    {"dt": 0.0005, "zpk": {"gain": 12.0, "zeros": [[re, im], ...], "poles": [[re, im], ...]}}
    {"dt": 0.0005, "tf": {"num": [...], "den": [...]}}       (descending powers of z)

Complex roots are ``[re, im]`` pairs (as in flexjoint's ``controller.json``);
a plain number is a real root. An ``ss`` controller may carry an anti-windup
gain for its states (:mod:`flexjoint.simulate.antiwindup`; the state update
becomes ``x[k+1] = A x + B e + gain (u_applied - u)``, ``u_applied`` the torque
after the +-20 N m saturation)::

    {"dt": 0.0005, "ss": {...},
     "antiwindup": {"gain": [...], "torque_limit": 20.0, "scheme": "...", "note": "..."}}

``torque_limit`` (optional, at most and by default the benchmark's 20 N m) is
the controller's own clip of its command: a controller may limit its torque
below the plant's saturation (the two in series are one saturation at the
smaller limit); the state is updated with the clipped torque.
 The ``zpk`` gain is the leading coefficient
(``k prod(z - zi) / prod(z - pi)``). A top-level ``"controller"`` object holding
one of these is accepted too.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import control
import numpy as np

from ..errors import InputError, check_finite, check_range
from .model import TORQUE_LIMIT
from .scenario import SAMPLE_TIME

__all__ = [
    "AntiWindupSpec",
    "antiwindup_from_dict",
    "controller_from_dict",
    "example_pid",
    "load_antiwindup",
    "load_controller",
]


def example_pid(
    KP: float = 12.0, KI: float = 30.0, KD: float = 1.2, FF: float = 0.5, ts: float = SAMPLE_TIME
) -> control.StateSpace:
    """The benchmark package's example discrete PID (``Controller_1.m``)::

        u = KP e + KI Ts z/(z-1) e + (1-FF) z/(z-FF) (z-1)/(Ts z) KD e

    as a discrete state space (``dt = ts``), built with :func:`control.parallel`.

    Parameters
    ----------
    KP : float
        Proportional gain [N m/rad].
    KI : float
        Integral gain [N m/(rad s)] (forward-Euler integrator ``Ts z/(z-1)``).
    KD : float
        Derivative gain [N m s/rad].
    FF : float
        Pole of the derivative filter in the z-plane, in [0, 1) (0.5: a time
        constant of 0.72 ms at ``Ts = 0.5 ms``).
    ts : float
        Sample time [s] (the benchmark's 0.5 ms).

    Returns
    -------
    control.StateSpace
        Two-state discrete controller ``e -> u`` [rad -> N m].

    Raises
    ------
    InputError
        If a gain is not finite or ``FF`` lies outside [0, 1).

    Examples
    --------
    >>> K = example_pid()
    >>> K.nstates, K.dt
    (2, 0.0005)
    >>> round(float(K.D[0, 0]), 4)  # feedthrough KP + KI Ts + KD (1 - FF) / Ts
    1212.015
    """
    for name, v in (("KP", KP), ("KI", KI), ("KD", KD), ("ts", ts)):
        check_finite(f"pid.{name}", v)
    if not 0.0 <= FF < 1.0:
        raise InputError("pid.FF", f"filter pole must lie in [0, 1), got {FF}")
    integ = control.tf([KI * ts, 0.0], [1.0, -1.0], ts)
    deriv = control.tf([KD * (1.0 - FF) / ts * 1.0, -KD * (1.0 - FF) / ts], [1.0, -FF], ts)
    prop = control.tf([KP], [1.0], ts)
    return control.ss(control.parallel(prop, control.parallel(integ, deriv)))


def _roots(field: str, values: Any) -> np.ndarray:
    if not isinstance(values, list):
        raise InputError(field, "must be a list of roots ([re, im] pairs or numbers)")
    out = []
    for i, v in enumerate(values):
        if isinstance(v, list) and len(v) == 2:
            out.append(
                complex(check_finite(f"{field}[{i}]", v[0]), check_finite(f"{field}[{i}]", v[1]))
            )
        else:
            out.append(complex(check_finite(f"{field}[{i}]", v)))
    r = np.array(out, dtype=complex)
    for z in r[np.abs(r.imag) > 0]:
        if not np.any(np.isclose(r, np.conj(z), rtol=1e-9, atol=1e-12)):
            raise InputError(field, f"complex root {z} has no conjugate partner")
    return r


def _matrix(field: str, v: Any, shape: tuple[int | None, int | None]) -> np.ndarray:
    try:
        a = np.array(v, dtype=float)
    except (TypeError, ValueError):
        raise InputError(field, "must be a matrix (list of rows of numbers)") from None
    if a.ndim == 1 and a.size == 0:
        a = a.reshape(0, 0)
    if a.ndim != 2:
        raise InputError(field, f"must be 2-D, got {a.ndim}-D")
    if not np.all(np.isfinite(a)):
        raise InputError(field, "must be finite")
    for i, want in enumerate(shape):
        if want is not None and a.shape[i] != want:
            raise InputError(field, f"has shape {a.shape}, dimension {i} must be {want}")
    return a


#: Largest controller order the benchmark accepts (every run steps the controller
#: 110 000 times; a larger one is almost certainly a file error).
MAX_ORDER = 200


def _coefficients(field: str, v: Any) -> np.ndarray:
    """A non-empty list of finite numbers (a polynomial in descending powers of z)."""
    items = v if isinstance(v, list) else [v]
    if not items:
        raise InputError(field, "must be a non-empty list of numbers")
    if len(items) > MAX_ORDER + 1:
        raise InputError(field, f"at most {MAX_ORDER + 1} coefficients, got {len(items)}")
    return np.array([check_finite(f"{field}[{i}]", x) for i, x in enumerate(items)], dtype=float)


def _check_order(field: str, n: int) -> None:
    if n > MAX_ORDER:
        raise InputError(field, f"controller order must be <= {MAX_ORDER}, got {n}")


def controller_from_dict(data: Any, *, ts: float = SAMPLE_TIME) -> control.StateSpace:
    """Build the discrete controller from the JSON structure of this module.

    Parameters
    ----------
    data : dict
        Parsed JSON: ``{"dt": ..., "ss" | "zpk" | "tf": {...}}`` (format:
        module docstring), possibly wrapped in a top-level ``"controller"``
        object.
    ts : float
        Required sample time [s]; ``data["dt"]`` must equal it.

    Returns
    -------
    control.StateSpace
        The discrete controller ``e -> u`` with ``dt = ts``.

    Raises
    ------
    InputError
        Naming the offending field (``controller.dt``, ``controller.zpk.poles``,
        ...) if the structure is incomplete, not finite, improper or has a
        complex root without its conjugate.

    Examples
    --------
    >>> zpk = {"gain": 2.0, "zeros": [0.5], "poles": [0.1]}
    >>> K = controller_from_dict({"dt": 0.0005, "zpk": zpk})
    >>> round(float(K.D[0, 0]), 6), K.nstates
    (2.0, 1)
    >>> controller_from_dict({"dt": 0.001, "tf": {"num": [1], "den": [1]}})
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: controller.dt: must equal the sample time 0.0005 s, got 0.001
    """
    if isinstance(data, dict) and "controller" in data and isinstance(data["controller"], dict):
        data = data["controller"]
    if not isinstance(data, dict):
        raise InputError("controller", "must be a JSON object with dt and one of ss, zpk, tf")
    if "dt" not in data:
        raise InputError("controller.dt", "missing: the sample time in seconds (0.0005)")
    dt = check_finite("controller.dt", data["dt"])
    if not math.isclose(dt, ts, rel_tol=1e-9):
        raise InputError("controller.dt", f"must equal the sample time {ts:g} s, got {dt:g}")
    kinds = [k for k in ("ss", "zpk", "tf") if k in data]
    if len(kinds) != 1:
        raise InputError("controller", f"needs exactly one of ss, zpk, tf; got {kinds or 'none'}")
    kind = kinds[0]
    body = data[kind]
    if not isinstance(body, dict):
        raise InputError(f"controller.{kind}", "must be an object")
    if kind == "ss":
        missing = [k for k in "ABCD" if k not in body]
        if missing:
            raise InputError(f"controller.ss.{missing[0]}", "missing")
        A = _matrix("controller.ss.A", body["A"], (None, None))
        n = A.shape[0]
        _check_order("controller.ss.A", n)
        if A.shape[1] != n:
            raise InputError("controller.ss.A", f"must be square, got {A.shape}")
        B = _matrix("controller.ss.B", body["B"], (n, 1)) if n else np.zeros((0, 1))
        C = _matrix("controller.ss.C", body["C"], (1, n)) if n else np.zeros((1, 0))
        D = _matrix("controller.ss.D", body["D"], (1, 1))
        return control.ss(A, B, C, D, ts)
    if kind == "zpk":
        for key in ("gain", "zeros", "poles"):
            if key not in body:
                raise InputError(f"controller.zpk.{key}", "missing")
        k = check_finite("controller.zpk.gain", body["gain"])
        z = _roots("controller.zpk.zeros", body["zeros"])
        p = _roots("controller.zpk.poles", body["poles"])
        _check_order("controller.zpk.poles", len(p))
        if len(z) > len(p):
            raise InputError("controller.zpk", "improper: more zeros than poles")
        num = k * np.real(np.poly(z)) if len(z) else np.array([k])
        den = np.real(np.poly(p)) if len(p) else np.array([1.0])
        return control.ss(control.tf(num, den, ts))
    for key in ("num", "den"):
        if key not in body:
            raise InputError(f"controller.tf.{key}", "missing")
    num = _coefficients("controller.tf.num", body["num"])
    den = _coefficients("controller.tf.den", body["den"])
    num = np.trim_zeros(num, "f") if np.any(num) else np.array([0.0])
    den = np.trim_zeros(den, "f")
    if den.size == 0:
        raise InputError("controller.tf.den", "must not be zero")
    if num.size > den.size:
        raise InputError("controller.tf", "improper: numerator degree above denominator degree")
    return control.ss(control.tf(num, den, ts))


def load_controller(path: str | Path, *, ts: float = SAMPLE_TIME) -> control.StateSpace:
    """Read a controller JSON file (format: module docstring).

    Parameters
    ----------
    path : str or pathlib.Path
        The JSON file (UTF-8).
    ts : float
        Required sample time [s] (:func:`controller_from_dict`).

    Returns
    -------
    control.StateSpace
        The discrete controller ``e -> u`` with ``dt = ts``.

    Raises
    ------
    InputError
        If the file is missing, not valid JSON or not a valid controller.

    Examples
    --------
    >>> import json, pathlib, tempfile
    >>> tf = {"num": [2.0, -1.0], "den": [1.0, -0.5]}  # (2z - 1) / (z - 0.5)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     f = pathlib.Path(d) / "controller.json"
    ...     _ = f.write_text(json.dumps({"dt": 0.0005, "tf": tf}))
    ...     K = load_controller(f)
    >>> K.nstates, float(K.D[0, 0])
    (1, 2.0)
    >>> load_controller("missing.json")
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: controller: file not found: missing.json
    """
    path = Path(path)
    if not path.is_file():
        raise InputError("controller", f"file not found: {path}")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise InputError("controller", f"{path} is not valid JSON: {exc}") from None
    return controller_from_dict(data, ts=ts)


@dataclass(frozen=True)
class AntiWindupSpec:
    """The anti-windup part of a controller file: ``gain`` (one entry per
    state), the controller's own output limit ``torque_limit`` (N m, at most
    the benchmark's 20: the command is clipped there and the state updated
    with the clipped torque), the ``scheme`` name and a ``note``.

    Examples
    --------
    >>> AntiWindupSpec(np.array([0.5]), 20.0).torque_limit
    20.0
    """

    gain: np.ndarray
    torque_limit: float = TORQUE_LIMIT
    scheme: str = ""
    note: str = ""


def antiwindup_from_dict(data: Any, nstates: int) -> AntiWindupSpec | None:
    """The optional anti-windup part of a controller JSON structure (module docstring).

    Parameters
    ----------
    data : dict
        Parsed JSON (possibly wrapped in a top-level ``"controller"`` object).
    nstates : int
        Number of states of the controller read from the same structure.

    Returns
    -------
    AntiWindupSpec or None
        None when the structure has no ``antiwindup`` object.

    Raises
    ------
    InputError
        ``controller.antiwindup.gain``: missing, not ``nstates`` finite numbers,
        or given with a ``zpk``/``tf`` controller (whose states are not defined);
        ``controller.antiwindup.torque_limit`` outside ``(0, 20]``.

    Examples
    --------
    >>> aw = {"gain": [0.5], "torque_limit": 8.0}
    >>> spec = antiwindup_from_dict({"dt": 0.0005, "ss": {}, "antiwindup": aw}, 1)
    >>> spec.gain.tolist(), spec.torque_limit
    ([0.5], 8.0)
    >>> antiwindup_from_dict({"dt": 0.0005, "tf": {}}, 1) is None
    True
    """
    if isinstance(data, dict) and "controller" in data and isinstance(data["controller"], dict):
        data = data["controller"]
    if not isinstance(data, dict) or "antiwindup" not in data:
        return None
    aw = data["antiwindup"]
    if "ss" not in data:
        raise InputError(
            "controller.antiwindup", "needs an ss controller (the gain acts on its states)"
        )
    if not isinstance(aw, dict) or "gain" not in aw:
        raise InputError("controller.antiwindup.gain", "missing: one number per state")
    g = _matrix("controller.antiwindup.gain", [aw["gain"]] if nstates else [[]], (1, nstates))
    limit = check_range(
        "controller.antiwindup.torque_limit",
        aw.get("torque_limit", TORQUE_LIMIT),
        0.0,
        TORQUE_LIMIT,
        lo_open=True,
    )
    return AntiWindupSpec(g[0], limit, str(aw.get("scheme", "")), str(aw.get("note", "")))


def load_antiwindup(path: str | Path, nstates: int) -> AntiWindupSpec | None:
    """The anti-windup part of a controller JSON file, or None (:func:`antiwindup_from_dict`).

    Parameters
    ----------
    path : str or pathlib.Path
        The controller JSON file (already read by :func:`load_controller`).
    nstates : int
        States of the controller in it.

    Returns
    -------
    AntiWindupSpec or None

    Examples
    --------
    >>> import json, pathlib, tempfile
    >>> ss = {"A": [[1.0]], "B": [[1.0]], "C": [[1.0]], "D": [[0.0]]}
    >>> with tempfile.TemporaryDirectory() as d:
    ...     f = pathlib.Path(d) / "k.json"
    ...     _ = f.write_text(json.dumps({"dt": 0.0005, "ss": ss, "antiwindup": {"gain": [2.0]}}))
    ...     spec = load_antiwindup(f, 1)
    >>> spec.gain.tolist(), spec.torque_limit
    ([2.0], 20.0)
    """
    return antiwindup_from_dict(json.loads(Path(path).read_text(encoding="utf-8")), nstates)
