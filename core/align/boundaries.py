"""Where a phone of the eSpeak reference really begins: stops from their closure, the largest spectral change
nearby, liquids after vowels; and the joints between words."""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from ..phonemes import PhoneSet
from .features import FRAME, N_CEPS, RATE, WIN, Features

SNAP_REACH = 4          # frames: reference boundaries move to the largest spectral change this close
STOPS = frozenset({"b", "d", "g", "p", "t", "k", "ch", "jh"})
CLOSURE_MAX = 0.15      # s: longest stop closure looked for before eSpeak's release-time stop event
CLOSURE_DROP = 20.0     # dB below the preceding phone's peak: the closure's silence or voice bar
CLOSURE_MIN_DROP = 10.0  # dB: a smaller dip than this is no closure


def closure_onsets(phones: Sequence[tuple[str, float, float]], energy: np.ndarray) -> np.ndarray:
    """Phone start times with every stop (and affricate) starting where its closure does.

    eSpeak times a stop from its release and leaves the closure's silence in the phone before; speech
    labelling (and the lips: the b/m/p closure *is* the mouth shape) counts the closure as part of the stop.
    ``phones`` are (id, start, end) over the audio whose 5 ms frame energies (dB) are ``energy``.
    """
    starts = np.array([p[1] for p in phones], np.float64)
    for i in range(1, len(phones)):
        ph, t = phones[i][0], phones[i][1]
        prev = phones[i - 1]
        if ph not in STOPS or prev[0] == "sil":
            continue
        lo_t = max(prev[1] + 0.02, t - CLOSURE_MAX)
        k_lo, k_hi = int(math.ceil(lo_t / FRAME)), min(int(round(t / FRAME)) + 1, energy.size)
        p0 = int(prev[1] / FRAME)
        if k_hi - k_lo < 2 or p0 >= k_hi:
            continue
        # the closure: energy well below the phone before it (a vowel's peak is 20 dB up; a fricative's or a
        # released stop's noise may stand only ~10 dB over the closure, so halfway down counts too)
        peak = float(energy[p0:k_hi].max())
        floor = float(energy[k_lo:k_hi].min())
        level = peak - CLOSURE_DROP
        if peak - floor >= CLOSURE_MIN_DROP:
            level = max(level, 0.5 * (peak + floor))
        low = energy[k_lo:k_hi] < level
        if not low.any():
            continue
        j = int(np.flatnonzero(low)[-1])
        while j > 0 and low[j - 1]:
            j -= 1
        starts[i] = min(max((k_lo + j) * FRAME, starts[i - 1] + FRAME), t)
    return starts


def spectral_snap(labels, starts, original, feats: Features, reach: int) -> np.ndarray:
    """Phone starts moved to the largest spectral change within ``reach`` frames (not stops' closures)."""
    m = feats.mfcc[:, :N_CEPS].astype(np.float32)
    n = m.shape[0]
    # d[k]: the change from frame k-2 to frame k+1
    d = np.zeros(n + 1)
    d[2:n - 1] = np.linalg.norm(m[3:] - m[:-3], axis=1)[: n - 3]  # m[k+1] - m[k-2] at index k
    out = np.array(starts, np.float64)
    shift = WIN / 2 / RATE - FRAME / 2   # the change between frames k-2 and k+1 is centred here past k * FRAME
    for i in range(1, len(labels)):
        if labels[i] == "sil" or labels[i - 1] == "sil" or out[i] != original[i]:
            continue
        k = int(round((out[i] - shift) / FRAME))
        a, b = max(k - reach, 1), min(k + reach + 1, n - 1)
        if b <= a:
            continue
        j = a + int(np.argmax(d[a:b]))
        out[i] = j * FRAME + shift
    out[1:] = np.maximum(out[1:], out[:-1] + 0.5 * FRAME)
    return out


LIQUIDS = frozenset({"l", "r"})
LIQUID_SHARE = 0.4      # of a vowel + liquid span, at least, for the liquid


def liquid_onsets(phones, starts: np.ndarray, phoneset: PhoneSet) -> np.ndarray:
    """eSpeak gives a liquid after a vowel of its word about a quarter of the two (its r-coloured vowels split
    the same way); speech labels and other synthesizers give it 0.4–0.55, the vowel's glide into it counted
    with the liquid. The reference's liquid starts earlier accordingly."""
    out = np.array(starts, np.float64)
    for i in range(1, len(phones)):
        p, v = phones[i], phones[i - 1]
        if p.phone in LIQUIDS and p.word is not None and v.word == p.word and phoneset.is_vowel(v.phone):
            end = out[i + 1] if i + 1 < len(out) else p.end
            out[i] = min(out[i], end - LIQUID_SHARE * (end - out[i - 1]))
    return out


def word_joints(phones, starts: np.ndarray) -> list[tuple[float, float]]:
    """Reference time ranges between consecutive words: last phone of one word to the (closure) start of the next."""
    out = []
    last_end = None
    prev_word = None
    for p, s in zip(phones, starts):
        if p.word is None:
            continue
        if p.word != prev_word:
            if last_end is not None:
                out.append((min(last_end, s), max(last_end, s)))
            prev_word = p.word
        last_end = p.end
    return out
