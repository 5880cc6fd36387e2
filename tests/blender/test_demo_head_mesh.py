"""Pure-numpy checks of the demo head geometry and shape keys (no bpy needed)."""

import importlib.util
import pathlib
import re
import sys

import numpy as np
import pytest

_DIR = pathlib.Path(__file__).resolve().parents[2] / "operators" / "head_mesh"
_spec = importlib.util.spec_from_file_location("demo_head_mesh_under_test", _DIR / "__init__.py",
                                               submodule_search_locations=[str(_DIR)])
# loaded by path so this lane never imports the package (whose operators need bpy)
dhm = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = dhm
_spec.loader.exec_module(dhm)


@pytest.fixture(scope="module")
def head():
    return dhm.build_demo_head_mesh()


def gap(head, key):
    p = head.shape_positions(key)
    return p[head.landmarks["upper_lip_mid"], 2] - p[head.landmarks["lower_lip_mid"], 2]


def width(head, key):
    p = head.shape_positions(key)
    return p[head.landmarks["mouth_corner_left"], 0] - p[head.landmarks["mouth_corner_right"], 0]


def test_module_never_imports_bpy():
    for path in _DIR.glob("*.py"):
        assert not re.search(r"^\s*(import|from)\s+(bpy|\.\.)", path.read_text(), re.M), path


def test_names_and_order(head):
    assert dhm.SHAPE_KEY_NAMES[:16] == (
        "aah", "B,M,P", "bigaah", "ch,J,sh", "D,S,T", "ee", "eh", "F,V",
        "i", "K", "N", "oh", "ooh,Q", "R", "th", "W")
    assert tuple(head.shape_keys) == dhm.SHAPE_KEY_NAMES
    assert len(dhm.SHAPE_KEY_NAMES) == 16 + 7 + 7 + 2 + 5 + 8
    assert dhm.SHAPE_KEY_NAMES[-13:] == dhm.BROWS + dhm.GAZE
    for e in ("Anger", "Disgust", "Fear", "Sad", "SmileClosed", "SmileOpen", "Surprise"):
        assert e in head.shape_keys and f"{e}.upper" in head.shape_keys


def test_geometry_sane(head):
    v = head.vertices
    assert 4000 < len(v) < 12000
    assert np.isfinite(v).all()
    assert len(head.material_indices) == len(head.faces)
    assert head.material_indices.max() < len(dhm.MATERIALS)
    used = np.unique(np.concatenate([np.asarray(f) for f in head.faces]))
    assert used.min() == 0 and used.max() == len(v) - 1 and len(used) == len(v)
    for f in head.faces:
        assert len(set(f)) == len(f) in (3, 4)
    for k in head.shape_keys.values():
        assert k.shape == v.shape and np.isfinite(k).all()
        assert np.abs(k).max() < 0.05
    # symmetric about x = 0
    mirrored = v * [-1, 1, 1]
    d = np.min(np.linalg.norm(v[::7, None, :] - mirrored[None, :, :], axis=2), axis=1)
    assert d.max() < 1e-6


def test_every_key_moves_something(head):
    for name, off in head.shape_keys.items():
        assert np.abs(off).max() > 5e-4, name


def test_lip_gap(head):
    basis = gap(head, "Basis")
    assert 0 <= basis < 0.002
    assert gap(head, "B,M,P") == pytest.approx(0.0, abs=1e-4)
    assert gap(head, "aah") > basis + 0.012
    assert gap(head, "bigaah") > gap(head, "aah") + 0.004
    assert gap(head, "oh") > gap(head, "ooh,Q") > basis
    assert gap(head, "SmileOpen") > 0.008 and gap(head, "Surprise") > 0.015


def test_mouth_width(head):
    basis = width(head, "Basis")
    assert width(head, "ooh,Q") < basis - 0.012
    assert width(head, "W") < basis - 0.012
    assert width(head, "oh") < basis - 0.008
    assert width(head, "ee") > basis + 0.008
    assert width(head, "SmileClosed") > basis + 0.006


def test_rounded_shapes_protrude(head):
    mid = head.landmarks["upper_lip_mid"]
    for key in ("ooh,Q", "W", "oh"):
        assert head.shape_keys[key][mid, 1] < -0.004, key   # forward is -Y


def test_fv_lower_lip_tucks_up_and_back(head):
    lo = head.landmarks["lower_lip_mid"]
    off = head.shape_keys["F,V"][lo]
    assert off[2] > 0.002 and off[1] > 0.003


