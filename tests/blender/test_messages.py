"""Issue 12, "Wrong results" and "Messages": bad timing files, outputs checked before the work, file formats by
extension, the still with sequencer strips, prefixed shape-key names, Bake in tweak mode, the rule table's names."""

import bpy
import numpy as np
import pytest

from expressive_speech.operators import blender_api as api
from expressive_speech.operators import cli, speaking
from expressive_speech.operators.demo_head import build_demo_head
from faces import make_armature, make_mesh  # noqa: E402  (tests/blender is on sys.path: no __init__.py)

TEXTGRID = '''File type = "ooTextFile"
Object class = "TextGrid"

xmin = 0
xmax = 0.6
tiers? <exists>
size = 1
item []:
    item [1]:
        class = "IntervalTier"
        name = "phones"
        xmin = 0
        xmax = 0.6
        intervals: size = 3
        intervals [1]:
            xmin = 0
            xmax = 0.2
            text = "HH"
        intervals [2]:
            xmin = 0.2
            xmax = 0.4
            text = "AY1"
        intervals [3]:
            xmin = 0.4
            xmax = 0.6
            text = ""
'''

ABSURD = {  # file name → (content, what the one error line names)
    "far.dat": ("MohoSwitch1\n1 rest\n900000000 AI\n", "line 3"),
    "long.TextGrid": (TEXTGRID.replace("xmax = 0.6\ntiers?", "xmax = 100000\ntiers?"), "line 5"),
    "nan.tsv": ("0.00\tX\nnan\tA\n0.5\tX\n", "line 2"),
    "inf.TextGrid": (TEXTGRID.replace("xmax = 0.4\n", "xmax = 1e999\n"), "line 21"),
    "inf.json": ('{\n "mouthCues": [\n  {"start": 0, "end": Infinity, "value": "A"}\n ]\n}\n', "line 3"),
}


