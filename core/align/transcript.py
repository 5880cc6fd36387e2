"""Forced alignment of a recording to its transcript: the eSpeak reference warped onto the audio, its boundaries
settled on the speaker's own spectra, pauses and per-word confidence → Utterance."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import AudioError, SpeechError
from ..phonemes import PhoneSet
from ..script import Script
from ..utterance import Phone, Utterance, word_timings
from .boundaries import SNAP_REACH, STOPS, closure_onsets, liquid_onsets, spectral_snap, word_joints
from .features import FRAME, Features, features, pause_runs
from .reference import REFERENCE_RATE, REFERENCE_VOICE, REFERENCE_WARPS, reference
from .resegment import resegment
from .warp import MIN_PAUSE, PAUSE_KEEP, Alignment, warp

ONSET_LEAD = 0.02       # s: speech after a pause starts this long before the speech mask's edge
# words below this are listed to the user: a fit no better than the worst tenth of correctly transcribed words
# (confidence measures how well a word's audio fits its phones, not how exactly its onset is timed)
CONFIDENCE_THRESHOLD = 0.25
# a line whose median word confidence is below this is reported as not matching its audio (eSpeak lines in three
# voices aligned to another sentence's audio: 47 of 72 fall below it; none of 36 correct ones)
MISMATCH_MEDIAN = 0.25
# … or whose words are this share or more below CONFIDENCE_THRESHOLD (5 words or more): for a correct line each
# word has a one-in-ten chance of it, so 4 of 10 happen to 1.3 % of lines, 6 of 15 to 0.2 %. Synthetic lines
# aligned to another sentence's audio: 47 → 59 of 72 said so
MISMATCH_SHARE = 0.4
# s: mapped boundaries move this much earlier. Labelled speech (Festival's diphone and HTS voices) puts a
# boundary 7–15 ms before eSpeak's events and the spectral change; eSpeak's own renditions put it 2 ms before
# ours. Half the labelled-speech lead serves both conventions within a few ms
LABEL_LEAD = 0.005


def _peak(x: np.ndarray) -> float:
    """Largest absolute sample, block by block (np.abs of an hour of audio would be a 300 MB copy)."""
    step = 1 << 20
    return max((float(np.abs(x[s:s + step]).max()) for s in range(0, x.size, step)), default=0.0)


def _speech_frames(f: Features) -> int:
    runs = pause_runs(f.speech, int(round(MIN_PAUSE / FRAME)))
    return max(int(f.frames - (runs[:, 1] - runs[:, 0]).sum()) if runs.size else f.frames, 1)


def align_transcript(samples: np.ndarray, sample_rate: int, script: Script, phoneset: PhoneSet, *,
                     backend: str = "recording", voice: str = "", rate: int = 0, pitch: int = 0,
                     threshold: float = CONFIDENCE_THRESHOLD, reference_voice: str = REFERENCE_VOICE,
                     keep_samples: bool = True) -> Utterance:
    """Mono audio + parsed transcript → Utterance with aligned phones and words (``WordTiming.confidence``).

    The entry point of the aligner: a first pass places the transcript's phones on the audio (today the eSpeak
    reference warped onto it, for every language), then the boundaries settle on the audio's own spectra."""
    samples = np.asarray(samples, dtype=np.float32)
    duration = samples.size / sample_rate
    if duration < 0.1:
        raise AudioError(f"the audio is {1000 * duration:.0f} ms long: too short to hold speech to align")
    target = features(samples, sample_rate)
    if target.frames < 5 or target.speech.sum() < 5 or _peak(samples) < 1e-4:
        raise AudioError("the audio contains no speech (silence only): nothing to align the transcript to")
    if not any(ch.isalnum() for ch in script.text):
        raise SpeechError(f"the transcript {script.text!r} has no words to align (only punctuation or spaces)")
    first = reference_pass(target, script, phoneset, reference_voice, duration)
    out = first.phones
    # the boundaries settle on the speaker's own spectra: phone models from this audio, a short Viterbi pass
    ns, ne = resegment(target.mfcc, [o[0][0] for o in out], np.array([o[1] for o in out]),
                       np.array([o[2] for o in out]), FRAME)
    ns[0], ne[-1] = 0.0, duration
    out = [(o[0], float(a), float(b)) for o, a, b in zip(out, ns, ne)]
    # a stop after silence starts with a closure the audio cannot show (silence either way): give it the
    # reference's typical closure (the median eSpeak closure of this transcript), so the lips close before
    # the release as they do inside speech
    lead = first.closure
    for i in range(1, len(out)):
        (lab, s0, e0), (plab, ps0, pe0) = out[i], out[i - 1]
        if lab[0] in STOPS and plab[0] == "sil" and pe0 - ps0 > 2 * lead:
            out[i - 1] = (plab, ps0, s0 - lead)
            out[i] = (lab, s0 - lead, e0)
    phone_objs = tuple(Phone(ph, ipa, s, e, w, st) for (ph, ipa, w, st), s, e in out)
    words = word_timings(script, phone_objs, first.confidence)
    conf = tuple(w.confidence for w in words)
    warnings = list(first.warnings)
    low = [(w, c) for w, c in zip(words, conf) if c < threshold]
    if len(words) >= 3 and (float(np.median(conf)) < MISMATCH_MEDIAN
                            or (len(words) >= 5 and len(low) >= MISMATCH_SHARE * len(words))):
        if max(conf) < 0.05:
            raise AudioError("the transcript does not match the audio: no word could be aligned with any "
                             "confidence (check that the text is what is spoken)")
        warnings.append(f"the transcript may not match the audio: {len(low)} of {len(words)} words aligned "
                        f"with low confidence (below {threshold:g}); check the text")
    elif low:
        listed = ", ".join(f"{w.text!r} at {w.start:.2f} s ({c:.2f})" for w, c in low[:12])
        more = f" and {len(low) - 12} more" if len(low) > 12 else ""
        warnings.append(f"{len(low)} word(s) aligned with low confidence: {listed}{more}")
    pauses = tuple((p.start, p.end) for p in phone_objs if p.phone == "sil")
    utt = Utterance(script.text, samples if keep_samples else np.zeros(0, np.float32), sample_rate, duration,
                    phone_objs, tuple(words), pauses, voice, rate, pitch, backend, tuple(warnings))
    return utt


