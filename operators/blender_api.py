"""Every Blender-version difference of Expressive Speech, as pure functions over bpy data (no operators):
fast shape-key actions, NLA strips, sound strips, scene helpers; tested on bpy 4.5 LTS and 5.2 LTS."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Mapping
from typing import NamedTuple

import bpy
import numpy as np

GROUP_NAME = "Expressive Speech"
OWNER_PROP = "expressive_speech"  # custom property marking datablocks this add-on created
_EPS = 1e-4


class WriteResult(NamedTuple):
    """What `write_shape_key_action` wrote: the action, the shape keys it keyed, those missing on the Key."""

    action: bpy.types.Action
    written: tuple[str, ...]
    missing: tuple[str, ...]
    key_count: int


# --- versions -------------------------------------------------------------------------------------


def version_at_least(major: int, minor: int = 0) -> bool:
    """True when the running Blender is at least `major.minor`."""
    return tuple(bpy.app.version[:2]) >= (major, minor)


def has_slotted_actions() -> bool:
    """Actions with slots, layers and channelbags (4.4+); `Action.fcurves` is gone in 5.0."""
    return hasattr(bpy.types, "ActionSlot")


def audio_available() -> bool:
    """Whether this Blender build can load sounds (PyPI bpy is sometimes built without audaspace)."""
    return bool(getattr(bpy.app.build_options, "audaspace", False))


def _enum_value(struct: type, prop: str, identifier: str) -> int:
    return struct.bl_rna.properties[prop].enum_items[identifier].value


def _shape_data_path(name: str) -> str:
    return f'key_blocks["{bpy.utils.escape_identifier(name)}"].value'


def _shape_name_from_path(data_path: str) -> str | None:
    prefix, suffix = 'key_blocks["', '"].value'
    if data_path.startswith(prefix) and data_path.endswith(suffix):
        return bpy.utils.unescape_identifier(data_path[len(prefix):-len(suffix)])
    return None


def add_shape_key(obj: bpy.types.Object, name: str) -> bpy.types.ShapeKey:
    """A new shape key at value 0 (Blender 5.x starts a new key at 1, which would show it fully)."""
    block = obj.shape_key_add(name=name, from_mix=False)
    block.value = 0.0
    return block


# --- actions --------------------------------------------------------------------------------------


def _key_slot(action: bpy.types.Action, key: bpy.types.Key) -> bpy.types.ActionSlot:
    for slot in action.slots:
        if slot.target_id_type == "KEY":
            return slot
    return action.slots.new(id_type="KEY", name=key.name)


def _reset_action(action: bpy.types.Action, key: bpy.types.Key):
    """Empty the action and return the F-curve collection and group to write into."""
    if has_slotted_actions():
        slot = _key_slot(action, key)
        for layer in list(action.layers):
            action.layers.remove(layer)
        bag = action.layers.new("Layer").strips.new(type="KEYFRAME").channelbag(slot, ensure=True)
        return bag.fcurves, bag.groups.new(GROUP_NAME), slot
    action.fcurves.clear()
    for group in list(action.groups):
        action.groups.remove(group)
    action.id_root = "KEY"
    return action.fcurves, action.groups.new(GROUP_NAME), None


def action_fcurves(action: bpy.types.Action):
    """The action's F-curves for a Key: its KEY slot's channelbag on 4.4+, `action.fcurves` before (None if none)."""
    if not has_slotted_actions():
        return action.fcurves
    from bpy_extras.anim_utils import action_get_channelbag_for_slot

    for slot in action.slots:
        if slot.target_id_type in {"KEY", "UNSPECIFIED"}:
            bag = action_get_channelbag_for_slot(action, slot)
            if bag is not None:
                return bag.fcurves
    return None


def action_slot(action: bpy.types.Action) -> bpy.types.ActionSlot | None:
    """The action's slot for a shape-key datablock (None on Blender without slots)."""
    if not has_slotted_actions():
        return None
    for slot in action.slots:
        if slot.target_id_type == "KEY":
            return slot
    return None


