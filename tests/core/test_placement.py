"""Boundaries between two phones placed by the fitted linear scorer (core/align/placement.py)."""

import numpy as np
import pytest

from expressive_speech.core.align import fine, placement
from expressive_speech.core.align.sphinx import Segment

SR = 16000


def _dull_then_hiss(change: float, seconds: float = 0.6) -> np.ndarray:
    noise = np.random.default_rng(2).normal(0, 0.1, int(seconds * SR))
    low = np.convolve(noise, np.ones(16) / 4, "same")
    high = np.diff(noise, prepend=0.0)
    return np.where(np.arange(noise.size) < int(change * SR), low, high).astype(np.float32)


def test_the_weights_cover_every_kind_of_transition_and_feature():
    assert placement.WEIGHTS.shape == (len(placement.GROUPS), len(placement.FEATURES))
    assert (placement.WEIGHTS[:, placement.FEATURES.index("d2")] < 0).all()   # far candidates score less
    kinds = {placement.group(a, b) for a, b in [("aa", "iy"), ("aa", "l"), ("r", "iy"), ("n", "aa"), ("aa", "m"),
                                                ("l", "n"), ("aa", "s"), ("t", "aa"), ("s", "t")]}
    assert kinds == set(range(len(placement.GROUPS)))


@pytest.mark.parametrize("start", [0.285, 0.318])
def test_a_boundary_moves_to_where_one_sound_becomes_the_other(start):
    ff = fine.fine_frames(_dull_then_hiss(0.3), SR)
    labels = ["aa", "s", "sil"]
    out = placement.place(labels, np.array([0.0, start, 0.55]), 0.6, ff)
    assert out[1] == pytest.approx(0.3, abs=0.0075)
    assert out[0] == 0.0 and out[2] == 0.55   # the silence's boundary is the energy stages' business


def test_the_neighbour_likeness_peaks_at_the_change():
    ff = fine.fine_frames(_dull_then_hiss(0.3), SR)
    ks = np.arange(ff.frame(0.25), ff.frame(0.35))
    s = placement.sides(ff, ks, (0.0, 0.3), (0.3, 0.6), (8,))[:, 0]
    assert abs(float(ff.time(ks[int(np.argmax(s))])) - 0.3) <= 0.005
    assert s.max() > 0.5 and s.min() < s.max() / 2


def test_boundaries_keep_their_order_and_the_shortest_phone():
    rng = np.random.default_rng(5)
    x = rng.normal(0, 0.1, SR).astype(np.float32) * np.repeat(rng.uniform(0, 1, 50), SR // 50).astype(np.float32)
    ff = fine.fine_frames(x, SR)
    labels = ["sil", "s", "ah", "l", "w", "iy", "t", "m", "aa", "l", "sil"]
    for _ in range(20):
        starts = np.concatenate(([0.0], np.sort(rng.uniform(0, 0.95, len(labels) - 1))))
        out = placement.place(labels, starts, 1.0, ff)
        assert (np.diff(out) >= 0).all(), out
        moved = out != starts
        assert all(np.diff(out)[k - 1] >= fine.MIN_PHONE - 1e-9 for k in np.flatnonzero(moved) if k > 0)


def test_the_english_refinement_uses_it_and_keeps_labels_and_words():
    x = np.concatenate([np.zeros(int(0.2 * SR), np.float32), _dull_then_hiss(0.3), np.zeros(int(0.2 * SR),
                                                                                              np.float32)])
    segs = [Segment("sil", 0.0, 0.2, None), Segment("aa", 0.2, 0.515, 0), Segment("s", 0.515, 0.8, 0),
            Segment("sil", 0.8, 1.0, None)]
    out = fine.refine_boundaries(segs, fine.fine_frames(x, SR), placement.place)
    assert out[2].start == pytest.approx(0.5, abs=0.0075)
    assert [(s.phone, s.word) for s in out] == [(s.phone, s.word) for s in segs]
    assert all(a.end == b.start for a, b in zip(out, out[1:]))
