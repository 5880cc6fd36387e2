"""Hand edits to a spoken line: a fingerprint of the keys Speak wrote, compared with the keys now.

Live re-animation skips a line the animator edited (a key moved, a curve added); `speech.reanimate_edited`
re-animates it on request (losing those edits), and the panel lists such lines.
"""

from __future__ import annotations

import hashlib

import bpy
import numpy as np

from . import blender_api as api

PROP_PRINT = "speech_keys_print"  # on a line action: the fingerprint of the keys this add-on wrote


def fingerprint(action: bpy.types.Action) -> str:
    """A digest of every F-curve of ``action``: path, index, keys, handles, interpolation, modifiers, mute."""
    digest = hashlib.sha1()
    curves = []
    for fcurves in api._all_fcurve_collections(action):
        curves += list(fcurves)
    for fc in sorted(curves, key=lambda c: (c.data_path, c.array_index)):
        n = len(fc.keyframe_points)
        digest.update(f"{fc.data_path}|{fc.array_index}|{n}|{len(fc.modifiers)}|{fc.mute}|".encode())
        for prop in ("co", "handle_left", "handle_right"):
            buf = np.empty(2 * n, dtype=np.float32)
            fc.keyframe_points.foreach_get(prop, buf)
            digest.update(np.round(buf, 5).tobytes())
        kinds = np.empty(n, dtype=np.int32)
        fc.keyframe_points.foreach_get("interpolation", kinds)
        digest.update(kinds.tobytes())
    return digest.hexdigest()


def stamp(action: bpy.types.Action) -> None:
    """Record the keys just written (after Speak or a re-animation)."""
    action[PROP_PRINT] = fingerprint(action)


def is_edited(action: bpy.types.Action) -> bool:
    """Whether the animator changed the keys since this add-on wrote them (lines without a stamp: no)."""
    stored = action.get(PROP_PRINT)
    return stored is not None and stored != fingerprint(action)
