"""Nothing of the animator's is ever lost (issue 12, data loss items 1–6 and 17): copies, sliders, links, hand
edits, bad start frames, bake, the add-on's own files and end frame (real bpy, 4.5 and 5.2)."""

import os

import pytest

bpy = pytest.importorskip("bpy")

import numpy as np  # noqa: E402

from expressive_speech import core  # noqa: E402
from expressive_speech.operators import blender_api as api  # noqa: E402
from expressive_speech.operators import edits, live, speaking  # noqa: E402
from faces import fcurve_keys  # noqa: E402  (tests/blender is on sys.path)

LINE = "<happy>Hello there"


def _sequencer():
    strips = api._strips(bpy.context.scene)
    return sorted((s.name, s.channel, api.strip_frame_range(s)) for s in strips) if strips is not None else []


def _keys(action):
    return fcurve_keys(action, 5)


def _face_state(obj):
    """The face's lines as the .blend holds them: strips, their actions' keys, sound strips and markers."""
    key = obj.data.shape_keys
    tracks = []
    for t in key.animation_data.nla_tracks if key.animation_data else ():
        tracks.append((t.name, [(s.name, s.action.name if s.action else None, s.frame_start, s.frame_end, s.mute,
                                 _keys(s.action) if s.action else None) for s in t.strips]))
    return {"tracks": tracks, "sequencer": _sequencer(),
            "markers": sorted((m.name, m.frame) for m in bpy.context.scene.timeline_markers),
            "actions": sorted(a.name for a in bpy.data.actions if a.get(speaking.PROP_OBJECT) == obj.name)}


def _values(obj, frames):
    key = obj.data.shape_keys
    out = []
    for f in frames:
        bpy.context.scene.frame_set(f)
        ev = key.evaluated_get(bpy.context.evaluated_depsgraph_get())
        out.append([kb.value for kb in ev.key_blocks])
    return np.array(out)


def _activate(obj):
    for o in bpy.context.view_layer.objects:
        o.select_set(False)
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj


@pytest.fixture
def markers(head):
    bpy.context.scene.expressive_speech.add_markers = True
    return head


# --- 1: a copy owns exactly its own lines -----------------------------------------------------------------


def _shift_d(obj):
    _activate(obj)
    assert bpy.ops.object.duplicate() == {"FINISHED"}
    return bpy.context.active_object


def _data_copy(obj):
    copy = obj.copy()
    copy.data = obj.data.copy()
    bpy.context.scene.collection.objects.link(copy)
    _activate(copy)
    return copy


@pytest.mark.parametrize("duplicate", [_shift_d, _data_copy])
def test_clear_on_a_copy_leaves_the_original(markers, duplicate):
    head = markers
    assert bpy.ops.speech.speak(text=LINE, start_frame=10) == {"FINISHED"}
    before = _face_state(head)
    assert before["sequencer"] and before["markers"]
    copy = duplicate(head)
    assert bpy.ops.speech.clear() == {"FINISHED"}
    assert _face_state(head) == before
    assert not speaking.our_actions(copy)


@pytest.mark.parametrize("duplicate", [_shift_d, _data_copy])
def test_speak_on_a_copy_at_the_same_frame_leaves_the_original(markers, duplicate):
    head = markers
    assert bpy.ops.speech.speak(text=LINE, start_frame=10) == {"FINISHED"}
    before = _face_state(head)
    copy = duplicate(head)
    assert bpy.ops.speech.speak(text="Goodbye", start_frame=10) == {"FINISHED"}
    after = _face_state(head)
    assert after["tracks"] == before["tracks"] and after["actions"] == before["actions"]
    assert set(before["sequencer"]) <= set(after["sequencer"]) and set(before["markers"]) <= set(after["markers"])
    (line,) = speaking.our_actions(copy)
    assert "Goodbye" in line[speaking.PROP_TEXT]
    _activate(copy)
    assert bpy.ops.speech.clear() == {"FINISHED"}
    assert _face_state(head) == before


