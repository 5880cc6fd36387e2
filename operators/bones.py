"""Head and eye bones: a line's nods (the core's ``head`` track) and eye darts (``gaze``) as an action of its own
in an NLA strip on the character's armature, found, rewritten and removed with the line like its shape-key strips.

The strip blends COMBINE (quaternions multiply, Euler angles add) over whatever the animator's own tracks and
strips do to the bones: the speech adds a nod to the body animation below it instead of replacing it. The
animator's active action stays on top (REPLACE by default), so a warning says when it keys the same bones.
"""

from __future__ import annotations

import math

import bpy
import numpy as np

from .. import core
from . import blender_api as api
from . import character, edits, lines, rest

PROP_BONES = "speech_bones"        # on a bone action: the face that spoke the line
PROP_BONES_START = "speech_bones_start"
PROP_POSE = "speech_pose"          # on the armature: {"path|index": the user's value before our strips drove it}
POSE_TRACK = "Expressive Speech (your pose)"
# the head bone and the (left, right) eye bones, by name; the first found wins (after a "prefix:" the case is
# ignored: mixamorig1:Head). The armature's Head Bone / Eye Bones fields (props) override these.
HEAD_BONES = ("Head", "head", "DEF-head", "ORG-head", "mixamorig:Head", "J_Bip_C_Head", "CC_Base_Head",
              "Bip01 Head", "Bip001 Head", "head.x")
EYE_BONES = (("LeftEye", "RightEye"), ("mixamorig:LeftEye", "mixamorig:RightEye"), ("eye.L", "eye.R"),
             ("DEF-eye.L", "DEF-eye.R"), ("ORG-eye.L", "ORG-eye.R"), ("MCH-eye.L", "MCH-eye.R"),
             ("J_Adj_L_FaceEye", "J_Adj_R_FaceEye"), ("CC_Base_L_Eye", "CC_Base_R_Eye"), ("Eye_L", "Eye_R"),
             ("Eye.L", "Eye.R"), ("eye_L", "eye_R"), ("Eye_Left", "Eye_Right"), ("Bip01 LEye", "Bip01 REye"))
NONE = "-"  # in a Head Bone / Eye Bones field: no such bone is animated
_PATHS = {"QUATERNION": ("rotation_quaternion", 4), "AXIS_ANGLE": ("rotation_axis_angle", 4)}


def _plain(name: str) -> str:
    return name.rsplit(":", 1)[-1].lower()


def _find(arm: bpy.types.Object, names) -> str | None:
    bones = arm.data.bones  # (the pose's have the same names; an armature never evaluated has no pose yet)
    for name in names:
        if name in bones:
            return name
    loose = {}
    for b in bones:
        loose.setdefault(_plain(b.name), b.name)
    return next((loose[_plain(n)] for n in names if _plain(n) in loose), None)


def _fields(arm: bpy.types.Object) -> tuple[str, list[str]]:
    """The armature's Head Bone field and the names in its Eye Bones field, as typed ('' and [] when unset)."""
    return (getattr(arm, "speech_head_bone", "").strip(),
            [n.strip() for n in getattr(arm, "speech_eye_bones", "").split(",") if n.strip()])


def rig_bones(arm: bpy.types.Object) -> tuple[str | None, tuple[str, ...]]:
    """(head bone, eye bones) of an armature: its own fields when set, else by HEAD_BONES / EYE_BONES."""
    set_head, set_eyes = _fields(arm)
    head = None if set_head == NONE else (set_head if set_head in arm.data.bones else _find(arm, HEAD_BONES))
    if set_eyes == [NONE]:
        return head, ()
    eyes = tuple(set_eyes) if all(n in arm.data.bones for n in set_eyes) else ()  # a typo: not one eye alone
    if not eyes:
        for left, right in EYE_BONES:
            found = tuple(b for b in (_find(arm, (left,)), _find(arm, (right,))) if b)
            if len(found) == 2:
                eyes = found
                break
    return head, eyes


def missing_overrides(arm: bpy.types.Object) -> list[str]:
    """Warnings for the armature's Head Bone / Eye Bones fields naming bones it does not have (the names
    found by convention are used instead)."""
    set_head, set_eyes = _fields(arm)
    names = ([set_head] if set_head and set_head != NONE else []) + [n for n in set_eyes if n != NONE]
    missing = [n for n in names if n not in arm.data.bones]
    if not missing:
        return []
    listed = ", ".join(f"'{n}'" for n in missing)
    return [f"the armature '{arm.name}' has no bone {listed} (its Head Bone / Eye Bones field): "
            "the bones found by their usual names are used"]


