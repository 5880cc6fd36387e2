"""Recorded dialogue + its transcript → Utterance, timed by aligning the audio with an eSpeak rendition."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..audio import read_audio
from ..errors import AudioError, SpeechError
from ..phonemes import PhoneSet
from ..script import Script, parse


def read_transcript(text: str | None = None, text_file: str | Path | None = None) -> str:
    """The transcript typed in, or read from a UTF-8 .txt file."""
    if text_file is not None:
        try:
            text = Path(text_file).read_text(encoding="utf-8-sig")
        except (OSError, UnicodeDecodeError) as exc:
            raise SpeechError(f"cannot read transcript {text_file}: {exc}") from None
    if text is None or not text.strip():
        raise SpeechError("a recording needs its transcript: the words that are spoken in it")
    return text


def align_recording(script: Script, phoneset: PhoneSet, samples: np.ndarray, sample_rate: int, *,
                    voice: str = "recording", backend: str = "recording", threshold: float | None = None,
                    language: str | None = None):
    """Aligned Utterance for mono samples; the per-word confidence is ``Utterance.confidence``.

    ``language``: the eSpeak voice of the spoken language (``fr``, ``de`` …): the reference rendition the
    recording is aligned to, and so its phones, are in that language (default: the aligner's, en-us)."""
    from ..align import CONFIDENCE_THRESHOLD, REFERENCE_VOICE, align_transcript

    samples = np.asarray(samples, dtype=np.float32)
    if samples.ndim == 2:
        samples = samples.mean(axis=1)
    if samples.size == 0:
        raise AudioError("the audio is empty")
    if not np.isfinite(samples).all():
        raise AudioError("the audio holds invalid samples (NaN or infinity)")
    if not language or language.startswith("system:"):
        language = REFERENCE_VOICE
    from ..align import sphinx

    no_path = False
    if sphinx.handles(language):  # English: PocketSphinx's model of human speech first (None: no path found)
        from ..align.english import MAX_SECONDS, align_english

        utt = align_english(samples, sample_rate, script, phoneset, backend=backend, voice=voice,
                            threshold=CONFIDENCE_THRESHOLD if threshold is None else threshold)
        if utt is not None:
            return utt
        no_path = samples.size / sample_rate <= MAX_SECONDS
    utt = align_transcript(samples, sample_rate, script, phoneset, backend=backend, voice=voice,
                           threshold=CONFIDENCE_THRESHOLD if threshold is None else threshold,
                           reference_voice=language)
    if no_path and not any("may not match" in w for w in utt.warnings):
        # on human speech PocketSphinx found a path for every correct transcript and none for most wrong ones
        from dataclasses import replace

        from ..align.english import NO_PATH

        utt = replace(utt, warnings=(NO_PATH,) + utt.warnings)
    return utt


def synthesize(script: Script, phoneset: PhoneSet, audio: str | Path, *, threshold: float | None = None,
               language: str | None = None):
    """The recording backend: ``audio`` (a path) + the parsed transcript → Utterance (backend "recording");
    ``language``: the eSpeak voice of the spoken language (see :func:`align_recording`)."""
    samples, sr = read_audio(audio)
    return align_recording(script, phoneset, samples, sr, voice=f"recording:{Path(audio).name}",
                           threshold=threshold, language=language)


def from_file(audio: str | Path, text: str | None = None, text_file: str | Path | None = None,
              phoneset: PhoneSet | None = None):
    """Convenience: (Script, Utterance) for an audio file and its tagged transcript."""
    from ..phonemes import load_phoneset

    script = parse(read_transcript(text, text_file))
    return script, synthesize(script, phoneset or load_phoneset(), audio)
