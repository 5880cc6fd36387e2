"""Real-bpy tests of operators/blender_api/ on whichever Blender the venv has (4.5 LTS, 5.2 LTS)."""

import warnings

import pytest

bpy = pytest.importorskip("bpy")

import numpy as np  # noqa: E402  (after the skip: the no-bpy lane may not even have numpy)

from expressive_speech.operators import blender_api as api  # noqa: E402

needs_audio = pytest.mark.skipif(not api.audio_available(), reason="bpy built without audaspace")
SLOTTED = api.has_slotted_actions()


@pytest.fixture
def head():
    """A fresh empty file with a mesh 'Head' carrying Basis + a few shape keys; returns its Key."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    mesh = bpy.data.meshes.new("Head")
    mesh.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [], [(0, 1, 2)])
    obj = bpy.data.objects.new("Head", mesh)
    bpy.context.scene.collection.objects.link(obj)
    for name in ("Basis", "aah", "oh", "B,M,P", 'say "hi"', "Smile"):
        obj.shape_key_add(name=name, from_mix=False)
    return mesh.shape_keys


def _value_at(key, shape, frame):
    scene = bpy.context.scene
    scene.frame_set(frame)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    return key.evaluated_get(depsgraph).key_blocks[shape].value


def _fcurves(action):
    fcurves = api.action_fcurves(action)
    assert fcurves is not None
    return {api._shape_name_from_path(fc.data_path): fc for fc in fcurves}


def _user_keys(key):
    """The animator's own work: an active action keying 'Smile' and a lower NLA track with 'oh' held."""
    kb = key.key_blocks["Smile"]
    for frame, value in ((1, 0.0), (20, 0.7), (60, 0.2)):
        kb.value = value
        kb.keyframe_insert("value", frame=frame)
    channels = {"oh": (np.array([0.0, 200.0]), np.array([0.25, 0.25]))}
    # Written with our writer, then unmarked: from now on it is like any hand-made action.
    own = api.write_shape_key_action(key, "HandOh", channels, interpolation="LINEAR", easing="AUTO").action
    del own[api.OWNER_PROP]
    track = key.animation_data.nla_tracks.new()
    track.name = "Hand"
    strip = track.strips.new("HandOh", 0, own)
    return key.animation_data.action, track, strip


def _snapshot(action):
    return {name: [tuple(k.co) for k in fc.keyframe_points] for name, fc in _fcurves(action).items()}


# --- versions --------------------------------------------------------------------------------------


def test_version_helpers():
    assert api.version_at_least(4, 2)
    assert api.version_at_least(*bpy.app.version[:2])
    assert not api.version_at_least(bpy.app.version[0] + 1, 0)
    assert SLOTTED == api.version_at_least(4, 4)


# --- writer -----------------------------------------------------------------------------------------


def test_write_keys_values_and_interpolation(head):
    frames = np.array([0.0, 3.5, 7.0, 12.0, 20.0])
    values = np.array([0.0, 0.8, 0.3, 1.0, 0.0])
    channels = {
        "aah": (frames, values),
        "B,M,P": (frames[:3] + 1, values[:3]),
        'say "hi"': (np.array([2.0, 4.0]), np.array([0.5, 0.6])),
        "NotOnThisRig": (frames, values),
    }
    result = api.write_shape_key_action(head, "Line 1", channels)
    action, written, missing, count = result
    assert missing == ("NotOnThisRig",)
    assert set(written) == {"aah", "B,M,P", 'say "hi"'}
    assert count == 5 + 3 + 2
    assert action[api.OWNER_PROP]
    curves = _fcurves(action)
    assert set(curves) == set(written)
    for shape, (f, v) in channels.items():
        if shape in missing:
            continue
        fc = curves[shape]
        assert fc.data_path == api._shape_data_path(shape)
        assert len(fc.keyframe_points) == len(f)
        for frame, value in zip(f, v):
            assert fc.evaluate(frame) == pytest.approx(value, abs=1e-6)
        assert {k.interpolation for k in fc.keyframe_points} == {"SINE"}
        assert {k.easing for k in fc.keyframe_points} == {"EASE_IN_OUT"}
        assert {k.handle_left_type for k in fc.keyframe_points} == {"AUTO_CLAMPED"}
        assert fc.group.name == api.GROUP_NAME
    # SINE ease-in-out: exactly halfway between two keys at the midpoint.
    assert curves["aah"].evaluate(1.75) == pytest.approx(0.4, abs=1e-5)
    assert tuple(action.frame_range) == (0.0, 20.0)


