"""A line's output folder: atomic file writes and the stamp (`batch.json`) that `--resume` trusts.

The stamp is written last and removed first, so a run killed anywhere leaves either a complete, stamped folder or
one that resume redoes.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

STAMP = "batch.json"
OUTPUT_NAMES = ("animation.json", "speech.wav", "timings.TextGrid", "timings.dat")  # what a line can write


def write_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temp file in the same folder and `os.replace`."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as f:
            f.write(data)  # no fsync: replace is atomic against a killed process (the case resume guards)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def remove_temp_files(folder: Path) -> None:
    """Remove the temp files (``.NAME.PID.tmp``) a killed run left in ``folder``."""
    for p in folder.glob(".*.tmp"):
        p.unlink(missing_ok=True)


def read_stamp(folder: Path) -> dict | None:
    """The folder's stamp (``{"hash", "files": {name: size}}``), or None when missing or unreadable."""
    try:
        doc = json.loads((folder / STAMP).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) and isinstance(doc.get("files"), dict) else None


def is_current(folder: Path, input_hash: str) -> bool:
    """True when the folder holds complete outputs made from inputs with this hash."""
    stamp = read_stamp(folder)
    if stamp is None or stamp.get("hash") != input_hash:
        return False
    for name, size in stamp["files"].items():
        try:
            if (folder / name).stat().st_size != size:
                return False
        except OSError:
            return False
    return True


def clear(folder: Path) -> None:
    """Remove the stamp, then the files it listed and any temp file (a worker lost mid-write): a failed line leaves
    nothing stale behind."""
    stamp = read_stamp(folder)
    (folder / STAMP).unlink(missing_ok=True)
    remove_temp_files(folder)
    for name in {*OUTPUT_NAMES, *(stamp or {}).get("files", {})}:
        if "/" not in name and os.sep not in name:
            (folder / name).unlink(missing_ok=True)


def write_line(folder: Path, input_hash: str, files: tuple[tuple[str, bytes], ...]) -> None:
    """Replace a line's outputs: drop the old stamp, write each file atomically, then the new stamp."""
    folder.mkdir(parents=True, exist_ok=True)
    old = read_stamp(folder)
    (folder / STAMP).unlink(missing_ok=True)
    remove_temp_files(folder)
    names = {name for name, _ in files}
    for name in {*OUTPUT_NAMES, *(old or {}).get("files", {})} - names:  # a file the new outputs do not have
        if "/" not in name and os.sep not in name:
            (folder / name).unlink(missing_ok=True)
    for name, data in files:
        write_atomic(folder / name, data)
    doc = {"hash": input_hash, "files": {name: len(data) for name, data in files}}
    write_atomic(folder / STAMP, json.dumps(doc, sort_keys=True).encode())
