"""Text as the panel draws it: ImGui's default font (ProggyClean) holds Latin-1 only, so '…',
'—', '≤' and the like in a status line, an error or the help came out as '?' ("… would show?",
"liver ? object 5 is also named 'liver'").  :func:`on_screen` spells them in characters the font
has; the messages themselves (the CLI's, the tests') keep their typography."""

from __future__ import annotations

_PLAIN = str.maketrans({"…": "...", "—": "-", "–": "-", "−": "-", "≤": "<=", "≥": ">=",
                        "→": "->", "←": "<-", "‘": "'", "’": "'", "“": '"', "”": '"'})

#: what a cut text ends with (the font has no '…')
ELLIPSIS = "..."


def on_screen(text) -> str:
    """``text`` with the characters the panel's font lacks replaced by plain ones."""
    return str(text).translate(_PLAIN)


def fit_text(text: str, width: float, measure) -> str:
    """``text`` cut at the end with '...' so that ``measure(result) <= width`` (whole if it fits)."""
    if measure(text) <= width:
        return text
    lo, hi = 0, len(text)
    while lo < hi:  # the longest prefix that fits with the ellipsis
        mid = (lo + hi + 1) // 2
        if measure(text[:mid] + ELLIPSIS) <= width:
            lo = mid
        else:
            hi = mid - 1
    return text[:lo] + ELLIPSIS if lo else ""
