"""The studio's state: a design config mapping, view settings, their TOML and URL forms.

The state *is* a design config (the mapping :func:`flexjoint.design.config.parse_config`
validates) plus a few view settings that only the studio uses (the velocity
step amplitude, the load step, the envelope's sample count, the loop in focus).
Every control edits one dotted path of it (``velocity.omega1``,
``position.post.kc``, ``view.samples``). Because the studio designs from
``parse_config(state.config)``, a config exported from the studio and re-run
with ``flexjoint design`` goes through the same code on the same numbers and
gives the same controller.

Forms of a state:

* TOML (:func:`state_to_toml` / :func:`state_from_toml`): the design config, with
  the view settings on one comment line ``# flexjoint-studio-view: {...}`` that
  ``flexjoint design`` ignores;
* URL (:func:`encode_state` / :func:`decode_state`): compact JSON, zlib, base64url.

Floats are written with ``repr`` (the shortest text that round-trips), so both
forms reproduce the state exactly.
"""

from __future__ import annotations

import base64
import copy
import json
import math
import re
import tomllib
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ..errors import InputError

__all__ = [
    "CONTROLS",
    "Control",
    "StudioState",
    "VIEW_DEFAULTS",
    "decode_state",
    "default_state",
    "design_config",
    "encode_state",
    "state_from_toml",
    "state_to_toml",
    "to_explicit",
    "toml_text",
]

#: Studio-only settings and their defaults (not part of the design config).
VIEW_DEFAULTS: dict[str, Any] = {
    "focus": "velocity",  # the loop whose plots are shown first
    "velocity_step": 100.0,  # rad/s, motor-speed reference step of the velocity-loop runs
    "velocity_load": 50.0,  # N m on the link, load step of the velocity-loop run
    "load_step": 50.0,  # N m on the link, load step of the nested-loop run
    "samples": 256,  # robustness envelope: Latin-hypercube samples
    "seed": 0,
}
_VIEW_LIMITS = {
    "velocity_step": (1e-6, 1e6),
    "velocity_load": (-1e6, 1e6),
    "load_step": (-1e6, 1e6),
    "samples": (8, 20000),
    "seed": (0, 2**31 - 1),
}
_HEADER = "# flexjoint-studio-view: "


@dataclass(frozen=True)
class Control:
    """One numeric control: the dotted path it edits, its label and allowed range.

    ``optional`` controls may be empty (the key is then removed: the post-processing
    step is not applied); ``log`` ones are shown on a logarithmic slider.
    """

    path: str
    label: str
    lo: float
    hi: float
    log: bool = False
    optional: bool = False
    integer: bool = False


def _loop_controls(loop: str) -> tuple[Control, ...]:
    p = loop
    return (
        Control(f"{p}.specs.overshoot", "overshoot spec (fraction)", 1e-4, 0.9),
        Control(f"{p}.specs.rise_time", "rise time spec (s)", 1e-4, 100.0, log=True),
        Control(f"{p}.specs.settling_time", "settling time spec (s)", 1e-4, 1000.0, log=True),
        Control(f"{p}.specs.ramp_error", "ramp error spec", 1e-9, 1.0, log=True),
        Control(f"{p}.omega1", "omega1: |W1|^-1 corner (rad/s)", 1e-7, 1e3, log=True),
        Control(f"{p}.omega3", "omega3: |WT|^-1 corner (rad/s)", 1e-3, 1e5, log=True),
        Control(f"{p}.lam_factor", "lambda / omega_c", 1e-4, 10.0, log=True),
        Control(f"{p}.lambda", "lambda (rad/s)", 1e-6, 1e4, log=True),
        Control(f"{p}.post.kc", "Kc (step 4 gain)", 1e-4, 1e4, log=True),
        Control(f"{p}.post.fast_pole", "fast pole (step 3, rad/s)", 1.0, 1e7, True, True),
        Control(
            f"{p}.post.remove_pairs_below", "remove pairs below (step 1)", 1e-9, 1e3, True, True
        ),
        Control(f"{p}.post.cancel_rtol", "cancel rtol", 1e-12, 0.1, True, True),
        Control(f"{p}.requirements.overshoot_max", "overshoot max", 0.0, 0.99, False, True),
        Control(f"{p}.requirements.rise_time_max", "rise time max (s)", 1e-4, 100.0, True, True),
        Control(
            f"{p}.requirements.settling_time_max", "settling time max (s)", 1e-4, 1e3, True, True
        ),
    )