def test_a_copy_keeps_playing_its_line_as_its_own(head):
    assert bpy.ops.speech.speak(text=LINE, start_frame=10) == {"FINISHED"}
    want = _values(head, [14, 18])
    copy = _shift_d(head)
    assert np.allclose(_values(copy, [14, 18]), want, atol=1e-4)  # Shift+D copies the animation …
    speaking.claim(copy)
    (mine,), (theirs,) = speaking.our_actions(copy), speaking.our_actions(head)
    assert mine != theirs and not mine.get(speaking.PROP_SOUND)  # … as lines of its own, without the sound
    assert np.allclose(_values(copy, [14, 18]), want, atol=1e-4)


def test_ab_twin_clear_leaves_the_original(markers):
    head = markers
    assert bpy.ops.speech.speak(text=LINE, start_frame=10) == {"FINISHED"}
    before = _face_state(head)
    assert bpy.ops.speech.compare_ab() == {"FINISHED"}
    twin = bpy.data.objects[f"{head.name} (no coarticulation)"]
    _activate(twin)
    assert bpy.ops.speech.clear() == {"FINISHED"}
    assert _face_state(head) == before


# --- 2: the user's slider values ----------------------------------------------------------------------------


def test_user_slider_values_stay_outside_lines_and_after_clear(head):
    key = head.data.shape_keys
    rng = np.random.default_rng(1)
    for kb in key.key_blocks[1:]:
        kb.value = float(rng.uniform(0.1, 0.5))
    user = np.array([kb.value for kb in key.key_blocks])
    assert bpy.ops.speech.speak(text=LINE, start_frame=30) == {"FINISHED"}
    strip = next(s for t in key.animation_data.nla_tracks for s in t.strips if s.name.startswith("Speech 30"))
    outside = [1, 20, int(strip.frame_end) + 5, int(strip.frame_end) + 50]
    np.testing.assert_allclose(_values(head, outside), np.tile(user, (len(outside), 1)), atol=1e-5)
    inside = _values(head, [int((strip.frame_start + strip.frame_end) / 2)])[0]
    assert np.abs(inside - user).max() > 0.1  # the line moves the face, on top of the user's values
    assert bpy.ops.speech.clear() == {"FINISHED"}
    np.testing.assert_allclose([kb.value for kb in key.key_blocks], user, atol=1e-6)
    np.testing.assert_allclose(_values(head, [1, 35]), np.tile(user, (2, 1)), atol=1e-6)
    assert not [a for a in bpy.data.actions if a.get(api.OWNER_PROP)]


# --- 3: a linked face -------------------------------------------------------------------------------------


def test_linked_face_is_refused_and_nothing_written(head, tmp_path, capfd):
    lib = tmp_path / "lib.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(lib))
    bpy.ops.wm.read_factory_settings(use_empty=True)  # the add-on's classes and properties stay registered
    with bpy.data.libraries.load(str(lib), link=True) as (_src, dst):
        dst.objects = ["DemoHead"]
    face = dst.objects[0]
    bpy.context.scene.collection.objects.link(face)
    bpy.context.view_layer.objects.active = face
    actions, sounds = len(bpy.data.actions), len(bpy.data.sounds)
    with pytest.raises(speaking.TargetError, match="linked from .*lib.blend"):
        speaking.speak_on(bpy.context.scene, face, "Hello", core.Settings.make(), speaking.SpeakOptions(1))
    assert not bpy.ops.speech.speak.poll()
    assert (len(bpy.data.actions), len(bpy.data.sounds), _sequencer()) == (actions, sounds, [])


# --- 4: hand edits ----------------------------------------------------------------------------------------------


def _first_curve(action):
    return next(iter(api._all_fcurve_collections(action)))


