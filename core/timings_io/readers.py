"""Any supported timing file in, by its extension."""

from __future__ import annotations

from pathlib import Path

from ..phonemes import PhoneSet
from .jsonfile import read_json
from .moho import read_moho
from .rhubarb import read_rhubarb_tsv
from .textgrid import read_textgrid
from .timings import Timings, TimingsError


def read_timings(path: str | Path, phoneset: PhoneSet, fps: float = 24.0) -> Timings:
    """Any supported timing file, by extension (.TextGrid, .tsv/.txt, .json, .dat)."""
    path = Path(path)
    if not path.exists():
        raise TimingsError(path, "the timing file does not exist")
    suffix = path.suffix.lower()
    if suffix == ".textgrid":
        return read_textgrid(path, phoneset)
    if suffix in (".tsv", ".txt"):
        return read_rhubarb_tsv(path)
    if suffix == ".json":
        return read_json(path, phoneset)
    if suffix in (".dat", ".pgo"):
        return read_moho(path, fps)
    raise TimingsError(path, f"unknown timing file type {path.suffix!r}; expected .TextGrid, .tsv, .json or .dat")