def write_shape_key_action(
    key: bpy.types.Key,
    name: str,
    channels: Mapping[str, tuple[np.ndarray, np.ndarray]],
    interpolation: str = "SINE",
    easing: str = "EASE_IN_OUT",
    handle_type: str = "AUTO_CLAMPED",
) -> WriteResult:
    """Write `{shape_key: (frames, values)}` as a new action named `name` (ours of that name is overwritten).

    Keys are bulk-written (keyframe_points.add + foreach_set). Shape keys the Key lacks are skipped and listed
    in `missing`. The action is not assigned anywhere; see `place_nla_strip`.
    """
    # keyframe_points.add() always gives BEZIER / AUTO easing / AUTO_CLAMPED handles (it ignores the user
    # preferences), so only differing properties are bulk-set: each foreach_set costs ~30 ns per key.
    bulk = [
        (prop, np.int32(_enum_value(bpy.types.Keyframe, prop, wanted)))
        for prop, wanted, default in (
            ("interpolation", interpolation, "BEZIER"),
            ("easing", easing, "AUTO"),
            ("handle_left_type", handle_type, "AUTO_CLAMPED"),
            ("handle_right_type", handle_type, "AUTO_CLAMPED"),
        )
        if wanted != default
    ]

    prepared: list[tuple[str, np.ndarray]] = []
    missing: list[str] = []
    for shape, (frames, values) in channels.items():
        frames = np.asarray(frames, dtype=np.float64).ravel()
        values = np.asarray(values, dtype=np.float64).ravel()
        if frames.shape != values.shape:
            raise ValueError(f"{shape!r}: {frames.size} frames but {values.size} values")
        if not (np.isfinite(frames).all() and np.isfinite(values).all()):
            raise ValueError(f"{shape!r}: frames and values must be finite")
        if shape not in key.key_blocks:
            missing.append(shape)
            continue
        if frames.size == 0:
            continue
        if frames.size and np.any(np.diff(frames) < 0):
            order = np.argsort(frames, kind="stable")
            frames, values = frames[order], values[order]
        co = np.empty(2 * frames.size, dtype=np.float32)
        co[0::2] = frames
        co[1::2] = values
        prepared.append((shape, co))

    action = bpy.data.actions.get(name)
    if action is None or not action.get(OWNER_PROP) or action.library is not None:
        action = bpy.data.actions.new(name)
        action[OWNER_PROP] = True
    fcurves, group, _slot = _reset_action(action, key)

    total = 0
    lo, hi = 0.0, 0.0
    for shape, co in prepared:
        n = co.size // 2
        fc = fcurves.new(_shape_data_path(shape), index=0)
        fc.group = group
        points = fc.keyframe_points
        points.add(n)
        points.foreach_set("co", co)
        for prop, value in bulk:
            points.foreach_set(prop, np.full(n, value, dtype=np.int32))
        fc.update()  # handles (and sorting)
        total += n
        lo, hi = min(lo, float(co[0])), max(hi, float(co[-2]))

    # A manual range starting at the utterance origin (frame 0, or earlier keys) keeps local frame 0 at the
    # strip's start frame even when the first key comes later; NLA needs a non-empty range.
    action.use_frame_range = True
    action.frame_start = lo
    action.frame_end = max(hi, lo + 1.0)
    return WriteResult(action, tuple(s for s, _ in prepared), tuple(missing), total)


# --- NLA ------------------------------------------------------------------------------------------


def _find_nla_strip(anim_data: bpy.types.AnimData, strip_name: str):
    for track in anim_data.nla_tracks:
        for strip in track.strips:
            if strip.name == strip_name:
                return track, strip
    return None, None


def _track_has_room(track: bpy.types.NlaTrack, start: float, end: float) -> bool:
    return all(s.frame_end <= start + _EPS or s.frame_start >= end - _EPS for s in track.strips)


