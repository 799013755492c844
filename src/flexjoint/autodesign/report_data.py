"""The curves the autodesign report draws, computed from the result (no drawing here).

* the **path**: every candidate's γ of both loops, its violation, the specs it missed;
* the **final weights against S and T**: per loop ``|S|``, ``|T|`` and ``|K S|``
  at the nominal plant, at the plant of the largest ``||S||∞`` of the checked
  plants, and their envelope over every checked plant, against the synthesis
  bounds ``|W1|^-1``, ``|W2|^-1`` (on ``T``) and ``|W3|^-1`` (on ``K S``), and
  those times γ (what the synthesis guarantees on its reduced plant);
* the **Nichols curves** of both open loops (nominal, worst, a strided family of
  the checked plants) and the constant-``|S|`` / ``|T|`` loci of the loop's
  overshoot (:mod:`flexjoint.analysis.nichols_loci`);
* the **rated step with the torque limit** at the plants of the worst overshoot,
  rise time and linear torque (:func:`flexjoint.simulate.nested.simulate_nested`,
  saturated, exact switched integration);
* the **load-torque step** at the plants of the slowest recovery and the
  largest peak error, on the engine that judged them
  (:mod:`flexjoint.autodesign.evaluate`);
* the **margins** of both loops against the inertia over every checked plant.

Loops (docs/method.md#metrics): ``L_v = Kt Gc_v Gs Gf Gw``, ``L_pu = Kt Gc_v Gr
Gc_p Gw / s``, ``D = 1 + L_v + L_pu``; velocity loop (position loop open) ``S_v
= 1 / (1 + L_v)``, ``T_v = 1 - S_v``, ``K S_v = Gc_v S_v``; position loop
(velocity loop closed, broken at the motor angle) ``L_p = L_pu / (1 + L_v)``,
``S_p = (1 + L_v) / D``, ``T_p = L_pu / D``, ``K S_p = Gc_p S_p``.  ``Gw`` is the
motor-speed plant's closed form of the robustness engine
(:func:`flexjoint.robustness.margins.motor_speed_response`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np

from ..analysis.loops import LoopBlocks
from ..analysis.nichols_loci import s_locus_curve, t_locus_curve
from ..errors import FlexjointError
from ..shaping.specs import loci_peaks
from .evaluate import PlantSet, WorstCase, load_step_errors
from .search import METRIC_OF, relative_violation
from .spec import MIN_SPECS, AutodesignSpec

__all__ = [
    "FIGURE_OMEGA",
    "ReportData",
    "loop_responses",
    "report_data",
    "unwrapped_phase",
]

#: Frequencies of the report's frequency-domain figures [rad/s].
FIGURE_OMEGA = np.logspace(-2.0, 4.0, 481)
#: Nichols curves of checked plants drawn at most (evenly strided).
NICHOLS_FAMILY = 40
#: Rated step simulated for this long [s] (at least three rise-time limits).
STEP_DURATION = 1.5
#: Load-step plot covers at least this long [s].
LOAD_WINDOW = 3.0


@dataclass(frozen=True)
class ReportData:
    """Everything the report's figures draw (plain arrays and mappings).

    Parameters
    ----------
    path : dict
        ``run``, ``violation``, ``gamma_v``, ``gamma_p`` arrays, ``binding`` and
        ``missed`` (a list of spec names per run).
    omega : numpy.ndarray
        Frequency grid of ``loops`` and ``nichols`` [rad/s].
    loops : dict
        Loop name -> ``{"S"|"T"|"KS": {label: |.| array}, "bounds": {"S"|"T"|"KS":
        {label: array}}, "worst": label, "peaks": {label: ||S||inf}}``.
    nichols : dict
        Loop name -> ``{"family": (phase (M, W), gain (M, W)), "curves": {label:
        (phase, gain)}, "loci": {label: (phase, gain)}}`` [deg, dB].
    steps : dict
        Label -> ``{"t", "qm", "link", "torque", "torque_command"}`` (angles per
        unit of the rated step), plus the run's metrics.
    load : dict
        Label -> ``{"t", "error", "peak", "recovery"}`` (motor-angle error after
        a 1 N m load step, rad).
    margins : dict
        ``Jl`` and ``group`` per checked plant, the four margin arrays, and the limits.
    torque_limit : float
        N m.
    """

    path: dict[str, Any]
    omega: np.ndarray
    loops: dict[str, Any] = field(default_factory=dict)
    nichols: dict[str, Any] = field(default_factory=dict)
    steps: dict[str, Any] = field(default_factory=dict)
    load: dict[str, Any] = field(default_factory=dict)
    margins: dict[str, Any] = field(default_factory=dict)
    torque_limit: float = math.inf


def unwrapped_phase(L: np.ndarray) -> np.ndarray:
    """Phase [deg] unwrapped along the last axis, the first point in (-270°, 90°].

    Parameters
    ----------
    L : numpy.ndarray
        Complex responses, frequency along the last axis.

    Returns
    -------
    numpy.ndarray

    Examples
    --------
    >>> s = 1j * np.array([0.01, 1.0, 100.0])
    >>> unwrapped_phase(1.0 / (s * (s + 1.0) ** 2)).round(1).tolist()  # -90 - 2 atan(w)
    [-91.1, -180.0, -268.9]
    """
    ph = np.degrees(np.unwrap(np.angle(L), axis=-1))
    k = np.ceil((ph[..., :1] - 90.0) / 360.0)
    return ph - 360.0 * k


def loop_responses(
    plants: PlantSet, Kv: control.LTI, Kp: control.LTI, blocks: LoopBlocks, omega: np.ndarray
) -> dict[str, np.ndarray]:
    """``L_v``, ``L_p``, ``S``, ``T`` and ``K S`` of both loops at every plant (module docstring).

    Parameters
    ----------
    plants : PlantSet
        The plants (``Kt`` from ``plants.kt``).
    Kv, Kp : control.LTI
        Velocity and position controllers (``Kc`` included).
    blocks : LoopBlocks
        ``Gs``, ``Gf``, ``Gr``.
    omega : numpy.ndarray
        Frequencies [rad/s], > 0.

    Returns
    -------
    dict
        ``Lv, Lp, S_velocity, T_velocity, KS_velocity, S_position, T_position,
        KS_position``: complex ``(N, W)`` arrays.

    Examples
    --------
    >>> from flexjoint.autodesign.evaluate import plant_set
    >>> from flexjoint.models import load_parameter_set
    >>> ps = plant_set(load_parameter_set("comau_axis1"), 1.0, [463.2])
    >>> r = loop_responses(ps, control.tf([0.5, 5.0], [1.0, 0.0]), control.tf(20.0, 1.0),
    ...                    LoopBlocks(Kt=1.0), np.array([1.0, 10.0]))
    >>> bool(np.allclose(r["S_position"] + r["T_position"], 1.0, rtol=0, atol=1e-12))
    True
    """
    from ..robustness.margins import motor_speed_response

    w = np.asarray(omega, float)
    s = 1j * w
    names = ("Jm", "Jl", "fm", "f", "K", "Kr", "d")
    values = {n: np.array([getattr(p, n) for p in plants.params], float)[:, None] for n in names}
    gw = motor_speed_response(values, s[None, :])
    kv = np.asarray(control.frequency_response(Kv, w).complex).reshape(-1)[None, :]
    kp = np.asarray(control.frequency_response(Kp, w).complex).reshape(-1)[None, :]
    ktv = np.asarray(plants.kt, float)[:, None] * kv
    Lv = ktv * blocks.Gs * blocks.Gf * gw
    Lpu = ktv * blocks.Gr * kp * gw / s[None, :]
    D = 1.0 + Lv + Lpu
    Sv = 1.0 / (1.0 + Lv)
    Sp = (1.0 + Lv) / D
    return {
        "Lv": Lv,
        "Lp": Lpu / (1.0 + Lv),
        "S_velocity": Sv,
        "T_velocity": Lv * Sv,
        "KS_velocity": kv * Sv,
        "S_position": Sp,
        "T_position": Lpu / D,
        "KS_position": kp * Sp,
    }


def _mag(sys: Any, w: np.ndarray) -> np.ndarray:
    if isinstance(sys, (int, float)):
        return np.full(w.size, abs(float(sys)))
    return np.abs(np.asarray(control.frequency_response(control.tf(sys), w).complex)).reshape(-1)


def _inv(m: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore"):
        return np.where(m > 0, 1.0 / np.maximum(m, 1e-300), np.inf)


def _path(spec: AutodesignSpec, r: Any) -> dict[str, Any]:
    lim = spec.limits()
    path = r.search.path
    missed = []
    for c in path:
        if c.binding in ("stability", "synthesis"):
            missed.append([c.binding])
            continue
        m = [
            n for n, (v, _w) in c.worst.items() if n in lim and relative_violation(n, v, lim[n]) > 0
        ]
        missed.append(m)
    return {
        "run": np.array([c.index for c in path], int),
        "violation": np.array([c.violation for c in path], float),
        "gamma_v": np.array([c.gamma_v for c in path], float),
        "gamma_p": np.array([c.gamma_p for c in path], float),
        "binding": [c.binding for c in path],
        "missed": missed,
        "worst": [{k: v[0] for k, v in c.worst.items()} for c in path],
    }


def _worst_index(name: str, wc: WorstCase) -> int | None:
    """Row of the worst value of spec ``name`` among the stable plants (``None``: none)."""
    a = getattr(wc, METRIC_OF[name])
    stable = np.asarray(wc.stable, bool)
    if a is None or not stable.any():
        return None
    v = np.asarray(a, float)
    if name in MIN_SPECS:
        return int(np.argmin(np.where(stable & ~np.isnan(v), v, np.inf)))
    return int(np.argmax(np.where(stable & ~np.isnan(v), v, -np.inf)))


def _nominal_set(spec: AutodesignSpec) -> PlantSet:
    return PlantSet((spec.params,), np.array([spec.kt]), (f"nominal Jl={spec.params.Jl:.6g}",))


def _subset(ps: PlantSet, idx: list[int]) -> PlantSet:
    return PlantSet(tuple(ps.params[i] for i in idx), ps.kt[idx], tuple(ps.labels[i] for i in idx))


def _loops(spec: AutodesignSpec, d: Any, checked: PlantSet, stable: np.ndarray) -> tuple:
    """The |S|, |T|, |KS| panels and the Nichols curves of both loops."""
    w = FIGURE_OMEGA
    Kv, Kp = d.velocity.controller.to_ss(), d.position.controller.to_ss()
    blocks = d.config.blocks
    good = [i for i in range(len(checked)) if stable[i]]
    allr = loop_responses(_subset(checked, good), Kv, Kp, blocks, w)
    nom = loop_responses(_nominal_set(spec), Kv, Kp, blocks, w)
    loops, nichols = {}, {}
    stride = max(1, math.ceil(len(good) / NICHOLS_FAMILY))
    ov_v = 0.05  # the velocity loop's overshoot target of the search (search.synthesize)
    for name, ld, ls, ov in (
        ("velocity", d.velocity, d.config.velocity, ov_v),
        ("position", d.position, d.config.position, spec.overshoot_max or 0.01),
    ):
        S = np.abs(allr[f"S_{name}"])
        j = int(np.argmax(S.max(axis=1)))
        worst = checked.labels[good[j]]
        curves = {}
        for key in ("S", "T", "KS"):
            a = np.abs(allr[f"{key}_{name}"])
            curves[key] = {
                "nominal": np.abs(nom[f"{key}_{name}"][0]),
                f"worst ||S||inf: {worst}": a[j],
                f"envelope of {len(good)} plants": a.max(axis=0),
            }
        g = float(ld.synthesis.gamma)
        bounds: dict[str, dict[str, np.ndarray]] = {"S": {}, "T": {}, "KS": {}}
        for key, W, wname in (("S", ls.W1, "W1"), ("T", ls.W2, "W2"), ("KS", ls.W3, "W3")):
            if W is None:
                continue
            b = _inv(_mag(W, w))
            bounds[key][f"|{wname}|^-1"] = b
            bounds[key][f"gamma |{wname}|^-1 (gamma = {g:.4g})"] = g * b
        loops[name] = {
            "curves": curves,
            "bounds": bounds,
            "worst": worst,
            "peaks": {
                "nominal": float(np.abs(nom[f"S_{name}"][0]).max()),
                worst: float(S[j].max()),
            },
            "gamma": g,
        }
        L = allr["Lv" if name == "velocity" else "Lp"]
        Ln = nom["Lv" if name == "velocity" else "Lp"][0]
        fam = L[::stride]
        Tp0, Sp0 = loci_peaks(ov)
        loci = {}
        if Tp0 is not None and Sp0 is not None:
            loci[f"|T| = {20 * math.log10(Tp0):.2f} dB"] = t_locus_curve(Tp0)
            loci[f"|S| = {20 * math.log10(Sp0):.2f} dB"] = s_locus_curve(Sp0)
        nichols[name] = {
            "family": (unwrapped_phase(fam), 20.0 * np.log10(np.abs(fam))),
            "family_label": f"{fam.shape[0]} of the {len(good)} checked plants",
            "curves": {
                "nominal": (unwrapped_phase(Ln), 20.0 * np.log10(np.abs(Ln))),
                f"worst: {worst}": (unwrapped_phase(L[j]), 20.0 * np.log10(np.abs(L[j]))),
            },
            "loci": loci,
        }
    return loops, nichols


def _steps(spec: AutodesignSpec, d: Any, checked: PlantSet, wc: WorstCase) -> dict[str, Any]:
    """The rated step, saturated, at the worst overshoot / rise time / torque plants."""
    from ..simulate.loop import NestedControllers
    from ..simulate.nested import SimulationSettings, simulate_nested

    picks: dict[int, list[str]] = {}
    for name in ("overshoot", "rise_time", "peak_torque"):
        i = _worst_index(name, wc)
        if i is not None:
            picks.setdefault(i, []).append(name.replace("_", " "))
    st = SimulationSettings(
        amplitude=spec.step_amplitude, duration=STEP_DURATION, torque_limit=spec.torque_limit
    )
    out: dict[str, Any] = {}
    for i, why in picks.items():
        c = NestedControllers(
            params=checked.params[i],
            blocks=LoopBlocks(Kt=float(checked.kt[i]), Gs=d.config.blocks.Gs,
                              Kd=d.config.blocks.Kd, Gr=d.config.blocks.Gr),
            velocity=d.velocity.controller.to_ss(),
            position=d.position.controller.to_ss(),
            name=spec.name,
        )  # fmt: skip
        try:
            res = simulate_nested(c, st)
        except FlexjointError as exc:  # an unstable loop: reported, not drawn
            out[f"worst {', '.join(why)}: {checked.labels[i]}"] = {"error": str(exc)}
            continue
        m = res.motor_metrics
        out[f"worst {', '.join(why)}: {checked.labels[i]}"] = {
            "t": res.t,
            "qm": res.qm / spec.step_amplitude,
            "link": res.q * res.gear_ratio / spec.step_amplitude,
            "torque": res.torque,
            "torque_command": res.torque_command,
            "overshoot": None if m is None else m.overshoot,
            "rise_time": None if m is None else m.rise_time,
            "max_abs_torque": res.max_abs_torque,
            "max_abs_torque_command": res.max_abs_torque_command,
            "time_in_saturation": res.time_in_saturation,
        }
    return out


def _load(spec: AutodesignSpec, d: Any, checked: PlantSet, wc: WorstCase) -> dict[str, Any]:
    """Motor-angle error after a 1 N m load step at the worst recovery / peak plants."""
    idx: dict[int, list[str]] = {}
    for name in ("load_recovery", "load_peak_motor"):
        i = _worst_index(name, wc)
        if i is not None:
            idx.setdefault(i, []).append(name.replace("_", " "))
    if not idx:
        return {}
    rows = sorted(idx)
    ps = _join(_subset(checked, rows), _nominal_set(spec))
    Kv, Kp = d.velocity.controller.to_ss(), d.position.controller.to_ss()
    sim = load_step_errors(ps, Kv, Kp, d.config.blocks, LOAD_WINDOW)
    if sim is None:
        return {}
    t, e, peak, rec = sim
    end = max(LOAD_WINDOW, 1.5 * float(np.nanmax(np.where(np.isfinite(rec), rec, 0.0))))
    keep = t <= end
    labels = [f"worst {', '.join(idx[i])}: {checked.labels[i]}" for i in rows] + [ps.labels[-1]]
    return {
        lab: {"t": t[keep], "error": e[k, keep], "peak": float(peak[k]), "recovery": float(rec[k])}
        for k, lab in enumerate(labels)
    }


def _join(a: PlantSet, b: PlantSet) -> PlantSet:
    return PlantSet(a.params + b.params, np.concatenate([a.kt, b.kt]), a.labels + b.labels)


def _margins(spec: AutodesignSpec, checked: PlantSet, wc: WorstCase) -> dict[str, Any]:
    group = []
    for lab in checked.labels:
        if lab.startswith("search:"):
            group.append("worst-case search")
        elif " " in lab:
            group.append("box corners")
        else:
            group.append("nominal box")
    out: dict[str, Any] = {
        "Jl": np.array([p.Jl for p in checked.params], float),
        "group": group,
        "limits": {},
    }
    lim = spec.limits()
    for key, metric in (
        ("velocity_phase_margin", "velocity_pm"),
        ("velocity_gain_margin", "velocity_gm_db"),
        ("position_phase_margin", "position_pm"),
        ("position_gain_margin", "position_gm_db"),
    ):
        a = getattr(wc, metric)
        out[key] = None if a is None else np.asarray(a, float)
        if key in lim:
            out["limits"][key] = lim[key]
    return out


def report_data(spec: AutodesignSpec, r: Any) -> ReportData:
    """The report's curves for an :class:`~flexjoint.autodesign.job.AutodesignResult`
    (module docstring); the closest result's when the specs are not met.

    Parameters
    ----------
    spec : AutodesignSpec
        The problem.
    r : AutodesignResult
        The result (its design, its checked plants and their metrics).

    Returns
    -------
    ReportData
        Only the path when no design was synthesised.

    Examples
    --------
    >>> r = None  # needs a design; see tests/test_autodesign_report_data.py
    """
    path = _path(spec, r)
    d, wc = r.design, r.check
    checked = r.checked
    if d is None or wc is None or checked is None or len(checked) != len(wc.labels):
        return ReportData(path=path, omega=FIGURE_OMEGA, torque_limit=spec.torque_limit)
    stable = np.asarray(wc.stable, bool)
    loops, nichols = ({}, {}) if not stable.any() else _loops(spec, d, checked, stable)
    return ReportData(
        path=path,
        omega=FIGURE_OMEGA,
        loops=loops,
        nichols=nichols,
        steps=_steps(spec, d, checked, wc) if stable.any() else {},
        load=_load(spec, d, checked, wc) if stable.any() else {},
        margins=_margins(spec, checked, wc),
        torque_limit=spec.torque_limit,
    )
