"""A face's bake (one action flattening its lines, made active, its line strips muted) and undoing it when a new
line is spoken: the bake would mask the new line (REPLACE) and unmuting the strips would play the old ones twice.
"""

from __future__ import annotations

import bpy

from . import blender_api as api
from . import edits

BAKED_PROP = "speech_baked"  # on a baked action: the face's name at bake time


def baked_action(key: bpy.types.Key | None) -> bpy.types.Action | None:
    """The Key's active action when it is our bake."""
    anim = key.animation_data if key is not None else None
    action = anim.action if anim is not None else None
    return action if action is not None and action.get(BAKED_PROP) else None


def keep_if_edited(action: bpy.types.Action) -> bool:
    """A bake the animator edited by hand becomes their own action (no longer ours, fake user): True then.
    Not ours means the next bake writes an action of its own instead of overwriting this one."""
    if not edits.is_edited(action):
        return False
    for prop in (BAKED_PROP, api.OWNER_PROP):
        if prop in action:
            del action[prop]
    action.use_fake_user = True
    return True


def unbake(key: bpy.types.Key, lines: list[bpy.types.Action]) -> str | None:
    """Drop the bake so the lines play again (unmuted); a hand-edited bake is kept (fake user), never deleted.
    Returns a warning for the user, or None when there was no bake."""
    action = baked_action(key)
    if action is None:
        return None
    anim = key.animation_data
    anim.action = None
    ours = {a.name_full for a in lines}
    for track in anim.nla_tracks:
        for strip in track.strips:
            if strip.action is not None and strip.action.name_full in ours:
                strip.mute = False
    if keep_if_edited(action):
        return (f"the bake '{action.name}' was edited by hand: kept (unassigned, fake user); the lines play "
                "from their strips again; Bake again for export")
    name = action.name
    if action.users == 0:
        bpy.data.actions.remove(action)
    return f"the bake '{name}' was dropped (a new line was spoken); Bake again for export"