@dataclass(frozen=True)
class FirstPass:
    """The transcript's phones placed on the audio by a first pass, before re-segmentation."""

    phones: list                # ((phone, ipa, word, stress), start, end), contiguous, pauses as sil
    confidence: np.ndarray      # 0–1 per script word
    closure: float              # s: a typical stop closure, given to stops after silence
    warnings: tuple[str, ...]


def reference_pass(target: Features, script: Script, phoneset: PhoneSet, reference_voice: str,
                   duration: float) -> FirstPass:
    """The eSpeak-reference pass: the transcript spoken by eSpeak, its phone boundaries moved to where labelled
    speech puts them, then warped onto the target's features."""
    ref_feats, ref = reference(script, phoneset, reference_voice, REFERENCE_RATE, warps=REFERENCE_WARPS)
    if not any(p.phone != "sil" for p in ref.phones) or _speech_frames(ref_feats[0]) < 5:
        raise SpeechError(f"the transcript {script.text!r} gives nothing to speak: no phones to align")
    # speak the reference about as fast as the target: the warp then stays near the diagonal
    ratio = _speech_frames(ref_feats[0]) / _speech_frames(target)
    if abs(ratio - 1.0) > 0.12:
        new_rate = int(np.clip(round(REFERENCE_RATE * ratio), 80, 450))
        if new_rate != REFERENCE_RATE:
            del ref_feats, ref   # an hour's reference is ~100 MB: not two at once
            ref_feats, ref = reference(script, phoneset, reference_voice, new_rate, warps=REFERENCE_WARPS)
    phones = ref.phones
    starts0 = np.array([p.start for p in phones])
    moved = closure_onsets([(p.phone, p.start, p.end) for p in phones], ref_feats[0].energy)
    # eSpeak reports a phone after its transition has begun (liquids, glides, nasals: 10–25 ms late against
    # speech labels); the reference's own largest spectral change nearby marks the boundary instead
    moved = spectral_snap([p.phone for p in phones], moved, starts0, ref_feats[0], SNAP_REACH)
    moved = liquid_onsets(phones, moved, phoneset)
    edges = np.append(moved, phones[-1].end)
    closed = (starts0 - moved)[(starts0 - moved) > FRAME]
    spans = [(w.start, w.end) for w in ref.words]
    al = warp(target, ref_feats, edges, spans, joints=word_joints(phones, moved))
    times = np.clip(al.boundaries - LABEL_LEAD, 0.0, duration)
    times[0], times[-1] = 0.0, duration
    return FirstPass(_fit_pauses([(p.phone, p.ipa, p.word, p.stress) for p in phones], times, al, duration),
                     al.confidence, float(np.median(closed)) if closed.size else 0.0, ref.warnings)


