"""The shipped code cites only what ships: the study's equation numbers and the
pages under ``docs/``.

Anchor convention (``docs/method.md``, first section): a citable section carries
an explicit ``<a id="name"></a>`` and code cites it as ``docs/<page>.md#name``;
the GitHub-style slug of a heading is accepted as well.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
#: the package itself (build metadata such as flexjoint.egg-info is generated, not source)
PKG = SRC / "flexjoint"
DOCS = ROOT / "docs"

#: References to material that does not ship: the team's working documents and
#: their directory. ``\b`` keeps identifiers such as ``SPECS``, ``_SPECS`` or
#: ``OVERSHOOT_SPEC`` out (``_`` is a word character).
INTERNAL = re.compile(r"\bSPEC\b|BENCHMARK\.md|shared/")
#: Absolute paths of a development machine.
MACHINE_PATH = re.compile(r"/(?:work|root|tmp|home)/")
#: A citation of a docs page with an anchor.
CITATION = re.compile(r"docs/([A-Za-z0-9_.-]+\.md)#([A-Za-z0-9_.\-]+)")
EXPLICIT_ANCHOR = re.compile(r"""<a\s+(?:id|name)=["']([^"']+)["']\s*>""")
HEADING = re.compile(r"^#{1,6}\s+(.*?)\s*#*\s*$", re.MULTILINE)


def _source_files() -> list[Path]:
    return sorted(p for p in PKG.rglob("*") if p.is_file() and "__pycache__" not in p.parts)


def _slug(heading: str) -> str:
    """GitHub's heading slug: lower case, punctuation dropped, blanks to ``-``."""
    text = re.sub(r"`|\*|_(?=\w)|(?<=\w)_", "", heading.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    """Explicit anchors and heading slugs of a markdown page."""
    text = page.read_text(encoding="utf-8")
    return set(EXPLICIT_ANCHOR.findall(text)) | {_slug(h) for h in HEADING.findall(text)}


def test_anchor_helpers() -> None:
    # reference: the convention stated in docs/method.md and GitHub's slug rule
    assert _slug("7. Time-domain metrics") == "7-time-domain-metrics"
    assert "4.3-real-pole" in anchors(DOCS / "inconsistencies.md")
    assert "metrics" in anchors(DOCS / "method.md")


def test_source_files_found() -> None:
    files = _source_files()
    assert any(p.suffix == ".py" for p in files) and any(p.suffix == ".toml" for p in files)


@pytest.mark.parametrize("path", _source_files(), ids=lambda p: str(p.relative_to(SRC)))
def test_no_internal_reference_or_machine_path(path: Path) -> None:
    text = path.read_text(encoding="utf-8", errors="replace")
    bad = [
        f"{i}: {line.strip()}"
        for i, line in enumerate(text.splitlines(), 1)
        if INTERNAL.search(line) or MACHINE_PATH.search(line)
    ]
    assert not bad, "cite the study's equations or a docs/ page instead:\n" + "\n".join(bad)


def _citations() -> list[tuple[str, str, str]]:
    out = []
    for path in _source_files():
        text = path.read_text(encoding="utf-8", errors="replace")
        for page, anchor in CITATION.findall(text):
            out.append((str(path.relative_to(SRC)), page, anchor.rstrip(".")))
    return out


def test_code_cites_docs() -> None:
    # the pages this slice wrote are cited from the code
    pages = {page for _, page, _ in _citations()}
    assert {"method.md", "inconsistencies.md", "robot-benchmark.md"} <= pages


def test_every_cited_anchor_exists() -> None:
    known: dict[str, set[str]] = {}
    missing = []
    for where, page, anchor in _citations():
        target = DOCS / page
        if not target.is_file():
            missing.append(f"{where}: docs/{page} does not exist")
            continue
        if page not in known:
            known[page] = anchors(target)
        if anchor not in known[page]:
            missing.append(f"{where}: docs/{page}#{anchor} has no such anchor")
    assert not missing, "\n".join(missing)


def test_every_inconsistency_id_is_an_anchor() -> None:
    # the reproduction cites ``docs/inconsistencies.md#<id>`` for every explained claim
    from flexjoint.study.printed import load_common

    known = anchors(DOCS / "inconsistencies.md")
    incs = load_common().inconsistencies
    assert sorted(i for i in incs if i not in known) == []
    assert all(inc.source == f"docs/inconsistencies.md#{iid}" for iid, inc in incs.items())
