"""JSON timing files in: Rhubarb Lip Sync's (``mouthCues``) or the core's own animation.json (``words``, ``phones``)."""

from __future__ import annotations

import json
import math
from pathlib import Path

from ..phonemes import PhoneSet
from ..script import EMOTIONS
from .rhubarb import rhubarb_timings
from .timings import RHUBARB_SHAPES, Timings, TimingsError, check_time, phone_from_label, read_text

_BAD = (KeyError, TypeError, ValueError, OverflowError, AttributeError)


def read_json(path: str | Path, phoneset: PhoneSet) -> Timings:
    """Rhubarb Lip Sync JSON (``mouthCues``) or the core's own animation.json (``words`` and ``phones``)."""
    path = Path(path)
    text = read_text(path)
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise TimingsError(path, f"invalid JSON ({exc.msg})", exc.lineno) from None
    except (RecursionError, ValueError) as exc:  # nested too deeply; an integer of more than 4300 digits
        raise TimingsError(path, f"invalid JSON ({'nested too deeply' if isinstance(exc, RecursionError) else exc})",
                           1) from None
    if not isinstance(doc, dict):
        raise TimingsError(path, "expected a JSON object with 'mouthCues' (Rhubarb) or 'phones' (animation.json)", 1)

    def line_of(key: str, index: int) -> int:
        at = text.find(f'"{key}"')
        for _ in range(index + 1):
            at = text.find("{", at + 1)
            if at < 0:
                return 1
        return text.count("\n", 0, at) + 1

    def seconds(value, line: int, what: str) -> float:
        return check_time(path, float(value), line, what)  # NaN, Infinity, 1e999, 10**400 are no times

    if "mouthCues" in doc:
        cues = doc["mouthCues"]
        if not isinstance(cues, list):
            raise TimingsError(path, "'mouthCues' must be a list", line_of("mouthCues", -1))
        spans = []
        for i, cue in enumerate(cues):
            try:
                at = line_of("mouthCues", i)
                s, e = seconds(cue["start"], at, "start"), seconds(cue["end"], at, "end")
                v = str(cue["value"]).upper()
            except _BAD:
                raise TimingsError(path, f"mouth cue {i + 1} needs numeric 'start', 'end' and a 'value'",
                                   line_of("mouthCues", i)) from None
            if v not in RHUBARB_SHAPES:
                raise TimingsError(path, f"unknown Rhubarb mouth shape {v!r}; expected A–H or X",
                                   line_of("mouthCues", i))
            if e < s or (spans and s < spans[-1][1] - 1e-6):
                raise TimingsError(path, f"mouth cue {i + 1} ends before it starts or overlaps the one before",
                                   line_of("mouthCues", i))
            spans.append((s, e, v))
        if not spans:
            raise TimingsError(path, "no mouth cues in the file")
        meta = doc.get("metadata") if isinstance(doc.get("metadata"), dict) else {}
        try:
            duration = seconds(meta.get("duration", spans[-1][1]) or spans[-1][1], 1, "duration")
        except _BAD:
            raise TimingsError(path, "'metadata.duration' must be a number of seconds", 1) from None
        return rhubarb_timings(spans, max(duration, spans[-1][1]), "rhubarb-json")
    if "phones" in doc:
        warnings: list[str] = []
        phones, words, emotions = [], [], []
        for key in ("phones", "words"):
            if not isinstance(doc.get(key) or [], list):
                raise TimingsError(path, f"'{key}' must be a list", line_of(key, -1))
        for i, p in enumerate(doc.get("phones") or []):
            try:
                at = line_of("phones", i)
                pid = phoneset.canonical(str(p["phone"])) or phone_from_label(str(p["phone"]), phoneset, warnings)[0]
                phones.append((pid, str(p.get("ipa", "")), seconds(p["start"], at, "start"),
                               seconds(p["end"], at, "end"), None))
            except _BAD:
                raise TimingsError(path, f"phone {i + 1} needs 'phone', 'start' and 'end'",
                                   line_of("phones", i)) from None
        for i, w in enumerate(doc.get("words") or []):
            try:
                at = line_of("words", i)
                words.append((str(w["text"]), seconds(w["start"], at, "start"), seconds(w["end"], at, "end")))
                emotion = str(w.get("emotion", "neutral"))
                weight = float(w.get("weight", 0.0))
                if not math.isfinite(weight):
                    raise ValueError(weight)
                emotions.append((emotion if emotion in EMOTIONS else "neutral", weight))
            except _BAD:
                raise TimingsError(path, f"word {i + 1} needs 'text', 'start' and 'end'",
                                   line_of("words", i)) from None
        try:
            duration = seconds(doc.get("duration") or (phones[-1][3] if phones else 0.0), 1, "duration")
        except _BAD:
            raise TimingsError(path, "'duration' must be a number of seconds", 1) from None
        return Timings(words, phones, duration, "json", warnings, emotions)
    raise TimingsError(path, "expected 'mouthCues' (Rhubarb) or 'phones' (animation.json)", 1)
