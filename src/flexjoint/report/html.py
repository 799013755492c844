"""A small, dependency-free, self-contained HTML report builder.

Blocks (headings, paragraphs, tables, figures, definition lists and the
claim-by-claim reproduction table) are appended in order and rendered into one
HTML page whose style sheet (``style.css``, package data) is inlined. Figures
are embedded: SVG inline, PNG as a base64 ``data:`` URI, so the written file
needs nothing beside it. Every piece of text is HTML-escaped; only figures
(SVG files produced by matplotlib or by :func:`flexjoint.plots.save_figure`)
are inserted as markup.
"""

from __future__ import annotations

import base64
import html
import importlib.resources
import math
import os
import re
from collections.abc import Iterable, Mapping, Sequence
from numbers import Integral, Real
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..errors import InputError
from ..fileio import atomic_open

__all__ = ["CLAIM_COLUMNS", "CLAIM_STATUSES", "Report", "format_value"]

#: Columns of :meth:`Report.add_claims_table`, in display order.
CLAIM_COLUMNS = ("eq", "quantity", "thesis", "computed", "unit", "rel_diff", "status", "note")
#: Allowed claim statuses (each has its own colour in ``style.css``).
CLAIM_STATUSES = ("reproduced", "differs", "explained")
#: Shown for a missing value (``None``).
MISSING = "—"
#: Default number format of table cells (a :func:`format` spec).
FLOAT_FORMAT = ".6g"
#: Number format of relative differences.
REL_DIFF_FORMAT = ".2e"

_CLAIM_HEADERS = {
    "eq": "Eq.",
    "quantity": "Quantity",
    "thesis": "Thesis (printed)",
    "computed": "Computed",
    "unit": "Unit",
    "rel_diff": "Rel. diff.",
    "status": "Status",
    "note": "Note",
}


def _esc(text: Any) -> str:
    return html.escape(str(text), quote=True)


def _is_number(value: Any) -> bool:
    return isinstance(value, (Real, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_)
    )


def format_value(value: Any, float_format: str = FLOAT_FORMAT) -> str:
    """Plain-text rendering of a table cell (not yet escaped).

    Numbers use ``float_format`` (integers are printed exactly), complex
    numbers as ``a+bj``, sequences comma-separated, ``None`` as an em dash.

    Parameters
    ----------
    value : object
        The cell: ``None``, a bool, an integer, a real or complex number, a
        string or a sequence of these.
    float_format : str
        Format specification for non-integer numbers (default :data:`FLOAT_FORMAT`).

    Returns
    -------
    str

    Examples
    --------
    >>> format_value(1.0536049), format_value(3), format_value(None)
    ('1.0536', '3', '—')
    >>> format_value([-20.25 + 222.69j, -20.25 - 222.69j])
    '-20.25+222.69j, -20.25-222.69j'
    """
    if value is None:
        return MISSING
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, (Integral, np.integer)):
        return str(int(value))
    if _is_number(value):
        x = float(value)
        if math.isnan(x):
            return "NaN"
        if math.isinf(x):
            return "∞" if x > 0 else "−∞"
        return format(x, float_format)
    if isinstance(value, (complex, np.complexfloating)):
        z = complex(value)
        re_s = format(z.real, float_format)
        im_s = format(abs(z.imag), float_format)
        return f"{re_s}{'-' if z.imag < 0 else '+'}{im_s}j"
    if isinstance(value, np.ndarray):
        value = value.ravel().tolist()
    if isinstance(value, (list, tuple)):
        return ", ".join(format_value(v, float_format) for v in value)
    return str(value)


def _cell(value: Any, float_format: str, cls: str | None = None) -> str:
    classes = [c for c in (cls, "num" if _is_number(value) else None) if c]
    attr = f' class="{" ".join(classes)}"' if classes else ""
    return f"<td{attr}>{_esc(format_value(value, float_format))}</td>"


def _caption(caption: str | None) -> str:
    return f"<caption>{_esc(caption)}</caption>" if caption else ""


