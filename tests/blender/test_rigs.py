"""Real-bpy tests of issue 7's Blender part: every rig preset detected and spoken on a mesh with its names, the
mapping table (tolerant set-up, live edits, user presets) and multi-mesh characters (bpy 4.5 and 5.2)."""

import os

import pytest

bpy = pytest.importorskip("bpy")

import numpy as np  # noqa: E402

from expressive_speech.props import rig_table  # noqa: E402
from expressive_speech.core import available_rigs, detect_rig, load_rig  # noqa: E402
from expressive_speech.operators import blender_api as api  # noqa: E402
from expressive_speech.operators import character, speaking  # noqa: E402
from expressive_speech.operators.baked import BAKED_PROP  # noqa: E402
from faces import fcurve_keys, make_mesh  # noqa: E402  (tests/blender is on sys.path: no __init__.py)

LINE = "<surprised>Hi <happy*0.8>Susie, <sad>how are <angry>you <fearful>today, <disgusted>my friend?"
PRESETS = ("facegen", "arkit", "oculus", "vrchat", "vrm1", "vrm0", "vroid", "preston_blair", "rhubarb", "mpfb")
EYES = ("eyeBlinkLeft", "eyeBlinkRight", "eyeWideLeft", "eyeWideRight", "eyeSquintLeft", "eyeSquintRight")


@pytest.fixture
def scene(addon):
    return addon


def speak(obj, text=LINE, start=1, meshes=None, rig="AUTO"):
    props = bpy.context.scene.expressive_speech
    settings = speaking.core_settings(props, {"rig": rig}, obj)
    return speaking.speak_on(bpy.context.scene, obj, text, settings, speaking.SpeakOptions(start_frame=start),
                             rig=rig_table.rig_for(obj), meshes=meshes)


def curves(action):
    return {api._shape_name_from_path(path): np.array(co, dtype=np.float32)
            for (path, _i), co in fcurve_keys(action).items()}


def line_action(obj):
    actions = speaking.our_actions(obj)
    assert len(actions) == 1, [a.name for a in actions]
    return actions[0]


def strips(obj):
    key = obj.data.shape_keys
    if key.animation_data is None:
        return []
    return [s for t in key.animation_data.nla_tracks for s in t.strips]


# --- every preset ---------------------------------------------------------------------------------


def test_every_preset_is_listed():
    assert set(PRESETS) <= set(available_rigs())


@pytest.mark.parametrize("preset", PRESETS)
def test_preset_mesh_detected_and_speaks_with_nothing_missing(scene, preset):
    keys = load_rig(preset).wanted()
    obj = make_mesh(f"Face_{preset}", keys)
    assert detect_rig(keys).preset == preset
    assert speaking.resolve_rig(obj) == preset
    result = speak(obj)
    assert result.performance.rig.id == preset
    assert result.missing == ()
    assert result.performance.tracks.missing == ()
    assert "missing" not in result.summary(obj.name)
    assert set(result.written) <= set(keys) and len(result.written) >= 3
    # the same through the mapping table, set up by auto-detection
    assert bpy.ops.speech.rig_table_setup(preset="AUTO") == {"FINISHED"}
    table = obj.expressive_speech_rig
    assert table.enabled and table.source == preset
    assert rig_table.status(obj)["missing_keys"] == []
    result = speak(obj, start=200)
    assert result.missing == () and result.performance.tracks.missing == ()


def test_mixed_mesh_reports_missing(scene):
    rig = load_rig("oculus")
    keep = [k for k in rig.keys if not k.startswith("viseme_")] + ["viseme_aa", "viseme_PP", "viseme_O", "other"]
    obj = make_mesh("Mixed", keep)
    result = speak(obj, rig="oculus")
    assert "viseme_FF" in result.missing and "viseme_aa" not in result.missing
    assert "missing shape keys: " in result.summary(obj.name)
    assert "viseme_aa" in result.written
    # the mapping table marks the same keys as missing
    assert bpy.ops.speech.rig_table_setup(preset="oculus") == {"FINISHED"}
    assert "viseme_FF" in rig_table.status(obj)["missing_keys"]
    assert "viseme_aa" not in rig_table.status(obj)["missing_keys"]