def test_rule_edit_keeps_hand_edits_and_reanimates_on_request(head):
    assert bpy.ops.speech.speak(text="soon", start_frame=1) == {"FINISHED"}
    assert bpy.ops.speech.speak(text="Bob", start_frame=60) == {"FINISHED"}
    edited = next(a for a in speaking.our_actions(head) if "soon" in a[speaking.PROP_TEXT])
    other = next(a for a in speaking.our_actions(head) if a != edited)
    fcurves = _first_curve(edited)
    point = fcurves[0].keyframe_points[1]
    point.co.y = 0.35
    fcurves.new(api._shape_data_path("BlinkRight"), index=0).keyframe_points.insert(5, 0.5)
    mine = _keys(edited)
    assert edits.is_edited(edited) and not edits.is_edited(other)
    other_keys = _keys(other)
    props = bpy.context.scene.expressive_speech
    props.strength = 0.5  # a control edit: live re-animation
    assert _keys(edited) == mine  # the animator's work stays
    assert _keys(other) != other_keys  # the untouched line follows the new controls
    assert live.edited_lines(bpy.context.scene) == [(head.name, edited.name)]
    assert bpy.ops.speech.reanimate_edited(line=edited.name) == {"FINISHED"}
    assert _keys(edited) != mine and not edits.is_edited(edited)
    assert live.edited_lines(bpy.context.scene) == []


# --- 5: start frames out of range --------------------------------------------------------------------------------


@pytest.mark.parametrize("start", [99999999, -99999999, 1048570])
def test_start_frame_out_of_range_is_refused_up_front(head, capfd, start):
    names = sorted(a.name for a in bpy.data.actions)
    key = head.data.shape_keys
    tracks = len(key.animation_data.nla_tracks) if key.animation_data else 0
    with pytest.raises(RuntimeError, match="outside Blender's frame range"):
        bpy.ops.speech.speak(text="Hello there", start_frame=start)
    out, err = capfd.readouterr()
    assert "Traceback" not in out + err
    assert sorted(a.name for a in bpy.data.actions) == names
    assert (len(key.animation_data.nla_tracks) if key.animation_data else 0) == tracks
    assert _sequencer() == [] and len(bpy.data.sounds) == 0


# --- 6: speak after bake -----------------------------------------------------------------------------------------


def test_lines_spoken_after_bake_show_and_baked_lines_play_once(head):
    key = head.data.shape_keys
    assert bpy.ops.speech.speak(text="soon", start_frame=1) == {"FINISHED"}
    first = _values(head, range(1, 20))
    assert bpy.ops.speech.bake() == {"FINISHED"}
    np.testing.assert_allclose(_values(head, range(1, 20)), first, atol=2e-3)
    solo = core.perform("soon", core.Settings.make(fps=bpy.context.scene.render.fps))
    assert bpy.ops.speech.speak(text="soon", start_frame=80) == {"FINISHED"}  # the shapes the bake holds
    names = [kb.name for kb in key.key_blocks]
    frames = np.arange(0, int(solo.tracks.frame_end))
    got = _values(head, [80 + int(f) for f in frames])
    assert max(v.max() for _f, v in solo.tracks.channels.values()) > 0.3
    for shape in solo.tracks.channels:
        if shape in names:
            np.testing.assert_allclose(got[:, names.index(shape)], solo.tracks.evaluate(shape, frames), atol=2e-3)
    np.testing.assert_allclose(_values(head, range(1, 20)), first, atol=2e-3)  # once, not twice