def _axes(arm: bpy.types.Object, head: str | None):
    """The character's (left, up, back) in armature space: Z up and -Y forward (Blender, Rigify, glTF import),
    or Y up and +Z forward for a Y-up rig (an FBX kept in its own axes), told by the head bone's direction."""
    from mathutils import Vector

    if head is not None:
        d = arm.data.bones[head].vector
        if abs(d.y) > abs(d.z):
            return Vector((1, 0, 0)), Vector((0, 1, 0)), Vector((0, 0, -1))
    return Vector((1, 0, 0)), Vector((0, 0, 1)), Vector((0, 1, 0))


def _local_rotations(arm, bone: str, axes, pitch, yaw, roll) -> list:
    """The bone's pose rotations (its own rest space) for character-space pitch (down +), yaw (to its left +)
    and roll (the top to its left +), in degrees."""
    from mathutils import Matrix

    left, up, back = axes
    rest = arm.data.bones[bone].matrix_local.to_3x3().normalized()
    inv = rest.inverted()
    out = []
    for p, y, r in zip(pitch, yaw, roll):
        turn = (Matrix.Rotation(math.radians(y), 3, up) @ Matrix.Rotation(math.radians(p), 3, left)
                @ Matrix.Rotation(math.radians(r), 3, back))
        out.append((inv @ turn @ rest).to_quaternion())
    return out


def _bone_curves(arm, bone: str, frames, rotations) -> dict:
    """F-curves of one bone in its rotation mode (quaternion, axis-angle or its Euler order)."""
    mode = arm.pose.bones[bone].rotation_mode if arm.pose is not None else "QUATERNION"  # a new pose's default
    base = f'pose.bones["{bpy.utils.escape_identifier(bone)}"].'
    if mode == "QUATERNION":
        rows = [tuple(q if q.w >= 0 else -q) for q in rotations]
    elif mode == "AXIS_ANGLE":
        rows = []
        for q in rotations:
            axis, angle = q.to_axis_angle()
            rows.append((angle, *axis))
    else:
        rows, prev = [], None
        for q in rotations:
            e = q.to_euler(mode, prev) if prev is not None else q.to_euler(mode)
            rows.append(tuple(e))
            prev = e
    path, n = _PATHS.get(mode, ("rotation_euler", 3))
    values = np.asarray(rows, dtype=np.float64).reshape(len(frames), n)
    return {(base + path, i): (np.asarray(frames, dtype=np.float64), values[:, i]) for i in range(n)}


def gaze_on_keys(rig, keys: set[str]) -> bool:
    """Whether the rig preset maps gaze onto shape keys the character has (then its eye bones stay still)."""
    rows = [core.ABSTRACT_CHANNELS.index(c) for c in ("eyeLookUp", "eyeLookDown", "eyeLookLeft", "eyeLookRight")]
    matrix = np.asarray(rig.matrix)
    return any(k in keys for c, k in enumerate(rig.keys) if matrix[rows, c].any())


def bone_curves(arm: bpy.types.Object, tracks, eyes_on_keys: bool) -> tuple[dict, dict]:
    """{(data path, index): (frames, values)} for the head bone (``tracks.head``) and, unless the face shows
    gaze on shape keys, the eye bones (``tracks.gaze``); and {data path: bone} for the F-curve groups."""
    head, eyes = rig_bones(arm)
    axes = _axes(arm, head)
    curves, groups = {}, {}
    head_rows = np.asarray(getattr(tracks, "head", np.zeros((0, 4))))
    if head is not None and len(head_rows):
        f, p, y, r = head_rows.T
        part = _bone_curves(arm, head, f, _local_rotations(arm, head, axes, p, y, r))
        curves.update(part)
        groups.update({path: head for path, _i in part})
    gaze = np.asarray(getattr(tracks, "gaze", np.zeros((0, 3))))
    if eyes and len(gaze) and not eyes_on_keys:
        f, p, y = gaze.T
        for eye in eyes:
            part = _bone_curves(arm, eye, f, _local_rotations(arm, eye, axes, p, y, np.zeros_like(p)))
            curves.update(part)
            groups.update({path: eye for path, _i in part})
    return curves, groups


