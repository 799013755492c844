"""The studio's downloads as bytes: the config, ``controller.json``, a C header, the report.

Each file is produced by the same writer ``flexjoint design`` / ``flexjoint export``
use (:func:`flexjoint.design.output.write_design`,
:func:`flexjoint.discrete.export.export_controller`) into a temporary directory,
so a download is byte for byte what the command line writes for the same design.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

from ..errors import InputError
from .state import StudioState, state_to_toml

__all__ = ["c_header_bytes", "config_bytes", "controller_bytes", "report_bytes"]


def config_bytes(state: StudioState) -> bytes:
    """The state as a design config file (UTF-8 TOML).

    Parameters
    ----------
    state : StudioState

    Returns
    -------
    bytes

    Examples
    --------
    >>> from flexjoint.studio.state import default_state
    >>> b"[velocity.post]" in config_bytes(default_state())
    True
    """
    return state_to_toml(state).encode("utf-8")


def _written(design: Any, name: str, *, figures: bool = False) -> bytes:
    from ..design.output import write_design

    with tempfile.TemporaryDirectory(prefix="flexjoint-studio-") as tmp:
        paths = write_design(design, tmp, figures=figures)
        return Path(paths[name]).read_bytes()


def controller_bytes(design: Any) -> bytes:
    """``controller.json`` of a nested design, as ``flexjoint design`` writes it.

    Parameters
    ----------
    design : flexjoint.design.job.NestedDesign

    Returns
    -------
    bytes

    Examples
    --------
    A nested design takes about a second:

    >>> from flexjoint.studio.compute import compute_nested
    >>> from flexjoint.studio.state import default_state
    >>> d = compute_nested(default_state().set("view.samples", 8)).design  # doctest: +SKIP
    >>> controller_bytes(d).startswith(b'{\\n  "format": "flexjoint.controller"')  # doctest: +SKIP
    True
    """
    return _written(design, "controller.json")


def c_header_bytes(design: Any, loop: str, fs: float) -> bytes:
    """The C99 header of one loop's controller discretised at ``fs`` Hz (Tustin),
    as ``flexjoint export controller.json --fs FS --format c --loop LOOP`` writes it.

    Parameters
    ----------
    design : flexjoint.design.job.NestedDesign
    loop : {"velocity", "position"}
    fs : float
        Sampling frequency (Hz).

    Returns
    -------
    bytes

    Examples
    --------
    >>> c_header_bytes(None, "torque", 1000.0)
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: loop: must be 'velocity' or 'position', got 'torque'
    """
    from ..discrete.export import export_controller

    if loop not in ("velocity", "position"):
        raise InputError("loop", f"must be 'velocity' or 'position', got {loop!r}")
    with tempfile.TemporaryDirectory(prefix="flexjoint-studio-") as tmp:
        path = Path(tmp) / "controller.json"
        path.write_bytes(controller_bytes(design))
        res = export_controller(path, fs, "c", loops=(loop,), out=tmp)
        return Path(res[0].path).read_bytes()


def report_bytes(design: Any) -> bytes:
    """``report.html`` of ``flexjoint design`` (figures included) for a nested design.

    Parameters
    ----------
    design : flexjoint.design.job.NestedDesign

    Returns
    -------
    bytes

    Examples
    --------
    >>> from flexjoint.studio.compute import compute_nested
    >>> from flexjoint.studio.state import default_state
    >>> d = compute_nested(default_state().set("view.samples", 8)).design  # doctest: +SKIP
    >>> report_bytes(d)[:15]  # doctest: +SKIP
    b'<!DOCTYPE html>'
    """
    return _written(design, "report.html", figures=True)
