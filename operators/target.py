"""The face an operator works on: which objects qualify, and the mixin that greys operators out without one.

Light on purpose: the operator classes import it at register time, the speaking machinery loads on first use.
"""

import bpy

from .. import core
from ..props.rig_table import shape_key_names

MAX_FRAME = 1048574  # Blender's frame range (MAXFRAME; MINAFRAME is its negative)


class TargetError(core.SpeechError):
    """No suitable face to speak on."""


def check_target(obj: bpy.types.Object | None) -> bpy.types.Object:
    """The object to speak on, or a TargetError saying what is wrong with it."""
    if obj is None:
        raise TargetError("no active object: select a mesh with shape keys (or add Mesh ▸ Demo Head)")
    if obj.type != "MESH":
        raise TargetError(f"'{obj.name}' is a {obj.type.lower()}, not a mesh with shape keys")
    if not shape_key_names(obj):
        raise TargetError(f"'{obj.name}' has no shape keys to animate (try Add ▸ Mesh ▸ Demo Head)")
    linked = next((i for i in (obj, obj.data, obj.data.shape_keys)
                   if i.library is not None or i.override_library is not None), None)
    if linked is not None:
        lib = linked.library or linked.override_library.reference.library
        where = f" from '{lib.filepath}'" if lib is not None else ""
        raise TargetError(f"'{obj.name}' is linked{where}: its shape keys cannot keep animation in this file; "
                          "speak on the face in its own .blend, or make it local (Object ▸ Relations ▸ Make Local)")
    return obj


def check_frames(first: float, last: float | None = None) -> None:
    """A TargetError when a line would start (or end) outside Blender's frame range; checked before writing."""
    for frame in (first, first if last is None else last):
        if not -MAX_FRAME <= frame <= MAX_FRAME:
            raise TargetError(f"start frame {first:.0f} puts the line outside Blender's frame range "
                              f"(−{MAX_FRAME}…{MAX_FRAME}); nothing was written")


class FaceOperator:
    """Operator mixin: available on a mesh with shape keys, else greyed with the reason as hint."""

    @classmethod
    def poll(cls, context):
        try:
            check_target(context.active_object)
        except TargetError as exc:
            cls.poll_message_set(str(exc))
            return False
        return True
