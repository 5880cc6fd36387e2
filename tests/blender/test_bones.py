"""Head and eye bones (issue 13): a face under an armature nods its head bone and turns its eye bones from the
speech, in a strip of the line's own on the armature, beside the animator's own animation (bpy 4.5 and 5.2)."""

import json
import math
import struct

import pytest

bpy = pytest.importorskip("bpy")

import numpy as np  # noqa: E402
from mathutils import Euler, Vector  # noqa: E402

from expressive_speech.core import load_rig  # noqa: E402
from expressive_speech.operators import blender_api as api  # noqa: E402
from expressive_speech.operators import bones, cli, lines, live, manage, speaking  # noqa: E402
from expressive_speech.props import rig_table  # noqa: E402
from faces import fcurve_keys, make_armature, make_mesh  # noqa: E402  (tests/blender is on sys.path: no __init__.py)

LINE = "Did you see the photographer on the mountain? <angry>I remembered the elephant."
FACEGEN = ("aah", "B,M,P", "bigaah", "ch,J,sh", "D,S,T", "ee", "eh", "F,V", "i", "K", "N", "oh", "ooh,Q", "R",
           "th", "W", "Anger", "Surprise", "SmileClosed")


def _armature(name="Avatar", head="Head", eyes=("LeftEye", "RightEye")):
    """A Ready Player Me-like armature: Hips → Spine → Neck → Head, eye bones in front of the head."""
    chain = [("Hips", (0, 0, 1.0), (0, 0, 1.1), None), ("Spine", (0, 0, 1.1), (0, 0, 1.45), "Hips"),
             ("Neck", (0, 0, 1.45), (0, 0, 1.55), "Spine"), (head, (0, 0, 1.55), (0, 0, 1.75), "Neck")]
    eye_bones = [(bone, (x, -0.08, 1.65), (x, -0.1, 1.65), head)  # the character's left is +X (it faces -Y)
                 for bone, x in zip(eyes, (0.03, -0.03))]
    return make_armature(name, chain + eye_bones)


def _face(arm=None, keys=FACEGEN, name="Face"):
    return make_mesh(name, keys, parent=arm)


def _animators_own(arm):
    """The animator's body animation: an active action on the hips, a 'Walk' strip turning the head 10°."""
    ad = arm.animation_data_create()
    for bone in arm.pose.bones:
        bone.rotation_mode = "QUATERNION"
    hb = arm.pose.bones["Head"]
    hb.rotation_quaternion = Euler((0, math.radians(10), 0)).to_quaternion()  # about the bone: up
    hb.keyframe_insert("rotation_quaternion", frame=1)
    hb.keyframe_insert("rotation_quaternion", frame=200)
    walk = ad.action
    walk.name = "Walk"
    track = ad.nla_tracks.new()
    track.name = "Body"
    strip = track.strips.new("Walk", 1, walk)
    slot = api.action_slot(walk, "OBJECT")
    if slot is not None:  # 4.4+: a strip plays one slot of its action
        strip.action_slot = slot
    ad.action = None
    hips = arm.pose.bones["Hips"]
    hips.location = (0, 0, 0.1)
    hips.keyframe_insert("location", frame=1)
    hips.location = (0, 0, 0)
    hips.keyframe_insert("location", frame=40)
    ad.action.name = "Idle"
    hb.rotation_quaternion = (1, 0, 0, 0)
    return ad


def _nla_state(arm):
    ad = arm.animation_data
    return {"active": ad.action.name if ad.action else None,
            "tracks": [(t.name, [(s.name, s.action.name, s.frame_start, s.frame_end, s.blend_type) for s in t.strips])
                       for t in ad.nla_tracks if not any(s.action and s.action.get(bones.PROP_BONES) for s in t.strips)],
            "keys": {a.name: fcurve_keys(a) for a in (bpy.data.actions["Walk"], bpy.data.actions["Idle"])}}


def _speak(face, text=LINE, start=1):
    props = bpy.context.scene.expressive_speech
    settings = speaking.core_settings(props, {"rig": "AUTO"}, face)
    return speaking.speak_on(bpy.context.scene, face, text, settings, speaking.SpeakOptions(start_frame=start),
                             rig=rig_table.rig_for(face))


def _ours(arm):
    return [(s, s.action) for t in (arm.animation_data.nla_tracks if arm.animation_data else ()) for s in t.strips
            if s.action is not None and s.action.get(bones.PROP_BONES)]


