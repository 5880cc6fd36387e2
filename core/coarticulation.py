"""The paper's coarticulation rule engine (Section 3, Figure 2) over a MouthTrack; rules are data."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Iterable

from .phonemes import PhoneSet
from .rulefile import RULES_DIR, Checker, read_toml
from .visemes import MouthTrack, Segment

DIRECTIONS = ("backward", "forward")
MAX_REACH = 6  # Kent (1977): influence reaches up to six phones
RULE_FIELDS = {"name", "direction", "sources", "targets", "strength", "reach", "decay", "enabled"}


@dataclass(frozen=True)
class Rule:
    name: str
    direction: str
    sources: frozenset[str]
    targets: frozenset[str]
    strength: float
    reach: int = MAX_REACH
    decay: float = 1.0
    enabled: bool = True
    source_names: tuple[str, ...] = ()
    target_names: tuple[str, ...] = ()


@dataclass(frozen=True)
class RuleSet:
    rules: tuple[Rule, ...]
    file: str = "rules/coarticulation.toml"

    def names(self) -> list[str]:
        return [r.name for r in self.rules]

    def without(self, names: Iterable[str]) -> "RuleSet":
        """The same table with the named rules switched off."""
        off = set(names)
        unknown = off - set(self.names())
        if unknown:
            from .errors import RuleError

            raise RuleError(self.file, f"no rule named {sorted(unknown)[0]!r}; rules: {', '.join(self.names())}")
        return replace(self, rules=tuple(replace(r, enabled=False) if r.name in off else r for r in self.rules))


def _phone_list(value: object, check: Checker, key: str, phoneset: PhoneSet) -> tuple[frozenset[str], tuple[str, ...]]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value:
        raise check.error("expected a non-empty list of phone ids, aliases or @classes", key)
    phones: set[str] = set()
    for item in value:
        if not isinstance(item, str):
            raise check.error(f"expected a phone name, got {item!r}", key)
        try:
            phones |= phoneset.resolve(item)
        except ValueError as exc:
            raise check.error(str(exc), key) from None
    return frozenset(phones), tuple(value)


def parse_rule(row: object, index: int, file: str, phoneset: PhoneSet) -> Rule:
    """One ``[[rule]]`` table → Rule; every problem is a RuleError naming file, rule and key."""
    label = row.get("name") if isinstance(row, dict) and isinstance(row.get("name"), str) else f"#{index + 1}"
    check = Checker(file, label)
    row = check.table(row)
    check.only(row, RULE_FIELDS)
    name = check.get(row, "name", str)
    if not name.strip():
        raise check.error("a rule needs a name", "name")
    direction = check.get(row, "direction", str)
    if direction not in DIRECTIONS:
        raise check.error(f"direction must be 'backward' or 'forward', got {direction!r}", "direction")
    sources, source_names = _phone_list(check.get(row, "sources", (list, str)), check, "sources", phoneset)
    targets, target_names = _phone_list(check.get(row, "targets", (list, str)), check, "targets", phoneset)
    strength = check.number(row, "strength", 0.0, 1.0)
    reach = check.get(row, "reach", int, MAX_REACH)
    if not 1 <= reach <= MAX_REACH:
        raise check.error(f"reach must be 1–{MAX_REACH} phones, got {reach}", "reach")
    decay = check.number(row, "decay", 0.0, 1.0, 1.0)
    enabled = check.get(row, "enabled", bool, True)
    return Rule(name, direction, sources, targets, strength, reach, decay, enabled, source_names, target_names)


def rules_from_data(data: dict, phoneset: PhoneSet, file: str) -> RuleSet:
    top = Checker(file)
    top.only(data, {"rule"})
    rows = top.get(data, "rule", list, [])
    rules = tuple(parse_rule(row, i, file, phoneset) for i, row in enumerate(rows))
    seen: set[str] = set()
    for r in rules:
        if r.name in seen:
            raise Checker(file, r.name).error("two rules have this name", "name")
        seen.add(r.name)
    return RuleSet(rules, file)


def load_rules(phoneset: PhoneSet, path: str | Path | None = None) -> RuleSet:
    path = Path(path) if path else RULES_DIR / "coarticulation.toml"
    return rules_from_data(read_toml(path), phoneset, str(path))


def _blend(segments: tuple[Segment, ...], source, amount: float) -> tuple[Segment, ...]:
    return tuple(Segment(s.fraction, (1.0 - amount) * s.weights + amount * source) for s in segments)


def apply_rule(track: MouthTrack, rule: Rule) -> MouthTrack:
    """One rule over the track; sources are read from the track as it was before this rule."""
    if not rule.enabled or rule.strength == 0.0:
        return track
    out = list(track)
    step = -1 if rule.direction == "backward" else 1
    for i, source in enumerate(track):
        if source.phone not in rule.sources:
            continue
        # anticipation takes the shape the source starts with; carry-over the one it ends with
        shape = source.segments[0].weights if step < 0 else source.segments[-1].weights
        j, k = i + step, 0
        while 0 <= j < len(track) and k < rule.reach and track[j].phone in rule.targets:
            out[j] = out[j].with_segments(_blend(out[j].segments, shape, rule.strength * rule.decay ** k))
            j += step
            k += 1
    return tuple(out)


def coarticulate(track: MouthTrack, rules: RuleSet) -> MouthTrack:
    """All enabled rules in table order."""
    for rule in rules.rules:
        track = apply_rule(track, rule)
    return track