def _run(capsys, *argv):
    rc = cli.run(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def _strips(scene):
    sed = scene.sequence_editor
    return list(api._strips(scene)) if sed is not None else []


def _state():
    scene = bpy.context.scene
    return {"objects": sorted(o.name for o in bpy.data.objects), "actions": sorted(a.name for a in bpy.data.actions),
            "sounds": len(bpy.data.sounds), "strips": sorted(s.name for s in _strips(scene)),
            "frames": (scene.frame_start, scene.frame_end), "markers": len(scene.timeline_markers)}


def _one_error(rc, err, *needles):
    assert rc == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("speak: error: "), err
    assert "Traceback" not in err and "internal error" not in err and "Error: Error" not in err, err
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


# --- item 9: absurd times in timing files ----------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(ABSURD))
def test_cli_refuses_absurd_timing_files(addon, capsys, tmp_path, name):
    content, where = ABSURD[name]
    path = tmp_path / name
    path.write_text(content, encoding="utf-8")
    build_demo_head(bpy.context, "Face")
    before = _state()
    rc, out, err = _run(capsys, "--timings", str(path), "--text", "hi")
    _one_error(rc, err, name, where)
    assert _state() == before


@pytest.mark.parametrize("name", sorted(ABSURD))
def test_speak_refuses_absurd_timing_files(head, tmp_path, name):
    content, where = ABSURD[name]
    path = tmp_path / name
    path.write_text(content, encoding="utf-8")
    props = bpy.context.scene.expressive_speech
    props.source, props.timings_file, props.text = "TIMINGS", str(path), "hi"
    before = _state()
    with pytest.raises(RuntimeError) as err:
        bpy.ops.speech.speak()
    message = str(err.value).strip()
    assert name in message and where in message and "\n" not in message, message
    assert "finite" in message or "outside" in message or "past" in message, message
    assert _state() == before


# --- item 14: outputs are checked before the work; no doubled prefix -------------------------------------


@pytest.mark.parametrize("flag", ["--output", "--still", "--render"])
def test_an_output_that_is_a_folder_is_refused_first(addon, capsys, tmp_path, flag):
    before = _state()
    rc, out, err = _run(capsys, "--demo-head", "--text", "Hi", flag, str(tmp_path))
    _one_error(rc, err, "is a folder")
    rc, out, err = _run(capsys, "--demo-head", "--text", "Hi", flag, str(tmp_path) + "/")
    _one_error(rc, err, "is a folder")
    assert out == "" and _state() == before  # nothing spoken, not even the demo head


def test_blender_errors_lose_their_own_error_prefix(addon, capsys, tmp_path, monkeypatch):
    from expressive_speech.operators import cli as cli_module

    def refuse(path):
        raise RuntimeError("Error: Cannot save blend file, disk full\n")

    monkeypatch.setattr(cli_module, "save_blend", refuse)
    rc, out, err = _run(capsys, "--demo-head", "--text", "Hi", "--output", str(tmp_path / "out.blend"))
    assert _one_error(rc, err) == "speak: error: Cannot save blend file, disk full"


# --- item 16: the file format follows the extension, or the extension is refused --------------------------


@pytest.mark.parametrize("flag, name", [("--still", "x.gif"), ("--still", "x"), ("--render", "x.avi"),
                                        ("--render", "x.png"), ("--output", "x.txt")])
def test_unknown_output_extensions_are_refused_first(addon, capsys, tmp_path, flag, name):
    before = _state()
    rc, out, err = _run(capsys, "--demo-head", "--text", "Hi", flag, str(tmp_path / name))
    line = _one_error(rc, err, name)
    assert "expected" in line
    assert out == "" and _state() == before


def test_still_and_video_follow_the_extension(addon, capsys, tmp_path):
    jpg, tif, mkv = tmp_path / "still.jpg", tmp_path / "still.TIF", tmp_path / "line.mkv"
    rc, out, err = _run(capsys, "--demo-head", "--text", "Hi", "--size", "64", "--still", str(jpg))
    assert rc == 0, err
    assert jpg.read_bytes()[:3] == b"\xff\xd8\xff"  # JPEG, not PNG data
    rc, out, err = _run(capsys, "--text", "Hi", "--size", "64", "--still", str(tif), "--render", str(mkv))
    assert rc == 0, err
    assert tif.read_bytes()[:4] in (b"II*\x00", b"MM\x00*")
    assert mkv.read_bytes()[:4] == b"\x1a\x45\xdf\xa3"  # Matroska's EBML header, not an MP4


# --- item 7: the still with picture strips in the sequencer --------------------------------------------------


def _pixels(path, size):
    image = bpy.data.images.load(str(path))
    try:
        px = np.empty(size * size * 4, np.float32)
        image.pixels.foreach_get(px)
        return px.reshape(size, size, 4)[..., :3].copy()
    finally:
        bpy.data.images.remove(image)


def test_still_shows_the_face_when_the_sequencer_holds_a_picture_strip(addon, capsys, tmp_path):
    scene = bpy.context.scene
    build_demo_head(bpy.context, "Face")
    strips = api._strips(scene, create=True)
    color = strips.new_effect(name="Title card", type="COLOR", channel=5, frame_start=400,
                              **({"length": 10} if bpy.app.version >= (5, 0, 0) else {"frame_end": 410}))
    color.color = (1.0, 0.0, 0.0)
    still = tmp_path / "still.png"
    rc, out, err = _run(capsys, "--text", "Hello", "--start", "1", "--size", "64", "--still", str(still))
    assert rc == 0, err
    rgb = _pixels(still, 64)
    assert rgb.max() > 0.2 and rgb.std() > 0.05, "the still is black: the sequencer's picture replaced the 3D view"
    assert np.abs(rgb[24:40, 24:40] - rgb[0, 0]).max() > 0.1  # a face in the middle
    assert scene.render.use_sequencer  # the user's setting is left as it was
    assert [s.name for s in _strips(scene) if s.type == "COLOR"] == ["Title card"]


# --- item 13: Bake in NLA tweak mode ------------------------------------------------------------------------


def test_bake_in_tweak_mode_says_to_leave_it(head):
    assert bpy.ops.speech.speak(text="Hello there") == {"FINISHED"}
    anim = head.data.shape_keys.animation_data
    anim.nla_tracks.active = anim.nla_tracks[0]
    anim.nla_tracks[0].strips[0].select = True
    anim.use_tweak_mode = True
    assert anim.use_tweak_mode
    actions = sorted(a.name for a in bpy.data.actions)
    with pytest.raises(RuntimeError) as err:
        bpy.ops.speech.bake()
    message = str(err.value)
    assert "leave tweak mode" in message and "push it down" not in message, message
    assert anim.use_tweak_mode and sorted(a.name for a in bpy.data.actions) == actions


# --- item 12: prefixed shape-key names with rig Auto -----------------------------------------------------------

PREFIXED = ("Basis", "Phoneme_aah", "Phoneme_B,M,P", "Phoneme_ee", "Phoneme_oh", "Phoneme_ooh,Q", "Phoneme_F,V",
            "Expression_SmileOpen")


def _prefixed_face(scene, name="Prefixed"):
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [], [(0, 1, 2)])
    obj = bpy.data.objects.new(name, mesh)
    scene.collection.objects.link(obj)
    for key in PREFIXED:
        api.add_shape_key(obj, key)  # at 0, as a rig's sliders rest (Blender 5.x starts a key at 1)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    return obj


