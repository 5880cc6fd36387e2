"""An Utterance's timings as a small JSON-able dict (no audio): what a saved line keeps so it can be
re-animated after the file is reopened, without running the speech engine again."""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from .errors import SpeechError
from .utterance import Phone, Utterance, WordTiming

FORMAT = 1


def utterance_to_dict(utterance: Utterance) -> dict[str, Any]:
    return {
        "format": FORMAT, "text": utterance.text, "duration": utterance.duration,
        "sample_rate": utterance.sample_rate, "voice": utterance.voice, "rate": utterance.rate,
        "pitch": utterance.pitch, "backend": utterance.backend,
        "phones": [[p.phone, p.ipa, p.start, p.end, -1 if p.word is None else p.word, p.stress or ""]
                   for p in utterance.phones],
        "words": [[w.text, w.start, w.end] for w in utterance.words],
        "warnings": list(utterance.warnings),
    }


def utterance_from_dict(data: dict[str, Any]) -> Utterance:
    """Rebuild the timings (``samples`` empty: the audio lives in its WAV / sound strip)."""
    try:
        if data.get("format") != FORMAT:
            raise ValueError(f"unknown format {data.get('format')!r}")
        phones = tuple(Phone(str(p), str(ipa), float(a), float(b), None if int(w) < 0 else int(w), s or None)
                       for p, ipa, a, b, w, s in data["phones"])
        words = tuple(WordTiming(i, str(t), float(a), float(b)) for i, (t, a, b) in enumerate(data["words"]))
        pauses = tuple((p.start, p.end) for p in phones if p.phone == "sil")
        return Utterance(str(data["text"]), np.zeros(0, np.float32), int(data["sample_rate"]),
                         float(data["duration"]), phones, words, pauses, str(data["voice"]), int(data["rate"]),
                         int(data["pitch"]), str(data["backend"]), tuple(map(str, data.get("warnings", ()))))
    except (KeyError, TypeError, ValueError) as exc:
        raise SpeechError(f"the stored line timings are not readable ({exc}); speak the line again") from None


def dumps(utterance: Utterance) -> str:
    return json.dumps(utterance_to_dict(utterance), ensure_ascii=False, separators=(",", ":"))


def loads(text: str) -> Utterance:
    try:
        data = json.loads(text)
    except (TypeError, ValueError) as exc:
        raise SpeechError(f"the stored line timings are not readable ({exc}); speak the line again") from None
    if not isinstance(data, dict):
        raise SpeechError("the stored line timings are not readable; speak the line again")
    return utterance_from_dict(data)
