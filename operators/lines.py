"""A spoken line in the .blend: the names and custom properties of its action, strips and markers; finding,
forgetting and storing it (what Clear, re-Speak and live re-animation read back)."""

from __future__ import annotations

import os
from dataclasses import asdict

import bpy

from .. import core
from . import blender_api as api
from . import owner
from .target import TargetError, shape_key_names

STRIP_PREFIX = "Speech "
TRACK_NAME = "Expressive Speech"
MARKER_PREFIX = "♪ "
# custom properties on the actions we write (what Clear and re-Speak read back)
PROP_OBJECT, PROP_SOUND, PROP_MARKERS, PROP_TEXT, PROP_START = (
    "speech_object", "speech_sound_strip", "speech_markers", "speech_text", "speech_start")
PROP_MARKER_FRAMES = "speech_marker_frames"
# what live re-animation reads: the cached utterance, the tagged text and the core settings
PROP_UTTERANCE, PROP_SOURCE, PROP_SETTINGS = "speech_utterance", "speech_source", "speech_settings"
PROP_LINE = "speech_line"  # the same id on every action of one spoken line (character.py's followers)
PROP_WAV = "speech_wav"    # the WAV this add-on wrote for the line (deleted with the line; never a user's file)


_temp_audio: list[str] = []


def temp_audio_dir() -> str:
    """Audio of lines spoken in an unsaved .blend (packed into it), in a folder of this Blender's own: two
    Blenders speaking the same line on faces of the same name would otherwise write, and Clear delete, one
    file. Removed when Blender exits (the audio is packed by then). Not "expressive_speech": a folder of the
    package's name in a temp dir on sys.path would shadow the package."""
    if not _temp_audio:
        import atexit
        import shutil
        import tempfile  # not at register: it pulls in shutil, bz2, lzma

        folder = os.path.join(tempfile.gettempdir(), f"expressive-speech-audio-{os.getpid()}")
        atexit.register(shutil.rmtree, folder, ignore_errors=True)
        _temp_audio.append(folder)
    return _temp_audio[0]


def fit(name: str, limit: int = 63) -> str:
    """Blender names hold 63 bytes."""
    data = name.encode("utf-8")
    return name if len(data) <= limit else data[:limit].decode("utf-8", "ignore")


def new_line_id() -> str:
    import uuid

    return uuid.uuid4().hex


def our_actions(obj: bpy.types.Object) -> list[bpy.types.Action]:
    """Our line actions on ``obj``'s shape keys: those its NLA strips play and its face owns (so a renamed
    face keeps its lines and a copy does not take the original's), and unplaced ones recorded under its name."""
    key = getattr(obj.data, "shape_keys", None)
    placed = set()
    if key is not None and key.animation_data is not None:
        placed = {s.action.name_full for t in key.animation_data.nla_tracks for s in t.strips if s.action}
    return [a for a in bpy.data.actions if a.get(api.OWNER_PROP) and PROP_START in a and owner.owns(key, a)
            and (a.name_full in placed or (a.get(PROP_OBJECT) == obj.name and a.users == 0))]


def claim(obj: bpy.types.Object | None = None) -> list[bpy.types.Action]:
    """Before writing for a face: make every face in the file (``obj`` first) one of its own, so a duplicate's
    lines become private copies and rewriting one face's line never changes what another plays."""
    faces = [o for o in bpy.data.objects if o.type == "MESH" and getattr(o.data, "shape_keys", None) is not None
             and o.library is None and o.data.shape_keys.library is None]
    if obj is not None and obj in faces:
        faces.remove(obj)
        faces.insert(0, obj)
    copied = []
    for face in faces:
        copied += owner.claim(face, _detach, lambda a, f=face: _copy_name(f, a))
        for action in our_actions(face):
            if action.get(PROP_OBJECT) != face.name:
                action[PROP_OBJECT] = face.name
    return copied


def _copy_name(obj: bpy.types.Object, action: bpy.types.Action) -> str:
    old = action.get(PROP_OBJECT, "")
    return fit(action.name.replace(f"Speech {old}", f"Speech {obj.name}", 1) if old else action.name)


def _detach(action: bpy.types.Action, new_lines: dict) -> None:
    """A line taken over from another face: its sound strip, markers and WAV stay the other face's."""
    action[PROP_SOUND] = ""
    action[PROP_MARKERS] = []
    action[PROP_MARKER_FRAMES] = []
    if PROP_WAV in action:
        del action[PROP_WAV]
    action[PROP_LINE] = new_lines.setdefault(action.get(PROP_LINE, ""), new_line_id())


def forget_line(scene: bpy.types.Scene, action: bpy.types.Action, keep_files: tuple[str, ...] = ()) -> None:
    """Remove the sound strip, markers and WAV that belong to one of our lines (not the files in ``keep_files``,
    nor a WAV another line or sound still uses)."""
    sound = action.get(PROP_SOUND)
    if sound:
        api.remove_sound_strips(scene, [sound])
    wav = action.get(PROP_WAV)
    if wav and wav not in keep_files:
        _remove_wav(action, wav)
    names = list(action.get(PROP_MARKERS, []))
    frames = list(action.get(PROP_MARKER_FRAMES, [None] * len(names)))
    for name, frame in zip(names, frames):  # by frame too: other lines' markers can have the same word
        marker = next((m for m in scene.timeline_markers if m.name == name and frame in (None, m.frame)), None)
        if marker is not None:
            scene.timeline_markers.remove(marker)


def _remove_wav(action: bpy.types.Action, wav: str) -> None:
    """Delete a WAV this add-on wrote, once no other line and no sound datablock plays it."""
    if any(a != action and a.get(PROP_WAV) == wav for a in bpy.data.actions):
        return
    for sound in bpy.data.sounds:
        try:
            if sound.packed_file is None and os.path.samefile(bpy.path.abspath(sound.filepath), wav):
                return
        except OSError:
            continue
    try:
        os.remove(wav)
    except OSError:
        pass


def store(action: bpy.types.Action, performance) -> None:
    """Keep what re-animation needs on the action (saved with the .blend)."""
    import json

    action[PROP_UTTERANCE] = core.dump_utterance(performance.utterance)
    action[PROP_SOURCE] = performance.script.source
    s = performance.settings
    action[PROP_SETTINGS] = json.dumps({"voice": s.voice, "rate": s.rate, "pitch": s.pitch, "backend": s.backend,
                                        "rig": s.rig, "coarticulation": s.coarticulation,
                                        "disabled_rules": list(s.disabled_rules),
                                        "animation": asdict(s.animation)})


def stored_settings(action: bpy.types.Action) -> core.Settings:
    import json

    try:
        data = json.loads(action[PROP_SETTINGS])
        anim = core.AnimationSettings(**data.pop("animation"))
        data["disabled_rules"] = tuple(data.get("disabled_rules", ()))
        return core.Settings(**data, animation=anim)
    except (KeyError, TypeError, ValueError) as exc:
        raise core.SpeechError(f"line '{action.name}' has no readable stored settings ({exc}); "
                               "speak it again") from None
