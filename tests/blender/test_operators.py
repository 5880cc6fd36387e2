"""Real-bpy tests of speech.speak / speech.clear / speech.bake on the demo head (bpy 4.5 and 5.2), through bpy.ops."""

import json
import os
import time

import pytest

bpy = pytest.importorskip("bpy")

import numpy as np  # noqa: E402

from expressive_speech import core  # noqa: E402
from expressive_speech.operators import blender_api as api  # noqa: E402
from expressive_speech.operators import speaking  # noqa: E402
from expressive_speech.operators.baked import BAKED_PROP  # noqa: E402
from faces import fcurve_keys  # noqa: E402  (tests/blender is on sys.path)

LINE = "<surprised>Hi <happy*0.8>Susie, how are you today?"


@pytest.fixture
def prefs(addon):
    """The add-on's preferences, as when it is enabled in Blender (register() alone adds no Addon entry)."""
    addons = bpy.context.preferences.addons
    entry = addons.new()
    entry.module = "expressive_speech"
    try:
        yield entry.preferences
    finally:
        addons.remove(entry)


# --- what the scene holds -----------------------------------------------------------------------


def _sequencer():
    strips = api._strips(bpy.context.scene)
    return list(strips) if strips is not None else []


def _speech_strips(key):
    if key.animation_data is None:
        return []
    return [s for t in key.animation_data.nla_tracks if t.name == speaking.TRACK_NAME for s in t.strips]


def _fcurve_data(action):
    return fcurve_keys(action, interpolation=True)


def _anim_data(idblock):
    anim = idblock.animation_data
    if anim is None:
        return None
    return {
        "action": anim.action.name if anim.action else None,
        "tracks": [(t.name, t.mute, t.lock, [(s.name, s.action.name if s.action else None, s.frame_start,
                                              s.frame_end, s.blend_type, s.mute, s.extrapolation)
                                             for s in t.strips]) for t in anim.nla_tracks],
    }


def _scene_state():
    """Everything speech.speak could touch, for before/after comparisons."""
    scene = bpy.context.scene
    props = {}
    for a in bpy.data.actions:
        props[a.name] = {k: (v.to_list() if hasattr(v, "to_list") else v) for k, v in a.items()}
    return {
        "actions": {a.name: (props[a.name], _fcurve_data(a)) for a in bpy.data.actions},
        "anim": {f"{type(i).__name__}:{i.name}": _anim_data(i) for i in [*bpy.data.objects, *bpy.data.shape_keys]},
        "shape_keys": {k.name: [(kb.name, kb.value) for kb in k.key_blocks] for k in bpy.data.shape_keys},
        "sequencer": sorted((s.name, s.channel, api.strip_frame_range(s)) for s in _sequencer()),
        "sounds": sorted(s.name for s in bpy.data.sounds),
        "markers": sorted((m.name, m.frame) for m in scene.timeline_markers),
        "frames": (scene.frame_start, scene.frame_end, scene.frame_current),
        "sync": (scene.sync_mode, scene.use_audio_scrub),
        "last_line": scene.expressive_speech.last_line,
    }


def _hand_work(obj):
    """The animator's own work: an active action (BlinkLeft 0→1 at 1/10, aah), a hand strip, a keyed prop."""
    key = obj.data.shape_keys
    smile = key.key_blocks["SmileClosed"]
    for frame, value in ((1, 0.0), (30, 0.6)):
        smile.value = value
        smile.keyframe_insert("value", frame=frame)
    stashed = key.animation_data.action
    stashed.name = "HandSmile"
    track = key.animation_data.nla_tracks.new()
    track.name = "Hand"
    track.strips.new("HandSmile", 1, stashed)
    key.animation_data.action = None
    for name, keys in (("BlinkLeft", ((1, 0.0), (10, 1.0))), ("aah", ((5, 0.2), (40, 0.9)))):
        kb = key.key_blocks[name]
        for frame, value in keys:
            kb.value = value
            kb.keyframe_insert("value", frame=frame)
    key.animation_data.action.name = "HandFace"
    prop = bpy.data.objects.new("Prop", bpy.data.meshes.new("Prop"))
    bpy.context.scene.collection.objects.link(prop)
    for frame, x in ((1, 0.0), (20, 2.0)):
        prop.location.x = x
        prop.keyframe_insert("location", frame=frame)
    bpy.context.view_layer.objects.active = obj