def _turn(arm, bone, frames, axis=(0, -1, 0)):
    """The bone's pose rotation (against its rest) applied to ``axis`` (the face's forward), per frame."""
    scene = bpy.context.scene
    out = []
    for f in frames:
        scene.frame_set(int(f))
        pb = arm.evaluated_get(bpy.context.evaluated_depsgraph_get()).pose.bones[bone]
        rot = pb.matrix.to_3x3() @ pb.bone.matrix_local.to_3x3().inverted()
        out.append(tuple(rot @ Vector(axis)))
    return np.array(out)


def _avatar_speaks():
    """An avatar that spoke LINE: (armature, face, its bone strip)."""
    arm = _armature()
    face = _face(arm)
    _speak(face)
    (strip, _a), = _ours(arm)
    return arm, face, strip


@pytest.fixture
def scene(addon):
    addon.expressive_speech.use_blinks = False
    return addon


def test_head_nods_in_a_strip_of_its_own_beside_the_animators_animation(scene):
    arm = _armature()
    ad = _animators_own(arm)
    before = _nla_state(arm)
    face = _face(arm)
    result = _speak(face)
    (strip, action), = _ours(arm)
    assert result.armature == arm.name and arm.name in result.summary(face.name)
    assert strip.blend_type == "COMBINE" and strip.extrapolation == "NOTHING"
    assert strip.frame_start == pytest.approx(1.0)
    assert action.get(bones.PROP_BONES) == face.name
    assert action[speaking.PROP_TEXT] == result.action[speaking.PROP_TEXT]
    paths = {fc.data_path for bag in api._all_fcurve_collections(action) for fc in bag}
    assert 'pose.bones["Head"].rotation_quaternion' in paths
    assert _nla_state(arm) == before  # the animator's action, strips and keys untouched
    # the head looks down at the nods, on top of the walk's 10° turn (the strip combines, not replaces)
    frames = np.arange(strip.frame_start, strip.frame_end, 2)
    fwd = _turn(arm, "Head", frames)
    assert fwd[:, 2].min() < -math.sin(math.radians(1.0))
    assert np.ptp(fwd[:, 2]) > math.sin(math.radians(1.0))
    walk_x = math.sin(math.radians(10))
    assert np.allclose(_turn(arm, "Head", [strip.frame_end + 20])[0], (walk_x, -math.cos(math.radians(10)), 0),
                       atol=1e-4)  # after the line: the walk alone
    assert np.abs(fwd[:, 0] - walk_x).max() < 0.05  # the walk's yaw kept during the line
    assert ad.action.name == "Idle"


def test_eye_bones_follow_the_gaze_when_the_face_has_no_eyelook_keys(scene):
    arm = _armature()
    face = _face(arm)  # FaceGen names: no eyeLook keys
    _speak(face)
    (_strip, action), = _ours(arm)
    paths = {fc.data_path for bag in api._all_fcurve_collections(action) for fc in bag}
    assert {'pose.bones["LeftEye"].rotation_quaternion', 'pose.bones["RightEye"].rotation_quaternion'} <= paths
    frames = np.arange(1, _strip.frame_end, 1)
    look = _turn(arm, "LeftEye", frames)  # where the eye looks (at rest: forward, -Y)
    assert np.abs(look[:, [0, 2]]).max() > math.sin(math.radians(1.0))
    np.testing.assert_allclose(look, _turn(arm, "RightEye", frames), atol=1e-5)


def test_eye_bones_stay_when_the_face_has_eyelook_keys(scene):
    arm = _armature()
    face = _face(arm, load_rig("arkit").wanted())
    _speak(face)
    (_strip, action), = _ours(arm)
    paths = {fc.data_path for bag in api._all_fcurve_collections(action) for fc in bag}
    assert paths == {'pose.bones["Head"].rotation_quaternion'}


def test_euler_bones_get_euler_curves(scene):
    arm = _armature()
    arm.pose.bones["Head"].rotation_mode = "YXZ"
    _speak(_face(arm))
    (_strip, action), = _ours(arm)
    paths = {fc.data_path for bag in api._all_fcurve_collections(action) for fc in bag}
    assert 'pose.bones["Head"].rotation_euler' in paths
    assert 'pose.bones["Head"].rotation_quaternion' not in paths
    fwd = _turn(arm, "Head", np.arange(1, _strip.frame_end, 2))
    assert fwd[:, 2].min() < -math.sin(math.radians(1.0))


