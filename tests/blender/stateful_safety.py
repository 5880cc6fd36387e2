"""The data-safety state machine (hypothesis stateful): random sequences of what an animator does to faces that
carry their own work, checking after every step that the work is unchanged and each face plays its own lines.

Shared by tests/blender/test_data_safety_stateful.py (CI) and tests/bench/soak_data_safety.py (longer runs).
"""

from __future__ import annotations

import os
import tempfile
import wave

import bpy
import numpy as np
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, precondition, rule

from expressive_speech import core
from expressive_speech.operators import blender_api as api
from expressive_speech.operators import lines, rest, speaking
from faces import fcurve_keys

TEXTS = ("Hello there", "Bob", "<happy>soon now", "<sad>oh well")
STARTS = (20, 70, 120)
PROBES = (1, 4, 60, 110, 160, 175)   # frames near no line: the face must look as the user left it there
TOL = 2e-3
MAX_FACES = 3


def _tiny_face(name: str) -> bpy.types.Object:
    """A 4-vertex face with the FaceGen rig's shape keys: fast to evaluate, copy and save."""
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)], [], [(0, 1, 2, 3)])
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    obj.shape_key_add(name="Basis", from_mix=False)
    for i, shape in enumerate(core.load_rig(core.DEFAULT_RIG).keys):
        kb = api.add_shape_key(obj, shape)
        kb.data[i % 4].co.z = 1.0
    return obj


