"""The procedural demo head in pure numpy (never imports bpy): geometry, materials and its FaceGen-named
speech, expression, blink, brow and gaze shape keys."""

from .build import build_demo_head_mesh
from .layout import (BLINKS, BROWS, EXPRESSIONS, GAZE, MATERIALS, SHAPE_KEY_NAMES, SPEECH_MORPHS, UPPER_EXPRESSIONS,
                     DemoHeadMesh)

__all__ = ["BLINKS", "BROWS", "EXPRESSIONS", "GAZE", "MATERIALS", "SHAPE_KEY_NAMES", "SPEECH_MORPHS",
           "UPPER_EXPRESSIONS", "DemoHeadMesh", "build_demo_head_mesh"]
