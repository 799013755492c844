"""The controller files flexjoint writes and reads: one writer and one reader per format.

Each file is a JSON object whose first keys are ``format`` and ``version``
(schemas, units and versions: ``docs/controller-file.md``):

* ``"flexjoint.controller"`` — ``controller.json`` of ``flexjoint design``: per
  loop ``zpk`` (Kc included), ``ss``, ``kc``, ``synthesis``, ``post_processing``;
  ``blocks``; ``plant``. :func:`write_controller_file` / :func:`read_controller_file`
  (-> :class:`ControllerFile`). A file without ``format`` and ``version`` is read
  as the legacy layout (same fields, :data:`LEGACY_VERSION`).
* ``"flexjoint-sos"`` — one exported discrete controller as second-order sections:
  :func:`write_sos_file` / :func:`read_sos_file` (-> :class:`SosFile`).

A reader checks the header first (a wrong format or an unsupported, future
version is an :class:`~flexjoint.errors.InputError` on ``format`` / ``version``),
then every field, naming its path (``velocity.zpk.poles[3]``). A later format
(e.g. a scheduled controller, ``schedule.json``) adds its name to :data:`FORMATS`
and a reader/writer pair on the same helpers.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Protocol

import control
import numpy as np

from . import _jsonfields as jf
from .errors import InputError
from .fileio import atomic_write_bytes, json_ready
from .lti import frequency_response
from .zpk import Zpk

__all__ = [
    "BlocksRecord",
    "CONTROLLER_FORMAT",
    "CONTROLLER_VERSION",
    "CONVENTIONS",
    "ControllerFile",
    "FORMATS",
    "LEGACY_VERSION",
    "LOOPS",
    "LoopController",
    "PLANT_PARAMETERS",
    "PlantRecord",
    "PostStep",
    "SOS_COLUMNS",
    "SOS_DIFFERENCE_EQUATION",
    "SOS_FORMAT",
    "SOS_VERSION",
    "SectionsLike",
    "SosFile",
    "SsRecord",
    "SynthesisRecord",
    "ZPK_SS_RTOL",
    "controller_file_bytes",
    "controller_file_record",
    "read_controller_file",
    "read_loop",
    "read_sos_file",
    "sos_record",
    "write_controller_file",
    "write_sos_file",
]

#: ``format`` of a ``controller.json``.
CONTROLLER_FORMAT = "flexjoint.controller"
#: Current ``version`` of a ``controller.json`` (the one the writer writes).
CONTROLLER_VERSION = 1
#: ``version`` reported for a ``controller.json`` without ``format``/``version``.
LEGACY_VERSION = 0
#: ``format`` of an exported second-order-sections file.
SOS_FORMAT = "flexjoint-sos"
#: Current ``version`` of an exported second-order-sections file.
SOS_VERSION = 1
#: Every format of this module and the versions its reader understands.
FORMATS: dict[str, tuple[int, ...]] = {
    CONTROLLER_FORMAT: (CONTROLLER_VERSION,),
    SOS_FORMAT: (SOS_VERSION,),
    "flexjoint.schedule": (1,),  # read and written by flexjoint.schedule.file
}
#: Loops of a ``controller.json``.
LOOPS = ("velocity", "position")
#: Relative tolerance of the zpk-vs-ss consistency check of a loop.
ZPK_SS_RTOL = 1e-6
#: ``conventions`` of a ``controller.json`` written by ``flexjoint design``.
CONVENTIONS = {
    "zpk": "K(s) = gain * prod(s - zero) / prod(s - pole); roots as [re, im]",
    "ss": "dx/dt = A x + B e, u = C x + D e (e: loop error)",
    "velocity": "u_m = Kt * Gc_v(s) * (Gr r_v - Gs Gf qm'), motor speed qm' in rad/s",
    "position": "r_v = Gc_p(s) * (r - qm), motor angle qm in rad",
    "kc": "already included in zpk.gain and in ss; do not apply it again",
}
#: Names of ``plant.parameters`` (motor-link model (4.1)-(4.2)).
PLANT_PARAMETERS = ("Jm", "Jl", "fm", "f", "K", "Kr", "d")
_BLOCK_NUMBERS = ("Kt", "Gs", "Gf", "Gr", "Kd")


def _check_header(rec: Mapping[str, Any], fmt: str, *, legacy: bool) -> int:
    return jf.check_header(rec, fmt, FORMATS, legacy=legacy, legacy_version=LEGACY_VERSION)


# --------------------------------------------------------------------------- records
def _zpk_lti(z: Zpk) -> control.StateSpace:
    """Balanced cascade realisation of a loop's zpk (a static gain has no state)."""
    if z.poles.size == 0:
        return control.ss([], [], [], [[z.gain]])
    return z.to_ss()


