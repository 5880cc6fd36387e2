"""The utterance types every stage shares: timed phones and words over a backend's audio, and the builder
that maps a backend's timed IPA symbols onto them."""

from __future__ import annotations

import wave
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from .errors import AudioError
from .phonemes import PhoneSet, describe_symbol
from .ownership import own_words
from .script import Script


@dataclass(frozen=True)
class Phone:
    """A timed phone; ``word`` indexes ``Script.words`` (None for pauses)."""

    phone: str
    ipa: str
    start: float
    end: float
    word: int | None
    stress: str | None = None

    @property
    def duration(self) -> float:
        return self.end - self.start


@dataclass(frozen=True)
class WordTiming:
    index: int
    text: str
    start: float
    end: float
    confidence: float | None = None   # 0–1 when the timing comes from alignment


@dataclass(frozen=True)
class Utterance:
    """What a backend produced: everything later stages need, so edits re-run without new TTS."""

    text: str
    samples: np.ndarray = field(repr=False)  # float32 mono; empty in silent mode
    sample_rate: int
    duration: float
    phones: tuple[Phone, ...]
    words: tuple[WordTiming, ...]
    pauses: tuple[tuple[float, float], ...]
    voice: str
    rate: int
    pitch: int
    backend: str
    warnings: tuple[str, ...] = ()
    # the engine's own 16-bit samples (``samples`` × 32768) when the backend has them: written to WAV as they are
    pcm: np.ndarray | None = field(default=None, repr=False, compare=False)

    @property
    def has_audio(self) -> bool:
        return self.samples.size > 0

    def save_wav(self, path: str | Path) -> Path:
        """Write the audio as 16-bit PCM WAV."""
        path = Path(path)
        if not self.has_audio:
            raise AudioError(f"no audio to save to {path}: this utterance was made in silent mode")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            if self.pcm is not None and self.pcm.ndim == 1:  # the engine's own 16-bit samples: written as they are
                with wave.open(str(path), "wb") as out:
                    out.setnchannels(1)
                    out.setsampwidth(2)
                    out.setframerate(self.sample_rate)
                    out.writeframes(np.ascontiguousarray(self.pcm, dtype="<i2").tobytes())
            else:
                import soundfile

                soundfile.write(str(path), self.samples, self.sample_rate, subtype="PCM_16")
        except (OSError, RuntimeError, wave.Error) as exc:
            raise AudioError(f"cannot write {path}: {exc}") from None
        return path


@dataclass(frozen=True)
class TimedSymbol:
    """Backend output before the phone set: an IPA phoneme name ('' = pause) over [start, end)."""

    ipa: str
    start: float
    end: float
    char: int