def _hand_state():
    state = _scene_state()
    ours = {name for name, (p, _) in state["actions"].items() if p.get(api.OWNER_PROP)}
    state["actions"] = {k: v for k, v in state["actions"].items() if k not in ours}
    for anim in state["anim"].values():
        if anim is not None:
            anim["tracks"] = [t for t in anim["tracks"] if t[0] != speaking.TRACK_NAME]
    return {k: state[k] for k in ("actions", "anim")}


def _evaluated(key, frame):
    bpy.context.scene.frame_set(frame)
    return key.evaluated_get(bpy.context.evaluated_depsgraph_get())


def _reports(capfd) -> str:
    out, err = capfd.readouterr()
    return out + err


# --- speak ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("fps,fps_base", [(24, 1), (30, 1), (30000, 1001)])
def test_speak_keys_match_core_and_strips_align(head, fps, fps_base):
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = fps, fps_base
    scene.frame_end, scene.sync_mode, scene.use_audio_scrub = 10, "NONE", False
    start = 7
    scene.frame_set(start)
    assert bpy.ops.speech.speak(text=LINE) == {"FINISHED"}

    rate = fps / fps_base
    perf = core.perform(LINE, core.Settings.make(fps=rate))
    key = head.data.shape_keys
    (strip,) = _speech_strips(key)
    action = strip.action
    assert action.get(api.OWNER_PROP)
    assert strip.frame_start - strip.action_frame_start == pytest.approx(start)  # local frame 0 at the start
    assert strip.blend_type == "COMBINE"

    checked = 0
    for name, (frames, values) in perf.tracks.channels.items():
        peaks = frames[values >= values.max() - 1e-9] if values.max() > 0.05 else frames[:1]
        for f in peaks:
            scene.frame_set(start + int(f))
            got = key.key_blocks[name].value
            assert got == pytest.approx(perf.tracks.evaluate(name, [f])[0], abs=1e-3), (name, f)
            checked += 1
    assert checked >= 5
    # every frame of the line, not just the peaks (outside it the strip, extrapolation NOTHING, gives 0)
    length = perf.utterance.duration * rate
    names = list(perf.tracks.channels)
    frames = np.arange(0, int(max(f.max() for f, _ in perf.tracks.channels.values())) + 1)
    want = np.stack([perf.tracks.evaluate(n, frames) for n in names], axis=1)
    got = np.array([[_evaluated(key, start + int(f)).key_blocks[n].value for n in names] for f in frames])
    np.testing.assert_allclose(got, want, atol=1e-3)
    assert want.max() > 0.3

    (sound,) = _sequencer()
    lo, hi = api.strip_frame_range(sound)
    assert lo == start
    assert abs((hi - lo) - length) <= 1.0
    assert sound.sound.packed_file is not None  # unsaved file: the audio travels inside the .blend
    assert scene.frame_end >= start + length - 1
    assert (scene.sync_mode, scene.use_audio_scrub) == ("AUDIO_SYNC", True)
    assert scene.expressive_speech.last_line == perf.script.text == "Hi Susie, how are you today?"
    assert [w.name for w in scene.expressive_speech.last_words] == [w.text for w in perf.script.words]


def test_speak_saved_file_writes_relative_wav(head, tmp_path):
    blend = tmp_path / "face.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    assert bpy.ops.speech.speak(text="Hello there") == {"FINISHED"}
    (sound,) = _sequencer()
    path = sound.sound.filepath
    assert path.startswith("//speech/"), path
    assert sound.sound.packed_file is None
    wav = tmp_path / "speech" / os.path.basename(path)
    assert wav.is_file() and wav.stat().st_size > 1000
    assert os.path.samefile(bpy.path.abspath(path), wav)


