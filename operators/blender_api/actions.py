"""Fast shape-key actions (keyframe_points.add + foreach_set), on 4.x F-curves and 5.x slotted channelbags."""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import bpy
import numpy as np

from .versions import GROUP_NAME, OWNER_PROP, _enum_value, _shape_data_path, has_slotted_actions


class WriteResult(NamedTuple):
    """What `write_shape_key_action` wrote: the action, the shape keys it keyed, those missing on the Key."""

    action: bpy.types.Action
    written: tuple[str, ...]
    missing: tuple[str, ...]
    key_count: int


# --- actions --------------------------------------------------------------------------------------


def _key_slot(action: bpy.types.Action, key: bpy.types.Key) -> bpy.types.ActionSlot:
    for slot in action.slots:
        if slot.target_id_type == "KEY":
            return slot
    return action.slots.new(id_type="KEY", name=key.name)


def _reset_action(action: bpy.types.Action, key: bpy.types.Key):
    """Empty the action and return the F-curve collection and group to write into."""
    if has_slotted_actions():
        slot = _key_slot(action, key)
        for layer in list(action.layers):
            action.layers.remove(layer)
        bag = action.layers.new("Layer").strips.new(type="KEYFRAME").channelbag(slot, ensure=True)
        return bag.fcurves, bag.groups.new(GROUP_NAME), slot
    action.fcurves.clear()
    for group in list(action.groups):
        action.groups.remove(group)
    action.id_root = "KEY"
    return action.fcurves, action.groups.new(GROUP_NAME), None


def action_fcurves(action: bpy.types.Action):
    """The action's F-curves for a Key: its KEY slot's channelbag on 4.4+, `action.fcurves` before (None if none)."""
    if not has_slotted_actions():
        return action.fcurves
    from bpy_extras.anim_utils import action_get_channelbag_for_slot

    for slot in action.slots:
        if slot.target_id_type in {"KEY", "UNSPECIFIED"}:
            bag = action_get_channelbag_for_slot(action, slot)
            if bag is not None:
                return bag.fcurves
    return None


def action_slot(action: bpy.types.Action) -> bpy.types.ActionSlot | None:
    """The action's slot for a shape-key datablock (None on Blender without slots)."""
    if not has_slotted_actions():
        return None
    for slot in action.slots:
        if slot.target_id_type == "KEY":
            return slot
    return None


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
    # keyframe_points.add() always gives BEZIER / AUTO easing / AUTO_CLAMPED handles (it ignores the user
    # preferences), so only differing properties are bulk-set: each foreach_set costs ~30 ns per key.
    bulk = [
        (prop, np.int32(_enum_value(bpy.types.Keyframe, prop, wanted)))
        for prop, wanted, default in (
            ("interpolation", interpolation, "BEZIER"),
            ("easing", easing, "AUTO"),
            ("handle_left_type", handle_type, "AUTO_CLAMPED"),
            ("handle_right_type", handle_type, "AUTO_CLAMPED"),
        )
        if wanted != default
    ]

    prepared: list[tuple[str, np.ndarray]] = []
    missing: list[str] = []
    for shape, (frames, values) in channels.items():
        frames = np.asarray(frames, dtype=np.float64).ravel()
        values = np.asarray(values, dtype=np.float64).ravel()
        if frames.shape != values.shape:
            raise ValueError(f"{shape!r}: {frames.size} frames but {values.size} values")
        if not (np.isfinite(frames).all() and np.isfinite(values).all()):
            raise ValueError(f"{shape!r}: frames and values must be finite")
        if shape not in key.key_blocks:
            missing.append(shape)
            continue
        if frames.size == 0:
            continue
        if frames.size and np.any(np.diff(frames) < 0):
            order = np.argsort(frames, kind="stable")
            frames, values = frames[order], values[order]
        co = np.empty(2 * frames.size, dtype=np.float32)
        co[0::2] = frames
        co[1::2] = values
        prepared.append((shape, co))

    action = bpy.data.actions.get(name)
    if action is None or not action.get(OWNER_PROP) or action.library is not None:
        action = bpy.data.actions.new(name)
        action[OWNER_PROP] = True
    fcurves, group, _slot = _reset_action(action, key)
    total, lo, hi = _write_curves(fcurves, group, prepared, bulk)

    # A manual range starting at the utterance origin (frame 0, or earlier keys) keeps local frame 0 at the
    # strip's start frame even when the first key comes later; NLA needs a non-empty range.
    action.use_frame_range = True
    action.frame_start = lo
    action.frame_end = max(hi, lo + 1.0)
    return WriteResult(action, tuple(s for s, _ in prepared), tuple(missing), total)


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
    prepared = [(shape, _interleave(frames, values)) for shape, (frames, values) in channels.items()
                if shape in key.key_blocks and len(frames)]
    linear = np.int32(_enum_value(bpy.types.Keyframe, "interpolation", "LINEAR"))
    _write_curves(bag.fcurves, group, prepared, [("interpolation", linear)])
    return slot


def _interleave(frames, values) -> np.ndarray:
    co = np.empty(2 * len(frames), dtype=np.float32)
    co[0::2], co[1::2] = frames, values
    return co


def _write_curves(fcurves, group, prepared, bulk) -> tuple[int, float, float]:
    """Bulk-write the prepared ``(shape, interleaved co)`` curves; (key count, first frame, last frame)."""
    total = 0
    lo, hi = 0.0, 0.0
    for shape, co in prepared:
        n = co.size // 2
        fc = fcurves.new(_shape_data_path(shape), index=0)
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
