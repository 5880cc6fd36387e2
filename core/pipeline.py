"""The pipeline: tagged text → Performance (audio, timed phones, shape-key tracks), and re-animation from a cached utterance."""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from pathlib import Path

from .animation import AnimationSettings, SettingsError, ShapeTracks, build_tracks
from .coarticulation import RuleSet, coarticulate, load_rules
from .errors import BackendError, TagError
from .expressions import ExpressionRules, load_expressions
from .gesture_rules import GestureRules, load_gestures
from .phonemes import PhoneSet, load_phoneset
from .prosody import ProsodyRules, load_prosody
from .rig import RigPreset, load_rig
from .script import Script, parse
from .speech import BACKENDS, synthesize
from .utterance import Utterance
from .visemes import MouthTrack, VisemeMap, load_visemes, mouth_track

MAX_TEXT_CHARS = 2_000_000


@dataclass(frozen=True)
class RuleBook:
    """Every rule table the pipeline reads, validated."""

    phoneset: PhoneSet
    visemes: VisemeMap
    coarticulation: RuleSet
    expressions: ExpressionRules
    prosody: ProsodyRules | None = None  # None: the shipped rules/prosody.toml
    gestures: GestureRules | None = None  # None: the shipped rules/gestures.toml

    @classmethod
    def load(cls, folder: str | Path | None = None) -> "RuleBook":
        """The rule files of ``folder`` (phonemes/visemes/coarticulation/expressions/prosody/gestures.toml); default:
        shipped."""
        def path(name: str) -> Path | None:
            if folder is None:
                return None
            candidate = Path(folder) / name
            return candidate if candidate.exists() else None

        phoneset = load_phoneset(path("phonemes.toml"))
        return cls(phoneset, load_visemes(phoneset, path("visemes.toml")), load_rules(phoneset, path("coarticulation.toml")),
                   load_expressions(phoneset, path("expressions.toml")), load_prosody(path("prosody.toml")),
                   load_gestures(path("gestures.toml")))


_default_rules: RuleBook | None = None
_default_prosody: ProsodyRules | None = None


def default_prosody() -> ProsodyRules:
    global _default_prosody
    if _default_prosody is None:
        _default_prosody = load_prosody()
    return _default_prosody


def default_rules() -> RuleBook:
    global _default_rules
    if _default_rules is None:
        _default_rules = RuleBook.load()
    return _default_rules


@dataclass(frozen=True)
class Settings:
    """Voice and animation settings; every field has a sensible default."""

    backend: str = "espeak"
    voice: str = "en-us"
    rate: int = 175          # words per minute
    pitch: int = 50          # 0–100, 50 = the voice's own
    rig: str = "facegen"
    coarticulation: bool = True
    prosody: bool = True     # each emotion's voice (rules/prosody.toml); off: every word in the voice's own
    disabled_rules: tuple[str, ...] = ()
    animation: AnimationSettings = field(default_factory=AnimationSettings)
    audio: str | None = None     # a recording to align the text to (backend "recording")
    timings: str | None = None   # a TextGrid / Rhubarb / Moho file (backend "timings")
    timings_fps: float = 24.0    # frame rate of a Moho .dat file

    @property
    def source(self) -> str:
        """The backend that will run: a recording or timing file given with the default backend selects it."""
        if self.backend == "espeak":
            if self.timings:
                return "timings"
            if self.audio:
                return "recording"
            if self.voice.startswith("system:"):
                return "system"
        return self.backend

    def with_animation(self, **changes) -> "Settings":
        return replace(self, animation=replace(self.animation, **changes))

    @classmethod
    def make(cls, **values) -> "Settings":
        """Flat keyword settings (``fps=30, rate=150 …``) split into voice and animation fields."""
        own = {f.name for f in fields(cls)}
        anim = {f.name for f in fields(AnimationSettings)}
        unknown = set(values) - own - anim
        if unknown:
            raise SettingsError(f"unknown setting {sorted(unknown)[0]!r}")
        return cls(**{k: v for k, v in values.items() if k in own},
                   animation=AnimationSettings(**{k: v for k, v in values.items() if k in anim}))