def _zpk_dict(z: Zpk) -> dict[str, Any]:
    """The ``zpk`` object of the file (roots as ``[re, im]`` pairs, in the stored order)."""
    return {
        "gain": float(z.gain),
        "zeros": [[float(r.real), float(r.imag)] for r in z.zeros],
        "poles": [[float(r.real), float(r.imag)] for r in z.poles],
    }


@dataclass(frozen=True, eq=False)
class SsRecord:
    """``dx/dt = A x + B e, u = C x + D e`` as stored (no re-realisation).

    Examples
    --------
    >>> SsRecord([[-1.0]], [[1.0]], [[2.0]], [[0.0]]).lti().nstates
    1
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    def __post_init__(self) -> None:
        for k in "ABCD":
            object.__setattr__(self, k, jf.frozen_array(getattr(self, k), float))

    __hash__ = None  # type: ignore[assignment]  # arrays: equal by value, not hashable

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SsRecord):
            return NotImplemented
        return all(np.array_equal(getattr(self, k), getattr(other, k)) for k in "ABCD")

    def lti(self) -> control.StateSpace:
        """The python-control model."""
        return control.ss(self.A, self.B, self.C, self.D)

    def to_dict(self) -> dict[str, Any]:
        """The ``ss`` object of the file."""
        return {k: getattr(self, k).tolist() for k in "ABCD"}


@dataclass(frozen=True)
class SynthesisRecord:
    """How a loop controller was synthesised (informative; not used to rebuild it)."""

    solver: str
    gamma_opt: float | None
    gamma_achieved: float | None
    order: int | None
    notes: tuple[str, ...] = ()


@dataclass(frozen=True)
class PostStep:
    """One post-processing step of a synthesised controller (name and what it did)."""

    step: str
    note: str


@dataclass(frozen=True)
class LoopController:
    """One loop of a ``controller.json``.

    ``K`` is the controller used downstream: the balanced cascade realisation
    of ``zpk`` (whose gain already includes ``kc``); ``ss`` the stored
    realisation, checked against ``zpk`` on read.
    """

    loop: str
    zpk: Zpk
    ss: SsRecord | None = None
    kc: float | None = None
    synthesis: SynthesisRecord | None = None
    post_processing: tuple[PostStep, ...] = ()
    K: control.StateSpace = field(default=None, repr=False, compare=False)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if self.loop not in LOOPS:
            raise InputError("loop", f"must be one of {', '.join(LOOPS)}, got {self.loop!r}")
        if self.K is None:
            object.__setattr__(self, "K", _zpk_lti(self.zpk))

    def to_dict(self) -> dict[str, Any]:
        """The loop object of the file (keys in the writer's order)."""
        rec: dict[str, Any] = {"zpk": _zpk_dict(self.zpk)}
        if self.ss is not None:
            rec["ss"] = self.ss.to_dict()
        rec["kc"] = self.kc
        if self.synthesis is not None:
            rec["synthesis"] = asdict(self.synthesis)
        rec["post_processing"] = [asdict(s) for s in self.post_processing]
        return rec


@dataclass(frozen=True)
class BlocksRecord:
    """The fixed blocks of the nested loop (:class:`flexjoint.analysis.loops.LoopBlocks`).

    A number is ``None`` when the file does not give it.
    """

    Kt: float | None = None
    Kt_note: str = ""
    Gs: float | None = None
    Gf: float | None = None
    Gr: float | None = None
    Kd: float | None = None


@dataclass(frozen=True)
class PlantRecord:
    """The plant a controller was designed for: model text, parameter set name and values."""

    model: str = ""
    parameter_set: str = ""
    parameters: Mapping[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class ControllerFile:
    """The content of a ``controller.json``.

    ``version`` is :data:`LEGACY_VERSION` for a file without ``format`` and
    ``version``. ``loops`` holds the loops that were asked for (and found);
    ``blocks`` and ``plant`` are ``None`` when the file has none.

    Examples
    --------
    >>> cf = ControllerFile(name="x", loops={"velocity": LoopController("velocity",
    ...                     Zpk(2.0, [], [0.0]))})
    >>> cf.loop("velocity").zpk.gain, cf.version
    (2.0, 1)
    """

    name: str = ""
    conventions: Mapping[str, str] = field(default_factory=dict)
    loops: Mapping[str, LoopController] = field(default_factory=dict)
    blocks: BlocksRecord | None = None
    plant: PlantRecord | None = None
    version: int = CONTROLLER_VERSION
    path: Path | None = field(default=None, compare=False)

    @property
    def velocity(self) -> LoopController:
        """The velocity loop (:meth:`loop`)."""
        return self.loop("velocity")

    @property
    def position(self) -> LoopController:
        """The position loop (:meth:`loop`)."""
        return self.loop("position")

    def loop(self, name: str) -> LoopController:
        """The loop ``name``; :class:`InputError` naming it when it was not read."""
        if name not in LOOPS:
            raise InputError("loop", f"must be one of {', '.join(LOOPS)}, got {name!r}")
        if name not in self.loops:
            where = f" in {self.path}" if self.path is not None else ""
            raise InputError(name, f"missing{where}")
        return self.loops[name]


# --------------------------------------------------------------------------- controller: write
def controller_file_record(cf: ControllerFile) -> dict[str, Any]:
    """The JSON object of a ``controller.json`` (version :data:`CONTROLLER_VERSION`).

    Keys in order: ``format``, ``version``, ``name``, ``conventions``, the
    loops (``velocity``, ``position``), ``blocks``, ``plant`` (the last two
    only when present). Non-finite numbers become ``null``.

    Parameters
    ----------
    cf : ControllerFile
        The content; its ``version`` and ``path`` are not written.

    Returns
    -------
    dict
        JSON-ready object.

    Examples
    --------
    >>> cf = ControllerFile(name="x", loops={"velocity": LoopController("velocity",
    ...                     Zpk(2.0, [], [0.0]))})
    >>> list(controller_file_record(cf))
    ['format', 'version', 'name', 'conventions', 'velocity']
    """
    rec: dict[str, Any] = {
        "format": CONTROLLER_FORMAT,
        "version": CONTROLLER_VERSION,
        "name": cf.name,
        "conventions": dict(cf.conventions),
    }
    for loop in LOOPS:
        if loop in cf.loops:
            rec[loop] = cf.loops[loop].to_dict()
    if cf.blocks is not None:
        rec["blocks"] = asdict(cf.blocks)
    if cf.plant is not None:
        rec["plant"] = asdict(cf.plant)
    return json_ready(rec)


def controller_file_bytes(cf: ControllerFile) -> bytes:
    """The bytes of a ``controller.json``: indented strict JSON and a final newline.

    Parameters
    ----------
    cf : ControllerFile
        The content.

    Returns
    -------
    bytes
        UTF-8 text of :func:`controller_file_record`.

    Examples
    --------
    >>> controller_file_bytes(ControllerFile()).splitlines()[1]
    b'  "format": "flexjoint.controller",'
    """
    return _json_bytes(controller_file_record(cf))


def write_controller_file(cf: ControllerFile, path: str | Path) -> Path:
    """Write a ``controller.json`` atomically (temporary file + rename).

    Parameters
    ----------
    cf : ControllerFile
        The content.
    path : str or pathlib.Path
        Target file (its directory is created if needed).

    Returns
    -------
    pathlib.Path
        ``path``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> cf = ControllerFile(name="x", loops={"velocity": LoopController("velocity",
    ...                     Zpk(2.0, [-1.0], [0.0]))})
    >>> p = write_controller_file(cf, pathlib.Path(tempfile.mkdtemp()) / "controller.json")
    >>> read_controller_file(p, loops=("velocity",)) == cf
    True
    """
    return atomic_write_bytes(path, controller_file_bytes(cf))


def _json_bytes(obj: Any) -> bytes:
    return (json.dumps(obj, indent=2, allow_nan=False) + "\n").encode("utf-8")


# --------------------------------------------------------------------------- controller: read
def _zpk(where: str, v: Any) -> Zpk:
    z_rec = jf.json_object(where, v, "an object with gain, zeros, poles")
    for key in ("gain", "zeros", "poles"):
        if key not in z_rec:
            raise InputError(f"{where}.{key}", "missing")
    k = jf.number(f"{where}.gain", z_rec["gain"])
    z = jf.roots(f"{where}.zeros", z_rec["zeros"])
    p = jf.roots(f"{where}.poles", z_rec["poles"])
    if z.size > p.size:
        raise InputError(where, f"improper controller: {z.size} zeros > {p.size} poles")
    try:
        return Zpk(k, z, p)
    except InputError as exc:
        raise InputError(f"{where}.{exc.field}", exc.message) from None


def _ss(where: str, v: Any) -> SsRecord | None:
    if v is None:
        return None
    if not isinstance(v, dict) or not all(k in v for k in "ABCD"):
        raise InputError(where, "must be an object with A, B, C, D")
    try:
        mats = [np.array(v[k], dtype=float) for k in "ABCD"]
    except (TypeError, ValueError):
        raise InputError(where, "A, B, C, D must be numeric matrices") from None
    if not all(np.all(np.isfinite(m)) for m in mats):
        raise InputError(where, "A, B, C, D must be finite")
    try:
        sys = control.ss(*mats)
    except (ValueError, TypeError) as exc:
        raise InputError(where, f"inconsistent matrix sizes ({exc})") from None
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise InputError(where, "must be SISO")
    return SsRecord(*mats)


def _check_zpk_ss(loop: str, zpk: Zpk, K: control.StateSpace, ss: SsRecord) -> None:
    mags = np.abs(np.concatenate([zpk.zeros, zpk.poles]))
    w0 = float(np.exp(np.mean(np.log(mags[mags > 0])))) if np.any(mags > 0) else 1.0
    w = w0 * np.array([0.0137, 0.137, 1.37, 13.7])
    a, b = frequency_response(K, w), frequency_response(ss.lti(), w)
    if np.max(np.abs(a - b) / np.maximum(np.abs(a), 1e-300)) > ZPK_SS_RTOL:
        raise InputError(f"{loop}.ss", f"disagrees with {loop}.zpk (two different controllers)")


def _synthesis(where: str, v: Any) -> SynthesisRecord | None:
    if v is None:
        return None
    s = jf.json_object(where, v, "an object")
    order = s.get("order")
    if order is not None and (isinstance(order, bool) or not isinstance(order, int) or order < 0):
        raise InputError(f"{where}.order", f"must be an integer >= 0, got {order!r}")
    notes = s.get("notes", [])
    if not isinstance(notes, list):
        raise InputError(f"{where}.notes", f"must be a list of strings, got {notes!r}")
    return SynthesisRecord(
        solver=jf.string(f"{where}.solver", s.get("solver", "")),
        gamma_opt=jf.optional_number(f"{where}.gamma_opt", s.get("gamma_opt")),
        gamma_achieved=jf.optional_number(f"{where}.gamma_achieved", s.get("gamma_achieved")),
        order=order,
        notes=tuple(jf.string(f"{where}.notes[{i}]", n) for i, n in enumerate(notes)),
    )


def _post(where: str, v: Any) -> tuple[PostStep, ...]:
    if v is None:
        return ()
    if not isinstance(v, list):
        raise InputError(where, f"must be a list of {{step, note}} objects, got {v!r}")
    out = []
    for i, item in enumerate(v):
        s = jf.json_object(f"{where}[{i}]", item, "an object with step, note")
        step = jf.string(f"{where}[{i}].step", s.get("step", ""))
        out.append(PostStep(step, jf.string(f"{where}[{i}].note", s.get("note", ""))))
    return tuple(out)


def _loop(loop: str, lr: Any) -> LoopController:
    if not isinstance(lr, dict) or not isinstance(lr.get("zpk"), dict):
        raise InputError(f"{loop}.zpk", "missing (an object with gain, zeros, poles)")
    zpk = _zpk(f"{loop}.zpk", lr["zpk"])
    K = _zpk_lti(zpk)
    ss = _ss(f"{loop}.ss", lr.get("ss"))
    if ss is not None:
        _check_zpk_ss(loop, zpk, K, ss)
    return LoopController(
        loop=loop,
        zpk=zpk,
        ss=ss,
        kc=jf.optional_number(f"{loop}.kc", lr.get("kc")),
        synthesis=_synthesis(f"{loop}.synthesis", lr.get("synthesis")),
        post_processing=_post(f"{loop}.post_processing", lr.get("post_processing")),
        K=K,
    )


def read_loop(loop: str, record: Any, where: str = "") -> tuple[LoopController, Any, Any]:
    """One loop object (and optional ``blocks``, ``plant``) of any file that embeds them.

    A scheduled-controller file, for instance, holds loop objects in the
    ``controller.json`` layout; errors name their path under ``where``.

    Parameters
    ----------
    loop : str
        ``"velocity"`` or ``"position"``.
    record : mapping
        ``{"loop": {...}, "blocks": {...}?, "plant": {...}?}``.
    where : str, optional
        Prefix of the field paths in errors (e.g. ``"points[2]"``).

    Returns
    -------
    (LoopController, BlocksRecord or None, PlantRecord or None)

    Examples
    --------
    >>> lc, b, p = read_loop("velocity", {"velocity": {"zpk": {"gain": 2.0, "zeros": [],
    ...                      "poles": [[0, 0]]}}})
    >>> lc.zpk.gain, b, p
    (2.0, None, None)
    """
    try:
        rec = jf.json_object(where or "record", record, "an object")
        return _loop(loop, rec.get(loop)), _blocks(rec.get("blocks")), _plant(rec.get("plant"))
    except InputError as exc:
        if not where:
            raise
        raise InputError(f"{where}.{exc.field}", exc.message) from None


def _blocks(v: Any) -> BlocksRecord | None:
    if v is None:
        return None
    b = jf.json_object("blocks", v, "an object")
    nums = {k: jf.optional_number(f"blocks.{k}", b.get(k)) for k in _BLOCK_NUMBERS}
    return BlocksRecord(Kt_note=jf.string("blocks.Kt_note", b.get("Kt_note", "")), **nums)


def _plant(v: Any) -> PlantRecord | None:
    if v is None:
        return None
    p = jf.json_object("plant", v, "an object")
    pars = jf.json_object("plant.parameters", p.get("parameters", {}), "an object of numbers")
    values = {n: jf.number(f"plant.parameters.{n}", pars[n]) for n in PLANT_PARAMETERS if n in pars}
    return PlantRecord(
        model=jf.string("plant.model", p.get("model", "")),
        parameter_set=jf.string("plant.parameter_set", p.get("parameter_set", "")),
        parameters=values,
    )


def read_controller_file(
    path: str | Path, *, loops: tuple[str, ...] = LOOPS, field: str = "path"
) -> ControllerFile:
    """Read and validate a ``controller.json`` (version 1 or the legacy layout).

    Parameters
    ----------
    path : str or pathlib.Path
        The file.
    loops : tuple of str, optional
        Loops that must be present and are read (``velocity``, ``position``);
        other loops in the file are ignored, so a file with one loop serves a
        one-loop job.
    field : str, optional
        Field named by the errors of reading the file itself (e.g. the CLI
        option that gave the path).

    Returns
    -------
    ControllerFile
        Typed content; per loop the ``zpk`` (Kc included), its balanced
        realisation ``K``, the stored ``ss`` (checked against ``zpk``: equal
        frequency responses to :data:`ZPK_SS_RTOL`, so an edited file cannot
        carry two different controllers), ``kc``, ``synthesis`` and
        ``post_processing``; ``blocks`` and ``plant`` when present.

    Raises
    ------
    InputError
        Unreadable or non-JSON file (``field``), a wrong ``format``, an
        unsupported ``version``, an unknown loop, or any malformed field, named
        by its path (``velocity.zpk.gain``, ``position.zpk.poles[3]``,
        ``blocks.Kt``, ``plant.parameters.Jm``).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "c.json"
    >>> _ = p.write_text('{"velocity": {"zpk": {"gain": 2.0, "zeros": [], "poles": [[0, 0]]}}}')
    >>> cf = read_controller_file(p, loops=("velocity",))
    >>> cf.version, cf.velocity.zpk.gain, cf.velocity.zpk.poles.tolist(), cf.velocity.K.nstates
    (0, 2.0, [0j], 1)
    """
    if isinstance(loops, str) or not loops or any(lp not in LOOPS for lp in loops):
        raise InputError("loop", f"must be one of {', '.join(LOOPS)}, got {loops!r}")
    rec = jf.read_json_object(path, field)
    version = _check_header(rec, CONTROLLER_FORMAT, legacy=True)
    read: dict[str, LoopController] = {}
    for loop in loops:
        if loop not in rec:
            raise InputError(loop, f"missing in {path} (the file has: {', '.join(map(str, rec))})")
        read[loop] = _loop(loop, rec[loop])
    conv = rec.get("conventions", {})
    conventions = (
        {str(k): str(v) for k, v in conv.items() if isinstance(v, str)}
        if isinstance(conv, dict)
        else {}
    )
    name = rec.get("name", "")
    return ControllerFile(
        name=name if isinstance(name, str) else str(name),
        conventions=conventions,
        loops=read,
        blocks=_blocks(rec.get("blocks")),
        plant=_plant(rec.get("plant")),
        version=version,
        path=Path(path),
    )


# --------------------------------------------------------------------------- second-order sections
class SectionsLike(Protocol):
    """What :func:`sos_record` needs of a cascade (:class:`flexjoint.discrete.sections.SOS`)."""

    sections: np.ndarray
    dt: float
    pairing: str


_SOS_FORM = "cascade of second-order sections, direct form II transposed"
_SOS_TF = "H(z) = prod_i (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2)"
#: Difference equation of one section (the exported C header implements it).
SOS_DIFFERENCE_EQUATION = (
    "y = b0*x + w1; w1 = b1*x - a1*y + w2; w2 = b2*x - a2*y (per section, in order)"
)
SOS_COLUMNS = ("b0", "b1", "b2", "a0", "a1", "a2")


@dataclass(frozen=True)
class SosFile:
    """The content of a ``flexjoint-sos`` file: rows ``[b0, b1, b2, 1, a1, a2]``,
    ``dt`` (s), the pairing text and the metadata."""

    sections: np.ndarray
    dt: float
    pairing: str = "given"
    meta: Mapping[str, Any] = field(default_factory=dict)
    version: int = SOS_VERSION

    @property
    def fs(self) -> float:
        """Sample rate (Hz)."""
        return 1.0 / self.dt


def sos_record(sos: SectionsLike, meta: Mapping[str, Any]) -> dict[str, Any]:
    """The JSON object of a ``flexjoint-sos`` file (version :data:`SOS_VERSION`).

    Parameters
    ----------
    sos : SectionsLike
        ``sections`` (rows ``[b0, b1, b2, 1, a1, a2]``), ``dt`` (s), ``pairing``.
    meta : dict
        Free metadata.

    Returns
    -------
    dict
        JSON-ready object (non-finite numbers as ``None``).

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> s = SimpleNamespace(sections=np.array([[1.0, 0, 0, 1, -0.5, 0]]), dt=0.01, pairing="")
    >>> list(sos_record(s, {}))[:3], sos_record(s, {})["fs"]
    (['format', 'version', 'form'], 100.0)
    """
    if not isinstance(meta, Mapping):
        raise InputError("meta", f"must be a dict, got {type(meta).__name__}")
    sections = np.asarray(sos.sections, dtype=float)
    return json_ready(
        {
            "format": SOS_FORMAT,
            "version": SOS_VERSION,
            "form": _SOS_FORM,
            "transfer_function": _SOS_TF,
            "difference_equation": SOS_DIFFERENCE_EQUATION,
            "dt": float(sos.dt),
            "fs": 1.0 / float(sos.dt),
            "n_sections": int(sections.shape[0]),
            "sos_columns": list(SOS_COLUMNS),
            "sos": sections.tolist(),
            "pairing": sos.pairing,
            "meta": json_ready(dict(meta)),
        }
    )


def write_sos_file(sos: SectionsLike, meta: Mapping[str, Any], path: str | Path) -> Path:
    """Write a ``flexjoint-sos`` file atomically (floats with round-trip precision).

    Parameters
    ----------
    sos : SectionsLike
        The sections (see :func:`sos_record`).
    meta : dict
        Free metadata.
    path : str or pathlib.Path
        Target file.

    Returns
    -------
    pathlib.Path
        ``path``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from types import SimpleNamespace
    >>> s = SimpleNamespace(sections=np.array([[1.0, 0, 0, 1, -0.5, 0]]), dt=0.01, pairing="")
    >>> p = write_sos_file(s, {"loop": "velocity"}, pathlib.Path(tempfile.mkdtemp()) / "k.json")
    >>> read_sos_file(p).sections.tolist()
    [[1.0, 0.0, 0.0, 1.0, -0.5, 0.0]]
    """
    return atomic_write_bytes(path, _json_bytes(sos_record(sos, meta)))


def read_sos_file(path: str | Path) -> SosFile:
    """Read and validate a ``flexjoint-sos`` file.

    Parameters
    ----------
    path : str or pathlib.Path
        The file.

    Returns
    -------
    SosFile
        Sections (read-only array), ``dt``, ``pairing``, ``meta``, ``version``.

    Raises
    ------
    InputError
        Unreadable or non-JSON file, wrong ``format``, unsupported
        ``version``, or a malformed field named by its path (``dt``,
        ``sos[1]``, ``sos[1][3]``).

    Examples
    --------
    >>> read_sos_file("/nonexistent.json")
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: path: cannot read /nonexistent.json: No such file or directory
    """
    rec = jf.read_json_object(path)
    version = _check_header(rec, SOS_FORMAT, legacy=False)
    for key in ("sos", "dt"):
        if key not in rec:
            raise InputError(key, "missing")
    dt = jf.number("dt", rec["dt"])
    if dt <= 0:
        raise InputError("dt", f"must be finite and > 0, got {rec['dt']!r}")
    rows = rec["sos"]
    if not isinstance(rows, list) or not rows:
        raise InputError("sos", "must be a non-empty list of 6-number rows")
    arr = np.empty((len(rows), 6))
    for i, row in enumerate(rows):
        if not (isinstance(row, list) and len(row) == 6):
            raise InputError(f"sos[{i}]", f"must be a row of 6 numbers, got {row!r}")
        for j, c in enumerate(row):
            arr[i, j] = jf.number(f"sos[{i}][{j}]", c)
        if arr[i, 3] != 1.0:
            raise InputError(f"sos[{i}][3]", f"a0 must be exactly 1, got {row[3]!r}")
    arr.setflags(write=False)
    meta = rec.get("meta", {})
    return SosFile(
        sections=arr,
        dt=dt,
        pairing=jf.string("pairing", rec.get("pairing", "given")),
        meta=jf.json_object("meta", meta, "an object"),
        version=version,
    )