def _fit_pauses(labels: list, times: np.ndarray, al: Alignment, duration: float) -> list:
    """Phones with mapped times, made to leave the target's long pauses and edge silences as ``sil``."""
    starts, ends = times[:-1].copy(), times[1:].copy()
    regions = list(al.pauses)
    if not regions or regions[0][0] > 0.0:
        regions.insert(0, (0.0, al.speech[0]))
    if regions[-1][1] < duration - 1e-9:
        regions.append((al.speech[1], duration))
    speechy = np.array([lab[0] != "sil" for lab in labels])
    # the speech mask finds a pause's edges a little inside it (weak onsets and decays under its threshold):
    # within half the kept margin the warp decides, not the mask
    # a phone the warp puts deeper into the pause is cut at the pause's start (+ trust) or starts at its end
    # less ONSET_LEAD (soft onsets — fricatives, h — sit under the mask's threshold, while a sharp one is found
    # up to a window early; 20 ms did best on the eval sets)
    trust = PAUSE_KEEP / 2
    for ps0, pe0 in regions:
        ps = ps0 if ps0 <= 0.0 else ps0 + trust
        pe = pe0 if pe0 >= duration - 1e-9 else pe0 - trust
        if pe <= ps:
            continue
        cs, ce = ps, (pe0 if pe0 >= duration - 1e-9 else pe0 - ONSET_LEAD)   # where clipped phones end / start
        hit = np.flatnonzero(speechy & (starts < pe) & (ends > ps))
        mid = 0.5 * (ps + pe)
        for k in hit:
            s, e = starts[k], ends[k]
            # which side of the pause the phone belongs to: its word's side if the rest of the word is on
            # one side, else the side it overlaps more outside the pause (a stop's closure maps into the
            # silence, so a word-initial stop can straddle it), else the nearer edge
            before, after = max(min(e, ps) - s, 0.0), max(e - max(s, pe), 0.0)
            side = "before" if before > after else "after" if after > before else (
                "before" if 0.5 * (s + e) < mid else "after")
            w = labels[k][2]
            if w is not None:
                mates = [j for j in range(len(labels)) if labels[j][2] == w and j != k]
                later = any(times[j] >= pe - 1e-9 for j in mates)
                earlier = any(times[j + 1] <= ps + 1e-9 for j in mates)
                if later != earlier:
                    side = "after" if later else "before"
            # (at least a frame each: a phone mapped into the silence is kept, not dropped)
            if side == "before":
                starts[k], ends[k] = min(s, cs - FRAME), cs
            else:
                starts[k], ends[k] = ce, max(e, ce + FRAME)
    # rebuild a contiguous sequence: speech phones keep their times, gaps become silence
    out = []
    cursor = 0.0
    order = np.flatnonzero(speechy)
    for k in order:
        s = max(starts[k], cursor)
        e = max(ends[k], s)
        if s > cursor + 1e-6:
            out.append((("sil", "", None, None), cursor, s))
        if e > s:
            out.append((labels[k], s, e))
        cursor = max(cursor, e)
    if duration > cursor + 1e-6:
        out.append((("sil", "", None, None), cursor, duration))
    merged = []
    for item in out:
        if merged and item[0][0] == "sil" and merged[-1][0][0] == "sil":
            merged[-1] = (merged[-1][0], merged[-1][1], item[2])
        else:
            merged.append(item)
    return [(lab, float(s), float(e)) for lab, s, e in merged]
