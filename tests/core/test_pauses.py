"""Pauses the first pass left out, found at word boundaries (core/align/pauses.py)."""

import numpy as np

from expressive_speech.core.align import fine, pauses
from expressive_speech.core.align.english import refine
from expressive_speech.core.align.sphinx import Segment

SR = 16000


def _audio(parts) -> np.ndarray:
    """(seconds, amplitude) pieces of a 300 Hz voice-like tone over faint noise."""
    rng = np.random.default_rng(1)
    out = []
    for d, amp in parts:
        t = np.arange(int(round(d * SR))) / SR
        out.append(amp * (np.sin(2 * np.pi * 300 * t) + 0.4 * np.sin(2 * np.pi * 900 * t)) + rng.normal(0, 1e-4, t.size))
    return np.concatenate(out).astype(np.float32)


# silence, a vowel, a 120 ms pause, a vowel, silence; the first pass gave the pause to the first word's vowel
X = _audio([(0.2, 0.0), (0.3, 0.3), (0.12, 0.0), (0.3, 0.3), (0.2, 0.0)])
SEGS = [Segment("sil", 0.0, 0.2, None), Segment("aa", 0.2, 0.62, 0), Segment("iy", 0.62, 0.92, 1),
        Segment("sil", 0.92, 1.12, None)]


def test_a_quiet_stretch_between_two_words_becomes_a_pause():
    out = pauses.insert_pauses(SEGS, fine.fine_frames(X, SR))
    assert [s.phone for s in out] == ["sil", "aa", "sil", "iy", "sil"]
    assert abs(out[2].start - 0.5) < 0.015 and abs(out[2].end - 0.62) < 0.015   # the fine stage then sharpens them
    assert [s.word for s in out] == [None, 0, None, 1, None]
    assert all(a.end == b.start for a, b in zip(out, out[1:]))


def test_the_refined_line_is_silent_between_the_words():
    out = refine(X, SR, SEGS)
    assert [s.phone for s in out] == ["sil", "aa", "sil", "iy", "sil"], out
    assert abs(out[2].start - 0.5) < 0.015 and abs(out[3].start - 0.62) < 0.015, out


def test_a_stops_closure_and_a_phone_within_one_word_are_no_pause():
    ff = fine.fine_frames(X, SR)
    stop = [SEGS[0], Segment("aa", 0.2, 0.5, 0), Segment("t", 0.5, 0.62, 0), Segment("iy", 0.62, 0.92, 1), SEGS[3]]
    assert pauses.insert_pauses(stop, ff) == stop
    one_word = [SEGS[0], Segment("aa", 0.2, 0.62, 0), Segment("iy", 0.62, 0.92, 0), SEGS[3]]
    assert pauses.insert_pauses(one_word, ff) == one_word


def test_an_h_stretched_over_a_pause_gives_the_pause_back():
    # "… t | hh w …": the first pass gave the whole 120 ms pause to the next word's h
    segs = [Segment("sil", 0.0, 0.2, None), Segment("aa", 0.2, 0.5, 0), Segment("hh", 0.5, 0.64, 1),
            Segment("iy", 0.64, 0.92, 1), Segment("sil", 0.92, 1.12, None)]
    x = _audio([(0.2, 0.0), (0.3, 0.3), (0.12, 0.0), (0.02, 0.02), (0.28, 0.3), (0.2, 0.0)])
    out = pauses.insert_pauses(segs, fine.fine_frames(x, SR))
    assert [s.phone for s in out] == ["sil", "aa", "sil", "hh", "iy", "sil"], out
    assert abs(out[2].start - 0.5) < 0.015 and out[2].end > 0.6, out
    assert out[3].end - out[3].start >= pauses.KEEP - 1e-9


def test_an_h_as_loud_as_speech_is_not_a_pause():
    segs = [Segment("sil", 0.0, 0.2, None), Segment("aa", 0.2, 0.5, 0), Segment("hh", 0.5, 0.62, 1),
            Segment("iy", 0.62, 0.92, 1), Segment("sil", 0.92, 1.12, None)]
    x = _audio([(0.2, 0.0), (0.3, 0.3), (0.12, 0.05), (0.3, 0.3), (0.2, 0.0)])
    assert [s.phone for s in pauses.insert_pauses(segs, fine.fine_frames(x, SR))] == [s.phone for s in segs]


def test_a_quiet_lead_in_and_tail_given_to_the_edge_phones_become_silences():
    # a hum-like lead-in the first pass took for the first word's stop closure, and a tail the last vowel kept
    segs = [Segment("d", 0.0, 0.25, 0), Segment("aa", 0.25, 0.5, 0), Segment("iy", 0.5, 1.12, 1)]
    out = pauses.edge_silences(segs, fine.fine_frames(X, SR))
    assert [s.phone for s in out] == ["sil", "d", "aa", "iy", "sil"]
    assert abs(out[1].start - 0.2) < 0.015 and abs(out[-1].start - 0.92) < 0.015
    assert [s.word for s in out] == [None, 0, 0, 1, None] and all(a.end == b.start for a, b in zip(out, out[1:]))
    # a line that is loud from its first frame to its last keeps its edges
    loud = _audio([(0.5, 0.3)])
    segs = [Segment("aa", 0.0, 0.25, 0), Segment("iy", 0.25, 0.5, 1)]
    assert pauses.edge_silences(segs, fine.fine_frames(loud, SR)) == segs
