"""The causes of the differing claims of chapters 2–5, with their evidence.

Every claim of the reproduction that is not ``reproduced`` gets a cause
(:attr:`~flexjoint.study.claims.Claim.cause`): a short sentence with the
evidence. :func:`apply_causes` applies the table :data:`CAUSES` to a chapter's
claims. A rule either *explains* a claim (status ``explained``: the cited
inconsistency of docs/inconsistencies.md accounts for the printed number,
within the tolerance the rule states) or gives a ``differs`` claim its cause
(the cause is known but does not reproduce the printed number, e.g. the
study's claim does not hold). A rule only touches ``differs`` claims without
a cause, so a claim that becomes ``reproduced`` is never relabelled.

The causes of the invariants of printed solver outputs are computed where the
invariants are (:mod:`.invariants`).

Examples
--------
>>> from flexjoint.study.claims import compare
>>> c = compare("5.7", "nested_loop_stable", 1.0, 0.0, "", 0.0)
>>> apply_causes([c])[0].cause.startswith("5.7-unstable-nested-loop")
True
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from dataclasses import dataclass

from ..errors import InputError
from .claims import Claim, with_cause
from .common import explain

__all__ = ["ALT_DEFINITION_RTOL", "CAUSES", "Cause", "apply_causes"]

#: A printed rise time is explained by the 0 → 100 % definition
#: (docs/inconsistencies.md#rise-time-definition) when that value is within 3 %
#: of the print (the study read its rise times off simulated plots).
ALT_DEFINITION_RTOL = 0.03

_RISE_0_100 = re.compile(r"0→100 % rise time ([0-9.eE+-]+) s")


@dataclass(frozen=True)
class Cause:
    """One rule of :data:`CAUSES`.

    Attributes
    ----------
    eq : str
        Equation label of the claims it applies to.
    pattern : str
        Regular expression the whole quantity name must match.
    text : str
        The cause (a sentence with the evidence); ``{thesis}`` and
        ``{computed}`` are replaced by the claim's values.
    iid : str
        Inconsistency id: with ``explains`` the claim becomes ``explained``
        citing it; otherwise the text cites it.
    explains : bool
        Whether the cause accounts for the printed number.
    """

    eq: str
    pattern: str
    text: str
    iid: str = ""
    explains: bool = False

    def matches(self, c: Claim) -> bool:
        """True if the rule applies to ``c``."""
        return c.eq == self.eq and re.fullmatch(self.pattern, c.quantity) is not None


def _doc(iid: str) -> str:
    return f"docs/inconsistencies.md#{iid}"


_NOT_UNIQUE = "solver-output-not-unique"

#: The rules, in the order they are tried.
CAUSES: tuple[Cause, ...] = (
    # (2.32): a controller the study does not print, from a problem whose
    # suboptimal solutions are not unique
    Cause(
        "2.32",
        r"overshoot",
        "the study does not print the controller behind (2.32), and suboptimal H-infinity "
        "controllers of one problem are not unique: the controller this run's solver returned "
        "for the study's PD-weighted WT overshoots {computed:.3g} % against the printed "
        "{thesis:g} %; with the LMI solver failing on this problem the central controller gave "
        "13.05 % (flexjoint 0.1, before the LMI retry of issue 13), so the figure depends on the "
        "solver, not on the plant",
        _NOT_UNIQUE,
    ),
    # (2.38): the rebuilt loop keeps a slow doublet that the printed (2.37) drops
    Cause(
        "2.38",
        r"overshoot(_on_printed_plant)?",
        "the loop rebuilt from the printed (2.36) first reaches its final value at t = 0.49 s "
        "and creeps {computed:.3g} % above it (peak at t = 3.57 s) through a slow pole–zero "
        "doublet; the printed closed loop (2.37), with that doublet cancelled by hand, gives 0 %: "
        "the print is the overshoot of its own reduced loop",
    ),
    # (3.16)/(3.17): rounded printed loops
    Cause(
        "3.17",
        r"overshoot(_on_printed_plant)?",
        "an overshoot of 0.05 % is set by near pole–zero doublets, so the rounding of the printed "
        "controllers moves it: the printed closed loop (3.16) itself gives 0.0476 %, the loops "
        "rebuilt from (3.7), (3.15) give 0.0548–0.0550 %; the printed 0.054 % lies between",
        "printed-rounding",
        True,
    ),
    Cause(
        "3.16",
        r"pole_real_2_on_printed_plant",
        "on the printed plant (3.9) the rounding of two printed transfer functions adds up: "
        "the pole −50.84 comes out at {computed:.4g} (2.1 %, just outside the 2 % attributed to "
        "the rounding of one controller); on the physics plant the same pole is within it "
        "(" + _doc("printed-rounding") + ")",
    ),
    # (4.16): no definition reproduces 0.17 s
    Cause(
        "4.16",
        r"rise_time",
        "the printed 0.17 s matches no definition: 10–90 % on the exact response of the printed "
        "loop gives {computed:.4g} s, on the short horizon that reproduces the printed overshoot "
        "(" + _doc("4.16-short-horizon-overshoot") + ") 0.154 s, 0 → 100 % 0.255 s; the printed "
        "closed loop (4.14) itself gives {computed:.4g} s, so the difference is in the "
        "study's measurement, not in the loop",
    ),
    # (4.22): printed (4.21) on the printed plant, Kt·Gs·Gf counted twice
    Cause(
        "4.22",
        r"overshoot|rise_time",
        "the loop with the printed (4.21) gives {computed:.4g}; with Kt·Gs·Gf = 1.0536 applied "
        "once more in the position loop, as in (4.24), it gives ŝ = 0.520 % and tr = 0.1289 s, the "
        "printed 0.52 % and 0.129 s",
        "4.24-kt-counted-twice",
        True,
    ),
    # (4.24)/(4.25): Kt·Gs·Gf counted twice
    Cause(
        "4.24",
        r"gain|pole_real_3|pole_real_4",
        "with Kt·Gs·Gf = 1.0536 applied once more in the position loop, the closed-loop gain is "
        "the printed 1.6059e9 and the poles −80.04, −42.14 match the printed −80.02, −42.15",
        "4.24-kt-counted-twice",
        True,
    ),
    Cause(
        "4.24",
        r"n_zeros(_kt_twice)?|n_poles(_kt_twice)?",
        "the rebuilt closed loop keeps the zero −0.3299 of (4.23) and the closed-loop pole "
        "−0.331 next to it (0.3 % apart, wider than the 0.2 % within which pairs are cancelled "
        "before comparing), with or without Kt·Gs·Gf counted twice; the print drops that "
        "doublet and has 4 poles and no zero",
    ),
    Cause(
        "4.25",
        r"overshoot(_kt_twice)?",
        "the rebuilt position loop overshoots {computed:.3g} % through the doublet (zero −0.3299 "
        "of (4.23), closed-loop pole −0.331) whose slow tail carries ≈0.3 % of the step; the "
        "print's 4-pole closed loop (4.24) drops it and gives 0 %",
    ),
    Cause(
        "4.25",
        r"rise_time(_kt_twice)?",
        "the rebuilt loop rises in {computed:.4g} s (0.0663 s as built, 0.0618 s with Kt·Gs·Gf "
        "counted twice, " + _doc("4.24-kt-counted-twice") + "); the printed 4-pole closed loop "
        "(4.24) itself gives 0.0625 s: the print is the rise time of its own reduced loop",
    ),
    Cause(
        "Fig. 4.20",
        r"link_settling_time|link_overshoot",
        "the link angle follows the motor angle of the position loop (4.25), which overshoots "
        "0.33 % through the doublet (−0.3299, −0.331) the print's 4-pole loop (4.24) drops, and "
        "settles (5 %) in {computed:.3g}; the figure shows the reduced loop",
    ),
    # chapter 5
    Cause(
        "5.7",
        r"nested_loop_stable(_on_printed_plant)?",
        "with the printed (5.6)/(5.7) the nested loop has closed-loop poles 116.6 ± 206.3j (open "
        "loop phase margin −110.6° at 291 rad/s): Solution II is not internally stable",
        "5.7-unstable-nested-loop",
    ),
    Cause(
        "5.6–5.7",
        r"robust_stability|robust_in_rise_time|rise_time_spread_below_chapter4",
        "no Table 5.1 row or corner gives a stable nested loop with the printed (5.6)/(5.7), so "
        "the robustness claims of Solution II cannot hold",
        "5.7-unstable-nested-loop",
    ),
    Cause(
        "5.7",
        r"zero_cancels_tv_pole_3|pole_cancels_tv_zero_1",
        "the printed (5.7) has exactly the denominator of (5.3), whose roots −0.3536 and −0.2663 "
        "fit the velocity loop of (5.2) (real zero −0.3536), not that of (5.6) (−0.8697, −0.8279)",
        "5.7-denominator-of-5.3",
        True,
    ),
    Cause(
        "5.2",
        r"gain_resynthesis|zero_real_2_resynthesis",
        "the re-synthesis with the weights (5.4) is another solution of a degenerate problem "
        "(γ_opt = 1/Tp0, fixed by W2 at DC; " + _doc(_NOT_UNIQUE) + "): after the study's "
        "post-processing it has the printed structure but gain {computed:.4g} and its own "
        "low-frequency zero",
    ),
    Cause(
        "5.4",
        r"kc",
        "Kc = gain(5.2) / gain of flexjoint's post-processed re-synthesis; that controller is "
        "another solution of a degenerate problem (" + _doc(_NOT_UNIQUE) + "), so the implied Kc "
        "({computed:.4g}) is not the study's",
    ),
)


def _rise_definition(c: Claim) -> Claim | None:
    """Explain a printed rise time by the 0 → 100 % value in the note, if within tolerance."""
    if c.status != "differs" or c.cause or not c.quantity.startswith("rise_time"):
        return None
    m = _RISE_0_100.search(c.note)
    if m is None:
        return None
    alt = float(m.group(1))
    if not (math.isfinite(alt) and abs(alt - c.thesis) <= ALT_DEFINITION_RTOL * abs(c.thesis)):
        return None
    detail = (
        f"the 0 → 100 % rise time is {alt:.4g} s ({100 * abs(alt / c.thesis - 1):.2g} % from the "
        f"print, within {ALT_DEFINITION_RTOL:.0%}); the 10–90 % one is {c.computed:.4g} s"
    )
    return explain([c], "rise-time-definition", detail)[0]


def apply_causes(claims: Iterable[Claim]) -> list[Claim]:
    """Apply :data:`CAUSES` (and the rise-time definition rule) to the differing claims.

    Parameters
    ----------
    claims : iterable of Claim
        A chapter's claims.

    Returns
    -------
    list of Claim
        The claims in the same order; ``differs`` claims without a cause that a
        rule matches are ``explained`` or keep ``differs`` with the rule's cause.

    Examples
    --------
    >>> import dataclasses
    >>> from flexjoint.study.claims import compare
    >>> c = compare("3.10", "rise_time", 0.0597, 0.0291, "s", 0.01)
    >>> alt = "; (another definition: 0→100 % rise time 0.0583 s)"
    >>> c = dataclasses.replace(c, note=c.note + alt)
    >>> apply_causes([c])[0].status
    'explained'
    """
    out = []
    for c in claims:
        if not isinstance(c, Claim):
            raise InputError("claims", f"must contain Claim objects, got {type(c).__name__}")
        if c.status == "differs" and not c.cause:
            alt = _rise_definition(c)
            if alt is not None:
                out.append(alt)
                continue
            for rule in CAUSES:
                if rule.matches(c):
                    text = rule.text.format(thesis=c.thesis, computed=c.computed)
                    if rule.explains:
                        c = explain([c], rule.iid, text)[0]  # noqa: PLW2901
                    else:
                        cite = f"{rule.iid} ({_doc(rule.iid)}): " if rule.iid else ""
                        c = with_cause([c], cite + text)[0]  # noqa: PLW2901
                    break
        out.append(c)
    return out
