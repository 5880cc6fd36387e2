"""Multi-mesh characters: one line drives every mesh of the character that carries its shape keys.

A character's face is often several meshes sharing shape-key names (Ready Player Me: head, teeth,
eyes). The face Speak runs on holds the line (its action keeps the timings for live re-animation, the
sound strip and markers); each other mesh gets a *follower* action of its own (every Key datablock has
its own NLA) written from the same tracks, filtered to the keys it has. All actions of a line share
``speech_line``, so Clear, Bake, re-Speak and live re-animation find every mesh of the line.
"""

from __future__ import annotations

import bpy

from . import blender_api as api
from . import edits, lines, owner, rest

PROP_LINE = lines.PROP_LINE        # the same id on every action of one spoken line
PROP_FOLLOWS = "speech_follows"    # on a follower: the name of the mesh that spoke the line


new_line_id = lines.new_line_id


def _keys_of(obj) -> set[str]:
    key = getattr(getattr(obj, "data", None), "shape_keys", None)
    return {kb.name for kb in key.key_blocks[1:]} if key else set()


def _armature_of(obj):
    """The armature a mesh belongs to: its parent chain's first armature, else its Armature modifier's."""
    p = obj.parent
    while p is not None:
        if p.type == "ARMATURE":
            return p
        p = p.parent
    for mod in getattr(obj, "modifiers", ()):
        if mod.type == "ARMATURE" and mod.object is not None:
            return mod.object
    return None


def character_meshes(obj, selected=None, scene=None) -> list:
    """The other meshes with shape keys that belong to ``obj``'s character: the selected ones when ``obj`` is
    selected with others, else the meshes under the same armature (parent or modifier). (An active face
    that is not itself selected does not take the selection along.)"""
    selected = list(selected or ())
    others = [o for o in selected if o is not obj and o.type == "MESH" and _keys_of(o)] if obj in selected else []
    if others:
        return others
    rig = _armature_of(obj)
    if rig is None:
        return []
    pool = scene.objects if scene is not None else bpy.data.objects
    return [o for o in pool if o is not obj and o.type == "MESH" and _keys_of(o) and _armature_of(o) == rig]


def actions_of_lines(line_ids) -> dict:
    """{line id: [(Key, action) of every action of that line placed in some shape-key NLA]}, in one pass."""
    wanted = {i for i in line_ids if i}
    out: dict = {}
    if not wanted:
        return out
    for key in bpy.data.shape_keys:
        anim = key.animation_data
        if anim is None:
            continue
        seen = set()
        for track in anim.nla_tracks:
            for strip in track.strips:
                a = strip.action
                line_id = a.get(PROP_LINE) if a is not None else None
                if isinstance(line_id, str) and line_id in wanted and a.name_full not in seen:
                    seen.add(a.name_full)
                    out.setdefault(line_id, []).append((key, a))
    return out


def line_actions(line_id: str):
    """(Key, action) of every action of a line placed in some shape-key NLA."""
    return actions_of_lines({line_id}).get(line_id, [])


def follower_clips(face, clips) -> list:
    """For the glTF export: the character's other meshes that follow ``face``'s lines, each as (mesh, [(clip
    name, its follower action of that line)]), for the (clip name, line action) ``clips``."""
    by_mesh: dict = {}
    placed = actions_of_lines(action.get(PROP_LINE, "") for _name, action in clips)
    for name, action in clips:
        for key, follower in placed.get(action.get(PROP_LINE, ""), ()):
            if follower == action or follower.get(PROP_FOLLOWS) != face.name:
                continue
            mesh = bpy.data.objects.get(follower.get(lines.PROP_OBJECT, ""))
            if mesh is not None and mesh.type == "MESH" and mesh.data.shape_keys == key:
                by_mesh.setdefault(mesh, []).append((name, follower))
    return list(by_mesh.items())


def remove_followers(line_ids, keep=()) -> None:
    """Remove the follower actions (and their strips) of these lines, except the actions in ``keep``."""
    keep = {a.name_full for a in keep}
    for line_id in {i for i in line_ids if i}:
        for key, action in line_actions(line_id):
            if action.name_full in keep or not action.get(PROP_FOLLOWS):
                continue
            api.remove_nla_strips(key, lambda s, a=action: s.action == a, remove_actions=False)
            if action.users == 0:
                bpy.data.actions.remove(action)