def test_respeak_replaces_clear_removes_only_ours(scene):
    arm = _armature()
    _animators_own(arm)
    before = _nla_state(arm)
    face = _face(arm)
    _speak(face, start=1)
    _speak(face, "And once more, louder?", start=1)  # the same frame: replaces the line
    assert len(_ours(arm)) == 1
    assert _ours(arm)[0][1][speaking.PROP_TEXT] == "And once more, louder?"
    _speak(face, "A second line.", start=200)
    assert len(_ours(arm)) == 2
    names = [a.name for _s, a in _ours(arm)]
    manage.clear_lines(scene, face)
    assert _ours(arm) == []
    assert not [n for n in names if n in bpy.data.actions]
    assert _nla_state(arm) == before


def test_deleting_the_line_strip_drops_its_head_strip(scene):
    arm = _armature()
    face = _face(arm)
    _speak(face)
    _speak(face, "Another line.", start=150)
    key = face.data.shape_keys
    first = next(s for t in key.animation_data.nla_tracks for s in t.strips if s.frame_start < 100)
    api.remove_nla_strips(key, lambda s: s == first)
    live.reapply(bpy.context)
    assert [a[speaking.PROP_TEXT] for _s, a in _ours(arm)] == ["Another line."]


def test_bake_keeps_the_head_strip_playing(scene):
    arm, face, strip = _avatar_speaks()
    frames = np.arange(1, strip.frame_end, 3)
    before = _turn(arm, "Head", frames)
    assert bpy.ops.speech.bake() == {"FINISHED"}
    assert not strip.mute
    np.testing.assert_allclose(_turn(arm, "Head", frames), before, atol=1e-5)
    _speak(face, "After the bake.", start=1)  # unbakes; the new line's head strip replaces the old
    assert [a[speaking.PROP_TEXT] for _s, a in _ours(arm)] == ["After the bake."]


