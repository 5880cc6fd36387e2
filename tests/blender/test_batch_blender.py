"""`blender -b scene.blend -c speak --batch MANIFEST` (operators/batch.py), through `operators.cli.run`."""

import json

import bpy
import pytest

import expressive_speech
from expressive_speech.operators import blender_api as api
from expressive_speech.operators import cli
from expressive_speech.operators.demo_head import build_demo_head


@pytest.fixture(scope="module", autouse=True)
def addon():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    expressive_speech.register()
    yield
    expressive_speech.unregister()  # PyPI bpy 4.5 hangs at exit with classes still registered
    bpy.ops.wm.read_factory_settings(use_empty=True)


@pytest.fixture()
def two_faces():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = 24, 1.0
    build_demo_head(bpy.context, "Anna")
    build_demo_head(bpy.context, "Bob")
    return scene


def speak(capsys, *argv):
    rc = cli.run([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def manifest(tmp_path, rows, name="lines.jsonl"):
    path = tmp_path / name
    path.write_text("".join(json.dumps(r) + "\n" for r in rows), encoding="utf-8")
    return path


def strips(name):
    ad = bpy.data.objects[name].data.shape_keys.animation_data
    return sorted((s for t in ad.nla_tracks for s in t.strips), key=lambda s: s.frame_start) if ad else []


def sound_strips(scene):
    sed = scene.sequence_editor
    return [s for s in (sed.strips if hasattr(sed, "strips") else sed.sequences) if s.type == "SOUND"] if sed else []


ROWS = [{"id": "a1", "character": "Anna", "text": "<happy>Hi Bob"},
        {"id": "b1", "character": "Bob", "text": "Hello", "start": 100},
        {"id": "a2", "character": "Anna", "text": "<sad>Bye"}]


def test_lines_go_one_after_another_on_each_face(two_faces, capsys, tmp_path):
    out = tmp_path / "out.blend"
    rc, stdout, err = speak(capsys, "--batch", manifest(tmp_path, ROWS), "--start", 1, "--gap", 10,
                            "--output", out)
    assert rc == 0, err
    assert "3 of 3 lines placed" in stdout and out.is_file()
    a1, a2 = strips("Anna")
    (b1,) = strips("Bob")
    assert a1.action["speech_batch_id"] == "a1" and a2.action["speech_batch_id"] == "a2"
    assert a1.action["speech_start"] == 1 and b1.action["speech_start"] == 100
    assert a2.action["speech_start"] >= a1.frame_end + 10  # the gap, after the first line's release
    markers = {m.name: m.frame for m in two_faces.timeline_markers}
    assert markers == {"a1": 1, "b1": 100, "a2": int(a2.action["speech_start"])}
    if api.audio_available():
        assert sorted(int(api.strip_frame_range(s)[0]) for s in sound_strips(two_faces)) == sorted(markers.values())
    # running it again on the same scene replaces the lines, it does not add more
    rc, _, err = speak(capsys, "--batch", manifest(tmp_path, ROWS), "--start", 1, "--gap", 10, "--output", out)
    assert rc == 0, err
    assert len(strips("Anna")) == 2 and len(two_faces.timeline_markers) == 3


def test_a_bad_manifest_writes_nothing(two_faces, capsys, tmp_path):
    rows = [*ROWS, {"id": "c1", "character": "Carl", "text": "Hi"}]
    out = tmp_path / "out.blend"
    rc, _, err = speak(capsys, "--batch", manifest(tmp_path, rows), "--silent", "--output", out)
    assert rc == 2
    (line,) = err.strip().splitlines()
    assert "line 4 (id c1), column 'character'" in line and "Carl" in line
    assert not out.exists() and not strips("Anna") and not two_faces.timeline_markers
    rows = [ROWS[0], {"id": "b1", "character": "Bob", "text": "Hi", "voice": "vulcan"}]
    rc, _, err = speak(capsys, "--batch", manifest(tmp_path, rows), "--silent", "--output", out)
    assert rc == 2 and "line 2 (id b1), column 'voice'" in err and "vulcan" in err
    rc, _, err = speak(capsys, "--batch", manifest(tmp_path, ROWS), "--silent")
    assert rc == 2 and "--output" in err
    rc, _, err = speak(capsys, "--bake", "--output", out)
    assert rc == 2 and "--batch" in err


def test_a_failing_line_is_reported_and_the_others_are_kept(two_faces, capsys, tmp_path):
    (tmp_path / "broken.TextGrid").write_text("not a TextGrid", encoding="utf-8")
    rows = [ROWS[0], {"id": "b9", "character": "Bob", "timings": "broken.TextGrid"}, ROWS[2]]
    out = tmp_path / "out.blend"
    rc, stdout, err = speak(capsys, "--batch", manifest(tmp_path, rows), "--silent", "--output", out)
    assert rc == 1
    errors = [e for e in err.splitlines() if "error" in e]
    assert len(errors) == 1 and "line 2 (id b9)" in errors[0]
    assert "2 of 3 lines placed, 1 failed (b9)" in stdout
    assert out.is_file() and len(strips("Anna")) == 2 and not strips("Bob")


def test_bake_and_gltf_one_clip_per_line(two_faces, capsys, tmp_path):
    folder = tmp_path / "gltf"
    rc, stdout, err = speak(capsys, "--batch", manifest(tmp_path, ROWS),
                            "--silent", "--bake", "--export-gltf", folder)
    assert rc == 0, err
    anna, bob = (api.read_glb_json(str(folder / f"{n}.glb")) for n in ("Anna", "Bob"))
    assert sorted(a["name"] for a in anna["animations"]) == ["a1", "a2"]
    assert [a["name"] for a in bob["animations"]] == ["b1"]
    times = anna["accessors"][anna["animations"][0]["samplers"][0]["input"]]
    assert times["min"] == [0] and 0.2 < times["max"][0] < 3.0  # each clip from 0, seconds long
    assert all(c["target"]["path"] == "weights" for a in anna["animations"] for c in a["channels"])
    baked = bpy.data.objects["Anna"].data.shape_keys.animation_data.action
    assert baked is not None and baked.get("speech_baked") == "Anna"
    assert all(s.mute for s in strips("Anna"))  # as speech.bake leaves them; the export put them back


def test_gltf_clips_carry_the_characters_other_meshes(capsys, tmp_path):
    """A face split in meshes under one armature (head, teeth): each clip holds every mesh's weights."""
    from expressive_speech.core import load_rig
    from faces import make_mesh

    bpy.ops.wm.read_factory_settings(use_empty=True)
    arm = bpy.data.objects.new("Rig", bpy.data.armatures.new("Rig"))
    bpy.context.scene.collection.objects.link(arm)
    make_mesh("Teeth", ["jawOpen", "mouthClose"], arm, active=False)
    make_mesh("Body", [], arm, active=False)  # no shape keys: not a follower
    make_mesh("Head", load_rig("arkit").wanted(), arm)
    rows = [{"id": "l1", "character": "Head", "text": "<happy>Open wide"},
            {"id": "l2", "character": "Head", "text": "Aha"}]
    folder = tmp_path / "gltf"
    rc, _out, err = speak(capsys, "--batch", manifest(tmp_path, rows), "--silent", "--export-gltf", folder)
    assert rc == 0, err
    doc = api.read_glb_json(str(folder / "Head.glb"))
    assert sorted(a["name"] for a in doc["animations"]) == ["l1", "l2"]
    names = [n["name"] for n in doc["nodes"]]
    assert "Teeth" in names and "Body" not in names
    for anim in doc["animations"]:
        weighted = {names[c["target"]["node"]] for c in anim["channels"] if c["target"]["path"] == "weights"}
        assert weighted == {"Head", "Teeth"}, anim["name"]
    teeth = next(n for n in doc["nodes"] if n["name"] == "Teeth")
    assert doc["meshes"][teeth["mesh"]]["extras"]["targetNames"] == ["jawOpen", "mouthClose"]
    # the export put every mesh's NLA back as it was: one strip per line on the teeth, none muted
    ad = bpy.data.objects["Teeth"].data.shape_keys.animation_data
    assert ad.action is None and sorted(s.mute for t in ad.nla_tracks for s in t.strips) == [False, False]


def test_dry_run_validates_only(two_faces, capsys, tmp_path):
    rc, stdout, err = speak(capsys, "--batch", manifest(tmp_path, ROWS), "--dry-run")
    assert rc == 0, err
    assert "3 lines on 2 faces" in stdout and not strips("Anna")


def test_report_file_says_what_a_farm_needs(two_faces, capsys, tmp_path):
    """--report: per line its face, frames, status and error, the outputs and the exit status — for every outcome."""
    (tmp_path / "broken.TextGrid").write_text("not a TextGrid", encoding="utf-8")
    rows = [ROWS[0], {"id": "b9", "character": "Bob", "timings": "broken.TextGrid"}, ROWS[2]]
    out, report = tmp_path / "out.blend", tmp_path / "reports" / "scene.json"
    rc, stdout, err = speak(capsys, "--batch", manifest(tmp_path, rows), "--silent", "--output", out,
                            "--export-gltf", tmp_path / "gltf", "--report", report)
    assert rc == 1
    doc = json.loads(report.read_text(encoding="utf-8"))
    assert doc["exit"] == 1 and doc["summary"] == {"lines": 3, "placed": 2, "failed": 1}
    by_id = {e["id"]: e for e in doc["lines"]}
    assert [e["id"] for e in doc["lines"]] == ["a1", "b9", "a2"]
    assert by_id["b9"]["status"] == "failed" and by_id["b9"]["line"] == 2 and by_id["b9"]["error"] in err
    a1, a2 = by_id["a1"], by_id["a2"]
    assert a1["face"] == a2["face"] == "Anna" and a1["status"] == a2["status"] == "ok"
    assert a1["end"] < a2["start"]  # one after another on Anna
    assert [m.frame for m in two_faces.timeline_markers if m.name == "a2"] == [int(round(a2["start"]))]
    assert doc["outputs"]["blend"] == str(out) and doc["outputs"]["gltf"]["Anna"]["clips"] == ["a1", "a2"]
    assert not list(report.parent.glob(".*.tmp"))
    # bad input: nothing placed, the report says why and exit 2
    rows = [ROWS[0], {"id": "c1", "character": "Carl", "text": "Hi"}]
    rc, _, err = speak(capsys, "--batch", manifest(tmp_path, rows), "--silent", "--output", out, "--report", report)
    doc = json.loads(report.read_text(encoding="utf-8"))
    assert rc == 2 and doc["exit"] == 2 and doc["lines"] == [] and "Carl" in doc["error"]
    # a report that cannot be written is refused with the other outputs, before any work
    (tmp_path / "file").write_text("x")
    rc, _, err = speak(capsys, "--batch", manifest(tmp_path, ROWS), "--silent", "--output", tmp_path / "b.blend",
                       "--report", tmp_path / "file" / "r.json")
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "the report" in err
    assert not (tmp_path / "b.blend").exists()
