"""Blender side of the built-in demo head: the object builder, the `speech.add_demo_head`
operator and its Add ▸ Mesh menu entry (registration is left to the package)."""

import bpy
import numpy as np


def _material(name: str, rgba: tuple[float, float, float, float]) -> bpy.types.Material:
    mat = bpy.data.materials.get(name)
    if mat is None:
        mat = bpy.data.materials.new(name)
    mat.diffuse_color = rgba
    mat.roughness = 0.6 if "Skin" in name else 0.35
    if mat.node_tree is None:  # 4.x; from 5.0 materials always have a node tree
        mat.use_nodes = True
    tree = mat.node_tree
    bsdf = tree.nodes.get("Principled BSDF") if tree else None
    if bsdf is not None:
        bsdf.inputs["Base Color"].default_value = rgba
        bsdf.inputs["Roughness"].default_value = mat.roughness
    return mat


def build_demo_head(context_or_scene: bpy.types.Context | bpy.types.Scene, name: str = "DemoHead") -> bpy.types.Object:
    """Create the demo head object (mesh, materials, FaceGen shape keys), link it and make it active."""
    from . import blender_api, head_mesh  # numpy geometry: loaded when a head is made, not at register

    if isinstance(context_or_scene, bpy.types.Scene):
        scene, collection, view_layer = context_or_scene, context_or_scene.collection, None
        if bpy.context.scene == scene:
            view_layer = bpy.context.view_layer
    else:
        scene = context_or_scene.scene
        collection = getattr(context_or_scene, "collection", None) or scene.collection
        view_layer = context_or_scene.view_layer

    head = head_mesh.build_demo_head_mesh()
    verts = head.vertices.astype(np.float32)
    n_verts = len(verts)

    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(verts.tolist(), [], head.faces)
    mesh.validate(clean_customdata=False)
    if len(mesh.vertices) != n_verts:  # validate() must never merge or drop our vertices
        raise RuntimeError(f"demo head mesh lost vertices ({len(mesh.vertices)} != {n_verts})")
    mesh.polygons.foreach_set("use_smooth", np.ones(len(mesh.polygons), bool))
    for mat_name, rgba in head_mesh.MATERIALS:
        mesh.materials.append(_material(f"DemoHead.{mat_name}", rgba))
    mesh.polygons.foreach_set("material_index", head.material_indices.astype(np.int32))
    mesh.update()

    obj = bpy.data.objects.new(name, mesh)
    collection.objects.link(obj)
    obj.location = scene.cursor.location

    for group_name, weights in head.vertex_groups.items():
        vg = obj.vertex_groups.new(name=group_name)
        for value in np.unique(np.round(weights[weights > 1e-3], 3)):
            idx = np.nonzero(np.abs(np.round(weights, 3) - value) < 1e-9)[0]
            vg.add(idx.tolist(), float(value), "REPLACE")

    obj.shape_key_add(name="Basis", from_mix=False)
    for key_name in head_mesh.SHAPE_KEY_NAMES:
        kb = blender_api.add_shape_key(obj, key_name)
        kb.data.foreach_set("co", (head.vertices + head.shape_keys[key_name]).astype(np.float32).ravel())
        kb.slider_min, kb.slider_max = 0.0, 1.0
    mesh.shape_keys.use_relative = True
    mesh.update()

    if view_layer is not None:
        for other in view_layer.objects.selected:
            other.select_set(False)
        view_layer.objects.active = obj
        obj.select_set(True)
    return obj


class SPEECH_OT_add_demo_head(bpy.types.Operator):
    """Add a procedural talking head with FaceGen-named speech, expression and blink shape keys"""

    bl_idname = "speech.add_demo_head"
    bl_label = "Demo Head"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context: bpy.types.Context) -> set[str]:
        if context.mode != "OBJECT":
            self.report({"ERROR"}, "Add the demo head in Object Mode")
            return {"CANCELLED"}
        obj = build_demo_head(context)
        n_keys = len(obj.data.shape_keys.key_blocks) - 1
        self.report({"INFO"}, f"Added '{obj.name}': {len(obj.data.vertices)} vertices, {n_keys} shape keys")
        return {"FINISHED"}


def menu_func(self: bpy.types.Menu, context: bpy.types.Context) -> None:
    self.layout.operator(SPEECH_OT_add_demo_head.bl_idname, text="Demo Head", icon="USER")


classes = (SPEECH_OT_add_demo_head,)
