"""Speech backends → one Utterance: the dispatcher. Each backend is a module of its own that returns the
Utterance (``core/utterance.py``); none imports this one."""

from __future__ import annotations

from pathlib import Path

from ..errors import AudioError, BackendError
from ..phonemes import PhoneSet
from ..script import Script
from ..utterance import Utterance

BACKENDS = ("espeak", "silent", "system", "recording", "timings")


def synthesize(script: Script, phoneset: PhoneSet, *, backend: str = "espeak", voice: str = "en-us",
               rate: int = 175, pitch: int = 50, progress=None, audio: str | Path | None = None,
               timings: str | Path | None = None, timings_fps: float = 24.0, prosody=None) -> Utterance:
    """Run a backend on the script's plain text; ``progress(fraction) -> False`` cancels (espeak).

    ``prosody`` (ProsodyRules): each emotion's voice, per word for espeak, rate and volume per line for system
    voices; a recording keeps the actor's own voice.

    ``system``: an OS voice (``system:<name>``) aligned; ``recording``: the ``audio`` file aligned to the
    script; ``timings``: a TextGrid / Rhubarb / Moho file read as it is (``audio`` optional, kept as sound).
    """
    if backend == "espeak" and voice.startswith("system:"):
        backend = "system"
    if backend == "espeak":
        from . import espeak

        return espeak.speak(script, phoneset, voice=voice, rate=rate, pitch=pitch, progress=progress,
                            prosody=prosody)
    if backend == "silent":
        from . import silent

        return silent.synthesize(script, phoneset, voice=voice, rate=rate, pitch=pitch)
    if backend == "system":
        from . import system

        return system.synthesize(script, phoneset, voice=voice, rate=rate, pitch=pitch, prosody=prosody)
    if backend == "recording":
        from . import recording

        if audio is None:
            raise AudioError("the recording backend needs an audio file (--audio / Settings.audio)")
        # the voice names the recording's language: the reference the alignment speaks is in it
        return recording.synthesize(script, phoneset, audio, language=voice)
    if backend == "timings":
        from ..timings_io import utterance_for_script

        if timings is None:
            raise BackendError("the timings backend needs a timing file (--timings / Settings.timings)")
        return utterance_for_script(timings, script, phoneset, audio=audio, fps=timings_fps,
                                    language="en-us" if voice.startswith("system:") else voice)
    raise BackendError(f"unknown speech backend {backend!r}; expected one of {', '.join(BACKENDS)}")
