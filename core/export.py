"""The JSON track format of the core CLI (`animation.json`), documented in the README."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from .errors import AudioError

SCHEMA_VERSION = 1


def _num(x: float, digits: int = 4) -> float | int:
    r = round(float(x), digits)
    return int(r) if r == int(r) else r


def _nums(x, digits: int = 4) -> list[float | int]:
    """``[_num(v, digits) for v in x]``, the same numbers, rounded in one go.

    Python's round() is correctly rounded; rint of the scaled float gives the same integer except next to a
    half, where the product's own rounding may tip it: those few numbers go through round() itself."""
    x = np.asarray(x, dtype=np.float64)
    scale = 10.0 ** digits
    p = x * scale
    k = np.rint(p)
    frac = p - np.floor(p)
    unsure = ~np.isfinite(p) | (np.abs(frac - 0.5) <= 1e-6 + 8 * np.spacing(np.abs(p)))
    r = k / scale   # an exact integer over an exact power of ten: the double nearest the decimal, as round() gives
    out = r.astype(object)
    whole = r == np.floor(r)
    out[whole] = r[whole].astype(np.int64)
    for i in np.flatnonzero(unsure):
        out[i] = _num(x[i], digits)
    return out.tolist()


def performance_json(performance, audio: str | None = None) -> dict[str, Any]:
    """Performance → the animation.json document."""
    script, utt, tracks = performance.script, performance.utterance, performance.tracks
    starts, ends = _nums([t.start for t in utt.words]), _nums([t.end for t in utt.words])
    weights = _nums([w.weight for w in script.words], 3)
    words = [{"text": w.text, "start": s, "end": e, "emotion": w.emotion, "weight": g}
             for w, s, e, g in zip(script.words, starts, ends, weights)]
    for entry, t in zip(words, utt.words):
        if getattr(t, "confidence", None) is not None:  # aligned sources only (recording, system voice)
            entry["confidence"] = _num(t.confidence, 3)
    starts, ends = _nums([p.start for p in utt.phones]), _nums([p.end for p in utt.phones])
    phones = [{"phone": p.phone, "ipa": p.ipa, "start": s, "end": e, "word": p.word}
              for p, s, e in zip(utt.phones, starts, ends)]
    channels = {name: list(map(list, zip(_nums(frames, 3), _nums(values))))
                for name, (frames, values) in tracks.channels.items()}
    doc = {"version": SCHEMA_VERSION, "fps": _num(tracks.fps, 6), "duration": _num(utt.duration),
           "rig": performance.rig.id or performance.rig.name, "voice": utt.voice, "audio": audio,
           "words": words, "phones": phones, "channels": channels, "warnings": list(performance.warnings)}
    head = getattr(tracks, "head", None)
    if head is not None and len(head):  # head rotation for a head bone: [frame, pitch, yaw, roll] in degrees
        doc["head"] = [list(row) for row in zip(_nums(head[:, 0], 3), *(_nums(head[:, k], 3) for k in (1, 2, 3)))]
    gaze = getattr(tracks, "gaze", None)
    if gaze is not None and len(gaze):  # the eyes for eye bones: [frame, pitch, yaw] in degrees
        doc["gaze"] = [list(row) for row in zip(_nums(gaze[:, 0], 3), *(_nums(gaze[:, k], 3) for k in (1, 2)))]
    return doc


def write_outputs(performance, out_dir: str | Path) -> tuple[Path | None, Path]:
    """``out_dir/speech.wav`` (when there is audio) and ``out_dir/animation.json``."""
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise AudioError(f"cannot create output folder {out}: {exc.strerror or exc}") from None
    wav = performance.utterance.save_wav(out / "speech.wav") if performance.utterance.has_audio else None
    doc = performance_json(performance, wav.name if wav else None)
    path = out / "animation.json"
    try:
        path.write_text(json.dumps(doc, ensure_ascii=False, separators=(",", ":")), encoding="utf-8")
    except OSError as exc:
        raise AudioError(f"cannot write {path}: {exc.strerror or exc}") from None
    return wav, path
