"""A stop's silent closure belongs to the stop, not to the phones either side (core/align/closures.py)."""

import numpy as np

from expressive_speech.core.align.closures import own_closures
from expressive_speech.core.align.fine import RATE, fine_frames
from expressive_speech.core.align.sphinx import Segment


def _audio(silence: tuple[float, float]) -> np.ndarray:
    # 0.5 s of a voiced sound with a silent closure in it
    t = np.arange(int(0.5 * RATE)) / RATE
    x = (0.3 * np.sin(2 * np.pi * 180 * t) + 0.1 * np.sin(2 * np.pi * 900 * t)).astype(np.float32)
    x[int(silence[0] * RATE):int(silence[1] * RATE)] = 0.0
    return x


def test_the_phone_after_a_stop_starts_where_its_closure_ends():
    # "like that": the aligner gave the k 10 ms and the dh the rest of the silence
    segs = [Segment("ay", 0.0, 0.2, 0), Segment("k", 0.2, 0.21, 0), Segment("dh", 0.21, 0.35, 1),
            Segment("ae", 0.35, 0.5, 1)]
    out = own_closures(segs, fine_frames(_audio((0.2, 0.29)), RATE))
    assert abs(out[2].start - 0.29) < 0.015 and out[1].end == out[2].start and out[1].start == 0.2
    assert [s.phone for s in out] == [s.phone for s in segs] and [s.word for s in out] == [s.word for s in segs]


def test_the_phone_before_a_stop_ends_where_its_closure_starts():
    segs = [Segment("ay", 0.0, 0.28, 0), Segment("t", 0.28, 0.31, 0), Segment("ae", 0.31, 0.5, 1)]
    out = own_closures(segs, fine_frames(_audio((0.22, 0.3)), RATE))
    assert abs(out[0].end - 0.22) < 0.015 and out[1].start == out[0].end and out[1].end == 0.31


def test_phones_that_do_not_reach_into_the_silence_stay():
    segs = [Segment("ay", 0.0, 0.2, 0), Segment("k", 0.2, 0.29, 0), Segment("dh", 0.29, 0.35, 1),
            Segment("ae", 0.35, 0.5, 1)]
    assert own_closures(segs, fine_frames(_audio((0.2, 0.29)), RATE)) == segs
    # no closure at all (a flap, an unreleased stop said through)
    segs = [Segment("ay", 0.0, 0.2, 0), Segment("d", 0.2, 0.21, 0), Segment("dh", 0.21, 0.44, 1),
            Segment("sil", 0.44, 0.5, None)]
    assert own_closures(segs, fine_frames(_audio((0.44, 0.5)), RATE)) == segs


def test_a_silence_longer_than_the_phone_leaves_it_its_minimum():
    segs = [Segment("ay", 0.0, 0.1, 0), Segment("k", 0.1, 0.11, 0), Segment("dh", 0.11, 0.14, 1),
            Segment("ae", 0.14, 0.5, 1)]
    out = own_closures(segs, fine_frames(_audio((0.1, 0.3)), RATE))
    assert all(s.end > s.start for s in out) and out[2].end == 0.14 and out[2].start < 0.14
