"""The second alignment pass: boundaries move to where the audio's own spectra change, within its band."""

import numpy as np
import pytest

from expressive_speech.core.align import resegment as rs


def _segments(rng, lengths, dims=6):
    means = rng.standard_normal((len(lengths), dims)) * 3
    return np.concatenate([m + rng.standard_normal((n, dims)) * 0.5 for m, n in zip(means, lengths)])


@pytest.mark.parametrize("states", [1, 2])   # one model per phone (recordings) or an onset and offset part
def test_boundaries_move_to_the_spectral_change_within_the_band(states):
    rng = np.random.default_rng(4)
    lengths = [30, 24, 40, 18, 36, 30]
    x = _segments(rng, lengths).astype(np.float16)
    true = np.concatenate(([0], np.cumsum(lengths)))
    frame = 0.005
    labels = ["sil", "aa", "s", "iy", "m", "sil"]
    off = np.array([0, 2, -3, 3, -2, 0, 0])  # the warp's boundaries, a few frames off (not the file's edges)
    given = (true + off) * frame
    starts, ends = rs.resegment(x, labels, given[:-1], given[1:], frame, states)
    assert np.allclose(starts, true[:-1] * frame) and np.allclose(ends, true[1:] * frame)


def test_a_boundary_never_moves_further_than_the_band():
    rng = np.random.default_rng(5)
    lengths = [30, 30, 30]
    x = _segments(rng, lengths)
    frame = 0.005
    far = rs.BAND + 6
    given = np.array([0, 30 + far, 60, 90]) * frame
    starts, _ = rs.resegment(x, ["aa", "s", "iy"], given[:-1], given[1:], frame)
    assert abs(starts[1] / frame - (30 + far)) <= rs.BAND + 1e-9


def test_too_little_audio_leaves_the_times_alone():
    x = np.zeros((3, 4), np.float32)
    s, e = np.array([0.0, 0.005]), np.array([0.005, 0.015])
    out_s, out_e = rs.resegment(x, ["aa", "s"], s, e, 0.005)
    assert (out_s == s).all() and (out_e == e).all()
