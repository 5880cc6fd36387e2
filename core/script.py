"""Emotion-tag parser: `<surprised>Hi <happy*0.8>Susie` → words with emotion, weight and character spans."""

from __future__ import annotations

import bisect
import difflib
import math
import re
from dataclasses import dataclass, field

from .errors import TagError

# One line's words at most (~5 hours of speech): a longer text would take minutes and gigabytes as one line
# (its audio alone 600 MB an hour in Blender's sound strip); a script that long is many lines (a batch manifest).
MAX_WORDS = 50_000
EMOTIONS = ("happy", "sad", "angry", "surprised", "disgusted", "fearful", "neutral")

_TAG_BODY = re.compile(r"\s*([A-Za-z_]+)\s*(?:\*\s*([^>]*?)\s*)?$")


@dataclass(frozen=True)
class Word:
    """One word of the plain text; ``start``/``end`` index ``Script.text``."""

    text: str
    start: int
    end: int
    emotion: str
    weight: float


@dataclass(frozen=True)
class Script:
    """Parsed tagged text: the plain text the speech engine reads and its words."""

    source: str
    text: str
    words: tuple[Word, ...]
    final_emotion: str | None = None
    final_weight: float = 0.0
    source_offsets: tuple[int, ...] = field(default=(), repr=False)
    word_ends: tuple[int, ...] = field(default=(), repr=False)

    def word_at(self, char_index: int) -> int:
        """Index of the word containing ``char_index`` of ``text``, else of the next word, else the last."""
        ends = self.word_ends or tuple(w.end for w in self.words)
        return min(bisect.bisect_right(ends, char_index), len(self.words) - 1)

    @property
    def end_state(self) -> tuple[str, float]:
        """Emotion and weight at the end of the line (a trailing tag, else the last word's)."""
        if self.final_emotion is not None:
            return self.final_emotion, self.final_weight
        last = self.words[-1]
        return last.emotion, last.weight


def _parse_tag(body: str, position: int, source: str) -> tuple[str, float]:
    match = _TAG_BODY.match(body)
    if not match:
        raise TagError(
            f"malformed tag <{body}>: expected <emotion> or <emotion*weight>, emotion one of {', '.join(EMOTIONS)}",
            position, source)
    name = match.group(1).lower()
    if name not in EMOTIONS:
        near = difflib.get_close_matches(name, EMOTIONS, n=1, cutoff=0.5)
        hint = f"; did you mean <{near[0]}>?" if near else f"; expected one of {', '.join(EMOTIONS)}"
        raise TagError(f"unknown emotion {match.group(1)!r}{hint}", position + 1, source)
    weight = 1.0
    if match.group(2) is not None:
        raw = match.group(2)
        try:
            weight = float(raw)
        except ValueError:
            raise TagError(f"weight {raw!r} in <{body}> is not a number; expected a number in [0, 1]",
                           position, source) from None
        if not math.isfinite(weight) or not 0.0 <= weight <= 1.0:
            raise TagError(f"weight {raw} in <{body}> is outside [0, 1]", position, source)
    if name == "neutral":
        weight = 0.0  # neutral has no expression shape to weigh
    return name, weight


def parse(source: str) -> Script:
    """Parse tagged text. Raises :class:`TagError` with the position of the problem."""
    if not isinstance(source, str):
        raise TagError("text must be a string", 0, "")
    plain: list[str] = []
    offsets: list[int] = []
    tags: list[tuple[int, str, float]] = []  # (index in plain text, emotion, weight)
    i = 0
    while i < len(source):
        ch = source[i]
        if ch in "<>" and source.startswith(ch * 2, i):  # `<<` and `>>` are a literal `<` and `>`
            plain.append(ch)
            offsets.append(i)
            i += 2
            continue
        if ch == "<":
            close = source.find(">", i + 1)
            nxt = source.find("<", i + 1)
            if close < 0 or (0 <= nxt < close):
                raise TagError("unclosed '<': expected '>' to end the tag (write '<<' for a literal '<')", i, source)
            emotion, weight = _parse_tag(source[i + 1:close], i, source)
            tags.append((len(plain), emotion, weight))
            # a tag separates words like a space does
            if plain and not plain[-1].isspace():
                plain.append(" ")
                offsets.append(i)
            i = close + 1
            continue
        if ch == ">":
            raise TagError("'>' without an opening '<' (write '>>' for a literal '>')", i, source)
        plain.append(ch)
        offsets.append(i)
        i += 1
    text = "".join(plain)
    spans = [(m.start(), m.end()) for m in re.finditer(r"\S+", text)]
    if not spans:
        where = len(source)
        raise TagError("empty text: nothing to speak" + (" (only tags)" if tags else ""), max(where - 1, 0), source)
    if len(spans) > MAX_WORDS:
        raise TagError(f"the text has {len(spans)} words; one line takes at most {MAX_WORDS} (about 5 hours of "
                       "speech): split it into lines (python -m expressive_speech batch, or speak --batch)",
                       offsets[spans[MAX_WORDS][0]], source)
    words: list[Word] = []
    emotion, weight = "neutral", 0.0
    t = 0
    for start, end in spans:
        while t < len(tags) and tags[t][0] <= start:
            _, emotion, weight = tags[t]
            t += 1
        words.append(Word(text[start:end], start, end, emotion, weight))
    final_emotion, final_weight = None, 0.0
    if t < len(tags):
        _, final_emotion, final_weight = tags[-1]
    return Script(source, text, tuple(words), final_emotion, final_weight, tuple(offsets),
                  tuple(w.end for w in words))
