"""Reduced vowels shown by how they sound: a short schwa (PocketSphinx's ``ah``) that sounds more like the
speaker's own front vowels in the line than like their open ones becomes ``ih`` (TIMIT's high schwa, ix), whose
mouth is the front one. CMUdict writes nearly every unstressed vowel as AH; hand labels give many of them ix."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .fine import FineFrames
from .sphinx import Segment

SHORT = 0.06            # s: an ``ah`` shorter than this may be reduced; longer ones are left as they are
FRONT = frozenset({"iy", "ih", "ey", "eh"})
OPEN = frozenset({"aa", "ae", "ah", "ao", "aw", "ay"})
MIN_FRONT = 0.04        # s: front vowels at least this long, open ones at least SHORT, make the speaker's means


def _middle(ff: FineFrames, s: Segment) -> np.ndarray:
    """Mean cepstrum of the middle half of a segment."""
    a = max(ff.frame(s.start + 0.25 * (s.end - s.start)), 0)
    b = min(max(ff.frame(s.start + 0.75 * (s.end - s.start)) + 1, a + 1), ff.ceps.shape[0])
    return ff.ceps[a:b].mean(axis=0) if b > a else np.zeros(ff.ceps.shape[1], np.float32)


def choose(segs: Sequence[Segment], ff: FineFrames) -> list[Segment]:
    """Each short ``ah`` relabelled ``ih`` where its middle is nearer the line's mean front vowel than its mean
    open vowel; times and words unchanged (a line without both kinds of vowel is left alone)."""
    out = list(segs)
    if ff.ceps.shape[0] == 0:
        return out
    front = [_middle(ff, s) for s in segs if s.phone in FRONT and s.end - s.start >= MIN_FRONT]
    open_ = [_middle(ff, s) for s in segs if s.phone in OPEN and s.end - s.start >= SHORT]
    if not front or not open_:
        return out
    f, o = np.mean(front, axis=0), np.mean(open_, axis=0)
    for k, s in enumerate(segs):
        if s.phone == "ah" and s.end - s.start < SHORT:
            m = _middle(ff, s)
            if np.linalg.norm(m - f) < np.linalg.norm(m - o):
                out[k] = Segment("ih", s.start, s.end, s.word)
    return out
