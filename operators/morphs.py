"""`speech.make_half_shapes` (upper/lower halves of expression keys) and `speech.import_morph_set`
(a FaceGen OBJ base + its morph OBJs as shape keys)."""

import os

import bpy
import numpy as np
from bpy_extras.io_utils import ImportHelper

from .. import core
from .target import FaceOperator

MOUTH_KEYS = ("aah", "bigaah", "B,M,P", "ooh,Q", "ee", "W", "oh")

# core.half_shapes.UPPER_GROUP, spelled out so that registering the operator needs no core import
# (tests/blender/test_registration.py checks they agree)
UPPER_GROUP = "upper_face"


def _coords(block) -> np.ndarray:
    out = np.empty(len(block.data) * 3, dtype=np.float32)
    block.data.foreach_get("co", out)
    return out.reshape(-1, 3).astype(float)


def _group_weights(obj: bpy.types.Object, name: str) -> np.ndarray | None:
    group = obj.vertex_groups.get(name)
    if group is None:
        return None
    weights = np.zeros(len(obj.data.vertices))
    index = group.index
    for v in obj.data.vertices:
        for g in v.groups:
            if g.group == index:
                weights[v.index] = g.weight
    return weights


def make_half_shapes(obj: bpy.types.Object, above: float = 0.12, falloff: float = 0.08,
                     lower: bool = True, overwrite: bool = False) -> tuple[list[str], list[str], str]:
    """Write `<Expr>.upper` (and `.lower`) keys; returns (made, skipped, where the boundary came from)."""
    from . import blender_api as api

    key = obj.data.shape_keys
    blocks = key.key_blocks
    basis = _coords(key.reference_key)
    upper = _group_weights(obj, UPPER_GROUP)
    source = f"vertex group '{UPPER_GROUP}'"
    if upper is None:
        mouth = [_coords(blocks[n]) - basis for n in MOUTH_KEYS if n in blocks]
        if not mouth:
            raise core.SpeechError(f"'{obj.name}' has neither a '{UPPER_GROUP}' vertex group nor mouth "
                              f"shape keys ({', '.join(MOUTH_KEYS)}) to find the mouth")
        centre = core.half_shapes.mouth_centre(basis, mouth)
        height = float(basis[:, 2].max() - basis[:, 2].min())
        boundary = core.half_shapes.default_boundary(basis, centre, above)
        upper = core.half_shapes.band_weights(basis, boundary, falloff * height)
        source = f"height band at z = {boundary:.3f}"
    made, skipped = [], []
    for expr in core.EXPRESSIONS:
        if expr not in blocks:
            continue
        up, low = core.half_shapes.split(basis, _coords(blocks[expr]), upper)
        for suffix, coords in (("upper", up), ("lower", low)):
            if suffix == "lower" and not lower:
                continue
            name = f"{expr}.{suffix}"
            if name in blocks and not overwrite:
                skipped.append(name)
                continue
            block = blocks.get(name) or api.add_shape_key(obj, name)
            block.data.foreach_set("co", coords.astype(np.float32).ravel())
            made.append(name)
    obj.data.update()
    return made, skipped, source


class SPEECH_OT_make_half_shapes(FaceOperator, bpy.types.Operator):
    """Make upper-face (and lower-face) half-shapes of the expression shape keys, for expression constraints"""

    bl_idname = "speech.make_half_shapes"
    bl_label = "Make Half-Shapes"
    bl_options = {"REGISTER", "UNDO"}

    above: bpy.props.FloatProperty(name="Boundary", default=0.12, min=-0.5, max=0.5,
                                   description="Cut this fraction of the face height above the mouth centre "
                                               f"(ignored when the mesh has a '{UPPER_GROUP}' "
                                               "vertex group)")
    falloff: bpy.props.FloatProperty(name="Falloff", default=0.08, min=0.0, max=0.5,
                                     description="Width of the smooth blend across the boundary, "
                                                 "as a fraction of the face height")
    lower: bpy.props.BoolProperty(name="Lower Halves", default=True, description="Also make <Expression>.lower")
    overwrite: bpy.props.BoolProperty(name="Overwrite", default=False,
                                      description="Replace half-shapes that already exist")

    def execute(self, context):
        obj = context.active_object
        if not any(e in obj.data.shape_keys.key_blocks for e in core.EXPRESSIONS):
            self.report({"ERROR"}, f"'{obj.name}' has no expression shape keys ({', '.join(core.EXPRESSIONS)})")
            return {"CANCELLED"}
        try:
            made, skipped, source = make_half_shapes(obj, self.above, self.falloff, self.lower, self.overwrite)
        except core.SpeechError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        text = f"Made {len(made)} half-shapes on '{obj.name}' ({source})"
        if skipped:
            text += f"; kept {len(skipped)} existing (Overwrite to replace): {', '.join(skipped[:6])}"
        self.report({"INFO"}, text)
        return {"FINISHED"}