def _keyed(obj):
    ad = obj.data.shape_keys.animation_data
    return {fc.data_path for t in ad.nla_tracks for s in t.strips for fc in api.action_fcurves(s.action)}


def test_prefixed_names_speak_with_rig_auto(addon):
    obj = _prefixed_face(bpy.context.scene)
    props = bpy.context.scene.expressive_speech
    props.rig = "AUTO"
    assert bpy.ops.speech.speak(text="<happy>Hello, my brave friend") == {"FINISHED"}
    keyed = _keyed(obj)
    assert {'key_blocks["Phoneme_aah"].value', 'key_blocks["Phoneme_B,M,P"].value',
            'key_blocks["Expression_SmileOpen"].value'} <= keyed, keyed


def test_prefixed_names_speak_headless(addon, capsys):
    obj = _prefixed_face(bpy.context.scene)
    rc, out, err = _run(capsys, "--object", obj.name, "--text", "Hello, how are you?")
    assert rc == 0, err
    assert 'key_blocks["Phoneme_oh"].value' in _keyed(obj)


# --- item 18: the rule table's names ------------------------------------------------------------------------------


def test_renaming_a_rule_onto_another_marks_the_renamed_row(head):
    from expressive_speech.props import rule_tables

    bpy.ops.speech.rules_edit()
    tables = bpy.context.scene.expressive_speech_rules
    first, other = tables.rules[0], tables.rules[1]
    assert (first.name, other.name) == ("Overwrite-H", "OO-L")
    other_sources = set(rule_tables.rulebook(bpy.context.scene).coarticulation.rules[1].sources)
    first.name = "OO-L"
    assert first.error and "name" in first.error and other.error == ""
    book = rule_tables.rulebook(bpy.context.scene).coarticulation
    assert book.names().count("OO-L") == 1 and "Overwrite-H" not in book.names()
    assert set(next(r for r in book.rules if r.name == "OO-L").sources) == other_sources  # the other row is kept
    tables.rules[3].strength = 0.3  # an edit elsewhere does not move the mark
    assert first.error and other.error == ""
    first.name = "Overwrite-H"
    assert first.error == "" and other.error == ""


def test_an_empty_rule_name_is_refused(head):
    from expressive_speech.props import rule_tables

    bpy.ops.speech.rules_edit()
    tables = bpy.context.scene.expressive_speech_rules
    row = tables.rules[2]
    row.name = "  "
    assert "name" in row.error, row.error
    assert len(rule_tables.rulebook(bpy.context.scene).coarticulation.rules) == len(tables.rules) - 1


def test_auto_skips_a_preset_that_would_move_no_mouth_shape(addon):
    # JawOpen is ARKit's jawOpen in another case; MPFB also has a jawOpen, but only for expressions
    obj = _prefixed_face(bpy.context.scene, "Robot")
    key = obj.data.shape_keys
    for kb in list(key.key_blocks)[1:]:
        obj.shape_key_remove(kb)
    api.add_shape_key(obj, "JawOpen")
    assert speaking.resolve_rig(obj) == "arkit"
    assert bpy.ops.speech.speak(text="Hello there") == {"FINISHED"}
    assert _keyed(obj) == {'key_blocks["JawOpen"].value'}


# --- item 8: the preview camera frames the face over the spoken range ---------------------------------------------


def _head_points(obj, frame):
    """The evaluated head's centre and its top at ``frame`` (world space)."""
    bpy.context.scene.frame_set(frame)
    ev = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
    co = np.array([ev.matrix_world @ v.co for v in ev.data.vertices])
    centre = co.mean(axis=0)
    top = co[np.argmax(co[:, 2])]
    return [tuple(centre), tuple(top)]


def test_added_camera_frames_a_moving_face_over_the_line(addon, capsys, tmp_path):
    from bpy_extras.object_utils import world_to_camera_view
    from mathutils import Vector

    scene = bpy.context.scene
    face = build_demo_head(bpy.context, "Face")
    scene.frame_set(1)
    face.location = (0.0, 0.0, 0.0)
    face.keyframe_insert("location", frame=1)
    face.location = (1.5, 0.0, 0.4)
    face.keyframe_insert("location", frame=40)
    still = tmp_path / "still.png"
    rc, out, err = _run(capsys, "--object", "Face", "--text", "Hello there, how are you today?", "--start", "1",
                        "--size", "32", "--still", str(still))
    assert rc == 0, err
    cam = scene.camera
    assert cam is not None and cam.name.startswith("Speech Preview Camera")
    for frame in (1, 20, 40):
        for point in _head_points(face, frame):
            x, y, z = world_to_camera_view(scene, cam, Vector(point))
            assert 0.0 <= x <= 1.0 and 0.0 <= y <= 1.0 and z > 0, (frame, point, (x, y))


