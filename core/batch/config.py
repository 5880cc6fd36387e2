"""What every line of a batch shares (settings, rule files, exports), the per-line settings and the input hash that
`--resume` trusts (the up-front checks are in `checks`)."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from .manifest import Line

RULE_FILES = ("phonemes.toml", "visemes.toml", "coarticulation.toml", "expressions.toml")
EXPORT_FORMATS = {"textgrid": "timings.TextGrid", "dat": "timings.dat"}
HASH_VERSION = 1  # bump when the meaning of the hash's inputs changes
_CORE = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class BatchConfig:
    """The run's shared inputs: flat `Settings.make` keywords, an optional rules folder, timing exports."""

    settings: dict = field(default_factory=dict)
    rules_dir: Path | None = None
    exports: tuple[str, ...] = ()  # output file names, e.g. ("timings.TextGrid",)

    def rule_files(self) -> tuple[tuple[str, bytes], ...]:
        """The override rule files of ``rules_dir`` (name, bytes): shipped to workers with every job."""
        if self.rules_dir is None:
            return ()
        return tuple((name, (self.rules_dir / name).read_bytes()) for name in RULE_FILES
                     if (self.rules_dir / name).is_file())


def line_settings(line: Line, config: BatchConfig) -> dict:
    """Flat `Settings.make` keywords for one line (without the audio/timings paths, which the worker sets)."""
    values = dict(config.settings)
    if line.voice or line.language:
        values["voice"] = line.voice or line.language
    if line.rig:
        values["rig"] = line.rig
    if line.fps is not None:
        values["fps"] = line.fps
    return values


def file_digest(path: Path | None = None, data: bytes | None = None) -> str | None:
    """sha256 of a file's bytes (or of ``data``); None for no file."""
    if data is None:
        if path is None:
            return None
        data = path.read_bytes()
    return hashlib.sha256(data).hexdigest()


@lru_cache(maxsize=64)
def _tree_digest(folder: str, pattern: str) -> str:
    h = hashlib.sha256()
    for p in sorted(Path(folder).rglob(pattern)):
        h.update(p.relative_to(folder).as_posix().encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


@lru_cache(maxsize=256)
def rig_digest(rig: str) -> str:
    """sha256 of the rig preset file a name or path stands for."""
    from .. import RIGS_DIR

    path = Path(rig) if rig.endswith(".toml") else RIGS_DIR / f"{rig}.toml"
    return file_digest(path) or ""


def environment_digest(config: BatchConfig) -> str:
    """What every line's outputs depend on besides the line: the core's code, the shipped and override rules."""
    from .. import RULES_DIR

    parts = [str(HASH_VERSION), _tree_digest(str(_CORE), "*.py"), _tree_digest(str(RULES_DIR), "*.toml"),
             *(f"{name}:{file_digest(data=data)}" for name, data in config.rule_files()), *config.exports]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()


def input_hash(line: Line, settings: dict, audio: bytes | None, timings: bytes | None, environment: str) -> str:
    """The line's input hash: text, settings, the audio and timing files' bytes, rig file, environment."""
    doc = {"text": line.text, "settings": settings, "audio": file_digest(data=audio) if audio is not None else None,
           "audio_suffix": line.audio.suffix.lower() if line.audio else None,
           "timings": file_digest(data=timings) if timings is not None else None,
           "timings_suffix": line.timings.suffix.lower() if line.timings else None,
           "rig": rig_digest(str(settings.get("rig", "facegen"))), "environment": environment}
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()
