"""A sound said once where one word ends and the next begins with it ("this skirt", "Carl lives", "Gus saw"): the
two copies the dictionary gives it are one stretch of sound, given almost whole to the word hand labels give it to."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .fine import FineFrames
from .placement import VOWELS
from .sphinx import Segment

# sounds that are one stretch when said twice: fricatives, nasals, liquids and glides (two stops have two releases:
# "not to" keeps both)
SHARED = frozenset("f v th dh s z sh zh m n ng l r w y hh".split())
# one sibilant although the dictionary voices one copy: a z devoices before s ("his scalp")
SAME = {"z": "s", "zh": "sh"}
SIBILANTS = frozenset("s z sh zh".split())
STOPS = frozenset("t d".split())
# dB: a stop between two copies of a sibilant with no frame this far below the stretch's median energy has no
# closure: it was not said ("just saw" → "jus' saw"), and the sibilant is one stretch
CLOSURE_DIP = 10.0
KEEP = 0.01     # s: what the other word keeps of it (fine.MIN_PHONE: every word has phones and a duration)

# Hand labels (TIMIT) mark the stretch once. Before a vowel of the second word they give it to both words, so that
# word starts where the stretch starts (6 of 6 in the human set: "and notoriety", "Carl lives", "assume moisture",
# "are right", "Gus saw", "just saw"); before a consonant of the second word (an s-cluster: "results start",
# "this skirt", "this study", "famous sculpture", "his scalp") they give it to the word before (5 of 5).


def _same(a: str, b: str) -> bool:
    return a in SHARED and SAME.get(a, a) == SAME.get(b, b)


def _no_closure(ff: FineFrames, stop: Segment, start: float, end: float) -> bool:
    e = ff.energy[max(ff.frame(start), 0):ff.frame(end) + 1]
    inner = ff.energy[max(ff.frame(stop.start + KEEP / 2), 0):ff.frame(stop.end - KEEP / 2) + 1]
    return e.size > 0 and inner.size > 0 and float(inner.min()) > float(np.median(e)) - CLOSURE_DIP


def join_geminates(segs: Sequence[Segment], ff: FineFrames | None = None) -> list[Segment]:
    """Move the boundary between two copies of a shared sound in adjacent words to KEEP from the end of the pair
    (the second word goes on with a consonant) or from its start (with a vowel). With the recording's fine frames,
    a stop between two copies of a sibilant that shows no closure joins them too."""
    out = list(segs)
    for k in range(1, len(out)):
        a, b = out[k - 1], out[k]
        if a.word is None or b.word is None or a.word == b.word:
            continue
        stop = None
        if ff is not None and k >= 2 and out[k - 2].word == a.word and a.phone in STOPS \
                and out[k - 2].phone in SIBILANTS and _same(out[k - 2].phone, b.phone) \
                and _no_closure(ff, a, out[k - 2].start, b.end):
            stop, a = a, out[k - 2]
        if not _same(a.phone, b.phone) or b.end - a.start < (4 if stop else 3) * KEEP:
            continue
        after = out[k + 1] if k + 1 < len(out) and out[k + 1].word == b.word else None
        if after is not None and after.phone not in VOWELS:
            if stop is not None:
                continue
            cut = b.end - KEEP
        else:
            cut = a.start + (2 if stop else 1) * KEEP
        if stop is not None:
            out[k - 2] = Segment(a.phone, a.start, a.start + KEEP, a.word)
            out[k - 1] = Segment(stop.phone, a.start + KEEP, cut, stop.word)
        else:
            out[k - 1] = Segment(a.phone, a.start, cut, a.word)
        out[k] = Segment(b.phone, cut, b.end, b.word)
    return out
