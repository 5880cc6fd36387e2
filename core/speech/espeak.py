"""The bundled eSpeak NG (PyPI espeakng-loader) through ctypes: audio plus the engine's own phoneme events."""

from __future__ import annotations

import _ctypes
import atexit
import ctypes
import os
import shutil
import sys
import tempfile
import threading
import uuid
from dataclasses import dataclass

import numpy as np

from ..errors import BackendError, Cancelled
from ..phonemes import PhoneSet
from ..prosody import ProsodyRules, needs_ssml, to_ssml, word_prosody
from ..script import Script
from ..utterance import TimedSymbol, Utterance, build_utterance
from .phonemize import phoneme_count

AUDIO_OUTPUT_SYNCHRONOUS = 0x02
INITIALIZE_PHONEME_EVENTS = 0x0001
INITIALIZE_PHONEME_IPA = 0x0002
CHARS_UTF8 = 1
SSML = 0x10  # espeakSSML: the text is SSML (<prosody> per word)
POS_CHARACTER = 1
EVENT_LIST_TERMINATED, EVENT_WORD, EVENT_PHONEME = 0, 1, 7
# espeak_PARAMETER ids and the engine's defaults; all are set before every utterance so
# that nothing one call changed leaks into the next.
PARAM_RATE, PARAM_VOLUME, PARAM_PITCH, PARAM_RANGE, PARAM_PUNCTUATION, PARAM_CAPITALS, PARAM_WORDGAP = 1, 2, 3, 4, 5, 6, 7
DEFAULT_RATE, DEFAULT_PITCH = 175, 50
MIN_RATE, MAX_RATE = 80, 450


class _EventId(ctypes.Union):
    _fields_ = [("number", ctypes.c_int), ("name", ctypes.c_char_p), ("string", ctypes.c_char * 8)]


class _Event(ctypes.Structure):
    _fields_ = [("type", ctypes.c_int), ("unique_identifier", ctypes.c_uint), ("text_position", ctypes.c_int),
                ("length", ctypes.c_int), ("audio_position", ctypes.c_int), ("sample", ctypes.c_int),
                ("user_data", ctypes.c_void_p), ("id", _EventId)]


class _VoiceStruct(ctypes.Structure):
    _fields_ = [("name", ctypes.c_char_p), ("languages", ctypes.c_char_p), ("identifier", ctypes.c_char_p),
                ("gender", ctypes.c_ubyte), ("age", ctypes.c_ubyte), ("variant", ctypes.c_ubyte),
                ("xx1", ctypes.c_ubyte), ("score", ctypes.c_int), ("spare", ctypes.c_void_p)]


_CALLBACK = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(ctypes.c_short), ctypes.c_int, ctypes.POINTER(_Event))


@dataclass(frozen=True)
class PhonemeEvent:
    """One eSpeak phoneme event: sample index where it starts, IPA name ('' = pause), 0-based char index."""

    sample: int
    ipa: str
    char: int


@dataclass(frozen=True)
class RawSpeech:
    samples: np.ndarray  # float32 mono in [-1, 1]
    sample_rate: int
    events: tuple[PhonemeEvent, ...]
    pcm: np.ndarray      # the engine's own int16 samples (``samples`` = pcm / 32768): WAV files are written from it