def test_respeak_same_frame_replaces_other_frame_adds(head):
    key = head.data.shape_keys
    assert bpy.ops.speech.speak(text="Hello there") == {"FINISHED"}
    first = _speech_strips(key)[0].action.name
    assert bpy.ops.speech.speak(text="Something else entirely") == {"FINISHED"}
    strips = _speech_strips(key)
    assert len(strips) == 1 and "Something" in strips[0].name
    assert first not in bpy.data.actions
    assert len(speaking.our_actions(head)) == 1
    assert len(_sequencer()) == 1 and len(bpy.data.sounds) == 1
    assert bpy.ops.speech.speak(text="Something else entirely") == {"FINISHED"}  # same text again
    assert len(_speech_strips(key)) == 1 and len(_sequencer()) == 1 and len(bpy.data.sounds) == 1

    bpy.context.scene.frame_set(200)
    assert bpy.ops.speech.speak(text="A second line") == {"FINISHED"}
    starts = sorted(s.frame_start - s.action_frame_start for s in _speech_strips(key))
    assert starts == [1, 200]
    assert sorted(api.strip_frame_range(s)[0] for s in _sequencer()) == [1, 200]
    assert len(speaking.our_actions(head)) == 2


def test_hand_keys_survive_speak_respeak_clear(head):
    _hand_work(head)
    key = head.data.shape_keys
    before = _hand_state()
    blink_at_10 = _evaluated(key, 10).key_blocks["BlinkLeft"].value
    assert blink_at_10 == pytest.approx(1.0)

    assert bpy.ops.speech.speak(text=LINE) == {"FINISHED"}
    assert _hand_state() == before
    assert key.animation_data.action.name == "HandFace"
    assert _evaluated(key, 10).key_blocks["BlinkLeft"].value == pytest.approx(blink_at_10)
    assert bpy.ops.speech.speak(text="Another line on the same frame") == {"FINISHED"}
    assert _hand_state() == before
    bpy.context.scene.frame_set(120)
    assert bpy.ops.speech.speak(text="A later line") == {"FINISHED"}
    assert _hand_state() == before
    assert len(_speech_strips(key)) == 2

    assert bpy.ops.speech.clear() == {"FINISHED"}
    assert _hand_state() == before
    assert not _speech_strips(key) and not speaking.our_actions(head)
    assert _sequencer() == [] and len(bpy.data.sounds) == 0


# Undo cannot run headless: bpy.ops.ed.undo's poll needs a window (ed.undo_push works but nothing can be
# undone), so instead a failing Speak must leave the scene exactly as it was.


def _assert_fails_untouched(capfd, expect: str, **kwargs):
    before = _scene_state()
    with pytest.raises(RuntimeError) as err:
        bpy.ops.speech.speak(**kwargs)
    assert expect in str(err.value)
    assert "Traceback" not in _reports(capfd)
    assert _scene_state() == before
    return str(err.value)


def test_unwritable_audio_folder_changes_nothing(head, prefs, tmp_path, capfd):
    _hand_work(head)
    assert bpy.ops.speech.speak(text="Hello there") == {"FINISHED"}
    blocker = tmp_path / "not_a_folder"
    blocker.write_text("x")
    prefs.audio_folder = str(blocker / "speech") + os.sep
    _assert_fails_untouched(capfd, "cannot write", text="Hello there")  # a re-speak: the old line must stay
    _assert_fails_untouched(capfd, "cannot write", text="A new line")


def test_tweak_mode_error_changes_nothing(head, capfd):
    key = head.data.shape_keys
    assert bpy.ops.speech.speak(text="Hello there") == {"FINISHED"}
    anim = key.animation_data
    anim.nla_tracks.active = anim.nla_tracks[0]
    anim.nla_tracks[0].strips[0].select = True
    anim.use_tweak_mode = True
    assert anim.use_tweak_mode
    _assert_fails_untouched(capfd, "tweak mode", text="Different words")


def _plain_mesh(name, shape_keys):
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [], [(0, 1, 2)])
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    for kb in shape_keys:
        obj.shape_key_add(name=kb, from_mix=False)
    bpy.context.view_layer.objects.active = obj
    return obj


def test_no_active_object_or_no_shape_keys_polls_false(addon, capfd):
    bpy.context.view_layer.objects.active = None
    assert not bpy.ops.speech.speak.poll()
    before = _scene_state()
    with pytest.raises(RuntimeError, match="no active object"):
        bpy.ops.speech.speak(text="Hello")
    _plain_mesh("Plain", [])
    assert not bpy.ops.speech.speak.poll()
    for op in (bpy.ops.speech.speak, bpy.ops.speech.clear, bpy.ops.speech.bake):
        with pytest.raises(RuntimeError, match="no shape keys"):
            op()
    assert {k: v for k, v in _scene_state().items() if k != "anim"} == {
        k: v for k, v in before.items() if k != "anim"}
    assert bpy.data.objects["Plain"].data.shape_keys is None