def linked_meshes(scene, obj) -> list:
    """The other meshes of the scene holding actions of ``obj``'s lines."""
    ids = {a.get(PROP_LINE) for a in lines.our_actions(obj)} - {None, ""}
    if not ids:
        return []
    out = []
    for o in scene.objects:
        if o is obj or o.type != "MESH" or getattr(o.data, "shape_keys", None) is None:
            continue
        if any(a.get(PROP_LINE) in ids for a in lines.our_actions(o)):
            out.append(o)
    return out


def check_followers(meshes, channels) -> list:
    """The meshes that get a follower action (they carry some of the tracks' keys); TargetError on tweak mode."""
    out = []
    for m in meshes:
        if not set(channels) & _keys_of(m):
            continue
        anim = m.data.shape_keys.animation_data
        if anim is not None and anim.use_tweak_mode:
            raise lines.TargetError(f"the NLA of '{m.name}' is in tweak mode: leave tweak mode (Tab in the NLA "
                                    "editor) before speaking; nothing was written")
        out.append(m)
    return out


def write_followers(scene, leader, action, channels, meshes, strip_name: str, start: float, label: str) -> list:
    """Write one follower action per mesh from ``channels`` (the leader's tracks), each in its mesh's NLA
    at ``start``; a line of that mesh already starting there is replaced. Returns the driven meshes."""
    at = f"{int(round(start))}"
    line_id = action[PROP_LINE]
    driven = []
    for m in meshes:
        key = m.data.shape_keys
        names = _keys_of(m)
        sub = {k: v for k, v in channels.items() if k in names}
        if not sub:
            continue
        replaced = [a for a in lines.our_actions(m) if abs(float(a.get(lines.PROP_START, -1e9)) - start) < 0.5
                    and a.get(PROP_LINE) != line_id]
        for old in replaced:
            if not old.get(PROP_FOLLOWS):  # a line the mesh spoke itself: drop its sound, markers, followers
                lines.forget_line(scene, old)
                remove_followers([old.get(PROP_LINE)])
            api.remove_nla_strips(key, lambda s, a=old: s.action == a, remove_actions=False)
        rest.remember(key, list(sub))
        result = api.write_shape_key_action(key, lines.fit(f"Speech {m.name} {at}: {label}"), sub)
        follower = result.action
        follower[api.OWNER_PROP] = True
        for prop in (lines.PROP_TEXT, lines.PROP_START, PROP_LINE):
            follower[prop] = action[prop]
        follower[lines.PROP_OBJECT] = m.name
        follower[PROP_FOLLOWS] = leader.name
        follower[lines.PROP_MARKERS] = []
        follower[owner.PROP_FACE] = key[owner.PROP_FACE]
        follower.use_fake_user = False
        edits.stamp(follower)
        api.place_nla_strip(key, follower, start, lines.TRACK_NAME, strip_name)
        for old in replaced:
            if old != follower and old.users == 0:
                bpy.data.actions.remove(old)
        driven.append(m)
    return driven


def rewrite_followers(action, channels) -> int:
    """Live re-animation: rewrite the follower actions of ``action``'s line from new ``channels``."""
    total = 0
    for key, follower in line_actions(action.get(PROP_LINE, "")):
        if follower == action or not follower.get(PROP_FOLLOWS) or edits.is_edited(follower):
            continue
        names = {kb.name for kb in key.key_blocks[1:]}
        props = {k: follower[k] for k in follower.keys()}
        result = api.write_shape_key_action(key, follower.name, {k: v for k, v in channels.items() if k in names})
        for k, v in props.items():
            result.action[k] = v
        edits.stamp(result.action)
        for track in key.animation_data.nla_tracks:
            for strip in track.strips:
                if strip.action == result.action:
                    lo, hi = result.action.frame_range
                    strip.action_frame_start, strip.action_frame_end = lo, hi
        total += result.key_count
    return total