def place_nla_strip(
    key: bpy.types.Key,
    action: bpy.types.Action,
    start_frame: float,
    track_name: str,
    strip_name: str,
) -> bpy.types.NlaStrip:
    """Place `action` as NLA strip `strip_name` on the Key so that action frame 0 plays at `start_frame`.

    An existing strip of that name is replaced (its track kept). The Key's active action and all other
    tracks and strips are left alone. If the track has no room at that time, a new track above it is used.
    """
    anim_data = key.animation_data or key.animation_data_create()
    if anim_data.use_tweak_mode:
        raise RuntimeError(f"{key.name}: the NLA is in tweak mode; leave tweak mode before speaking")

    lo, hi = action.frame_range
    start = float(start_frame) + lo
    end = start + (hi - lo)

    old_track, old_strip = _find_nla_strip(anim_data, strip_name)
    if old_strip is not None:
        old_track.strips.remove(old_strip)

    candidates = [old_track] if old_track is not None else []
    candidates += [t for t in anim_data.nla_tracks if t.name == track_name and t != old_track]
    track = next((t for t in candidates if not t.lock and _track_has_room(t, start, end)), None)
    if track is None:
        above = candidates[-1] if candidates else None
        track = anim_data.nla_tracks.new(prev=above)
        track.name = track_name

    try:
        strip = track.strips.new(strip_name, int(np.floor(start)), action)
    except RuntimeError:  # the whole-frame start touched a neighbour that the sub-frame start clears
        track = anim_data.nla_tracks.new(prev=track)
        track.name = track_name
        strip = track.strips.new(strip_name, int(np.floor(start)), action)
    strip.name = strip_name
    strip.frame_start_ui = start  # sub-frame start, keeping the length
    strip.action_frame_start, strip.action_frame_end = lo, hi
    slot = action_slot(action)
    if slot is not None and strip.action_slot != slot:
        strip.action_slot = slot
    # COMBINE, not REPLACE: shape-key values are offsets from 0, so speech adds onto the animator's own keys
    # in lower tracks (a held smile) instead of masking every shape it keys. (The active action is evaluated
    # above all strips with its own blend type, REPLACE by default, so the animator keeps the last word.)
    strip.blend_type = "COMBINE"
    # Blender gives a track's first strip HOLD extrapolation, which would pin speech poses outside the line.
    strip.extrapolation = "NOTHING"
    strip.use_auto_blend = False
    strip.use_sync_length = False
    return strip


def remove_nla_strips(
    key: bpy.types.Key,
    predicate_or_prefix: str | Callable[[bpy.types.NlaStrip], bool],
    drop_empty_tracks: bool = True,
    remove_actions: bool = False,
) -> list[str]:
    """Remove the Key's NLA strips whose name starts with a prefix (or that a predicate accepts).

    Tracks emptied by this call are removed (not tracks that were empty before); with `remove_actions`
    our actions that lose their last user are deleted too. Returns the removed strip names.
    """
    anim_data = key.animation_data
    if anim_data is None:
        return []
    if isinstance(predicate_or_prefix, str):
        prefix = predicate_or_prefix
        predicate = lambda s: s.name.startswith(prefix)  # noqa: E731
    else:
        predicate = predicate_or_prefix
    removed: list[str] = []
    actions: list[bpy.types.Action] = []
    for track in list(anim_data.nla_tracks):
        doomed = [s for s in track.strips if predicate(s)]
        for strip in doomed:
            removed.append(strip.name)
            if strip.action is not None:
                actions.append(strip.action)
            track.strips.remove(strip)
        if doomed and drop_empty_tracks and len(track.strips) == 0:
            anim_data.nla_tracks.remove(track)
    if remove_actions:
        for action in {a.name_full: a for a in actions}.values():
            if action.get(OWNER_PROP) and action.users == 0:
                bpy.data.actions.remove(action)
    return removed


def animated_shape_keys(key: bpy.types.Key) -> list[str]:
    """Shape-key names animated by the Key's active action or any unmuted NLA strip."""
    anim_data = key.animation_data
    if anim_data is None:
        return []
    actions = [anim_data.action] if anim_data.action is not None else []
    for track in anim_data.nla_tracks:
        if not track.mute:
            actions += [s.action for s in track.strips if s.action is not None and not s.mute]
    names: dict[str, None] = {}
    for action in actions:
        for fcurves in _all_fcurve_collections(action):
            for fc in fcurves:
                shape = _shape_name_from_path(fc.data_path)
                if shape is not None and shape in key.key_blocks:
                    names[shape] = None
    return list(names)


def _all_fcurve_collections(action: bpy.types.Action):
    if not has_slotted_actions():
        return [action.fcurves]
    return [bag.fcurves for layer in action.layers for strip in layer.strips for bag in strip.channelbags]


def _animated_range(key: bpy.types.Key) -> tuple[int, int]:
    anim_data = key.animation_data
    ranges = []
    if anim_data is not None:
        if anim_data.action is not None:
            ranges.append(tuple(anim_data.action.frame_range))
        for track in anim_data.nla_tracks:
            if not track.mute:
                ranges += [(s.frame_start, s.frame_end) for s in track.strips if not s.mute]
    if not ranges:
        raise ValueError(f"{key.name}: nothing animated to bake")
    return int(np.floor(min(r[0] for r in ranges))), int(np.ceil(max(r[1] for r in ranges)))


