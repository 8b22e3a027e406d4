"""Object labels are untrusted text (a detector's output, a scene file): they enter LLM prompts.

``sanitize_label`` keeps letters, digits, spaces and a few harmless punctuation marks, replaces
everything else (control characters, format/bidi characters, quotes, braces, backticks, angle
brackets) by a space, collapses whitespace and caps the length at ``MAX_LABEL_CHARS``. Work is
bounded for any input size (only the first ``4 * MAX_LABEL_CHARS`` characters are examined).
"""

from __future__ import annotations

import unicodedata

MAX_LABEL_CHARS = 48
_ALLOWED_PUNCT = set(" -_.,()/+&#")


def sanitize_label(text, fallback: str = "object") -> str:
    """A printable, length-capped label; ``fallback`` when nothing usable is left."""
    if not isinstance(text, str):
        text = "" if text is None else str(text)
    head = text[: 4 * MAX_LABEL_CHARS]
    chars = []
    for ch in head:
        cat = unicodedata.category(ch)
        chars.append(ch if (cat[0] in "LN" or ch in _ALLOWED_PUNCT) and ch.isprintable() else " ")
    out = " ".join("".join(chars).split())[:MAX_LABEL_CHARS].strip()
    if out:
        return out
    return "object" if fallback == "object" else sanitize_label(fallback, "object")
