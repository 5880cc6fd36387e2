"""rules/gestures.toml → typed, validated rules for the brows, head nods, blinks and gaze."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from .rulefile import RULES_DIR, Checker, read_toml
from .script import EMOTIONS

BROW_CHANNELS = ("browInnerUp", "browOuterUp", "browDown")
GAZE_CHANNELS = ("eyeLookUp", "eyeLookDown", "eyeLookLeft", "eyeLookRight")
GESTURE_CHANNELS = BROW_CHANNELS + GAZE_CHANNELS
HEAD_AXES = ("pitch", "yaw", "roll")


@dataclass(frozen=True)
class EmotionGesture:
    """How one emotion (at weight 1) changes the gestures."""

    lift: float = 1.0        # accent brow raise ×  (`raise` in the file)
    lower: float = 0.0       # browDown per accent
    speed: float = 1.0       # attack/release this many times faster
    motion: float = 1.0      # every movement ×
    blink_rate: float = 1.0

    def at(self, weight: float) -> "EmotionGesture":
        """This emotion at ``weight`` (0 = neutral, 1 = as written)."""
        w = max(0.0, min(1.0, weight))
        mix = lambda a, b: a + w * (b - a)  # noqa: E731
        return EmotionGesture(mix(1.0, self.lift), w * self.lower, mix(1.0, self.speed), mix(1.0, self.motion),
                              mix(1.0, self.blink_rate))


@dataclass(frozen=True)
class GestureRules:
    accent_raise: float = 0.22
    secondary: float = 0.45
    attack: float = 0.12
    release: float = 0.30
    accent_gap: float = 0.30
    nod: float = 1.5
    question_raise: float = 0.45
    question_hold: float = 0.40
    statement_lower: float = 0.10
    statement_hold: float = 0.25
    statement_head: float = 2.5
    pause_min: float = 0.25
    pause_relax: float = 0.20
    acoustic_threshold: float = 0.6
    blink_min: float = 2.0
    blink_max: float = 6.0
    blink_pause: float = 0.20
    blink_gap: float = 1.2
    gaze_chance: float = 0.8
    gaze_min: float = 0.10
    gaze_max: float = 0.30
    gaze_hold_min: float = 0.5
    gaze_hold_max: float = 1.5
    gaze_degrees: float = 25.0   # an eye bone's turn at gaze weight 1 (the `gaze` track, for rigs with eye bones)
    emotions: dict[str, EmotionGesture] = field(default_factory=dict)
    file: str = "rules/gestures.toml"

    def emotion(self, name: str, weight: float) -> EmotionGesture:
        return self.emotions.get(name, EmotionGesture()).at(weight)

    def mood_of(self, words) -> Callable[[int | None], EmotionGesture]:
        """word index → its emotion's gestures (None or past the end: neutral); one EmotionGesture per
        (emotion, weight) a script uses (long scripts ask thousands of times)."""
        seen: dict[tuple[str, float], EmotionGesture] = {}

        def mood(word: int | None) -> EmotionGesture:
            w = words[word] if word is not None and word < len(words) else None
            key = (w.emotion, w.weight) if w is not None else ("neutral", 0.0)
            found = seen.get(key)
            if found is None:
                found = seen[key] = self.emotion(*key)
            return found
        return mood


# table → {file key: (attribute, lo, hi)} (also the sidebar's rows, core/rulesets.py)
FIELDS = {
    "accent": {"raise": ("accent_raise", 0, 1), "secondary": ("secondary", 0, 1), "attack": ("attack", 0.01, 2),
               "release": ("release", 0.01, 2), "min_gap": ("accent_gap", 0, 5), "nod": ("nod", -20, 20)},
    "question": {"raise": ("question_raise", 0, 1), "hold": ("question_hold", 0, 5)},
    "statement": {"lower": ("statement_lower", 0, 1), "hold": ("statement_hold", 0, 5),
                  "head": ("statement_head", -20, 20)},
    "pause": {"min": ("pause_min", 0, 5), "relax": ("pause_relax", 0.01, 5)},
    "acoustic": {"threshold": ("acoustic_threshold", 0, 5)},
    "blink": {"min_interval": ("blink_min", 0.5, 60), "max_interval": ("blink_max", 0.5, 60),
              "phrase_pause": ("blink_pause", 0, 5), "min_gap": ("blink_gap", 0.3, 60)},
    "gaze": {"chance": ("gaze_chance", 0, 1), "min_amplitude": ("gaze_min", 0, 1),
             "max_amplitude": ("gaze_max", 0, 1), "min_hold": ("gaze_hold_min", 0.05, 10),
             "max_hold": ("gaze_hold_max", 0.05, 10), "degrees": ("gaze_degrees", 0, 90)},
}
EMOTION_FIELDS = {"raise": ("lift", 0, 3), "lower": ("lower", 0, 1), "speed": ("speed", 0.2, 5),
                  "motion": ("motion", 0, 3), "blink_rate": ("blink_rate", 0.1, 5)}


def gestures_from_data(data: dict, file: str) -> GestureRules:
    """Validate a parsed gestures file; a bad table, field, emotion or value is a RuleError naming it."""
    top = Checker(file)
    top.only(data, set(FIELDS) | {"emotions"})
    values: dict = {}
    for name, fields in FIELDS.items():
        check = Checker(file, name)
        table = check.table(top.get(data, name, dict, {}), name)
        check.only(table, set(fields))
        for key, (attr, lo, hi) in fields.items():
            if key in table:
                values[attr] = check.number(table, key, lo, hi)
    emotions = {}
    table = top.table(top.get(data, "emotions", dict, {}), "emotions")
    for name, row in table.items():
        check = Checker(file, f"emotions.{name}")
        if name not in EMOTIONS:
            raise Checker(file, "emotions").error(f"unknown emotion; expected one of {', '.join(EMOTIONS)}", name)
        row = check.table(row)
        check.only(row, set(EMOTION_FIELDS))
        emotions[name] = EmotionGesture(**{attr: check.number(row, key, lo, hi)
                                           for key, (attr, lo, hi) in EMOTION_FIELDS.items() if key in row})
    rules = GestureRules(**values, emotions=emotions, file=file)
    for table_name, lo, hi, lo_key in (("blink", rules.blink_min, rules.blink_max, "min_interval"),
                                       ("gaze", rules.gaze_min, rules.gaze_max, "min_amplitude"),
                                       ("gaze", rules.gaze_hold_min, rules.gaze_hold_max, "min_hold")):
        if lo > hi:
            raise Checker(file, table_name).error(f"{lo:g} is larger than the table's maximum {hi:g}", lo_key)
    return rules


_default: GestureRules | None = None


def load_gestures(path: str | Path | None = None) -> GestureRules:
    """The bundled rules/gestures.toml (read once), or the file at ``path``."""
    global _default
    if path is None and _default is not None:
        return _default
    p = Path(path) if path else RULES_DIR / "gestures.toml"
    rules = gestures_from_data(read_toml(p), str(p))
    if path is None:
        _default = rules
    return rules
