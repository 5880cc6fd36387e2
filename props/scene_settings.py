"""The Speech sidebar's settings, stored per scene (`scene.expressive_speech`)."""

import bpy

from .. import core
from . import hooks

_DEFAULTS = core.AnimationSettings()  # in s (the panel shows ms); a light module: registering loads no numpy


def _live(self, context):
    """An animator control changed: re-animate the spoken lines from their stored timings."""
    tables = getattr(context.scene, "expressive_speech_rules", None)
    if tables is not None and tables.live:
        hooks.reanimate(context, "controls")


_voice_cache: list[tuple[str, str, str]] = []


def _voice_search(self, context, edit_text):
    """Search list for the voice field: eSpeak NG's voices, loaded on first use (not at register)."""
    if not _voice_cache:
        _voice_cache.extend(sorted(core.list_espeak_voices(), key=lambda v: v[1]))
    needle = edit_text.lower()
    return [(lang, f"{name} ({lang})") for ident, name, lang in _voice_cache
            if needle in lang.lower() or needle in name.lower()]


AUTO_RIG = "AUTO"
_rig_item_cache: list[tuple[str, str, str]] = []  # Blender needs the callback's strings kept alive


def _rig_items(self, context):
    if not _rig_item_cache:
        _rig_item_cache.append((AUTO_RIG, "Auto", "The preset that maps the most of the face's shape keys"))
        _rig_item_cache.extend((name, name.replace("_", " ").title(), f"rig preset presets/rigs/{name}.toml")
                               for name in core.available_rigs())
    return _rig_item_cache


class SpeechWord(bpy.types.PropertyGroup):
    """One word of the last spoken line, for the panel."""

    emotion: bpy.props.StringProperty()
    weight: bpy.props.FloatProperty()
    frame: bpy.props.FloatProperty()
    confidence: bpy.props.FloatProperty(default=-1.0)  # alignment confidence 0–1; -1: not aligned
    low_confidence: bpy.props.BoolProperty()


# the source selector (issue 6): logic in operators/sources.py; lists filled lazily, never at register
_PATH = {"options": {"PATH_SUPPORTS_BLEND_RELATIVE"}} if bpy.app.version >= (4, 5, 0) else {}  # '//' paths
SOURCE_ITEMS = [
    ("ESPEAK", "Bundled Voice", "eSpeak NG, bundled with the add-on: timings are the engine's own", "PLAY_SOUND", 0),
    ("SYSTEM", "System Voice", "A voice of the operating system (pyttsx3: SAPI5, macOS, eSpeak), aligned", "SPEAKER", 1),
    ("RECORDING", "Recording", "Recorded dialogue (a file or a sound strip) and its transcript, aligned", "FILE_SOUND", 2),
    ("TIMINGS", "Timing File", "Praat/MFA TextGrid, Rhubarb TSV/JSON or Moho .dat, with optional audio", "FILE_TEXT", 3),
]


def _system_voice_search(self, context, edit_text):
    return hooks.system_voice_search(edit_text)


def _audio_strip_search(self, context, edit_text):
    return hooks.audio_strip_search(context.scene, edit_text)


def system_voice_status() -> tuple[bool, str]:
    """(available, message) of the OS voices, for the panel; pyttsx3 is asked on first use only."""
    ok, message, _ = hooks.system_voices()
    return ok, message


