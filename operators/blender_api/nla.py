"""NLA strips of the spoken lines on a shape-key datablock (or an armature): place, remove, bake into one action."""

from __future__ import annotations

from collections.abc import Callable

import bpy
import numpy as np

from .actions import action_slot, add_key_slot, write_shape_key_action
from .versions import OWNER_PROP, _shape_name_from_path, has_slotted_actions

_EPS = 1e-4


def _find_nla_strip(anim_data: bpy.types.AnimData, strip_name: str):
    for track in anim_data.nla_tracks:
        for strip in track.strips:
            if strip.name == strip_name:
                return track, strip
    return None, None


def _track_has_room(track: bpy.types.NlaTrack, start: float, end: float) -> bool:
    return all(s.frame_end <= start + _EPS or s.frame_start >= end - _EPS for s in track.strips)


def place_nla_strip(
    key: bpy.types.ID,
    action: bpy.types.Action,
    start_frame: float,
    track_name: str,
    strip_name: str,
) -> bpy.types.NlaStrip:
    """Place `action` as NLA strip `strip_name` on the Key (or another ID: an armature object for the head and eye
    bones) so that action frame 0 plays at `start_frame`.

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
    slot = action_slot(action, key.id_type)
    if slot is not None and strip.action_slot != slot:
        strip.action_slot = slot
    # COMBINE, not REPLACE: shape-key values are offsets from 0, so speech adds onto the animator's own keys
    # in lower tracks (a held smile) instead of masking every shape it keys; on bones it multiplies quaternions
    # and adds Euler angles, so a nod rides on the body animation below. (The active action is evaluated above
    # all strips with its own blend type, REPLACE by default, so the animator keeps the last word.)
    strip.blend_type = "COMBINE"
    # Blender gives a track's first strip HOLD extrapolation, which would pin speech poses outside the line.
    strip.extrapolation = "NOTHING"
    strip.use_auto_blend = False
    strip.use_sync_length = False
    return strip


def retarget_strip(strip: bpy.types.NlaStrip, action: bpy.types.Action) -> None:
    """Make an NLA strip play another action (a copy of its own), keeping its timing; the KEY slot on 4.4+."""
    frames = (strip.frame_start, strip.frame_end, strip.action_frame_start, strip.action_frame_end)
    strip.action = action
    slot = action_slot(action)
    if slot is not None and strip.action_slot != slot:
        strip.action_slot = slot
    strip.action_frame_start, strip.action_frame_end = frames[2], frames[3]


def assign_active_action(anim_data: bpy.types.AnimData, action: bpy.types.Action | None) -> None:
    """Make ``action`` the active action of a Key's animation data (with its KEY slot on 4.4+)."""
    anim_data.action = action
    slot = action_slot(action) if action is not None else None
    if slot is not None and hasattr(anim_data, "action_slot"):
        anim_data.action_slot = slot


def remove_nla_strips(
    key: bpy.types.ID,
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


def animated_paths(owner: bpy.types.ID) -> set[tuple[str, int]]:
    """(data path, index) of every F-curve of the ID's active action and of its unmuted NLA strips."""
    anim_data = owner.animation_data
    if anim_data is None:
        return set()
    actions = [anim_data.action] if anim_data.action is not None else []
    for track in anim_data.nla_tracks:
        if not track.mute:
            actions += [s.action for s in track.strips if s.action is not None and not s.mute]
    return {(fc.data_path, fc.array_index) for action in actions for fcurves in _all_fcurve_collections(action)
            for fc in fcurves}


def animated_shape_keys(key: bpy.types.Key) -> list[str]:
    """Shape-key names animated by the Key's active action or any unmuted NLA strip."""
    names = {_shape_name_from_path(path) for path, _i in animated_paths(key)}
    return [kb.name for kb in key.key_blocks if kb.name in names]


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
    channels = _sampled_channels(key, scene, frame_range)
    action = write_shape_key_action(key, name, channels, interpolation="LINEAR", easing="AUTO").action
    action.use_frame_range = False
    return action


def bake_nla_into_slot(key: bpy.types.Key, action: bpy.types.Action, scene: bpy.types.Scene | None = None,
                       frame_range: tuple[int, int] | None = None) -> bpy.types.ActionSlot:
    """As bake_nla_to_action, into a slot of its own in ``action`` (another mesh of the character; 4.4+)."""
    return add_key_slot(action, key, _sampled_channels(key, scene, frame_range))


def _sampled_channels(key: bpy.types.Key, scene: bpy.types.Scene | None,
                      frame_range: tuple[int, int] | None) -> dict[str, tuple[np.ndarray, np.ndarray]]:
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

    after = np.empty(len(key.key_blocks), dtype=np.float32)
    old_frame, old_sub = scene.frame_current, scene.frame_subframe
    try:
        for i, frame in enumerate(frames):
            scene.frame_set(int(frame))
            depsgraph = bpy.context.evaluated_depsgraph_get()
            key.evaluated_get(depsgraph).key_blocks.foreach_get("value", row)
            samples[i] = row
        # the frame after the range: a strip that ends on a held value drops to the rest there, which the baked
        # action (holding its last key) must show too
        scene.frame_set(int(last) + 1)
        key.evaluated_get(bpy.context.evaluated_depsgraph_get()).key_blocks.foreach_get("value", after)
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
        f, v = frames[keep], values[keep]
        if values.size and after[col] != samples[-1, col]:
            f, v = np.append(f, last + 1.0), np.append(v, float(after[col]))
        channels[shape] = (f, v)
    return channels
