"""Speak a line on a mesh: run the core, then write keys, NLA strip, audio and markers in one go.

Everything is computed before anything is written, so an error or a cancel leaves the scene
as it was. Operators and the headless command call this; it raises SpeechError on bad input.
"""

from __future__ import annotations

import hashlib
import os
import re
from dataclasses import dataclass, field

import bpy

from .. import core
from . import baked, bones, edits, owner, rest
from . import blender_api as api
from .lines import (MARKER_PREFIX, PROP_MARKER_FRAMES, PROP_MARKERS, PROP_OBJECT, PROP_SOUND, PROP_START,
                    PROP_TEXT, PROP_WAV, STRIP_PREFIX, TRACK_NAME, TargetError, claim, fit, forget_line, our_actions,
                    shape_key_names, store, temp_audio_dir)
from .target import FaceOperator, check_frames, check_target

TYPE_CHECKING = False
if TYPE_CHECKING:
    from ..core import Performance, Settings

LABEL_CHARS = 40


@dataclass
class SpeakOptions:
    start_frame: float
    add_markers: bool = False
    sync_audio: bool = True
    extend_frame_end: bool = True
    audio_folder: str = "//speech/"
    user_audio: str = ""    # the user's own sound file (recording source): the sound strip plays it as it is
    source_strip: str = ""  # a sound strip already playing the line's audio: no new sound strip


@dataclass
class SpeakResult:
    performance: Performance
    strip: bpy.types.NlaStrip
    action: bpy.types.Action
    sound_strip: object | None
    audio_path: str | None
    written: tuple[str, ...]
    missing: tuple[str, ...]
    key_count: int
    warnings: list[str] = field(default_factory=list)
    meshes: tuple[str, ...] = ()  # every mesh driven: the face, then the character's other meshes
    armature: str = ""            # the armature whose head / eye bones the line turns (operators/bones.py)

    def summary(self, obj_name: str) -> str:
        words = len(self.performance.script.words)
        dur = self.performance.utterance.duration
        text = (f"Spoke {words} word{'s' * (words != 1)} ({dur:.1f} s) on '{obj_name}': "
                f"{self.key_count} keys on {len(self.written)} shape keys")
        if len(self.meshes) > 1:
            text += f"; drove {len(self.meshes)} meshes ({', '.join(self.meshes)})"
        if self.armature:
            text += f"; head and eye bones of '{self.armature}'"
        if self.missing:
            text += f"; missing shape keys: {', '.join(self.missing)}"
        return text


def find_target(context_or_scene, name: str | None = None) -> bpy.types.Object:
    """A named object, else the active one, else the only mesh with shape keys in the scene."""
    scene = getattr(context_or_scene, "scene", context_or_scene)
    if name:
        obj = scene.objects.get(name)
        if obj is None:
            raise TargetError(f"no object named '{name}' in scene '{scene.name}'")
        return check_target(obj)
    active = getattr(getattr(context_or_scene, "view_layer", None), "objects", None)
    active = active.active if active is not None else None
    if active is not None and active.type == "MESH" and shape_key_names(active):
        return active
    faces = [o for o in scene.objects if o.type == "MESH" and shape_key_names(o)]
    if len(faces) == 1:
        return faces[0]
    if active is not None:
        return check_target(active)
    if not faces:
        raise TargetError(f"scene '{scene.name}' has no mesh with shape keys")
    raise TargetError("several meshes have shape keys: name one (" + ", ".join(o.name for o in faces[:5]) + ")")


def line_label(performance: Performance) -> str:
    text = re.sub(r"\s+", " ", performance.script.text).strip()
    return text if len(text) <= LABEL_CHARS else text[: LABEL_CHARS - 1].rstrip() + "…"


def _audio_path(folder: str, obj: bpy.types.Object, performance: Performance) -> tuple[str, bool]:
    """Where this line's WAV goes, and whether it must be packed (unsaved .blend)."""
    utt = performance.utterance
    digest = hashlib.sha1(f"{utt.text}|{utt.voice}|{utt.rate}|{utt.pitch}".encode()).hexdigest()[:10]
    slug = re.sub(r"[^A-Za-z0-9]+", "_", performance.script.text)[:32].strip("_") or "line"
    name = f"{re.sub(r'[^A-Za-z0-9]+', '_', obj.name)}-{slug}-{digest}.wav"
    if not folder.startswith("//"):
        return os.path.join(os.path.abspath(folder), name), False
    if bpy.data.filepath:
        return os.path.join(bpy.path.abspath(folder), name), False
    return os.path.join(temp_audio_dir(), name), True


def _blend_relative(path: str, folder: str, pack: bool) -> str:
    """A `//` folder gives a path relative to the .blend, so the audio moves with the project."""
    if pack or not folder.startswith("//") or not bpy.data.filepath:
        return path
    try:
        return bpy.path.relpath(path)
    except ValueError:  # another drive (Windows)
        return path


