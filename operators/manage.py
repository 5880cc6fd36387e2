"""`speech.clear` and `speech.bake`: remove this add-on's lines from a face, or flatten them for export."""

import bpy

from .target import FaceOperator, TargetError


def clear_lines(scene: bpy.types.Scene, obj: bpy.types.Object, linked: bool = True,
                kept: list[str] | None = None) -> int:
    """Remove our strips, actions, sound strips and markers for ``obj`` — and, with ``linked``, for the other
    meshes of its lines (a character's teeth, eyes); nothing else. Returns the lines removed from ``obj``.
    A bake edited by hand is kept as the animator's own action (fake user); ``kept`` gets its name."""
    from . import bones, character, rest, speaking

    speaking.claim(obj)  # a duplicate's lines become its own first: Clear on a copy never touches the original
    others = character.linked_meshes(scene, obj) if linked else []
    line_ids = {a.get(character.PROP_LINE) for o in [obj, *others] for a in speaking.our_actions(o)}
    n = _clear_one(scene, obj, kept)
    for other in others:
        _clear_one(scene, other, kept)
    bones.remove(line_ids)
    bones.sweep()
    rest.restore_end(scene, _last_line_end(scene))
    return n


def _last_line_end(scene: bpy.types.Scene) -> float | None:
    """The end frame of the last line still spoken in the scene (None: no line left)."""
    from . import speaking

    ends = []
    for o in scene.objects:
        key = getattr(o.data, "shape_keys", None) if o.type == "MESH" else None
        if key is None or key.animation_data is None:
            continue
        ours = {a.name_full for a in speaking.our_actions(o)}
        ends += [s.frame_end for t in key.animation_data.nla_tracks for s in t.strips
                 if s.action is not None and s.action.name_full in ours]
    return max(ends) if ends else None


def _clear_one(scene: bpy.types.Scene, obj: bpy.types.Object, kept: list[str] | None = None) -> int:
    from . import blender_api as api, rest, speaking
    from .baked import BAKED_PROP, keep_if_edited

    def drop_bake(action: bpy.types.Action) -> None:
        if keep_if_edited(action):
            if kept is not None and action.name not in kept:
                kept.append(action.name)
        elif action.users == 0:
            bpy.data.actions.remove(action)

    key = obj.data.shape_keys
    actions = speaking.our_actions(obj)
    for action in actions:
        speaking.forget_line(scene, action)
    ours = {a.name_full for a in actions}
    if key is not None:
        api.remove_nla_strips(key, lambda s: s.action is not None and s.action.name_full in ours)
        baked = key.animation_data.action if key.animation_data else None
        if baked is not None and baked.get(BAKED_PROP):  # recorded under the face's name, which may have changed
            key.animation_data.action = None
            drop_bake(baked)
    for action in actions:
        if action.users == 0:
            bpy.data.actions.remove(action)
    for action in [a for a in bpy.data.actions if a.get(BAKED_PROP) == obj.name and a.users == 0]:
        drop_bake(action)
    if not speaking.our_actions(obj):
        rest.restore(key)
    return len(actions)