def bone_actions(line_ids=None) -> list[tuple[bpy.types.Object, bpy.types.NlaStrip, bpy.types.Action]]:
    """(armature, strip, action) of our bone strips (of these lines only, when given)."""
    out = []
    for obj in bpy.data.objects:
        anim = obj.animation_data if obj.type == "ARMATURE" else None
        if anim is None:
            continue
        for track in anim.nla_tracks:
            for strip in track.strips:
                a = strip.action
                if a is not None and a.get(PROP_BONES) is not None and a.get(api.OWNER_PROP) \
                        and (line_ids is None or a.get(lines.PROP_LINE) in line_ids):
                    out.append((obj, strip, a))
    return out


def bone_clips(face: bpy.types.Object, clips) -> tuple[bpy.types.Object | None, list]:
    """The face's armature and, of the (name, line action) clips, (name, the line's bone action on it) where the
    line turns bones: for the glTF export, (None, []) for a face without armature."""
    arm = character._armature_of(face)
    if arm is None:
        return None, []
    on_arm = {a.get(lines.PROP_LINE): a for o, _s, a in bone_actions() if o == arm}
    return arm, [(name, on_arm[a.get(lines.PROP_LINE)]) for name, a in clips if a.get(lines.PROP_LINE) in on_arm]


def remove(line_ids, keep=()) -> None:
    """Remove the bone strips (and actions, once unused) of these lines, except the actions in ``keep``; an
    armature left without our strips gets the user's pose back."""
    ids = {i for i in line_ids if i}
    keep = {a.name_full for a in keep}
    doomed = [(o, a) for o, _s, a in bone_actions(ids) if a.name_full not in keep] if ids else []
    for obj, action in doomed:
        api.remove_nla_strips(obj, lambda s, a=action: s.action == a)
    for _o, action in doomed:
        if action.users == 0 and action.name_full in bpy.data.actions:
            bpy.data.actions.remove(action)
    if not keep:
        left = {o.name_full for o, _s, _a in bone_actions()}
        for obj in {o.name_full: o for o, _a in doomed}.values():
            if obj.name_full not in left:
                _restore_pose(obj)


def _default(path: str, index: int) -> float:
    prop = bpy.types.PoseBone.bl_rna.properties[path.rsplit(".", 1)[-1]]
    return float(prop.default_array[index])


def _remember_pose(arm: bpy.types.Object, curves) -> None:
    """Before a line turns bones nothing animates: record the user's (unkeyed) pose of them and hold it in a
    constant strip, as rest.py does for shape-key sliders: NLA would evaluate them from the rest pose."""
    animated = api.animated_paths(arm)
    record = dict(arm.get(PROP_POSE, {}))
    new = {f"{p}|{i}": float(arm.path_resolve(p)[i]) if arm.pose is not None else _default(p, i)
           for p, i in curves if (p, i) not in animated and f"{p}|{i}" not in record}
    if not new:
        return
    record.update(new)
    arm[PROP_POSE] = record
    held = {(p, int(i)): (np.zeros(1), np.full(1, v)) for tag, v in record.items()
            for p, i in [tag.rsplit("|", 1)] if abs(v - _default(p, int(i))) > 1e-6}
    rest.drop_holds(arm)
    if not held:
        return
    action = api.write_action(arm, lines.fit(f"Speech pose {arm.name}"), held, interpolation="CONSTANT",
                              easing="AUTO").action
    action[rest.PROP_HOLD] = True
    action.use_fake_user = False
    strip = api.place_nla_strip(arm, action, 0.0, POSE_TRACK, POSE_TRACK)
    strip.extrapolation = "HOLD"  # the only strip of its track: held before and after


def _restore_pose(arm: bpy.types.Object) -> None:
    """The armature has no speech strips left: drop the pose hold and set the bones back as the user left them."""
    rest.drop_holds(arm)
    record = arm.get(PROP_POSE)
    if record is None:
        return
    for tag, value in record.to_dict().items():
        path, index = tag.rsplit("|", 1)
        try:
            arm.path_resolve(path)[int(index)] = value
        except (ValueError, IndexError):  # the bone was renamed or removed since
            pass
    del arm[PROP_POSE]


def sweep() -> None:
    """Drop the bone strips of lines no face plays any more (a line's strip or its face deleted by hand)."""
    placed = {s.action.get(lines.PROP_LINE) for key in bpy.data.shape_keys if key.animation_data is not None
              for t in key.animation_data.nla_tracks for s in t.strips if s.action is not None}
    remove({a.get(lines.PROP_LINE) for _o, _s, a in bone_actions()} - placed)
    left = {o.name_full for o, _s, _a in bone_actions()}
    for arm in [o for o in bpy.data.objects if o.type == "ARMATURE" and PROP_POSE in o and o.name_full not in left]:
        _restore_pose(arm)  # our strips were deleted by hand: the held pose goes back too