# --- item 10: a words-only TextGrid; typed text for another file ------------------------------------------------

WORDS_ONLY = TEXTGRID.replace('name = "phones"', 'name = "words"').replace('"HH"', '"hello"').replace(
    '"AY1"', '"there"')


def test_words_only_textgrid_moves_the_mouth_and_says_why(head, tmp_path, capfd):
    path = tmp_path / "words.TextGrid"
    path.write_text(WORDS_ONLY, encoding="utf-8")
    props = bpy.context.scene.expressive_speech
    props.source, props.timings_file, props.text = "TIMINGS", str(path), ""
    capfd.readouterr()
    assert bpy.ops.speech.speak() == {"FINISHED"}
    assert len(_keyed(head)) > 3
    out, err = capfd.readouterr()
    assert "no phones" in out + err
    props.text = "goodbye there"
    assert bpy.ops.speech.speak() == {"FINISHED"}
    out, err = capfd.readouterr()
    assert "does not match the timing file's words" in out + err


# --- item 11: glTF export of a baked multi-mesh character --------------------------------------------------------


def _glb_json(path):
    import json
    import struct

    data = path.read_bytes()
    (length,) = struct.unpack("<I", data[12:16])
    return json.loads(data[20:20 + length])


def test_baked_character_exports_one_gltf_animation(addon, tmp_path):
    from expressive_speech.core import load_rig

    scene = bpy.context.scene
    arm = bpy.data.objects.new("Rig", bpy.data.armatures.new("Rig"))
    scene.collection.objects.link(arm)
    teeth = make_mesh("Teeth", ["jawOpen"], arm, active=False)
    eyes = make_mesh("Eyes", ["eyeWideLeft", "eyeWideRight", "eyeSquintLeft"], arm, active=False)
    head = make_mesh("Head", load_rig("arkit").wanted(), arm)
    scene.frame_set(1)
    assert bpy.ops.speech.speak(text="<happy>Hello there friend") == {"FINISHED"}
    scene.frame_set(80)
    assert bpy.ops.speech.speak(text="<surprised>And again") == {"FINISHED"}
    frames = (5, 12, 20, 85, 95)

    def jaw():
        out = []
        for f in frames:
            scene.frame_set(f)
            out.append(teeth.data.shape_keys.evaluated_get(bpy.context.evaluated_depsgraph_get())
                       .key_blocks["jawOpen"].value)
        return np.array(out)

    before = jaw()
    assert before.max() > 0.1
    assert bpy.ops.speech.bake() == {"FINISHED"}
    np.testing.assert_allclose(jaw(), before, atol=1e-4)  # each mesh plays its own slot of the one action
    for o in scene.objects:
        o.select_set(True)
    out = tmp_path / "character.glb"
    assert bpy.ops.export_scene.gltf(filepath=str(out), export_format="GLB") == {"FINISHED"}  # the defaults
    doc = _glb_json(out)
    nodes = doc["nodes"]
    animations = doc.get("animations", [])
    assert len(animations) == 1, [a.get("name") for a in animations]
    targets = {nodes[c["target"]["node"]]["name"] for c in animations[0]["channels"]}
    assert {"Head", "Teeth", "Eyes"} <= targets


def test_added_camera_frames_an_armature_deformed_face(addon, capsys, tmp_path):
    from bpy_extras.object_utils import world_to_camera_view
    from mathutils import Vector

    scene = bpy.context.scene
    face = build_demo_head(bpy.context, "Face")
    arm = make_armature("Body", [("Neck", (0, 0, 0), (0, 0, 0.2), None)])
    group = face.vertex_groups.new(name="Neck")
    group.add(range(len(face.data.vertices)), 1.0, "REPLACE")
    face.modifiers.new("Armature", "ARMATURE").object = arm
    pose = arm.pose.bones["Neck"]
    pose.location = (0, 0, 0)
    pose.keyframe_insert("location", frame=1)
    pose.location = (1.5, 0.0, 0.0)  # bone-local: the head slides 1.5 units sideways
    pose.keyframe_insert("location", frame=40)
    bpy.context.view_layer.objects.active = face
    scene.frame_set(40)
    assert (np.array(_head_points(face, 40)[0]) - np.array(_head_points(face, 1)[0])).max() > 1.0
    rc, out, err = _run(capsys, "--object", "Face", "--text", "Hello there, how are you today?", "--start", "1",
                        "--size", "32", "--still", str(tmp_path / "still.png"))
    assert rc == 0, err
    for frame in (1, 20, 40):
        for point in _head_points(face, frame):
            x, y, z = world_to_camera_view(scene, scene.camera, Vector(point))
            assert 0.0 <= x <= 1.0 and 0.0 <= y <= 1.0 and z > 0, (frame, point, (x, y))