def test_clear_keeps_a_bake_edited_by_hand(head, capfd):
    """Clear removes our bake, but one the animator edited is their work: kept as their own action, with a warning."""
    key = head.data.shape_keys
    assert bpy.ops.speech.speak(text="Hello there", start_frame=1) == {"FINISHED"}
    assert bpy.ops.speech.bake() == {"FINISHED"}
    bake = key.animation_data.action
    fc = next(iter(api.action_fcurves(bake)))
    fc.keyframe_points[len(fc.keyframe_points) // 2].co.y += 0.3  # the animator's fix to the bake
    edited = _keys(bake)
    name = bake.name
    assert bpy.ops.speech.clear() == {"FINISHED"}
    out = capfd.readouterr()
    assert "kept the bake" in out.out + out.err
    kept = bpy.data.actions.get(name)
    assert kept is not None and kept.use_fake_user and _keys(kept) == edited
    assert not speaking.our_actions(head) and key.animation_data.action is None
    # an untouched bake still goes with the lines
    assert bpy.ops.speech.speak(text="Hello there", start_frame=1) == {"FINISHED"}
    assert bpy.ops.speech.bake() == {"FINISHED"}
    untouched = key.animation_data.action.name
    assert untouched != name and _keys(bpy.data.actions[name]) == edited  # a new bake never overwrites it
    assert bpy.ops.speech.clear() == {"FINISHED"}
    assert bpy.data.actions.get(untouched) is None and _keys(bpy.data.actions[name]) == edited
    # a new line spoken over an edited bake keeps it the same way, and the next Bake is an action of its own
    assert bpy.ops.speech.speak(text="Hello there", start_frame=1) == {"FINISHED"}
    assert bpy.ops.speech.bake() == {"FINISHED"}
    bake = key.animation_data.action
    fc = next(iter(api.action_fcurves(bake)))
    fc.keyframe_points[0].co.y += 0.2
    second, edited2 = bake.name, _keys(bake)
    assert bpy.ops.speech.speak(text="Another line", start_frame=60) == {"FINISHED"}
    assert bpy.ops.speech.bake() == {"FINISHED"}
    assert key.animation_data.action.name not in (name, second)
    assert _keys(bpy.data.actions[second]) == edited2 and _keys(bpy.data.actions[name]) == edited


def test_another_blender_clearing_the_same_line_leaves_this_ones_audio(head):
    """Two Blenders, unsaved files, the same line on faces of the same name: each writes (and Clear deletes) its
    own temp WAV, so the other's sound strip keeps its file."""
    import subprocess
    import sys
    import textwrap

    assert not bpy.data.filepath
    assert bpy.ops.speech.speak(text="Did you see that?", start_frame=1) == {"FINISHED"}
    (action,) = speaking.our_actions(head)
    wav = action["speech_wav"]
    assert os.path.isfile(wav)
    other = textwrap.dedent(f"""
        import bpy, expressive_speech
        expressive_speech.register()
        bpy.ops.wm.read_factory_settings(use_empty=True)
        assert bpy.ops.speech.add_demo_head() == {{"FINISHED"}}
        bpy.context.active_object.name = {head.name!r}
        assert bpy.ops.speech.speak(text="Did you see that?", start_frame=1) == {{"FINISHED"}}
        assert bpy.ops.speech.clear() == {{"FINISHED"}}
        expressive_speech.unregister()
    """)
    env = dict(os.environ, PYTHONPATH=os.environ["EXPRESSIVE_SPEECH_TEST_PARENT"])
    done = subprocess.run([sys.executable, "-c", other], env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert os.path.isfile(wav)


# --- 17: the add-on's own files and end frame ------------------------------------------------------------------


def test_replaced_and_cleared_wavs_go_never_the_users(head, tmp_path):
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "face.blend"))
    folder = tmp_path / "speech"
    folder.mkdir()
    users = folder / "my_take.wav"
    users.write_bytes(b"RIFF")
    assert bpy.ops.speech.speak(text="Hello there", start_frame=1) == {"FINISHED"}
    assert bpy.ops.speech.speak(text="Hello there", start_frame=50) == {"FINISHED"}  # the same WAV, two lines
    (first,) = set(os.listdir(folder)) - {users.name}
    assert bpy.ops.speech.speak(text="Something else", start_frame=1) == {"FINISHED"}  # replaces one of them
    assert first in os.listdir(folder)  # still played by the line at 50
    assert bpy.ops.speech.speak(text="Other words", start_frame=50) == {"FINISHED"}
    assert first not in os.listdir(folder)
    assert len(os.listdir(folder)) == 3
    assert bpy.ops.speech.clear() == {"FINISHED"}
    assert os.listdir(folder) == [users.name]


def test_end_frame_restored_after_clear(head):
    scene = bpy.context.scene
    scene.frame_end = 20
    assert bpy.ops.speech.speak(text="Hello there", start_frame=10) == {"FINISHED"}
    assert bpy.ops.speech.speak(text="Hello there, a longer line", start_frame=40) == {"FINISHED"}
    assert scene.frame_end > 50
    assert bpy.ops.speech.clear() == {"FINISHED"}
    assert scene.frame_end == 20
    # an end frame the user set after Speak is theirs
    assert bpy.ops.speech.speak(text="Hello there", start_frame=10) == {"FINISHED"}
    scene.frame_end = 500
    assert bpy.ops.speech.clear() == {"FINISHED"}
    assert scene.frame_end == 500
