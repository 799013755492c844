"""HTML report assembly: a dependency-free, self-contained page builder.

Examples
--------
>>> r = Report("Demo").add_heading("Results").add_paragraph("a < b")
>>> "<p>a &lt; b</p>" in r.to_html()
True
"""

from __future__ import annotations

from .html import CLAIM_COLUMNS, CLAIM_STATUSES, Report, format_value

__all__ = ["CLAIM_COLUMNS", "CLAIM_STATUSES", "Report", "format_value"]