def bake_lines(scene: bpy.types.Scene, obj: bpy.types.Object, into: bpy.types.Action | None = None
               ) -> bpy.types.Action:
    """Flatten the face's evaluated shape-key animation into one action, made active; our strips are muted.

    ``into``: the character's baked action (its head's), which gets this mesh as a slot of its own, so that a
    glTF export gives one animation for the whole character (Blender with slotted actions, 4.4+)."""
    from . import blender_api as api, edits, speaking
    from .baked import BAKED_PROP

    speaking.check_target(obj)
    speaking.claim(obj)
    key = obj.data.shape_keys
    if key is None or key.animation_data is None or not speaking.our_actions(obj):
        raise TargetError(f"'{obj.name}' has no spoken lines to bake")
    anim = key.animation_data
    if anim.use_tweak_mode:  # the active action is then the tweaked strip's: pushing it down is not the fix
        raise TargetError(f"the NLA of '{obj.name}' is in tweak mode: leave tweak mode (Tab in the NLA "
                                   "editor) before baking")
    if anim.action is not None and not anim.action.get(BAKED_PROP):
        raise TargetError(
            f"'{obj.name}' shape keys already have an active action ('{anim.action.name}'); push it down to "
            "the NLA first so that baking does not replace it")
    previous = anim.action
    if previous is not None:  # re-bake: evaluate without the old bake
        anim.action = None
    ours = {a.name_full for a in speaking.our_actions(obj)}
    for track in anim.nla_tracks:
        for strip in track.strips:
            if strip.action is not None and strip.action.name_full in ours:
                strip.mute = False
    slot = None
    if into is not None and api.has_slotted_actions():
        action, slot = into, api.bake_nla_into_slot(key, into, scene)
    else:
        action = api.bake_nla_to_action(key, speaking.fit(f"Speech {obj.name} (baked)"), scene)
        action[BAKED_PROP] = obj.name
        action[api.OWNER_PROP] = True
    edits.stamp(action)  # a hand-edited bake is kept when a new line drops the bake
    for track in anim.nla_tracks:
        for strip in track.strips:
            if strip.action is not None and strip.action.name_full in ours:
                strip.mute = True
    anim.action = action
    slot = slot or api.action_slot(action)
    if slot is not None and hasattr(anim, "action_slot"):
        anim.action_slot = slot
    if previous is not None and previous != action and previous.users == 0:
        bpy.data.actions.remove(previous)
    return action


class SPEECH_OT_clear(FaceOperator, bpy.types.Operator):
    """Remove this add-on's speech strips, actions, sound strips and markers from the active face"""

    bl_idname = "speech.clear"
    bl_label = "Clear Speech"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        obj = context.active_object
        kept: list[str] = []
        n = clear_lines(context.scene, obj, kept=kept)
        self.report({"INFO"}, f"Removed {n} spoken line{'s' * (n != 1)} from '{obj.name}'")
        if kept:
            self.report({"WARNING"}, f"kept the bake{'s' * (len(kept) > 1)} {', '.join(repr(k) for k in kept)}: "
                                     "edited by hand, now your own action (unassigned, fake user)")
        return {"FINISHED"}


class SPEECH_OT_bake(FaceOperator, bpy.types.Operator):
    """Flatten the face's speech strips into one action (for FBX/glTF exporters); the strips are muted"""

    bl_idname = "speech.bake"
    bl_label = "Bake Speech"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        from . import blender_api as api
        from . import bones, character, speaking

        obj = context.active_object
        try:
            action = bake_lines(context.scene, obj)
        except (TargetError, ValueError, RuntimeError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        others = []
        for other in character.linked_meshes(context.scene, obj):  # the character's teeth, eyes …
            try:
                others.append(bake_lines(context.scene, other, into=action))  # one action: one glTF clip
            except (TargetError, ValueError, RuntimeError) as exc:
                self.report({"WARNING"}, f"not baked: {exc}")
        curves = api.action_fcurves(action)
        ids = {a.get(character.PROP_LINE) for a in speaking.our_actions(obj)}
        rigs = sorted({o.name for o, _s, _a in bones.bone_actions(ids)})
        self.report({"INFO"}, f"Baked '{obj.name}' speech into '{action.name}' "
                              f"({len(curves) if curves is not None else 0} shape keys)"
                              + (f" and {len(others)} more mesh{'es' * (len(others) != 1)} of the character"
                                 if others else "")
                              # the armature's own active action is the animator's: the bones stay in their strips
                              + (f"; the head and eye bones keep playing from their NLA strips on "
                                 f"'{', '.join(rigs)}'" if rigs else ""))
        return {"FINISHED"}


classes = (SPEECH_OT_clear, SPEECH_OT_bake)