def _text(field: str, value: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        raise InputError(field, f"must be a non-empty string, got {value!r}")
    return value


_XML_PROLOG = re.compile(r"^\s*(<\?xml[^>]*\?>\s*|<!DOCTYPE[^>]*>\s*|<!--.*?-->\s*)*", re.S)
_SVG_ID = re.compile(r'(\sid=")([^"]+)(")')


def _inline_svg(svg: str, prefix: str) -> str:
    """SVG text ready to inline: no prolog/doctype, ids made unique per figure."""
    svg = _XML_PROLOG.sub("", svg, count=1)
    if not svg.lstrip().startswith("<svg"):
        raise InputError("figure", "SVG content must start with an <svg> element")
    ids = {m[1] for m in _SVG_ID.findall(svg)}
    if not ids:
        return svg

    def ref(m: re.Match[str]) -> str:
        name = m.group(2)
        return f"{m.group(1)}{prefix}{name}{m.group(3)}" if name in ids else m.group(0)

    svg = _SVG_ID.sub(ref, svg)
    svg = re.sub(r"(url\(#)([^)]+)(\))", ref, svg)
    svg = re.sub(r'(href="#)([^"]+)(")', ref, svg)
    return svg


def _atomic_write_text(path: Path, text: str) -> None:
    with atomic_open(path) as fh:
        fh.write(text.encode("utf-8"))


def _claim_get(claim: Any, key: str) -> Any:
    if isinstance(claim, Mapping):
        return claim.get(key)
    return getattr(claim, key, None)


class Report:
    """An HTML report assembled block by block.

    Parameters
    ----------
    title : str
        Page title and top heading.

    Examples
    --------
    >>> r = Report("Velocity loop <v1>")
    >>> _ = r.add_paragraph("Overshoot 3 % < 10 %")
    >>> _ = r.add_table([{"gamma": 0.9817, "order": 5}], caption="Synthesis")
    >>> page = r.to_html()
    >>> "<h1>Velocity loop &lt;v1&gt;</h1>" in page, "<td class=\\"num\\">0.9817</td>" in page
    (True, True)
    """

    def __init__(self, title: str) -> None:
        self.title = _text("title", title)
        self._blocks: list[str] = []
        self._figures = 0

    # -- blocks ---------------------------------------------------------------

    def add_heading(self, text: str, level: int = 2) -> Report:
        """Append a section heading (``level`` 2-4; the title is level 1)."""
        text = _text("text", text)
        if isinstance(level, bool) or not isinstance(level, int) or not 2 <= level <= 4:
            raise InputError("level", f"must be an integer in [2, 4], got {level!r}")
        self._blocks.append(f"<h{level}>{_esc(text)}</h{level}>")
        return self

    def add_paragraph(self, text: str) -> Report:
        """Append a paragraph of plain text (escaped; blank lines split paragraphs)."""
        if not isinstance(text, str):
            raise InputError("text", f"must be a string, got {text!r}")
        for part in re.split(r"\n\s*\n", text.strip()):
            if part:
                self._blocks.append(f"<p>{_esc(part)}</p>")
        return self

    def add_table(
        self,
        rows: Sequence[Mapping[str, Any]] | Sequence[Sequence[Any]],
        caption: str | None = None,
        *,
        header: Sequence[str] | None = None,
        float_format: str = FLOAT_FORMAT,
    ) -> Report:
        """Append a table.

        Parameters
        ----------
        rows : list of dict, or list of sequences
            Dicts: the header is the union of their keys in first-seen order
            (unless ``header`` selects/orders columns); missing cells show an
            em dash. Sequences: ``header`` is required and every row must have
            its length.
        caption : str, optional
        header : sequence of str, optional
        float_format : str
            :func:`format` spec for real numbers (default ``.6g``).
        """
        try:
            format(1.5, float_format)
        except (ValueError, TypeError):
            raise InputError(
                "float_format", f"must be a format spec, got {float_format!r}"
            ) from None
        rows = list(rows)
        if not rows:
            raise InputError("rows", "must hold at least one row")
        if all(isinstance(r, Mapping) for r in rows):
            if header is None:
                cols: list[str] = []
                for r in rows:
                    cols += [str(k) for k in r if str(k) not in cols]
            else:
                cols = [str(h) for h in header]
            body = [[r.get(c) for c in cols] for r in rows]
        elif any(isinstance(r, Mapping) for r in rows):
            raise InputError("rows", "must be all dicts or all sequences, not a mix")
        else:
            if header is None:
                raise InputError("header", "is required when rows are sequences")
            cols = [str(h) for h in header]
            body = []
            for i, r in enumerate(rows):
                if isinstance(r, (str, bytes)) or not isinstance(r, Sequence):
                    raise InputError(f"rows[{i}]", "must be a dict or a sequence of cells")
                if len(r) != len(cols):
                    raise InputError(f"rows[{i}]", f"must have {len(cols)} cells, got {len(r)}")
                body.append(list(r))
        head = "".join(f"<th>{_esc(c)}</th>" for c in cols)
        trs = "\n".join("<tr>" + "".join(_cell(v, float_format) for v in r) + "</tr>" for r in body)
        self._blocks.append(
            f"<table>{_caption(caption)}\n<thead><tr>{head}</tr></thead>\n"
            f"<tbody>\n{trs}\n</tbody></table>"
        )
        return self

    def add_figure(
        self, figure: Any, caption: str | None = None, *, alt: str | None = None
    ) -> Report:
        """Embed a figure: a matplotlib Figure (rendered to SVG), or an ``.svg``
        file (inlined) or ``.png`` file (base64 data URI).

        SVG element ids are prefixed per figure so several inlined figures never
        clash.
        """
        self._figures += 1
        prefix = f"fig{self._figures}-"
        if hasattr(figure, "savefig"):
            from ..plots._common import figure_svg

            body = _inline_svg(figure_svg(figure), prefix)
        elif isinstance(figure, (str, os.PathLike)):
            path = Path(figure)
            if not path.is_file():
                raise InputError("figure", f"file not found: {str(path)!r}")
            suffix = path.suffix.lower()
            if suffix == ".svg":
                body = _inline_svg(path.read_text(encoding="utf-8"), prefix)
            elif suffix == ".png":
                data = path.read_bytes()
                if not data.startswith(b"\x89PNG\r\n\x1a\n"):
                    raise InputError("figure", f"not a PNG file: {str(path)!r}")
                b64 = base64.b64encode(data).decode("ascii")
                body = f'<img src="data:image/png;base64,{b64}" alt="{_esc(alt or caption or "")}">'
            else:
                raise InputError("figure", f"file suffix must be .svg or .png, got {path.name!r}")
        else:
            raise InputError("figure", f"must be a matplotlib Figure or a path, got {figure!r}")
        cap = f"<figcaption>{_esc(caption)}</figcaption>" if caption else ""
        self._blocks.append(f'<figure id="figure-{self._figures}">\n{body}\n{cap}</figure>')
        return self

    def add_svg(self, svg: str, caption: str | None = None) -> Report:
        """Embed a figure given as SVG text (e.g. the text already written to
        an ``.svg`` file, so a figure is rendered once for both).

        Parameters
        ----------
        svg : str
            SVG document text (an XML prolog and doctype are dropped).
        caption : str, optional

        Returns
        -------
        Report
            ``self``, for chaining.

        Examples
        --------
        >>> r = Report("t").add_svg('<svg xmlns="http://www.w3.org/2000/svg"><g id="a"/></svg>')
        >>> 'id="fig1-a"' in r.to_html()
        True
        """
        if not isinstance(svg, str):
            raise InputError("svg", f"must be SVG text (str), got {type(svg).__name__}")
        self._figures += 1
        body = _inline_svg(svg, f"fig{self._figures}-")
        cap = f"<figcaption>{_esc(caption)}</figcaption>" if caption else ""
        self._blocks.append(f'<figure id="figure-{self._figures}">\n{body}\n{cap}</figure>')
        return self

    def add_claims_table(
        self, claims: Iterable[Any], caption: str | None = None, *, float_format: str = FLOAT_FORMAT
    ) -> Report:
        """Append the claim-by-claim reproduction table with a status summary.

        Parameters
        ----------
        claims : iterable of dict or objects
            Each provides (as keys or attributes) ``eq, quantity, thesis,
            computed, unit, rel_diff, status, note``; ``quantity`` and ``status``
            are required, the rest may be missing/None. ``status`` is one of
            ``reproduced``, ``differs``, ``explained`` and colours the row.
        caption : str, optional
        """
        claims = list(claims)
        if not claims:
            raise InputError("claims", "must hold at least one claim")
        counts = dict.fromkeys(CLAIM_STATUSES, 0)
        trs = []
        for i, c in enumerate(claims):
            vals = {k: _claim_get(c, k) for k in CLAIM_COLUMNS}
            if vals["quantity"] in (None, ""):
                raise InputError(f"claims[{i}].quantity", "is required")
            status = vals["status"]
            if status not in CLAIM_STATUSES:
                raise InputError(
                    f"claims[{i}].status", f"must be one of {list(CLAIM_STATUSES)}, got {status!r}"
                )
            counts[status] += 1
            cells = []
            for k in CLAIM_COLUMNS:
                fmt = REL_DIFF_FORMAT if k == "rel_diff" else float_format
                cells.append(_cell(vals[k], fmt, cls=k.replace("_", "-")))
            trs.append(f'<tr class="status-{status}">' + "".join(cells) + "</tr>")
        summary = " ".join(f'<span class="{s}">{counts[s]} {s}</span>' for s in CLAIM_STATUSES)
        head = "".join(f"<th>{_esc(_CLAIM_HEADERS[k])}</th>" for k in CLAIM_COLUMNS)
        self._blocks.append(f'<p class="claims-summary">{summary}</p>')
        self._blocks.append(
            f'<table class="claims">{_caption(caption)}\n<thead><tr>{head}</tr></thead>\n'
            "<tbody>\n" + "\n".join(trs) + "\n</tbody></table>"
        )
        return self

    def add_definitions(self, definitions: Mapping[str, Any], caption: str | None = None) -> Report:
        """Append a definition list (term -> explanation), e.g. metric definitions."""
        if not isinstance(definitions, Mapping) or not definitions:
            raise InputError("definitions", "must be a non-empty dict {term: definition}")
        items = "\n".join(
            f"<dt>{_esc(k)}</dt><dd>{_esc(format_value(v))}</dd>" for k, v in definitions.items()
        )
        cap = f"<h4>{_esc(caption)}</h4>\n" if caption else ""
        self._blocks.append(f'{cap}<dl class="definitions">\n{items}\n</dl>')
        return self

    # -- output ---------------------------------------------------------------

    @staticmethod
    def stylesheet() -> str:
        """The report's CSS (package data ``flexjoint/report/style.css``)."""
        return (
            importlib.resources.files("flexjoint.report")
            .joinpath("style.css")
            .read_text(encoding="utf-8")
        )

    def to_html(self) -> str:
        """The complete, self-contained HTML page."""
        body = "\n".join(self._blocks)
        return (
            "<!DOCTYPE html>\n"
            '<html lang="en">\n<head>\n<meta charset="utf-8">\n'
            '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
            f'<meta name="generator" content="flexjoint {_esc(__version__)}">\n'
            f"<title>{_esc(self.title)}</title>\n"
            f"<style>\n{self.stylesheet()}</style>\n</head>\n<body>\n"
            f"<h1>{_esc(self.title)}</h1>\n{body}\n"
            f"<footer>Generated by flexjoint {_esc(__version__)}.</footer>\n"
            "</body>\n</html>\n"
        )

    def write(self, path: str | os.PathLike[str]) -> Path:
        """Write the page atomically (temporary file + :func:`os.replace`).

        Returns
        -------
        pathlib.Path
            The path written.
        """
        target = Path(path)
        if not target.parent.is_dir():
            raise InputError("path", f"directory does not exist: {str(target.parent)!r}")
        _atomic_write_text(target, self.to_html())
        return target