def test_shape_keys_matching_no_preset(addon, capfd):
    _plain_mesh("Robot", ["Basis", "Antenna", "Beep"])  # (JawOpen is ARKit's jawOpen: names match tolerantly)
    message = _assert_fails_untouched(capfd, "none of the shape keys", text="Hello there")
    assert "aah" in message and "B,M,P" in message


def test_some_shapes_missing_speaks_the_rest(head, capfd):
    text = "Hi Susie, how are you today?"
    perf = core.perform(text, core.Settings.make(fps=24))
    gone = sorted(k for k in perf.tracks.channels if k in perf.tracks.mouth_channels)[:2]  # not the blink keys
    for name in gone:
        head.shape_key_remove(head.data.shape_keys.key_blocks[name])
    _reports(capfd)
    assert bpy.ops.speech.speak(text=text) == {"FINISHED"}
    assert f"missing shape keys: {', '.join(gone)}" in _reports(capfd)
    (strip,) = _speech_strips(head.data.shape_keys)
    keyed = {api._shape_name_from_path(p) for p, _ in _fcurve_data(strip.action)}
    assert keyed == set(perf.tracks.channels) - set(gone)


def test_auto_rig_detects_the_preset(head):
    from expressive_speech.props import scene_settings

    props = bpy.context.scene.expressive_speech
    assert props.rig == "AUTO"
    assert scene_settings.rig_match(head, props.rig)[2] == []  # the demo head has every FaceGen key
    arkit = _plain_mesh("Avatar", ["Basis", "jawOpen", "mouthFunnel", "mouthPucker", "mouthClose"])
    assert speaking.resolve_rig(arkit) == "arkit"
    assert bpy.ops.speech.speak(text="Hello there, how are you?") == {"FINISHED"}
    (strip,) = _speech_strips(arkit.data.shape_keys)
    keyed = {api._shape_name_from_path(p) for p, _ in _fcurve_data(strip.action)}
    assert "jawOpen" in keyed and keyed <= {"jawOpen", "mouthFunnel", "mouthPucker", "mouthClose"}
    with pytest.raises(RuntimeError, match="rig preset 'facegen'"):  # an explicit preset beats detection
        bpy.ops.speech.speak(text="Hello", rig="facegen")


def test_malformed_tags_report_position(head, capfd):
    message = _assert_fails_untouched(capfd, "at character", text="Hello <happy there")
    assert "7" in message


def test_empty_text_is_a_clear_error(head, capfd):
    for text in ("   ", "<happy>", "\x00\x00"):
        _assert_fails_untouched(capfd, "nothing to speak", text=text)


def test_text_datablock_mode(head):
    props = bpy.context.scene.expressive_speech
    props.use_text_block = True
    before = _scene_state()
    with pytest.raises(RuntimeError, match="no Text datablock"):
        bpy.ops.speech.speak()
    assert _scene_state() == before
    block = bpy.data.texts.new("Script")
    block.write("<sad>I lost my keys.\n<happy>Oh, here they are!")
    props.text_block = block
    assert bpy.ops.speech.speak() == {"FINISHED"}
    assert props.last_line == "I lost my keys.\nOh, here they are!"
    assert [w.emotion for w in props.last_words][:2] == ["sad", "sad"]
    assert "happy" in [w.emotion for w in props.last_words]