def test_save_and_reopen_keeps_the_head_strip(scene, tmp_path):
    arm, face, strip = _avatar_speaks()
    frames = np.arange(1, strip.frame_end, 3)
    before = _turn(arm, "Head", frames)
    path = str(tmp_path / "avatar.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    arm = bpy.data.objects["Avatar"]
    assert len(_ours(arm)) == 1
    np.testing.assert_allclose(_turn(arm, "Head", frames), before, atol=1e-5)
    manage.clear_lines(bpy.context.scene, bpy.data.objects["Face"])
    assert _ours(arm) == []


def test_a_face_without_armature_still_speaks(scene):
    face = _face(None)
    result = _speak(face)
    assert result.armature == "" and result.key_count > 0
    assert not [a for a in bpy.data.actions if a.get(bones.PROP_BONES)]


def test_bone_names_by_list_and_override(scene):
    arm = _armature("Mixamo", head="mixamorig1:Head", eyes=("mixamorig1:LeftEye", "mixamorig1:RightEye"))
    assert bones.rig_bones(arm) == ("mixamorig1:Head", ("mixamorig1:LeftEye", "mixamorig1:RightEye"))
    arm.speech_head_bone = "Neck"
    arm.speech_eye_bones = "-"
    assert bones.rig_bones(arm) == ("Neck", ())


def test_a_bone_field_naming_no_bone_warns_and_falls_back(scene):
    arm = _armature()
    arm.speech_head_bone = "Hed"  # a typo
    arm.speech_eye_bones = "LeftEye, RightEy"
    result = _speak(_face(arm))
    warned = [w for w in result.warnings if "has no bone" in w]
    assert len(warned) == 1 and "'Hed'" in warned[0] and "'RightEy'" in warned[0] and "'LeftEye'" not in warned[0]
    assert bones.rig_bones(arm) == ("Head", ("LeftEye", "RightEye"))  # not one eye alone
    assert len(_ours(arm)) == 1  # the head still nods (found by its usual name)
    arm.speech_head_bone, arm.speech_eye_bones = "Head", "LeftEye, RightEye"
    assert not [w for w in _speak(bpy.data.objects["Face"]).warnings if "has no bone" in w]


def test_live_gesture_strength_and_rules_rows_rewrite_the_head(scene):
    arm, face, strip = _avatar_speaks()
    frames = np.arange(1, strip.frame_end, 1)
    nod = -_turn(arm, "Head", frames)[:, 2].min()
    scene.expressive_speech.gesture_strength = 0.5  # live: the lines are re-animated
    (strip, _a), = _ours(arm)
    assert -_turn(arm, "Head", frames)[:, 2].min() == pytest.approx(nod / 2, rel=0.15)
    scene.expressive_speech.use_gestures = False
    assert _ours(arm) == []
    scene.expressive_speech.use_gestures = True
    assert len(_ours(arm)) == 1


def test_armature_active_action_on_the_head_warns(scene):
    arm = _armature()
    hb = arm.pose.bones["Head"]
    hb.keyframe_insert("rotation_quaternion", frame=1)  # an active action keying the head (REPLACE)
    result = _speak(_face(arm))
    assert any("push it down" in w for w in result.warnings)
    assert arm.animation_data.action is not None and not arm.animation_data.action.get(bones.PROP_BONES)


def test_headless_speak_turns_the_head(scene, capsys, tmp_path):
    arm = _armature()
    _face(arm)
    src, out = str(tmp_path / "in.blend"), str(tmp_path / "out.blend")
    bpy.ops.wm.save_as_mainfile(filepath=src)
    assert cli.run(["--text", LINE, "--object", "Face", "--output", out]) == 0, capsys.readouterr()
    bpy.ops.wm.open_mainfile(filepath=out)
    assert len(_ours(bpy.data.objects["Avatar"])) == 1


def test_the_rules_panels_nod_row_turns_the_head_live(scene):
    arm, face, strip = _avatar_speaks()
    frames = np.arange(1, strip.frame_end, 1)
    nod = -_turn(arm, "Head", frames)[:, 2].min()
    bpy.ops.speech.rules_edit()
    row = next(r for r in scene.expressive_speech_rules.gestures if r.name == "accent.nod")
    row.value *= 3
    assert -_turn(arm, "Head", frames)[:, 2].min() > 1.5 * nod


def test_the_users_unkeyed_pose_is_held_and_given_back(scene):
    arm = _armature()
    hb = arm.pose.bones["Head"]
    hb.rotation_mode = "QUATERNION"
    hb.rotation_quaternion = Euler((0, math.radians(20), 0)).to_quaternion()  # posed by hand, not keyed
    posed = _turn(arm, "Head", [1])[0]
    face = _face(arm)
    _speak(face)
    (strip, _a), = _ours(arm)
    during = _turn(arm, "Head", np.arange(1, strip.frame_end, 2))
    assert np.abs(during[:, 0] - posed[0]).max() < 0.05  # the turn stays under the nods
    assert during[:, 2].min() < -math.sin(math.radians(1.0))
    np.testing.assert_allclose(_turn(arm, "Head", [strip.frame_end + 30])[0], posed, atol=1e-5)
    manage.clear_lines(scene, face)
    assert not arm.animation_data.nla_tracks  # our strips and the pose hold are gone
    np.testing.assert_allclose(_turn(arm, "Head", [1])[0], posed, atol=1e-5)
    assert bones.PROP_POSE not in arm


def test_a_face_deformed_by_an_armature_modifier_turns_that_armature(scene):
    arm = _armature()
    face = _face(None)
    face.modifiers.new("Armature", "ARMATURE").object = arm
    assert _speak(face).armature == arm.name and len(_ours(arm)) == 1


def test_a_y_up_rig_nods_down_too(scene):
    """An FBX rig kept in its own axes: the head bone points +Y, the face looks +Z."""
    arm = make_armature("Yup", [("Head", (0, 1.55, 0), (0, 1.75, 0), None)])
    face = _face(arm)
    _speak(face)
    (strip, _a), = _ours(arm)
    fwd = _turn(arm, "Head", np.arange(1, strip.frame_end, 2), axis=(0, 0, 1))
    assert fwd[:, 1].min() < -math.sin(math.radians(1.0)) and fwd[:, 1].max() < 1e-4


def test_an_armature_never_evaluated_has_no_pose_yet(scene):
    """A script's fresh armature (no pose until the depsgraph builds one): found by its bones' names."""
    data = bpy.data.armatures.new("Fresh")
    arm = bpy.data.objects.new("Fresh", data)
    scene.collection.objects.link(arm)
    assert arm.pose is None or len(arm.pose.bones) == 0
    face = _face(arm)
    assert _speak(face).key_count > 0 and _ours(arm) == []


class _Layout:
    """Records what a panel draws; a property or collection name the data lacks raises (no UI needed)."""

    def __init__(self, log):
        self.log = log

    def __getattr__(self, name):
        def call(*a, **k):
            if name in ("prop", "prop_search"):
                self.log.append((name, a[1], getattr(a[0], a[1])))
                if name == "prop_search":
                    getattr(a[2], a[3])
            elif name == "template_list":
                self.log.append((name, a[0], len(getattr(a[2], a[3])), getattr(a[4], a[5])))
            elif name in ("label", "operator"):
                self.log.append((name, a[0] if a else k.get("text")))
            return self
        return call


def test_the_panels_draw_the_new_rows_and_the_bone_fields(scene):
    from expressive_speech.panels import rules as rules_panel
    from expressive_speech.panels import speak as speak_panel

    arm = _armature()
    _face(arm)
    bpy.ops.speech.rules_edit()
    tables = scene.expressive_speech_rules

    def draw(panel):
        log = []
        panel.draw(type("Self", (), {"layout": _Layout(log), "table": getattr(panel, "table", ""),
                                     "draw_table": getattr(panel, "draw_table", None)})(), bpy.context)
        return log

    log = draw(speak_panel.SPEECH_PT_animation)
    assert ("prop_search", "speech_head_bone", "") in log and ("prop", "speech_eye_bones", "") in log
    log = draw(rules_panel.SPEECH_PT_rules_prosody)
    assert any(e[0] == "label" and "next Speak" in e[1] for e in log)
    assert ("template_list", "SPEECH_UL_prosody", len(tables.prosody), 0) in log
    log = draw(rules_panel.SPEECH_PT_rules_gestures)
    assert ("template_list", "SPEECH_UL_gestures", len(tables.gestures), 0) in log
    assert ("prop", "gesture_strength", scene.expressive_speech.gesture_strength) in log
    for ul, rows in ((rules_panel.SPEECH_UL_prosody, tables.prosody), (rules_panel.SPEECH_UL_gestures, tables.gestures),
                     (rules_panel.SPEECH_UL_gesture_emotions, tables.gesture_emotions)):
        log = []
        ul.draw_item(None, bpy.context, _Layout(log), tables, rows[0], 0, tables, "", 0)
        assert any(e[0] == "prop" for e in log)


def _gltf_state(arm, face):
    """What the export must leave as it found: NLA tracks, strips, mutes, solos, active actions and slots of the
    armature and the face's shape keys, the pose, the selection and the active object."""
    def anim(ad):
        if ad is None:
            return None
        return {"action": ad.action.name if ad.action else None,
                "slot": getattr(ad, "action_slot", None) and ad.action_slot.identifier,
                "tracks": [(t.name, t.is_solo, t.mute, [(s.name, s.action.name, s.mute, s.frame_start, s.frame_end)
                                                       for s in t.strips]) for t in ad.nla_tracks]}
    return {"arm": anim(arm.animation_data), "face": anim(face.data.shape_keys.animation_data),
            "pose": {b.name: [tuple(getattr(b, p)) for p in ("location", "rotation_quaternion", "rotation_euler",
                                                              "rotation_axis_angle", "scale")] for b in arm.pose.bones},
            "selected": sorted(o.name for o in bpy.context.view_layer.objects if o.select_get()),
            "active": bpy.context.view_layer.objects.active.name, "actions": sorted(a.name for a in bpy.data.actions)}


_WIDTH = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}


