"""How far to trust an English alignment, calibrated on human speech (TIMIT, correct and wrong transcripts):
per-word confidence from PocketSphinx's acoustic score, a line that may not match, speech left uncovered."""

from __future__ import annotations

import numpy as np

from .sphinx import FirstPass

# a word's acoustic score per frame (log base 1.0001, 0 = the best the search saw) maps to confidence
# 1 + score / CONF_SPAN: below 0.25 is a score under -70 per frame. On correct human transcripts 7 % of word
# onsets are > 50 ms off; of the words under -70 half are (few are flagged: 4 of 642)
CONF_SPAN = 93.0
# the line's score per frame over its speech span (words and the pauses between them) this far below its
# median word's says part of the audio is forced onto words that do not say it (a dropped clause stretches its
# neighbours): correct human lines −6.2 at worst of 80, dropped clauses mostly −8 … −60; eSpeak's voices ±5
STRETCHED = -8.0
# … or this low in itself (correct human lines −9 … −25, eSpeak's voices −26 … −31, another sentence −43 …)
MISMATCH_SCORE = -40.0
# a stretch the aligner filled with silence scoring below this per frame is speech (real pauses: −1 … −12;
# speech left out of the transcript: −30 … −150) …
SPEECH_IN_SILENCE = -30.0
# … and this much of it in all says the transcript leaves speech out (correct lines: at most 0.24 s)
UNCOVERED = 0.30
MERGE_GAP = 0.30     # s: uncovered stretches closer than this are reported as one range


def word_confidence(n_words: int, scores: dict[int, float]) -> list[float]:
    """0–1 per script word from its score per frame; a word the aligner did not score (no phones) gets 0."""
    return [float(np.clip(1.0 + scores[i] / CONF_SPAN, 0.0, 1.0)) if i in scores else 0.0 for i in range(n_words)]


def line_score(fp: FirstPass) -> float:
    """Score per frame from the first word's start to the last word's end, pauses in between included."""
    spans: dict[int, list[float]] = {}
    for s in fp.segments:
        if s.word is not None:
            spans.setdefault(s.word, []).append(s.end - s.start)
    if not spans:
        return float("-inf")
    first = min(s.start for s in fp.segments if s.word is not None)
    last = max(s.end for s in fp.segments if s.word is not None)
    total = sum(fp.scores.get(w, 0.0) * sum(d) for w, d in spans.items())
    seconds = sum(sum(d) for d in spans.values())
    for a, b, score in fp.silences:
        a, b = max(a, first), min(b, last)
        if b > a:
            total += score * (b - a)
            seconds += b - a
    return total / max(seconds, 1e-9)


def uncovered(fp: FirstPass) -> list[tuple[float, float]]:
    """Ranges (s) of speech the transcript does not cover: stretches aligned as silence that score as speech."""
    bad = sorted((a, b) for a, b, score in fp.silences if score < SPEECH_IN_SILENCE and b - a >= 0.05)
    out: list[list[float]] = []
    for a, b in bad:
        if out and a - out[-1][1] < MERGE_GAP:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    if sum(b - a for a, b in out) < UNCOVERED:
        return []
    return [(float(a), float(b)) for a, b in out]


def coverage_warning(ranges: list[tuple[float, float]], duration: float) -> str:
    """The plain statement that the transcript covers only part of the audio, with where the rest is."""
    listed = ", ".join(f"{a:.2f}–{b:.2f} s" for a, b in ranges[:8])
    more = f" and {len(ranges) - 8} more" if len(ranges) > 8 else ""
    total = sum(b - a for a, b in ranges)
    return (f"the transcript covers only part of the audio: {total:.1f} s of the {duration:.1f} s are speech "
            f"that is not in it, at {listed}{more}; add those words to the transcript or cut them from the audio")


def line_warnings(words, conf: list[float], fp: FirstPass, duration: float, threshold: float) -> list[str]:
    """The warnings of an aligned line, worded as the eSpeak-reference aligner's: a transcript that may not
    match, the speech it leaves out, else the words likely off."""
    out: list[str] = []
    low = [(w, c) for w, c in zip(words, conf) if c < threshold]
    gaps = uncovered(fp)
    score = line_score(fp)
    median = float(np.median(list(fp.scores.values()))) if fp.scores else 0.0
    if score < MISMATCH_SCORE or score - median < STRETCHED or gaps:
        out.append(f"the transcript may not match the audio: {len(low)} of {len(words)} words aligned "
                   f"with low confidence (below {threshold:g}); check the text")
        if gaps:
            out.append(coverage_warning(gaps, duration))
    elif low:
        listed = ", ".join(f"{w.text!r} at {w.start:.2f} s ({c:.2f})" for w, c in low[:12])
        more = f" and {len(low) - 12} more" if len(low) > 12 else ""
        out.append(f"{len(low)} word(s) aligned with low confidence: {listed}{more}")
    return out
