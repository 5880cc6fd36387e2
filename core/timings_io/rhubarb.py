"""Rhubarb Lip Sync TSV files in: one mouth shape (A–H, X) per cue."""

from __future__ import annotations

from pathlib import Path

from .timings import RHUBARB_SHAPES, Timings, TimingsError, check_time, read_text


def read_rhubarb_tsv(path: str | Path) -> Timings:
    """Rhubarb Lip Sync TSV: ``<seconds>\\t<shape A–H or X>`` per line; each cue lasts until the next."""
    path = Path(path)
    cues = []
    for n, line in enumerate(read_text(path).splitlines(), start=1):
        if not line.strip():
            continue
        parts = line.split()
        if len(parts) != 2:
            raise TimingsError(path, f"expected '<time> <mouth shape>', found {line.strip()!r}", n)
        try:
            t = float(parts[0])
        except ValueError:
            raise TimingsError(path, f"time {parts[0]!r} is not a number", n) from None
        check_time(path, t, n)
        shape = parts[1].upper()
        if shape not in RHUBARB_SHAPES:
            raise TimingsError(path, f"unknown Rhubarb mouth shape {parts[1]!r}; expected A–H or X", n)
        if cues and t < cues[-1][0]:
            raise TimingsError(path, f"time {t:g} is earlier than the cue before it", n)
        cues.append((t, shape))
    if not cues:
        raise TimingsError(path, "no mouth cues in the file")
    spans = [(s, cues[i + 1][0] if i + 1 < len(cues) else s + (0.0 if shape == "X" else 0.05), shape)
             for i, (s, shape) in enumerate(cues)]
    return rhubarb_timings(spans, max(spans[-1][1], 0.0), "rhubarb-tsv")


def rhubarb_timings(spans, duration: float, kind: str) -> Timings:
    phones = [(RHUBARB_SHAPES[shape][0], f"rhubarb:{shape}", s, e, None) for s, e, shape in spans if e > s]
    return Timings([], phones, duration, kind)
