"""User text in Markdown (``report.md``, each study's ``summary.md``) shown as the text it is.

Titles, descriptions, claims, names and settings come from files anyone may write; a Markdown
viewer passes raw HTML through, so ``<script>`` or ``<iframe src=javascript:...>`` in a title
would run there, and ``[x](javascript:...)`` would become a link.  Every such string goes
through ``md_text`` (or ``md_cell`` / ``md_code``), which leaves no raw ``<``, no link
brackets and no table pipe.
"""

from __future__ import annotations

import html
import re

__all__ = ["md_cell", "md_code", "md_text"]

# Brackets (links, images) and the table pipe, escaped with a backslash.
_MARKDOWN = re.compile(r"([\[\]|])")
# What a code span cannot show safely: its closing backtick, a line break, a table pipe, and
# (for viewers that are not CommonMark) HTML's characters and the backslash.
_NOT_IN_CODE = re.compile(r"[`\n\r|<>&\\]")


def md_text(text) -> str:
    """``text`` as Markdown that renders to exactly that text: backslashes, ``& < >`` (raw HTML,
    autolinks), brackets and pipes escaped."""
    escaped = html.escape(str(text).replace("\\", "\\\\"), quote=False)
    return _MARKDOWN.sub(r"\\\1", escaped)


def md_cell(text) -> str:
    """``text`` for a Markdown table cell: escaped, on one line."""
    return re.sub(r"\s*[\r\n]+\s*", " ", md_text(text))


def md_code(text) -> str:
    """``text`` as a code span when it can be one safely (a name, a path), else as escaped
    text on one line (a span is inline, in a table cell too)."""
    text = str(text)
    return md_cell(text) if _NOT_IN_CODE.search(text) else f"`{text}`"
