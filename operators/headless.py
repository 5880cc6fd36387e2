"""What the headless `speak` command and its `--chat` loop share: the face, the voice flags, the audio folder,
saving the .blend and the still's frame."""

from __future__ import annotations

import os

import bpy
import numpy as np

from .. import core
from . import speaking

# abstract shapes with the jaw open: the still is taken where they peak
OPEN_SHAPES = ("aah", "bigaah", "eh", "oh", "i", "ee", "oohq")


def find_face(args, context) -> bpy.types.Object | None:
    """The face to speak on; None when there is none and ``--demo-head`` asks for one (added later, once
    nothing can fail any more)."""
    try:
        return speaking.find_target(context, args.object)
    except speaking.TargetError:
        if not args.demo_head or args.object:
            raise
    return None


def voice_overrides(args) -> dict:
    """Command-line voice options that override the scene's settings."""
    overrides = {k: v for k, v in (("voice", args.voice), ("rate", args.rate), ("pitch", args.pitch),
                                   ("rig", args.rig)) if v is not None}
    if args.no_coarticulation:
        overrides["coarticulation"] = False
    if getattr(args, "no_prosody", False):
        overrides["prosody"] = False
    return overrides


def audio_folder(args) -> str:
    """With --output the audio goes to a speech/ folder beside the saved .blend."""
    return os.path.join(os.path.dirname(os.path.abspath(args.output)), "speech") if args.output else "//speech/"


def save_blend(path: str) -> str:
    """Save as ``path`` with relative paths (the audio as //speech/…), leaving no .blend1 behind."""
    out = os.path.abspath(path)
    backup = out + "1"
    had_backup = os.path.exists(backup)
    filepaths = bpy.context.preferences.filepaths
    versions = filepaths.save_version
    try:
        filepaths.save_version = 0
        bpy.ops.wm.save_as_mainfile(filepath=out, check_existing=False, relative_remap=True)
        if any(not s.filepath.startswith("//") and s.packed_file is None for s in bpy.data.sounds):
            # the relative-paths preference is off: make them relative now the file has a folder
            bpy.ops.file.make_paths_relative()
            bpy.ops.wm.save_mainfile()
    finally:
        filepaths.save_version = versions
    if not had_backup and os.path.exists(backup):
        os.remove(backup)
    return out


def open_mouth_frame(performance) -> int:
    """Frame (from the line's start) where the rig's open-mouth shapes weigh most."""
    tracks, rig = performance.tracks, performance.rig
    rows = [core.ABSTRACT_CHANNELS.index(s) for s in OPEN_SHAPES if s in core.ABSTRACT_CHANNELS]
    weights = np.asarray(rig.matrix)[rows].sum(axis=0)
    frames = np.arange(0, max(1, int(np.ceil(tracks.frame_end))) + 1, dtype=float)
    openness = np.zeros_like(frames)
    for key, w in zip(rig.keys, weights):
        if w > 0 and key in tracks.channels:
            openness += w * tracks.evaluate(key, frames)
    return int(frames[int(np.argmax(openness))]) if openness.any() else int(frames[len(frames) // 2])


def writable_output(path: str, what: str, extensions=None) -> str:
    """Refuse an output path before the work: a folder, an unknown extension, an unwritable file or folder."""
    if path.endswith(("/", os.sep)) or os.path.isdir(path):
        raise core.SpeechError(f"{what} {path} is a folder; give a file name")
    ext = os.path.splitext(path)[1].lower()
    if extensions is not None and ext not in extensions:
        raise core.SpeechError(f"cannot write {what} as {ext or 'a file without extension'!r} ({path}); "
                               f"expected {', '.join(sorted(extensions))}")
    if os.path.exists(path) and not os.access(path, os.W_OK):
        raise core.SpeechError(f"cannot write {what} {path}: the file is not writable")
    folder = os.path.dirname(os.path.abspath(path)) or "."
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as exc:
        raise core.SpeechError(f"cannot create the folder for {what} {path}: {exc.strerror or exc}") from None
    if not os.access(folder, os.W_OK):
        raise core.SpeechError(f"cannot write {what} {path}: folder {folder} is not writable")
    return folder
