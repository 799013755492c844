"""HTML report: written, parsed back with html.parser, contents and escaping checked."""

from __future__ import annotations

import base64
import importlib.resources
import re
from dataclasses import dataclass
from html.parser import HTMLParser

import control
import pytest

from flexjoint.errors import InputError
from flexjoint.plots import bode_plot, save_figure
from flexjoint.plots._common import new_figure
from flexjoint.report import Report
from flexjoint.report import html as report_html

NASTY = "<script>alert(\"x\")</script> & 'quoted' <b>"


class PageParser(HTMLParser):
    """Collects headings, paragraphs, tables (cells with classes), images, ids."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.stack: list[tuple[str, dict]] = []
        self.headings: list[tuple[str, str]] = []
        self.paragraphs: list[str] = []
        self.tables: list[dict] = []
        self.imgs: list[dict] = []
        self.ids: list[str] = []
        self.style = ""
        self.title = ""
        self.svgs = 0
        self.dl: list[str] = []
        self.tags: list[str] = []
        self._buf: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.append(tag)
        if "id" in a:
            self.ids.append(a["id"])
        if tag == "svg":
            self.svgs += 1
        if tag == "img":
            self.imgs.append(a)
        if tag == "table":
            self.tables.append({"class": a.get("class"), "caption": None, "rows": []})
        if tag == "tr" and self.tables:
            self.tables[-1]["rows"].append({"class": a.get("class"), "cells": []})
        if tag in (
            "h1",
            "h2",
            "h3",
            "h4",
            "p",
            "td",
            "th",
            "caption",
            "dt",
            "dd",
            "title",
            "style",
        ):
            self._buf = []
        self.stack.append((tag, a))

    def handle_endtag(self, tag):
        while self.stack:
            t, a = self.stack.pop()
            if t == tag:
                break
        else:
            return
        if self._buf is None:
            return
        text = "".join(self._buf)
        if tag in ("h1", "h2", "h3", "h4"):
            self.headings.append((tag, text))
        elif tag == "p":
            self.paragraphs.append(text)
        elif tag in ("td", "th"):
            self.tables[-1]["rows"][-1]["cells"].append((text, a.get("class")))
        elif tag == "caption":
            self.tables[-1]["caption"] = text
        elif tag in ("dt", "dd"):
            self.dl.append(text)
        elif tag == "title":
            self.title = text
        elif tag == "style":
            self.style = text
        else:
            return
        self._buf = None

    def handle_data(self, data):
        if self._buf is not None:
            self._buf.append(data)


def _parse(path):
    p = PageParser()
    p.feed(path.read_text(encoding="utf-8"))
    p.close()
    return p


def _texts(row):
    return [c[0] for c in row["cells"]]


def test_report_text_is_escaped_and_round_trips(tmp_path):
    r = Report(NASTY)
    r.add_heading(NASTY, level=3).add_paragraph(NASTY + "\n\nsecond paragraph")
    page = r.write(tmp_path / "report.html")
    raw = page.read_text(encoding="utf-8")
    assert "<script>" not in raw and "<b>" not in raw
    p = _parse(page)
    assert p.title == NASTY
    assert p.headings[:2] == [("h1", NASTY), ("h3", NASTY)]
    assert p.paragraphs == [NASTY, "second paragraph"]
    assert "script" not in p.tags


def test_report_inlines_package_stylesheet(tmp_path):
    p = _parse(Report("t").write(tmp_path / "r.html"))
    css = importlib.resources.files("flexjoint.report").joinpath("style.css").read_text("utf-8")
    assert p.style.strip() == css.strip()
    assert "status-differs" in css


def test_add_table_from_dicts_header_union_missing_and_numbers(tmp_path):
    rows = [
        {"case": "nominal", "gamma": 0.98171234567, "order": 5},
        {"case": "Jl max <x>", "overshoot": 0.0333, "order": 7},
    ]
    r = Report("t").add_table(rows, caption="Synthesis & <results>")
    p = _parse(r.write(tmp_path / "r.html"))
    (tab,) = p.tables
    assert tab["caption"] == "Synthesis & <results>"
    assert _texts(tab["rows"][0]) == ["case", "gamma", "order", "overshoot"]
    assert _texts(tab["rows"][1]) == ["nominal", "0.981712", "5", "—"]  # .6g, missing dash
    assert _texts(tab["rows"][2]) == ["Jl max <x>", "—", "7", "0.0333"]
    classes = [c[1] for c in tab["rows"][1]["cells"]]
    assert classes == [None, "num", "num", None]


def test_add_table_header_and_sequences_and_errors(tmp_path):
    r = Report("t").add_table([[1.5, "a"], [float("nan"), None]], header=["x", "y"])
    p = _parse(r.write(tmp_path / "r.html"))
    assert [_texts(row) for row in p.tables[0]["rows"]] == [["x", "y"], ["1.5", "a"], ["NaN", "—"]]
    with pytest.raises(InputError, match="header: is required"):
        Report("t").add_table([[1, 2]])
    with pytest.raises(InputError, match=r"rows\[1\]: must have 2 cells, got 1"):
        Report("t").add_table([[1, 2], [3]], header=["a", "b"])
    with pytest.raises(InputError, match="rows: must be all dicts or all sequences"):
        Report("t").add_table([{"a": 1}, [1]], header=["a"])
    with pytest.raises(InputError, match="rows: must hold at least one row"):
        Report("t").add_table([])


@dataclass
class _Claim:
    eq: str
    quantity: str
    thesis: float | None
    computed: float | None
    unit: str
    rel_diff: float | None
    status: str
    note: str = ""


def test_claims_table_rows_status_classes_and_summary(tmp_path):
    claims = [
        {
            "eq": "(1.11)",
            "quantity": "Tp0",
            "thesis": 1.0487,
            "computed": 1.04873,
            "unit": "—",
            "rel_diff": 2.9e-5,
            "status": "reproduced",
            "note": "",
        },
        _Claim(
            "(4.3)", "real pole", -0.3794, -0.0666, "rad/s", 0.8245, "explained", "see §12 <fm>"
        ),
        {
            "eq": "(2.38)",
            "quantity": "overshoot",
            "thesis": 0.1,
            "computed": 0.2,
            "status": "differs",
        },
    ]
    r = Report("t").add_claims_table(claims, caption="Claims")
    p = _parse(r.write(tmp_path / "r.html"))
    (tab,) = p.tables
    assert tab["class"] == "claims" and tab["caption"] == "Claims"
    head, *body = tab["rows"]
    assert _texts(head) == [
        "Eq.",
        "Quantity",
        "Thesis (printed)",
        "Computed",
        "Unit",
        "Rel. diff.",
        "Status",
        "Note",
    ]
    assert [row["class"] for row in body] == [
        "status-reproduced",
        "status-explained",
        "status-differs",
    ]
    assert _texts(body[0]) == [
        "(1.11)",
        "Tp0",
        "1.0487",
        "1.04873",
        "—",
        "2.90e-05",
        "reproduced",
        "",
    ]
    assert _texts(body[1])[-1] == "see §12 <fm>"  # escaped in the file, text after parsing
    assert _texts(body[2])[4:6] == ["—", "—"]  # unit and rel_diff missing
    assert [row["cells"][6][1] for row in body] == ["status"] * 3
    assert [row["cells"][3][1] for row in body] == ["computed num"] * 3
    assert p.paragraphs == ["1 reproduced 1 differs 1 explained"]


def test_claims_table_rejects_bad_status_and_missing_quantity():
    with pytest.raises(InputError, match=r"claims\[0\]\.status: must be one of"):
        Report("t").add_claims_table([{"quantity": "x", "status": "ok"}])
    with pytest.raises(InputError, match=r"claims\[0\]\.quantity: is required"):
        Report("t").add_claims_table([{"status": "differs"}])
    with pytest.raises(InputError, match="claims: must hold at least one claim"):
        Report("t").add_claims_table([])


def test_definitions_list(tmp_path):
    defs = {"rise time": "10 % -> 90 % of the final value", "settling <5%>": "band 5 %"}
    p = _parse(Report("t").add_definitions(defs).write(tmp_path / "r.html"))
    assert p.dl == ["rise time", "10 % -> 90 % of the final value", "settling <5%>", "band 5 %"]
    with pytest.raises(InputError, match="definitions"):
        Report("t").add_definitions({})


def _small_figure(label="x"):
    fig, axes = new_figure(figsize=(3.0, 2.0))
    axes[0, 0].plot([0.0, 1.0], [0.0, 1.0], label=label)
    axes[0, 0].legend()
    return fig


def test_figures_embedded_self_contained_with_unique_ids(tmp_path):
    svg_path = save_figure(_small_figure(), tmp_path / "a.svg")
    png_path = save_figure(_small_figure(), tmp_path / "b.png")
    r = Report("figs")
    r.add_figure(bode_plot({"G": control.tf([1.0], [1.0, 1.0])}), caption="Bode <G>")
    r.add_figure(svg_path, caption="from svg")
    r.add_figure(png_path, caption="from png")
    r.add_figure(_small_figure(), caption="same figure again")
    page = r.write(tmp_path / "r.html")
    p = _parse(page)
    assert p.svgs == 3 and len(p.imgs) == 1
    src = p.imgs[0]["src"]
    assert src.startswith("data:image/png;base64,")
    assert base64.b64decode(src.split(",", 1)[1]) == png_path.read_bytes()
    assert len(p.ids) == len(set(p.ids))  # no id clashes between inlined SVGs
    raw = page.read_text(encoding="utf-8")
    assert "<?xml" not in raw and "<!DOCTYPE svg" not in raw
    assert "figcaption" in raw and "Bode &lt;G&gt;" in raw
    # every url(#...) reference points at an id that exists in the page
    refs = set(re.findall(r"url\(#([^)]+)\)", raw)) | set(re.findall(r'href="#([^"]+)"', raw))
    assert refs <= set(p.ids)


def test_add_figure_bad_input(tmp_path):
    bad = tmp_path / "x.pdf"
    bad.write_bytes(b"%PDF")
    with pytest.raises(InputError, match="figure: file suffix must be .svg or .png"):
        Report("t").add_figure(bad)
    with pytest.raises(InputError, match="figure: file not found"):
        Report("t").add_figure(tmp_path / "missing.svg")
    fake = tmp_path / "fake.png"
    fake.write_bytes(b"not a png")
    with pytest.raises(InputError, match="figure: not a PNG file"):
        Report("t").add_figure(fake)
    with pytest.raises(InputError, match="figure: must be a matplotlib Figure or a path"):
        Report("t").add_figure(42)


def test_report_bad_title_level_and_dir(tmp_path):
    with pytest.raises(InputError, match="title"):
        Report("")
    with pytest.raises(InputError, match=r"level: must be an integer in \[2, 4\]"):
        Report("t").add_heading("x", level=1)
    with pytest.raises(InputError, match="path: directory does not exist"):
        Report("t").write(tmp_path / "nope" / "r.html")


def test_write_failure_leaves_no_partial_file(tmp_path, monkeypatch):
    target = tmp_path / "report.html"
    target.write_text("previous report")
    real_fdopen = report_html.os.fdopen

    class Failing:
        def __init__(self, fh):
            self.fh = fh

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.fh.close()
            return False

        def write(self, data):
            self.fh.write(data[: len(data) // 2])  # half the page reaches the disk
            raise OSError("disk full")

    monkeypatch.setattr(report_html.os, "fdopen", lambda fd, mode: Failing(real_fdopen(fd, mode)))
    with pytest.raises(OSError, match="disk full"):
        Report("t").add_paragraph("x" * 10000).write(target)
    assert sorted(f.name for f in tmp_path.iterdir()) == ["report.html"]
    assert target.read_text() == "previous report"


def test_claims_table_accepts_study_claim_objects(tmp_path):
    # interoperability with flexjoint.study.claims (its compare() builds the Claim)
    claims_mod = pytest.importorskip("flexjoint.study.claims")
    c = claims_mod.compare("2.38", "rise_time", 0.132, 0.1318, "s", rtol=1e-2)
    p = _parse(Report("t").add_claims_table([c]).write(tmp_path / "r.html"))
    row = p.tables[0]["rows"][1]
    assert row["class"] == f"status-{c.status}"
    assert _texts(row)[:5] == ["2.38", "rise_time", "0.132", "0.1318", "s"]
    assert _texts(row)[5] == format(c.rel_diff, ".2e")
