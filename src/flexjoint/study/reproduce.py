"""Machine-checked reproduction of the source study's chapters 2–6.

:func:`reproduce` recomputes, claim by claim, what the study prints — plants
from the physical parameters, spec-derived numbers and weights, H∞ synthesis
re-runs with the study's weights, and the closed loops and step metrics of the
printed controllers — and compares every number with the print
(:mod:`flexjoint.study.claims`). Nothing computed is copied from the print: the
printed numbers enter only as ``thesis`` values (and where a *design choice* of
the study is needed as an input, e.g. the printed controllers whose closed loops
are checked, the note says so).

Every claim gets one of the statuses of :data:`~flexjoint.study.claims.STATUSES`:
``reproduced`` (within the tolerance of :data:`TOLERANCES`), ``explained`` (a
known inconsistency, cited by its id in docs/inconsistencies.md, accounts for
the print), ``differs`` (nothing reproduces the print; its ``cause`` says why
when known, :mod:`.causes`), or ``info`` (the roots of a printed H∞ solver
output, which is not unique; its invariants are the claims, :mod:`.invariants`).

Shared pieces (tolerances, records, claim builders) are in :mod:`.common`;
the chapter work lives in :mod:`.chapter2`, :mod:`.chapter3`,
:mod:`.chapter4`, :mod:`.chapter5`, :mod:`.chapter6`; the HTML report and figures in
:mod:`.report`.

Examples
--------
>>> from flexjoint.study.reproduce import spec_claims
>>> {c.quantity: c.status for c in spec_claims()}["tp0"]
'reproduced'
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import FlexjointError, InputError, with_context
from .claims import Claim, claims_summary, compare, compare_printed
from .common import (  # noqa: F401 - re-exported: the reproduction's public names
    TOLERANCES,
    ChapterOutput,
    SynthesisRecord,
    explain,
    metric_claims,
    printed4,
    reduced_factored,
    structure_note,
    study_constraints,
    tf_claims,
    with_note,
)
from .printed import load_common, printed_claim
from .resynthesis import run_synthesis

__all__ = [
    "CHAPTERS",
    "TOLERANCES",
    "ChapterOutput",
    "Reproduction",
    "SynthesisRecord",
    "explain",
    "metric_claims",
    "printed4",
    "reduced_factored",
    "reproduce",
    "run_synthesis",
    "spec_claims",
    "study_constraints",
    "structure_note",
    "tf_claims",
    "with_note",
]

#: Chapters :func:`reproduce` can recompute.
CHAPTERS = (2, 3, 4, 5, 6)


# --------------------------------------------------------------------------- records


@dataclass
class Reproduction:
    """Result of :func:`reproduce`.

    Attributes
    ----------
    claims : list of Claim
    summary : dict
        Counts per status and ``total`` (:func:`~flexjoint.study.claims.claims_summary`).
    paths : dict of str to Path
        ``claims_json`` and ``report_html``.
    figures : list of str
        Captions of the figures in the report.
    syntheses : list of SynthesisRecord
    timings : dict of str to float
        Seconds per stage.
    """

    claims: list[Claim]
    summary: dict[str, int]
    paths: dict[str, Path]
    figures: list[str]
    syntheses: list[SynthesisRecord]
    timings: dict[str, float]


# --------------------------------------------------------------------------- helpers


def spec_claims() -> list[Claim]:
    """ζ, Tp0, Sp0 (and dB), ωn1, ωc1, ωn2, ωc2 (docs/method.md#specs) to the printed digits.

    Also the ωc1 the study's printed (typo) formula ``sqrt(1 − 4ζ⁴)`` would
    give, as an ``explained`` claim (``wc-formula-typo``).

    Returns
    -------
    list of Claim

    Examples
    --------
    >>> claims = spec_claims()
    >>> claims[0].quantity, claims[0].status
    ('zeta', 'reproduced')
    >>> [c.quantity for c in claims if c.status == "explained"]
    ['omega_c1_printed_formula']
    """
    c = study_constraints()
    values = {
        "zeta": c.zeta,
        "tp0": c.Tp0,
        "tp0_db": c.Tp0_dB,
        "sp0": c.Sp0,
        "sp0_db": c.Sp0_dB,
        "omega_n1": c.omega_n1,
        "omega_c1": c.omega_c1,
        "omega_n2": c.omega_n2,
        "omega_c2": c.omega_c2,
    }
    out = []
    for pc in load_common().claims:
        if pc.quantity in values:
            cl = compare_printed(pc, values[pc.quantity])
            out.append(
                with_note([cl], "from the specs of common.toml via flexjoint.shaping.specs")[0]
            )
    z = c.zeta
    typo = c.omega_n1 * math.sqrt(max(math.sqrt(1.0 - 4.0 * z**4) - 2.0 * z * z, 0.0))
    pc = printed_claim("§3", "omega_c1")
    typo_claim = compare(pc.eq, "omega_c1_printed_formula", pc.value, typo, pc.unit, pc.rtol)
    out += explain(
        with_note([typo_claim], "ωc1 from the formula as printed, sqrt(1 − 4ζ⁴)"),
        "wc-formula-typo",
        "only sqrt(1 + 4ζ⁴) gives the printed 1.79",
    )
    return out


# --------------------------------------------------------------------------- orchestration


def _check_chapters(chapters: Any) -> tuple[int, ...]:
    try:
        ch = tuple(int(c) for c in chapters)
    except (TypeError, ValueError):
        raise InputError(
            "chapters", f"must be a sequence of chapter numbers, got {chapters!r}"
        ) from None
    if not ch or any(c not in CHAPTERS for c in ch) or len(set(ch)) != len(ch):
        raise InputError("chapters", f"must be a non-empty subset of {CHAPTERS}, got {chapters!r}")
    return tuple(sorted(ch))


def reproduce(
    out_dir: str | Path,
    *,
    chapters: Sequence[int] = CHAPTERS,
    progress: Callable[[str], None] | None = None,
) -> Reproduction:
    """Recompute the study's chapters 2–6 claim by claim; write ``claims.json`` and ``report.html``.

    Parameters
    ----------
    out_dir : path-like
        Output directory (created if missing).
    chapters : sequence of int
        Subset of ``(2, 3, 4, 5, 6)`` (default: all). The spec-derived numbers are always included.
    progress : callable(str), optional
        Called with a short message at each stage.

    Returns
    -------
    Reproduction

    Notes
    -----
    Both files are written atomically, and only after every claim and figure
    has been computed: a failure midway leaves no partial ``claims.json`` or
    ``report.html``.

    Examples
    --------
    >>> import tempfile
    >>> r = reproduce(tempfile.mkdtemp(), chapters=(2,))  # doctest: +SKIP
    >>> r.summary["total"] > 0  # doctest: +SKIP
    True
    """
    ch = _check_chapters(chapters)
    if progress is not None and not callable(progress):
        raise InputError("progress", "must be a callable taking a string, or None")
    say = progress or (lambda _msg: None)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError("out_dir", f"{str(out)!r} exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)

    from . import chapter2, chapter3, chapter4, chapter5, chapter6
    from .report import write_outputs

    runners = {
        2: chapter2.chapter2,
        3: chapter3.chapter3,
        4: chapter4.chapter4,
        5: chapter5.chapter5,
        6: chapter6.chapter6,
    }
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    say("spec-derived numbers (docs/method.md#specs)")
    claims = spec_claims()
    timings["specs"] = time.perf_counter() - t0
    outputs: dict[int, ChapterOutput] = {}
    for n in ch:
        t1 = time.perf_counter()
        say(f"chapter {n}")
        try:
            outputs[n] = runners[n]()
        except FlexjointError as exc:
            raise with_context(exc, f"reproduction of chapter {n} failed") from exc
        claims += outputs[n].claims
        timings[f"chapter{n}"] = time.perf_counter() - t1
    syntheses = [s for o in outputs.values() for s in o.syntheses]
    t1 = time.perf_counter()
    say("report and claims.json")
    paths, figures = write_outputs(out, claims, outputs, syntheses, timings)
    timings["report"] = time.perf_counter() - t1
    timings["total"] = time.perf_counter() - t0
    return Reproduction(
        claims=claims,
        summary=claims_summary(claims),
        paths=paths,
        figures=figures,
        syntheses=syntheses,
        timings=timings,
    )
