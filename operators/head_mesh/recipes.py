"""Each FaceGen shape key as a set of rig parameters, and the upper-face mask of the half-shapes."""

from __future__ import annotations

import numpy as np

from .deform import FaceRig, rig_offsets
from .layout import BLINKS, BROWS, CAVITY, EXPRESSIONS, GAZE, LID, SHAPE_KEY_NAMES, SPEECH_MORPHS, TEETH_LO, TEETH_UP, \
    TONGUE, sm

# Phoneme and expression recipes: jaw in degrees, lengths in metres, lid amounts 1 = closed.
MM = 0.001
SPEECH_RECIPES = {
    "aah": dict(jaw=10, up=2.2 * MM, lo=1.0 * MM),
    "B,M,P": dict(press=1.0, protrude=0.5 * MM),
    "bigaah": dict(jaw=16, up=3.8 * MM, lo=2.0 * MM, width=3.0 * MM),
    "ch,J,sh": dict(jaw=3, up=3.5 * MM, lo=3.0 * MM, width=-4.5 * MM, protrude=4.5 * MM, pw=0.7),
    "D,S,T": dict(jaw=2.5, up=1.8 * MM, lo=1.2 * MM, width=1.5 * MM, tongue_up=0.6),
    "ee": dict(jaw=2.5, up=1.8 * MM, lo=1.8 * MM, width=6.0 * MM, corner_z=1.0 * MM, pw=1.4),
    "eh": dict(jaw=6, up=1.8 * MM, lo=1.6 * MM, width=3.0 * MM),
    "F,V": dict(up=3.5 * MM, tuck=1.0, pw=0.8),
    "i": dict(jaw=3.5, up=1.6 * MM, lo=1.6 * MM, width=4.5 * MM, pw=1.2),
    "K": dict(jaw=5, up=1.2 * MM, lo=1.0 * MM, width=1.0 * MM),
    "N": dict(jaw=3, up=1.0 * MM, lo=0.6 * MM, tongue_up=1.0),
    "oh": dict(jaw=7, up=3.0 * MM, lo=2.5 * MM, width=-7.5 * MM, protrude=5.5 * MM, pw=0.35),
    "ooh,Q": dict(jaw=2.5, up=2.2 * MM, lo=2.2 * MM, width=-10.0 * MM, protrude=8.0 * MM, pw=0.35),
    "R": dict(jaw=3, up=2.0 * MM, lo=1.5 * MM, width=-4.0 * MM, protrude=4.0 * MM, pw=0.75),
    "th": dict(jaw=3, up=1.0 * MM, lo=1.8 * MM, tongue_out=1.0),
    "W": dict(jaw=1.5, up=1.2 * MM, lo=1.2 * MM, width=-12.0 * MM, protrude=9.5 * MM, pw=0.35),
}
EXPRESSION_RECIPES = {
    "Anger": dict(brow_down=4.0 * MM, brow_squeeze=2.0 * MM, snarl=2.5 * MM, wrinkle=0.6, jaw=3,
                  up=1.5 * MM, lo=2.5 * MM, width=3.0 * MM, lid_l=0.35, corner_z=-1.0 * MM),
    "Disgust": dict(snarl=4.0 * MM, wrinkle=1.0, brow_down=2.5 * MM, brow_squeeze=1.0 * MM, lid_l=0.4,
                    corner_z=-2.0 * MM, cheek=1.5 * MM, jaw=1, lo=0.8 * MM, protrude=-1.0 * MM),
    "Fear": dict(brow_inner=6.0 * MM, brow_outer=2.0 * MM, brow_squeeze=1.5 * MM, lid_u=-0.45, jaw=5,
                 width=5.0 * MM, corner_z=-1.5 * MM, lo=2.5 * MM, up=0.8 * MM),
    "Sad": dict(corner_z=-4.0 * MM, corner_x=-1.0 * MM, brow_inner=5.0 * MM, brow_outer=-1.5 * MM,
                brow_squeeze=1.0 * MM, lid_u=0.2, protrude=1.0 * MM),
    "SmileClosed": dict(corner_z=6.0 * MM, corner_x=4.0 * MM, cheek=3.0 * MM, width=3.0 * MM, lid_l=0.3),
    "SmileOpen": dict(corner_z=6.0 * MM, corner_x=4.0 * MM, cheek=3.5 * MM, width=4.0 * MM, lid_l=0.3,
                      jaw=6, up=3.0 * MM, lo=2.5 * MM, pw=1.3),
    "Surprise": dict(brow_inner=6.5 * MM, brow_outer=6.5 * MM, lid_u=-0.5, jaw=12, width=-2.0 * MM,
                     up=1.0 * MM, lo=1.0 * MM),
}


def upper_mask(r: FaceRig) -> np.ndarray:
    """1 above the mouth region, 0 on mouth and jaw, smooth between."""
    s = r.v[:, 2] - r.z_m
    m = sm((s - 0.016) / 0.026)
    m = np.where(np.isin(r.part, (CAVITY, TEETH_UP, TEETH_LO, TONGUE)), 0.0, m)
    m = np.where(r.part == LID, 1.0, m)
    return m



LOOK = 18.0   # degrees an eyeLook key turns the eye
GESTURE_RECIPES = {
    "BlinkLeft": dict(lid_u_L=1.0, lid_l_L=0.05),
    "BlinkRight": dict(lid_u_R=1.0, lid_l_R=0.05),
    "browInnerUp": dict(brow_inner=5.0 * MM),
    "browOuterUpLeft": dict(brow_outer_L=5.0 * MM),
    "browOuterUpRight": dict(brow_outer_R=5.0 * MM),
    "browDownLeft": dict(brow_down_L=3.5 * MM),
    "browDownRight": dict(brow_down_R=3.5 * MM),
    "eyeLookUpLeft": dict(look_up_L=LOOK, lid_u_L=-0.15),
    "eyeLookUpRight": dict(look_up_R=LOOK, lid_u_R=-0.15),
    "eyeLookDownLeft": dict(look_up_L=-LOOK, lid_u_L=0.25),
    "eyeLookDownRight": dict(look_up_R=-LOOK, lid_u_R=0.25),
    "eyeLookInLeft": dict(look_left_L=-LOOK),
    "eyeLookInRight": dict(look_left_R=LOOK),
    "eyeLookOutLeft": dict(look_left_L=LOOK),
    "eyeLookOutRight": dict(look_left_R=-LOOK),
}


def make_keys(rig: FaceRig) -> dict[str, np.ndarray]:
    """Every shape key's offsets from the basis, in SHAPE_KEY_NAMES order."""
    keys: dict[str, np.ndarray] = {}
    for name in SPEECH_MORPHS:
        keys[name] = rig_offsets(rig, **SPEECH_RECIPES[name])
    for name in EXPRESSIONS:
        keys[name] = rig_offsets(rig, **EXPRESSION_RECIPES[name])
    mask = upper_mask(rig)
    for name in EXPRESSIONS:
        keys[f"{name}.upper"] = keys[name] * mask[:, None]
    for name in BLINKS + BROWS + GAZE:
        keys[name] = rig_offsets(rig, **GESTURE_RECIPES[name])
    assert tuple(keys) == SHAPE_KEY_NAMES
    return keys
