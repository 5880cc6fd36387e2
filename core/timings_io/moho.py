"""Moho / Papagayo switch files in: ``MohoSwitch1`` then ``<frame> <Preston Blair phoneme>`` lines."""

from __future__ import annotations

import re
from pathlib import Path

from .timings import MAX_SECONDS, MOHO_PHONES, Timings, TimingsError, read_text


def read_moho(path: str | Path, fps: float = 24.0) -> Timings:
    """Moho / Papagayo switch file: ``MohoSwitch1`` then ``<frame> <Preston Blair phoneme>`` lines (frame 1 = 0 s)."""
    path = Path(path)
    lines = read_text(path).splitlines()
    if not lines or lines[0].strip() != "MohoSwitch1":
        raise TimingsError(path, "not a Moho switch file: the first line must be 'MohoSwitch1'", 1)
    keys = []
    lower = {k.lower(): k for k in MOHO_PHONES}
    for n, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        parts = line.split()
        if len(parts) != 2 or not re.fullmatch(r"-?\d+", parts[0]):
            raise TimingsError(path, f"expected '<frame> <phoneme>', found {line.strip()!r}", n)
        if len(parts[0]) > 12 or (int(parts[0]) - 1) / fps > MAX_SECONDS:  # frames up to 1 count as 0 s
            raise TimingsError(path, f"frame {parts[0][:20]} is past {MAX_SECONDS:g} s at {fps:g} fps", n)
        name = lower.get(parts[1].lower())
        if name is None:
            raise TimingsError(path, f"unknown phoneme {parts[1]!r}; expected one of {', '.join(MOHO_PHONES)}", n)
        frame = int(parts[0])
        if keys and frame < keys[-1][0]:
            raise TimingsError(path, f"frame {frame} comes before the frame above it ({keys[-1][0]})", n)
        keys.append((frame, name))
    if not keys:
        raise TimingsError(path, "no phonemes in the file", max(len(lines), 1))
    times = [(max(f - 1, 0)) / fps for f, _ in keys]
    phones = []
    for i, (_, name) in enumerate(keys):
        start = times[i]
        end = times[i + 1] if i + 1 < len(keys) else start + (0.0 if name == "rest" else 1.0 / fps)
        if end > start:
            phones.append((MOHO_PHONES[name], f"moho:{name}", start, end, None))
    duration = max(times[-1], phones[-1][3] if phones else 0.0)
    return Timings([], phones, duration, "moho")