class SpeechSettings(bpy.types.PropertyGroup):
    text: bpy.props.StringProperty(
        name="Text", default="<surprised>Hi <happy*0.8>Susie",
        description="The line to speak; emotion tags: <happy>, <sad*0.5>, <angry>, <surprised>, <disgusted>, "
                    "<fearful>, <neutral>")
    use_text_block: bpy.props.BoolProperty(
        name="Use Text Datablock", default=False, description="Speak a Text datablock (for long scripts)")
    text_block: bpy.props.PointerProperty(name="Script", type=bpy.types.Text,
                                          description="Text datablock holding the script")
    source: bpy.props.EnumProperty(name="Source", items=SOURCE_ITEMS, default="ESPEAK",
                                   description="Where the voice and its timings come from")
    system_voice: bpy.props.StringProperty(name="System Voice", search=_system_voice_search,
                                           description="Operating-system voice (empty: the system's default)")
    audio_file: bpy.props.StringProperty(name="Recording", subtype="FILE_PATH", **_PATH,
                                         description="Recorded dialogue (WAV, FLAC, OGG, MP3 …); the text is its "
                                                     "transcript. The sound strip plays this file as it is")
    audio_strip: bpy.props.StringProperty(name="Sound Strip", search=_audio_strip_search,
                                          description="Use a sound strip already in the sequencer as the recording "
                                                      "(the line starts where its audio starts)")
    timings_file: bpy.props.StringProperty(name="Timing File", subtype="FILE_PATH", **_PATH,
                                           description="Praat/MFA .TextGrid, Rhubarb .tsv/.json or Moho .dat; with "
                                                       "an empty text, the file's own words are spoken")
    timings_audio: bpy.props.StringProperty(name="Audio", subtype="FILE_PATH", **_PATH,
                                            description="Optional: the audio the timing file belongs to (played as "
                                                        "it is); none: no sound strip")
    voice: bpy.props.StringProperty(name="Voice", default="en-us", search=_voice_search,
                                    description="eSpeak NG voice or language code (en-us, en-gb, es, fr, de …)")
    rate: bpy.props.IntProperty(name="Rate", default=175, min=80, max=450, description="Words per minute")
    pitch: bpy.props.IntProperty(name="Pitch", default=50, min=0, max=100, description="50 is the voice's own")
    use_prosody: bpy.props.BoolProperty(name="Emotional Voice", default=True,
                                        description="Each emotion's pitch, range, rate and volume (rules/prosody.toml); "
                                                    "takes effect on the next Speak")
    use_current_frame: bpy.props.BoolProperty(name="At Current Frame", default=True,
                                              description="Start the line at the current frame")
    start_frame: bpy.props.IntProperty(name="Start Frame", default=1, description="Frame the line starts at")
    rig: bpy.props.EnumProperty(name="Rig Preset", items=_rig_items,
                                description="How abstract mouth shapes and expressions map onto shape keys")
    strength: bpy.props.FloatProperty(update=_live, name="Articulation", default=_DEFAULTS.strength, min=0.0, max=2.0,
                                      description="Scales every mouth shape")
    expression_strength: bpy.props.FloatProperty(update=_live, name="Expression", default=_DEFAULTS.expression_strength,
                                                 min=0.0, max=2.0, description="Scales every emotion")
    min_hold: bpy.props.FloatProperty(update=_live, name="Minimum Hold", default=_DEFAULTS.min_hold * 1000, min=0.0, max=500.0,
                                      description="Visemes closer than this many ms merge instead of flapping")
    anticipation: bpy.props.FloatProperty(update=_live, name="Anticipation", default=_DEFAULTS.anticipation * 1000,
                                          min=-200.0, max=200.0, description="Mouth leads the audio by this many ms")
    emotion_ramp: bpy.props.FloatProperty(update=_live, name="Emotion Ramp", default=_DEFAULTS.emotion_ramp * 1000, min=1.0,
                                          max=5000.0, description="Length of a transition between emotions, in ms")
    use_coarticulation: bpy.props.BoolProperty(update=_live, name="Coarticulation", default=True,
                                               description="Apply the coarticulation rules (off: visemes only)")
    use_blinks: bpy.props.BoolProperty(update=_live, name="Blinks", default=_DEFAULTS.blinks,
                                       description="Blinks at phrase boundaries and every 2–6 s on the rig's blink keys")
    use_gestures: bpy.props.BoolProperty(update=_live, name="Brows and Gaze", default=_DEFAULTS.gestures,
                                         description="Brows, eye darts and head nods from the speech's stress, "
                                                     "questions and pauses (rules/gestures.toml)")
    gesture_strength: bpy.props.FloatProperty(update=_live, name="Gesture Strength", default=_DEFAULTS.gesture_strength,
                                              min=0.0, max=2.0, description="Scales the brows, gaze and head")
    add_markers: bpy.props.BoolProperty(name="Word Markers", default=False,
                                        description="Add a timeline marker at each word's onset")
    last_line: bpy.props.StringProperty(name="Last Line")
    last_words: bpy.props.CollectionProperty(type=SpeechWord)


classes = (SpeechWord, SpeechSettings)


def register() -> None:
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.Scene.expressive_speech = bpy.props.PointerProperty(type=SpeechSettings)
    # on an armature: which bones the speech turns (operators/bones.py; empty: found by name, "-": none)
    bpy.types.Object.speech_head_bone = bpy.props.StringProperty(
        name="Head Bone", update=_live,
        description="The bone the speech's nods turn (empty: Head, head, DEF-head, mixamorig:Head …; '-': none)")
    bpy.types.Object.speech_eye_bones = bpy.props.StringProperty(
        name="Eye Bones", update=_live,
        description="Left and right eye bones, comma-separated, for the gaze where the face has no eyeLook "
                    "shape keys (empty: LeftEye/RightEye, eye.L/eye.R …; '-': none)")


def unregister() -> None:
    del bpy.types.Object.speech_eye_bones
    del bpy.types.Object.speech_head_bone
    del bpy.types.Scene.expressive_speech
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)


_rig_cache: dict[str, tuple[str, ...]] = {}


def rig_match(obj, rig_name: str) -> tuple[int, int, list[str]]:
    """(mapped, wanted, missing names) of a rig preset's shape keys on ``obj`` — for the panel's count."""
    if rig_name in (AUTO_RIG, ""):
        rig_name = hooks.resolve_rig(obj)
    if rig_name not in _rig_cache:
        try:
            _rig_cache[rig_name] = core.load_rig(rig_name).keys
        except core.SpeechError:
            _rig_cache[rig_name] = ()
    wanted = _rig_cache[rig_name]
    key = getattr(getattr(obj, "data", None), "shape_keys", None)
    have = {kb.name for kb in key.key_blocks} if key else set()
    missing = [k for k in wanted if k not in have]
    return len(wanted) - len(missing), len(wanted), missing
