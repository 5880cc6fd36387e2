"""Test faces: a one-quad mesh with named shape keys, for the Blender tests (tests/blender is on sys.path)."""

import bpy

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