def test_write_slot_and_channelbag(head):
    action = api.write_shape_key_action(head, "Line", {"aah": ([0, 5], [0, 1])}).action
    if not SLOTTED:
        assert action.id_root == "KEY" and len(action.fcurves) == 1
        return
    from bpy_extras.anim_utils import action_get_channelbag_for_slot

    assert len(action.slots) == 1
    slot = action.slots[0]
    assert slot.target_id_type == "KEY"
    bag = action_get_channelbag_for_slot(action, slot)
    assert [fc.data_path for fc in bag.fcurves] == ['key_blocks["aah"].value']
    assert [g.name for g in bag.groups] == [api.GROUP_NAME]
    if api.version_at_least(5, 0):
        assert not hasattr(action, "fcurves")


def test_write_sorts_and_validates(head):
    action = api.write_shape_key_action(head, "L", {"oh": ([10, 0, 5], [0.1, 0.0, 0.5])}).action
    fc = _fcurves(action)["oh"]
    assert [k.co[0] for k in fc.keyframe_points] == [0.0, 5.0, 10.0]
    assert fc.evaluate(5) == pytest.approx(0.5)
    with pytest.raises(ValueError):
        api.write_shape_key_action(head, "L", {"oh": ([0, 1], [0.1])})
    with pytest.raises(ValueError):
        api.write_shape_key_action(head, "L", {"oh": ([0, 1], [0.1, np.nan])})


def test_write_overwrites_only_our_action(head):
    first = api.write_shape_key_action(head, "Line", {"aah": ([0, 5], [0, 1]), "oh": ([0, 5], [1, 0])}).action
    second = api.write_shape_key_action(head, "Line", {"aah": ([0, 2, 4], [0, 0.5, 0])}).action
    assert second == first and len([a for a in bpy.data.actions if a.name.startswith("Line")]) == 1
    curves = _fcurves(second)
    assert set(curves) == {"aah"} and len(curves["aah"].keyframe_points) == 3
    if SLOTTED:
        assert len(second.slots) == 1
    users = bpy.data.actions.new("Mine")
    other = api.write_shape_key_action(head, "Mine", {"aah": ([0, 1], [0, 1])}).action
    assert other != users and other.name != "Mine" and api.action_fcurves(users) is None


def test_write_other_interpolation_handles_and_empty_channel(head):
    result = api.write_shape_key_action(
        head, "L", {"aah": ([0, 5, 10], [0, 1, 0]), "oh": ([], [])}, "BEZIER", "AUTO", handle_type="VECTOR"
    )
    assert result.written == ("aah",) and result.missing == () and result.key_count == 3
    points = _fcurves(result.action)["aah"].keyframe_points
    assert {(k.interpolation, k.easing, k.handle_left_type, k.handle_right_type) for k in points} == {
        ("BEZIER", "AUTO", "VECTOR", "VECTOR")
    }
    # VECTOR handles point at the neighbours: the curve is a straight line between keys.
    assert _fcurves(result.action)["aah"].evaluate(2.5) == pytest.approx(0.5, abs=1e-4)


