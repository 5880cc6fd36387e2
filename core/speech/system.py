"""The operating system's voices through pyttsx3 (SAPI5, NSSpeechSynthesizer/AVSpeech, eSpeak), timed by alignment."""

from __future__ import annotations

import atexit
import contextlib
import ctypes
import io
import os
import shutil
import sys
import tempfile
import threading
import time
from pathlib import Path

from ..errors import AudioError, BackendError
from ..phonemes import PhoneSet
from ..prosody import ProsodyRules, line_prosody, word_prosody
from ..script import Script

PREFIX = "system:"
HINT = "use the bundled voice instead (backend 'espeak', e.g. --voice en-us)"
MIN_RATE, MAX_RATE = 80, 450
_lock = threading.Lock()  # pyttsx3 drives one process-wide engine: one utterance at a time
_engine = None


def _bundled_espeak_for_pyttsx3() -> None:
    """Make pyttsx3's eSpeak driver (which dlopens 'libespeak-ng.so.1') use the bundled libespeak-ng and data."""
    if sys.platform in ("win32", "darwin") or "pyttsx3.drivers._espeak" in sys.modules:
        return
    try:
        import espeakng_loader
    except ImportError:
        return
    path = espeakng_loader.get_library_path()
    os.environ.setdefault("ESPEAK_DATA_PATH", espeakng_loader.get_data_path())
    # not RTLD_GLOBAL: its symbols would then interpose on the private copies the espeak backend loads
    original = ctypes.cdll.LoadLibrary

    def load(name, *args, **kwargs):
        if "espeak" in str(name):
            return original(path, *args, **kwargs)
        return original(name, *args, **kwargs)

    ctypes.cdll.LoadLibrary = load
    try:
        import pyttsx3.drivers._espeak  # noqa: F401  (loads the library at import)
    except Exception:  # noqa: BLE001 — reported when the engine is created
        pass
    finally:
        ctypes.cdll.LoadLibrary = original


def _release() -> None:
    """Drop the engine while modules still exist (pyttsx3's __del__ fails at interpreter teardown)."""
    global _engine
    _engine = None


def _get_engine():
    global _engine
    if _engine is None:
        atexit.register(_release)
        try:
            _bundled_espeak_for_pyttsx3()
            import pyttsx3
        except ImportError as exc:
            raise BackendError(f"system voices need pyttsx3, which is not available ({exc}); {HINT}") from None
        try:
            with contextlib.redirect_stdout(io.StringIO()):
                _engine = pyttsx3.init()
        except Exception as exc:  # noqa: BLE001 — pyttsx3 raises whatever its driver raised
            raise BackendError(f"no system speech engine on this platform ({type(exc).__name__}: {exc}); "
                               f"{HINT}") from None
    return _engine


def list_voices() -> list[tuple[str, str, tuple[str, ...]]]:
    """(``system:<id>``, display name, languages) of every OS voice; BackendError if there is no engine."""
    with _lock:
        engine = _get_engine()
        try:
            with contextlib.redirect_stdout(io.StringIO()):
                voices = engine.getProperty("voices") or []
        except Exception as exc:  # noqa: BLE001
            raise BackendError(f"the system speech engine cannot list its voices ({exc}); {HINT}") from None
    out = []
    for v in voices:
        langs = tuple(x.decode("utf-8", "replace") if isinstance(x, bytes) else str(x)
                      for x in (getattr(v, "languages", None) or ()))
        out.append((PREFIX + str(v.id), str(getattr(v, "name", "") or v.id), langs))
    return out


def resolve_voice(voice: str) -> str | None:
    """``system:<name>`` → the engine's voice id (exact id, name, id tail, then substring); None = default."""
    with _lock:
        return _resolve_unlocked(_get_engine(), voice)


