"""Fast actions (keyframe_points.add + foreach_set) for shape keys and bones, on 4.x F-curves and 5.x slotted
channelbags."""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import bpy
import numpy as np

from .versions import GROUP_NAME, OWNER_PROP, _enum_value, _shape_data_path, _shape_name_from_path, has_slotted_actions


class WriteResult(NamedTuple):
    """What `write_shape_key_action` wrote: the action, the shape keys it keyed, those missing on the Key."""

    action: bpy.types.Action
    written: tuple[str, ...]
    missing: tuple[str, ...]
    key_count: int


# --- actions --------------------------------------------------------------------------------------


def _id_slot(action: bpy.types.Action, owner: bpy.types.ID) -> bpy.types.ActionSlot:
    for slot in action.slots:
        if slot.target_id_type == owner.id_type:
            return slot
    return action.slots.new(id_type=owner.id_type, name=owner.name)


def _reset_action(action: bpy.types.Action, owner: bpy.types.ID):
    """Empty the action and return the F-curve collection and group to write into (for ``owner``'s ID type)."""
    if has_slotted_actions():
        slot = _id_slot(action, owner)
        for layer in list(action.layers):
            action.layers.remove(layer)
        bag = action.layers.new("Layer").strips.new(type="KEYFRAME").channelbag(slot, ensure=True)
        return bag.fcurves, bag.groups.new(GROUP_NAME), slot
    action.fcurves.clear()
    for group in list(action.groups):
        action.groups.remove(group)
    action.id_root = owner.id_type
    return action.fcurves, action.groups.new(GROUP_NAME), None


def action_fcurves(action: bpy.types.Action, id_type: str = "KEY"):
    """The action's F-curves for an ID type (a Key by default): its slot's channelbag on 4.4+, `action.fcurves`
    before (None if none)."""
    if not has_slotted_actions():
        return action.fcurves
    from bpy_extras.anim_utils import action_get_channelbag_for_slot

    for slot in action.slots:
        if slot.target_id_type in {id_type, "UNSPECIFIED"}:
            bag = action_get_channelbag_for_slot(action, slot)
            if bag is not None:
                return bag.fcurves
    return None


def action_slot(action: bpy.types.Action, id_type: str = "KEY") -> bpy.types.ActionSlot | None:
    """The action's slot for an ID type, a shape-key datablock by default (None on Blender without slots)."""
    if not has_slotted_actions():
        return None
    for slot in action.slots:
        if slot.target_id_type == id_type:
            return slot
    return None


def _bulk(interpolation: str, easing: str, handle_type: str) -> list[tuple[str, np.int32]]:
    # keyframe_points.add() always gives BEZIER / AUTO easing / AUTO_CLAMPED handles (it ignores the user
    # preferences), so only differing properties are bulk-set: each foreach_set costs ~30 ns per key.
    return [
        (prop, np.int32(_enum_value(bpy.types.Keyframe, prop, wanted)))
        for prop, wanted, default in (
            ("interpolation", interpolation, "BEZIER"),
            ("easing", easing, "AUTO"),
            ("handle_left_type", handle_type, "AUTO_CLAMPED"),
            ("handle_right_type", handle_type, "AUTO_CLAMPED"),
        )
        if wanted != default
    ]


def _prepared(name: str, frames, values) -> np.ndarray | None:
    """A channel's keys as interleaved, frame-sorted ``co`` (None when it has none); ValueError when malformed."""
    frames = np.asarray(frames, dtype=np.float64).ravel()
    values = np.asarray(values, dtype=np.float64).ravel()
    if frames.shape != values.shape:
        raise ValueError(f"{name!r}: {frames.size} frames but {values.size} values")
    if not (np.isfinite(frames).all() and np.isfinite(values).all()):
        raise ValueError(f"{name!r}: frames and values must be finite")
    if frames.size == 0:
        return None
    if np.any(np.diff(frames) < 0):
        order = np.argsort(frames, kind="stable")
        frames, values = frames[order], values[order]
    return _interleave(frames, values)


def _write_into(owner: bpy.types.ID, name: str, prepared, bulk) -> tuple[bpy.types.Action, int]:
    """Our action ``name`` (made anew when absent or not ours), emptied and written for ``owner``'s ID type."""
    action = bpy.data.actions.get(name)
    if action is None or not action.get(OWNER_PROP) or action.library is not None:
        action = bpy.data.actions.new(name)
        action[OWNER_PROP] = True
    fcurves, group, _slot = _reset_action(action, owner)
    total, lo, hi = _write_curves(fcurves, group, prepared, bulk)
    # A manual range starting at the utterance origin (frame 0, or earlier keys) keeps local frame 0 at the
    # strip's start frame even when the first key comes later; NLA needs a non-empty range.
    action.use_frame_range = True
    action.frame_start = lo
    action.frame_end = max(hi, lo + 1.0)
    return action, total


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
    prepared: list[tuple[str, int, np.ndarray]] = []
    missing: list[str] = []
    for shape, (frames, values) in channels.items():
        co = _prepared(shape, frames, values)
        if shape not in key.key_blocks:
            missing.append(shape)
            continue
        if co is not None:
            prepared.append((_shape_data_path(shape), 0, co))
    action, total = _write_into(key, name, prepared, _bulk(interpolation, easing, handle_type))
    return WriteResult(action, tuple(_shape_name_from_path(p) for p, _i, _co in prepared), tuple(missing), total)