def settings_for(scene: bpy.types.Scene, base: Settings) -> Settings:
    """The core settings at this scene's frame rate."""
    fps = scene.render.fps / scene.render.fps_base
    return base.with_animation(fps=fps)


def _free_channel(scene: bpy.types.Scene, start: float, end: float, replacing: set[str]) -> int:
    sed = scene.sequence_editor
    strips = list(getattr(sed, "strips", None) or getattr(sed, "sequences", None) or []) if sed else []
    for channel in range(1, 128):
        busy = False
        for s in strips:
            if s.name in replacing or s.channel != channel:
                continue
            a, b = api.strip_frame_range(s)
            if a < end and b > start:
                busy = True
                break
        if not busy:
            return channel
    return 1


def speak_on(scene: bpy.types.Scene, obj: bpy.types.Object, text: str, settings: Settings, options: SpeakOptions,
             progress=None, window_manager=None, rig=None, meshes=None) -> SpeakResult:
    """Speak ``text`` on ``obj`` at ``options.start_frame``; raises SpeechError, writes nothing then.

    ``rig``: a RigPreset (the face's mapping table) instead of ``settings.rig``; ``meshes``: the other meshes
    of the character (default: those under the same armature, see operators/character.py)."""
    from ..props import rule_tables

    check_target(obj)
    check_frames(float(options.start_frame))
    if rig is None:  # the preset bound to the face's own names when they match only tolerantly
        from ..props import rig_table

        rig = rig_table.rig_for(obj, settings.rig)
    performance = perform_with(text, settings_for(scene, settings), rule_tables.rulebook(scene), progress, rig)
    return write_performance(scene, obj, performance, options, window_manager, meshes)


def perform_with(text: str, settings: Settings, rules, progress=None, rig=None) -> Performance:
    """core.perform, with an explicit RigPreset when one is given."""
    if rig is None:
        return core.perform(text, settings, rules, progress=progress)
    settings.animation.validate()
    script, utterance = core.speak(text, settings, rules, progress)
    return core.animate(script, utterance, settings, rules, rig)


def write_performance(scene: bpy.types.Scene, obj: bpy.types.Object, performance: Performance,
                      options: SpeakOptions, window_manager=None, meshes=None) -> SpeakResult:
    from . import character

    check_target(obj)
    key = obj.data.shape_keys
    channels = performance.tracks.channels
    fps = performance.tracks.fps
    lead = min([0.0] + [float(f[0]) for f, _v in channels.values() if len(f)])
    check_frames(float(options.start_frame) + lead,
                 float(options.start_frame) + max(performance.utterance.duration * fps,
                                                  *[float(f[-1]) for f, _v in channels.values() if len(f)], 0.0))
    if meshes is None:
        meshes = character.character_meshes(obj, scene=scene)
    followers = character.check_followers([m for m in meshes if m is not obj], channels)
    names = set(shape_key_names(obj)).union(*(shape_key_names(m) for m in followers))
    wanted = set(performance.rig.keys)
    if not wanted & names:
        raise TargetError(f"'{obj.name}' has none of the shape keys of rig preset '{performance.rig.id}' "
                          f"(expected e.g. {', '.join(list(performance.rig.keys)[:8])}); nothing was written")
    # checked here, not when placing the strip: by then the line being replaced would already be gone
    if key.animation_data is not None and key.animation_data.use_tweak_mode:
        raise TargetError(f"the NLA of '{obj.name}' is in tweak mode: leave tweak mode (Tab in the NLA editor) "
                          "before speaking; nothing was written")
    label = line_label(performance)
    start = float(options.start_frame)
    at = f"{int(round(start))}"
    strip_name = fit(f"{STRIP_PREFIX}{at}: {label}")
    length = performance.utterance.duration * fps

    # audio first: if the file cannot be written, nothing else has been touched
    audio_path, pack = (None, False)
    if options.user_audio or options.source_strip:  # the user's own sound: never copied, re-saved or deleted
        audio_path = options.user_audio or None
    elif performance.utterance.has_audio:
        audio_path, pack = _audio_path(options.audio_folder, obj, performance)
        performance.utterance.save_wav(audio_path)

    claim(obj)  # a duplicate's lines become its own: replacing one never touches the original's
    warnings = []
    dropped = baked.unbake(key, our_actions(obj))  # a bake would mask the new line
    if dropped:
        warnings.append(dropped)
    # re-speaking on the frame of one of our lines replaces that line (whatever its text)
    replaced = [a for a in our_actions(obj) if abs(float(a.get(PROP_START, -1e9)) - start) < 0.5]
    replacing_sounds = {a.get(PROP_SOUND) for a in replaced if a.get(PROP_SOUND)}
    for action in replaced:
        forget_line(scene, action, keep_files=(os.path.abspath(audio_path),) if audio_path else ())
        api.remove_nla_strips(key, lambda s, a=action: s.action == a, remove_actions=False)
    character.remove_followers([a.get(character.PROP_LINE) for a in replaced if not a.get(character.PROP_FOLLOWS)])
    bones.remove([a.get(character.PROP_LINE) for a in replaced])

    action_name = fit(f"Speech {obj.name} {at}: {label}")
    own = set(shape_key_names(obj))
    rest.remember(key, [k for k in channels if k in own])  # the user's slider values stay outside the line
    result = api.write_shape_key_action(key, action_name, {k: v for k, v in channels.items() if k in own})
    action = result.action
    action[api.OWNER_PROP] = True
    action[character.PROP_LINE] = character.new_line_id()
    if character.PROP_FOLLOWS in action:
        del action[character.PROP_FOLLOWS]
    action[PROP_OBJECT] = obj.name
    action[PROP_TEXT] = performance.script.text
    action[PROP_START] = start
    action.use_fake_user = False
    store(action, performance)
    edits.stamp(action)
    action[owner.PROP_FACE] = key[owner.PROP_FACE]
    strip = api.place_nla_strip(key, action, start, TRACK_NAME, strip_name)
    for old in replaced:
        if old != action and old.users == 0:
            bpy.data.actions.remove(old)
    driven = character.write_followers(scene, obj, action, channels, followers, strip_name, start, label)
    warnings += bones.write_line(obj, action, performance, names)
    bones.sweep()
    armature = next((o.name for o, _s, _a in bones.bone_actions({action[character.PROP_LINE]})), "")

    sound = None
    if audio_path:
        sound_name = fit(f"{obj.name} {at}: {label}")
        channel = _free_channel(scene, start, start + length, replacing_sounds | {sound_name})
        sound = api.add_sound_strip(scene, _blend_relative(audio_path, options.audio_folder, pack), channel,
                                    int(round(start)), sound_name, pack)
        if sound is not None:
            action[PROP_SOUND] = sound.name
        if not (options.user_audio or options.source_strip):  # ours: deleted with the line
            action[PROP_WAV] = os.path.abspath(audio_path)
        api.sequencer_scene_setup(window_manager, scene)
    markers = []
    if options.add_markers:
        made = api.add_markers(scene, [(w.text, start + t.start * fps) for w, t in
                                       zip(performance.script.words, performance.utterance.words)],
                               MARKER_PREFIX)
        markers = [m.name for m in made]
        action[PROP_MARKER_FRAMES] = [m.frame for m in made]
    action[PROP_MARKERS] = markers
    if options.extend_frame_end:
        rest.extend_end(scene, start + length)
    if options.sync_audio and (audio_path or options.source_strip):
        api.set_playback_sync_audio(scene)
    missing = tuple(sorted(wanted & set(channels) - names))
    warnings += list(performance.warnings)
    return SpeakResult(performance, strip, action, sound, audio_path, result.written, missing, result.key_count,
                       warnings, (obj.name, *(m.name for m in driven)), armature)