def bake_nla_to_action(
    key: bpy.types.Key,
    name: str,
    scene: bpy.types.Scene | None = None,
    frame_range: tuple[int, int] | None = None,
) -> bpy.types.Action:
    """Sample the evaluated shape-key values (NLA + active action) once per frame into one LINEAR action.

    For FBX/glTF exporters. The Key's user object must be in `scene` (default: the context scene). Flat runs
    are thinned losslessly. Nothing is assigned: the caller decides whether to mute the NLA and use it.
    """
    scene = scene or bpy.context.scene
    if not any(obj.data == key.user for obj in scene.objects):
        raise ValueError(f"{key.name}: no object in scene {scene.name!r} uses these shape keys")
    shapes = animated_shape_keys(key)
    first, last = frame_range or _animated_range(key)
    frames = np.arange(first, last + 1, dtype=np.float64)
    index = {kb.name: i for i, kb in enumerate(key.key_blocks)}
    columns = [index[s] for s in shapes]
    samples = np.empty((frames.size, len(key.key_blocks)), dtype=np.float32)
    row = np.empty(len(key.key_blocks), dtype=np.float32)

    old_frame, old_sub = scene.frame_current, scene.frame_subframe
    try:
        for i, frame in enumerate(frames):
            scene.frame_set(int(frame))
            depsgraph = bpy.context.evaluated_depsgraph_get()
            key.evaluated_get(depsgraph).key_blocks.foreach_get("value", row)
            samples[i] = row
    finally:
        scene.frame_set(old_frame, subframe=old_sub)

    channels = {}
    for shape, col in zip(shapes, columns):
        values = samples[:, col].astype(np.float64)
        # Drop the inside of runs of equal values: exact for LINEAR interpolation.
        keep = np.ones(values.size, dtype=bool)
        if values.size > 2:
            flat = (values[1:-1] == values[:-2]) & (values[1:-1] == values[2:])
            keep[1:-1] = ~flat
        channels[shape] = (frames[keep], values[keep])
    action = write_shape_key_action(key, name, channels, interpolation="LINEAR", easing="AUTO").action
    action.use_frame_range = False
    return action


# --- sequencer ------------------------------------------------------------------------------------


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


# --- scene helpers --------------------------------------------------------------------------------


def set_playback_sync_audio(scene: bpy.types.Scene) -> dict[str, object]:
    """Play back in sync with audio and scrub audio (same names on 4.2–5.2); returns the previous settings."""
    previous = {"sync_mode": scene.sync_mode, "use_audio_scrub": scene.use_audio_scrub}
    scene.sync_mode = "AUDIO_SYNC"
    scene.use_audio_scrub = True
    return previous


def ensure_frame_end(scene: bpy.types.Scene, frame: float) -> bool:
    """Extend the scene end frame to cover `frame`; True when it changed."""
    frame = int(np.ceil(frame))
    if scene.frame_end >= frame:
        return False
    scene.frame_end = frame
    return True


def add_markers(
    scene: bpy.types.Scene, markers: Iterable[tuple[str, float]], prefix: str
) -> list[bpy.types.TimelineMarker]:
    """Add timeline markers named `prefix + name` at the (rounded) frames."""
    return [scene.timeline_markers.new(prefix + name, frame=int(round(frame))) for name, frame in markers]


def remove_markers(scene: bpy.types.Scene, prefix: str) -> int:
    """Remove the timeline markers whose name starts with `prefix`; returns how many."""
    doomed = [m for m in scene.timeline_markers if m.name.startswith(prefix)]
    for marker in doomed:
        scene.timeline_markers.remove(marker)
    return len(doomed)


# --- preview video ----------------------------------------------------------------------------------


def configure_video_output(scene: bpy.types.Scene, filepath: str, with_audio: bool = True) -> None:
    """Render to an H.264 MP4 (AAC audio from the sequencer); 5.x needs media_type set before file_format."""
    image = scene.render.image_settings
    if "media_type" in image.bl_rna.properties:
        image.media_type = "VIDEO"
    image.file_format = "FFMPEG"
    ffmpeg = scene.render.ffmpeg
    ffmpeg.format = "MPEG4"
    ffmpeg.codec = "H264"
    ffmpeg.constant_rate_factor = "MEDIUM"
    ffmpeg.audio_codec = "AAC" if with_audio else "NONE"
    if with_audio:
        ffmpeg.audio_channels = "MONO"
        ffmpeg.audio_mixrate = 48000
    scene.render.use_file_extension = False
    scene.render.filepath = filepath


def configure_still_output(scene: bpy.types.Scene, filepath: str) -> None:
    image = scene.render.image_settings
    if "media_type" in image.bl_rna.properties:
        image.media_type = "IMAGE"
    image.file_format = "PNG"
    scene.render.use_file_extension = False
    scene.render.filepath = filepath
