"""The core's one public surface: tagged text → Performance (audio, timed phones, shape-key tracks).

Pure Python (numpy, soundfile, the bundled eSpeak NG); never imports bpy. Names load on first use
(PEP 562), so importing the package costs nothing until the pipeline is needed.
"""

from __future__ import annotations

import importlib

TYPE_CHECKING = False  # typing itself costs 7 ms to import; static tools read the block at the end

# public name -> (module relative to this package, name in it; None = the module itself)
_EXPORTS: dict[str, tuple[str, str | None]] = {
    # the pipeline
    **{name: (".pipeline", name) for name in (
        "MAX_TEXT_CHARS", "Performance", "RuleBook", "Settings", "animate", "default_rules", "perform",
        "reperform", "speak")},
    # errors
    **{name: (".errors", name) for name in (
        "AudioError", "BackendError", "Cancelled", "RuleError", "SpeechError", "TagError")},
    "SettingsError": (".animation_settings", "SettingsError"),
    "AnimationSettings": (".animation_settings", "AnimationSettings"),
    # stage types and their builders
    **{name: (".animation", name) for name in ("ShapeTracks", "build_tracks")},
    **{name: (".gesture_rules", name) for name in ("GESTURE_CHANNELS", "GestureRules", "load_gestures")},
    **{name: (".gestures", name) for name in ("GestureTrack", "blink_times", "gesture_track")},
    **{name: (".coarticulation", name) for name in ("RuleSet", "coarticulate", "load_rules")},
    **{name: (".expressions", name) for name in ("EXPRESSIONS", "ExpressionRules", "load_expressions")},
    **{name: (".phonemes", name) for name in ("PhoneSet", "load_phoneset")},
    **{name: (".prosody", name) for name in ("ProsodyRules", "load_prosody", "prosody_from_data")},
    **{name: (".script", name) for name in ("EMOTIONS", "Script", "parse")},
    **{name: (".visemes", name) for name in ("MOUTH_SHAPES", "MouthTrack", "VisemeMap", "load_visemes",
                                             "mouth_track")},
    **{name: (".speech", name) for name in ("BACKENDS", "synthesize")},
    **{name: (".utterance", name) for name in ("Phone", "Utterance", "WordTiming")},
    # rigs
    **{name: (".rig", name) for name in (
        "ABSTRACT_CHANNELS", "BLINK_SIDES", "DEFAULT_RIG", "RigMatch", "RigPreset", "available_rigs",
        "detect_rig", "load_rig", "normalise_name", "rank_rigs", "rig_from_data")},
    "PRESETS_DIR": (".rulefile", "PRESETS_DIR"),
    "RIGS_DIR": (".rulefile", "RIGS_DIR"),
    "RULES_DIR": (".rulefile", "RULES_DIR"),
    # voices, recordings and timing files
    "list_espeak_voices": (".speech.espeak", "list_voices"),
    "match_espeak_voice": (".speech.espeak", "match_voice"),
    "SYSTEM_VOICE_PREFIX": (".speech.system", "PREFIX"),
    "list_system_voices": (".speech.system", "list_voices"),
    "CONFIDENCE_THRESHOLD": (".align", "CONFIDENCE_THRESHOLD"),
    **{name: (".timings_io", name) for name in ("read_timings", "script_for")},
    "write_timings": (".timings_io", "write_timings"),
    "write_outputs": (".export", "write_outputs"),
    # batch manifests (one format, one validation: the CLI's batch and Blender's `speak --batch`)
    "ManifestError": (".batch.manifest", "ManifestError"),
    "ManifestLine": (".batch.manifest", "Line"),
    "read_manifest": (".batch.manifest", "read_lines"),
    "validate_manifest": (".batch.manifest", "validate"),
    "BatchConfig": (".batch.config", "BatchConfig"),
    "ManifestChecker": (".batch.checks", "LineChecker"),
    "write_atomic": (".batch.outputs", "write_atomic"),
    # a cached utterance as text (live re-animation keeps it in the .blend)
    "dump_utterance": (".utterance_io", "dumps"),
    "load_utterance": (".utterance_io", "loads"),
    # the chat agent
    **{name: (".agent", name) for name in ("Agent", "AgentRules", "AgentState", "Turn", "load_agent")},
    # namespaces: the editable rule tables, half-shapes and OBJ morph import
    "rulesets": (".rulesets", None),
    "half_shapes": (".half_shapes", None),
    "obj_morphs": (".obj_morphs", None),
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> object:
    try:
        module_name, attr = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    module = importlib.import_module(module_name, __name__)
    value = module if attr is None else getattr(module, attr)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:  # static tools see the same names (not the batch ones: core.batch imports this package back)
    from . import half_shapes, obj_morphs, rulesets
    from .agent import Agent, AgentRules, AgentState, Turn, load_agent
    from .align import CONFIDENCE_THRESHOLD
    from .animation import ShapeTracks, build_tracks
    from .animation_settings import AnimationSettings, SettingsError
    from .gesture_rules import GESTURE_CHANNELS, GestureRules, load_gestures
    from .gestures import GestureTrack, blink_times, gesture_track
    from .coarticulation import RuleSet, coarticulate, load_rules
    from .errors import AudioError, BackendError, Cancelled, RuleError, SpeechError, TagError
    from .expressions import EXPRESSIONS, ExpressionRules, load_expressions
    from .phonemes import PhoneSet, load_phoneset
    from .prosody import ProsodyRules, load_prosody, prosody_from_data
    from .pipeline import (MAX_TEXT_CHARS, Performance, RuleBook, Settings, animate, default_rules, perform,
                           reperform, speak)
    from .rig import (ABSTRACT_CHANNELS, BLINK_SIDES, DEFAULT_RIG, RigMatch, RigPreset, available_rigs,
                      detect_rig, load_rig, normalise_name, rank_rigs, rig_from_data)
    from .export import write_outputs
    from .rulefile import PRESETS_DIR, RIGS_DIR, RULES_DIR
    from .script import EMOTIONS, Script, parse
    from .speech import BACKENDS, synthesize
    from .speech.espeak import list_voices as list_espeak_voices
    from .speech.espeak import match_voice as match_espeak_voice
    from .speech.system import PREFIX as SYSTEM_VOICE_PREFIX
    from .speech.system import list_voices as list_system_voices
    from .timings_io import read_timings, script_for, write_timings
    from .utterance import Phone, Utterance, WordTiming
    from .utterance_io import dumps as dump_utterance
    from .utterance_io import loads as load_utterance
    from .visemes import MOUTH_SHAPES, MouthTrack, VisemeMap, load_visemes, mouth_track
