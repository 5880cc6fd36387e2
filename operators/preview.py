"""A quick Workbench preview of a spoken line: camera framing the face, MP4 with the voice, or a PNG still."""

from __future__ import annotations

import bpy
import numpy as np
from mathutils import Vector

from . import blender_api as api

CAMERA_NAME = "Speech Preview Camera"
WORLD_NAME = "Speech Preview Backdrop"
BACKDROP = (0.42, 0.45, 0.5)
LENS, SENSOR = 85.0, 36.0
FILL = 0.78          # the head's box (under the chin to the crown) as a share of the frame
MOVED = 0.05         # a vertex a shape key moves by 5 % of the largest move belongs to the face


SAMPLES = 24       # frames of the spoken range the preview camera's framing looks at


def _animated_vertices(obj: bpy.types.Object) -> np.ndarray:
    """The vertices a shape key clearly moves (all when no key moves any)."""
    mesh = obj.data
    n = len(mesh.vertices)
    key = mesh.shape_keys
    if key is None or len(key.key_blocks) < 2:
        return np.ones(n, bool)
    basis = np.empty(n * 3, np.float32)
    key.reference_key.data.foreach_get("co", basis)
    basis = basis.reshape(n, 3)
    shift = np.zeros(n, np.float32)
    kco = np.empty(n * 3, np.float32)
    for kb in key.key_blocks:
        if kb == key.reference_key:
            continue
        kb.data.foreach_get("co", kco)
        shift = np.maximum(shift, np.abs(kco.reshape(n, 3) - basis).max(axis=1))
    moved = shift > MOVED * shift.max()
    if not moved.any():
        return np.ones(n, bool)
    return moved


def _world_vertices(obj: bpy.types.Object, depsgraph=None) -> np.ndarray:
    """World positions of the mesh's vertices: as evaluated (armature, animated object) when a depsgraph is given
    and the evaluated mesh keeps the vertex count, else the mesh data under the object's matrix."""
    source, mw, evaluated = obj.data, obj.matrix_world, None
    if depsgraph is not None:
        evaluated = obj.evaluated_get(depsgraph)
        data = evaluated.to_mesh()
        if len(data.vertices) == len(obj.data.vertices):
            source, mw = data, evaluated.matrix_world
    n = len(source.vertices)
    co = np.empty(n * 3, np.float32)
    source.vertices.foreach_get("co", co)
    if evaluated is not None:
        evaluated.to_mesh_clear()
    m = np.array(mw)
    return co.reshape(n, 3) @ m[:3, :3].T + m[:3, 3]


def head_box(obj: bpy.types.Object, depsgraph=None) -> tuple[Vector, Vector]:
    """World-space box of the head: the vertices from the lowest clearly animated one (under the chin) up, as
    evaluated when a depsgraph is given. The bounding box alone would frame the neck and shoulders too."""
    world = _world_vertices(obj, depsgraph)
    moved = _animated_vertices(obj)
    keep = world[:, 2] >= world[moved, 2].min() if not moved.all() else moved
    pts = world[keep]
    return Vector(pts.min(axis=0).tolist()), Vector(pts.max(axis=0).tolist())


def spoken_box(scene: bpy.types.Scene, obj: bpy.types.Object, frames=None) -> tuple[Vector, Vector]:
    """The head's box over ``frames`` (first, last): the union of the evaluated boxes at up to SAMPLES frames, so
    a face that moves (animated object, armature) stays in shot; the current frame is restored."""
    if frames is None:
        return head_box(obj)
    first, last = int(frames[0]), int(frames[-1])
    picks = sorted({int(round(f)) for f in np.linspace(first, last, min(SAMPLES, last - first + 1))})
    current, subframe = scene.frame_current, scene.frame_subframe
    lo = hi = None
    try:
        for f in picks:
            scene.frame_set(f)
            a, b = head_box(obj, bpy.context.evaluated_depsgraph_get())
            lo = a if lo is None else Vector(np.minimum(lo, a).tolist())
            hi = b if hi is None else Vector(np.maximum(hi, b).tolist())
    finally:
        scene.frame_set(current, subframe=subframe)
    return lo, hi


def frame_face(scene: bpy.types.Scene, obj: bpy.types.Object, frames=None) -> bpy.types.Object:
    """Use the scene camera, or add one looking at the face from the front (-Y), the head over the spoken
    ``frames`` (first, last) filling ~78 %."""
    if scene.camera is not None:
        return scene.camera
    lo, hi = spoken_box(scene, obj, frames)
    centre = (lo + hi) / 2
    size = max(hi.x - lo.x, hi.z - lo.z)
    data = bpy.data.cameras.get(CAMERA_NAME) or bpy.data.cameras.new(CAMERA_NAME)
    data.lens, data.sensor_width, data.sensor_fit = LENS, SENSOR, "AUTO"
    cam = bpy.data.objects.get(CAMERA_NAME) or bpy.data.objects.new(CAMERA_NAME, data)
    if cam.name not in scene.collection.objects:
        scene.collection.objects.link(cam)
    # a square frame: the visible width at distance d is d * sensor / lens
    distance = size / FILL * LENS / SENSOR
    cam.location = Vector((centre.x, centre.y - distance, centre.z))
    cam.rotation_euler = (np.pi / 2, 0.0, 0.0)
    data.clip_end = max(data.clip_end, distance * 4)
    scene.camera = cam
    return cam


def _workbench(scene: bpy.types.Scene, size: int) -> None:
    scene.render.engine = "BLENDER_WORKBENCH"
    shading = scene.display.shading
    shading.light = "STUDIO"
    shading.color_type = "MATERIAL"
    scene.render.resolution_x = scene.render.resolution_y = int(size)
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False
    scene.render.dither_intensity = 0.0  # noise-free flat backdrop: a small PNG, a cheap H.264
    if scene.world is None:  # an empty scene renders on black: a soft grey backdrop instead
        world = bpy.data.worlds.get(WORLD_NAME) or bpy.data.worlds.new(WORLD_NAME)
        world.color = BACKDROP
        scene.world = world


def render_video(scene: bpy.types.Scene, obj: bpy.types.Object, path: str, frame_start: int, frame_end: int,
                 size: int = 480) -> str:
    """Render frames [frame_start, frame_end] with the sequencer's audio to a video (.mp4, .mov, .mkv)."""
    frame_face(scene, obj, (frame_start, frame_end))
    _workbench(scene, size)
    api.configure_video_output(scene, path, with_audio=api.audio_available())
    scene.frame_start, scene.frame_end = int(frame_start), int(frame_end)
    scene.render.use_sequencer = False  # the picture is the 3D view; audio still comes from the sequencer
    bpy.ops.render.render(animation=True, scene=scene.name)
    return path


def render_still(scene: bpy.types.Scene, obj: bpy.types.Object, path: str, frame: int, size: int = 480,
                 frames=None) -> str:
    """Render one frame of the face to an image in the format of the path's extension (PNG, JPEG …); an added
    camera frames the head over ``frames`` (first, last: the spoken range), else at ``frame``."""
    frame_face(scene, obj, frames or (frame, frame))
    _workbench(scene, size)
    api.configure_still_output(scene, path)
    scene.frame_set(int(frame))
    use_sequencer = scene.render.use_sequencer
    scene.render.use_sequencer = False  # a picture strip anywhere in the sequencer would replace the 3D view
    try:
        bpy.ops.render.render(write_still=True, scene=scene.name)
    finally:
        scene.render.use_sequencer = use_sequencer
    return path
