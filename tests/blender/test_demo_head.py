"""The demo head in Blender: operator, FaceGen shape-key names and what the key shapes do."""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from expressive_speech.operators import demo_head, head_mesh  # noqa: E402

FACEGEN = (
    ["aah", "B,M,P", "bigaah", "ch,J,sh", "D,S,T", "ee", "eh", "F,V", "i", "K", "N", "oh", "ooh,Q", "R", "th", "W"]
    + ["Anger", "Disgust", "Fear", "Sad", "SmileClosed", "SmileOpen", "Surprise"]
    + ["Anger.upper", "Disgust.upper", "Fear.upper", "Sad.upper", "SmileClosed.upper", "SmileOpen.upper",
       "Surprise.upper"]
    + ["BlinkLeft", "BlinkRight"]
    + ["browInnerUp", "browOuterUpLeft", "browOuterUpRight", "browDownLeft", "browDownRight"]
    + [f"eyeLook{d}{s}" for d in ("Up", "Down", "In", "Out") for s in ("Left", "Right")]
)


@pytest.fixture()
def head():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    obj = demo_head.build_demo_head(bpy.context)
    yield obj
    bpy.ops.wm.read_factory_settings(use_empty=True)


@pytest.fixture(scope="module")
def landmarks():
    return head_mesh.build_demo_head_mesh().landmarks


def co(obj, key):
    kb = obj.data.shape_keys.key_blocks[key]
    a = np.empty(len(kb.data) * 3, np.float32)
    kb.data.foreach_get("co", a)
    return a.reshape(-1, 3).astype(np.float64)


def test_every_facegen_name_in_order(head):
    names = [kb.name for kb in head.data.shape_keys.key_blocks]
    assert names == ["Basis"] + FACEGEN
    assert len(names) == 1 + 32 + 13
    assert head.data.shape_keys.use_relative
    assert bpy.context.view_layer.objects.active == head


def test_mesh_is_smooth_with_materials(head):
    me = head.data
    assert 4000 < len(me.vertices) < 12000
    smooth = np.zeros(len(me.polygons), bool)
    me.polygons.foreach_get("use_smooth", smooth)
    assert smooth.all()
    names = [m.name for m in me.materials]
    assert "DemoHead.Skin" in names and "DemoHead.Iris" in names
    skin = me.materials["DemoHead.Skin"].diffuse_color
    iris = me.materials["DemoHead.Iris"].diffuse_color
    assert skin[0] > skin[2] and sum(iris[:3]) < sum(skin[:3])
    idx = np.zeros(len(me.polygons), np.int32)
    me.polygons.foreach_get("material_index", idx)
    assert len(np.unique(idx)) == len(names)
    assert {"eyes", "eyelids", "jaw", "ears", "brows", "hair"} <= set(head.vertex_groups.keys())


def test_lips_open_close(head, landmarks):
    up, lo = landmarks["upper_lip_mid"], landmarks["lower_lip_mid"]

    def gap(key):
        p = co(head, key)
        return p[up, 2] - p[lo, 2]

    basis = gap("Basis")
    assert 0 <= basis < 0.002
    assert gap("aah") > basis + 0.012
    assert gap("B,M,P") == pytest.approx(0.0, abs=1e-4)


def test_mouth_width(head, landmarks):
    left, right = landmarks["mouth_corner_left"], landmarks["mouth_corner_right"]

    def width(key):
        p = co(head, key)
        return p[left, 0] - p[right, 0]

    assert width("ooh,Q") < width("Basis") - 0.01
    assert width("ee") > width("Basis") + 0.008


def test_upper_halves_leave_the_mouth(head, landmarks):
    basis = co(head, "Basis")
    s = basis[:, 2] - basis[landmarks["upper_lip_mid"], 2]
    mouth = (np.abs(s) < 0.015) & (np.abs(basis[:, 0]) < 0.035) & (basis[:, 1] < -0.05)
    assert mouth.sum() > 50
    for e in ("Anger", "Disgust", "Fear", "Sad", "SmileClosed", "SmileOpen", "Surprise"):
        full, upper = co(head, e) - basis, co(head, f"{e}.upper") - basis
        assert np.abs(upper[mouth]).max() < 1e-5, e
        for brow in ("brow_left", "brow_right"):
            np.testing.assert_allclose(upper[landmarks[brow]], full[landmarks[brow]], atol=1e-5)


def test_blink_closes_the_eyelid(head, landmarks):
    for side in ("left", "right"):
        up, lo = landmarks[f"upper_lid_{side}"], landmarks[f"lower_lid_{side}"]
        basis = co(head, "Basis")
        blink = co(head, f"Blink{side.capitalize()}")
        assert basis[up, 2] - basis[lo, 2] > 0.008
        assert blink[up, 2] - blink[lo, 2] < 0.0005


def test_operator_adds_at_cursor_and_reports():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.utils.register_class(demo_head.SPEECH_OT_add_demo_head)
    try:
        bpy.context.scene.cursor.location = (1.0, 2.0, 3.0)
        assert bpy.ops.speech.add_demo_head() == {"FINISHED"}
        assert bpy.ops.speech.add_demo_head() == {"FINISHED"}
        heads = [o for o in bpy.data.objects if o.type == "MESH"]
        assert len(heads) == 2
        obj = bpy.context.view_layer.objects.active
        assert tuple(obj.location) == pytest.approx((1.0, 2.0, 3.0))
        assert len(bpy.data.materials) == len(head_mesh.MATERIALS)  # reused, not duplicated
    finally:
        bpy.utils.unregister_class(demo_head.SPEECH_OT_add_demo_head)
        bpy.ops.wm.read_factory_settings(use_empty=True)


def test_module_registers_nothing_at_import():
    assert demo_head.classes == (demo_head.SPEECH_OT_add_demo_head,)
    assert demo_head.SPEECH_OT_add_demo_head.bl_idname == "speech.add_demo_head"
    assert demo_head.SPEECH_OT_add_demo_head.bl_options == {"REGISTER", "UNDO"}
    assert callable(demo_head.menu_func)


def test_every_shape_key_starts_at_zero():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    from expressive_speech.operators.demo_head import build_demo_head

    obj = build_demo_head(bpy.context)
    assert all(kb.value == 0.0 for kb in obj.data.shape_keys.key_blocks[1:])