def write_action(
    owner: bpy.types.ID,
    name: str,
    curves: Mapping[tuple[str, int], tuple[np.ndarray, np.ndarray]],
    interpolation: str = "SINE",
    easing: str = "EASE_IN_OUT",
    handle_type: str = "AUTO_CLAMPED",
    groups: Mapping[str, str] | None = None,
) -> WriteResult:
    """Write `{(data_path, index): (frames, values)}` as our action `name` for an ID like ``owner`` (an armature
    object's bones: ``pose.bones["Head"].rotation_quaternion``), as `write_shape_key_action` does for a Key;
    ``groups`` names an F-curve group per data path (the bone's, as Blender groups them)."""
    prepared = [(path, index, co) for (path, index), (frames, values) in curves.items()
                if (co := _prepared(f"{path}[{index}]", frames, values)) is not None]
    action, total = _write_into(owner, name, prepared, _bulk(interpolation, easing, handle_type))
    if groups:
        fcurves = action_fcurves(action, owner.id_type)
        made: dict[str, bpy.types.ActionGroup] = {}
        for fc in list(fcurves):  # grouping reorders the collection
            title = groups.get(fc.data_path)
            if title:
                if title not in made:
                    made[title] = _new_group(action, owner, title)
                fc.group = made[title]
    return WriteResult(action, tuple(dict.fromkeys(p for p, _i, _co in prepared)), (), total)


def _new_group(action: bpy.types.Action, owner: bpy.types.ID, title: str):
    if not has_slotted_actions():
        return action.groups.new(title)
    from bpy_extras.anim_utils import action_get_channelbag_for_slot

    return action_get_channelbag_for_slot(action, action_slot(action, owner.id_type)).groups.new(title)


def add_key_slot(action: bpy.types.Action, key: bpy.types.Key,
                 channels: Mapping[str, tuple[np.ndarray, np.ndarray]]) -> bpy.types.ActionSlot:
    """Write LINEAR ``channels`` for another Key into a slot of its own in ``action`` (4.4+ slotted actions; the
    slot named after the Key is reused): one action for several meshes, as glTF exports one animation."""
    slot = next((s for s in action.slots if s.target_id_type == "KEY" and s.name_display == key.name), None)
    slot = slot or action.slots.new(id_type="KEY", name=key.name)
    layer = action.layers[0] if len(action.layers) else action.layers.new("Layer")
    strip = layer.strips[0] if len(layer.strips) else layer.strips.new(type="KEYFRAME")
    bag = strip.channelbag(slot, ensure=True)
    for fc in list(bag.fcurves):
        bag.fcurves.remove(fc)
    group = bag.groups.get(GROUP_NAME) if hasattr(bag.groups, "get") else None
    group = group or bag.groups.new(GROUP_NAME)
    prepared = [(_shape_data_path(shape), 0, _interleave(frames, values)) for shape, (frames, values)
                in channels.items() if shape in key.key_blocks and len(frames)]
    linear = np.int32(_enum_value(bpy.types.Keyframe, "interpolation", "LINEAR"))
    _write_curves(bag.fcurves, group, prepared, [("interpolation", linear)])
    return slot


def _interleave(frames, values) -> np.ndarray:
    co = np.empty(2 * len(frames), dtype=np.float32)
    co[0::2], co[1::2] = frames, values
    return co


def _write_curves(fcurves, group, prepared, bulk) -> tuple[int, float, float]:
    """Bulk-write the prepared ``(data path, index, interleaved co)`` curves; (key count, first frame, last frame)."""
    total = 0
    lo, hi = 0.0, 0.0
    for path, index, co in prepared:
        n = co.size // 2
        fc = fcurves.new(path, index=index)
        fc.group = group
        points = fc.keyframe_points
        points.add(n)
        points.foreach_set("co", co)
        for prop, value in bulk:
            points.foreach_set(prop, np.full(n, value, dtype=np.int32))
        fc.update()  # handles (and sorting)
        total += n
        lo, hi = min(lo, float(co[0])), max(hi, float(co[-2]))
    return total, lo, hi