def build_utterance(script: Script, symbols: Sequence[TimedSymbol], phoneset: PhoneSet, *, samples: np.ndarray,
                    sample_rate: int, duration: float, voice: str, rate: int, pitch: int, backend: str,
                    pcm: np.ndarray | None = None, count: Callable[[str], int] | None = None) -> Utterance:
    """Map a backend's timed IPA symbols onto phone ids and the script's words; ``count`` (a word's phonemes
    said alone) lets a word the engine joined to the one before take its own phonemes back (core/ownership.py)."""
    phones: list[Phone] = []
    warnings: list[str] = []
    reported: set[str] = set()

    def add(phone: str, ipa: str, start: float, end: float, word: int | None, stress: str | None) -> None:
        if end <= start:
            return
        if phone == "sil" and phones and phones[-1].phone == "sil":
            last = phones.pop()
            start, ipa = last.start, last.ipa
        phones.append(Phone(phone, ipa, start, end, word, stress))

    symbols = own_words(script, _unmerge(symbols, sample_rate), count)
    cursor = 0.0
    engine_char, engine_word, begun = None, 0, set()
    split: dict[str, tuple] = {}  # an eSpeak phoneme name → its phone ids, worked out once per name
    for sym in symbols:
        if sym.start > cursor:
            add("sil", "", cursor, sym.start, None, None)
        cursor = max(cursor, sym.end)
        if not sym.ipa:
            add("sil", "", sym.start, sym.end, None, None)
            continue
        if sym.char == engine_char:
            word = engine_word
        else:  # the engine started a new word
            word = script.word_at(sym.char)
            engine_char = sym.char
            # eSpeak sometimes reports a word a character or two early (inside the previous word,
            # e.g. "much" in "so much"): a second engine word that starts inside a word already
            # begun, right before the next one, is that next word
            w = script.words[word]
            if (word in begun and sym.char > w.start and word + 1 < len(script.words)
                    and script.words[word + 1].start - sym.char <= 2):
                word += 1
            begun.add(word)
            engine_word = word
        if sym.ipa not in split:
            split[sym.ipa] = phoneset.split_ipa(sym.ipa)
        parts, stress, unknown = split[sym.ipa]
        for ch in unknown:
            if ch not in reported:
                reported.add(ch)
                warnings.append(f"eSpeak symbol {describe_symbol(ch)} in {sym.ipa!r} (word "
                                f"{script.words[word].text!r}) is not in {phoneset.file}; "
                                f"spoken with the {phoneset.fallback!r} mouth")
        if len(parts) == 1:
            phone = parts[0][0]
            add(phone, sym.ipa, sym.start, sym.end, word, stress if phoneset.is_vowel(phone) else None)
            continue
        weights = np.array([max(phoneset.durations[p], 0.02) for p, _ in parts])
        edges = sym.start + (sym.end - sym.start) * np.concatenate(([0.0], np.cumsum(weights) / weights.sum()))
        if sample_rate:  # split phonemes on whole samples, like the engine's own boundaries
            edges = np.round(edges * sample_rate) / sample_rate
        for (phone, part), a, b in zip(parts, edges[:-1], edges[1:]):
            add(phone, part, float(a), float(b), word, stress if phoneset.is_vowel(phone) else None)
    if duration > cursor:
        add("sil", "", cursor, duration, None, None)
    words = word_timings(script, phones)
    pauses = tuple((p.start, p.end) for p in phones if p.phone == "sil")
    return Utterance(script.text, samples, sample_rate, duration, tuple(phones), tuple(words), pauses,
                     voice, rate, pitch, backend, tuple(warnings), pcm)


MERGED_SHARE = 0.4  # of the phoneme before, for one the engine reports with no duration


def _unmerge(symbols: Sequence[TimedSymbol], sample_rate: int) -> list[TimedSymbol]:
    """eSpeak folds a syllable-final l into its vowel ("sells", "mill") and reports the l with no duration,
    at the next phoneme's start: the mouth would never show it. Such a phoneme takes the last part of the
    one before (speech labels give a post-vocalic liquid 0.4–0.55 of the pair)."""
    out = list(symbols)
    for i in range(1, len(out)):
        sym, prev = out[i], out[i - 1]
        if sym.ipa and sym.end <= sym.start and prev.ipa and prev.end > prev.start and abs(prev.end - sym.start) < 1e-9:
            cut = prev.end - MERGED_SHARE * (prev.end - prev.start)
            if sample_rate:
                cut = round(cut * sample_rate) / sample_rate
            if prev.start < cut < prev.end:
                out[i - 1] = TimedSymbol(prev.ipa, prev.start, cut, prev.char)
                out[i] = TimedSymbol(sym.ipa, cut, prev.end, sym.char)
    return out


def word_timings(script: Script, phones: Sequence[Phone], confidence: Sequence[float] | None = None
                 ) -> tuple[WordTiming, ...]:
    """Each script word from its first phone's start to its last phone's end; a word without phones
    (punctuation alone) sits, zero-length, at the end of the word before."""
    spans: dict[int, list[float]] = {}
    for p in phones:
        if p.word is not None:
            span = spans.setdefault(p.word, [p.start, p.end])
            span[1] = p.end
    words = []
    previous_end = 0.0
    for i, w in enumerate(script.words):
        start, end = spans.get(i, (previous_end, previous_end))
        conf = None if confidence is None else float(round(confidence[i], 3))
        words.append(WordTiming(i, w.text, start, end, conf))
        previous_end = end
    return tuple(words)
