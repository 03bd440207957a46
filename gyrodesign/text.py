"""User text (names, titles, descriptions from files anyone may write) made safe to show.

A control character has no business in a name: on a terminal ESC sequences set the window
title or clear the screen, in a figure each draws a missing-glyph box.  ``plain`` removes
them (tabs and line breaks become a space), for the terminal (``cli``, before Rich markup is
escaped) and for every text of a figure (``plots.save_figure``).
"""

from __future__ import annotations

__all__ = ["plain"]

_CONTROL = {c: (" " if chr(c) in "\t\n\r\v\f" else None)
            for c in [*range(0x20), *range(0x7F, 0xA0)]}


def plain(text) -> str:
    """``text`` without C0/C1 control characters (whitespace ones as a space)."""
    return str(text).translate(_CONTROL)