@dataclass(frozen=True)
class Performance:
    """One spoken line, every stage's result."""

    script: Script
    utterance: Utterance
    mouth: MouthTrack            # visemes before coarticulation
    coarticulated: MouthTrack
    tracks: ShapeTracks
    settings: Settings
    rig: RigPreset
    warnings: tuple[str, ...] = ()

    def word_emotions(self) -> list[tuple[str, str, float]]:
        return [(w.text, w.emotion, w.weight) for w in self.script.words]


def speak(text: str, settings: Settings | None = None, rules: RuleBook | None = None,
          progress=None) -> tuple[Script, Utterance]:
    """Stages 1–2: parse the tags and run the speech backend (``progress(fraction) -> False`` cancels)."""
    settings = settings or Settings()
    rules = rules or default_rules()
    if isinstance(text, str) and len(text) > MAX_TEXT_CHARS:
        raise TagError(f"text of {len(text)} characters is longer than the limit of {MAX_TEXT_CHARS}; "
                       "split the script into lines", MAX_TEXT_CHARS, "")
    script = parse(text)
    if settings.backend not in BACKENDS:
        raise BackendError(f"unknown speech backend {settings.backend!r}; expected one of {', '.join(BACKENDS)}")
    utterance = synthesize(script, rules.phoneset, backend=settings.source, voice=settings.voice,
                           rate=settings.rate, pitch=settings.pitch, progress=progress, audio=settings.audio,
                           timings=settings.timings, timings_fps=settings.timings_fps,
                           prosody=(rules.prosody or default_prosody()) if settings.prosody else None)
    return script, utterance


def animate(script: Script, utterance: Utterance, settings: Settings | None = None,
            rules: RuleBook | None = None, rig: RigPreset | None = None) -> Performance:
    """Stages 3–8 on an existing utterance (no new TTS): what a live rule edit re-runs."""
    settings = settings or Settings()
    rules = rules or default_rules()
    rig = rig or load_rig(settings.rig)
    table = rules.coarticulation.without(settings.disabled_rules) if settings.disabled_rules else rules.coarticulation
    mouth = mouth_track(utterance.phones, rules.visemes)
    shaped = coarticulate(mouth, table) if settings.coarticulation else mouth
    onsets = [w.start for w in utterance.words]
    tracks = build_tracks(script, shaped, onsets, utterance.duration, rules.expressions, rig, settings.animation,
                          utterance=utterance, gestures=rules.gestures)
    warnings = list(utterance.warnings)
    if tracks.missing:
        warnings.append(f"rig preset {rig.name!r} maps no shape key for: {', '.join(tracks.missing)}")
    return Performance(script, utterance, mouth, shaped, tracks, settings, rig, tuple(warnings))


def perform(text: str, settings: Settings | None = None, rules: RuleBook | None = None,
            progress=None) -> Performance:
    """The whole pipeline: tagged text → Performance; ``progress(fraction) -> False`` cancels."""
    settings = settings or Settings()
    settings.animation.validate()
    script, utterance = speak(text, settings, rules, progress)
    return animate(script, utterance, settings, rules)


def _voice_settings(s: Settings) -> tuple:
    """What the speech depends on: a change of any of these needs new speech, not re-animation."""
    return s.backend, s.voice, s.rate, s.pitch, s.audio, s.timings, s.prosody


def reperform(performance: Performance, settings: Settings | None = None, rules: RuleBook | None = None,
              rig: RigPreset | None = None) -> Performance:
    """Re-run stages 3–8 of a performance with new settings or rules, from its cached utterance."""
    settings = settings or performance.settings
    if _voice_settings(settings) != _voice_settings(performance.settings):
        raise SettingsError("voice settings changed: speak the line again (reperform only re-animates)")
    if rig is None and settings.rig == performance.settings.rig:
        rig = performance.rig
    return animate(performance.script, performance.utterance, settings, rules, rig)
