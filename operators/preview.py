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


def head_box(obj: bpy.types.Object) -> tuple[Vector, Vector]:
    """World-space box of the head: the vertices from the lowest clearly animated one (under the chin) up.

    The bounding box alone would frame the neck and shoulders too.
    """
    mesh = obj.data
    n = len(mesh.vertices)
    co = np.empty(n * 3, np.float32)
    mesh.vertices.foreach_get("co", co)
    co = co.reshape(n, 3)
    mw = np.array(obj.matrix_world)
    world = co @ mw[:3, :3].T + mw[:3, 3]
    keep = np.ones(n, bool)
    key = mesh.shape_keys
    if key is not None and len(key.key_blocks) > 1:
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
        if moved.any():
            keep = world[:, 2] >= world[moved, 2].min()
    pts = world[keep]
    return Vector(pts.min(axis=0).tolist()), Vector(pts.max(axis=0).tolist())


def frame_face(scene: bpy.types.Scene, obj: bpy.types.Object) -> bpy.types.Object:
    """Use the scene camera, or add one looking at the face from the front (-Y), the head filling ~70 %."""
    if scene.camera is not None:
        return scene.camera
    lo, hi = head_box(obj)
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
    frame_face(scene, obj)
    _workbench(scene, size)
    api.configure_video_output(scene, path, with_audio=api.audio_available())
    scene.frame_start, scene.frame_end = int(frame_start), int(frame_end)
    scene.render.use_sequencer = False  # the picture is the 3D view; audio still comes from the sequencer
    bpy.ops.render.render(animation=True, scene=scene.name)
    return path


def render_still(scene: bpy.types.Scene, obj: bpy.types.Object, path: str, frame: int, size: int = 480) -> str:
    """Render one frame of the face to an image in the format of the path's extension (PNG, JPEG …)."""
    frame_face(scene, obj)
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