def _channels(path, doc, animation, node, target):
    """The keyframe values (one row per key) of ``animation``'s ``target`` channels on the node named ``node``,
    read from the GLB's binary chunk (float accessors, tightly packed as the exporter writes them)."""
    with open(path, "rb") as fh:
        data = fh.read()
    json_size = struct.unpack_from("<I", data, 12)[0]
    binary = data[20 + json_size + 8:]
    ids = [i for i, n in enumerate(doc["nodes"]) if n.get("name") == node]
    out = []
    for c in animation["channels"]:
        if c["target"].get("node") in ids and c["target"]["path"] == target:
            acc = doc["accessors"][animation["samplers"][c["sampler"]]["output"]]
            view = doc["bufferViews"][acc["bufferView"]]
            assert acc["componentType"] == 5126  # FLOAT
            start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
            values = np.frombuffer(binary, np.float32, acc["count"] * _WIDTH[acc["type"]], start)
            out.append(values.reshape(acc["count"], -1))
    return out


LONG_ID = "scene_12_take_3_" + "x" * 60  # longer than an NLA track's name


@pytest.mark.parametrize("bound", ["parented", "skinned"])
def test_gltf_clips_carry_the_head_and_eye_bones(scene, capsys, tmp_path, bound):
    """--batch --export-gltf on a face under an armature (its child, or deformed by it): per line one animation
    with the face's weights and the head and eye bones' rotations; the armature's own animation stays out."""
    arm = _armature()
    _animators_own(arm)
    face = _face(arm if bound == "parented" else None)
    if bound == "skinned":
        face.modifiers.new("Armature", "ARMATURE").object = arm
        face.vertex_groups.new(name="Head").add(range(len(face.data.vertices)), 1.0, "REPLACE")
    rows = [{"id": "hello", "character": "Face", "text": LINE},
            {"id": LONG_ID, "character": "Face", "text": "Well, I never saw it. <happy>But the lake was so beautiful!"}]
    manifest = tmp_path / "lines.jsonl"
    manifest.write_text("".join(json.dumps(r) + "\n" for r in rows), encoding="utf-8")
    folder = tmp_path / "gltf"
    assert cli.run(["--batch", str(manifest), "--silent", "--export-gltf", str(folder)]) == 0, capsys.readouterr()
    doc = api.read_glb_json(str(folder / "Face.glb"))
    assert sorted(a["name"] for a in doc["animations"]) == ["hello", LONG_ID]
    names = {n.get("name") for n in doc["nodes"]}
    assert {"Face", "Head", "LeftEye", "RightEye"} <= names
    glb = str(folder / "Face.glb")
    for animation in doc["animations"]:
        (weights,) = _channels(glb, doc, animation, "Face", "weights")
        assert weights.max() > 0.1
        for bone in ("Head", "LeftEye"):
            (rotation,) = _channels(glb, doc, animation, bone, "rotation")
            assert len(rotation) > 2 and np.ptp(rotation, axis=0).max() > 1e-3  # it turns
        times = doc["accessors"][animation["samplers"][0]["input"]]
        assert times["min"] == [0]
    assert len(doc["animations"]) == 2  # neither the walk nor the idle action
    if bound == "skinned":
        assert doc["nodes"][next(i for i, n in enumerate(doc["nodes"]) if n["name"] == "Face")].get("skin") == 0


