"""Terminal-safe text: user strings shown with their control characters escaped.

A subject name, a file name or a value read from a file reaches the terminal in messages,
``inspect`` lines and the live display. Written raw, a newline in it forges a second line (an
``Error:`` that is not one), an escape sequence moves the cursor, recolours or clears the
screen, a bidirectional override reverses what follows. :func:`printable` shows each such
character as a Python-style escape (``\\n``, ``\\x1b``, ``\\u202e``), leaving every other
character (accents, CJK, emoji) as it is. The CLI passes every line it prints that may hold a
user string through it (cli/common.py's ``error_line``, inspect, analyze, session).
"""

from __future__ import annotations

import re

#: C0 and C1 controls, DEL, and the bidirectional marks, embeddings, overrides and isolates.
_CONTROL = re.compile("[\x00-\x1f\x7f-\x9f\u061c\u200e\u200f\u202a-\u202e\u2066-\u2069]")
_NAMED = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}


def printable(text: str) -> str:
    """``text`` with every control character escaped (``"a\\nb"`` -> ``"a\\\\nb"``)."""
    return _CONTROL.sub(_escaped, text)


def _escaped(match: re.Match[str]) -> str:
    character = match.group()
    code = ord(character)
    return _NAMED.get(character) or (f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}")