def remember_line(settings_group, performance: Performance, start: float) -> None:
    """Store the last line's words in the scene settings, for the panel."""
    settings_group.last_line = performance.script.text
    settings_group.last_words.clear()
    fps = performance.tracks.fps
    for w, t in zip(performance.script.words, performance.utterance.words):
        item = settings_group.last_words.add()
        item.name, item.emotion, item.weight, item.frame = w.text, w.emotion, w.weight, start + t.start * fps
    from . import sources

    sources.remember_confidence(settings_group, performance)


def resolve_rig(obj: bpy.types.Object | None) -> str:
    """The rig preset for the 'Auto' choice: the one with most of the object's shape keys (default facegen).

    Names match tolerantly (``Phoneme_aah`` for ``aah``); Speak then writes the face's own names
    (props.rig_table.rig_for binds the preset to them)."""
    from ..props import rig_table

    return rig_table.auto_preset(shape_key_names(obj) if obj is not None and obj.type == "MESH" else [])


def core_settings(props, overrides: dict | None = None, obj: bpy.types.Object | None = None) -> Settings:
    """Scene settings (``scene.expressive_speech``) + operator overrides → core Settings; rig 'AUTO' (or
    unset) is resolved against ``obj``'s shape keys."""
    values = {
        "voice": props.voice, "rate": props.rate, "pitch": props.pitch, "rig": props.rig,
        "coarticulation": props.use_coarticulation, "strength": props.strength,
        "expression_strength": props.expression_strength, "min_hold": props.min_hold / 1000.0,
        "anticipation": props.anticipation / 1000.0, "emotion_ramp": props.emotion_ramp / 1000.0,
        "blinks": props.use_blinks, "prosody": props.use_prosody, "gestures": props.use_gestures,
        "gesture_strength": props.gesture_strength,
    }
    from . import sources

    if "backend" not in (overrides or {}):  # the source selector: system voice, recording, timing file
        values.update(sources.core_values(props))
    values.update(overrides or {})
    if values["rig"] in ("AUTO", "", None):
        values["rig"] = resolve_rig(obj)
    return core.Settings.make(**values)


__all__ = ["SpeakOptions", "SpeakResult", "TargetError", "check_frames", "claim", "core_settings", "find_target",
           "forget_line", "our_actions", "remember_line", "resolve_rig", "speak_on", "write_performance"]
