"""English recordings → Utterance: the PocketSphinx first pass, then refined on the recording itself."""

from __future__ import annotations

import numpy as np

from ..errors import AudioError, SpeechError
from ..phonemes import PhoneSet
from ..script import Script
from .confidence import line_warnings, word_confidence
from .features import resample
from .sphinx import RATE, Segment, first_pass

# s: longer recordings keep the eSpeak-reference aligner (chunked, measured at ≥ 50× real time and < 1 GB for an
# hour); PocketSphinx aligns a file in one piece, not yet measured beyond a few minutes
MAX_SECONDS = 120.0
# sub-states per phone of the re-segmentation on a recording: one model per phone places the human set's tuning
# speakers' boundaries better than an onset and an offset part (within 20 ms 85.4 → 85.9 %, onset p90 34.8 →
# 33.1 ms, viseme 86.8 → 87.0 %; 4 of the 6 speakers gain, one loses 0.7 points); 3 did worse. The eSpeak-reference
# aligner keeps 2, fitted on synthetic voices
RESEGMENT_STATES = 1
# dB between the line's noise floor and its speech level (pre-emphasised frame energy) below which the refinements
# that read quiet frames (pauses, closures, onsets and ends at silences) are left out: in noise, weak sounds are as
# quiet as a pause. Clean human speech spans 37–54 dB (5th–95th percentile of the human set), white noise at 20 dB
# SNR 11–18, pink at 15 dB 14–20; with them left out there, onset p90 77.9 → 42.2 ms and boundaries within 20 ms
# 70.3 → 81.4 % (white; the first pass alone: 44.7 ms, 75.1 %)
NOISY_RANGE = 30.0
NO_PATH = ("the transcript may not match the audio: PocketSphinx's model of English speech found no way to say "
           "it in this recording (timed by the eSpeak-reference aligner instead); check the text")


def _ipa_of(phoneset: PhoneSet) -> dict[str, str]:
    out: dict[str, str] = {}
    for ipa, ids in phoneset.ipa.items():
        if len(ids) == 1:
            out.setdefault(ids[0], ipa)
    return out


def align_english(samples: np.ndarray, sample_rate: int, script: Script, phoneset: PhoneSet, *,
                  backend: str = "recording", voice: str = "", threshold: float = 0.25):
    """Mono audio + transcript → Utterance (phones with word indices, words with confidence, warnings); None
    when PocketSphinx finds no alignment or the file is longer than MAX_SECONDS (the caller then uses the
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
    # the decoder and both refinements read 16 kHz: resampled once here, not by each of them
    x16, rate = (samples, sample_rate) if sample_rate == RATE else (resample(samples, sample_rate, RATE), RATE)
    result = first_pass(x16, rate, script, phoneset, duration=duration)
    if result is None:
        return None
    segs = refine(x16, rate, result.segments)
    ipa = _ipa_of(phoneset)
    phones = tuple(Phone(s.phone, "" if s.phone == "sil" else ipa.get(s.phone, s.phone), float(s.start),
                         float(s.end), s.word, None) for s in segs)
    conf = word_confidence(len(script.words), result.scores)
    words = word_timings(script, phones, conf)
    warnings = line_warnings(words, conf, result, duration, threshold)
    pauses = tuple((p.start, p.end) for p in phones if p.phone == "sil")
    return Utterance(script.text, samples, sample_rate, duration, phones, words, pauses, voice, 0, 0, backend,
                     tuple(warnings))


def refine(samples: np.ndarray, sample_rate: int, segs: list[Segment], *, reseg: bool = True,
           fine: bool = True) -> list[Segment]:
    """The first pass refined on the recording: phone models trained on this speaker re-segment it on 5 ms
    frames, each boundary within the resegmenter's band of the model's; a quiet lead-in or tail given to the edge
    phones and pauses left out between words become silences (core/align/pauses.py); then boundaries on a 2.5 ms
    hop (core/align/fine.py: speech onsets and ends at silences, per-transition offsets; between two phones the
    best of the candidates within 30 ms by core/align/placement.py); the phones next to a stop kept out of its
    silent closure (core/align/closures.py). In a noisy line (NOISY_RANGE) the pauses between words, the onsets and
    ends and the closures are left out. Short schwas that sound like the speaker's front vowels become ``ih``
    (core/align/reduced.py); a sound two words share goes to the word hand labels give it
    (core/align/geminates.py)."""
    from .features import FRAME, features
    from .geminates import join_geminates
    from .resegment import resegment

    if reseg and len(segs) > 1:
        feats = features(samples, sample_rate)
        starts = np.array([s.start for s in segs])
        ends = np.array([s.end for s in segs])
        ns, ne = resegment(feats.mfcc, [s.phone for s in segs], starts, ends, FRAME, RESEGMENT_STATES)
        ns[0], ne[-1] = 0.0, segs[-1].end
        segs = [Segment(s.phone, float(a), float(b), s.word) for s, a, b in zip(segs, ns, ne)]
    if fine and len(segs) > 1:
        from .closures import own_closures
        from .features import levels
        from .fine import fine_frames, refine_boundaries
        from .pauses import edge_silences, insert_pauses
        from .placement import place
        from .reduced import choose

        ff = fine_frames(samples, sample_rate)
        floor, top = levels(ff.energy) if ff.energy.size else (0.0, 0.0)
        # the edges in noise too: a lead-in is the noise alone (pink, 15 dB: 3 → 2 first words > 100 ms off)
        segs = edge_silences(segs, ff)
        if top - floor >= NOISY_RANGE:
            segs = own_closures(refine_boundaries(insert_pauses(segs, ff), ff, place), ff)
        else:
            segs = refine_boundaries(segs, ff, place, energy=False)
        return join_geminates(choose(segs, ff), ff)
    return join_geminates(segs)
