"""What Speak changes outside its lines and Clear gives back: the user's slider values, the scene's end frame.

Once an NLA strip animates a shape key, Blender evaluates it from 0 wherever no strip plays, so a slider the
user set by hand (SmileClosed 0.3) would read 0 outside the lines. The first line to drive a shape nobody
animates records the user's value on the Key; non-zero values are held by one constant strip (COMBINE, HOLD)
that the lines add onto. Clear of a face's last line removes it and sets the sliders back.
"""

from __future__ import annotations

import bpy
import numpy as np

from . import blender_api as api

PROP_REST = "speech_rest"          # on the Key: {shape: the user's value before our lines drove it}
PROP_HOLD = "speech_hold"          # on the hold action
HOLD_TRACK = "Expressive Speech (your slider values)"
PROP_END = "speech_frame_end"      # on the scene: [the user's end frame, the end frame Speak set]


def remember(key: bpy.types.Key, shapes) -> None:
    """Before a line drives ``shapes``: record the user's values of those nothing animates yet, and hold them."""
    animated = set(api.animated_shape_keys(key))
    record = dict(key.get(PROP_REST, {}))
    new = {s: float(key.key_blocks[s].value) for s in shapes
           if s in key.key_blocks and s not in animated and s not in record}
    if not new:
        return
    record.update(new)
    key[PROP_REST] = record
    if any(v != 0.0 for v in new.values()):
        _hold(key, record)


def _hold_strips(key: bpy.types.Key):
    anim = key.animation_data
    if anim is None:
        return []
    return [(t, s) for t in anim.nla_tracks for s in t.strips if s.action is not None and s.action.get(PROP_HOLD)]


def drop_holds(key: bpy.types.Key) -> None:
    """Remove the holding strips of a Key (or of an armature: operators/bones.py), their track when empty, their
    action when unused."""
    for track, strip in _hold_strips(key):
        old = strip.action
        track.strips.remove(strip)
        if len(track.strips) == 0:
            key.animation_data.nla_tracks.remove(track)
        if old.users == 0:
            bpy.data.actions.remove(old)


def _hold(key: bpy.types.Key, record: dict) -> None:
    drop_holds(key)
    channels = {s: (np.zeros(1), np.full(1, v)) for s, v in record.items() if v != 0.0}
    name = f"Speech hold {key.name}"[:63]
    stale = bpy.data.actions.get(name)
    if stale is not None and stale.get(PROP_HOLD) and stale.users == 0:
        bpy.data.actions.remove(stale)
    action = api.write_shape_key_action(key, name, channels, interpolation="CONSTANT", easing="AUTO").action
    action[PROP_HOLD] = True
    action.use_fake_user = False
    strip = api.place_nla_strip(key, action, 0.0, HOLD_TRACK, HOLD_TRACK)
    strip.extrapolation = "HOLD"  # the only strip of its track: held before and after


def restore(key: bpy.types.Key | None) -> None:
    """The face has no lines left: drop the hold and set the sliders back to the user's values."""
    if key is None:
        return
    drop_holds(key)
    record = key.get(PROP_REST)
    if record is None:
        return
    for shape, value in record.to_dict().items():
        if shape in key.key_blocks:
            key.key_blocks[shape].value = value
    del key[PROP_REST]


def extend_end(scene: bpy.types.Scene, frame: float) -> None:
    """Extend the scene's end frame to ``frame``, remembering the user's own end frame."""
    before = scene.frame_end
    if not api.ensure_frame_end(scene, frame):
        return
    record = list(scene.get(PROP_END, ()))
    if len(record) != 2 or record[1] != before:  # first extension, or the user set the end since
        record = [before, scene.frame_end]
    scene[PROP_END] = [record[0], scene.frame_end]


def restore_end(scene: bpy.types.Scene, needed: float | None) -> None:
    """After Clear: shrink the end frame back to the user's (or to ``needed``, the last remaining line's end),
    unless the user changed it since Speak set it."""
    record = list(scene.get(PROP_END, ()))
    if len(record) != 2:
        return
    if scene.frame_end != record[1]:
        del scene[PROP_END]
        return
    end = max(int(record[0]), int(np.ceil(needed)) if needed is not None else int(record[0]))
    scene.frame_end = end
    if needed is None or end == record[0]:
        del scene[PROP_END]
    else:
        scene[PROP_END] = [record[0], end]