def _wav(path: str) -> str:
    with wave.open(path, "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(16000)
        w.writeframes(b"\0\0" * 16000)
    return path


def user_work(folder: str) -> bpy.types.Object:
    """A face with the animator's own work: NLA strips of their actions, a spare action, slider values,
    an animated prop, a sound strip and a color strip of theirs, markers."""
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, 150
    face = _tiny_face("Face")
    key = face.data.shape_keys
    names = [kb.name for kb in key.key_blocks[1:]]
    anim = key.animation_data_create()
    for track_name, shape, keys in (("Hand", names[0], ((1, 0.0), (30, 0.6))),
                                    ("Blink", names[5], ((40, 0.0), (45, 1.0), (50, 0.0)))):
        action = bpy.data.actions.new(f"User {track_name}")
        kb = key.key_blocks[shape]
        anim.action = action
        for frame, value in keys:
            kb.value = value
            kb.keyframe_insert("value", frame=frame)
        anim.action = None
        track = anim.nla_tracks.new()
        track.name = track_name
        track.strips.new(action.name, 1, action)
    spare = bpy.data.actions.new("User Spare")
    spare.use_fake_user = True
    for i, shape in enumerate(names[8:12]):  # the user's own un-keyed slider values
        key.key_blocks[shape].value = 0.1 + 0.1 * i
    prop = bpy.data.objects.new("Prop", bpy.data.meshes.new("Prop"))
    scene.collection.objects.link(prop)
    for frame, x in ((1, 0.0), (20, 2.0)):
        prop.location.x = x
        prop.keyframe_insert("location", frame=frame)
    strips = api._strips(scene, create=True)
    strips.new_sound("User Voice", _wav(os.path.join(folder, "user_voice.wav")), 3, 30)
    try:
        color = strips.new_effect("User Color", "COLOR", 4, frame_start=1, frame_end=40)
    except TypeError:  # 5.x: a length
        color = strips.new_effect("User Color", "COLOR", 4, frame_start=1, length=39)
    color.color = (0.2, 0.3, 0.4)
    for name, frame in (("intro", 5), ("cut", 100)):
        scene.timeline_markers.new(name, frame=frame)
    scene.expressive_speech.add_markers = True
    bpy.context.view_layer.objects.active = face
    return face


def _ours(a) -> bool:
    return bool(a.get(api.OWNER_PROP))


def _keys(action) -> list:
    return sorted(fcurve_keys(action, 5).items())


def _anim(idb):
    ad = idb.animation_data
    if ad is None:
        return None
    active = ad.action.name if ad.action is not None and not _ours(ad.action) else None
    return (active, [(t.name, t.mute, [(s.name, s.action.name, s.frame_start, s.frame_end, s.blend_type, s.mute,
                                        s.extrapolation) for s in t.strips])
                     for t in ad.nla_tracks if t.name not in (lines.TRACK_NAME, rest.HOLD_TRACK)])


def user_state(face_names) -> dict:
    """Every datum of the user's, value by value (what this add-on made is left out)."""
    scene = bpy.context.scene
    sounds = {a.get(lines.PROP_SOUND) for a in bpy.data.actions if a.get(lines.PROP_SOUND)}
    anim = {}
    for name in face_names:  # every face (a copy too) carries the user's tracks, as the original did
        anim[name] = _anim(bpy.data.objects[name].data.shape_keys)
    anim["Prop"] = _anim(bpy.data.objects["Prop"])
    strips = api._strips(scene)
    return {
        "actions": {a.name: (a.use_fake_user, _keys(a)) for a in bpy.data.actions if not _ours(a)},
        "anim": anim,
        "sequencer": sorted((s.name, s.channel, api.strip_frame_range(s),
                             getattr(getattr(s, "sound", None), "filepath", None))
                            for s in (strips or ()) if s.name not in sounds),
        "markers": sorted((m.name, m.frame) for m in scene.timeline_markers
                          if not m.name.startswith(lines.MARKER_PREFIX)),
        "range": (scene.frame_start, scene[rest.PROP_END][0] if scene.get(rest.PROP_END) else scene.frame_end),
        "user_wav": os.path.isfile(os.path.join(os.path.dirname(bpy.data.filepath) or ".", "user_voice.wav")),
    }


def evaluated(obj, frames) -> np.ndarray:
    key = obj.data.shape_keys
    out = []
    for f in frames:
        bpy.context.scene.frame_set(int(f))
        out.append([kb.value for kb in key.evaluated_get(bpy.context.evaluated_depsgraph_get()).key_blocks])
    return np.array(out)


def played_lines(obj) -> dict:
    """{start: text} of the lines the face plays: its unmuted line strips, or, baked, its muted ones."""
    key = obj.data.shape_keys
    ad = key.animation_data
    if ad is None:
        return {}
    baked = ad.action is not None and ad.action.get("speech_baked")
    out = {}
    for t in ad.nla_tracks:
        for s in t.strips:
            a = s.action
            if a is not None and _ours(a) and lines.PROP_START in a and (s.mute == bool(baked)) and not t.mute:
                assert int(a[lines.PROP_START]) not in out, f"{obj.name}: two lines at {a[lines.PROP_START]}"
                out[int(a[lines.PROP_START])] = a[lines.PROP_TEXT]
    return out


class DataSafety(RuleBasedStateMachine):
    """Faces (name → {start: text}) and the lines the user edited by hand (action name → keys)."""

    def __init__(self):
        super().__init__()
        bpy.ops.wm.read_factory_settings(use_empty=True)
        self.dir = tempfile.mkdtemp(prefix="es-safety-")
        bpy.ops.wm.save_as_mainfile(filepath=os.path.join(self.dir, "face.blend"))
        face = user_work(self.dir)
        self.faces = {face.name: {}}
        self.edited: dict[tuple[str, int], list] = {}
        self.own_sound: set[tuple[str, int]] = set()
        self.baseline = evaluated(face, PROBES)
        self.user = user_state(self.faces)
        self.user["anim"]["Face"] = self.user["anim"].pop(face.name)
        self.renames = 0

    # --- steps -----------------------------------------------------------------------------------------

    def _face(self, data):
        return data.draw(st.sampled_from(sorted(self.faces)))

    def _activate(self, name):
        obj = bpy.data.objects[name]
        for o in bpy.context.view_layer.objects:
            o.select_set(False)
        obj.select_set(True)
        bpy.context.view_layer.objects.active = obj
        return obj

    @rule(data=st.data(), text=st.sampled_from(TEXTS), start=st.sampled_from(STARTS))
    def speak(self, data, text, start):
        name = self._face(data)
        self._activate(name)
        assert bpy.ops.speech.speak(text=text, start_frame=start) == {"FINISHED"}
        self.faces[name][start] = core.parse(text).text
        self.edited.pop((name, start), None)
        self.own_sound.add((name, start))

    @precondition(lambda self: len(self.faces) < MAX_FACES)
    @rule(data=st.data(), how=st.sampled_from(["shift_d", "copy"]))
    def duplicate(self, data, how):
        name = self._face(data)
        obj = self._activate(name)
        if how == "shift_d":
            assert bpy.ops.object.duplicate() == {"FINISHED"}
            copy = bpy.context.active_object
        else:
            copy = obj.copy()
            copy.data = obj.data.copy()
            bpy.context.scene.collection.objects.link(copy)
        self.faces[copy.name] = dict(self.faces[name])
        for (n, s), keys in list(self.edited.items()):
            if n == name:
                self.edited[(copy.name, s)] = keys

    @precondition(lambda self: len(self.faces) < MAX_FACES and any(self.faces.values()))
    @rule(data=st.data())
    def compare_ab(self, data):
        name = data.draw(st.sampled_from(sorted(n for n, v in self.faces.items() if v)))
        self._activate(name)
        twin = speaking.fit(f"{name} (no coarticulation)")
        if twin in self.faces:
            del self.faces[twin]
        assert bpy.ops.speech.compare_ab() == {"FINISHED"}
        self.faces[twin] = dict(self.faces[name])
        for key in [k for k in self.edited if k[0] == twin]:
            del self.edited[key]
        self.own_sound = {k for k in self.own_sound if k[0] != twin}

    @rule(value=st.sampled_from([0.6, 0.8, 1.0]))
    def live_rule_edit(self, value):
        bpy.context.scene.expressive_speech.strength = value

    @precondition(lambda self: any(self.faces.values()))
    @rule(data=st.data(), y=st.floats(0.05, 0.95))
    def hand_edit(self, data, y):
        name = data.draw(st.sampled_from(sorted(n for n, v in self.faces.items() if v)))
        obj = bpy.data.objects[name]
        speaking.claim(obj)  # what the animator edits is the face's own line (a copy's: its private copy)
        start = data.draw(st.sampled_from(sorted(self.faces[name])))
        action = next(a for a in speaking.our_actions(obj) if int(a[lines.PROP_START]) == start)
        fc = next(iter(api._all_fcurve_collections(action)))[0]
        fc.keyframe_points[len(fc.keyframe_points) // 2].co.y = y
        fc.update()
        self.edited[(name, start)] = _keys(action)

    @precondition(lambda self: any(self.faces.values()))
    @rule(data=st.data())
    def bake(self, data):
        name = data.draw(st.sampled_from(sorted(n for n, v in self.faces.items() if v)))
        self._activate(name)
        assert bpy.ops.speech.bake() == {"FINISHED"}

    @rule(data=st.data())
    def clear(self, data):
        name = self._face(data)
        self._activate(name)
        assert bpy.ops.speech.clear() == {"FINISHED"}
        self.faces[name] = {}
        self.edited = {k: v for k, v in self.edited.items() if k[0] != name}
        self.own_sound = {k for k in self.own_sound if k[0] != name}

    @rule()
    def save_and_reload(self):
        path = bpy.data.filepath
        bpy.ops.wm.save_as_mainfile(filepath=path)
        bpy.ops.wm.open_mainfile(filepath=path)

    @rule(data=st.data())
    def rename(self, data):
        name = self._face(data)
        self.renames += 1
        new = f"Face R{self.renames}"
        bpy.data.objects[name].name = new
        self.faces[new] = self.faces.pop(name)
        self.edited = {((new if n == name else n), s): v for (n, s), v in self.edited.items()}
        self.own_sound = {((new if n == name else n), s) for n, s in self.own_sound}

    # --- what always holds ------------------------------------------------------------------------------

    @invariant()
    def users_work_is_unchanged(self):
        now = user_state(self.faces)
        for part in ("actions", "sequencer", "markers", "range", "user_wav"):
            assert now[part] == self.user[part], part
        for name in self.faces:
            assert now["anim"][name] == self.user["anim"]["Face"], name
        assert now["anim"]["Prop"] == self.user["anim"]["Prop"]

    @invariant()
    def each_face_plays_its_own_lines(self):
        sounds = 0
        for name, model in self.faces.items():
            obj = bpy.data.objects[name]
            assert played_lines(obj) == model, name
            ours = {int(a[lines.PROP_START]): a for a in speaking.our_actions(obj)} if model else {}
            for (n, start), keys in self.edited.items():
                if n == name and start in ours:
                    assert _keys(ours[start]) == keys, (name, start)
            sounds += sum(1 for s in model if (name, s) in self.own_sound)
        strips = api._strips(bpy.context.scene)
        ours = [s for s in strips if s.name != "User Voice" and s.name != "User Color"]
        assert len(ours) == sounds

    @invariant()
    def outside_lines_the_face_is_the_users(self):
        for name, model in self.faces.items():
            obj = bpy.data.objects[name]
            ad = obj.data.shape_keys.animation_data
            spans = [(s.frame_start - 1, s.frame_end + 1) for t in ad.nla_tracks for s in t.strips
                     if s.action is not None and lines.PROP_START in s.action] if ad else []
            frames = [f for f in PROBES if not any(a <= f <= b for a, b in spans)]
            got = evaluated(obj, frames)
            want = self.baseline[[PROBES.index(f) for f in frames]]
            np.testing.assert_allclose(got, want, atol=TOL, err_msg=name)

    @invariant()
    def lines_show(self):
        for name, model in self.faces.items():
            obj = bpy.data.objects[name]
            for start in model:
                got = evaluated(obj, [start + 3, start + 8, start + 13])
                base = evaluated(obj, [1])
                assert np.abs(got - base).max() > 0.05, (name, start)

    def teardown(self):
        bpy.ops.wm.read_factory_settings(use_empty=True)
        import shutil

        shutil.rmtree(self.dir, ignore_errors=True)
