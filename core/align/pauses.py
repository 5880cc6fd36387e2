"""Pauses the first pass left out: a quiet stretch where one word meets the next, inside the phones either side
(vowels, strong fricatives and glides; not a stop's closure), becomes a silence of its own; so does the quiet
start (end) of a line whose first (last) phone the first pass stretched to the edge of the file."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .fine import FineFrames
from .sphinx import Segment

# phones whose own span is never searched: a stop's quiet part is its closure; a weak fricative, a nasal murmur or
# a dark l can be as quiet as a pause (on the tuning speakers a pause cut into th- and f-initial words and an l)
QUIET_PHONES = frozenset("b d g k p t dx ch jh f th v dh hh l m n ng".split())
# … but an h (a word's aspirated start or a chosen "hh w" variant) that the first pass stretched over a pause is
# searched too, for frames as quiet as the line's floor (QUIET_H of the way to its speech level)
HUSH_PHONES = frozenset({"hh"})
# (tuning speakers: "start when" as "… t hh w …" with the hh over a 130 ms pause, onset 159 → 59 ms off; viseme
# agreement +0.1 points, 0.03–0.15 alike)
QUIET_H = 0.08
# frames below this share of the way from the line's floor to its speech level are quiet (tuning speakers: 0.2 and
# 0.3 each place a few boundaries worse); quiet runs of MIN_PAUSE s or more become pauses (0.03–0.1 tried)
QUIET = 0.25
MIN_PAUSE = 0.04
KEEP = 0.02             # s: what each phone keeps of its own either side of the pause


def insert_pauses(segs: Sequence[Segment], ff: FineFrames) -> list[Segment]:
    """Between two phones of different words, the longest quiet run of at least MIN_PAUSE inside them (a stop
    keeps its span) becomes a ``sil``; each phone keeps at least KEEP."""
    out = list(segs)
    if ff.energy.size == 0:
        return out
    quiet = ~ff.loud(QUIET)
    hush = ~ff.loud(QUIET_H)
    k = 1
    while k < len(out):
        a, b = out[k - 1], out[k]
        if a.phone == "sil" or b.phone == "sil" or a.word is None or b.word is None or a.word == b.word:
            k += 1
            continue
        lo = a.end if a.phone in QUIET_PHONES - HUSH_PHONES else a.start + KEEP
        hi = b.start if b.phone in QUIET_PHONES - HUSH_PHONES else b.end - KEEP
        mask = quiet
        for seg in (a, b):
            if seg.phone in HUSH_PHONES:
                mask = mask.copy()
                k0, k1 = max(ff.frame(seg.start), 0), max(ff.frame(seg.end) + 1, 0)
                mask[k0:k1] &= hush[k0:k1]
        run = _longest(mask, ff, lo, hi)
        if run is None or run[1] - run[0] < MIN_PAUSE:
            k += 1
            continue
        s, e = run
        out[k - 1:k + 1] = [Segment(a.phone, a.start, s, a.word), Segment("sil", s, e, None),
                            Segment(b.phone, e, b.end, b.word)]
        k += 2
    return out


def edge_silences(segs: Sequence[Segment], ff: FineFrames) -> list[Segment]:
    """A first phone that starts at the file's start (a last one that ends at its end) over quiet frames: the
    quiet part before the first loud frame (after the last) becomes a ``sil`` when it is at least MIN_PAUSE long
    (in a hum or a room's rumble the first pass took the quiet lead-in for an initial stop's closure)."""
    out = list(segs)
    if not out or ff.energy.size == 0:
        return out
    loud = np.flatnonzero(ff.loud(QUIET))
    if loud.size == 0:
        return out
    first = out[0]
    if first.phone != "sil" and first.word is not None and first.start <= 0.0:
        t = min(float(ff.time(loud[0])), first.end - KEEP)
        if t - first.start >= MIN_PAUSE:
            out[:1] = [Segment("sil", first.start, t, None), Segment(first.phone, t, first.end, first.word)]
    last = out[-1]
    if last.phone != "sil" and last.word is not None:      # the first pass's segments reach the file's end
        t = max(float(ff.time(loud[-1])), last.start + KEEP)
        if last.end - t >= MIN_PAUSE:
            out[-1:] = [Segment(last.phone, last.start, t, last.word), Segment("sil", t, last.end, None)]
    return out


def _longest(quiet: np.ndarray, ff: FineFrames, lo: float, hi: float) -> tuple[float, float] | None:
    """(start, end) in s of the longest run of quiet frames whose centres lie in lo..hi."""
    k0, k1 = max(ff.frame(lo), 0), min(ff.frame(hi), quiet.size - 1)
    if k1 - k0 < 2:
        return None
    q = quiet[k0:k1 + 1]
    d = np.diff(np.concatenate(([0], q.astype(np.int8), [0])))
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    if starts.size == 0:
        return None
    j = int(np.argmax(ends - starts))
    s, e = float(ff.time(k0 + starts[j])), float(ff.time(k0 + ends[j] - 1))
    return max(s, lo), min(e, hi)
