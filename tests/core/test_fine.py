"""Boundaries on a 2.5 ms hop (core/align/fine.py): onsets and ends at silences, transition offsets, snapping."""

import numpy as np
import pytest

from expressive_speech.core.align import fine
from expressive_speech.core.align.sphinx import Segment

SR = 16000


def _tone(seconds: float, freq: float, level: float = 0.3) -> np.ndarray:
    t = np.arange(int(seconds * SR)) / SR
    return (level * np.sin(2 * np.pi * freq * t)).astype(np.float32)


def _quiet(seconds: float) -> np.ndarray:
    return np.random.default_rng(1).normal(0, 1e-4, int(seconds * SR)).astype(np.float32)


def test_speech_after_and_before_a_silence_is_placed_by_its_energy():
    x = np.concatenate([_quiet(0.4), _tone(0.3, 220), _quiet(0.4)])
    segs = [Segment("sil", 0.0, 0.36, None), Segment("aa", 0.36, 0.74, 0), Segment("sil", 0.74, 1.1, None)]
    out = fine.refine_boundaries(segs, fine.fine_frames(x, SR))
    assert out[1].start == pytest.approx(0.4, abs=0.01)
    assert out[2].start == pytest.approx(0.7, abs=0.01)
    assert [s.phone for s in out] == [s.phone for s in segs] and [s.word for s in out] == [s.word for s in segs]
    assert out[0].start == 0.0 and out[-1].end == segs[-1].end
    assert all(a.end == b.start for a, b in zip(out, out[1:]))


def test_a_line_that_fades_into_a_breath_ends_where_its_last_phone_falls_away():
    """The first pass ran the last phone 150 ms on over a faint tail (a breath, room noise) before the silence:
    the end is found from the phone's own peak, not from the tail's."""
    x = np.concatenate([_quiet(0.3), _tone(0.3, 220), _tone(0.15, 3000, 0.0005), _quiet(0.4)])
    segs = [Segment("sil", 0.0, 0.3, None), Segment("aa", 0.3, 0.75, 0), Segment("sil", 0.75, 1.15, None)]
    out = fine.refine_boundaries(segs, fine.fine_frames(x, SR))
    assert out[2].start == pytest.approx(0.6, abs=0.015), out


@pytest.mark.parametrize("start", [0.294, 0.314])
def test_a_boundary_between_phones_moves_to_the_spectral_change_nearby(start):
    noise = np.random.default_rng(2).normal(0, 0.1, int(0.6 * SR))
    low = np.convolve(noise, np.ones(16) / 4, "same")    # a dull sound, then a hiss from 0.3 s
    high = np.diff(noise, prepend=0.0)
    x = np.where(np.arange(noise.size) < int(0.3 * SR), low, high).astype(np.float32)
    assert ("l", "r") not in fine.TRANSITION_OFFSET
    segs = [Segment("l", 0.0, start, 0), Segment("r", start, 0.6, 0)]
    out = fine.refine_boundaries(segs, fine.fine_frames(x, SR))
    assert out[1].start == pytest.approx(0.3, abs=0.006)


def test_boundaries_never_leave_a_phone_empty():
    x = np.concatenate([_quiet(0.2), _tone(0.05, 200), _tone(0.02, 3000), _quiet(0.2)])
    segs = [Segment("sil", 0.0, 0.15, None), Segment("p", 0.15, 0.2, 0), Segment("ah", 0.2, 0.27, 0),
            Segment("sil", 0.27, 0.47, None)]
    out = fine.refine_boundaries(segs, fine.fine_frames(x, SR))
    assert all(s.end - s.start >= 0.005 - 1e-9 for s in out), out
    assert all(s.end - s.start >= fine.MIN_PHONE - 1e-9 for s in out if s.phone != "sil"), out


def test_short_audio_is_left_alone():
    segs = [Segment("sil", 0.0, 0.005, None), Segment("ah", 0.005, 0.01, 0)]
    out = fine.refine_boundaries(segs, fine.fine_frames(_tone(0.01, 200), SR))
    assert len(out) == 2 and out[-1].end == 0.01


def test_a_silence_shorter_than_a_frame_is_no_trouble():
    x = np.concatenate([_tone(0.2, 300), _quiet(0.002), _tone(0.2, 900)])
    segs = [Segment("aa", 0.0, 0.2, 0), Segment("sil", 0.2, 0.2015, None), Segment("iy", 0.2015, 0.402, 1)]
    out = fine.refine_boundaries(segs, fine.fine_frames(x, SR))
    assert [s.phone for s in out] == ["aa", "sil", "iy"] and out[-1].end == segs[-1].end


def test_the_segments_stay_in_order_whatever_their_lengths():
    rng = np.random.default_rng(5)
    x = rng.normal(0, 0.1, SR).astype(np.float32) * np.repeat(rng.uniform(0, 1, 50), SR // 50).astype(np.float32)
    labels = ["sil", "s", "ah", "sil", "w", "iy", "t", "sil", "m", "aa", "l", "sil"]
    for _ in range(20):
        cuts = np.sort(rng.uniform(0, 1, len(labels) - 1))
        edges = np.concatenate(([0.0], cuts, [1.0]))
        segs = [Segment(p, float(a), float(b), None if p == "sil" else 0) for p, a, b in zip(labels, edges, edges[1:])]
        out = fine.refine_boundaries(segs, fine.fine_frames(x, SR))
        assert all(s.end >= s.start for s in out), out
        assert out[0].start == 0.0 and out[-1].end == 1.0