#: Every numeric control of the studio, by path.
CONTROLS: dict[str, Control] = {
    c.path: c
    for c in (
        *_loop_controls("velocity"),
        *_loop_controls("position"),
        Control("solver.relax", "relax (x gamma_opt)", 1.0005, 2.0),
        Control("simulation.torque_limit", "torque limit (N m)", 1e-3, 1e6, log=True),
        Control("simulation.amplitude", "position step (rad)", 1e-6, 1e3, log=True),
        Control("view.velocity_step", "velocity step (rad/s)", 1e-6, 1e6, log=True),
        Control("view.velocity_load", "velocity-loop load step (N m)", -1e6, 1e6),
        Control("view.load_step", "nested-loop load step (N m)", -1e6, 1e6),
        Control("view.samples", "envelope samples", 8, 20000, integer=True),
    )
}


@dataclass(frozen=True)
class StudioState:
    """A design config mapping (TOML tables) and the studio's view settings.

    Parameters
    ----------
    config : mapping
        The design config (validated by :func:`design_config`).
    view : mapping
        Studio-only settings (:data:`VIEW_DEFAULTS`).

    Examples
    --------
    >>> s = default_state()
    >>> s.get("velocity.omega1"), s.get("view.samples")
    (0.0003, 256)
    >>> s.set("velocity.omega1", 5e-4).get("velocity.omega1")
    0.0005
    """

    config: Mapping[str, Any]
    view: Mapping[str, Any] = field(default_factory=lambda: dict(VIEW_DEFAULTS))

    def get(self, path: str, default: Any = None) -> Any:
        """The value at a dotted path (``view.*`` for the view settings)."""
        node: Any = self.view if path.startswith("view.") else self.config
        for key in path.removeprefix("view.").split("."):
            if not isinstance(node, Mapping) or key not in node:
                return default
            node = node[key]
        return node

    def set(self, path: str, value: Any) -> StudioState:
        """A new state with ``value`` at ``path`` (``None`` removes the key).

        A number is checked against the control's range; the design config
        itself is validated by :func:`design_config`.
        """
        ctl = CONTROLS.get(path)
        if ctl is not None and value is not None:
            value = _check_control(ctl, value)
        if path.startswith("view."):
            key = path.removeprefix("view.")
            if key not in VIEW_DEFAULTS:
                raise InputError(path, f"unknown view setting; allowed: {sorted(VIEW_DEFAULTS)}")
            if key == "focus" and value not in ("velocity", "position"):
                raise InputError(path, f"must be 'velocity' or 'position', got {value!r}")
            view = dict(self.view)
            view[key] = VIEW_DEFAULTS[key] if value is None else value
            return StudioState(self.config, view)
        config = copy.deepcopy(dict(self.config))
        *parents, last = path.split(".")
        node = config
        for key in parents:
            node = node.setdefault(key, {})
            if not isinstance(node, dict):
                raise InputError(path, f"{key} is not a table")
        if value is None:
            node.pop(last, None)
        else:
            node[last] = value
        return StudioState(config, dict(self.view))

    def mode(self, loop: str) -> str:
        """``"from_specs"`` (parameter controls) or ``"explicit"`` (weight strings)."""
        return "from_specs" if self.get(f"{loop}.weights") == "from_specs" else "explicit"