def test_late_first_key_keeps_origin(head):
    action = api.write_shape_key_action(head, "L", {"aah": ([6, 10], [1, 0])}).action
    assert tuple(action.frame_range) == (0.0, 10.0)
    early = api.write_shape_key_action(head, "E", {"aah": ([-3, 4], [0.5, 0])}).action
    assert tuple(early.frame_range) == (-3.0, 4.0)


# --- NLA ---------------------------------------------------------------------------------------------


def test_place_strip_timing_blend_and_user_keys_untouched(head):
    user_action, user_track, user_strip = _user_keys(head)
    before = _snapshot(user_action)
    action = api.write_shape_key_action(
        head, "Speech: hi", {"aah": ([2, 5, 9], [0, 1, 0]), "oh": ([2, 5, 9], [0, 0.5, 0])}
    ).action
    strip = api.place_nla_strip(head, action, 100, "Speech", "Speech: hi")
    ad = head.animation_data
    assert ad.action == user_action and _snapshot(user_action) == before
    assert [t.name for t in ad.nla_tracks] == ["Hand", "Speech"]
    assert list(user_track.strips) == [user_strip] and user_strip.action.name == "HandOh"
    assert strip.name == "Speech: hi" and strip.action == action
    assert (strip.frame_start, strip.frame_end) == (100.0, 109.0)
    assert strip.blend_type == "COMBINE" and strip.extrapolation == "NOTHING"
    if SLOTTED:
        assert strip.action_slot == action.slots[0]
        assert ad.action_slot is not None and ad.action_slot.identifier.startswith("KE")
    # Action frame f plays at 100 + f; speech adds on top of the hand-held 'oh' = 0.25.
    assert _value_at(head, "aah", 105) == pytest.approx(1.0, abs=1e-5)
    assert _value_at(head, "oh", 105) == pytest.approx(0.75, abs=1e-5)
    assert _value_at(head, "oh", 150) == pytest.approx(0.25, abs=1e-5)
    assert _value_at(head, "aah", 50) == pytest.approx(0.0, abs=1e-6)
    assert _value_at(head, "aah", 120) == pytest.approx(0.0, abs=1e-6)  # no HOLD after the line
    assert _value_at(head, "Smile", 20) == pytest.approx(0.7, abs=1e-5)


def test_place_subframe_start(head):
    action = api.write_shape_key_action(head, "S", {"aah": ([0, 4], [0, 1])}, interpolation="LINEAR").action
    strip = api.place_nla_strip(head, action, 10.5, "Speech", "S")
    assert (strip.frame_start, strip.frame_end) == (10.5, 14.5)
    assert _value_at(head, "aah", 12) == pytest.approx(1.5 / 4, abs=1e-5)


def test_replace_same_strip_keeps_track_and_others(head):
    user_action, user_track, user_strip = _user_keys(head)
    a1 = api.write_shape_key_action(head, "Speech: one", {"aah": ([0, 4], [0, 1])}).action
    a2 = api.write_shape_key_action(head, "Speech: two", {"oh": ([0, 4], [0, 1])}).action
    api.place_nla_strip(head, a1, 10, "Speech", "Speech: one")
    other = api.place_nla_strip(head, a2, 40, "Speech", "Speech: two")
    track = head.animation_data.nla_tracks["Speech"]
    track.name = "Speech (renamed by animator)"
    a1 = api.write_shape_key_action(head, "Speech: one", {"aah": ([0, 2, 6], [0, 1, 0])}).action
    again = api.place_nla_strip(head, a1, 20, "Speech", "Speech: one")
    tracks = head.animation_data.nla_tracks
    assert len(tracks) == 2 and again.id_data == head
    names = sorted(s.name for t in tracks for s in t.strips)
    assert names == ["HandOh", "Speech: one", "Speech: two"]
    assert again in list(track.strips) and other in list(track.strips)
    assert (again.frame_start, again.frame_end) == (20.0, 26.0)
    assert (other.frame_start, other.frame_end) == (40.0, 44.0)
    assert head.animation_data.action == user_action and list(user_track.strips) == [user_strip]
    assert _value_at(head, "aah", 22) == pytest.approx(1.0, abs=1e-5)
    assert _value_at(head, "aah", 12) == pytest.approx(0.0, abs=1e-6)


