"""glTF export of shape-key clips: each (name, action) one glTF animation, through Blender's own exporter.

The exporter (`ACTIONS` mode) exports an NLA track with exactly one unmuted strip as one animation named after
its action; so for the export each clip gets a track of its own, the face's other strips are muted and its
active action is set aside, and everything is put back afterwards. The animations are then renamed in the GLB.
"""

from __future__ import annotations

import json
import os
import struct

import bpy

from .actions import action_slot

GLB_MAGIC, JSON_CHUNK = b"glTF", b"JSON"


def export_shape_key_clips(obj: bpy.types.Object, clips: list[tuple[str, bpy.types.Action]], filepath: str) -> list[str]:
    """Write ``obj`` and one animation per clip (named as given) to the GLB ``filepath``; the animation names."""
    key = obj.data.shape_keys
    anim = key.animation_data or key.animation_data_create()
    saved_action = anim.action
    saved_slot = getattr(anim, "action_slot", None) if saved_action is not None else None
    muted = [(s, s.mute) for t in anim.nla_tracks for s in t.strips]
    solo = [(t, t.is_solo) for t in anim.nla_tracks]
    selection = [(o, o.select_get()) for o in bpy.context.view_layer.objects]
    active = bpy.context.view_layer.objects.active
    temp_tracks = []
    names = {}
    try:
        anim.action = None
        for strip, _ in muted:
            strip.mute = True
        for track, _ in solo:
            track.is_solo = False
        for name, action in clips:
            track = anim.nla_tracks.new()
            track.name = "glTF " + name
            temp_tracks.append(track)
            lo, hi = action.frame_range
            strip = track.strips.new(name, int(lo), action)
            strip.action_frame_start, strip.action_frame_end = lo, hi
            slot = action_slot(action)
            if slot is not None and strip.action_slot != slot:
                strip.action_slot = slot
            names[action.name] = name
        for o, _ in selection:
            o.select_set(o == obj)
        bpy.context.view_layer.objects.active = obj
        bpy.ops.export_scene.gltf(filepath=filepath, export_format="GLB", use_selection=True,
                                  export_animations=True, export_animation_mode="ACTIONS",
                                  export_morph_animation=True, export_force_sampling=True,
                                  export_anim_slide_to_zero=True, export_def_bones=False)
    finally:
        for track in temp_tracks:
            anim.nla_tracks.remove(track)
        for strip, was in muted:
            strip.mute = was
        for track, was in solo:
            track.is_solo = was
        anim.action = saved_action
        if saved_slot is not None and getattr(anim, "action_slot", None) != saved_slot:
            anim.action_slot = saved_slot
        for o, was in selection:
            o.select_set(was)
        bpy.context.view_layer.objects.active = active
    return rename_animations(filepath, names)


def read_glb_json(filepath: str) -> dict:
    """The JSON chunk of a GLB file."""
    with open(filepath, "rb") as fh:
        data = fh.read()
    magic, _version, _length = struct.unpack_from("<4sII", data, 0)
    size, kind = struct.unpack_from("<I4s", data, 12)
    if magic != GLB_MAGIC or kind != JSON_CHUNK:
        raise ValueError(f"{filepath} is not a GLB file")
    return json.loads(data[20:20 + size])


def rename_animations(filepath: str, names: dict[str, str]) -> list[str]:
    """Rename the GLB's animations (action name → clip name), in place; the names after renaming."""
    with open(filepath, "rb") as fh:
        data = fh.read()
    doc = read_glb_json(filepath)
    size = struct.unpack_from("<I", data, 12)[0]
    rest = data[20 + size:]
    for animation in doc.get("animations", []):
        animation["name"] = names.get(animation.get("name"), animation.get("name"))
    chunk = json.dumps(doc, separators=(",", ":")).encode("utf-8")
    chunk += b" " * (-len(chunk) % 4)  # JSON chunks are padded with spaces to 4 bytes
    body = struct.pack("<I4s", len(chunk), JSON_CHUNK) + chunk + rest
    tmp = filepath + ".tmp"
    with open(tmp, "wb") as fh:
        fh.write(struct.pack("<4sII", GLB_MAGIC, 2, 12 + len(body)) + body)
    os.replace(tmp, filepath)
    return [a.get("name") for a in doc.get("animations", [])]