# --- mapping table ----------------------------------------------------------------------------------


def test_table_binds_tolerant_names(scene):
    rig = load_rig("facegen")
    names = [f"Phoneme_{k}" for k in rig.keys] + ["BlinkLeft", "BlinkRight"]
    obj = make_mesh("Tolerant", names)
    assert rig_table.preset_name_for(obj, "AUTO") == "facegen"
    assert bpy.ops.speech.rig_table_setup(preset="AUTO") == {"FINISHED"}
    table = obj.expressive_speech_rig
    assert {e.key for e in table.entries} <= set(names)
    assert next(e.key for e in table.entries if e.shape == "aah") == "Phoneme_aah"
    result = speak(obj)
    assert result.missing == ()
    # every mapped key under its tolerant name (the blink keys, on by default, are spelt as the preset's)
    assert result.written and all(k.startswith("Phoneme_") for k in result.written if k not in rig.blink.values())


def test_table_edit_changes_driven_key_live(scene):
    rig = load_rig("oculus")
    obj = make_mesh("Live", list(rig.wanted()) + ["MyClosure"])
    assert bpy.ops.speech.rig_table_setup(preset="AUTO") == {"FINISHED"}
    speak(obj, text="Bob bought a map.")
    action = line_action(obj)
    before = curves(action)
    assert "viseme_PP" in before and "MyClosure" not in before
    assert bpy.context.scene.expressive_speech_rules.live
    entry = next(e for e in obj.expressive_speech_rig.entries if e.shape == "bmp")
    entry.key = "MyClosure"  # the picker's write: re-animates in place
    after = curves(line_action(obj))
    assert "MyClosure" in after and "viseme_PP" not in after
    np.testing.assert_allclose(after["MyClosure"], before["viseme_PP"])
    entry.weight = 0.5
    half = curves(line_action(obj))["MyClosure"]
    assert half[:, 1].max() == pytest.approx(before["viseme_PP"][:, 1].max() * 0.5, abs=1e-3)
    # a new line uses the table too
    assert "MyClosure" in speak(obj, text="Bob", start=300).written
    # switching the table off: the preset again (live)
    obj.expressive_speech_rig.enabled = False
    assert "viseme_PP" in curves(next(a for a in speaking.our_actions(obj) if a["speech_start"] == 1))


def test_table_rows_add_remove(scene):
    obj = make_mesh("Rows", load_rig("arkit").wanted())
    assert bpy.ops.speech.rig_table_setup(preset="arkit") == {"FINISHED"}
    table = obj.expressive_speech_rig
    n = len(table.entries)
    assert bpy.ops.speech.rig_entry(action="ADD", shape="oh") == {"FINISHED"}
    assert len(table.entries) == n + 1
    shapes = [e.shape for e in table.entries]
    first, last = shapes.index("oh"), len(shapes) - 1 - shapes[::-1].index("oh")
    assert set(shapes[first:last + 1]) == {"oh"}  # kept together
    assert table.entries[last].key == ""
    assert bpy.ops.speech.rig_entry(action="REMOVE", index=last) == {"FINISHED"}
    assert len(table.entries) == n
    with pytest.raises(RuntimeError, match="unknown abstract shape"):
        bpy.ops.speech.rig_entry(action="ADD", shape="nonsense")