def render(text: str, voice: str = PREFIX, rate: int = 175, pitch: int = 50, timeout: float = 600.0,
           volume: float = 1.0) -> Path:
    """Speak ``text`` with an OS voice into a temporary audio file (WAV, or AIFF on macOS); caller deletes it.

    ``volume``: pyttsx3's 0–1 (1 = the voice's full loudness)."""
    folder = Path(tempfile.mkdtemp(prefix="expressive-speech-system-"))
    target = folder / "speech.wav"
    with _lock:
        engine = _get_engine()
        vid = None
        try:
            vid = _resolve_unlocked(engine, voice)
            with contextlib.redirect_stdout(io.StringIO()):
                if vid is not None:
                    engine.setProperty("voice", vid)
                engine.setProperty("rate", int(rate))
                with contextlib.suppress(Exception):
                    engine.setProperty("volume", float(volume))
                with contextlib.suppress(Exception):
                    engine.setProperty("pitch", int(pitch))
                # exactly one save per runAndWait, and no say() after it: pyttsx3 would write only the
                # last queued file, and a later say() overwrites the saved one
                engine.save_to_file(text, str(target))
                engine.runAndWait()
        except BackendError:
            shutil.rmtree(folder, ignore_errors=True)
            raise
        except Exception as exc:  # noqa: BLE001
            shutil.rmtree(folder, ignore_errors=True)
            raise BackendError(f"the system voice failed ({type(exc).__name__}: {exc}); {HINT}") from None
    produced = _wait_for_file(folder, timeout=min(timeout, 30.0))
    if produced is None:
        shutil.rmtree(folder, ignore_errors=True)
        raise BackendError(f"the system voice wrote no audio; {HINT}")
    return produced


def _resolve_unlocked(engine, voice: str) -> str | None:
    want = voice[len(PREFIX):] if voice.startswith(PREFIX) else voice
    want = want.strip().lower()
    if not want or want == "default":
        return None
    with contextlib.redirect_stdout(io.StringIO()):
        voices = engine.getProperty("voices") or []
    pairs = [(str(v.id), str(getattr(v, "name", "") or v.id)) for v in voices]
    for match in (lambda vid, name: vid.lower() == want, lambda vid, name: name.lower() == want,
                  lambda vid, name: vid.lower().replace("\\", "/").rsplit("/", 1)[-1] == want,
                  lambda vid, name: want in name.lower() or want in vid.lower()):
        for vid, name in pairs:
            if match(vid, name):
                return vid
    some = ", ".join(name for _, name in pairs[:8])
    raise BackendError(f"no system voice named {want!r}; some are: {some} … (python -m expressive_speech "
                       "--list-voices)")


def _wait_for_file(folder: Path, timeout: float) -> Path | None:
    """Some engines finish writing after runAndWait returns, or add their own extension (.aiff)."""
    deadline = time.monotonic() + timeout
    last = (None, -1)
    while time.monotonic() < deadline:
        files = [p for p in folder.iterdir() if p.is_file()]
        if files:
            f = max(files, key=lambda p: p.stat().st_size)
            size = f.stat().st_size
            if size > 44 and last == (f, size):
                return f
            last = (f, size)
        time.sleep(0.05)
    return last[0] if last[0] is not None and last[1] > 44 else None


def line_voice(script: Script, rate: int, prosody: ProsodyRules | None) -> tuple[int, float]:
    """The rate and pyttsx3 volume for the whole line: what an OS voice offers of the emotions' prosody (its
    words' mean change; pyttsx3 cannot go louder than the voice's full volume)."""
    if prosody is None:
        return int(rate), 1.0
    mean = line_prosody(word_prosody(script, prosody))
    return (min(max(int(round(rate * (1 + mean.rate / 100))), MIN_RATE), MAX_RATE),
            min(max(1 + mean.volume / 100, 0.0), 1.0))


def synthesize(script: Script, phoneset: PhoneSet, *, voice: str = PREFIX, rate: int = 175, pitch: int = 50,
               prosody: ProsodyRules | None = None):
    """The system backend: the OS voice speaks the script's text, the result is aligned like a recording."""
    from ..audio import read_audio
    from .recording import align_recording

    if not MIN_RATE <= int(rate) <= MAX_RATE:
        raise BackendError(f"rate {rate} words per minute is outside 80–450")
    spoken_rate, volume = line_voice(script, rate, prosody)
    path = render(script.text, voice, spoken_rate, pitch, volume=volume)
    try:
        samples, sr = read_audio(path)
    except AudioError as exc:
        raise BackendError(f"the system voice wrote audio that cannot be read ({exc}); {HINT}") from None
    finally:
        shutil.rmtree(path.parent, ignore_errors=True)
    utt = align_recording(script, phoneset, samples, sr, voice=voice if voice.startswith(PREFIX) else PREFIX + voice,
                          backend="system")
    from dataclasses import replace

    return replace(utt, rate=int(rate), pitch=int(pitch))
