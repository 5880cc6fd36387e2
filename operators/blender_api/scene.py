"""Scene helpers (playback sync, frame range, markers) and preview render output settings."""

from __future__ import annotations

import os
from collections.abc import Iterable

import bpy
import numpy as np


def set_playback_sync_audio(scene: bpy.types.Scene) -> dict[str, object]:
    """Play back in sync with audio and scrub audio (same names on 4.2–5.2); returns the previous settings."""
    previous = {"sync_mode": scene.sync_mode, "use_audio_scrub": scene.use_audio_scrub}
    scene.sync_mode = "AUDIO_SYNC"
    scene.use_audio_scrub = True
    return previous


def ensure_frame_end(scene: bpy.types.Scene, frame: float) -> bool:
    """Extend the scene end frame to cover `frame`; True when it changed."""
    frame = int(np.ceil(frame))
    if scene.frame_end >= frame:
        return False
    scene.frame_end = frame
    return True


def add_markers(
    scene: bpy.types.Scene, markers: Iterable[tuple[str, float]], prefix: str
) -> list[bpy.types.TimelineMarker]:
    """Add timeline markers named `prefix + name` at the (rounded) frames."""
    return [scene.timeline_markers.new(prefix + name, frame=int(round(frame))) for name, frame in markers]


def remove_markers(scene: bpy.types.Scene, prefix: str) -> int:
    """Remove the timeline markers whose name starts with `prefix`; returns how many."""
    doomed = [m for m in scene.timeline_markers if m.name.startswith(prefix)]
    for marker in doomed:
        scene.timeline_markers.remove(marker)
    return len(doomed)


# --- preview video ----------------------------------------------------------------------------------


# container by extension → (ffmpeg format, video codec, audio codec)
VIDEO_FORMATS = {".mp4": ("MPEG4", "H264", "AAC"), ".mov": ("QUICKTIME", "H264", "AAC"),
                 ".mkv": ("MKV", "H264", "AAC")}
# still image by extension → file_format
STILL_FORMATS = {".png": "PNG", ".jpg": "JPEG", ".jpeg": "JPEG", ".bmp": "BMP", ".tif": "TIFF", ".tiff": "TIFF"}


def configure_video_output(scene: bpy.types.Scene, filepath: str, with_audio: bool = True) -> None:
    """Render to H.264 in the container of the path's extension (.mp4, .mov, .mkv; AAC audio from the sequencer);
    5.x needs media_type set before file_format."""
    container, codec, audio = VIDEO_FORMATS[os.path.splitext(filepath)[1].lower()]
    image = scene.render.image_settings
    if "media_type" in image.bl_rna.properties:
        image.media_type = "VIDEO"
    image.file_format = "FFMPEG"
    ffmpeg = scene.render.ffmpeg
    ffmpeg.format = container
    ffmpeg.codec = codec
    ffmpeg.constant_rate_factor = "MEDIUM"
    ffmpeg.audio_codec = audio if with_audio else "NONE"
    if with_audio:
        ffmpeg.audio_channels = "MONO"
        ffmpeg.audio_mixrate = 48000
    scene.render.use_file_extension = False
    scene.render.filepath = filepath


def configure_still_output(scene: bpy.types.Scene, filepath: str) -> None:
    """Write one image in the format of the path's extension (STILL_FORMATS), 8-bit RGB."""
    image = scene.render.image_settings
    if "media_type" in image.bl_rna.properties:
        image.media_type = "IMAGE"
    image.file_format = STILL_FORMATS[os.path.splitext(filepath)[1].lower()]
    image.color_mode = "RGB"
    depths = image.bl_rna.properties["color_depth"].enum_items.keys()
    if "8" in depths:
        image.color_depth = "8"
    if image.file_format == "PNG":
        image.compression = 100
    elif image.file_format == "JPEG":
        image.quality = 90
    scene.render.use_file_extension = False
    scene.render.filepath = filepath