def test_user_preset_round_trip(scene, tmp_path, monkeypatch):
    monkeypatch.setattr(rig_table, "user_presets_dir", lambda: str(tmp_path))
    rig = load_rig("vrm1")
    obj = make_mesh("Saver", list(rig.wanted()) + ["Extra"])
    assert bpy.ops.speech.rig_table_setup(preset="vrm1") == {"FINISHED"}
    table = obj.expressive_speech_rig
    table.entries[0].key, table.entries[0].weight = "Extra", 0.25
    saved = rig_table.table_data(table)
    assert bpy.ops.speech.rig_preset_save(name="My Avatar") == {"FINISHED"}
    path = os.path.join(str(tmp_path), "My Avatar.toml")
    assert os.path.exists(path)
    loaded = load_rig(path)  # the schema of presets/rigs
    assert loaded.name == "My Avatar"
    np.testing.assert_allclose(loaded.matrix, rig_table.rig_for(obj).matrix)
    assert loaded.keys == rig_table.rig_for(obj).keys
    # wreck the table, then load the preset back (through the operator's list of presets)
    assert bpy.ops.speech.rig_table_setup(preset="arkit") == {"FINISHED"}
    items = [p for _, p in rig_table.preset_paths()]
    assert path in items
    assert bpy.ops.speech.rig_preset_load(preset=path) == {"FINISHED"}
    again = rig_table.table_data(table)
    assert again["shapes"] == saved["shapes"] and again.get("blink") == saved.get("blink")
    # a broken file changes nothing
    bad = tmp_path / "broken.toml"
    bad.write_text('[shapes]\nnot_a_shape = "x"\n')
    with pytest.raises(RuntimeError, match="left as it was"):
        bpy.ops.speech.rig_preset_load(filepath=str(bad))
    assert rig_table.table_data(table)["shapes"] == saved["shapes"]


