"""Which face owns which line: an id on the face's shape-key datablock, stamped on every line action.

A copy of a face (Shift+D, ``obj.copy()`` + ``data.copy()``, the A/B twin) copies the Key with its id and
its NLA strips point at the original's actions. Its Key has another name, though, so ``claim`` tells the
copy apart, gives it an id of its own and makes the lines it plays its own private copies: the sound strip,
markers and WAV stay the original's. Every write path claims the face first; queries only read the stamps.
"""

from __future__ import annotations

from collections.abc import Callable

import bpy

from . import blender_api as api

PROP_FACE = "speech_face"          # on the Key and on each of its line actions: the face id
PROP_FACE_KEY = "speech_face_key"  # on the Key: its name when stamped (a copy's Key has another)
PROP_START = "speech_start"        # (lines.PROP_START) what makes an action one of our lines


def _new_id() -> str:
    import uuid

    return uuid.uuid4().hex


def _stamped(key: bpy.types.Key) -> bool:
    return key.get(PROP_FACE) is not None and key.get(PROP_FACE_KEY) == key.name


def face_id(key: bpy.types.Key | None) -> str | None:
    """The face id of a claimed Key; None for a Key never claimed or a copy not yet claimed."""
    return key.get(PROP_FACE) if key is not None and _stamped(key) else None


def owns(key: bpy.types.Key | None, action: bpy.types.Action) -> bool:
    """Whether ``action`` is a line of this Key's face (an unstamped line of an unclaimed Key counts)."""
    owner = action.get(PROP_FACE)
    fid = face_id(key)
    if fid is None:
        return owner is None and key is not None and key.get(PROP_FACE) is None
    return owner == fid


def _placed(key: bpy.types.Key) -> list[tuple[bpy.types.NlaStrip, bpy.types.Action]]:
    anim = key.animation_data
    if anim is None:
        return []
    return [(s, s.action) for t in anim.nla_tracks for s in t.strips
            if s.action is not None and s.action.get(api.OWNER_PROP) and PROP_START in s.action]


def _users_elsewhere(action: bpy.types.Action, key: bpy.types.Key) -> bool:
    for other in bpy.data.shape_keys:
        if other != key and any(a == action for _s, a in _placed(other)):
            return True
    return False


def _live_owner(fid: str | None, key: bpy.types.Key) -> bool:
    """Whether another Key in the file is the face ``fid`` (the line is that face's, not a leftover)."""
    return fid is not None and any(k != key and k.get(PROP_FACE) == fid and _stamped(k) for k in bpy.data.shape_keys)


def claim(obj: bpy.types.Object, detach: Callable[[bpy.types.Action, dict], None],
          rename: Callable[[bpy.types.Action], str]) -> list[bpy.types.Action]:
    """Stamp ``obj``'s Key as a face of its own and make every line its NLA plays its own; ``detach`` drops
    the original face's sound, markers and line id from a line taken over, ``rename`` names a private copy.
    Returns the line actions copied for it (a duplicate's). Call before writing anything for ``obj``."""
    key = getattr(obj.data, "shape_keys", None)
    if key is None or key.library is not None:
        return []
    fid = key.get(PROP_FACE)
    if fid is None or (key.get(PROP_FACE_KEY) != key.name and _live_owner(fid, key)):
        fid = _new_id()  # never claimed, or a copy of a claimed face
        key[PROP_FACE] = fid
    key[PROP_FACE_KEY] = key.name
    copied = []
    new_lines: dict[str, str] = {}
    for _strip, action in _placed(key):
        if action.get(PROP_FACE) == fid:
            continue
        foreign = _live_owner(action.get(PROP_FACE), key)
        if _users_elsewhere(action, key) or action.library is not None:
            new = action.copy()
            new.name = rename(action)
            new.use_fake_user = False
            for s, a in _placed(key):
                if a == action:
                    api.retarget_strip(s, new)
            action = new
            copied.append(action)
        if foreign:  # the original face's line: its sound, markers and WAV stay with it
            detach(action, new_lines)
        action[PROP_FACE] = fid
    anim = key.animation_data
    active = anim.action if anim is not None else None
    # a character's bake holds one slot per mesh and is shared by design (one glTF clip); in tweak mode the
    # active action cannot be reassigned (Bake then refuses with its own message)
    shared_by_design = len(getattr(active, "slots", ())) > 1 if active is not None else False
    if (active is not None and active.get(api.OWNER_PROP) and active.users - active.use_fake_user > 1
            and not shared_by_design and not anim.use_tweak_mode):
        new = active.copy()  # a bake the copy shares: a re-bake of one face must not change the other
        new.name = rename(active)
        new.use_fake_user = False
        api.assign_active_action(anim, new)
        copied.append(new)
    return copied
