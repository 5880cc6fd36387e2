"""Test faces: a one-quad mesh with named shape keys, for the Blender tests (tests/blender is on sys.path)."""

import bpy
import numpy as np

from expressive_speech.operators import blender_api as api


def make_mesh(name, keys, parent=None, active=True):
    """A quad named ``name`` with shape keys ``keys`` at 0 (as a rig's sliders rest; Blender 5.x's shape_key_add
    gives 1), parented to ``parent``; ``active``: the only selected object and the active one."""
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)], [], [(0, 1, 2, 3)])
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    obj.shape_key_add(name="Basis")
    for k in keys:
        api.add_shape_key(obj, k)
    if parent is not None:
        obj.parent = parent
    if active:
        for o in bpy.context.scene.objects:
            o.select_set(False)
        bpy.context.view_layer.objects.active = obj
        obj.select_set(True)
    return obj


def make_armature(name, bones):
    """An armature object ``name`` in the scene, active, with ``bones``: (name, head, tail, parent name or None)
    each, made in edit mode; back in object mode."""
    arm = bpy.data.objects.new(name, bpy.data.armatures.new(name))
    bpy.context.scene.collection.objects.link(arm)
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode="EDIT")
    eb = arm.data.edit_bones
    for bone, head, tail, parent in bones:
        e = eb.new(bone)
        e.head, e.tail = head, tail
        if parent is not None:
            e.parent = eb[parent]
    bpy.ops.object.mode_set(mode="OBJECT")
    return arm


def fcurve_keys(action, digits=None, interpolation=False) -> dict:
    """Every F-curve of ``action`` (any Blender version's layout) as {(data_path, index): [[frame, value], …]},
    rounded to ``digits`` when given; with ``interpolation``: ([[frame, value], …], [interpolation, …])."""
    out = {}
    for fcurves in api._all_fcurve_collections(action):
        for fc in fcurves:
            co = np.empty(2 * len(fc.keyframe_points), dtype=np.float32)
            fc.keyframe_points.foreach_get("co", co)
            co = co.reshape(-1, 2) if digits is None else co.reshape(-1, 2).round(digits)
            keys = co.tolist()
            out[(fc.data_path, fc.array_index)] = (
                (keys, [k.interpolation for k in fc.keyframe_points]) if interpolation else keys)
    return out