def test_gltf_export_leaves_the_scene_as_it_was(scene, tmp_path):
    arm = _armature()
    _animators_own(arm)
    arm.pose.bones["Hips"].rotation_quaternion = Euler((0.2, 0, 0)).to_quaternion()  # unkeyed: posed by hand
    arm.animation_data.nla_tracks["Body"].is_solo = True
    face = _face(arm)
    _speak(face, start=1)
    _speak(face, "A second line.", start=200)
    face_lines = sorted((s for t in face.data.shape_keys.animation_data.nla_tracks for s in t.strips
                         if s.action.get(lines.PROP_LINE)), key=lambda s: s.frame_start)
    clips = [(f"l{i}", s.action) for i, s in enumerate(face_lines)]
    armature, bone_clips = bones.bone_clips(face, clips)
    assert armature == arm and [n for n, _a in bone_clips] == ["l0", "l1"]
    manage.bake_lines(scene, face)  # the face gets an active action, its line strips are muted
    assert face.data.shape_keys.animation_data.action is not None
    face.select_set(False)
    bpy.context.view_layer.objects.active = arm
    before = _gltf_state(arm, face)
    names = api.export_shape_key_clips(face, clips, str(tmp_path / "face.glb"), armature, bone_clips)
    assert names == ["l0", "l1"]
    assert _gltf_state(arm, face) == before


def test_gltf_lines_that_turn_no_bone_keep_their_names(scene, capsys, tmp_path):
    """Gestures off: no bone strips; the armature is exported still, and each line's clip is the face's weights."""
    scene.expressive_speech.use_gestures = False
    _face(_armature())
    manifest = tmp_path / "lines.jsonl"
    manifest.write_text("".join(json.dumps({"id": i, "character": "Face", "text": t}) + "\n"
                                for i, t in (("one", "Hello there."), ("two", "Goodbye now."))), encoding="utf-8")
    assert cli.run(["--batch", str(manifest), "--silent", "--export-gltf", str(tmp_path)]) == 0, capsys.readouterr()
    doc = api.read_glb_json(str(tmp_path / "Face.glb"))
    assert sorted(a["name"] for a in doc["animations"]) == ["one", "two"]
    assert "Head" in {n.get("name") for n in doc["nodes"]}
    assert all(c["target"]["path"] == "weights" for a in doc["animations"] for c in a["channels"])
