"""Timings out: Praat TextGrid and Moho switch files from an Utterance, animation.json from a Performance."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Sequence

from ..errors import SpeechError
from ..export import performance_json
from ..phonemes import PhoneSet
from .timings import STRESS_DIGIT, TO_MOHO


def _q(text: str) -> str:
    return '"' + text.replace('"', '""') + '"'


def textgrid_text(utterance, phoneset: PhoneSet | None = None) -> str:
    """Long-format TextGrid with 'words' and 'phones' tiers (ARPAbet, stress digits on vowels, '' = silence)."""
    dur = utterance.duration

    def tier(name: str, items: Sequence[tuple[float, float, str]]) -> list[str]:
        filled, t = [], 0.0
        for s, e, label in items:
            if s > t + 1e-9:
                filled.append((t, s, ""))
            if e > s:
                filled.append((s, e, label))
                t = e
        if dur > t + 1e-9:
            filled.append((t, dur, ""))
        out = ['        class = "IntervalTier" ', f"        name = {_q(name)} ", "        xmin = 0 ",
               f"        xmax = {dur!r} ", f"        intervals: size = {len(filled)} "]
        for k, (s, e, label) in enumerate(filled, start=1):
            out += [f"        intervals [{k}]:", f"            xmin = {s!r} ", f"            xmax = {e!r} ",
                    f"            text = {_q(label)} "]
        return out

    vowels = phoneset.classes.get("vowel", frozenset()) if phoneset else None

    def arpa(p) -> str:
        if p.phone == "sil":
            return ""
        is_vowel = p.phone in vowels if vowels is not None else p.stress is not None
        return p.phone.upper() + (STRESS_DIGIT.get(p.stress, "0") if is_vowel else "")

    words = [(w.start, w.end, w.text) for w in utterance.words if w.end > w.start]
    phones = [(p.start, p.end, arpa(p)) for p in utterance.phones]
    lines = ['File type = "ooTextFile"', 'Object class = "TextGrid"', "", "xmin = 0 ", f"xmax = {dur!r} ",
             "tiers? <exists> ", "size = 2 ", "item []: ", "    item [1]:"]
    lines += tier("words", words) + ["    item [2]:"] + tier("phones", phones)
    return "\n".join(lines) + "\n"


def moho_text(utterance, fps: float = 24.0) -> str:
    """Moho switch file: a key at each change of Preston Blair mouth, frame 1 = 0 s."""
    lines = ["MohoSwitch1"]
    last_frame, last_name = None, None
    for p in utterance.phones:
        name = TO_MOHO.get(p.phone, "etc")
        frame = int(round(p.start * fps)) + 1
        if name == last_name:
            continue
        if frame == last_frame:
            lines[-1] = f"{frame} {name}"
        else:
            lines.append(f"{frame} {name}")
        last_frame, last_name = frame, name
    if last_name != "rest":
        lines.append(f"{int(round(utterance.duration * fps)) + 1} rest")
    return "\n".join(lines) + "\n"


def write_timings(obj, path: str | Path, *, fps: float | None = None, phoneset: PhoneSet | None = None) -> Path:
    """Export by extension: .TextGrid and .dat from an Utterance or Performance, .json from a Performance."""
    path = Path(path)
    utterance = getattr(obj, "utterance", obj)
    rate = fps or (obj.tracks.fps if hasattr(obj, "tracks") else 24.0)
    suffix = path.suffix.lower()
    if suffix == ".textgrid":
        text = textgrid_text(utterance, phoneset)
    elif suffix == ".dat":
        text = moho_text(utterance, rate)
    elif suffix == ".json":
        if not hasattr(obj, "tracks"):
            raise SpeechError("animation.json is written from a performance (animate the utterance first)")
        text = json.dumps(performance_json(obj), ensure_ascii=False, separators=(",", ":"))
    else:
        raise SpeechError(f"cannot export timings as {path.suffix!r}; expected .TextGrid, .json or .dat")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise SpeechError(f"cannot write {path}: {exc.strerror or exc}") from None
    return path