def test_upper_halves(head):
    v = head.vertices
    s = v[:, 2] - v[head.landmarks["upper_lip_mid"], 2]
    mouth = (np.abs(s) < 0.015) & (np.abs(v[:, 0]) < 0.035) & (v[:, 1] < -0.05)
    for e in dhm.EXPRESSIONS:
        full, upper = head.shape_keys[e], head.shape_keys[f"{e}.upper"]
        assert np.abs(upper[mouth]).max() < 1e-6, e
        for brow in ("brow_left", "brow_right"):
            np.testing.assert_allclose(upper[head.landmarks[brow]], full[head.landmarks[brow]], atol=1e-6)
        assert np.all(np.linalg.norm(upper, axis=1) <= np.linalg.norm(full, axis=1) + 1e-9)
    assert head.shape_keys["Surprise.upper"][head.landmarks["brow_left"], 2] > 0.002
    assert head.shape_keys["Anger.upper"][head.landmarks["brow_left"], 2] < -0.001


def test_blink_closes_one_eye(head):
    for side, other in (("left", "right"), ("right", "left")):
        key = f"Blink{side.capitalize()}"
        p = head.shape_positions(key)
        up, lo = head.landmarks[f"upper_lid_{side}"], head.landmarks[f"lower_lid_{side}"]
        basis_open = head.vertices[up, 2] - head.vertices[lo, 2]
        assert basis_open > 0.008
        assert p[up, 2] - p[lo, 2] < 0.0005
        o_up, o_lo = head.landmarks[f"upper_lid_{other}"], head.landmarks[f"lower_lid_{other}"]
        assert np.abs(head.shape_keys[key][[o_up, o_lo]]).max() == 0.0
    assert head.vertices[head.landmarks["upper_lid_left"], 0] > 0  # the character's left is +X


def test_brow_keys_raise_and_lower_each_side(head):
    lm = head.landmarks
    k = head.shape_keys
    for b in ("brow_left", "brow_right"):
        assert k["browInnerUp"][lm[b], 2] > 0.0005
        assert k["Surprise"][lm[b], 2] > 0.003
    assert k["browOuterUpLeft"][lm["brow_left"], 2] > 0.001
    assert abs(k["browOuterUpLeft"][lm["brow_right"], 2]) < 0.1 * k["browOuterUpLeft"][lm["brow_left"], 2]
    assert k["browDownRight"][lm["brow_right"], 2] < -0.001
    assert abs(k["browDownRight"][lm["brow_left"], 2]) < 0.1 * abs(k["browDownRight"][lm["brow_right"], 2])


def test_brows_lie_on_the_forehead(head):
    """The brow strips touch the skin under them: no floating brows."""
    brow = head.vertex_groups["brows"] > 0
    skin = head.vertices[(head.vertex_groups["brows"] == 0) & (head.vertices[:, 1] < -0.05)
                         & (np.abs(head.vertices[:, 2] - 0.045) < 0.02)]
    d = np.min(np.linalg.norm(head.vertices[brow][:, None, :] - skin[None, ::2, :], axis=2), axis=1)
    assert d.max() < 0.004


def test_gaze_keys_turn_the_eyes(head):
    eyes = head.vertex_groups["eyes"] > 0
    v = head.vertices
    for key, axis, sign in (("eyeLookUpLeft", 2, 1), ("eyeLookDownRight", 2, -1), ("eyeLookOutLeft", 0, 1),
                            ("eyeLookInLeft", 0, -1), ("eyeLookOutRight", 0, -1), ("eyeLookInRight", 0, 1)):
        off = head.shape_keys[key]
        moved = eyes & (np.linalg.norm(off, axis=1) > 1e-6)
        assert moved.any(), key
        left = v[moved, 0].mean() > 0
        assert left == ("Left" in key), key
        pupil = moved & (v[:, 1] < v[moved, 1].min() + 0.002)   # the front of the eyeball
        assert sign * off[pupil, axis].mean() > 0.002, key
        # the eyeball turns: its vertices keep their distance from its centre
        c = v[moved].mean(0)
        np.testing.assert_allclose(np.linalg.norm(v[moved] + off[moved] - c, axis=1),
                                   np.linalg.norm(v[moved] - c, axis=1), atol=2e-4)


def test_a_person_not_an_egg(head):
    """Ears at the sides, hair on the crown, a neck narrower than the head, teeth behind the lips."""
    v = head.vertices
    ears = v[head.vertex_groups["ears"] > 0]
    assert len(ears) and np.abs(ears[:, 0]).min() > 0.05 and ears[:, 0].max() > 0 > ears[:, 0].min()
    hair = v[head.vertex_groups["hair"] > 0]
    assert hair[:, 2].max() >= v[:, 2].max() - 1e-9 and hair[:, 2].min() > -0.08
    neck = v[(v[:, 2] < -0.15) & (v[:, 2] > -0.18)]
    assert 0.04 < np.abs(neck[:, 0]).max() < 0.8 * np.abs(v[np.abs(v[:, 2]) < 0.01][:, 0]).max()
    inside = head.vertex_groups["mouth_inside"] > 0
    lip_y = v[head.landmarks["upper_lip_mid"], 1]
    assert v[inside, 1].min() > lip_y   # behind the lips at rest