class _Engine:
    """One private copy of libespeak-ng, used for one utterance and unloaded.

    eSpeak keeps function-static state (e.g. the pitch-flutter phase in wavegen.c) that
    no API call resets, so a second utterance in the same library comes out a few
    samples different. A private copy of the library starts from its initial state
    every time (about 3 ms); it also means nothing set for one call leaks into the next.
    """

    def __init__(self) -> None:
        try:
            import espeakng_loader
        except ImportError as exc:
            raise BackendError(f"the bundled eSpeak NG is missing (espeakng-loader): {exc}") from None
        source = espeakng_loader.get_library_path()
        self.path = os.path.join(_private_dir(), f"{uuid.uuid4().hex}{os.path.splitext(source)[1]}")
        try:
            shutil.copyfile(source, self.path)
            self.lib = ctypes.CDLL(self.path)
        except OSError as exc:
            self._remove_copy()
            raise BackendError(f"cannot load the bundled libespeak-ng ({source}): {exc}") from None
        lib = self.lib
        lib.espeak_Initialize.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_char_p, ctypes.c_int]
        lib.espeak_Synth.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_uint, ctypes.c_int, ctypes.c_uint,
                                     ctypes.c_uint, ctypes.c_void_p, ctypes.c_void_p]
        lib.espeak_SetVoiceByName.argtypes = [ctypes.c_char_p]
        lib.espeak_SetParameter.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_int]
        lib.espeak_ListVoices.restype = ctypes.POINTER(ctypes.POINTER(_VoiceStruct))
        lib.espeak_ListVoices.argtypes = [ctypes.c_void_p]
        data = espeakng_loader.get_data_path().encode()
        self.sample_rate = lib.espeak_Initialize(
            AUDIO_OUTPUT_SYNCHRONOUS, 0, data, INITIALIZE_PHONEME_EVENTS | INITIALIZE_PHONEME_IPA)
        if self.sample_rate <= 0:
            self.close()
            raise BackendError(f"eSpeak NG failed to initialise with data at {data.decode()}")
        # espeak_Initialize seeds eSpeak's noise generator (breath and frication of voice variants such as +f3)
        # from the clock: the same line came out differently from one second to the next. A fixed seed makes
        # the same text give the same audio every time (the API exists from eSpeak NG 1.51)
        if hasattr(lib, "espeak_ng_SetRandSeed"):
            lib.espeak_ng_SetRandSeed.argtypes = [ctypes.c_long]
            lib.espeak_ng_SetRandSeed(1)
        self._chunks: list[bytes] = []
        self._events: list[PhonemeEvent] = []
        self._progress = None
        self._length = 1
        self._cancelled = False
        # The C side holds only a raw pointer: this attribute keeps the callback alive.
        self._callback = _CALLBACK(self._on_synth)
        lib.espeak_SetSynthCallback(self._callback)

    def close(self) -> None:
        lib, self.lib = self.lib, None
        if lib is not None:
            lib.espeak_Terminate()
            handle = lib._handle
            del lib
            if sys.platform == "win32":
                _ctypes.FreeLibrary(handle)
            else:
                _ctypes.dlclose(handle)
        self._remove_copy()

    def _remove_copy(self) -> None:
        try:
            os.unlink(self.path)
        except OSError:
            pass

    def __enter__(self) -> "_Engine":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _on_synth(self, wav, count, events) -> int:
        if count > 0:
            self._chunks.append(ctypes.string_at(wav, count * 2))
        i = 0
        while events[i].type != EVENT_LIST_TERMINATED:
            ev = events[i]
            if ev.type == EVENT_PHONEME:
                name = bytes(ev.id.string).split(b"\0", 1)[0].decode("utf-8", "replace")
                self._events.append(PhonemeEvent(int(ev.sample), name, max(int(ev.text_position) - 1, 0)))
            i += 1
        if self._progress is not None and self._events:
            if self._progress(min(self._events[-1].char / self._length, 1.0)) is False:
                self._cancelled = True
                return 1  # tells eSpeak to stop
        return 0

    def voices(self) -> list[tuple[str, str, str]]:
        """(identifier, name, language) of every installed voice."""
        arr = self.lib.espeak_ListVoices(None)
        out = []
        i = 0
        while arr[i]:
            v = arr[i].contents
            langs = v.languages or b""
            # languages: a priority byte then a NUL-terminated language name
            lang = langs[1:].split(b"\0", 1)[0].decode("utf-8", "replace") if langs else ""
            out.append(((v.identifier or b"").decode(), (v.name or b"").decode(), lang))
            i += 1
        return out

    def resolve_voice(self, voice: str) -> str:
        """A language code (``en-gb``, ``fr``), voice name or identifier, optionally ``+variant`` → identifier."""
        return match_voice(self.voices(), voice)[0]

    def synthesize(self, text: str, voice: str, rate: int, pitch: int, progress=None,
                   ssml: bool = False) -> RawSpeech:
        if not MIN_RATE <= rate <= MAX_RATE:
            raise BackendError(f"rate {rate} words per minute is outside eSpeak's range {MIN_RATE}–{MAX_RATE}")
        if not 0 <= pitch <= 100:
            raise BackendError(f"pitch {pitch} is outside 0–100 (50 is the voice's own)")
        data = text.encode("utf-8") + b"\0"
        lib = self.lib
        if lib.espeak_SetVoiceByName(self.resolve_voice(voice).encode("utf-8")) != 0:
            raise BackendError(f"eSpeak NG could not load the voice {voice!r}")
        for param, value in ((PARAM_RATE, rate), (PARAM_VOLUME, 100), (PARAM_PITCH, pitch), (PARAM_RANGE, 50),
                             (PARAM_PUNCTUATION, 0), (PARAM_CAPITALS, 0), (PARAM_WORDGAP, 0)):
            lib.espeak_SetParameter(param, value, 0)
        self._chunks, self._events = [], []
        self._progress, self._length, self._cancelled = progress, max(len(text), 1), False
        try:
            flags = CHARS_UTF8 | (SSML if ssml else 0)
            err = lib.espeak_Synth(data, len(data), 0, POS_CHARACTER, 0, flags, None, None)
            lib.espeak_Synchronize()
            chunks, events = self._chunks, self._events
        finally:
            self._chunks, self._events = [], []
        if self._cancelled:
            raise Cancelled("cancelled while synthesising; nothing was changed")
        if err != 0:
            raise BackendError(f"eSpeak NG could not synthesise the text (error {err})")
        pcm = np.frombuffer(b"".join(chunks), dtype=np.int16)
        chunks.clear()  # an hour of speech is 160 MB of PCM: don't hold it twice
        samples = pcm.astype(np.float32)
        samples *= 1.0 / 32768.0
        return RawSpeech(samples, self.sample_rate, tuple(events), pcm)