def test_tweak_mode_refused_and_locked_track_skipped(head):
    a = api.write_shape_key_action(head, "A", {"aah": ([0, 10], [1, 1])}).action
    api.place_nla_strip(head, a, 0, "Speech", "A")
    head.animation_data.nla_tracks["Speech"].lock = True
    b = api.write_shape_key_action(head, "B", {"aah": ([0, 10], [1, 1])}).action
    sb = api.place_nla_strip(head, b, 50, "Speech", "B")
    locked, fresh = head.animation_data.nla_tracks
    assert [s.name for s in locked.strips] == ["A"] and [s.name for s in fresh.strips] == ["B"] and sb.name == "B"
    sb.select = fresh.select = True
    head.animation_data.use_tweak_mode = True
    assert head.animation_data.use_tweak_mode
    with pytest.raises(RuntimeError, match="tweak mode"):
        api.place_nla_strip(head, b, 80, "Speech", "C")
    head.animation_data.use_tweak_mode = False
    assert sorted(s.name for t in head.animation_data.nla_tracks for s in t.strips) == ["A", "B"]
    assert head.animation_data.action is None


def test_overlapping_lines_get_a_track_of_their_own(head):
    a = api.write_shape_key_action(head, "A", {"aah": ([0, 10], [1, 1])}).action
    b = api.write_shape_key_action(head, "B", {"oh": ([0, 10], [1, 1])}).action
    sa = api.place_nla_strip(head, a, 0, "Speech", "A")
    sb = api.place_nla_strip(head, b, 5, "Speech", "B")
    tracks = head.animation_data.nla_tracks
    assert len(tracks) == 2 and sa.id_data == head
    assert all(t.name == "Speech" for t in tracks) and len(tracks[0].strips) == len(tracks[1].strips) == 1
    assert (sb.frame_start, sb.frame_end) == (5.0, 15.0)
    assert _value_at(head, "aah", 7) == pytest.approx(1.0) and _value_at(head, "oh", 7) == pytest.approx(1.0)


def test_remove_strips_by_prefix_and_predicate(head):
    user_action, user_track, user_strip = _user_keys(head)
    empty_user_track = head.animation_data.nla_tracks.new()
    empty_user_track.name = "Empty, keep"
    for i, start in enumerate((0, 20, 40)):
        act = api.write_shape_key_action(head, f"Speech: {i}", {"aah": ([0, 5], [0, 1])}).action
        api.place_nla_strip(head, act, start, "Speech", f"Speech: {i}")
    assert api.remove_nla_strips(head, lambda s: s.name == "Speech: 1") == ["Speech: 1"]
    assert "Speech: 1" in bpy.data.actions  # no remove_actions: the action stays (0 users)
    removed = api.remove_nla_strips(head, "Speech: ", remove_actions=True)
    assert sorted(removed) == ["Speech: 0", "Speech: 2"]
    assert [t.name for t in head.animation_data.nla_tracks] == ["Hand", "Empty, keep"]
    assert "Speech: 0" not in bpy.data.actions and "HandOh" in bpy.data.actions
    assert head.animation_data.action == user_action and list(user_track.strips) == [user_strip]
    assert api.remove_nla_strips(head, "Speech: ") == []


