"""The phone set (rules/phonemes.toml): ids, aliases, classes, durations and eSpeak IPA → phone ids."""

from __future__ import annotations

import re
import unicodedata
from dataclasses import dataclass
from pathlib import Path

from .rulefile import RULES_DIR, Checker, read_toml

STRESS_MARKS = {"ˈ": "primary", "ˌ": "secondary"}
# Marks dropped after the longest known symbols are taken (rules/phonemes.toml says why):
# length, linking, tie bar, eSpeak's "-", aspiration, and tones (Mandarin's digits, Chao
# tone letters) — none changes the mouth.
_DROPPABLE = {"ː", "ˑ", "‿", "͡", "-", "ʰ", *"0123456789", *"˥˦˧˨˩"}
# Combining marks are dropped too (nasal ̃, syllabic ̩, dental ̪, lowered ̞ …) — except
# these, which change the lips: more rounded, less rounded. They are reported.
_MOUTH_MARKS = {"\u0339", "\u031c"}
# "(en)", "(fr)", "(pt-br)", "(piqd)": eSpeak switched language for a word; not a phone.
_LANGUAGE_SWITCH = re.compile(r"\([a-z]{2,8}(?:-[a-z0-9]+)*\)")


@dataclass(frozen=True)
class PhoneSet:
    """Validated contents of a phonemes file."""

    ids: tuple[str, ...]
    durations: dict[str, float]          # seconds
    examples: dict[str, str]
    aliases: dict[str, str]
    classes: dict[str, frozenset[str]]
    ipa: dict[str, tuple[str, ...]]
    fallback: str
    stress: dict[str, float]
    file: str = "rules/phonemes.toml"

    def canonical(self, name: str) -> str | None:
        """The phone id for an id or an alias, else None."""
        name = name.strip().lower()
        if name in self.durations:
            return name
        return self.aliases.get(name)

    def resolve(self, name: str) -> frozenset[str]:
        """A phone id, alias or ``@class`` → set of phone ids; raises ``ValueError`` saying why."""
        name = name.strip()
        if name.startswith("@"):
            members = self.classes.get(name[1:].lower())
            if members is None:
                raise ValueError(f"unknown phone class {name!r}; known: "
                                 + ", ".join("@" + c for c in sorted(self.classes)))
            return members
        phone = self.canonical(name)
        if phone is None:
            raise ValueError(f"unknown phone {name!r} (not an id or alias in {self.file})")
        return frozenset((phone,))

    def is_vowel(self, phone: str) -> bool:
        return phone in self.classes.get("vowel", ())

    def split_ipa(self, symbol: str) -> tuple[list[tuple[str, str]], str | None, list[str]]:
        """One eSpeak phoneme name → ([(phone id, ipa part)], stress, unknown characters)."""
        stress = None
        for mark, level in STRESS_MARKS.items():
            if mark in symbol:
                stress = level
        bare = "".join(c for c in symbol if c not in STRESS_MARKS)
        if "(" in bare:
            bare = _LANGUAGE_SWITCH.sub("", bare)
        if bare in self.ipa:
            return [(p, bare) for p in self.ipa[bare]], stress, []
        out: list[tuple[str, str]] = []
        unknown: list[str] = []
        i = 0
        longest = max(len(k) for k in self.ipa)
        while i < len(bare):
            for size in range(min(longest, len(bare) - i), 0, -1):
                part = bare[i:i + size]
                if part in self.ipa:
                    out.extend((p, part) for p in self.ipa[part])
                    i += size
                    break
            else:
                ch = bare[i]
                base = _base_letter(ch)
                if base in self.ipa:  # precomposed ã õ ũ …: the letter, its mark dropped
                    out.extend((p, ch) for p in self.ipa[base])
                elif not (ch in _DROPPABLE or (unicodedata.combining(ch) and ch not in _MOUTH_MARKS)):
                    unknown.append(ch)
                    out.append((self.fallback, ch))
                i += 1
        return out, stress, unknown


def _base_letter(ch: str) -> str | None:
    """The base letter of a precomposed letter whose marks don't change the mouth (ũ → u), else None."""
    parts = unicodedata.normalize("NFD", ch)
    if len(parts) > 1 and all(unicodedata.combining(c) and c not in _MOUTH_MARKS for c in parts[1:]):
        return parts[0]
    return None


def describe_symbol(ch: str) -> str:
    """``'ʘ' (U+0298 LATIN LETTER BILABIAL CLICK)`` — how an unmapped symbol is named to the user."""
    return f"{ch!r} (U+{ord(ch):04X} {unicodedata.name(ch, 'unnamed')})"


def load_phoneset(path: str | Path | None = None) -> PhoneSet:
    """Load and validate a phonemes file (default: the bundled one)."""
    path = Path(path) if path else RULES_DIR / "phonemes.toml"
    data = read_toml(path)
    file = str(path)
    top = Checker(file)
    top.only(data, {"fallback", "stress", "phones", "aliases", "classes", "ipa"})
    phones = top.table(top.get(data, "phones", dict), "phones")
    durations: dict[str, float] = {}
    examples: dict[str, str] = {}
    for pid, row in phones.items():
        check = Checker(file, f"phones.{pid}")
        if pid != pid.lower() or not pid.isascii() or not pid.isalpha():
            raise check.error("phone ids are lowercase ASCII letters", pid)
        row = check.table(row, pid)
        check.only(row, {"example", "duration_ms"})
        durations[pid] = check.number(row, "duration_ms", 0, 2000) / 1000.0
        examples[pid] = check.get(row, "example", str, "")
    if "sil" not in durations:
        raise top.error("the phone set must define 'sil' (silence)", "phones")

    def known(value: object, check: Checker, key: str) -> str:
        if not isinstance(value, str) or value not in durations:
            raise check.error(f"unknown phone {value!r}", key)
        return value

    aliases = {}
    for alias, target in top.table(top.get(data, "aliases", dict, {}), "aliases").items():
        check = Checker(file, "aliases")
        if alias in durations:
            raise check.error("an alias may not shadow a phone id", alias)
        aliases[alias.lower()] = known(target, check, alias)
    classes = {}
    for name, members in top.table(top.get(data, "classes", dict, {}), "classes").items():
        check = Checker(file, f"classes.{name}")
        if not isinstance(members, list):
            raise check.error("expected a list of phone ids", name)
        classes[name.lower()] = frozenset(known(m, check, name) for m in members)
    ipa = {}
    for symbol, target in top.table(top.get(data, "ipa", dict), "ipa").items():
        check = Checker(file, "ipa")
        targets = target if isinstance(target, list) else [target]
        if not targets:
            raise check.error("expected a phone id or a list of them", symbol)
        ipa[symbol] = tuple(known(t, check, symbol) for t in targets)
    fallback = known(top.get(data, "fallback", str, "ah"), top, "fallback")
    stress_table = top.table(top.get(data, "stress", dict, {}), "stress")
    sc = Checker(file, "stress")
    sc.only(stress_table, {"primary", "secondary", "unstressed_vowel"})
    stress = {k: sc.number(stress_table, k, 0.1, 5.0, 1.0) for k in ("primary", "secondary", "unstressed_vowel")}
    return PhoneSet(tuple(durations), durations, examples, aliases, classes, ipa, fallback, stress, file)
