"""English recordings → Utterance: the PocketSphinx first pass, then refined on the recording itself."""

from __future__ import annotations

import numpy as np

from ..errors import AudioError, SpeechError
from ..phonemes import PhoneSet
from ..script import Script
from .sphinx import Segment, first_pass

# a word's acoustic score per frame (PocketSphinx log base 1.0001) this far below the line's median is listed
# as likely off; confidence 1 at the median, 0 this far below it
CONF_SPAN = 4000.0
# s: longer recordings keep the eSpeak-reference aligner (chunked, measured at ≥ 50× real time and < 1 GB for an
# hour); PocketSphinx aligns a file in one piece, not yet measured beyond a few minutes
MAX_SECONDS = 120.0


def _ipa_of(phoneset: PhoneSet) -> dict[str, str]:
    out: dict[str, str] = {}
    for ipa, ids in phoneset.ipa.items():
        if len(ids) == 1:
            out.setdefault(ids[0], ipa)
    return out


def _confidence(script: Script, scores: dict[int, float]) -> list[float]:
    if not scores:
        return [0.0] * len(script.words)
    med = float(np.median(list(scores.values())))
    out = []
    for i in range(len(script.words)):
        s = scores.get(i)
        out.append(1.0 if s is None else float(np.clip(1.0 + (s - med) / CONF_SPAN, 0.0, 1.0)))
    return out


def align_english(samples: np.ndarray, sample_rate: int, script: Script, phoneset: PhoneSet, *,
                  backend: str = "recording", voice: str = "", threshold: float = 0.25):
    """Mono audio + transcript → Utterance (phones with word indices, words with confidence); None when
    PocketSphinx finds no alignment or the file is longer than MAX_SECONDS (the caller then uses the
    eSpeak-reference aligner)."""
    from ..utterance import Phone, Utterance, word_timings

    samples = np.asarray(samples, dtype=np.float32)
    duration = samples.size / sample_rate
    if duration < 0.1:
        raise AudioError(f"the audio is {1000 * duration:.0f} ms long: too short to hold speech to align")
    if not any(ch.isalnum() for ch in script.text):
        raise SpeechError(f"the transcript {script.text!r} has no words to align (only punctuation or spaces)")
    if duration > MAX_SECONDS:
        return None
    result = first_pass(samples, sample_rate, script, phoneset)
    if result is None:
        return None
    segs, scores = result
    segs = refine(samples, sample_rate, segs)
    ipa = _ipa_of(phoneset)
    phones = tuple(Phone(s.phone, "" if s.phone == "sil" else ipa.get(s.phone, s.phone), float(s.start),
                         float(s.end), s.word, None) for s in segs)
    conf = _confidence(script, scores)
    words = word_timings(script, phones, conf)
    warnings = []
    low = [w for w in words if w.confidence is not None and w.confidence < threshold]
    if low:
        listed = ", ".join(f"{w.text!r} at {w.start:.2f} s ({w.confidence:.2f})" for w in low[:12])
        more = f" and {len(low) - 12} more" if len(low) > 12 else ""
        warnings.append(f"{len(low)} word(s) aligned with low confidence: {listed}{more}")
    pauses = tuple((p.start, p.end) for p in phones if p.phone == "sil")
    return Utterance(script.text, samples, sample_rate, duration, phones, words, pauses, voice, 0, 0, backend,
                     tuple(warnings))


def refine(samples: np.ndarray, sample_rate: int, segs: list[Segment], *, reseg: bool = True) -> list[Segment]:
    """The first pass refined on the recording: phone models trained on this speaker re-segment it on 5 ms
    frames, each boundary within the resegmenter's band of the model's (human set: +2 points of boundaries
    within 20 ms on the tuning and the check speakers alike)."""
    from .features import FRAME, features
    from .resegment import resegment

    if reseg and len(segs) > 1:
        feats = features(samples, sample_rate)
        starts = np.array([s.start for s in segs])
        ends = np.array([s.end for s in segs])
        ns, ne = resegment(feats.mfcc, [s.phone for s in segs], starts, ends, FRAME)
        ns[0], ne[-1] = 0.0, segs[-1].end
        segs = [Segment(s.phone, float(a), float(b), s.word) for s, a, b in zip(segs, ns, ne)]
    return segs
