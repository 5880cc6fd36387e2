"""Which Blender this is, and shape-key data paths; the add-on's marks on what it creates."""

from __future__ import annotations

import bpy

GROUP_NAME = "Expressive Speech"
OWNER_PROP = "expressive_speech"  # custom property marking datablocks this add-on created


def version_at_least(major: int, minor: int = 0) -> bool:
    """True when the running Blender is at least `major.minor`."""
    return tuple(bpy.app.version[:2]) >= (major, minor)


def has_slotted_actions() -> bool:
    """Actions with slots, layers and channelbags (4.4+); `Action.fcurves` is gone in 5.0."""
    return hasattr(bpy.types, "ActionSlot")


def audio_available() -> bool:
    """Whether this Blender build can load sounds (PyPI bpy is sometimes built without audaspace)."""
    return bool(getattr(bpy.app.build_options, "audaspace", False))


def _enum_value(struct: type, prop: str, identifier: str) -> int:
    return struct.bl_rna.properties[prop].enum_items[identifier].value


def _shape_data_path(name: str) -> str:
    return f'key_blocks["{bpy.utils.escape_identifier(name)}"].value'


def _shape_name_from_path(data_path: str) -> str | None:
    prefix, suffix = 'key_blocks["', '"].value'
    if data_path.startswith(prefix) and data_path.endswith(suffix):
        return bpy.utils.unescape_identifier(data_path[len(prefix):-len(suffix)])
    return None


def add_shape_key(obj: bpy.types.Object, name: str) -> bpy.types.ShapeKey:
    """A new shape key at value 0 (Blender 5.x starts a new key at 1, which would show it fully)."""
    block = obj.shape_key_add(name=name, from_mix=False)
    block.value = 0.0
    return block