def test_operator_overrides_beat_panel(head):
    props = bpy.context.scene.expressive_speech
    props.rate, props.voice = 90, "en-gb"
    text = "Speaking quickly now, with a few more words"
    assert bpy.ops.speech.speak(text=text, rate=300, voice="en-us") == {"FINISHED"}
    fast = core.perform(text, core.Settings.make(fps=24, rate=300, voice="en-us")).utterance.duration
    slow = core.perform(text, core.Settings.make(fps=24, rate=90, voice="en-gb")).utterance.duration
    (sound,) = _sequencer()
    lo, hi = api.strip_frame_range(sound)
    assert abs((hi - lo) - fast * 24) <= 1.0
    assert fast * 24 < (hi - lo) + 1 < slow * 24
    # and without overrides the panel's settings apply
    bpy.context.scene.frame_set(400)
    assert bpy.ops.speech.speak(text=text) == {"FINISHED"}
    later = max(_sequencer(), key=lambda s: api.strip_frame_range(s)[0])
    lo, hi = api.strip_frame_range(later)
    assert abs((hi - lo) - slow * 24) <= 1.0


def test_long_text_datablock(head, capfd):
    words = ("the quick brown fox jumps over a lazy dog and then it runs far away " * 1400).split()[:20_000]
    block = bpy.data.texts.new("Long")
    block.write(" ".join(words))
    props = bpy.context.scene.expressive_speech
    props.use_text_block, props.text_block = True, block
    t0 = time.perf_counter()
    result = bpy.ops.speech.speak()
    elapsed = time.perf_counter() - t0
    assert result == {"FINISHED"}
    assert elapsed < 120, elapsed
    assert "Traceback" not in _reports(capfd)
    assert len(props.last_words) == 20_000
    (strip,) = _speech_strips(head.data.shape_keys)
    assert strip.frame_end - strip.frame_start > 20_000 / 175 * 60 * 24 * 0.5


def test_markers_added_and_cleared(head):
    scene = bpy.context.scene
    scene.timeline_markers.new("mine", frame=3)
    scene.expressive_speech.add_markers = True
    scene.frame_set(11)
    assert bpy.ops.speech.speak(text="Hi there Susie") == {"FINISHED"}
    ours = sorted((m.frame, m.name) for m in scene.timeline_markers if m.name.startswith(speaking.MARKER_PREFIX))
    assert [n for _, n in ours] == [speaking.MARKER_PREFIX + w for w in ("Hi", "there", "Susie")]
    assert ours[0][0] >= 11 and ours[0][0] < ours[1][0] < ours[2][0]
    assert bpy.ops.speech.clear() == {"FINISHED"}
    assert [(m.name, m.frame) for m in scene.timeline_markers] == [("mine", 3)]


def test_clear_removes_only_ours(head):
    _hand_work(head)
    scene = bpy.context.scene
    other = _plain_mesh("Other", ["Basis", "aah", "oh", "ee"])
    assert bpy.ops.speech.speak(text="Hi on the other face") == {"FINISHED"}
    bpy.context.view_layer.objects.active = head
    scene.frame_set(50)
    assert bpy.ops.speech.speak(text=LINE) == {"FINISHED"}
    other_state = (_anim_data(other.data.shape_keys), [a.name for a in speaking.our_actions(other)])
    assert bpy.ops.speech.clear() == {"FINISHED"}
    assert speaking.our_actions(head) == [] and not _speech_strips(head.data.shape_keys)
    assert (_anim_data(other.data.shape_keys), [a.name for a in speaking.our_actions(other)]) == other_state
    assert [api.strip_frame_range(s)[0] for s in _sequencer()] == [1]  # the other face's sound stays
    assert bpy.ops.speech.clear() == {"FINISHED"}  # nothing left: still fine


# --- bake and export ----------------------------------------------------------------------------------


