"""The velocity controller of a ``controller.json`` exported as a C99 header with
anti-windup (``flexjoint export --format c --loop velocity --antiwindup SCHEME``).

The velocity controller is the one whose output becomes the torque
(``um = Kt u_c``), so its anti-windup acts at the drive's torque limit: the
header (:mod:`flexjoint.discrete.cheader_aw`) clips ``u_c`` at
``torque_limit / Kt`` itself and updates the state with the clipped value
(``NAME_output`` / ``NAME_update`` for a torque applied elsewhere). The gain
is one of :mod:`flexjoint.simulate.antiwindup`'s schemes on the discrete
controller (its error input): ``conditioning`` (regularised ``D``; ``auto``,
falling back to ``observer`` for a non-minimum-phase controller),
``observer`` or ``back-calculation``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import control
import numpy as np

from ..controller_file import read_controller_file
from ..discrete.cheader_aw import antiwindup_header_text
from ..discrete.discretise import discretize
from ..errors import InputError, check_positive
from ..fileio import atomic_write_text
from ..lti import ssbal
from .antiwindup import (
    AntiWindup,
    back_calculation_gain,
    conditioning_gain,
    observer_gain,
)

__all__ = ["EXPORT_SCHEMES", "ExportedAntiWindup", "export_velocity_antiwindup", "siso_antiwindup"]

#: Schemes the export accepts (``auto``: conditioning, else observer).
EXPORT_SCHEMES = ("auto", "conditioning", "observer", "back-calculation")


@dataclass(frozen=True)
class ExportedAntiWindup:
    """Result of :func:`export_velocity_antiwindup`: the header ``path``, the
    discrete ``controller``, the ``antiwindup`` gain and the clip ``limit`` on ``u_c``."""

    path: Path
    controller: control.StateSpace
    antiwindup: AntiWindup
    limit: float


def siso_antiwindup(K: control.StateSpace, scheme: str) -> AntiWindup:
    """An anti-windup gain for a discrete SISO controller ``e -> u``.

    Parameters
    ----------
    K : control.StateSpace
        Discrete controller (``dt > 0``).
    scheme : str
        One of :data:`EXPORT_SCHEMES`.

    Returns
    -------
    AntiWindup

    Examples
    --------
    >>> K = control.c2d(control.ss(control.tf([10.0, 10.0], [1.0, 20.0, 0.0])), 5e-4, "tustin")
    >>> siso_antiwindup(K, "auto").scheme
    'conditioning'
    """
    if scheme not in EXPORT_SCHEMES:
        raise InputError(
            "antiwindup", f"must be one of {', '.join(EXPORT_SCHEMES)}, got {scheme!r}"
        )
    A, B, C, D = (np.asarray(M, float) for M in (K.A, K.B, K.C, K.D))
    dt = float(K.dt)
    if scheme in ("auto", "conditioning"):
        try:
            g, delta = conditioning_gain(A, B, C, D, dt=dt)
            return AntiWindup("conditioning", g, dt, f"conditioning, D_r = {delta:.4g}")
        except InputError:
            if scheme == "conditioning":
                raise
    if scheme == "back-calculation":
        g, Tt = back_calculation_gain(A, B, C, D, dt=dt)
        return AntiWindup("back-calculation", g, dt, f"back-calculation, Tt = {Tt:.4g} s")
    g, _ = observer_gain(A, B, C, dt=dt, rho=1.0)
    return AntiWindup("observer", g, dt, "observer form (rho = 1)")


def export_velocity_antiwindup(
    path: str | Path,
    fs: float,
    *,
    scheme: str = "auto",
    torque_limit: float = 25.0,
    method: str = "tustin",
    prewarp: float | None = None,
    out: str | Path = ".",
) -> ExportedAntiWindup:
    """Write ``<out>/flexjoint_velocity_aw.h`` (module docstring).

    Parameters
    ----------
    path : str or pathlib.Path
        The ``controller.json`` (``flexjoint design``).
    fs : float
        Sample rate (Hz).
    scheme : str
        One of :data:`EXPORT_SCHEMES`.
    torque_limit : float
        Motor torque limit (N m), > 0; the header clips ``u_c`` at ``torque_limit / Kt``.
    method : {"tustin", "zoh"}
        Discretisation.
    prewarp : float, optional
        Tustin prewarping frequency (rad/s).
    out : str or pathlib.Path
        Output directory.

    Returns
    -------
    ExportedAntiWindup

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "c.json").write_text(
    ...     '{"velocity": {"zpk": {"gain": 50.0, "zeros": [[-1, 0]], "poles": [[0, 0], [-80, 0]]}}}'
    ... )
    >>> r = export_velocity_antiwindup(d / "c.json", 1000.0, out=d)
    >>> r.path.name, r.antiwindup.scheme, r.limit  # no blocks in the file: Kt = 1
    ('flexjoint_velocity_aw.h', 'conditioning', 25.0)
    """
    lim = check_positive("torque_limit", torque_limit)
    cf = read_controller_file(path, loops=("velocity",))
    c = cf.loop("velocity")
    kt = cf.blocks.Kt if cf.blocks is not None and cf.blocks.Kt else 1.0
    Kd = ssbal(discretize(c.K, fs, method=method, prewarp=prewarp))
    aw = siso_antiwindup(Kd, scheme)
    limit = lim / kt
    meta = {
        "source": str(path),
        "design_name": cf.name,
        "loop": "velocity",
        "signals": "input: velocity loop error e; output: u_c (torque = Kt u_c)",
        "Kt": kt,
        "torque_limit_nm": lim,
        "u_max": f"torque_limit / Kt = {limit!r}",
        "method": method,
        "prewarp_rad_s": prewarp,
        "antiwindup": aw.note,
    }
    text = antiwindup_header_text(Kd, aw.gain, limit, meta, "flexjoint_velocity_aw")
    target = Path(out) / "flexjoint_velocity_aw.h"
    atomic_write_text(target, text)
    return ExportedAntiWindup(target, Kd, aw, limit)
