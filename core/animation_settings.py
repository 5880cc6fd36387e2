"""The animator controls of the shape-track stage, and their ranges (no numpy: the Blender panel reads the
defaults when it registers)."""

from __future__ import annotations

from dataclasses import dataclass

from .errors import SpeechError


class SettingsError(SpeechError):
    """An animator control outside its range."""


@dataclass(frozen=True)
class AnimationSettings:
    """Animator controls of the shape-track stage."""

    fps: float = 24.0
    strength: float = 1.0        # articulation: scales every mouth shape
    expression_strength: float = 1.0
    min_hold: float = 0.04       # s: visemes closer than this merge instead of flapping
    anticipation: float = 0.0    # s: the mouth leads the audio by this much
    emotion_ramp: float = 0.25   # s: length of a transition between emotions
    per_frame: bool = False      # one key per frame (game engines) instead of sparse keys
    snap: bool = True            # keys on whole frames
    blinks: bool = True          # blinks at phrase boundaries and every 2–6 s on the rig's blink keys
    gestures: bool = True        # brows, eye darts and head nods from the speech (rules/gestures.toml)
    gesture_strength: float = 1.0

    def validate(self) -> None:
        checks = [("fps", self.fps, 1.0, 1000.0), ("strength", self.strength, 0.0, 2.0),
                  ("expression_strength", self.expression_strength, 0.0, 2.0),
                  ("min_hold", self.min_hold, 0.0, 1.0), ("anticipation", self.anticipation, -0.5, 0.5),
                  ("emotion_ramp", self.emotion_ramp, 0.001, 5.0),
                  ("gesture_strength", self.gesture_strength, 0.0, 2.0)]
        for name, value, lo, hi in checks:
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not lo <= value <= hi:
                raise SettingsError(f"{name} = {value!r} is outside [{lo:g}, {hi:g}]")
