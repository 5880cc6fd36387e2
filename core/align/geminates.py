"""A sound said once where one word ends and the next begins with it ("this skirt", "Carl lives"): the two copies
the dictionary gives it are one stretch of sound, given almost whole to the word hand labels give it to."""

from __future__ import annotations

from typing import Sequence

from .sphinx import Segment

# where two copies meet, nothing in the sound marks a boundary, so any split the aligner makes is arbitrary. Hand
# labels (TIMIT) mark one phone and give it to one word: on the tuning speakers a sibilant to the word before (4 of
# 4: "results start", "famous sculpture"), a nasal or l to the word after (3 of 3: "and notoriety", "Carl lives")
TO_FIRST = frozenset("s z sh zh".split())
TO_SECOND = frozenset("m n ng l".split())
KEEP = 0.01     # s: what the other word keeps of it (fine.MIN_PHONE: every word has phones and a duration)


def join_geminates(segs: Sequence[Segment]) -> list[Segment]:
    """Move the boundary between two copies of a sibilant, nasal or l in adjacent words to KEEP from the end of the
    pair (sibilants) or from its start (nasals, l)."""
    out = list(segs)
    for k in range(1, len(out)):
        a, b = out[k - 1], out[k]
        if a.phone != b.phone or a.word is None or b.word is None or a.word == b.word:
            continue
        if b.end - a.start < 3 * KEEP:
            continue
        if a.phone in TO_FIRST:
            cut = b.end - KEEP
        elif a.phone in TO_SECOND:
            cut = a.start + KEEP
        else:
            continue
        out[k - 1] = Segment(a.phone, a.start, cut, a.word)
        out[k] = Segment(b.phone, cut, b.end, b.word)
    return out
