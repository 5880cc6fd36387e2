"""eSpeak's phonemes for words without audio, through phonemizer and the bundled eSpeak NG library."""

from __future__ import annotations

import threading
from typing import Callable

from ..errors import BackendError

_backends: dict[str, object] = {}
_lock = threading.Lock()


def _backend(language: str):
    with _lock:
        if language not in _backends:
            try:
                import espeakng_loader
                from phonemizer.backend import EspeakBackend
                from phonemizer.backend.espeak.wrapper import EspeakWrapper
            except ImportError as exc:
                raise BackendError(f"phonemes without audio need phonemizer and espeakng-loader: {exc}") from None
            EspeakWrapper.set_library(espeakng_loader.get_library_path())
            EspeakWrapper.set_data_path(espeakng_loader.get_data_path())
            try:
                _backends[language] = EspeakBackend(language, with_stress=True, preserve_punctuation=False,
                                                    language_switch="remove-flags")
            except RuntimeError as exc:
                raise BackendError(f"unknown eSpeak voice/language {language!r}: {exc}") from None
        return _backends[language]


def phonemize_words(words: list[str], language: str) -> list[list[str]]:
    """eSpeak phoneme names (IPA, with stress marks) for each word, through phonemizer."""
    from phonemizer.separator import Separator

    backend = _backend(language)
    with _lock:
        out = backend.phonemize(words, separator=Separator(phone="_", word=" ", syllable=None), strip=True)
    return [[u for u in line.replace(" ", "_").split("_") if u] for line in out]


def phoneme_count(language: str) -> Callable[[str], int]:
    """How many eSpeak phonemes a word has said alone in ``language`` (0 when phonemizer cannot tell)."""

    def count(word: str) -> int:
        try:
            return len(phonemize_words([word], language)[0])
        except (BackendError, RuntimeError, IndexError):
            return 0

    return count