def _usable(arm) -> str | None:
    """Why the armature cannot take a strip now (None: it can)."""
    if arm.library is not None:
        return f"the armature '{arm.name}' is linked from a library"
    anim = arm.animation_data
    if anim is not None and anim.use_tweak_mode:
        return f"the NLA of the armature '{arm.name}' is in tweak mode"
    return None


def _masked(arm, curves) -> str | None:
    """A warning when the armature's active action (REPLACE) keys a bone the line turns."""
    anim = arm.animation_data
    action = anim.action if anim is not None else None
    if action is None or anim.action_blend_type != "REPLACE" or anim.action_influence <= 0:
        return None
    paths = {p for p, _i in curves}
    if any(fc.data_path in paths for bag in api._all_fcurve_collections(action) for fc in bag):
        return (f"the active action '{action.name}' of '{arm.name}' keys the head or eye bones and hides the "
                "speech's nods there: push it down to the NLA, or set its blending to Combine")
    return None


def write_line(face: bpy.types.Object, action: bpy.types.Action, performance, keys: set[str]) -> list[str]:
    """Write (or rewrite) the head and eye bone strip of the line ``action`` (the face's line action) from the
    performance's tracks; removes it when the line turns no bone. ``keys``: every shape key of the character.
    Returns warnings."""
    line_id = action.get(lines.PROP_LINE, "")
    arm = character._armature_of(face)
    old = bone_actions({line_id}) if line_id else []
    played = _face_strip(face, action)
    if arm is None or played is None:  # no armature, or the line's strip was deleted by hand
        remove({line_id})
        return []
    why = _usable(arm)
    if why:
        return [f"head and eye bones not animated: {why}"] if old or rig_bones(arm) != (None, ()) else []
    curves, groups = bone_curves(arm, performance.tracks, gaze_on_keys(performance.rig, keys))
    warnings = missing_overrides(arm)
    if not curves:
        remove({line_id})
        return warnings
    if any(edits.is_edited(a) for _o, _s, a in old):
        return warnings + [f"the bone keys of '{action.name}' were edited by hand: kept"]
    start = float(action[lines.PROP_START])
    # named after the face and the line (one armature can carry several faces' lines at one frame)
    name = lines.fit(f"Speech {face.name} bones {played.name[len(lines.STRIP_PREFIX):]}")
    mine = next((a for o, _s, a in old if o == arm), None)
    remove({line_id}, keep=[mine] if mine is not None else ())
    _remember_pose(arm, curves)
    if mine is not None and mine.name != name:
        mine.name = name
    result = api.write_action(arm, mine.name if mine is not None else name, curves, groups=groups)
    bones = result.action
    bones[api.OWNER_PROP] = True
    bones[PROP_BONES] = face.name
    bones[lines.PROP_LINE] = line_id
    bones[lines.PROP_TEXT] = action.get(lines.PROP_TEXT, "")
    bones[PROP_BONES_START] = start
    bones.use_fake_user = False
    edits.stamp(bones)
    placed = next((s for o, s, a in bone_actions({line_id}) if a == bones), None)
    if placed is None:
        api.place_nla_strip(arm, bones, start, lines.TRACK_NAME, bones.name)
    else:
        lo, hi = bones.frame_range
        placed.action_frame_start, placed.action_frame_end = lo, hi
        placed.name = bones.name
    warning = _masked(arm, curves)
    return warnings + ([warning] if warning else [])


def _face_strip(face, action):
    """The face's NLA strip playing the line (None: not played)."""
    key = face.data.shape_keys
    anim = key.animation_data if key is not None else None
    for track in anim.nla_tracks if anim is not None else ():
        for strip in track.strips:
            if strip.action == action:
                return strip
    return None


def character_keys(face: bpy.types.Object, line_id: str = "") -> set[str]:
    """Every shape-key name of the face and of the meshes its line drives."""
    names = set(lines.shape_key_names(face))
    for key, _a in character.line_actions(line_id):
        names |= {kb.name for kb in key.key_blocks[1:]}
    return names


__all__ = ["EYE_BONES", "HEAD_BONES", "bone_actions", "bone_clips", "bone_curves", "remove", "rig_bones", "sweep",
           "write_line"]
