"""Emotional prosody: per-emotion pitch, range, rate and volume (rules/prosody.toml) → per-word eSpeak SSML."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .rulefile import RULES_DIR, Checker, read_toml
from .script import EMOTIONS, Script, Word

KEYS = ("pitch", "range", "rate", "volume", "rise")
LIMITS = {"pitch": (-80.0, 100.0), "range": (-90.0, 100.0), "rate": (-50.0, 100.0), "volume": (-80.0, 100.0),
          "rise": (-50.0, 100.0)}
_ESCAPES = {"&": "&amp;", "<": "&lt;", ">": "&gt;"}


@dataclass(frozen=True)
class Prosody:
    """Changes in percent against the voice's own: pitch level, pitch range, rate (+ = faster), volume."""

    pitch: float = 0.0
    range: float = 0.0
    rate: float = 0.0
    volume: float = 0.0

    def rounded(self) -> "Prosody":
        return Prosody(*(float(round(v)) for v in (self.pitch, self.range, self.rate, self.volume)))

    def blend(self, other: "Prosody", share: float) -> "Prosody":
        return Prosody(*(a + (b - a) * share for a, b in zip(self.values(), other.values())))

    def values(self) -> tuple[float, float, float, float]:
        return self.pitch, self.range, self.rate, self.volume

    @property
    def neutral(self) -> bool:
        return not any(self.rounded().values())


@dataclass(frozen=True)
class EmotionVoice:
    """One emotion's changes at full weight; ``rise`` adds pitch to the last word of a run of the emotion."""

    prosody: Prosody
    rise: float = 0.0


@dataclass(frozen=True)
class ProsodyRules:
    emotions: dict[str, EmotionVoice]
    lead_in: float = 0.25
    file: str = "rules/prosody.toml"


def prosody_from_data(data: dict, file: str) -> ProsodyRules:
    """Validate a prosody table; an unknown emotion or key or an out-of-range value is a RuleError."""
    top = Checker(file)
    top.only(data, {"emotions", "ramp"})
    ramp = Checker(file, "ramp")
    ramp_table = ramp.table(top.get(data, "ramp", dict, {}), "ramp")
    ramp.only(ramp_table, {"lead_in"})
    lead_in = ramp.number(ramp_table, "lead_in", 0.0, 1.0, 0.25)
    emotions: dict[str, EmotionVoice] = {}
    table = top.table(top.get(data, "emotions", dict), "emotions")
    for name, row in table.items():
        if name not in EMOTIONS:
            raise Checker(file, "emotions").error(f"unknown emotion; expected one of {', '.join(EMOTIONS)}", name)
        check = Checker(file, f"emotions.{name}")
        row = check.table(row)
        check.only(row, KEYS)
        v = {k: check.number(row, k, *LIMITS[k], 0.0) for k in KEYS}
        emotions[name] = EmotionVoice(Prosody(v["pitch"], v["range"], v["rate"], v["volume"]), v["rise"])
    for name in EMOTIONS:
        emotions.setdefault(name, EmotionVoice(Prosody()))
    return ProsodyRules(emotions, lead_in, file)


def load_prosody(path: str | Path | None = None) -> ProsodyRules:
    path = Path(path) if path else RULES_DIR / "prosody.toml"
    return prosody_from_data(read_toml(path), str(path))


def _scaled(voice: EmotionVoice, weight: float, rise: float) -> Prosody:
    p = voice.prosody
    return Prosody((p.pitch + voice.rise * rise) * weight, p.range * weight, p.rate * weight, p.volume * weight)


def word_prosody(script: Script, rules: ProsodyRules) -> list[Prosody]:
    """Each word's prosody: its emotion's changes scaled by the tag's weight, ramped into the next emotion."""
    states = [(w.emotion, 1.0 if w.emotion == "neutral" else w.weight) for w in script.words]
    runs: list[tuple[int, int]] = []  # [start, end) of consecutive words in one state
    for i, state in enumerate(states):
        if runs and states[runs[-1][0]] == state:
            runs[-1] = (runs[-1][0], i + 1)
        else:
            runs.append((i, i + 1))
    out: list[Prosody] = []
    for a, b in runs:
        emotion, weight = states[a]
        voice = rules.emotions[emotion]
        # the rise lifts only the run's last word: one more <prosody> element, not one per word (separate
        # elements at a raised pitch slow eSpeak down: +13 % duration on a ten-word line)
        out.extend(_scaled(voice, weight, 1.0 if a + k == b - 1 else 0.0) for k in range(b - a))
    # the word before a change already leans towards what follows (the face ramps over its second half)
    for a, _ in runs[1:]:
        out[a - 1] = out[a - 1].blend(out[a], rules.lead_in)
    if script.final_emotion is not None:
        emotion, weight = script.final_emotion, script.final_weight
        final = _scaled(rules.emotions[emotion], 1.0 if emotion == "neutral" else weight, 1.0)
        out[-1] = out[-1].blend(final, rules.lead_in)
    return out


def _attributes(p: Prosody) -> str:
    p = p.rounded()
    parts = []
    for name, value in (("pitch", p.pitch), ("range", p.range), ("volume", p.volume)):
        if value:
            parts.append(f'{name}="{value:+.0f}%"')
    if p.rate:
        parts.append(f'rate="{100 + p.rate:.0f}%"')
    return " ".join(parts)


def to_ssml(text: str, words: tuple[Word, ...] | list[Word], prosody: list[Prosody]) -> tuple[str, list[int]]:
    """SSML for eSpeak: runs of words with equal prosody in one ``<prosody>``; the text escaped.

    Also returns, for each character of the SSML, the index of the plain-text character it came from (markup
    maps to the character after it), so the engine's event positions map back onto ``text``.
    """
    pieces: list[str] = []
    origin: list[int] = []

    def plain(a: int, b: int) -> None:
        for i in range(a, b):
            ch = _ESCAPES.get(text[i], text[i])
            pieces.append(ch)
            origin.extend([i] * len(ch))

    def markup(tag: str, at: int) -> None:
        pieces.append(tag)
        origin.extend([at] * len(tag))

    cursor = 0
    i = 0
    while i < len(words):
        attrs = _attributes(prosody[i])
        j = i + 1
        while j < len(words) and _attributes(prosody[j]) == attrs:
            j += 1
        plain(cursor, words[i].start)
        if attrs:
            # the element closes before the last word's trailing punctuation: a closing tag after a full stop
            # starts a clause of its own, and eSpeak pauses 0.35 s there
            last = words[j - 1]
            cut = last.end
            while cut > last.start and not text[cut - 1].isalnum():
                cut -= 1
            markup(f"<prosody {attrs}>", words[i].start)
            plain(words[i].start, cut)
            markup("</prosody>", cut)
            plain(cut, last.end)
        else:
            plain(words[i].start, words[j - 1].end)
        cursor = words[j - 1].end
        i = j
    plain(cursor, len(text))
    return "".join(pieces), origin


def needs_ssml(prosody: list[Prosody]) -> bool:
    """False when every word is spoken as the voice is (the plain text then goes to the engine unchanged)."""
    return any(not p.neutral for p in prosody)


def line_prosody(prosody: list[Prosody]) -> Prosody:
    """One change for a whole line (engines that take rate and volume per utterance only): the words' mean."""
    n = max(len(prosody), 1)
    return Prosody(*(sum(v) / n for v in zip(*(p.values() for p in prosody)))) if prosody else Prosody()
