"""Praat TextGrid files in (long or short text format; Montreal Forced Aligner 'words' and 'phones' tiers)."""

from __future__ import annotations

import bisect
import re
from pathlib import Path

from ..phonemes import PhoneSet
from .timings import SILENCE_LABELS, Timings, TimingsError, check_count, check_time, phone_from_label, read_text

_TOKEN = re.compile(r'"((?:[^"]|"")*)"|\[[^\]\n]*\]|(<[A-Za-z]+>)|([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)'
                    r'|([A-Za-z_][A-Za-z_?]*)|(\S)')


def _textgrid_tokens(text: str, path: Path) -> list[tuple[object, int]]:
    lines = [m.start() for m in re.finditer("\n", text)]
    out: list[tuple[object, int]] = []
    for m in _TOKEN.finditer(text):
        line = bisect.bisect_right(lines, m.start()) + 1
        if m.group(1) is not None:
            out.append((m.group(1).replace('""', '"'), line))
        elif m.group(2):
            out.append((m.group(2), line))
        elif m.group(3):
            out.append((float(m.group(3)), line))
        elif m.group(4):  # a key ("xmin =", "intervals: size =", "tiers?"): skipped, but never a value
            rest = text[m.end():m.end() + 40].lstrip(" \t")
            if not m.group(4).endswith("?") and not (rest[:1] in ("=", ":", "[") or rest[:1].isalpha()):
                raise TimingsError(path, f"unexpected {m.group(4)!r} in a TextGrid (expected a number or "
                                         "a quoted text)", line)
        elif m.group(5) is not None and m.group(5) not in "=:!":
            raise TimingsError(path, f"unexpected {m.group(5)!r} in a TextGrid", line)
    return out


def read_textgrid(path: str | Path, phoneset: PhoneSet) -> Timings:
    """Praat TextGrid, long or short text format (Montreal Forced Aligner: 'words' and 'phones' tiers)."""
    path = Path(path)
    toks = _textgrid_tokens(read_text(path), path)
    pos = 0

    def take(kind, what: str):
        nonlocal pos
        if pos >= len(toks):
            last = toks[-1][1] if toks else 1
            raise TimingsError(path, f"the file ends where {what} was expected", last)
        value, line = toks[pos]
        if kind is float and not isinstance(value, float) or kind is str and not isinstance(value, str):
            raise TimingsError(path, f"expected {what}, found {value!r}", line)
        pos += 1
        return value, line

    head, line = take(str, '"ooTextFile"')
    if head != "ooTextFile":
        raise TimingsError(path, f'not a Praat text file (expected File type = "ooTextFile", found {head!r})', line)
    cls, line = take(str, '"TextGrid"')
    if cls != "TextGrid":
        raise TimingsError(path, f"a Praat {cls!r} object, not a TextGrid", line)
    def take_time(what: str) -> tuple[float, int]:
        value, line = take(float, what)
        return check_time(path, value, line, what), line

    xmin, _ = take_time("xmin")
    xmax, line = take_time("xmax")
    flag, line = take(str, "<exists>")
    if flag == "<absent>":
        raise TimingsError(path, "the TextGrid has no tiers", line)
    ntiers, line = take(float, "the number of tiers")
    tiers: list[tuple[str, list[tuple[float, float, str, int]]]] = []
    for _ in range(check_count(path, ntiers, line, "the number of tiers", len(toks))):
        kind, kline = take(str, "a tier class")
        name, _ = take(str, "a tier name")
        take_time("tier xmin")
        take_time("tier xmax")
        count, cline = take(float, "the number of intervals")
        items = []
        for _ in range(check_count(path, count, cline, "the number of intervals", len(toks))):
            if kind == "IntervalTier":
                a, aline = take_time("interval xmin")
                b, _ = take_time("interval xmax")
                label, _ = take(str, "interval text")
                if b < a:
                    raise TimingsError(path, f"interval ends ({b:g}) before it starts ({a:g})", aline)
                if items and a < items[-1][1] - 1e-6:
                    raise TimingsError(path, f"interval at {a:g} s overlaps the one before it", aline)
                items.append((a, b, label, aline))
            elif kind == "TextTier":
                take_time("point time")
                take(str, "point mark")
            else:
                raise TimingsError(path, f"unknown tier class {kind!r}", kline)
        if kind == "IntervalTier":
            tiers.append((name, items))
    if not tiers:
        raise TimingsError(path, "the TextGrid has no interval tier")
    words_tier = next((t for t in tiers if "word" in t[0].lower()), None)
    phones_tier = next((t for t in tiers if "phone" in t[0].lower() or "segment" in t[0].lower()), None)
    if phones_tier is None:
        others = [t for t in tiers if t is not words_tier]
        phones_tier = others[0] if others else None
    warnings: list[str] = []
    phones = []
    for a, b, label, _ in (phones_tier[1] if phones_tier else []):
        pid, stress = phone_from_label(label, phoneset, warnings)
        phones.append((pid, label, a, b, stress))
    words = [(label.strip(), a, b) for a, b, label, _ in (words_tier[1] if words_tier else [])
             if label.strip().lower() not in SILENCE_LABELS]
    if not phones and not words:
        raise TimingsError(path, "no words or phones in the TextGrid")
    return Timings(words, phones, float(xmax), "textgrid", warnings)