def test_bake_matches_evaluation(head):
    _user_keys(head)
    a = api.write_shape_key_action(head, "Speech: a", {"aah": ([0, 3.5, 8], [0, 1, 0])}).action
    b = api.write_shape_key_action(head, "Speech: b", {"oh": ([0, 4, 8], [0, 0.6, 0])}).action
    api.place_nla_strip(head, a, 10, "Speech", "Speech: a")
    api.place_nla_strip(head, b, 30.5, "Speech", "Speech: b")
    scene = bpy.context.scene
    scene.frame_set(7)
    baked = api.bake_nla_to_action(head, "Baked")
    assert scene.frame_current == 7
    curves = _fcurves(baked)
    assert set(curves) == {"aah", "oh", "Smile"}
    assert tuple(curves["aah"].keyframe_points[0].co)[0] == 0.0
    assert {k.interpolation for c in curves.values() for k in c.keyframe_points} == {"LINEAR"}
    expected = {(s, f): _value_at(head, s, f) for s in curves for f in range(0, 201)}
    for (shape, frame), value in expected.items():
        assert curves[shape].evaluate(frame) == pytest.approx(value, abs=1e-5), (shape, frame)
    # Flat runs are thinned: 'aah' is 0 outside 10..18.
    assert len(curves["aah"].keyframe_points) < 20
    assert baked.users == 0 and head.animation_data.action.name != "Baked"
    other = bpy.data.scenes.new("Other")
    with pytest.raises(ValueError, match="no object"):
        api.bake_nla_to_action(head, "Baked", scene=other)


# --- sequencer ---------------------------------------------------------------------------------------


@pytest.fixture
def wav(tmp_path):
    sf = pytest.importorskip("soundfile")
    rate, seconds = 22050, 2.5
    t = np.arange(int(rate * seconds)) / rate
    path = tmp_path / "line.wav"
    sf.write(path, (0.3 * np.sin(2 * np.pi * 220 * t)).astype(np.float32), rate)
    return str(path), seconds


def _strip_collection(scene):
    editor = scene.sequence_editor
    return editor.strips if hasattr(editor, "strips") else editor.sequences


@needs_audio
@pytest.mark.parametrize("fps", [24, 30])
def test_sound_strip_length_matches_wav(head, wav, fps):
    path, seconds = wav
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = fps, 1.0
    scene.sequence_editor_clear()  # the factory scene has one; the writer must create it
    assert scene.sequence_editor is None
    strip = api.add_sound_strip(scene, path, 3, 50, "Speech: hi", pack=False)
    assert strip.name == "Speech: hi" and strip.channel == 3 and strip.type == "SOUND"
    assert api.strip_frame_range(strip) == (50.0, 50.0 + seconds * fps)
    assert strip.sound.packed_file is None


@needs_audio
def test_sound_strip_replace_pack_remove(head, wav, tmp_path):
    path, _ = wav
    scene = bpy.context.scene
    mine = _strip_collection(scene).new_sound("Music", path, 1, 1)
    api.add_sound_strip(scene, path, 2, 10, "Speech: hi", pack=False)
    sounds = len(bpy.data.sounds)
    strip = api.add_sound_strip(scene, path, 2, 30, "Speech: hi", pack=True)
    strips = _strip_collection(scene)
    assert sorted(s.name for s in strips) == ["Music", "Speech: hi"]
    assert len(bpy.data.sounds) == sounds
    assert api.strip_frame_range(strip)[0] == 30.0 and strip.sound.packed_file is not None
    assert strip.channel == 2  # not bumped to another channel by the strip it replaced
    assert api.remove_sound_strips(scene, ["Speech: hi", "absent"]) == ["Speech: hi"]
    assert [s.name for s in strips] == ["Music"] and mine.sound.users == 1
    api.add_sound_strip(scene, path, 2, 30, "Speech: hi", pack=False)
    with pytest.raises(FileNotFoundError):
        api.add_sound_strip(scene, str(tmp_path / "missing.wav"), 2, 1, "Speech: hi", pack=False)
    assert sorted(s.name for s in strips) == ["Music", "Speech: hi"]  # a failed replace keeps the old strip


@needs_audio
def test_no_deprecated_timing_names(head, wav):
    path, _ = wav
    scene = bpy.context.scene
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        strip = api.add_sound_strip(scene, path, 2, 12, "S", pack=False)
        start, end = api.strip_frame_range(strip)
    assert start == 12.0 and end > start