def test_bake_matches_evaluation_and_exports_gltf_weights(head, tmp_path):
    scene = bpy.context.scene
    key = head.data.shape_keys
    assert bpy.ops.speech.speak(text=LINE) == {"FINISHED"}
    scene.frame_set(60)
    assert bpy.ops.speech.speak(text="And a second line") == {"FINISHED"}
    names = [kb.name for kb in key.key_blocks[1:]]
    first = int(min(s.frame_start for s in _speech_strips(key)))
    last = int(np.ceil(max(s.frame_end for s in _speech_strips(key))))
    frames = range(first, last + 1)
    pre = np.array([[_evaluated(key, f).key_blocks[n].value for n in names] for f in frames])
    assert pre.max() > 0.3

    assert bpy.ops.speech.bake() == {"FINISHED"}
    baked = key.animation_data.action
    assert baked is not None and baked.get(BAKED_PROP) == head.name
    assert all(s.mute for s in _speech_strips(key))
    post = np.array([[_evaluated(key, f).key_blocks[n].value for n in names] for f in frames])
    np.testing.assert_allclose(post, pre, atol=1e-4)
    assert bpy.ops.speech.bake() == {"FINISHED"}  # re-bake replaces the old bake
    assert [a for a in bpy.data.actions if a.get(BAKED_PROP)] == [key.animation_data.action]

    out = tmp_path / "face.gltf"
    options = {"filepath": str(out), "export_format": "GLTF_SEPARATE", "use_selection": True,
               "export_animations": True, "export_morph": True, "export_morph_animation": True,
               "export_animation_mode": "ACTIVE_ACTIONS", "export_force_sampling": True}
    known = {p.identifier for p in bpy.ops.export_scene.gltf.get_rna_type().properties}
    head.select_set(True)
    assert bpy.ops.export_scene.gltf(**{k: v for k, v in options.items() if k in known}) == {"FINISHED"}
    gltf = json.loads(out.read_text())
    mesh_index = next(n["mesh"] for n in gltf["nodes"] if n.get("name") == head.name)
    assert len(gltf["meshes"][mesh_index]["primitives"][0]["targets"]) == len(names)
    channels = [(anim, ch) for anim in gltf["animations"] for ch in anim["channels"]
                if ch["target"]["path"] == "weights"]
    assert channels
    buffers = {i: (tmp_path / b["uri"]).read_bytes() for i, b in enumerate(gltf["buffers"])}

    def accessor(index):
        acc = gltf["accessors"][index]
        view = gltf["bufferViews"][acc["bufferView"]]
        count = acc["count"] * {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}[acc["type"]]
        offset = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
        return np.frombuffer(buffers[view["buffer"]], dtype=np.float32, count=count, offset=offset)

    anim, ch = channels[0]
    sampler = anim["samplers"][ch["sampler"]]
    weights = accessor(sampler["output"])
    times = accessor(sampler["input"])
    assert weights.size == times.size * len(names)
    assert np.abs(weights).max() > 0.3
    assert times.max() - times.min() > 1.0  # seconds: both lines


def test_bake_refuses_over_an_animators_action(head, capfd):
    _hand_work(head)
    assert bpy.ops.speech.speak(text="Hello") == {"FINISHED"}
    before = _scene_state()
    with pytest.raises(RuntimeError, match="push it down"):
        bpy.ops.speech.bake()
    assert _scene_state() == before


def test_bake_without_lines_is_an_error(head):
    with pytest.raises(RuntimeError, match="no spoken lines"):
        bpy.ops.speech.bake()


def test_respeak_removes_only_that_lines_markers(head):
    scene = bpy.context.scene
    scene.expressive_speech.add_markers = True
    assert bpy.ops.speech.speak(text="Hi there") == {"FINISHED"}
    first = sorted((m.name, m.frame) for m in scene.timeline_markers)
    scene.frame_set(100)
    assert bpy.ops.speech.speak(text="Hi you") == {"FINISHED"}
    assert bpy.ops.speech.speak(text="Hi again you") == {"FINISHED"}  # replaces the line at 100
    marks = sorted((m.name, m.frame) for m in scene.timeline_markers)
    assert [m for m in marks if m[1] < 100] == first
    assert sorted(n for n, f in marks if f >= 100) == sorted(speaking.MARKER_PREFIX + w for w in ("Hi", "again", "you"))


def test_renamed_face_keeps_its_lines(head):
    assert bpy.ops.speech.speak(text="Hello there") == {"FINISHED"}
    head.name = "Renamed"
    assert bpy.ops.speech.speak(text="Replaced line") == {"FINISHED"}
    assert bpy.ops.speech.bake() == {"FINISHED"}
    head.name = "Renamed again"
    assert len(_speech_strips(head.data.shape_keys)) == 1 and len(_sequencer()) == 1
    assert len([a for a in bpy.data.actions if a.get(speaking.PROP_START) is not None]) == 1
    assert bpy.ops.speech.clear() == {"FINISHED"}
    assert not _speech_strips(head.data.shape_keys) and _sequencer() == []
    assert not [a for a in bpy.data.actions if a.get(api.OWNER_PROP)]