def test_table_is_saved_in_the_blend(scene, tmp_path):
    obj = make_mesh("Kept", load_rig("vrm0").wanted())
    assert bpy.ops.speech.rig_table_setup(preset="vrm0") == {"FINISHED"}
    obj.expressive_speech_rig.entries[0].weight = 0.125
    data = rig_table.table_data(obj.expressive_speech_rig)
    path = str(tmp_path / "kept.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    kept = bpy.data.objects["Kept"].expressive_speech_rig
    assert kept.enabled and rig_table.table_data(kept) == data


def test_table_remove_goes_back_to_preset(scene):
    obj = make_mesh("Removed", load_rig("vrchat").wanted())
    assert bpy.ops.speech.rig_table_setup() == {"FINISHED"}
    assert rig_table.rig_for(obj) is not None
    assert bpy.ops.speech.rig_table_remove() == {"FINISHED"}
    assert rig_table.rig_for(obj) is None and len(obj.expressive_speech_rig.entries) == 0


# --- multi-mesh characters ---------------------------------------------------------------------------


def _character(scene):
    bpy.context.scene.expressive_speech.use_blinks = False  # on by default; here the lashes (blink keys only) stay idle
    arm = bpy.data.objects.new("Armature", bpy.data.armatures.new("Armature"))
    scene.collection.objects.link(arm)
    teeth = make_mesh("Teeth", ["jawOpen"], parent=arm, active=False)
    eyes = make_mesh("Eyes", EYES, parent=arm, active=False)
    lashes = make_mesh("Lashes", ["eyeBlinkLeft", "eyeBlinkRight"], parent=arm, active=False)
    other = make_mesh("Stranger", ["jawOpen"], active=False)  # not of the character
    head = make_mesh("Head", load_rig("arkit").wanted(), parent=arm)
    return head, teeth, eyes, lashes, other


def test_character_meshes_driven_from_one_set_of_curves(scene):
    head, teeth, eyes, lashes, other = _character(scene)
    assert set(character.character_meshes(head, [head], scene)) == {teeth, eyes, lashes}
    result = speak(head, meshes=None)  # the headless default: the meshes under the same armature
    # with blinks off a mesh with blink keys only has nothing to follow
    assert result.meshes == ("Head", "Teeth", "Eyes")
    assert "drove 3 meshes" in result.summary("Head")
    lead, jaw, eye = line_action(head), line_action(teeth), line_action(eyes)
    assert not speaking.our_actions(lashes) and not speaking.our_actions(other)
    assert jaw[character.PROP_LINE] == lead[character.PROP_LINE] == eye[character.PROP_LINE]
    head_curves, teeth_curves = curves(lead), curves(jaw)
    assert set(teeth_curves) == {"jawOpen"}
    np.testing.assert_array_equal(teeth_curves["jawOpen"], head_curves["jawOpen"])
    assert set(curves(eye)) <= set(EYES) and "eyeWideLeft" in curves(eye)
    np.testing.assert_array_equal(curves(eye)["eyeWideLeft"], head_curves["eyeWideLeft"])
    (hs,), (ts,) = strips(head), strips(teeth)
    assert (hs.frame_start, hs.frame_end) == (ts.frame_start, ts.frame_end)
    # the evaluated jaw is the same on both meshes
    for frame in (5, 12, 20):
        scene.frame_set(frame)
        assert teeth.data.shape_keys.key_blocks["jawOpen"].value == pytest.approx(
            head.data.shape_keys.key_blocks["jawOpen"].value, abs=1e-5)


def test_character_speak_operator_respeak_live_bake_clear(scene):
    head, teeth, eyes, lashes, other = _character(scene)
    scene.frame_set(10)
    assert bpy.ops.speech.speak(text=LINE) == {"FINISHED"}
    assert bpy.ops.speech.speak(text="<happy>Once again") == {"FINISHED"}  # same frame: replaces the line
    for obj in (head, teeth, eyes):
        assert len(strips(obj)) == 1, obj.name
        assert line_action(obj)["speech_text"] == "Once again"
    assert len({line_action(o)[character.PROP_LINE] for o in (head, teeth, eyes)}) == 1
    # live re-animation (an animator control) rewrites every mesh of the line
    before = curves(line_action(teeth))["jawOpen"].copy()
    scene.expressive_speech.strength = 0.5
    after_head, after_teeth = curves(line_action(head)), curves(line_action(teeth))
    np.testing.assert_array_equal(after_teeth["jawOpen"], after_head["jawOpen"])
    assert after_teeth["jawOpen"][:, 1].max() < before[:, 1].max()
    # bake flattens each mesh (a mesh that cannot be baked is reported, the others still are)
    assert bpy.ops.speech.bake() == {"FINISHED"}
    for obj in (head, teeth, eyes):  # one action for the character (a slot per mesh: one glTF clip)
        assert obj.data.shape_keys.animation_data.action.get(BAKED_PROP) == head.name
    # clear removes the line from all of them
    assert bpy.ops.speech.clear() == {"FINISHED"}
    for obj in (head, teeth, eyes):
        assert not speaking.our_actions(obj) and not strips(obj)
        assert obj.data.shape_keys.animation_data.action is None
    assert not [a for a in bpy.data.actions if a.get(api.OWNER_PROP)]


def test_selected_meshes_are_the_character(scene):
    beard = make_mesh("Beard", ["jawOpen", "mouthSmileLeft"], active=False)
    unselected = make_mesh("Unselected", ["jawOpen"], active=False)
    head = make_mesh("Head", load_rig("arkit").wanted())
    beard.select_set(True)
    assert character.character_meshes(head, bpy.context.selected_objects, scene) == [beard]
    head.select_set(False)  # an active face that is not selected does not take the selection along
    assert character.character_meshes(head, bpy.context.selected_objects, scene) == []
    head.select_set(True)
    assert bpy.ops.speech.speak(text="<happy>Hello there") == {"FINISHED"}
    assert "jawOpen" in curves(line_action(beard))
    assert not speaking.our_actions(unselected)
    # clearing from the beard removes the whole line
    bpy.context.view_layer.objects.active = beard
    assert bpy.ops.speech.clear() == {"FINISHED"}
    assert not speaking.our_actions(head) and not speaking.our_actions(beard)


def test_character_uses_head_table(scene):
    head, teeth, eyes, lashes, other = _character(scene)
    teeth.data.shape_keys.key_blocks["jawOpen"].name = "JawDrop"
    api.add_shape_key(head, "JawDrop")
    assert bpy.ops.speech.rig_table_setup(preset="arkit") == {"FINISHED"}
    for e in head.expressive_speech_rig.entries:
        if e.key == "jawOpen":
            e.key = "JawDrop"
    assert bpy.ops.speech.speak(text="Open wide, ah!") == {"FINISHED"}
    assert "JawDrop" in curves(line_action(teeth))
    np.testing.assert_array_equal(curves(line_action(teeth))["JawDrop"], curves(line_action(head))["JawDrop"])


class FakeLayout:
    """Records what a panel draws (no UI context is needed): labels, alert rows, operators."""

    def __init__(self, log, alert=False):
        self.log, self.alert = log, alert
        self.active = self.enabled = True

    def __setattr__(self, name, value):
        if name == "alert" and value and "log" in self.__dict__:
            self.log.append(("alert",))
        object.__setattr__(self, name, value)

    def _child(self, *a, **k):
        return FakeLayout(self.log, self.alert)

    row = column = box = split = _child

    def label(self, text="", **k):
        self.log.append(("label", text, self.alert))

    def prop(self, data, name, **k):
        self.log.append(("prop", name, getattr(data, name), self.alert))

    def prop_search(self, data, name, *a, **k):
        self.log.append(("search", getattr(data, name), self.alert))

    def operator(self, idname, **k):
        self.log.append(("op", idname, k.get("text")))
        return type("Props", (), {})()


def _draw(panel, context=None):
    log = []
    panel.draw(type("Self", (), {"layout": FakeLayout(log)})(), context or bpy.context)
    return log


def test_rig_panel_draws_table_with_missing_keys_red(scene):
    from expressive_speech.panels.rig import SPEECH_PT_rig
    from expressive_speech.panels.speak import SPEECH_PT_speak

    rig = load_rig("oculus")
    obj = make_mesh("Drawn", [k for k in rig.wanted() if k != "viseme_FF"])
    assert SPEECH_PT_rig.poll(bpy.context)
    log = _draw(SPEECH_PT_rig)
    assert ("op", "speech.rig_table_setup", None) in log  # no table yet: set one up
    assert bpy.ops.speech.rig_table_setup(preset="oculus") == {"FINISHED"}
    log = _draw(SPEECH_PT_rig)
    searches = [e for e in log if e[0] == "search"]
    assert ("search", "viseme_FF", True) in searches  # the missing key, red
    assert ("search", "viseme_aa", False) in searches
    assert any(e[0] == "label" and "Missing: viseme_FF" in e[1] for e in log)
    assert any(e[1].startswith("Mapping table: ") for e in _draw(SPEECH_PT_speak) if e[0] == "label")
    obj.expressive_speech_rig.entries.clear()
    entry = obj.expressive_speech_rig.entries.add()
    entry.shape, entry.key = "aah", "viseme_aa"
    log = _draw(SPEECH_PT_rig)
    assert ("label", "no shape key", True) in log  # every other shape: marked red


def test_speak_panel_offers_table_for_loose_names(scene):
    from expressive_speech.panels.speak import SPEECH_PT_speak

    make_mesh("Loose", [f"Phoneme_{k}" for k in load_rig("facegen").keys])
    ops = [e for e in _draw(SPEECH_PT_speak) if e[0] == "op" and e[1] == "speech.rig_table_setup"]
    assert ops and "facegen" in ops[0][2]


# --- voices -------------------------------------------------------------------------------------------


def test_voice_search_lists_languages_and_voice_reaches_the_phones(scene):
    from expressive_speech.props import scene_settings

    items = scene_settings._voice_search(None, bpy.context, "fr")
    assert any(value.startswith("fr") and "French" in label for value, label in items)
    obj = make_mesh("Polyglot", load_rig("facegen").wanted())
    scene.expressive_speech.voice = "fr"
    result = speak(obj, text="Tu es là.")
    assert "yy" in [p.phone for p in result.performance.utterance.phones]  # French "u", not English
    assert result.performance.utterance.voice.startswith("fr")
