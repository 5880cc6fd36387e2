"""The reference the audio is aligned to: the transcript spoken by the bundled eSpeak (phone times known), analysed
at several vocal-tract lengths (frequency warps)."""

from __future__ import annotations

import bisect
import math
import re
from typing import Sequence

import numpy as np

from ..phonemes import PhoneSet
from ..script import Script
from ..speech import espeak
from ..speech.phonemize import phoneme_count
from ..utterance import TimedSymbol, Utterance, build_utterance
from .features import HOP, RATE, Features, Rendition, normalise, raw_frames, resample_blocks

REFERENCE_VOICE = "en-us"
REFERENCE_RATE = 175
# frequency warps of the reference (vocal-tract length: 1.2 ≈ a woman's formants against eSpeak's male voice,
# 1.35 a child's, 0.8 a very deep voice); each is scored along the coarse warp path and the best fitting one
# is aligned. On the held-out Festival female voice this did better than an eSpeak female variant (onset p90
# 62 ms against 70); 1.35 took a child-like voice (Festival and Flite slt, formants ×1.25–1.3) from onset p90
# 108 ms to 50, and 0.8 a very deep one (Flite awb ×0.75) from 110 ms to 52
REFERENCE_WARPS = (1.0, 0.8, 0.9, 1.1, 1.2, 1.35)
CHUNK_CHARS = 800


def _chunks(text: str) -> list[tuple[int, int]]:
    """Character ranges of ``text`` split after sentence ends, each about CHUNK_CHARS long."""
    if len(text) <= CHUNK_CHARS:
        return [(0, len(text))]
    ends = [m.end() for m in re.finditer(r"[.!?;:]+[\"')\]]*\s+", text)]
    # unpunctuated text (a speech recogniser's transcript) is cut after a comma, else after a space
    commas = [m.end() for m in re.finditer(r",\s+", text)]
    spaces = [m.end() for m in re.finditer(r"\s+", text)]
    out, start = [], 0
    while len(text) - start > 2 * CHUNK_CHARS:
        for cuts in (ends, commas, spaces):
            i = bisect.bisect_left(cuts, start + CHUNK_CHARS)
            if i < len(cuts) and cuts[i] <= start + 2 * CHUNK_CHARS:
                out.append((start, cuts[i]))
                start = cuts[i]
                break
        else:
            out.append((start, start + 2 * CHUNK_CHARS))   # one 1600-character word: cut anyway
            start += 2 * CHUNK_CHARS
    for c in ends:
        if c - start >= CHUNK_CHARS:
            out.append((start, c))
            start = c
    if start < len(text):
        out.append((start, len(text)))
    return out


def reference(script: Script, phoneset: PhoneSet, voice: str = REFERENCE_VOICE, rate: int = REFERENCE_RATE,
              warps: Sequence[float] = (1.0,)) -> tuple[Features | list[Features | Rendition], Utterance]:
    """The transcript spoken by the bundled eSpeak, sentence groups at a time: (Features, Utterance without audio).

    With several frequency ``warps`` the first item is a list: the Features of the first warp, then a
    Rendition of each other."""
    symbols: list[TimedSymbol] = []
    ceps: list[list[np.ndarray]] = [[] for _ in warps]
    energy = []
    offset = 0
    sr = 22050
    for a, b in _chunks(script.text):
        piece = script.text[a:b]
        if not piece.strip():
            continue
        raw = espeak.synthesize(piece, voice, rate, 50)
        sr = raw.sample_rate
        unit = HOP * sr // math.gcd(HOP * sr, RATE)  # whole 5 ms frames at the analysis rate
        n = raw.samples.size
        padded = -(-max(n, 1) // unit) * unit
        x = np.pad(raw.samples, (0, padded - n))
        symbols.extend(espeak.timed_symbols(raw, offset=offset, char_offset=a))
        c, e = raw_frames(resample_blocks(x, sr, RATE), int(round(padded * RATE / sr)), warps)
        for w in range(len(warps)):
            ceps[w].append(c[w].astype(np.float16))
        energy.append(e)
        offset += padded
        del raw, x
    energy = np.concatenate(energy)
    per_warp = []
    for w in range(len(warps)):
        per_warp.append(np.concatenate(ceps[w]))
        ceps[w] = None
    feats = normalise(per_warp[0], energy)
    if len(warps) > 1:
        feats = [feats] + [Rendition(c, energy) for c in per_warp[1:]]
    utt = build_utterance(script, symbols, phoneset, samples=np.zeros(0, np.float32), sample_rate=sr,
                          duration=offset / sr, voice=voice, rate=rate, pitch=50, backend="espeak",
                          count=phoneme_count(espeak.voice_language(voice)))
    return feats, utt