def match_voice(voices: list[tuple[str, str, str]], voice: str) -> tuple[str, str]:
    """(identifier[+variant], language) of ``voice`` among (identifier, name, language) rows."""
    base, _, variant = voice.strip().partition("+")
    want = base.lower()
    found = None
    if want:
        found = next((v for v in voices if want in (v[0].lower(), v[1].lower(), v[2].lower(),
                                                     v[0].lower().rsplit("/", 1)[-1])), None)
        if found is None:  # "fr" → the first voice of that language ("fr-fr")
            found = next((v for v in voices if v[2].lower().split("-")[0] == want), None)
    if found is None:
        raise BackendError(f"unknown eSpeak voice {voice!r}; try en-us, en-gb, es, fr, de … "
                           "(python -m expressive_speech --list-voices)")
    ident = found[0]
    if variant:
        import espeakng_loader

        if not os.path.exists(os.path.join(espeakng_loader.get_data_path(), "voices", "!v", variant)):
            raise BackendError(f"unknown eSpeak voice variant {variant!r} in {voice!r}")
        ident += "+" + variant
    return ident, found[2]


_voices: list[tuple[str, str, str]] = []


def voice_language(voice: str) -> str:
    """The language code eSpeak uses for ``voice`` (``fr`` → ``fr-fr``), e.g. for phonemizer."""
    if not _voices:
        _voices.extend(list_voices())
    return match_voice(_voices, voice)[1]


_lock = threading.Lock()  # eSpeak's callback API is process-wide: one utterance at a time
_dir: str | None = None


def _private_dir() -> str:
    global _dir
    if _dir is None:
        _dir = tempfile.mkdtemp(prefix="expressive-speech-espeak-")
        atexit.register(shutil.rmtree, _dir, ignore_errors=True)
    return _dir


def synthesize(text: str, voice: str = "en-us", rate: int = DEFAULT_RATE, pitch: int = DEFAULT_PITCH,
               progress=None, ssml: bool = False) -> RawSpeech:
    """Speak ``text`` (SSML with ``ssml``) with the bundled engine; returns samples and the phoneme events.

    ``progress(fraction)`` is called as synthesis advances; returning False cancels.
    """
    with _lock, _Engine() as engine:
        return engine.synthesize(text, voice, int(rate), int(pitch), progress, ssml)


def synthesize_script(script: Script, voice: str = "en-us", rate: int = DEFAULT_RATE, pitch: int = DEFAULT_PITCH,
                      progress=None, prosody: ProsodyRules | None = None) -> RawSpeech:
    """The script's plain text spoken, each word with its emotion's prosody (as SSML) when ``prosody`` is given;
    event positions index ``script.text``. A line without prosody goes to the engine as plain text."""
    changes = word_prosody(script, prosody) if prosody is not None else []
    if not needs_ssml(changes):
        return synthesize(script.text, voice, rate, pitch, progress)
    ssml, origin = to_ssml(script.text, script.words, changes)
    raw = synthesize(ssml, voice, rate, pitch, progress, ssml=True)
    end = len(script.text)
    events = tuple(PhonemeEvent(ev.sample, ev.ipa, origin[ev.char] if ev.char < len(origin) else end)
                   for ev in raw.events)
    return RawSpeech(raw.samples, raw.sample_rate, events, raw.pcm)


def timed_symbols(raw: RawSpeech, *, offset: int = 0, char_offset: int = 0) -> list[TimedSymbol]:
    """The engine's phoneme events as timed symbols: each lasts until the next (the last to the end of the audio);
    ``offset`` (samples) and ``char_offset`` place a piece of a longer text."""
    sr, n, events = raw.sample_rate, raw.samples.size, raw.events
    return [TimedSymbol(ev.ipa, (offset + ev.sample) / sr, (offset + (events[i + 1].sample if i + 1 < len(events)
                                                                        else n)) / sr, ev.char + char_offset)
            for i, ev in enumerate(events)]


def speak(script: Script, phoneset: PhoneSet, *, voice: str = "en-us", rate: int = DEFAULT_RATE,
          pitch: int = DEFAULT_PITCH, progress=None, prosody: ProsodyRules | None = None) -> Utterance:
    """The espeak backend: the script's plain text spoken by the bundled engine (with ``prosody``, each word in its
    emotion's voice), timed by its own events."""
    raw = synthesize_script(script, voice, rate, pitch, progress, prosody)
    sr, n = raw.sample_rate, raw.samples.size
    return build_utterance(script, timed_symbols(raw), phoneset, samples=raw.samples, sample_rate=sr,
                           duration=n / sr, voice=voice, rate=rate, pitch=pitch, backend="espeak", pcm=raw.pcm,
                           count=phoneme_count(voice_language(voice)))


def list_voices() -> list[tuple[str, str, str]]:
    """(identifier, name, language) of every bundled voice."""
    with _lock, _Engine() as engine:
        return engine.voices()
