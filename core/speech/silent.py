"""Silent mode: phones from phonemizer (bundled eSpeak NG, no audio) timed by the per-phone duration model.

Model (documented in rules/phonemes.toml): each phone lasts its inherent duration (Klatt 1979)
× a stress factor on vowels; the spoken part of the line is scaled so that it takes
``words × 60 / rate`` seconds; pauses follow punctuation (, ; : → 0.2 s, . ! ? → 0.4 s at
175 wpm, scaled with the rate) and 50 ms of silence pad each end.
"""

from __future__ import annotations

import numpy as np

from ..errors import BackendError
from ..phonemes import PhoneSet
from ..script import Script
from ..utterance import TimedSymbol, Utterance, build_utterance
from .phonemize import phonemize_words

PAD = 0.05
CLAUSE_PAUSE, SENTENCE_PAUSE = 0.2, 0.4


def timed_symbols(script: Script, phoneset: PhoneSet, *, voice: str, rate: int) -> tuple[list[TimedSymbol], float]:
    """Timed IPA symbols for the script's words without synthesising audio."""
    if not 80 <= rate <= 450:
        raise BackendError(f"rate {rate} words per minute is outside 80–450")
    from .espeak import voice_language

    per_word = phonemize_words([w.text for w in script.words], voice_language(voice))
    speed = 175.0 / rate
    rows: list[tuple[str, float, int]] = []  # (ipa, raw duration, char) ; ipa '' = pause
    spoken = 0
    for word, units in zip(script.words, per_word):
        if units:
            spoken += 1
        for unit in units:
            parts, stress, _ = phoneset.split_ipa(unit)
            d = sum(phoneset.durations[p] for p, _ in parts)
            if any(phoneset.is_vowel(p) for p, _ in parts):
                d *= phoneset.stress[stress] if stress else phoneset.stress["unstressed_vowel"]
            rows.append((unit, d, word.start))
        tail = word.text.rstrip("\"')]}»”’")[-1:]
        if tail in ",;:":
            rows.append(("", CLAUSE_PAUSE * speed, word.end))
        elif tail in ".!?":
            rows.append(("", SENTENCE_PAUSE * speed, word.end))
    speech = sum(d for ipa, d, _ in rows if ipa)
    scale = (spoken * 60.0 / rate) / speech if speech > 0 else 1.0
    t = PAD
    symbols = []
    for ipa, d, char in rows:
        d = d * scale if ipa else d
        symbols.append(TimedSymbol(ipa, t, t + d, char))
        t += d
    if symbols and not symbols[-1].ipa:
        t = symbols.pop().start
    return symbols, t + PAD


def synthesize(script: Script, phoneset: PhoneSet, *, voice: str, rate: int, pitch: int) -> Utterance:
    """The silent backend: timed phones, no audio."""
    symbols, duration = timed_symbols(script, phoneset, voice=voice, rate=rate)
    return build_utterance(script, symbols, phoneset, samples=np.zeros(0, np.float32), sample_rate=0,
                           duration=duration, voice=voice, rate=rate, pitch=pitch, backend="silent")
