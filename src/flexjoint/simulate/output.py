"""Files of a simulation run, and the controllers of a ``controller.json``.

* :func:`load_controllers` reads the ``controller.json`` of ``flexjoint design``
  (through :func:`flexjoint.controller_file.read_controller_file`: both loop
  controllers, the blocks and the plant parameters) into a
  :class:`flexjoint.simulate.loop.NestedControllers`;
* :func:`write_simulation` writes ``simulation.json`` (settings, metrics,
  conventions), ``simulation.csv`` (the signals) and ``simulation.svg`` as one
  atomic set (:func:`flexjoint.fileio.atomic_write_files`).
"""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.loops import LoopBlocks
from ..errors import InputError
from ..fileio import atomic_write_files, json_ready
from ..models import MotorLinkParams
from .loop import NestedControllers
from .nested import SimulationResult

__all__ = [
    "CONVENTIONS",
    "CSV_COLUMNS",
    "load_controllers",
    "simulation_csv",
    "simulation_record",
    "write_simulation",
]

#: Columns of ``simulation.csv`` (name, unit, ``SimulationResult`` attribute).
CSV_COLUMNS = (
    ("t", "s", "t"),
    ("r", "rad", "r"),
    ("qm", "rad", "qm"),
    ("qm_dot", "rad/s", "qm_dot"),
    ("q", "rad", "q"),
    ("torque_command", "N m", "torque_command"),
    ("torque", "N m", "torque"),
)

CONVENTIONS = {
    "loop": "the nested loop of flexjoint.analysis.loops.nested_loop: "
    "e_p = r - qm, r_v = Gc_p e_p, "
    "e_v = Gr r_v - Gs Gf qm', u_c = Gc_v e_v, torque_command = Kt u_c, "
    "torque um = sat(torque_command) at +-torque_limit; anti-windup (settings.antiwindup, "
    "default none): the controller states get gain (um - torque_command) added to their "
    "derivative (continuous) or update (discrete), metrics.antiwindup says which gain",
    "saturation": "on the motor torque um (N m), after the actuator gain Kt",
    "plant": "motor-link model (4.1)-(4.2), 4 states [qm, qm', q, q'], inputs um and a load "
    "torque on the link (Jl q'' = -f q' + Tl + tau_load), balanced realisation",
    "reference": "r is the motor-angle reference (rad, motor side); the link follows r / Kr",
    "units": "t s; r, qm, q rad; qm_dot rad/s; torques N m; positive load torque drives the "
    "link in the positive direction",
    "continuous": "controllers in continuous time; exact piecewise-LTI integration (matrix "
    "exponentials), saturation switchings located to round-off by Brent's method",
    "discrete": "controllers discretised at fs "
    "(flexjoint.discrete.discretise.discretize, Tustin or ZOH); "
    "qm, qm' sampled at t_k = k/fs, torque computed and applied at t_k (no computation "
    "delay) and held to t_{k+1}; plant integrated exactly between samples (expm)",
    "csv": "one row per output time; torque columns are the values applied from that time on",
    "json": "non-finite numbers are written as null (torque_limit null: no saturation; "
    "a settling time null: not settled within the window)",
}


def load_controllers(path: str | Path) -> NestedControllers:
    """The nested loop of a ``controller.json``: both controllers (``zpk``,
    Kc included, checked against ``ss``), ``blocks`` and ``plant.parameters``.

    Read through :func:`flexjoint.controller_file.read_controller_file` (errors
    reading the file name ``--controller``, malformed fields their path).

    Parameters
    ----------
    path : str or pathlib.Path
        A ``controller.json`` (version 1 or the legacy layout).

    Returns
    -------
    NestedControllers

    Examples
    --------
    >>> import json, tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "controller.json"
    >>> pars = dict(Jm=0.0136, Jl=463.2, fm=0.0017, f=0.0, K=6.7e6, Kr=191.35, d=26951.0)
    >>> _ = p.write_text(json.dumps({
    ...     "velocity": {"zpk": {"gain": 0.5, "zeros": [[-1, 0]], "poles": [[0, 0]]}},
    ...     "position": {"zpk": {"gain": 20.0, "zeros": [], "poles": []}},
    ...     "blocks": {"Kt": 1.0}, "plant": {"parameters": pars}}))
    >>> c = load_controllers(p)
    >>> c.velocity.nstates, c.blocks.Kt, c.params.Kr
    (1, 1.0, 191.35)
    """
    from ..controller_file import PLANT_PARAMETERS, read_controller_file

    cf = read_controller_file(path, field="--controller")
    b = cf.blocks
    if b is None:
        raise InputError("blocks", "missing (an object; written by `flexjoint design`)")
    if b.Kt is None:
        raise InputError("blocks.Kt", "missing")
    bkw = {k: getattr(b, k) for k in ("Kt", "Gs", "Kd", "Gr") if getattr(b, k) is not None}
    try:
        blocks = LoopBlocks(Kt_note=b.Kt_note, **bkw)
    except InputError as exc:
        raise InputError(exc.field, str(exc).split(": ", 1)[1]) from None
    if cf.plant is None or not cf.plant.parameters:
        what = "plant" if cf.plant is None else "plant.parameters"
        raise InputError(what, "missing (an object; written by `flexjoint design`)")
    pars = cf.plant.parameters
    missing = [n for n in PLANT_PARAMETERS if n not in pars]
    if missing:
        raise InputError(f"plant.parameters.{missing[0]}", "missing")
    try:
        params = MotorLinkParams(**{n: pars[n] for n in PLANT_PARAMETERS})
    except InputError as exc:
        raise InputError(
            "plant.parameters." + exc.field.split(".")[-1], str(exc).split(": ", 1)[1]
        ) from None
    return NestedControllers(
        params=params,
        blocks=blocks,
        velocity=cf.velocity.K,
        position=cf.position.K,
        name=cf.name,
    )


