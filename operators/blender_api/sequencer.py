"""Sound strips in the Video Sequencer (`strips` from 4.4, `sequences` before; 5.1's strip handles)."""

from __future__ import annotations

import os
from collections.abc import Iterable

import bpy

from .versions import audio_available


def _strips(scene: bpy.types.Scene, create: bool = False):
    editor = scene.sequence_editor
    if editor is None:
        if not create:
            return None
        editor = scene.sequence_editor_create()
    # `strips` since 4.4; `sequences` was removed in 5.0.
    return editor.strips if hasattr(editor, "strips") else editor.sequences


def _remove_sound_strip(strips, strip) -> None:
    sound = getattr(strip, "sound", None)
    strips.remove(strip)
    if sound is not None and sound.users == 0:
        bpy.data.sounds.remove(sound)


def _wav_frames(filepath: str, fps: float) -> int | None:
    import wave

    try:
        with wave.open(filepath, "rb") as w:
            return max(1, round(w.getnframes() / w.getframerate() * fps))
    except (OSError, wave.Error, EOFError, ZeroDivisionError):
        return None


def add_sound_strip(
    scene: bpy.types.Scene,
    filepath: str,
    channel: int,
    start_frame: int,
    name: str,
    pack: bool,
) -> bpy.types.Strip | None:
    """Add (or replace, by name) a sound strip; returns None when this Blender build has no audio.

    An existing strip of that name is removed only once the new one exists, so a failure changes nothing.
    """
    if not os.path.isfile(bpy.path.abspath(filepath)):
        raise FileNotFoundError(filepath)
    strips = _strips(scene, create=True)
    try:
        strip = strips.new_sound(name, filepath, int(channel), int(start_frame))
    except RuntimeError:
        if not audio_available():
            return None
        raise
    old = strips.get(name)
    if old is not None and old != strip:
        _remove_sound_strip(strips, old)
    strip.name = name
    if strip.channel != int(channel):  # in case Blender moved it off the strip it replaced
        strip.channel = int(channel)
    if not audio_available():
        # Without audaspace Blender cannot read the length; WAV headers are enough to fix it up.
        frames = _wav_frames(bpy.path.abspath(filepath), scene.render.fps / scene.render.fps_base)
        if frames:
            _set_strip_duration(strip, frames)
    if pack and strip.sound is not None and strip.sound.packed_file is None:
        strip.sound.pack()
    return strip


def _set_strip_duration(strip, frames: int) -> None:
    if hasattr(strip, "duration"):
        strip.duration = frames
    else:
        strip.frame_final_duration = frames


def remove_sound_strips(scene: bpy.types.Scene, names: Iterable[str]) -> list[str]:
    """Remove the named top-level sequencer strips (and their sounds once unused); returns the names removed."""
    strips = _strips(scene)
    if strips is None:
        return []
    removed = []
    for name in names:
        strip = strips.get(name)
        if strip is not None:
            _remove_sound_strip(strips, strip)
            removed.append(name)
    return removed


def strip_frame_range(strip) -> tuple[float, float]:
    """Visible (start, end) of a sequencer strip (end exclusive) or an NLA strip, on every Blender version."""
    if isinstance(strip, bpy.types.NlaStrip):
        return strip.frame_start, strip.frame_end
    if hasattr(strip, "left_handle"):  # 5.1 renamed frame_final_start/end and deprecated the old names
        return float(strip.left_handle), float(strip.right_handle)
    return float(strip.frame_final_start), float(strip.frame_final_end)


def sound_strip_audio_start(strip, fps: float) -> float:
    """The frame at which the first sample of a sound strip's file plays (before any trim; minus its offset)."""
    start = strip.content_start if hasattr(strip, "content_start") else strip.frame_start  # 5.1 renamed it
    return float(start) - float(getattr(strip, "sound_offset", 0.0)) * fps


def sequencer_scene_setup(
    context_or_window_manager: bpy.types.Context | bpy.types.WindowManager | None,
    scene: bpy.types.Scene,
    force: bool = False,
) -> list[bpy.types.WorkSpace]:
    """On 5.x make the Video Sequencer show `scene` (`WorkSpace.sequencer_scene`); a no-op on 4.x.

    Sets it on the open windows' workspaces and every workspace that shows no sequencer scene; a workspace
    already showing another scene is only changed with `force`. Returns the workspaces changed.
    """
    if "sequencer_scene" not in bpy.types.WorkSpace.bl_rna.properties:
        return []
    arg = context_or_window_manager
    wm = getattr(arg, "window_manager", arg) or bpy.context.window_manager
    active = []
    if isinstance(arg, bpy.types.Context) and arg.workspace is not None:
        active.append(arg.workspace)
    if wm is not None:
        active += [w.workspace for w in wm.windows if w.workspace is not None]
    changed = []
    for workspace in {w.name_full: w for w in [*active, *bpy.data.workspaces]}.values():
        current = workspace.sequencer_scene
        if current == scene or (current is not None and not force):
            continue
        workspace.sequencer_scene = scene
        changed.append(workspace)
    return changed
