"""Timings + script → Utterance: the file's phone times kept, each phone given to the script word around it."""

from __future__ import annotations

import bisect
import difflib
import re
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..audio import read_audio
from ..errors import BackendError
from ..phonemes import PhoneSet
from ..script import Script, parse
from ..utterance import Phone, Utterance, WordTiming
from .readers import read_timings
from .timings import PLACEHOLDER_WORD, Timings


def _norm(word: str) -> str:
    return re.sub(r"[^\w']", "", word.lower())


def script_for(timings: Timings, text: str | None) -> Script:
    """The script to animate: the given tagged text, else the file's words (with their emotions from our JSON)."""
    if text is not None and text.strip():
        return parse(text)
    if timings.words:
        if timings.emotions:
            parts, last = [], ("neutral", 0.0)
            for (word, _, _), (emotion, weight) in zip(timings.words, timings.emotions):
                if (emotion, weight) != last:
                    parts.append(f"<{emotion}*{weight:g}>" if emotion != "neutral" else "<neutral>")
                    last = (emotion, weight)
                parts.append(word.replace("<", "").replace(">", "") + " ")
            return parse("".join(parts).strip())
        return parse(" ".join(w.replace("<", "").replace(">", "") for w, _, _ in timings.words))
    runs = _speech_runs(timings)
    return parse(" ".join(PLACEHOLDER_WORD for _ in runs) or PLACEHOLDER_WORD)


def _speech_runs(timings: Timings) -> list[tuple[float, float]]:
    runs: list[list[float]] = []
    for pid, _, s, e, _ in timings.phones:
        if pid == "sil":
            continue
        if runs and s - runs[-1][1] < 1e-6:
            runs[-1][1] = e
        else:
            runs.append([s, e])
    return [(a, b) for a, b in runs]


def _word_spans(timings: Timings, script: Script) -> list[tuple[float, float]]:
    """Times of the script's words: the file's words matched by spelling, else spread over the speech."""
    n = len(script.words)
    if timings.words:
        ours = [_norm(w.text) for w in script.words]
        theirs = [_norm(w) for w, _, _ in timings.words]
        spans: list[tuple[float, float] | None] = [None] * n
        sm = difflib.SequenceMatcher(a=ours, b=theirs, autojunk=False)
        for tag, i1, i2, j1, j2 in sm.get_opcodes():
            if tag == "equal" or (tag == "replace" and i2 - i1 == j2 - j1):
                for k in range(i2 - i1):
                    spans[i1 + k] = timings.words[j1 + k][1:]
            elif tag == "replace":
                a, b = timings.words[j1][1], timings.words[j2 - 1][2]
                edges = np.linspace(a, b, i2 - i1 + 1)
                for k in range(i2 - i1):
                    spans[i1 + k] = (float(edges[k]), float(edges[k + 1]))
        # words the file lacks: zero length, between their neighbours
        prev = 0.0
        for i in range(n):
            if spans[i] is None:
                spans[i] = (prev, prev)
            prev = spans[i][1]
        return spans  # type: ignore[return-value]
    runs = _speech_runs(timings) or [(0.0, timings.duration)]
    total = sum(b - a for a, b in runs)
    lengths = np.array([max(len(w.text), 1) for w in script.words], float)
    cuts = np.concatenate(([0.0], np.cumsum(lengths) / lengths.sum())) * total
    starts = np.array([a for a, _ in runs])
    offsets = np.concatenate(([0.0], np.cumsum([b - a for a, b in runs])))

    def at(x: float) -> float:
        k = min(int(np.searchsorted(offsets, x, side="right")) - 1, len(runs) - 1)
        return float(starts[k] + (x - offsets[k]))

    out = []
    for i in range(n):
        s = at(cuts[i])
        e = at(cuts[i + 1] - 1e-9) if cuts[i + 1] > cuts[i] else s
        out.append((s, max(e, s)))
    return out


def _pronounced(script: Script, spans, phoneset: PhoneSet, language: str) -> list[tuple]:
    """A words-only file's phones: each word pronounced by eSpeak (phonemizer), its phones spread over the word's
    span in proportion to their inherent durations. BackendError when the words cannot be pronounced."""
    from ..speech.espeak import voice_language
    from ..speech.phonemize import phonemize_words

    units = phonemize_words([w.text for w in script.words], voice_language(language))
    phones = []
    for (start, end), word_units in zip(spans, units):
        parts = []
        for unit in word_units:
            split, stress, _ = phoneset.split_ipa(unit)
            parts += [(pid, ipa, stress if phoneset.is_vowel(pid) else None, phoneset.durations.get(pid, 0.08))
                      for pid, ipa in split]
        total = sum(d for *_, d in parts)
        if end <= start or total <= 0:
            continue
        t = start
        for pid, ipa, stress, d in parts:
            phones.append((pid, ipa, t, t + (end - start) * d / total, stress))
            t = phones[-1][3]
    return phones


