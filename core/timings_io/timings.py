"""What a timing file holds before it meets a script (Timings), its errors, and the label tables shared by the
readers and writers."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import SpeechError
from ..phonemes import PhoneSet

SILENCE_LABELS = {"", "sil", "sp", "<eps>", "<sil>", "silence", "pau", "#", "_"}
ARPABET_STRESS = {"0": None, "1": "primary", "2": "secondary"}
STRESS_DIGIT = {None: "0", "primary": "1", "secondary": "2"}

# Rhubarb Lip Sync mouth shapes (its README): shape → (a phone whose viseme recipe shows it, abstract recipe)
RHUBARB_SHAPES = {
    "A": ("m", {"bmp": 1.0}),                    # closed: P B M
    "B": ("t", {"dst": 1.0}),                    # slightly open, clenched teeth: most consonants, EE
    "C": ("eh", {"eh": 1.0}),                    # open: EH AE
    "D": ("aa", {"aah": 0.5, "bigaah": 0.5}),    # wide open: AA
    "E": ("ao", {"aah": 0.7, "oh": 0.3}),        # slightly rounded: AO ER
    "F": ("uw", {"oohq": 1.0}),                  # puckered: UW OW W
    "G": ("f", {"fv": 1.0}),                     # upper teeth on lower lip: F V
    "H": ("l", {"n": 1.0}),                      # tongue raised: long L
    "X": ("sil", {}),                            # idle / rest
}
# Preston Blair / Papagayo phoneme set of Moho switch files → a phone that shows it
MOHO_PHONES = {"AI": "aa", "E": "eh", "O": "ow", "U": "uw", "etc": "t", "L": "l", "WQ": "w", "MBP": "m",
               "FV": "f", "rest": "sil"}
TO_MOHO = {**{p: "AI" for p in ("aa", "ae", "ah", "ax", "ay", "aw")},
           **{p: "E" for p in ("eh", "ey", "ih", "iy", "y", "er")},
           **{p: "O" for p in ("ao", "ow", "oy")}, **{p: "U" for p in ("uw", "uh")},
           "w": "WQ", "m": "MBP", "b": "MBP", "p": "MBP", "f": "FV", "v": "FV", "l": "L", "sil": "rest"}
PLACEHOLDER_WORD = "(speech)"
MAX_SECONDS = 3600.0   # one hour: a time beyond it in a timing file is a typo, not a line of speech


class TimingsError(SpeechError):
    """A timing file that cannot be read: names the file and, where known, the line (1-based)."""

    def __init__(self, file: str | Path, message: str, line: int | None = None):
        self.file, self.line, self.reason = str(file), line, message
        super().__init__(f"{file}" + (f", line {line}" if line else "") + f": {message}")


@dataclass
class Timings:
    """What a timing file holds, before it meets a script: words and phones in seconds."""

    words: list[tuple[str, float, float]]
    phones: list[tuple[str, str, float, float, str | None]]   # (phone id, label, start, end, stress)
    duration: float
    kind: str
    warnings: list[str] = field(default_factory=list)
    emotions: list[tuple[str, float]] | None = None            # per word, from our own JSON


def check_time(path: str | Path, value: float, line: int | None, what: str = "time") -> float:
    """``value`` in seconds if it is finite and within 0 … MAX_SECONDS, else a TimingsError at ``line``."""
    if not math.isfinite(value):
        raise TimingsError(path, f"{what} {value!r} is not a finite number", line)
    if value < 0.0 or value > MAX_SECONDS:
        raise TimingsError(path, f"{what} {value:g} s is outside 0 … {MAX_SECONDS:g} s", line)
    return float(value)


def check_count(path: str | Path, value: float, line: int | None, what: str, limit: int) -> int:
    """A count read from a file (tiers, intervals): a whole number from 0 to ``limit``, else a TimingsError."""
    if not math.isfinite(value) or value != int(value) or not 0 <= value <= limit:
        raise TimingsError(path, f"{what} {value!r} is not a whole number from 0 to {limit}", line)
    return int(value)


def read_text(path: Path) -> str:
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise TimingsError(path, f"cannot read the file ({exc.strerror or exc})") from None
    for bom, enc in ((b"\xff\xfe", "utf-16-le"), (b"\xfe\xff", "utf-16-be"), (b"\xef\xbb\xbf", "utf-8-sig")):
        if raw.startswith(bom):
            return raw[len(bom):].decode(enc, errors="replace") if enc != "utf-8-sig" else raw.decode(enc)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise TimingsError(path, "not UTF-8 or UTF-16 text", line) from None


def phone_from_label(label: str, phoneset: PhoneSet, warnings: list[str]) -> tuple[str, str | None]:
    """An aligner's phone label (ARPAbet with stress digit, our id, or IPA) → (phone id, stress)."""
    raw = label.strip()
    if raw.lower() in SILENCE_LABELS:
        return "sil", None
    if raw.lower() == "spn":  # MFA: spoken noise
        return phoneset.fallback, None
    m = re.fullmatch(r"([A-Za-z]+)([012])?", raw)
    if m:
        pid = phoneset.canonical(m.group(1))
        if pid is not None:
            return pid, ARPABET_STRESS[m.group(2)] if m.group(2) and phoneset.is_vowel(pid) else None
    parts, stress, unknown = phoneset.split_ipa(raw)
    if parts and not unknown:
        return parts[0][0], stress if phoneset.is_vowel(parts[0][0]) else None
    msg = f"phone label {raw!r} is not ARPAbet, a phone id or known IPA; shown with the {phoneset.fallback!r} mouth"
    if msg not in warnings:
        warnings.append(msg)
    return (parts[0][0] if parts else phoneset.fallback), None
