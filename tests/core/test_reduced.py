"""Reduced vowels shown by how they sound (core/align/reduced.py)."""

import numpy as np

from expressive_speech.core.align import fine, reduced
from expressive_speech.core.align.sphinx import Segment

SR = 16000


def _tone(seconds: float, freq: float) -> np.ndarray:
    t = np.arange(int(round(seconds * SR))) / SR
    return (0.3 * np.sin(2 * np.pi * freq * t) + 0.1 * np.sin(2 * np.pi * 2 * freq * t)).astype(np.float32)


def _line(parts):
    x = np.concatenate([_tone(d, f) for _, d, f in parts])
    segs, t = [], 0.0
    for k, (ph, d, _) in enumerate(parts):
        segs.append(Segment(ph, t, t + d, k))
        t += d
    return x, segs


def test_a_short_schwa_that_sounds_front_is_shown_as_ih_and_one_that_sounds_open_stays():
    x, segs = _line([("iy", 0.12, 2400.0), ("ah", 0.04, 2400.0), ("aa", 0.12, 700.0), ("ah", 0.04, 700.0),
                     ("ah", 0.1, 2400.0)])
    out = reduced.choose(segs, fine.fine_frames(x, SR))
    assert [s.phone for s in out] == ["iy", "ih", "aa", "ah", "ah"]   # the long ah is no reduced vowel
    assert [(s.start, s.end, s.word) for s in out] == [(s.start, s.end, s.word) for s in segs]


def test_a_line_without_both_kinds_of_vowel_is_left_alone():
    x, segs = _line([("iy", 0.12, 2400.0), ("ah", 0.04, 2400.0), ("s", 0.1, 5000.0)])
    assert reduced.choose(segs, fine.fine_frames(x, SR)) == segs
