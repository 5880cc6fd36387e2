"""The demo head's vocabulary: shape-key names, materials, part ids, face layout and small shaping helpers."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
SPEECH_MORPHS: tuple[str, ...] = (
    "aah", "B,M,P", "bigaah", "ch,J,sh", "D,S,T", "ee", "eh", "F,V",
    "i", "K", "N", "oh", "ooh,Q", "R", "th", "W",
)
EXPRESSIONS: tuple[str, ...] = ("Anger", "Disgust", "Fear", "Sad", "SmileClosed", "SmileOpen", "Surprise")
UPPER_EXPRESSIONS: tuple[str, ...] = tuple(f"{e}.upper" for e in EXPRESSIONS)
BLINKS: tuple[str, ...] = ("BlinkLeft", "BlinkRight")
# The gesture channels (rules/gestures.toml) under their ARKit names, which the facegen preset maps.
BROWS: tuple[str, ...] = ("browInnerUp", "browOuterUpLeft", "browOuterUpRight", "browDownLeft", "browDownRight")
GAZE: tuple[str, ...] = tuple(f"eyeLook{d}{s}" for d in ("Up", "Down", "In", "Out") for s in ("Left", "Right"))
SHAPE_KEY_NAMES: tuple[str, ...] = SPEECH_MORPHS + EXPRESSIONS + UPPER_EXPRESSIONS + BLINKS + BROWS + GAZE

# Linear RGBA (Workbench and Principled both read linear colours).
MATERIALS: tuple[tuple[str, tuple[float, float, float, float]], ...] = (
    ("Skin", (0.80, 0.46, 0.33, 1.0)),
    ("Lips", (0.62, 0.24, 0.22, 1.0)),
    ("Brows", (0.10, 0.055, 0.03, 1.0)),
    ("Sclera", (0.90, 0.89, 0.85, 1.0)),
    ("Iris", (0.16, 0.08, 0.035, 1.0)),
    ("Pupil", (0.01, 0.01, 0.01, 1.0)),
    ("Mouth", (0.20, 0.035, 0.04, 1.0)),
    ("Teeth", (0.92, 0.90, 0.82, 1.0)),
    ("Tongue", (0.62, 0.22, 0.22, 1.0)),
    ("Hair", (0.045, 0.025, 0.014, 1.0)),
)
MAT_INDEX = {name: i for i, (name, _) in enumerate(MATERIALS)}

# Part ids per vertex.
SKIN, EYE, LID, CAVITY, TEETH_UP, TEETH_LO, TONGUE, EAR, HAIR, BROW = range(10)

# Face layout in metres; the head faces -Y, +X is the character's left.
Z_MOUTH_TARGET = -0.050
MOUTH_HALF_WIDTH = 0.025
EYE_X, EYE_Z, EYE_R = 0.031, 0.024, 0.0122
BROW_Z = 0.043
HINGE = np.array([0.0, 0.012, -0.006])
BASIS_HALF_GAP = 0.0005


@dataclass
class DemoHeadMesh:
    vertices: np.ndarray                      # (N, 3) float64 basis positions
    faces: list[tuple[int, ...]]              # quads and triangles, outward winding
    material_indices: np.ndarray              # (F,) index into MATERIALS
    shape_keys: dict[str, np.ndarray]         # name -> (N, 3) offsets from the basis, in SHAPE_KEY_NAMES order
    landmarks: dict[str, int]                 # named vertex indices (lip midpoints, corners, lid edges, brows)
    vertex_groups: dict[str, np.ndarray] = field(default_factory=dict)  # name -> (N,) weights in [0, 1]

    def shape_positions(self, name: str, value: float = 1.0) -> np.ndarray:
        """Vertex positions with one shape key at `value` (Basis when name == "Basis")."""
        if name == "Basis":
            return self.vertices.copy()
        return self.vertices + value * self.shape_keys[name]



def sm(t):
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def g(x, z, cx, cz, sx, sz):
    return np.exp(-((x - cx) / sx) ** 2 - ((z - cz) / sz) ** 2)

