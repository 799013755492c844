"""``schedule.json``: a controller that follows the link inertia, and its frozen controllers.

The file (``"format": "flexjoint.schedule", "version": 1``; documented in
``docs/controller-file.md``) holds the operating range, the design grid, the
family and interpolation, the standard form (6.6) (fixed zeros and poles, the
gain table), the nominal plant parameters (``Jl`` is the scheduling variable),
the loop blocks, the position controller and the velocity point designs in the
``controller.json`` loop layout, plus the verification summaries (frozen check,
certificate) as information.

:func:`frozen_controller_file` evaluates a schedule at one inertia and returns
the frozen controllers as a :class:`~flexjoint.controller_file.ControllerFile`,
so that everything that reads a design (``simulate``, ``export``, ``analyze``)
reads it (``flexjoint schedule evaluate``).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from .. import _jsonfields as jf
from ..controller_file import (
    CONVENTIONS,
    FORMATS,
    PLANT_PARAMETERS,
    BlocksRecord,
    ControllerFile,
    LoopController,
    PlantRecord,
    read_loop,
)
from ..errors import InputError
from ..fileio import atomic_write_bytes, json_ready
from ..models import MotorLinkParams
from ..zpk import Zpk  # noqa: F401 - the examples' zpk type
from .standard_form import StandardForm

__all__ = [
    "SCHEDULE_FORMAT",
    "SCHEDULE_VERSION",
    "ScheduleFile",
    "frozen_controller_file",
    "read_schedule_file",
    "schedule_file_bytes",
    "write_schedule_file",
]

#: ``format`` of a ``schedule.json``.
SCHEDULE_FORMAT = "flexjoint.schedule"
#: Current ``version`` of a ``schedule.json``.
SCHEDULE_VERSION = 1
#: What the numbers of a ``schedule.json`` mean (written into the file).
SCHEDULE_CONVENTIONS = {
    "schedule": "the velocity controller follows the link inertia Jl [kg m^2] in range",
    "standard_form": "Gc_v(s; Jl) = K(Jl) prod(s - zeros)/prod(s - poles) * Gp(s; Jl)^-1, "
    "Gp = torque -> motor speed of the motor-link model (4.1)-(4.2) at Jl (6.6)",
    "gains": "K at the grid inertias jl; interpolation between them as named",
    "position": "one position controller for the whole range (controller.json loop layout)",
    "points": "the velocity controllers designed at the grid inertias (information)",
}


@dataclass(frozen=True)
class ScheduleFile:
    """The content of a ``schedule.json``.

    Parameters
    ----------
    name : str
        Design name.
    family : str
        ``"standard"`` (the form (6.6)).
    range : tuple of float
        The operating range ``(Jl_min, Jl_max)`` [kg m^2].
    form : StandardForm
        The scheduled velocity controller.
    position : LoopController
        The position controller (Kc included).
    blocks : BlocksRecord
        Kt, Gs, Gf, Gr, Kd of the loop.
    plant : PlantRecord
        The nominal motor-link parameters (``Jl`` the reference inertia).
    points : tuple of (float, LoopController)
        The velocity point designs ``(Jl, controller)``.
    verification : mapping
        Frozen-check and certificate summaries (information, not read back).

    Examples
    --------
    >>> f = StandardForm((-0.7,), (0.0, -800.0, -0.2439), (122.0, 1648.0), (2e4, 2e4))
    >>> sf = ScheduleFile("x", "standard", (122.0, 1648.0), f,
    ...                   LoopController("position", Zpk(10.0, [], [])), BlocksRecord(Kt=1.0),
    ...                   PlantRecord(parameters={"Jm": 0.0136}))
    >>> sf.form.gain(500.0)
    20000.0
    """

    name: str
    family: str
    range: tuple[float, float]
    form: StandardForm
    position: LoopController
    blocks: BlocksRecord
    plant: PlantRecord
    points: tuple[tuple[float, LoopController], ...] = ()
    verification: Mapping[str, Any] = field(default_factory=dict)
    version: int = SCHEDULE_VERSION

    def params_at(self, Jl: float) -> MotorLinkParams:
        """The nominal joint at ``Jl`` [kg m^2], inside the range.

        Parameters
        ----------
        Jl : float
            Link inertia [kg m^2].

        Returns
        -------
        MotorLinkParams

        Examples
        --------
        >>> f = StandardForm((-0.7,), (0.0, -800.0, -0.2439), (122.0, 1648.0), (2e4, 2e4))
        >>> pars = dict(Jm=0.0136, Jl=463.2, fm=0.0017, f=0.0, K=6.7e6, Kr=191.35, d=26951.0)
        >>> sf = ScheduleFile("x", "standard", (122.0, 1648.0), f,
        ...                   LoopController("position", Zpk(10.0, [], [])),
        ...                   BlocksRecord(Kt=1.0), PlantRecord(parameters=pars))
        >>> sf.params_at(1000.0).Jl
        1000.0
        """
        lo, hi = self.range
        x = jf.number("Jl", Jl)
        if not (lo * (1 - 1e-9) <= x <= hi * (1 + 1e-9)):
            raise InputError("--jl", f"must lie in the scheduled range [{lo:g}, {hi:g}] kg m^2")
        values = dict(self.plant.parameters)
        missing = [k for k in ("Jm", "fm", "f", "K", "Kr", "d") if k not in values]
        if missing:
            raise InputError(f"plant.parameters.{missing[0]}", "missing")
        values["Jl"] = x
        return MotorLinkParams(**{k: float(values[k]) for k in PLANT_PARAMETERS})


def _form_record(form: StandardForm) -> dict[str, Any]:
    return {
        "zeros": list(form.zeros),
        "poles": list(form.poles),
        "jl": list(form.jl),
        "gains": list(form.gains),
        "interpolation": form.interpolation,
    }


def _schedule_record(sf: ScheduleFile) -> dict[str, Any]:
    return json_ready(
        {
            "format": SCHEDULE_FORMAT,
            "version": SCHEDULE_VERSION,
            "name": sf.name,
            "conventions": SCHEDULE_CONVENTIONS,
            "family": sf.family,
            "range": list(sf.range),
            "standard_form": _form_record(sf.form),
            "blocks": asdict(sf.blocks),
            "plant": asdict(sf.plant),
            "position": sf.position.to_dict(),
            "points": [{"Jl": jl, "velocity": lc.to_dict()} for jl, lc in sf.points],
            "verification": dict(sf.verification),
        }
    )


def schedule_file_bytes(sf: ScheduleFile) -> bytes:
    """The bytes of a ``schedule.json`` (indented strict JSON, final newline).

    Parameters
    ----------
    sf : ScheduleFile
        The content.

    Returns
    -------
    bytes

    Examples
    --------
    >>> f = StandardForm((-0.7,), (0.0, -800.0, -0.2439), (122.0,), (2e4,))
    >>> sf = ScheduleFile("x", "standard", (122.0, 122.0), f,
    ...                   LoopController("position", Zpk(10.0, [], [])), BlocksRecord(Kt=1.0),
    ...                   PlantRecord())
    >>> schedule_file_bytes(sf).splitlines()[1]
    b'  "format": "flexjoint.schedule",'
    """
    return (json.dumps(_schedule_record(sf), indent=2, allow_nan=False) + "\n").encode("utf-8")


def write_schedule_file(sf: ScheduleFile, path: str | Path) -> Path:
    """Write a ``schedule.json`` atomically.

    Parameters
    ----------
    sf : ScheduleFile
        The content.
    path : str or pathlib.Path
        Target file.

    Returns
    -------
    pathlib.Path

    Examples
    --------
    >>> import tempfile, pathlib
    >>> f = StandardForm((-0.7,), (0.0, -800.0, -0.2439), (122.0, 1648.0), (2e4, 2e4))
    >>> sf = ScheduleFile("x", "standard", (122.0, 1648.0), f,
    ...                   LoopController("position", Zpk(10.0, [], [])), BlocksRecord(Kt=1.0),
    ...                   PlantRecord(parameters={"Jm": 0.0136}))
    >>> p = write_schedule_file(sf, pathlib.Path(tempfile.mkdtemp()) / "schedule.json")
    >>> read_schedule_file(p).form == f
    True
    """
    return atomic_write_bytes(path, schedule_file_bytes(sf))


def _numbers(where: str, v: Any) -> tuple[float, ...]:
    if not isinstance(v, list):
        raise InputError(where, f"must be a list of numbers, got {v!r}")
    return tuple(jf.number(f"{where}[{i}]", x) for i, x in enumerate(v))


def read_schedule_file(path: str | Path, *, field: str = "path") -> ScheduleFile:
    """Read and validate a ``schedule.json``.

    Parameters
    ----------
    path : str or pathlib.Path
        The file.
    field : str, optional
        Field named by errors about the file itself (e.g. the CLI argument).

    Returns
    -------
    ScheduleFile

    Raises
    ------
    InputError
        Unreadable file, wrong ``format``/``version``, or a malformed field
        named by its path (``standard_form.gains[1]``, ``position.zpk.poles[0]``).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "s.json"
    >>> _ = p.write_text('{"format": "flexjoint.controller", "version": 1}')
    >>> try:
    ...     read_schedule_file(p)
    ... except InputError as exc:
    ...     print(exc.field)
    format
    """
    rec = jf.read_json_object(path, field)
    version = jf.check_header(rec, SCHEDULE_FORMAT, FORMATS, legacy=False)
    family = jf.string("family", rec.get("family"))
    rng = _numbers("range", rec.get("range"))
    if len(rng) != 2 or not 0 < rng[0] <= rng[1]:
        raise InputError("range", f"must be [Jl_min, Jl_max] with 0 < Jl_min <= Jl_max, got {rng}")
    sf_rec = jf.json_object("standard_form", rec.get("standard_form"), "an object")
    try:
        form = StandardForm(
            zeros=_numbers("standard_form.zeros", sf_rec.get("zeros")),
            poles=_numbers("standard_form.poles", sf_rec.get("poles")),
            jl=_numbers("standard_form.jl", sf_rec.get("jl")),
            gains=_numbers("standard_form.gains", sf_rec.get("gains")),
            interpolation=jf.string(
                "standard_form.interpolation", sf_rec.get("interpolation", "linear-inv")
            ),
        )
    except InputError as exc:
        if exc.field.startswith("standard_form"):
            raise
        raise InputError(f"standard_form.{exc.field}", exc.message) from None
    if form.jl[0] > rng[0] * (1 + 1e-9) or form.jl[-1] < rng[1] * (1 - 1e-9):
        raise InputError("range", "must lie inside the gain table's inertias standard_form.jl")
    position, blocks, plant = read_loop("position", rec, "")
    if blocks is None or blocks.Kt is None:
        raise InputError("blocks.Kt", "missing")
    if plant is None:
        raise InputError("plant", "missing")
    pts = rec.get("points", [])
    if not isinstance(pts, list):
        raise InputError("points", "must be a list")
    points = []
    for i, pt in enumerate(pts):
        obj = jf.json_object(f"points[{i}]", pt, "an object with Jl, velocity")
        jl = jf.number(f"points[{i}].Jl", obj.get("Jl"))
        points.append((jl, read_loop("velocity", obj, f"points[{i}]")[0]))
    ver = rec.get("verification", {})
    return ScheduleFile(
        name=str(rec.get("name", "")),
        family=family,
        range=(rng[0], rng[1]),
        form=form,
        position=position,
        blocks=blocks,
        plant=plant,
        points=tuple(points),
        verification=ver if isinstance(ver, dict) else {},
        version=version,
    )


def frozen_controller_file(sf: ScheduleFile, Jl: float) -> ControllerFile:
    """The schedule's controllers frozen at ``Jl``, in the design job's ``controller.json``.

    Parameters
    ----------
    sf : ScheduleFile
        A read schedule.
    Jl : float
        Link inertia [kg m^2] inside the range.

    Returns
    -------
    ControllerFile
        Velocity loop: the standard form at ``Jl`` (plant inverse at ``Jl``);
        position loop: the schedule's; blocks; the plant at ``Jl``.

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> p = load_parameter_set("comau_axis1")
    >>> f = StandardForm((-0.7,), (0.0, -800.0, -0.2439), (122.0, 1648.0), (2e4, 2e4))
    >>> sf = ScheduleFile("x", "standard", (122.0, 1648.0), f,
    ...                   LoopController("position", Zpk(10.0, [], [])), BlocksRecord(Kt=1.0),
    ...                   PlantRecord(parameters={k: getattr(p, k) for k in
    ...                               ("Jm", "Jl", "fm", "f", "K", "Kr", "d")}))
    >>> cf = frozen_controller_file(sf, 1000.0)
    >>> cf.plant.parameters["Jl"], len(cf.velocity.zpk.poles)
    (1000.0, 5)
    """
    params = sf.params_at(Jl)
    K = sf.form.controller(params)
    velocity = LoopController(
        loop="velocity",
        zpk=K,
        kc=None,
        post_processing=(),
    )
    values = {k: getattr(params, k) for k in PLANT_PARAMETERS}
    plant = PlantRecord(
        model=sf.plant.model,
        parameter_set=sf.plant.parameter_set,
        parameters=values,
    )
    gain = float(sf.form.gain(params.Jl))
    conv = dict(CONVENTIONS)
    conv["schedule"] = (
        f"frozen at Jl = {params.Jl:.12g} kg m^2 from {sf.name or 'a schedule'} "
        f"({sf.family} form (6.6), K(Jl) = {gain:.9g}, {sf.form.interpolation})"
    )
    return ControllerFile(
        name=f"{sf.name}@Jl={params.Jl:.6g}",
        conventions=conv,
        loops={"velocity": velocity, "position": sf.position},
        blocks=sf.blocks,
        plant=plant,
    )
