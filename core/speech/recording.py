"""Recorded dialogue + its transcript → Utterance, timed by aligning the audio with an eSpeak rendition."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import AudioError, SpeechError
from ..phonemes import PhoneSet
from ..script import Script, parse

BLOCK = 1 << 20


def read_audio(path: str | Path) -> tuple[np.ndarray, int]:
    """Any file soundfile reads (WAV, FLAC, OGG, MP3 …), any rate → mono float32 and its rate (read in blocks)."""
    import soundfile

    path = Path(path)
    if not path.exists():
        raise AudioError(f"audio file {path} does not exist")
    if path.is_dir():
        raise AudioError(f"{path} is a folder, not an audio file")
    try:
        with soundfile.SoundFile(str(path)) as f:
            sr, channels, frames = f.samplerate, f.channels, f.frames
            if frames <= 0 or sr <= 0:
                raise AudioError(f"audio file {path} is empty")
            out = np.empty(frames, np.float32)
            n = 0
            while True:  # stereo is mixed down block by block: an hour of 48 kHz stereo never sits in memory
                block = f.read(BLOCK, dtype="float32", always_2d=True)
                if block.shape[0] == 0:
                    break
                mono = block[:, 0] if channels == 1 else block.mean(axis=1)
                out[n:n + mono.size] = mono[:frames - n]
                n += mono.size
            return out[:n], int(sr)
    except AudioError:
        raise
    except (RuntimeError, soundfile.LibsndfileError if hasattr(soundfile, "LibsndfileError") else RuntimeError,
            OSError, ValueError) as exc:
        raise AudioError(f"cannot read audio file {path}: {exc}") from None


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
    from .. import sphinx

    if sphinx.handles(language):  # English: PocketSphinx's model of human speech first (None: no path found)
        from ..sphinx_align import align_english

        utt = align_english(samples, sample_rate, script, phoneset, backend=backend, voice=voice,
                            threshold=0.25 if threshold is None else threshold)
        if utt is not None:
            return utt
    return align_transcript(samples, sample_rate, script, phoneset, backend=backend, voice=voice,
                            threshold=CONFIDENCE_THRESHOLD if threshold is None else threshold,
                            reference_voice=language)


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