def import_morph_set(context, filepath: str) -> tuple[bpy.types.Object, list[str], list[str]]:
    """Import a base OBJ with Blender's importer and add each sibling morph OBJ as a shape key."""
    from . import blender_api as api

    if not os.path.isfile(filepath):
        raise core.SpeechError(f"no such file: {filepath}")
    base_points = core.obj_morphs.read_obj_vertices(filepath)
    if len(base_points) == 0:
        raise core.SpeechError(f"{filepath} has no vertices")
    morphs = core.obj_morphs.find_morphs(filepath)
    before = set(bpy.data.objects)
    importer = bpy.ops.wm.obj_import
    importer(filepath=filepath, use_split_objects=False, use_split_groups=False)
    new = [o for o in bpy.data.objects if o not in before and o.type == "MESH"]
    if len(new) != 1:
        raise core.SpeechError(f"importing {filepath} gave {len(new)} meshes; expected one")
    obj = new[0]
    mesh = obj.data
    if len(mesh.vertices) != len(base_points):
        raise core.SpeechError(f"the importer changed the vertex count of {os.path.basename(filepath)} "
                          f"({len(base_points)} → {len(mesh.vertices)}); cannot match morphs")
    imported = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", imported)
    A = core.obj_morphs.fit_transform(base_points, imported.reshape(-1, 3).astype(float))
    obj.shape_key_add(name="Basis", from_mix=False)
    added, skipped = [], []
    for morph in morphs:
        points = core.obj_morphs.read_obj_vertices(morph.path)
        if len(points) != len(base_points):
            skipped.append(f"{morph.path.name} ({len(points)} vertices, base has {len(base_points)})")
            continue
        block = api.add_shape_key(obj, morph.name)
        block.data.foreach_set("co", core.obj_morphs.apply_transform(A, points).astype(np.float32).ravel())
        added.append(morph.name)
    mesh.update()
    return obj, added, skipped


class SPEECH_OT_import_morph_set(bpy.types.Operator, ImportHelper):
    """Import a FaceGen OBJ export: the base mesh plus every <name>_Phoneme/Expression/Modifier<morph>.obj
    beside it as shape keys"""

    bl_idname = "speech.import_morph_set"
    bl_label = "FaceGen Morph Set (.obj)"
    bl_options = {"REGISTER", "UNDO"}

    filename_ext = ".obj"
    filter_glob: bpy.props.StringProperty(default="*.obj", options={"HIDDEN"})

    def execute(self, context):
        try:
            obj, added, skipped = import_morph_set(context, self.filepath)
        except (core.SpeechError, RuntimeError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        if skipped:
            self.report({"WARNING"}, f"Skipped {len(skipped)} morphs whose vertex count differs: "
                                     + "; ".join(skipped[:5]))
        self.report({"INFO"}, f"Imported '{obj.name}' with {len(added)} morphs as shape keys")
        return {"FINISHED"}


def import_menu_func(self, context):
    self.layout.operator(SPEECH_OT_import_morph_set.bl_idname, text="FaceGen Morph Set (.obj)")


classes = (SPEECH_OT_make_half_shapes, SPEECH_OT_import_morph_set)
