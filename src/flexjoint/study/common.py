"""Shared pieces of the reproduction: tolerance policy, records, claim builders, re-synthesis.

Every chapter module (:mod:`.chapter2` ... :mod:`.chapter5`) and the report
(:mod:`.report`) build on these; the driver :mod:`.reproduce` imports the
chapters, so nothing here imports a chapter (no import cycle).

Examples
--------
>>> from flexjoint.study.common import TOLERANCES
>>> TOLERANCES["four_digits_rtol"]
0.0005
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np

from ..analysis.metrics import step_metrics
from ..factored import Factored, factored_from_zpk
from ..lti import Zpk, to_zpk
from ..shaping.specs import Specs, constraints
from .claims import Claim, compare, compare_printed, compare_tf
from .printed import inconsistency, load_common, printed_claim

__all__ = [
    "TOLERANCES",
    "ChapterOutput",
    "SynthesisRecord",
    "explain",
    "metric_claims",
    "printed4",
    "reduced_factored",
    "structure_note",
    "study_constraints",
    "tf_claims",
    "with_note",
]

# --------------------------------------------------------------------------- tolerance policy
# One place for every tolerance of the reproduction (relative unless stated):
#: 4 significant digits: half a unit of the 4th digit relative to a mantissa of 1.
FOUR_DIGITS_RTOL = 5e-4
#: Step metrics (overshoot, rise time) of loops rebuilt from printed, rounded
#: controllers: 1 % (docs/inconsistencies.md#printed-rounding; 1 % also for (2.38)).
METRIC_RTOL = 0.01
#: A printed overshoot of 0 %: reproduced if the computed one is below 0.05 %
#: (absolute, in %), i.e. it would print as 0.0 % at the study's precision.
OVERSHOOT_ATOL_PCT = 0.05
#: Closed loops / open loops rebuilt from printed controllers, root by root.
CLOSED_LOOP_RTOL = 2e-3
#: A closed-loop root that misses CLOSED_LOOP_RTOL but lies within this is
#: attributed to the rounding of the printed controller ("printed-rounding").
ROUNDING_EXPLAINED_RTOL = 2e-2
#: Near pole-zero pairs cancelled before comparing computed loops/controllers
#: with the study's factored forms (which cancel them by hand).
CANCEL_RTOL = 2e-3
#: Synthesis γ against the reference value (docs/method.md#synthesis).
GAMMA_RTOL = 0.01
#: Values read off a figure by the study ("settles in about 0.06 s").
FIGURE_RTOL = 0.25
#: Structure comparison: a controller root "cancels" a plant root within 1 %.
STRUCTURE_RTOL = 0.01
#: A synthesis attempt on a plant with an integrator may move it to −INTEGRATOR_SHIFT
#: (rad/s) when the exact problem fails (stated in the claim note).
INTEGRATOR_SHIFT = 1e-4

TOLERANCES = {
    "four_digits_rtol": FOUR_DIGITS_RTOL,
    "metric_rtol": METRIC_RTOL,
    "overshoot_atol_pct": OVERSHOOT_ATOL_PCT,
    "closed_loop_rtol": CLOSED_LOOP_RTOL,
    "rounding_explained_rtol": ROUNDING_EXPLAINED_RTOL,
    "cancel_rtol": CANCEL_RTOL,
    "gamma_rtol": GAMMA_RTOL,
    "figure_rtol": FIGURE_RTOL,
    "structure_rtol": STRUCTURE_RTOL,
    "integrator_shift": INTEGRATOR_SHIFT,
}

#: γ_opt of the chapter-4 velocity problem (docs/method.md#synthesis, the solvers'
#: cross-check, from prototyping — the study itself prints no γ). A reference, not a result.
REFERENCE_GAMMA_CH4 = 0.95356
REFERENCE_GAMMA_EQ = "4.10"


@dataclass(frozen=True)
class SynthesisRecord:
    """One synthesis re-run: what was solved, with which weights, and the outcome."""

    eq: str
    plant: str
    weights: str
    solver: str
    ok: bool
    gamma_opt: float = math.nan
    gamma: float = math.nan
    order: int = 0
    solve_time: float = math.nan
    attempts: tuple[str, ...] = ()
    structure: str = ""
    controller: control.StateSpace | None = field(default=None, repr=False)
    riccati_gamma_opt: float = math.nan


@dataclass
class ChapterOutput:
    """Claims of one chapter plus named systems for the figures."""

    claims: list[Claim] = field(default_factory=list)
    systems: dict[str, Any] = field(default_factory=dict)
    syntheses: list[SynthesisRecord] = field(default_factory=list)


def with_note(claims: Iterable[Claim], text: str) -> list[Claim]:
    """Append ``text`` to the note of every claim.

    Parameters
    ----------
    claims : iterable of Claim
        The claims to annotate.
    text : str
        Text appended to each note after ``"; "``.

    Returns
    -------
    list of Claim
        New claims (claims are frozen), in the same order.

    Examples
    --------
    >>> c = compare("2.38", "rise_time", 0.132, 0.1321, "s", 0.01)
    >>> with_note([c], "plant: physics")[0].note.endswith("plant: physics")
    True
    """
    return [dataclasses.replace(c, note=f"{c.note}; {text}") for c in claims]


def explain(
    claims: Iterable[Claim],
    iid: str,
    detail: str = "",
    *,
    only: Callable[[Claim], bool] | None = None,
    max_rel_diff: float | None = None,
) -> list[Claim]:
    """Turn ``differs`` into ``explained`` citing inconsistency ``iid`` (docs/inconsistencies.md).

    Only claims for which ``only(claim)`` is true (default: all) and, if
    ``max_rel_diff`` is given, whose difference is at most that, are touched.
    ``iid`` must be a known id of :func:`~flexjoint.study.printed.inconsistency`.

    Parameters
    ----------
    claims : iterable of Claim
        The claims; only those with status ``differs`` can change.
    iid : str
        Known inconsistency id, e.g. ``"4.3-real-pole"``.
    detail : str, optional
        Text appended to the note after the citation (what the cause predicts).
    only : callable, optional
        Predicate selecting the claims to touch (default: all).
    max_rel_diff : float, optional
        Touch only claims whose relative difference is at most this.

    Returns
    -------
    list of Claim
        The claims, the touched ones with status ``explained`` and the citation
        in their note.

    Raises
    ------
    InputError
        ``iid`` is not a known inconsistency.

    Examples
    --------
    >>> c = compare("4.3", "pole_real_1", -0.3794, -0.0666, "rad/s", 5e-4)
    >>> explain([c], "4.3-real-pole")[0].status
    'explained'
    """
    inconsistency(iid)  # validates the id
    out = []
    for c in claims:
        hit = c.status == "differs" and (only is None or only(c))
        if hit and max_rel_diff is not None:
            hit = math.isfinite(c.rel_diff) and c.rel_diff <= max_rel_diff
        if hit:
            cause = f"{iid} (docs/inconsistencies.md#{iid})" + (f": {detail}" if detail else "")
            out.append(
                dataclasses.replace(
                    c, status="explained", note=f"{c.note}; explained: {cause}", cause=cause
                )
            )
        else:
            out.append(c)
    return out


def _near(r: complex, roots: Sequence[complex], rtol: float) -> bool:
    return any(abs(r - q) <= rtol * max(abs(r), 1e-12) for q in roots)


def _cancel(
    z: list[complex], p: list[complex], rtol: float, like: Factored | None = None
) -> tuple[list, list]:
    z = list(z)
    keep = []
    lz = like.zpk.zeros if like is not None else []
    lp = like.zpk.poles if like is not None else []
    for pole in sorted(p, key=abs):
        if z:
            d = np.array([abs(zz - pole) for zz in z])
            i = int(np.argmin(d))
            close = d[i] <= rtol * max(abs(pole), 1e-300) or d[i] <= 1e-12
            printed_keeps = like is not None and _near(z[i], lz, rtol) and _near(pole, lp, rtol)
            if close and not printed_keeps:
                z.pop(i)
                continue
        keep.append(pole)
    return z, keep


def reduced_factored(
    sys: control.LTI, rtol: float = CANCEL_RTOL, like: Factored | None = None
) -> Factored:
    """Factored form of ``sys`` with pole-zero pairs within ``rtol`` (relative) cancelled.

    The study prints loops with near cancellations removed by hand; this is
    the same operation, stated with its tolerance. With ``like`` (the printed
    form), a near pair that the print itself keeps (a doublet such as
    ``(s+0.3756)/(s+0.3758)``) is kept too. Roots come from the state
    space (eigenvalues and invariant zeros), no polynomial is formed.

    Parameters
    ----------
    sys : control.LTI
        SISO system (transfer function or state space).
    rtol : float, default :data:`CANCEL_RTOL`
        Relative distance ``|z − p| / |p|`` below which a zero and a pole cancel.
    like : Factored, optional
        The printed form to keep its own near pairs.

    Returns
    -------
    Factored
        Gain and factors after cancellation; roots within ``1e-7`` (relative) of
        the real axis are made real and poles within ``1e-9`` of the origin are
        put at ``s = 0``.

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> f = reduced_factored(zpk(2.0, [-1.0005, -3.0], [-1.0, -5.0, 0.0]))
    >>> sorted(round(abs(complex(p)), 9) for p in f.zpk.poles), len(f.zpk.zeros)
    ([0.0, 5.0], 1)
    """
    K = to_zpk(control.ss(sys), cancel_rtol=0.0)
    z2, p2 = _cancel(list(K.zeros), list(K.poles), rtol, like)
    z2 = [complex(r.real, 0.0) if abs(r.imag) <= 1e-7 * abs(r) else r for r in z2]
    p2 = [complex(r.real, 0.0) if abs(r.imag) <= 1e-7 * abs(r) else r for r in p2]
    p2 = [0j if abs(r) <= 1e-9 else r for r in p2]
    return factored_from_zpk(Zpk(K.gain, np.array(z2, complex), np.array(p2, complex)))


def _cancelled(roots_a: Sequence[complex], roots_b: Sequence[complex], rtol: float) -> list:
    """Roots of ``a`` that have a partner in ``b`` within ``rtol`` (upper half plane only)."""
    out = []
    for r in roots_a:
        if r.imag < 0:
            continue
        if any(abs(r - q) <= rtol * max(abs(r), 1e-12) for q in roots_b):
            out.append(r)
    return out


def _fmt_roots(roots: Sequence[complex]) -> str:
    parts = []
    for r in roots:
        if abs(r.imag) > 0:
            parts.append(f"pair ωn={abs(r):.4g} ζ={-r.real / abs(r):.3g}")
        else:
            parts.append(f"{r.real:.4g}")
    return "[" + ", ".join(parts) + "]" if parts else "none"


def structure_note(
    computed: Factored, printed: Factored, plant: Factored, rtol: float = STRUCTURE_RTOL
) -> str:
    """Which plant roots a computed and a printed controller cancel, side by side.

    Parameters
    ----------
    computed : Factored
        The computed controller.
    printed : Factored
        The printed controller.
    plant : Factored
        The plant the controllers are designed for.
    rtol : float, default :data:`STRUCTURE_RTOL`
        Relative distance at which a controller root cancels a plant root.

    Returns
    -------
    str
        ``"; "``-joined sentences: the plant poles cancelled by the controllers'
        zeros, the plant zeros cancelled by their poles (computed, printed, same
        or not), and the computed controller's pole count, near-integrators and
        right-half-plane poles.

    Examples
    --------
    >>> from flexjoint.factored import parse_factored
    >>> G = parse_factored("1 (s+2) / ((s+1)(s+3))")
    >>> K = parse_factored("5 (s+1) / (s (s+2))")
    >>> structure_note(K, K, G).split(";")[0]
    'plant poles cancelled by controller zeros: computed [-1], printed [-1] (same)'
    """
    gz, gp = plant.zpk.zeros, plant.zpk.poles
    out = []
    for what, plant_roots, ck, pk in (
        ("plant poles cancelled by controller zeros", gp, computed.zpk.zeros, printed.zpk.zeros),
        ("plant zeros cancelled by controller poles", gz, computed.zpk.poles, printed.zpk.poles),
    ):
        c = _cancelled(plant_roots, ck, rtol)
        p = _cancelled(plant_roots, pk, rtol)
        same = (
            "same" if len(c) == len(p) and len(_cancelled(c, p, rtol)) == len(c) else "not the same"
        )
        out.append(f"{what}: computed {_fmt_roots(c)}, printed {_fmt_roots(p)} ({same})")
    cp = computed.zpk.poles
    slow = [r for r in cp if abs(r) < 1e-3]
    rhp = [r for r in cp if r.real > 1e-9 and abs(r) >= 1e-3]
    out.append(
        f"computed controller: {len(cp)} poles after cancelling pairs within {CANCEL_RTOL:g}, "
        f"{len(slow)} near-integrator pole(s) |p|<1e-3, {len(rhp)} right-half-plane pole(s)"
    )
    return "; ".join(out)


def printed4(pc: Any, value: float, *, atol: float = 0.0) -> Claim:
    """:func:`compare_printed` at the printed digits, but never stricter than
    :data:`FOUR_DIGITS_RTOL` (the study's numbers come from 4–5 digit displays;
    e.g. its ωn = 264.5751 is sqrt of the rounded 7·10⁴).

    Parameters
    ----------
    pc : PrintedClaim
        The printed claim (:func:`~flexjoint.study.printed.printed_claim`).
    value : float
        The computed value, in the claim's unit.
    atol : float, default 0.0
        Absolute tolerance (for printed values at or near 0), in the claim's unit.

    Returns
    -------
    Claim

    Examples
    --------
    >>> printed4(printed_claim("2.20–2.24", "omega_n"), 264.57494).status
    'reproduced'
    """
    return compare_printed(pc, value, rtol=max(pc.rtol, FOUR_DIGITS_RTOL), atol=atol)


def _rise_0_100(T: control.LTI, m: Any) -> float:
    """First time the step response reaches its final value (0→100 % rise time)."""
    from ..analysis.metrics import step_response_exact

    t, y = step_response_exact(T, t_final=m.peak_time)
    tt = np.linspace(0.0, float(t[-1]), 20001)
    yy = np.interp(tt, t, y) / m.final_value
    return float(tt[int(np.argmax(yy >= 1.0))]) if yy.max() >= 1.0 else math.nan


def metric_claims(
    eq: str,
    T: control.LTI,
    suffix: str,
    plant_note: str,
    *,
    quantities: Sequence[str] = ("overshoot", "rise_time"),
    explanation: tuple[str, str] | None = None,
    printed_T: control.LTI | None = None,
) -> tuple[list[Claim], Any]:
    """Overshoot (%) and 10–90 % rise time of ``T`` against the printed claims of ``eq``.

    ``suffix`` tells apart evaluations on different plants (``""`` or
    ``"_on_printed_plant"``). Overshoot against the DC gain, on the exact
    response over 10× the slowest time constant (docs/method.md#metrics). ``explanation`` is
    an ``(iid, detail)`` pair applied to differing claims.

    Parameters
    ----------
    eq : str
        Equation whose printed claims are compared (e.g. ``"2.38"``).
    T : control.LTI
        Closed loop (reference to output) whose unit-step response is measured.
    suffix : str
        Appended to each claim's quantity.
    plant_note : str
        What ``T`` was built from; starts each note.
    quantities : sequence of str, default ("overshoot", "rise_time")
        The printed quantities of ``eq`` to compare (overshoot in %, rise time
        in s).
    explanation : tuple of (str, str), optional
        ``(iid, detail)`` passed to :func:`explain`.
    printed_T : control.LTI, optional
        The printed closed loop; its own overshoot and rise time are added to
        the note.

    Returns
    -------
    tuple of (list of Claim, StepMetrics)
        The claims and the step metrics of ``T``
        (:func:`flexjoint.analysis.metrics.step_metrics`).

    Examples
    --------
    >>> from flexjoint.study.printed import printed_tf
    >>> cl, m = metric_claims("2.38", printed_tf("2.37"), "", "printed closed loop")
    >>> [c.status for c in cl]
    ['reproduced', 'reproduced']
    """
    m = step_metrics(T)
    vals = {"overshoot": 100.0 * m.overshoot, "rise_time": m.rise_time}
    out = []
    for q in quantities:
        pc = printed_claim(eq, q)
        atol = OVERSHOOT_ATOL_PCT if (q == "overshoot" and pc.value == 0.0) else 0.0
        c = compare(eq, f"{q}{suffix}", pc.value, vals[q], pc.unit, METRIC_RTOL, atol=atol)
        out.append(c)
    note = (
        f"{plant_note}; overshoot vs the DC gain, rise time 10–90 %, exact response "
        f"over {m.horizon:.3g} s (docs/method.md#metrics)"
    )
    if m.overshoot > 0 and m.peak_time > 10.0 * m.rise_time:
        note += (
            f"; the peak is at t = {m.peak_time:.3g} s, far after the rise: a slow "
            "pole-zero doublet creeping above the final value"
        )
    elif m.overshoot > 0:
        note += f"; (another definition: 0→100 % rise time {_rise_0_100(T, m):.4g} s)"
    if printed_T is not None:
        mp = step_metrics(printed_T)
        note += (
            f"; the printed closed loop itself gives ŝ = {100 * mp.overshoot:.4g} %, "
            f"tr = {mp.rise_time:.4g} s"
        )
    out = with_note(out, note)
    if explanation is not None:
        out = explain(out, explanation[0], explanation[1])
    return out, m


# --------------------------------------------------------------------------- spec numbers


def study_constraints():
    """Constraints (docs/method.md#specs) from the study's specs as loaded from ``common.toml``.

    Examples
    --------
    >>> round(study_constraints().zeta, 4)
    0.5912
    """
    sp = load_common().specs
    s = Specs(
        overshoot=sp["overshoot_max"].value,
        rise_time=sp["rise_time_max"].value,
        settling_time=sp["settling_time_max"].value,
        settling_band=sp["settling_alpha"].value,
        ramp_error=sp["ramp_error_max"].value,
        Kd=sp["Kd"].value,
        R0=sp["ramp_R0"].value,
    )
    return constraints(s)


def tf_claims(
    eq: str,
    printed: Factored,
    computed: control.LTI | Factored,
    note: str,
    rtol: float | None = None,
) -> list[Claim]:
    """:func:`~flexjoint.study.claims.compare_tf` with pairs cancelled and a note.

    Parameters
    ----------
    eq : str
        Equation of the printed transfer function.
    printed : Factored
        The printed form (:func:`~flexjoint.study.printed.printed_factored`).
    computed : control.LTI or Factored
        The computed system; an LTI is first reduced by
        :func:`reduced_factored` (keeping the near pairs ``printed`` keeps).
    note : str
        What was computed; appended to each claim's note.
    rtol : float, optional
        Tolerance for the gain and the roots; default: the printed digits.

    Returns
    -------
    list of Claim
        The gain, the root counts and every root against the print.

    Examples
    --------
    >>> from flexjoint.study.printed import printed_factored, printed_tf
    >>> cl = tf_claims("4.3", printed_factored("4.3"), printed_tf("4.3"), "printed vs itself")
    >>> cl[0].quantity, {c.status for c in cl}
    ('gain', {'reproduced'})
    """
    comp = computed if isinstance(computed, Factored) else reduced_factored(computed, like=printed)
    return with_note(compare_tf(eq, printed, comp, rtol), note)
