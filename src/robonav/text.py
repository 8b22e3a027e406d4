"""Untrusted text (scene files, detectors, LLM replies, server errors) made safe to store, prompt and print.

* :func:`sanitize_label` for object labels: letters, digits, spaces and a few harmless punctuation
  marks; everything else (control and format / bidi characters, quotes, braces, backticks, angle
  brackets) becomes a space; whitespace collapsed; at most ``MAX_LABEL_CHARS``.
* :func:`printable` for free text (summaries, reasons, ids, feedback, messages for a terminal):
  terminal control sequences (ANSI CSI / OSC escapes) removed, every other non-printable
  character a space, single line, whitespace collapsed, at most ``max_chars``.
* :func:`capped` keeps at most ``max_chars`` of a stored text and says how much was cut.
* :func:`first_unprintable` / :func:`is_safe_name` check text that must be used as it is (a scene's
  name, an object id that becomes a MuJoCo name).
* :func:`redact` replaces secrets, and any fragment of one of at least ``MIN_SECRET_FRAGMENT``
  characters that starts or ends it (what is left of a key cut by a length limit), by ``***``.
  Redact first, then cut.

Work is bounded for any input size (only a prefix of a few times the cap is examined).
"""

from __future__ import annotations

import re
import unicodedata

MAX_LABEL_CHARS = 40
_ALLOWED_PUNCT = set(" -_.,()/+&#")
#: ANSI / ECMA-48 control sequences: CSI (ESC [ ... final), OSC (ESC ] ... BEL or ST), and the
#: two-character escapes; the 8-bit CSI / OSC introducers (U+009B, U+009D) are controls as well.
_ESCAPES = re.compile(r"(?:\x1b\[|\x9b)[0-?]*[ -/]*[@-~]?|(?:\x1b\]|\x9d)[^\x07\x1b\x9c]*(?:\x07|\x1b\\|\x9c)?"
                      r"|\x1b[ -/]*[0-~]?")
#: An object id: it becomes a MuJoCo name and appears in prompts, records and file names.
SAFE_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.@\-]{0,63}")
SAFE_NAME_RULE = "1-64 characters: ASCII letters, digits, '_', '-', '.', '@', starting with a letter, digit or '_'"
#: The shortest piece of a secret that :func:`redact` removes when it starts or ends the secret.
MIN_SECRET_FRAGMENT = 6
REDACTED = "***"


def sanitize_label(text, fallback: str = "object") -> str:
    """A printable, length-capped label; ``fallback`` (itself sanitised) when nothing usable is left."""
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


def printable(text, max_chars: int) -> str:
    """Printable, single-line text of at most ``max_chars`` characters, no terminal control sequences."""
    s = "" if text is None else str(text)
    s = _ESCAPES.sub(" ", s[: 4 * max_chars + 64])
    s = "".join(ch if ch.isprintable() else " " for ch in s)
    return " ".join(s.split())[:max_chars]


def capped(text: str | None, max_chars: int) -> str | None:
    """``text`` itself when it has at most ``max_chars`` characters, else its first ``max_chars``
    followed by ``" [... N more characters cut]"`` (None stays None)."""
    if text is None or len(text) <= max_chars:
        return text
    return f"{text[:max_chars]} [... {len(text) - max_chars} more characters cut]"


def first_unprintable(text: str) -> tuple[int, str] | None:
    """(index, character) of the first character of ``text`` that is not printable (a control,
    format, surrogate or unassigned character, a line or paragraph separator), or None."""
    for i, ch in enumerate(text):
        if not ch.isprintable():
            return i, ch
    return None


def is_safe_name(text) -> bool:
    """True when ``text`` is a string matching :data:`SAFE_NAME` (see :data:`SAFE_NAME_RULE`)."""
    return isinstance(text, str) and SAFE_NAME.fullmatch(text) is not None


def redact(obj, secrets, min_fragment: int = MIN_SECRET_FRAGMENT):
    """``obj`` (a string, or dicts / lists / tuples of them) with every secret replaced by ``***``,
    and every run of at least ``min_fragment`` characters that is a prefix of a secret (text cut
    inside the key) or a suffix of one (text cut before it) as well. Other values pass unchanged;
    lists and tuples come back as lists."""
    secrets = [s for s in secrets or () if isinstance(s, str) and s]
    if not secrets:
        return obj
    if isinstance(obj, str):
        for s in secrets:
            obj = _redact_one(obj, s, min_fragment)
        return obj
    if isinstance(obj, dict):
        return {k: redact(v, secrets, min_fragment) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [redact(v, secrets, min_fragment) for v in obj]
    return obj


def _redact_one(text: str, secret: str, min_fragment: int) -> str:
    text = text.replace(secret, REDACTED)
    m = min(len(secret), max(1, int(min_fragment)))
    # a prefix of the secret (the text was cut inside it): from each match of its first m
    # characters, as far as the text goes on agreeing with the secret
    head, tail = secret[:m], secret[-m:]
    out, i = [], 0
    while True:
        j = text.find(head, i)
        if j < 0:
            break
        k = m
        while k < len(secret) and j + k < len(text) and text[j + k] == secret[k]:
            k += 1
        out.append(text[i:j] + REDACTED)
        i = j + k
    text = "".join(out) + text[i:]
    # a suffix of the secret (the text was cut before it): backwards from each match of its last m
    out, end = [], len(text)
    while True:
        j = text.rfind(tail, 0, end)
        if j < 0:
            break
        start, k = j, len(secret) - m          # text[j:j+m] == secret[k:]
        while k > 0 and start > 0 and text[start - 1] == secret[k - 1]:
            start, k = start - 1, k - 1
        out.append(REDACTED + text[j + m:end])
        end = start
    return text[:end] + "".join(reversed(out))
