"""Post-processing of H∞ controllers (docs/method.md#post-processing, steps 1–4).

The study edits every solver output by hand:

1. :func:`remove_low_frequency_pairs` — drop a pole–zero pair at very low
   frequency;
2. :func:`integrator_from_lowest_pole` — move the lowest real pole to the origin;
3. :func:`replace_fast_pole` — replace a very fast pole by a slower one;
4. :func:`scale` — multiply by a gain ``Kc`` to move the crossover.

:func:`simplify_controller` applies a chosen list of these steps and re-checks
after each one that the loop with the plant stays internally stable (closed loop
formed in state space from the plant and a cascade realisation of the controller).

Controllers are handled as :class:`flexjoint.lti.Zpk` — gain, zeros, poles —
so that no polynomial with roots from 1e-7 to 1e4 is ever formed. The gain is
the "root-locus" gain (ratio of leading coefficients), as the study prints it.
Every step works on, and returns, the canonical form (:meth:`Zpk.canonical`:
roots sorted by modulus, near-real roots made real).

Gain conventions (they reproduce the study's printed numbers):

* steps 1 and 2 keep the root-locus gain: a factor ``(s + z)/(s + p)`` with
  ``z, p ≪ ω`` is ≈ 1 at ``ω``, and ``1/(s + p) ≈ 1/s`` for ``ω ≫ p``, so the
  response at mid and high frequencies is unchanged (the DC gain changes);
* step 3 multiplies the gain by ``p_new / p_old`` so that ``k/(s + p)`` keeps
  its value ``k/p`` for ``ω ≪ p_new``: the response below the new pole — the
  crossover region — is unchanged, only the roll-off starts earlier
  ((4.10) → (4.13): ``1324.6 · 800/9474 · 1.2 = 134.22``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np
import scipy.linalg as la

from ..errors import InputError, VerificationError, check_positive
from ..lti import Zpk, is_stable, ssbal

__all__ = [
    "SimplifyResult",
    "SimplifyStep",
    "cancel_coincident_pairs",
    "integrator_from_lowest_pole",
    "remove_low_frequency_pairs",
    "replace_fast_pole",
    "scale",
    "simplify_controller",
]


def _controller(K: Zpk | control.LTI) -> Zpk:
    """The controller in canonical form (:meth:`flexjoint.lti.Zpk.canonical`:
    roots snapped and sorted by modulus), proper."""
    if not isinstance(K, (Zpk, control.LTI)):
        raise InputError("K", f"must be a Zpk or a python-control LTI, got {type(K).__name__}")
    Kz = Zpk.from_lti(K).canonical()
    if Kz.relative_degree < 0:
        raise InputError("K", "controller is improper (more zeros than poles)")
    return Kz


def _make(gain: float, zeros: Sequence[complex], poles: Sequence[complex]) -> Zpk:
    return Zpk(gain, zeros, poles).canonical()


# --------------------------------------------------------------------------- steps
def remove_low_frequency_pairs(
    K: Zpk | control.LTI, omega_max: float, rtol: float | None = None
) -> Zpk:
    """Drop real pole–zero pairs below ``omega_max`` (step 1).

    Real zeros and real, non-zero poles with modulus below ``omega_max`` are
    paired greedily by distance in log frequency; each pair is removed. With
    ``rtol`` given a pair is removed only if ``|z − p| <= rtol · max(|z|, |p|)``
    (a near cancellation); with ``rtol=None`` any two such roots pair up — the
    study removes the pair zero 0.0004242 / pole 1.318e-7 of (2.34), which are
    both far below the bandwidth but not close to each other. The root-locus
    gain is kept (response above ``omega_max`` unchanged, see module notes).

    Parameters
    ----------
    K : Zpk or control.LTI
        Proper SISO controller.
    omega_max : float
        Frequency (rad/s, > 0) below which real roots are candidates.
    rtol : float, optional
        Relative closeness a pair must have to be removed; ``None`` (default)
        pairs any two low-frequency roots.

    Returns
    -------
    Zpk
        The controller without the removed pairs, same gain.

    Examples
    --------
    >>> K = Zpk(3.0, (-1e-4, -5.0), (-1e-6, -50.0, -100.0))
    >>> remove_low_frequency_pairs(K, 1e-2).describe()
    '3 (s+5) / ((s+50) (s+100))'
    """
    K = _controller(K)
    wmax = check_positive("omega_max", omega_max)
    if rtol is not None:
        rtol = check_positive("rtol", rtol)
    zs = [z for z in K.zeros if z.imag == 0 and 0 < abs(z) < wmax]
    ps = [p for p in K.poles if p.imag == 0 and 0 < abs(p) < wmax]
    cands = sorted(
        ((abs(np.log(abs(z) / abs(p))), i, j) for i, z in enumerate(zs) for j, p in enumerate(ps)),
    )
    used_z, used_p = set(), set()
    for _, i, j in cands:
        if i in used_z or j in used_p:
            continue
        z, p = zs[i], ps[j]
        if rtol is not None and abs(z - p) > rtol * max(abs(z), abs(p)):
            continue
        used_z.add(i)
        used_p.add(j)
    drop_z = [zs[i] for i in used_z]
    drop_p = [ps[j] for j in used_p]
    return _make(K.gain, _without(K.zeros, drop_z), _without(K.poles, drop_p))


def cancel_coincident_pairs(K: Zpk | control.LTI, rtol: float = 1e-5) -> Zpk:
    """Cancel pole–zero pairs that coincide to ``rtol`` (relative), at any
    frequency, real or complex: an exact cancellation left by the solver (for
    example the plant's resonant zeros, inverted by the controller and then
    re-introduced by the next loop). The root-locus gain is kept, so the
    frequency response is unchanged to ``rtol``.

    Parameters
    ----------
    K : Zpk or control.LTI
        Proper SISO controller.
    rtol : float, default 1e-5
        Relative distance ``|z − p| / max(|z|, |p|)`` below which a zero and a
        pole cancel.

    Returns
    -------
    Zpk
        The controller without the cancelled pairs, same gain.

    Examples
    --------
    >>> cancel_coincident_pairs(Zpk(2.0, (-3.0, -10.0), (-3.0000001, -1.0))).describe()
    '2 (s+10) / ((s+1))'
    """
    K = _controller(K)
    tol = check_positive("rtol", rtol)
    zeros, poles = list(K.zeros), list(K.poles)
    for z in list(zeros):
        match = [p for p in poles if abs(p - z) <= tol * max(abs(z), abs(p), 1e-300)]
        if match:
            best = min(match, key=lambda p: abs(p - z))
            poles.remove(best)
            zeros.remove(z)
    return _make(K.gain, zeros, poles)


def _without(roots: np.ndarray, drop: list[complex]) -> tuple[complex, ...]:
    out = list(roots)
    for d in drop:
        out.remove(d)
    return tuple(out)


def integrator_from_lowest_pole(K: Zpk | control.LTI) -> Zpk:
    """Move the lowest (smallest-modulus) pole to the origin (step 2).

    The root-locus gain is kept (``1/(s + p) ≈ 1/s`` above ``p``). A controller
    that already has a pole at the origin is returned unchanged.

    Parameters
    ----------
    K : Zpk or control.LTI
        Proper SISO controller whose smallest-modulus pole is real and stable.

    Returns
    -------
    Zpk
        The controller with that pole moved to ``s = 0``.

    Raises
    ------
    InputError
        If the lowest pole is complex or unstable, or there are no poles.

    Examples
    --------
    >>> integrator_from_lowest_pole(Zpk(2.0, (-1.0,), (-2.9e-4, -10.0))).describe()
    '2 (s+1) / (s (s+10))'
    """
    K = _controller(K)
    if K.poles.size == 0:
        raise InputError("K", "has no poles; cannot create an integrator")
    if any(p == 0 for p in K.poles):
        return K
    p = K.poles[0]  # sorted by modulus
    if p.imag != 0:
        raise InputError("K", f"the lowest pole {p:.4g} is complex; cannot move it to the origin")
    if p.real > 0:
        raise InputError("K", f"the lowest pole {p.real:.4g} is unstable")
    return _make(K.gain, K.zeros, (0j,) + _without(K.poles, [p]))


def replace_fast_pole(K: Zpk | control.LTI, old: float, new: float, *, rtol: float = 1e-3) -> Zpk:
    """Replace the real pole at ``-old`` by one at ``-new`` (step 3).

    ``old`` and ``new`` are pole magnitudes (rad/s); ``old`` is matched to the
    nearest real pole within ``rtol`` (printed values are rounded). The gain is
    multiplied by ``new / |p_old|`` (``|p_old|`` the matched pole), so the
    controller response for ``ω ≪ new`` is unchanged.

    Parameters
    ----------
    K : Zpk or control.LTI
        Proper SISO controller.
    old : float
        Magnitude (rad/s) of the real stable pole to replace (sign ignored).
    new : float
        Magnitude (rad/s, > 0) of the replacement pole ``-new``.
    rtol : float, default 1e-3
        Relative tolerance for matching ``old`` to a pole of ``K``.

    Returns
    -------
    Zpk
        The controller with the pole moved and the gain rescaled.

    Raises
    ------
    InputError
        No stable real pole within ``rtol`` of ``-old``.

    Examples
    --------
    >>> K = replace_fast_pole(Zpk(1324.6, (-0.8279,), (-9474.0, 0.0)), 9474, 800)
    >>> round(K.gain, 2), K.poles.tolist()
    (111.85, [0j, (-800+0j)])
    """
    K = _controller(K)
    o = abs(float(old))
    n = check_positive("new", abs(float(new)))
    check_positive("old", o)
    real = [p for p in K.poles if p.imag == 0 and p.real < 0]
    if not real:
        raise InputError("old", "the controller has no stable real pole to replace")
    best = min(real, key=lambda p: abs(abs(p) - o))
    if abs(abs(best) - o) > rtol * o:
        raise InputError(
            "old",
            f"no real pole within rtol={rtol:g} of -{o:g}; real poles: "
            + ", ".join(f"{p.real:.6g}" for p in real),
        )
    return _make(K.gain * n / abs(best), K.zeros, _without(K.poles, [best]) + (complex(-n),))


def scale(K: Zpk | control.LTI, Kc: float) -> Zpk:
    """Multiply the controller by ``Kc > 0`` (step 4).

    Parameters
    ----------
    K : Zpk or control.LTI
        Proper SISO controller.
    Kc : float
        Gain factor (dimensionless, > 0).

    Returns
    -------
    Zpk
        ``Kc · K``.

    Examples
    --------
    >>> scale(Zpk(111.85, (), (-800.0,)), 1.2).gain
    134.22
    """
    K = _controller(K)
    return _make(K.gain * check_positive("Kc", Kc), K.zeros, K.poles)


_STEPS = {
    "remove_low_frequency_pairs": remove_low_frequency_pairs,
    "cancel_coincident_pairs": cancel_coincident_pairs,
    "integrator_from_lowest_pole": integrator_from_lowest_pole,
    "replace_fast_pole": replace_fast_pole,
    "scale": scale,
}


# --------------------------------------------------------------------------- pipeline
@dataclass(frozen=True)
class SimplifyStep:
    """One recorded step: name, parameters, resulting controller, loop stability."""

    name: str
    params: Mapping[str, Any]
    controller: Zpk
    stable: bool
    note: str


@dataclass(frozen=True)
class SimplifyResult:
    """Outcome of :func:`simplify_controller`; ``steps[0]`` is the input controller."""

    controller: Zpk
    steps: tuple[SimplifyStep, ...] = field(default_factory=tuple)

    @property
    def stable(self) -> bool:
        """The loop with the final controller is internally stable."""
        return self.steps[-1].stable if self.steps else False


def _loop_stable(K: Zpk, G: control.StateSpace) -> tuple[bool, np.ndarray]:
    cl = control.feedback(control.series(K.to_ss(), G), 1)
    ev = la.eigvals(cl.A) if cl.nstates else np.array([])
    return is_stable(cl), ev


def simplify_controller(
    K: Zpk | control.LTI,
    G: control.LTI,
    steps: Sequence[str | tuple[str, Mapping[str, Any]]] = (),
    *,
    on_unstable: str = "raise",
) -> SimplifyResult:
    """Apply post-processing steps in order, re-verifying stability after each.

    Parameters
    ----------
    K : Zpk or control.LTI
        Controller (solver output).
    G : control.LTI
        Plant (a minimal realisation: hidden unstable modes of ``G`` would make
        every loop look unstable).
    steps : sequence
        Step names, or ``(name, kwargs)`` tuples, with names among
        ``remove_low_frequency_pairs``, ``integrator_from_lowest_pole``,
        ``replace_fast_pole``, ``scale``.
    on_unstable : {"raise", "record"}
        What to do when a step destabilises the loop: raise
        :class:`~flexjoint.errors.VerificationError`, or record and continue.

    Examples
    --------
    >>> G = control.tf([1.0], [1.0, 1.0])
    >>> r = simplify_controller(Zpk(5.0, (-1.0,), (-1e-4, -1000.0)), G,
    ...     ["integrator_from_lowest_pole", ("replace_fast_pole", {"old": 1000, "new": 100})])
    >>> [s.name for s in r.steps], r.stable, round(r.controller.gain, 6)
    (['input', 'integrator_from_lowest_pole', 'replace_fast_pole'], True, 0.5)
    """
    if on_unstable not in ("raise", "record"):
        raise InputError("on_unstable", f"must be 'raise' or 'record', got {on_unstable!r}")
    if not isinstance(G, control.LTI) or G.ninputs != 1 or G.noutputs != 1:
        raise InputError("G", "must be a SISO python-control LTI plant")
    Gss = ssbal(control.ss(G))
    Kz = _controller(K)
    ok, ev = _loop_stable(Kz, Gss)
    record = [SimplifyStep("input", {}, Kz, ok, _note(ok, ev, "controller as given"))]
    for item in steps:
        if isinstance(item, str):
            name, params = item, {}
        else:
            try:
                name, params = item
            except (TypeError, ValueError) as exc:
                raise InputError(
                    "steps", f"each step must be a name or (name, kwargs), got {item!r}"
                ) from exc
            params = dict(params)
        if name not in _STEPS:
            raise InputError("steps", f"unknown step {name!r}; allowed: {', '.join(_STEPS)}")
        before = Kz
        Kz = _STEPS[name](Kz, **params)
        ok, ev = _loop_stable(Kz, Gss)
        note = _note(ok, ev, _change(before, Kz))
        record.append(SimplifyStep(name, dict(params), Kz, ok, note))
        if not ok and on_unstable == "raise":
            raise VerificationError(f"step {name!r} destabilises the loop: {note}")
    return SimplifyResult(Kz, tuple(record))


def _change(a: Zpk, b: Zpk) -> str:
    gone_p = [p for p in a.poles if p not in b.poles]
    new_p = [p for p in b.poles if p not in a.poles]
    gone_z = [z for z in a.zeros if z not in b.zeros]
    parts = []
    if gone_z:
        parts.append("removed zeros " + ", ".join(f"{z:.4g}" for z in gone_z))
    if gone_p:
        parts.append("removed poles " + ", ".join(f"{p:.4g}" for p in gone_p))
    if new_p:
        parts.append("added poles " + ", ".join(f"{p:.4g}" for p in new_p))
    if a.gain != b.gain:
        parts.append(f"gain {a.gain:.6g} -> {b.gain:.6g}")
    return "; ".join(parts) or "no change"


def _note(ok: bool, ev: np.ndarray, what: str) -> str:
    if ok:
        slow = float(np.max(ev.real)) if ev.size else float("nan")
        return f"{what}; loop internally stable (slowest closed-loop pole Re = {slow:.4g})"
    bad = ev[ev.real >= -1e-10 * (1.0 + np.abs(ev))]
    return f"{what}; loop UNSTABLE, poles {np.array2string(bad, precision=5)}"