def simulation_record(result: SimulationResult, meta: dict[str, Any] | None = None) -> dict:
    """The content of ``simulation.json`` (JSON-ready).

    Parameters
    ----------
    result : SimulationResult
        The simulation to describe.
    meta : dict, optional
        Run information (command line, version), stored under ``"run"``.

    Returns
    -------
    dict
        Name, settings, gear ratio, metrics, conventions, the CSV column names
        and units, and the number of samples.

    Examples
    --------
    >>> from flexjoint.analysis.loops import LoopBlocks
    >>> from flexjoint.lti import zpk
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.simulate.nested import NestedControllers, SimulationSettings, simulate_nested
    >>> c = NestedControllers(load_parameter_set("comau_axis1"), LoopBlocks(Kt=1.0),
    ...                       zpk(0.5, [-1.0], [0.0]), 20.0)
    >>> res = simulate_nested(c, SimulationSettings(amplitude=0.01))
    >>> rec = simulation_record(res, {"version": "x"})
    >>> rec["samples"] == res.t.size, rec["csv_columns"][0], rec["run"]
    (True, {'name': 't', 'unit': 's'}, {'version': 'x'})
    """
    p = result.settings
    rec = {
        "name": result.name,
        "settings": p.to_dict(),
        "gear_ratio": result.gear_ratio,
        "metrics": result.metrics(),
        "conventions": dict(CONVENTIONS),
        "csv_columns": [{"name": n, "unit": u} for n, u, _ in CSV_COLUMNS],
        "samples": int(result.t.size),
    }
    if meta:
        rec["run"] = dict(meta)
    return json_ready(rec)


def simulation_csv(result: SimulationResult) -> str:
    """The signals as CSV text: a header line, then one row per output time.

    Parameters
    ----------
    result : SimulationResult
        The simulation to write.

    Returns
    -------
    str
        Columns of :data:`CSV_COLUMNS`, full double precision (``%.17g``).

    Examples
    --------
    >>> from flexjoint.analysis.loops import LoopBlocks
    >>> from flexjoint.lti import zpk
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.simulate.nested import NestedControllers, SimulationSettings, simulate_nested
    >>> c = NestedControllers(load_parameter_set("comau_axis1"), LoopBlocks(Kt=1.0),
    ...                       zpk(0.5, [-1.0], [0.0]), 20.0)
    >>> text = simulation_csv(simulate_nested(c, SimulationSettings(amplitude=0.01)))
    >>> text.splitlines()[0]
    't,r,qm,qm_dot,q,torque_command,torque'
    """
    data = np.column_stack([np.asarray(getattr(result, a), float) for _, _, a in CSV_COLUMNS])
    buf = io.StringIO()
    buf.write(",".join(n for n, _, _ in CSV_COLUMNS) + "\n")
    np.savetxt(buf, data, delimiter=",", fmt="%.17g")
    return buf.getvalue()


def write_simulation(
    result: SimulationResult,
    out_dir: str | Path,
    *,
    figures: bool = True,
    meta: dict[str, Any] | None = None,
) -> dict[str, Path]:
    """Write ``simulation.json``, ``simulation.csv`` and (with ``figures``)
    ``simulation.svg`` into ``out_dir`` as one atomic set; returns the paths.

    Parameters
    ----------
    result : SimulationResult
        The simulation to write.
    out_dir : str or pathlib.Path
        Output directory (created if needed).
    figures : bool
        Also write ``simulation.svg`` (:func:`flexjoint.plots.simulation.simulation_plot`).
    meta : dict, optional
        Run information stored in ``simulation.json`` (see :func:`simulation_record`).

    Returns
    -------
    dict of str to pathlib.Path
        File name to the path written.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from flexjoint.analysis.loops import LoopBlocks
    >>> from flexjoint.lti import zpk
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.simulate.nested import NestedControllers, SimulationSettings, simulate_nested
    >>> c = NestedControllers(load_parameter_set("comau_axis1"), LoopBlocks(Kt=1.0),
    ...                       zpk(0.5, [-1.0], [0.0]), 20.0)
    >>> res = simulate_nested(c, SimulationSettings(amplitude=0.01))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     paths = write_simulation(res, d, figures=False)
    ...     n_rows = len(paths["simulation.csv"].read_text().splitlines())
    >>> sorted(paths), n_rows == res.t.size + 1  # a header line, then one row per sample
    (['simulation.csv', 'simulation.json'], True)
    """
    files = {
        "simulation.json": (
            json.dumps(simulation_record(result, meta), indent=2, allow_nan=False) + "\n"
        ).encode("utf-8"),
        "simulation.csv": simulation_csv(result).encode("utf-8"),
    }
    if figures:
        from ..plots._common import figure_svg
        from ..plots.simulation import simulation_plot

        files["simulation.svg"] = figure_svg(simulation_plot(result)).encode("utf-8")
    return atomic_write_files(out_dir, files)
