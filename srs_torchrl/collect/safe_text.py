"""A participant's text, made harmless where it goes: a terminal, a spreadsheet.

The database keeps what was written, unchanged; these functions change only what is shown.

- :func:`visible` is for a terminal (``summary``, messages): control characters (an escape
  sequence can clear a screen or set a window's title), invisible format characters (the
  right-to-left override U+202E reorders what follows), line separators and lone surrogates are
  written as escapes (``\\x1b``, ``\\u202e``, ``\\n``), so they show and do nothing.
- :func:`spreadsheet_cell` is for a CSV cell: text starting with ``=``, ``+``, ``-``, ``@``, a
  tab or a carriage return is read as a formula by spreadsheets (``=HYPERLINK(...)``), so it gets
  a leading ``'``, as OWASP's "CSV Injection" page recommends. Removing that one leading
  quote gives the text back (the database has it as written).
"""
from __future__ import annotations

import unicodedata

__all__ = ["FORMULA_STARTS", "spreadsheet_cell", "visible"]

#: The first characters that make a spreadsheet read a cell as a formula (OWASP).
FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r")

_NAMED = {"\n": "\\n", "\r": "\\r", "\t": "\\t", "\\": "\\\\"}


def _escape(ch: str) -> str:
    if ch in _NAMED:
        return _NAMED[ch]
    code = ord(ch)
    return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}" if code < 0x10000 else f"\\U{code:08x}"


def visible(text: str) -> str:
    """``text`` with every character a terminal would act on, or not show, written as an escape.

    Escaped: Unicode categories Cc (controls: ESC, BEL, NUL, DEL, ...), Cf (format: the bidi
    overrides and isolates, zero-width characters), Zl and Zp (line and paragraph separators),
    Cs (lone surrogates), and the backslash (so an escape in the text cannot pass for one).

    Examples:
        >>> print(visible("ok\\x1b[2J\\x1b]0;title\\x07 \\u202eevil\\x00"))
        ok\\x1b[2J\\x1b]0;title\\x07 \\u202eevil\\x00
        >>> visible("Grasp the block, then lift it.")
        'Grasp the block, then lift it.'
    """
    return "".join(_escape(ch) if ch == "\\" or unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp", "Cs") else ch
                   for ch in text)


def spreadsheet_cell(text: str) -> str:
    """``text`` as a CSV cell no spreadsheet runs as a formula.

    Examples:
        >>> spreadsheet_cell('=HYPERLINK("http://x.example","click")')
        '\\'=HYPERLINK("http://x.example","click")'
        >>> spreadsheet_cell("- reach the block"), spreadsheet_cell("Reach the block.")
        ("'- reach the block", 'Reach the block.')
    """
    return "'" + text if text.startswith(FORMULA_STARTS) else text