def _mismatch(timings: Timings, script: Script) -> str | None:
    """A warning when the script's words are not the timing file's words (typed text for another file)."""
    ours = [_norm(w.text) for w in script.words]
    theirs = [_norm(w) for w, _, _ in timings.words]
    if not theirs or ours == theirs:
        return None
    sm = difflib.SequenceMatcher(a=ours, b=theirs, autojunk=False)
    diff = [op for op in sm.get_opcodes() if op[0] != "equal"]
    _, i1, i2, j1, j2 = diff[0]
    typed = " ".join(w.text for w in script.words[i1:i2]) or "nothing"
    filed = " ".join(w for w, _, _ in timings.words[j1:j2]) or "nothing"
    differ = sum(max(i2 - i1, j2 - j1) for _, i1, i2, j1, j2 in diff)
    return (f"the text does not match the timing file's words ({differ} of {max(len(ours), len(theirs))} differ, "
            f"first: typed {typed[:40]!r}, file {filed[:40]!r}); the file's times go to the nearest typed words")


def build_timed_utterance(timings: Timings, script: Script, *, samples: np.ndarray | None = None,
                          sample_rate: int = 0, voice: str = "timings", phoneset: PhoneSet | None = None,
                          language: str = "en-us") -> Utterance:
    """Timings + script → Utterance: phones keep the file's times; each phone belongs to the word around it.

    A words-only file (no phone tier) gets each word's phones pronounced in ``language`` (needs ``phoneset``)."""
    spans = _word_spans(timings, script)
    warnings = list(timings.warnings)
    mismatch = _mismatch(timings, script)
    if mismatch:
        warnings.append(mismatch)
    if not timings.phones and timings.words:
        try:
            if phoneset is None:
                raise BackendError("no phone set")
            pronounced = _pronounced(script, spans, phoneset, language)
            timings = replace(timings, phones=pronounced)
            warnings.append("the timing file has words but no phones: each word's phones are eSpeak's "
                            f"pronunciation ({language}) spread over the word's time")
        except BackendError as exc:
            warnings.append(f"the timing file has words but no phones, and they cannot be pronounced ({exc}): "
                            "the mouth stays at rest")
    starts = [s for s, _ in spans]
    duration = max(timings.duration, timings.phones[-1][3] if timings.phones else 0.0, spans[-1][1] if spans else 0.0)
    if samples is not None and sample_rate:
        duration = max(duration, samples.size / sample_rate)
    phones: list[Phone] = []
    cursor = 0.0
    for pid, label, s, e, stress in timings.phones:
        if s > cursor + 1e-6:
            phones.append(Phone("sil", "", cursor, s, None))
        word = None
        if pid != "sil" and spans:
            mid = 0.5 * (s + e)
            k = max(bisect.bisect_right(starts, mid + 1e-9) - 1, 0)
            word = k
        phones.append(Phone(pid, label, s, e, word, stress))
        cursor = max(cursor, e)
    if duration > cursor + 1e-6:
        phones.append(Phone("sil", "", cursor, duration, None))
    if not timings.phones:  # words only: each word one fallback-free closed/open cycle is not known; rest mouth
        phones = [Phone("sil", "", 0.0, duration, None)]
    merged: list[Phone] = []
    for p in phones:
        if merged and p.phone == "sil" and merged[-1].phone == "sil":
            last = merged.pop()
            p = Phone("sil", "", last.start, p.end, None)
        merged.append(p)
    words = tuple(WordTiming(i, w.text, s, e) for i, (w, (s, e)) in enumerate(zip(script.words, spans)))
    pauses = tuple((p.start, p.end) for p in merged if p.phone == "sil")
    audio = np.zeros(0, np.float32) if samples is None else samples
    return Utterance(script.text, audio, sample_rate if samples is not None else 0, duration, tuple(merged), words,
                     pauses, voice, 0, 0, "timings", tuple(warnings))


def utterance_for_script(path: str | Path, script: Script, phoneset: PhoneSet, *, audio: str | Path | None = None,
                         fps: float = 24.0, language: str = "en-us") -> Utterance:
    """The timings backend: a timing file (and optionally its audio, kept as the sound) for a parsed script;
    ``language`` pronounces a words-only file."""
    return _from_file(read_timings(path, phoneset, fps), script, path, audio, phoneset, language)


def load(path: str | Path, phoneset: PhoneSet, text: str | None = None, *, audio: str | Path | None = None,
         fps: float = 24.0, language: str = "en-us") -> tuple[Script, Utterance]:
    """(Script, Utterance) from a timing file; ``text`` is optional when the file carries words."""
    timings = read_timings(path, phoneset, fps)
    script = script_for(timings, text)
    return script, _from_file(timings, script, path, audio, phoneset, language)


def _from_file(timings: Timings, script: Script, path: str | Path, audio: str | Path | None, phoneset: PhoneSet,
               language: str) -> Utterance:
    samples, sr = (None, 0) if audio is None else read_audio(audio)
    return build_timed_utterance(timings, script, samples=samples, sample_rate=sr, voice=f"timings:{Path(path).name}",
                                 phoneset=phoneset, language=language)
