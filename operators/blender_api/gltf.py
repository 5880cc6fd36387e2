"""glTF export of spoken lines through Blender's own exporter: one animation per line, with the face's shape-key
weights and, for a face under an armature, the line's head and eye bone rotations."""

from __future__ import annotations

import json
import os
import struct

import bpy

from .actions import action_slot

GLB_MAGIC, JSON_CHUNK = b"glTF", b"JSON"
TRACK_PREFIX = "glTF "
POSE_PROPS = ("location", "rotation_quaternion", "rotation_euler", "rotation_axis_angle", "scale")


class _SetAside:
    """One ID's animation data during the export: its active action, strip mutes and solo tracks set aside, a
    track per clip added; ``restore`` puts it all back (and drops animation data made only for the export)."""

    def __init__(self, owner: bpy.types.ID, id_type: str):
        self.owner, self.id_type = owner, id_type
        self.made = owner.animation_data is None
        self.anim = anim = owner.animation_data or owner.animation_data_create()
        self.action = anim.action
        self.slot = getattr(anim, "action_slot", None) if self.action is not None else None
        self.muted = [(s, s.mute) for t in anim.nla_tracks for s in t.strips]
        self.solo = [(t, t.is_solo) for t in anim.nla_tracks]
        self.tracks = []

    def clear(self) -> None:
        self.anim.action = None
        for strip, _ in self.muted:
            strip.mute = True
        for track, _ in self.solo:
            track.is_solo = False

    def play(self, track_name: str, name: str, action: bpy.types.Action) -> str:
        """Add a track playing ``action`` alone; the track's name."""
        track = self.anim.nla_tracks.new()
        track.name = track_name
        self.tracks.append(track)
        lo, hi = action.frame_range
        strip = track.strips.new(name, int(lo), action)
        strip.action_frame_start, strip.action_frame_end = lo, hi
        slot = action_slot(action, self.id_type)
        if slot is not None and strip.action_slot != slot:
            strip.action_slot = slot
        return track.name

    def restore(self) -> None:
        anim = self.anim
        for track in self.tracks:
            anim.nla_tracks.remove(track)
        for strip, was in self.muted:
            strip.mute = was
        for track in [t for t, was in self.solo if was]:  # (unsetting any track's solo clears the owner's)
            track.is_solo = True
        anim.action = self.action
        if self.slot is not None and getattr(anim, "action_slot", None) != self.slot:
            anim.action_slot = self.slot
        if self.made:
            self.owner.animation_data_clear()


def export_shape_key_clips(obj: bpy.types.Object, clips: list[tuple[str, bpy.types.Action]], filepath: str,
                           armature: bpy.types.Object | None = None,
                           bone_clips: list[tuple[str, bpy.types.Action]] = (),
                           followers: list[tuple[bpy.types.Object, list[tuple[str, bpy.types.Action]]]] = ()
                           ) -> list[str]:
    """Write ``obj`` and one animation per clip (named as given) to the GLB ``filepath``; the animation names.
    With ``armature`` (the face's) it is written too, and each (name, bone action) of ``bone_clips`` goes into
    the animation of the clip of that name, beside the face's weights; so do the weights of each (mesh, [(name,
    action)]) of ``followers``, the character's other meshes (teeth, eyes) with the line's actions on them.

    The exporter (`ACTIONS` mode) exports an NLA track holding one unmuted strip as one animation: each clip
    gets such a track (and its bone action a track of the same name on the armature, merged with it by track
    name); every other strip is muted and the active actions set aside for the export, then all is put back
    and the animations are renamed in the GLB."""
    if armature is not None and armature.animation_data is not None and armature.animation_data.use_tweak_mode:
        raise RuntimeError(f"the NLA of the armature '{armature.name}' is in tweak mode: leave it to export")
    held = [_SetAside(obj.data.shape_keys, "KEY")] + ([_SetAside(armature, "OBJECT")] if armature is not None else [])
    others = [(_SetAside(mesh.data.shape_keys, "KEY"), mesh, mesh_clips) for mesh, mesh_clips in followers]
    held += [h for h, _m, _c in others]
    by_track = armature is not None or bool(others)  # one animation per track name across objects
    # the exporter sets every bone to its rest pose before each action: the user's unkeyed pose comes back after
    bones = armature.pose.bones if armature is not None and armature.pose is not None else ()
    pose = [(b, {p: tuple(getattr(b, p)) for p in POSE_PROPS}) for b in bones]
    selection = [(o, o.select_get()) for o in bpy.context.view_layer.objects]
    active = bpy.context.view_layer.objects.active
    names = {}
    options = {}
    if by_track:  # one animation per track name (face, armature, other meshes), not per action
        options = {"export_merge_animation": "NLA_TRACK", "export_anim_single_armature": False}
    try:
        for h in held:
            h.clear()
        tracks = {}
        for i, (name, action) in enumerate(clips):
            if not by_track:  # merged by action: the animation is named after it
                held[0].play(TRACK_PREFIX + name, name, action)
                names[action.name] = name
            else:  # merged by track name (numbered: a line id may not fit in a track's name)
                tracks[name] = held[0].play(f"{TRACK_PREFIX}{i}", name, action)
                names[tracks[name]] = name
        for name, action in bone_clips if armature is not None else ():
            held[1].play(tracks[name], name, action)
        for h, _mesh, mesh_clips in others:
            for name, action in mesh_clips:
                if name in tracks:
                    h.play(tracks[name], name, action)
        exported = {obj, armature, *(mesh for _h, mesh, _c in others)}
        for o, _ in selection:
            o.select_set(o in exported)
        bpy.context.view_layer.objects.active = obj
        bpy.ops.export_scene.gltf(filepath=filepath, export_format="GLB", use_selection=True,
                                  export_animations=True, export_animation_mode="ACTIONS",
                                  export_morph_animation=True, export_force_sampling=True,
                                  export_anim_slide_to_zero=True, export_def_bones=False, **options)
    finally:
        for h in reversed(held):
            h.restore()
        for bone, values in pose:
            for prop, value in values.items():
                setattr(bone, prop, value)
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
