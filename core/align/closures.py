"""A stop's silent closure belongs to the stop: the phones either side end where the silence starts and start where
it ends (an unreleased k or d before "the": the aligner lets the weak dh take the silence)."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .fine import MIN_PHONE, FineFrames
from .pauses import QUIET
from .sphinx import Segment

STOPS = frozenset("b d g k p t".split())
# s: a quiet run this long inside the phone next to a stop is the stop's closure (tuning speakers: 2.5–25 ms alike;
# onset median 5.1 → 4.8 ms, p90 27.9 → 27.2 ms, boundaries within 20 ms 86.5 → 86.9 %; check speakers unchanged)
MIN_RUN = 0.015


def _quiet_run(quiet: np.ndarray, k0: int, k1: int, forward: bool) -> int:
    """How many frames from k0 (forward) or back from k1 - 1 are quiet, within k0..k1."""
    q = quiet[k0:k1] if forward else quiet[k0:k1][::-1]
    loud = np.flatnonzero(~q)
    return int(loud[0]) if loud.size else q.size


def own_closures(segs: Sequence[Segment], ff: FineFrames) -> list[Segment]:
    """Where a phone next to a stop reaches into a quiet run of at least MIN_RUN at their boundary, the boundary
    moves to the run's far end (each phone keeps at least MIN_PHONE); labels and words stay."""
    out = list(segs)
    if ff.energy.size == 0:
        return out
    quiet = ~ff.loud(QUIET)          # frames quiet as a pause
    for k in range(1, len(out)):
        a, b = out[k - 1], out[k]
        if a.word is None or b.word is None or (a.phone in STOPS) == (b.phone in STOPS):
            continue
        if a.phone in STOPS:        # the phone after the stop starts in silence: start it where the sound starts
            k0, k1 = max(ff.frame(b.start), 0), min(ff.frame(b.end - MIN_PHONE), quiet.size)
            if k1 <= k0:
                continue
            t = min(float(ff.time(k0 + _quiet_run(quiet, k0, k1, True))), b.end - MIN_PHONE)
            if t - b.start < MIN_RUN:
                continue
        else:                       # the phone before the stop ends in silence: end it where the silence starts
            k0, k1 = max(ff.frame(a.start + MIN_PHONE), 0), min(ff.frame(a.end), quiet.size)
            if k1 <= k0:
                continue
            t = max(float(ff.time(k1 - _quiet_run(quiet, k0, k1, False))), a.start + MIN_PHONE)
            if a.end - t < MIN_RUN:
                continue
        out[k - 1] = Segment(a.phone, a.start, t, a.word)
        out[k] = Segment(b.phone, t, b.end, b.word)
    return out