def test_strip_frame_range_nla(head):
    action = api.write_shape_key_action(head, "S", {"aah": ([0, 4], [0, 1])}).action
    assert api.strip_frame_range(api.place_nla_strip(head, action, 7, "Speech", "S")) == (7.0, 11.0)


def test_sequencer_scene_setup(head):
    scene = bpy.context.scene
    changed = api.sequencer_scene_setup(bpy.context, scene)
    if "sequencer_scene" not in bpy.types.WorkSpace.bl_rna.properties:
        assert changed == []
        return
    assert bpy.context.workspace in changed
    assert all(w.sequencer_scene == scene for w in bpy.data.workspaces)
    assert bpy.context.sequencer_scene == scene
    edit = bpy.data.scenes.new("Edit")
    bpy.data.workspaces["Animation"].sequencer_scene = edit
    assert api.sequencer_scene_setup(bpy.context.window_manager, scene) == []
    assert bpy.data.workspaces["Animation"].sequencer_scene == edit
    forced = api.sequencer_scene_setup(bpy.context.window_manager, scene, force=True)
    assert [w.name for w in forced] == ["Animation"]


# --- scene helpers ----------------------------------------------------------------------------------


def test_playback_sync_and_frame_end(head):
    scene = bpy.context.scene
    previous = api.set_playback_sync_audio(scene)
    assert previous == {"sync_mode": "NONE", "use_audio_scrub": False}
    assert scene.sync_mode == "AUDIO_SYNC" and scene.use_audio_scrub
    scene.frame_end = 250
    assert not api.ensure_frame_end(scene, 100)
    assert api.ensure_frame_end(scene, 300.2) and scene.frame_end == 301
    assert scene.frame_end == 301


def test_markers(head):
    scene = bpy.context.scene
    scene.timeline_markers.new("mine", frame=3)
    made = api.add_markers(scene, [("Hi", 10.4), ("Susie", 18.6)], "speech:")
    assert [(m.name, m.frame) for m in made] == [("speech:Hi", 10), ("speech:Susie", 19)]
    assert api.remove_markers(scene, "speech:") == 2
    assert [m.name for m in scene.timeline_markers] == ["mine"]


@needs_audio
def test_save_reload_keeps_strips_slot_and_packed_audio(head, wav, tmp_path):
    path, seconds = wav
    scene = bpy.context.scene
    action = api.write_shape_key_action(head, "Speech: hi", {"aah": ([0, 4, 8], [0, 1, 0])}).action
    api.place_nla_strip(head, action, 10, "Speech", "Speech: hi")
    api.add_sound_strip(scene, path, 2, 10, "Speech: hi", pack=True)
    api.sequencer_scene_setup(bpy.context, scene)
    blend = str(tmp_path / "line.blend")
    bpy.ops.wm.save_as_mainfile(filepath=blend)
    (tmp_path / "line.wav").unlink()  # packed: the audio must survive without the file
    bpy.ops.wm.open_mainfile(filepath=blend)
    key = bpy.data.shape_keys[0]
    scene = bpy.context.scene
    strip = key.animation_data.nla_tracks["Speech"].strips["Speech: hi"]
    assert strip.blend_type == "COMBINE" and strip.action.name == "Speech: hi"
    if SLOTTED:
        assert strip.action_slot is not None and strip.action_slot.target_id_type == "KEY"
    assert _value_at(key, "aah", 14) == pytest.approx(1.0, abs=1e-5)
    sound_strip = _strip_collection(scene)["Speech: hi"]
    assert sound_strip.sound.packed_file is not None
    assert api.strip_frame_range(sound_strip) == (10.0, 10.0 + seconds * scene.render.fps)
    if "sequencer_scene" in bpy.types.WorkSpace.bl_rna.properties:
        assert bpy.context.workspace.sequencer_scene == scene