def _check_control(ctl: Control, value: Any) -> float | int:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(ctl.path, f"must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or not ctl.lo <= v <= ctl.hi:
        raise InputError(ctl.path, f"must lie in [{ctl.lo:g}, {ctl.hi:g}], got {v:g}")
    if ctl.integer:
        if v != int(v):
            raise InputError(ctl.path, f"must be an integer, got {v:g}")
        return int(v)
    return v


def default_state() -> StudioState:
    """The studio's start: the built-in default design with the velocity loop's
    weights given by specs and shaping frequencies (``omega1 = 3e-4``,
    ``omega3 = 15``, ``lambda = 0.1 omega_c``: the parameters behind (4.6)-(4.9))
    and the position loop's Kc fixed (3.3, near what the built-in config's
    Kc search finds) so that every update is interactive.

    Examples
    --------
    >>> s = default_state()
    >>> s.mode("velocity"), s.mode("position"), s.get("position.post.kc")
    ('from_specs', 'explicit', 3.3)
    """
    from ..design.config import default_config_text

    cfg = tomllib.loads(default_config_text())
    cfg["name"] = "studio"
    cfg["description"] = "flexjoint studio design"
    vel = cfg["velocity"]
    for key in ("W1", "W2", "lambda", "WS", "WT"):
        vel.pop(key, None)
    vel["weights"] = "from_specs"
    vel["specs"] = {"overshoot": 0.1, "rise_time": 0.5, "settling_time": 1.5, "ramp_error": 1e-4}
    vel["omega1"] = 3e-4
    vel["omega3"] = 15.0
    vel["lam_factor"] = 0.1
    post = cfg["position"]["post"]
    post.pop("kc_search", None)
    post["kc"] = 3.3
    cfg["simulation"] = {"amplitude": 1.0, "duration": 0.5, "torque_limit": 25.0}
    return StudioState(cfg, dict(VIEW_DEFAULTS))


def design_config(state: StudioState) -> Any:
    """The validated :class:`flexjoint.design.schema.DesignConfig` of a state.

    Parameters
    ----------
    state : StudioState

    Returns
    -------
    DesignConfig

    Examples
    --------
    >>> round(design_config(default_state()).velocity.lam, 5)
    0.24388
    """
    from ..design.config import parse_config

    return parse_config(_plain(state.config))


def to_explicit(state: StudioState, loop: str) -> StudioState:
    """Replace a ``from_specs`` loop by its explicit weights (``W1``, ``lambda``,
    ``W2``, ``WS``, ``WT`` as factored strings that round-trip exactly), so that
    the ``W2`` shape can be edited; the same design results.

    Parameters
    ----------
    state : StudioState
    loop : {"velocity", "position"}

    Returns
    -------
    StudioState

    Examples
    --------
    >>> s = to_explicit(default_state(), "velocity")
    >>> s.mode("velocity"), s.get("velocity.W2")
    ('explicit', '0.9536015838773978')
    """
    from ..lti import to_zpk

    if loop not in ("velocity", "position"):
        raise InputError("loop", f"must be 'velocity' or 'position', got {loop!r}")
    if state.mode(loop) != "from_specs":
        return state
    spec = getattr(design_config(state), loop)
    table = {k: v for k, v in state.config[loop].items() if k in ("post", "requirements")}
    if "link_requirements" in state.config[loop]:
        table["link_requirements"] = state.config[loop]["link_requirements"]
    table["W1"] = _factored(to_zpk(spec.W1, cancel_rtol=0.0))
    table["lambda"] = float(spec.lam)
    table["W2"] = _factored(to_zpk(spec.W2, cancel_rtol=0.0))
    for key in ("WS", "WT", "W3"):
        W = getattr(spec, key)
        if W is not None:
            table[key] = _factored(to_zpk(W, cancel_rtol=0.0))
    config = copy.deepcopy(dict(state.config))
    config[loop] = copy.deepcopy(table)
    return StudioState(config, dict(state.view))


def _factored(z: Any) -> str:
    """A zero-pole-gain as ``k (s+a)(s^2+b s+c) / (...)`` with round-trip floats."""

    def factors(roots: Any) -> list[str]:
        out = []
        for r in sorted(roots, key=lambda r: (abs(r), r.imag)):
            if r.imag < 0:
                continue
            if r.imag > 0:
                b, c = -2.0 * r.real, abs(r) ** 2
                out.append(f"(s^2{_signed(b)}s{_signed(c)})")
            elif r.real == 0:
                out.append("s")
            else:
                out.append(f"(s{_signed(-r.real)})")
        return out

    num, den = factors(z.zeros), factors(z.poles)
    text = repr(float(z.gain)) + (" " + " ".join(num) if num else "")
    return text + (" / (" + " ".join(den) + ")" if den else "")


def _signed(x: float) -> str:
    return f"+{float(x)!r}" if x >= 0 else f"-{float(-x)!r}"


# --------------------------------------------------------------------------- TOML
def _plain(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    return obj


_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(k: str) -> str:
    return k if _BARE.match(k) else json.dumps(k)


def _scalar(where: str, v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_scalar(where, x) for x in v) + "]"
    raise InputError(where, f"cannot be written to TOML: {v!r}")


def toml_text(data: Mapping[str, Any]) -> str:
    """A mapping of tables, numbers, strings, booleans and lists as TOML text
    (``tomllib.loads(toml_text(d)) == d`` for such a mapping).

    Parameters
    ----------
    data : mapping

    Returns
    -------
    str

    Examples
    --------
    >>> print(toml_text({"name": "x", "velocity": {"kc": 1.2, "post": {"integrator": True}}}))
    name = "x"
    <BLANKLINE>
    [velocity]
    kc = 1.2
    <BLANKLINE>
    [velocity.post]
    integrator = true
    <BLANKLINE>
    """
    lines: list[str] = []

    def emit(prefix: tuple[str, ...], table: Mapping[str, Any]) -> None:
        scalars = [(k, v) for k, v in table.items() if not isinstance(v, Mapping)]
        subs = [(k, v) for k, v in table.items() if isinstance(v, Mapping)]
        if prefix and (scalars or not subs):
            lines.append("[" + ".".join(_key(p) for p in prefix) + "]")
        for k, v in scalars:
            lines.append(f"{_key(k)} = {_scalar('.'.join((*prefix, k)), v)}")
        if prefix and (scalars or not subs):
            lines.append("")
        elif not prefix and scalars:
            lines.append("")
        for k, v in subs:
            emit((*prefix, str(k)), v)

    emit((), data)
    return "\n".join(lines)


def state_to_toml(state: StudioState) -> str:
    """The state as a design config file (view settings on a comment line).

    Parameters
    ----------
    state : StudioState

    Returns
    -------
    str

    Examples
    --------
    >>> text = state_to_toml(default_state())
    >>> text.splitlines()[0].startswith("# flexjoint-studio-view: ")
    True
    >>> state_from_toml(text) == default_state()
    True
    """
    view = _HEADER + json.dumps(_plain(state.view), sort_keys=True)
    note = "# Written by flexjoint studio: `flexjoint design` on this file gives its controller."
    return f"{view}\n{note}\n\n" + toml_text(_plain(state.config))


def state_from_toml(text: str) -> StudioState:
    """Read a state from a design config file (any design config; the view line is optional).

    Parameters
    ----------
    text : str
        TOML text of a design config.

    Returns
    -------
    StudioState

    Raises
    ------
    InputError
        On ``config`` when the text is not valid TOML or the view line is malformed.

    Examples
    --------
    >>> s = state_from_toml('name = "x"\\n[solver]\\nrelax = 1.05\\n')
    >>> s.get("solver.relax"), s.get("view.samples")
    (1.05, 256)
    """
    try:
        config = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError("config", f"not valid TOML: {exc}") from None
    view = dict(VIEW_DEFAULTS)
    for line in text.splitlines():
        if line.startswith(_HEADER):
            view.update(_view(line[len(_HEADER) :]))
    return StudioState(config, view)


def _view(text: str) -> dict[str, Any]:
    try:
        v = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError("config", f"malformed studio view line: {exc}") from None
    if not isinstance(v, dict):
        raise InputError("config", "the studio view line must hold a JSON object")
    unknown = sorted(set(v) - set(VIEW_DEFAULTS))
    if unknown:
        raise InputError(
            f"view.{unknown[0]}", f"unknown view setting; allowed: {sorted(VIEW_DEFAULTS)}"
        )
    return v


# --------------------------------------------------------------------------- URL
def encode_state(state: StudioState) -> str:
    """The state as a URL-safe string (compact JSON, zlib, base64url).

    Parameters
    ----------
    state : StudioState

    Returns
    -------
    str

    Examples
    --------
    >>> s = default_state().set("velocity.omega1", 4.5e-4)
    >>> decode_state(encode_state(s)) == s
    True
    """
    doc = {"config": _plain(state.config), "view": _plain(state.view)}
    raw = json.dumps(doc, separators=(",", ":"), allow_nan=True).encode("utf-8")
    return base64.urlsafe_b64encode(zlib.compress(raw, 9)).decode("ascii").rstrip("=")


def decode_state(text: str) -> StudioState:
    """Inverse of :func:`encode_state`.

    Parameters
    ----------
    text : str

    Returns
    -------
    StudioState

    Raises
    ------
    InputError
        On ``url`` when the text does not decode to a state.

    Examples
    --------
    >>> decode_state("not-a-state")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: url: not a studio state (...)
    """
    try:
        raw = zlib.decompress(base64.urlsafe_b64decode(text + "=" * (-len(text) % 4)))
        doc = json.loads(raw.decode("utf-8"))
    except (ValueError, zlib.error, UnicodeDecodeError) as exc:
        raise InputError("url", f"not a studio state ({exc})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("config"), dict):
        raise InputError("url", "not a studio state (no config table)")
    view = dict(VIEW_DEFAULTS)
    view.update(_view(json.dumps(doc.get("view", {}))))
    return StudioState(doc["config"], view)
