"""Issue 6 in Blender: the Speak panel's sources (recording file or sound strip, timing file, system voice) through
bpy.ops and the headless command, on the demo head (bpy 4.5 and 5.2).

The "recordings" are eSpeak renditions in a voice other than the aligner's reference (en-us+f3), with silence
around them, saved as FLAC and as 44.1 kHz stereo WAV: their word times are known, so the aligned keys can be
checked against the truth.
"""

import hashlib
import os
import subprocess
import sys
import textwrap
from types import SimpleNamespace

import pytest

bpy = pytest.importorskip("bpy")

import numpy as np  # noqa: E402
import soundfile  # noqa: E402

import expressive_speech  # noqa: E402
from expressive_speech import core  # noqa: E402
from expressive_speech.core.align import CONFIDENCE_THRESHOLD, resample  # noqa: E402
from expressive_speech.core.utterance import WordTiming  # noqa: E402
from expressive_speech.operators import blender_api as api  # noqa: E402
from expressive_speech.operators import cli, sources, speaking  # noqa: E402
from expressive_speech.panels import speak as speak_panels  # noqa: E402
from expressive_speech.panels import sources as source_panel  # noqa: E402

TEXT = "<happy>Hello there, my old friend. <sad>I have missed you every day."
LEAD, TAIL = 0.4, 0.5  # s of silence around the speech


# --- material ----------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def material(tmp_path_factory):
    folder = tmp_path_factory.mktemp("takes")
    # the neutral voice: with emotional prosody eSpeak reports "I" of "<sad>I have" inside "have" (its SSML
    # word events), so the reference timings themselves would be off by a word
    script, utt = core.speak(TEXT, core.Settings(voice="en-us+f3", rate=160, prosody=False))
    sr = utt.sample_rate
    x = np.concatenate([np.zeros(int(LEAD * sr), np.float32), utt.samples, np.zeros(int(TAIL * sr), np.float32)])
    flac = folder / "take3.flac"
    soundfile.write(str(flac), x, sr)
    y = resample(x, sr, 44100)
    wav = folder / "take3 stereo.wav"
    soundfile.write(str(wav), np.stack([0.9 * y, 0.7 * y], axis=1), 44100, subtype="PCM_16")
    silence = folder / "silence.wav"
    soundfile.write(str(silence), np.zeros(2 * sr, np.float32), sr)
    truth = [LEAD + w.start for w in utt.words]
    words = [w.text for w in script.words]
    return SimpleNamespace(flac=str(flac), wav=str(wav), silence=str(silence), truth=truth, words=words,
                           utt=utt, folder=folder, duration=x.size / sr,
                           textgrid=str(_write_textgrid(folder / "take3.TextGrid", utt, LEAD, x.size / sr)))


def _write_textgrid(path, utt, shift, duration):
    """An MFA-style long TextGrid (words + phones tiers, ARPAbet with stress digits) of the known timings."""
    def tier(name, items):
        out = ["    item [%d]:" % tier.n, '        class = "IntervalTier"', f'        name = "{name}"',
               "        xmin = 0", f"        xmax = {duration:.6f}", f"        intervals: size = {len(items)}"]
        for i, (a, b, label) in enumerate(items, 1):
            out += [f"        intervals [{i}]:", f"            xmin = {a:.6f}", f"            xmax = {b:.6f}",
                    f'            text = "{label}"']
        tier.n += 1
        return out

    tier.n = 1

    def filled(items):
        out, cursor = [], 0.0
        for a, b, label in items:
            if a > cursor + 1e-6:
                out.append((cursor, a, ""))
            out.append((a, b, label))
            cursor = b
        if duration > cursor + 1e-6:
            out.append((cursor, duration, ""))
        return out

    words = filled([(w.start + shift, w.end + shift, w.text.strip(",.")) for w in utt.words if w.end > w.start])
    stress = {"primary": "1", "secondary": "2"}
    phones = filled([(p.start + shift, p.end + shift, p.phone.upper() + (stress.get(p.stress, "0") if p.stress else ""))
                     for p in utt.phones if p.phone != "sil"])
    lines = ['File type = "ooTextFile"', 'Object class = "TextGrid"', "", "xmin = 0", f"xmax = {duration:.6f}",
             "tiers? <exists>", "size = 2", "item []:", *tier("words", words), *tier("phones", phones)]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _sha(path):
    with open(path, "rb") as fh:
        return hashlib.sha1(fh.read()).hexdigest()


# --- the scene ---------------------------------------------------------------------------------------


def _sound_strips():
    return sources.sound_strips(bpy.context.scene)


def _keys(obj):
    actions = speaking.our_actions(obj)
    return sum(len(fc.keyframe_points) for a in actions for coll in api._all_fcurve_collections(a) for fc in coll)


def _onset_errors(props, truth, start):
    fps = bpy.context.scene.render.fps / bpy.context.scene.render.fps_base
    frames = [w.frame for w in props.last_words]
    assert len(frames) == len(truth)
    return np.abs((np.array(frames) - start) / fps - np.array(truth))


def _state():
    scene = bpy.context.scene
    return {
        "actions": sorted((a.name, len(a.keys())) for a in bpy.data.actions),
        "strips": sorted((s.name, s.channel, api.strip_frame_range(s)) for s in _sound_strips()),
        "sounds": sorted(s.name for s in bpy.data.sounds),
        "nla": sorted((t.name, len(t.strips)) for k in bpy.data.shape_keys if k.animation_data
                      for t in k.animation_data.nla_tracks),
        "frames": (scene.frame_start, scene.frame_end),
        "last_line": scene.expressive_speech.last_line,
    }


def _generated_wavs():
    folder = speaking.temp_audio_dir()
    return {f for f in os.listdir(folder) if f.endswith(".wav")} if os.path.isdir(folder) else set()


# --- recordings --------------------------------------------------------------------------------------


@pytest.mark.parametrize("which", ["flac", "wav"])
def test_recording_file_is_aligned_and_played_as_it_is(head, material, which, capfd):
    path = getattr(material, which)
    sha = _sha(path)
    wavs = _generated_wavs()
    props = bpy.context.scene.expressive_speech
    props.source, props.audio_file, props.text = "RECORDING", path, TEXT
    bpy.context.scene.frame_current = 10
    assert bpy.ops.speech.speak() == {"FINISHED"}
    assert _keys(head) > 50
    (strip,) = _sound_strips()
    assert os.path.samefile(bpy.path.abspath(strip.sound.filepath), path)  # the user's own file …
    assert strip.sound.packed_file is None                                   # … not packed, not converted
    assert _generated_wavs() == wavs
    assert api.strip_frame_range(strip)[0] == 10
    err = _onset_errors(props, material.truth, 10)
    assert np.median(err) < 0.04 and err.max() < 0.12, err
    assert [w.name for w in props.last_words] == material.words
    assert all(0.0 <= w.confidence <= 1.0 for w in props.last_words)
    assert all(w.low_confidence == (w.confidence < CONFIDENCE_THRESHOLD) for w in props.last_words)
    reports = capfd.readouterr().out
    if any(w.low_confidence for w in props.last_words):
        assert "low confidence" in reports
    # re-speak replaces the line, Clear removes our strip: the file stays, byte for byte
    assert bpy.ops.speech.speak() == {"FINISHED"}
    assert len(_sound_strips()) == 1
    assert bpy.ops.speech.clear() == {"FINISHED"}
    assert _sound_strips() == [] and _keys(head) == 0
    assert _sha(path) == sha


def test_mp3_like_formats_are_not_converted_but_unknown_ones_are(head, material, tmp_path):
    props = bpy.context.scene.expressive_speech
    props.source, props.text = "RECORDING", TEXT
    props.audio_file = material.flac
    src = sources.resolve(props)
    assert src.sound_path == material.flac and src.values["audio"] == os.path.normpath(material.flac)
    mp3 = tmp_path / "take.mp3"
    mp3.write_bytes(b"not read here")
    props.audio_file = str(mp3)
    assert sources.resolve(props).sound_path == str(mp3)  # Blender plays MP3 itself
    au = tmp_path / "take.au"  # soundfile reads Sun .au; the strip then gets a WAV conversion
    soundfile.write(str(au), soundfile.read(material.flac)[0], 22050, format="AU")
    sha = _sha(au)
    props.audio_file = str(au)
    assert sources.resolve(props).sound_path == ""
    assert bpy.ops.speech.speak() == {"FINISHED"}
    (strip,) = _sound_strips()
    assert bpy.path.abspath(strip.sound.filepath).endswith(".wav") or strip.sound.packed_file is not None
    assert _sha(au) == sha


def test_blend_relative_recording_path(head, material, tmp_path):
    blend = tmp_path / "shot.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    local = tmp_path / "take3.flac"
    local.write_bytes(open(material.flac, "rb").read())
    props = bpy.context.scene.expressive_speech
    props.source, props.audio_file, props.text = "RECORDING", "//take3.flac", TEXT
    assert bpy.ops.speech.speak() == {"FINISHED"}
    (strip,) = _sound_strips()
    assert strip.sound.filepath == "//take3.flac"
    assert not (tmp_path / "speech").exists()  # nothing re-saved under //speech/


@pytest.mark.parametrize("packed", [False, True])
def test_sound_strip_in_the_sequencer_as_the_source(head, material, tmp_path, packed):
    scene = bpy.context.scene
    own = tmp_path / "dialogue.flac"
    own.write_bytes(open(material.flac, "rb").read())
    sha = _sha(own)
    user = api._strips(scene, create=True).new_sound("Take 3", str(own), 3, 40)
    if packed:
        user.sound.pack()
        os.rename(own, tmp_path / "moved.flac")  # only the packed data is left
    props = scene.expressive_speech
    props.source, props.audio_strip, props.text = "RECORDING", "Take 3", TEXT
    scene.frame_current = 1  # ignored: the line starts where the strip's audio starts
    assert bpy.ops.speech.speak() == {"FINISHED"}
    assert [s.name for s in _sound_strips()] == ["Take 3"]  # no second strip
    (action,) = speaking.our_actions(head)
    assert action[speaking.PROP_START] == 40 and not action.get(speaking.PROP_SOUND)
    err = _onset_errors(props, material.truth, 40)
    assert np.median(err) < 0.04 and err.max() < 0.12, err
    assert bpy.ops.speech.clear() == {"FINISHED"}
    assert [s.name for s in _sound_strips()] == ["Take 3"]  # Clear leaves the user's strip alone
    if not packed:
        assert _sha(own) == sha
    else:
        assert user.sound.packed_file is not None


def test_an_explicit_start_frame_beats_the_strip(head, material):
    scene = bpy.context.scene
    api._strips(scene, create=True).new_sound("Take 3", material.flac, 3, 40)
    props = scene.expressive_speech
    props.source, props.audio_strip, props.text = "RECORDING", "Take 3", TEXT
    assert bpy.ops.speech.speak(start_frame=100) == {"FINISHED"}
    (action,) = speaking.our_actions(head)
    assert action[speaking.PROP_START] == 100


# --- timing files ------------------------------------------------------------------------------------


def test_textgrid_gives_keys_and_no_sound_strip(head, material):
    props = bpy.context.scene.expressive_speech
    props.source, props.timings_file, props.text = "TIMINGS", material.textgrid, ""
    assert bpy.ops.speech.speak() == {"FINISHED"}
    assert _keys(head) > 50
    assert _sound_strips() == []
    assert [w.name for w in props.last_words] == [w.strip(",.") for w in material.words]  # the file's words
    err = _onset_errors(props, material.truth, 1)
    assert err.max() < 1e-3
    assert all(w.confidence == -1.0 and not w.low_confidence for w in props.last_words)


def test_textgrid_with_its_audio_and_a_tagged_text(head, material):
    props = bpy.context.scene.expressive_speech
    props.source, props.timings_file, props.timings_audio, props.text = (
        "TIMINGS", material.textgrid, material.wav, TEXT)
    sha = _sha(material.wav)
    assert bpy.ops.speech.speak() == {"FINISHED"}
    (strip,) = _sound_strips()
    assert os.path.samefile(bpy.path.abspath(strip.sound.filepath), material.wav)
    assert [(w.name, w.emotion) for w in props.last_words][0] == ("Hello", "happy")
    assert _sha(material.wav) == sha


# --- bad input: one clear error, nothing written -----------------------------------------------------


def _fails(expect):
    before = _state()
    with pytest.raises(RuntimeError) as err:
        bpy.ops.speech.speak()
    message = str(err.value).strip()
    assert expect in message, message
    assert "Traceback" not in message and message.count("\n") == 0
    assert _state() == before
    return message


def test_bad_sources_change_nothing(head, material, tmp_path):
    props = bpy.context.scene.expressive_speech
    props.text = TEXT
    assert bpy.ops.speech.speak(text="Hello there") == {"FINISHED"}  # an existing line must stay as it is
    props.source = "RECORDING"
    props.audio_file = ""
    _fails("choose its audio file")
    props.audio_file = str(tmp_path / "missing take.wav")
    _fails("does not exist")
    props.audio_file = material.silence
    _fails("silence only")
    props.audio_file = str(tmp_path)
    _fails("is a folder")
    broken = tmp_path / "broken.wav"
    broken.write_bytes(b"RIFF\x00\x00\x00\x00WAVEjunk")
    props.audio_file = str(broken)
    _fails("cannot read audio file")
    props.audio_file, props.audio_strip = material.flac, "No Such Strip"
    _fails("no sound strip named 'No Such Strip'")
    props.source = "TIMINGS"
    props.timings_file = ""
    _fails("choose a .TextGrid")
    bad = tmp_path / "bad.TextGrid"
    lines = open(material.textgrid, encoding="utf-8").read().splitlines()
    lines[9] = "        xmin = abc"  # line 10
    bad.write_text("\n".join(lines) + "\n", encoding="utf-8")
    props.timings_file = str(bad)
    message = _fails("line 10")
    assert "bad.TextGrid" in message
    props.timings_file = str(tmp_path / "none.TextGrid")
    _fails("does not exist")


# --- low confidence ----------------------------------------------------------------------------------


def _fake_performance(confidences):
    words = tuple(WordTiming(i, f"w{i}", i * 0.5, i * 0.5 + 0.4, c) for i, c in enumerate(confidences))
    return SimpleNamespace(utterance=SimpleNamespace(words=words), warnings=())


def test_low_confidence_words_are_marked_and_reported(addon):
    props = addon.expressive_speech
    t = CONFIDENCE_THRESHOLD
    perf = _fake_performance([0.9, 0.1, None, t - 0.01, t])
    for i in range(5):
        props.last_words.add().name = f"w{i}"
    sources.remember_confidence(props, perf)
    assert [w.low_confidence for w in props.last_words] == [False, True, False, True, False]
    assert props.last_words[2].confidence == -1.0
    report = sources.confidence_report(perf)
    assert report.startswith("2 word(s) aligned with low confidence") and "'w1' (0.10)" in report
    perf.warnings = ("2 word(s) aligned with low confidence: …",)
    assert sources.confidence_report(perf) is None  # the core's warning already names them
    layout = _Layout()
    speak_panels.SPEECH_PT_last_line.draw(SimpleNamespace(layout=layout), bpy.context)
    assert any("2 words aligned with low confidence" in t for t in layout.labels)
    assert ("w1 (0.10)", "ERROR") in layout.icons and ("w0", "NONE") in layout.icons


# --- the panel ---------------------------------------------------------------------------------------


class _Layout:
    """Records what a panel draws."""

    def __init__(self, root=None):
        self.root = root or self
        if root is None:
            self.labels, self.icons, self.props, self.enums = [], [], [], []
        self.alert = self.active = self.enabled = False
        self.use_property_split = False
        self.scale_y = 1.0

    def label(self, text="", icon="NONE"):
        self.root.labels.append(text)
        self.root.icons.append((text, icon))

    def prop(self, data, name, **kw):
        self.root.props.append(name)

    def prop_enum(self, data, name, value, **kw):
        self.root.enums.append((name, value, kw.get("text")))

    def _child(self, *a, **kw):
        return _Layout(self.root)

    row = column = box = split = _child

    def operator(self, *a, **kw):
        return SimpleNamespace()

    def template_ID(self, *a, **kw):
        pass


def test_panel_source_fields(addon, monkeypatch):
    props = addon.expressive_speech
    for kind, wanted in (("ESPEAK", []), ("RECORDING", ["audio_file", "audio_strip"]),
                         ("TIMINGS", ["timings_file", "timings_audio"])):
        props.source = kind
        layout = _Layout()
        source_panel.draw_source(layout, props)
        assert layout.props == ["source", *wanted]
    monkeypatch.setitem(sources._system, "state", (True, "2 system voices", [("a", "A"), ("b", "B")]))
    props.source = "SYSTEM"
    layout = _Layout()
    source_panel.draw_source(layout, props)
    assert layout.props == ["source", "system_voice"]
    assert sources.system_voice_search("b") == [("b", "B")]


def test_panel_offers_the_bundled_voice_when_pyttsx3_is_unavailable(addon, monkeypatch):
    monkeypatch.setitem(sources._system, "state",
                        (False, "system voices need pyttsx3, which is not available", []))
    props = addon.expressive_speech
    props.source = "SYSTEM"
    layout = _Layout()
    source_panel.draw_source(layout, props)
    assert "System voices are not available on this system" in layout.labels
    assert any("pyttsx3" in t for t in layout.labels)
    assert ("source", "ESPEAK", "Use the Bundled Voice") in layout.enums
    assert "system_voice" not in layout.props
    assert sources.system_voice_search("") == []


def test_system_voices_are_not_listed_at_register():
    script = textwrap.dedent("""
        import sys
        import bpy
        import expressive_speech
        from expressive_speech.operators import sources
        expressive_speech.register()
        print("LISTED", bool(sources._system), "pyttsx3" in sys.modules)
        expressive_speech.unregister()
    """)
    parent = os.environ["EXPRESSIVE_SPEECH_TEST_PARENT"]  # tests/conftest.py
    done = subprocess.run([sys.executable, "-c", script], env=dict(os.environ, PYTHONPATH=parent),
                          capture_output=True, text=True, timeout=120)
    assert "LISTED False False" in done.stdout, done.stderr[-2000:]


def test_system_voice_speaks_when_available(head):
    ok, message, voices = sources.system_voices()
    if not ok:
        pytest.skip(f"no system voices here: {message}")
    props = bpy.context.scene.expressive_speech
    props.source, props.text = "SYSTEM", "Hello there, my friend."
    props.system_voice = next((vid for vid, label in voices if "en" in vid.lower()), voices[0][0])
    assert core.Settings.make(**{k: v for k, v in sources.core_values(props).items()}).source == "system"
    assert bpy.ops.speech.speak() == {"FINISHED"}
    assert _keys(head) > 10
    (strip,) = _sound_strips()  # the system voice's audio is ours: saved like the bundled voice's
    assert strip.sound is not None


# --- headless ----------------------------------------------------------------------------------------


def _run(capsys, *argv):
    rc = cli.run(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_cli_audio(addon, material, capsys, tmp_path):
    sha = _sha(material.wav)
    out_blend = tmp_path / "out.blend"
    rc, out, err = _run(capsys, "--demo-head", "--audio", material.wav, "--text", TEXT, "--start", "5",
                        "--output", str(out_blend))
    assert rc == 0, err
    obj = speaking.find_target(bpy.context)
    assert _keys(obj) > 50
    (strip,) = _sound_strips()
    assert os.path.samefile(bpy.path.abspath(strip.sound.filepath), material.wav)
    assert not (tmp_path / "speech").exists()
    err = _onset_errors(bpy.context.scene.expressive_speech, material.truth, 5)
    assert np.median(err) < 0.04 and err.max() < 0.12, err
    assert _sha(material.wav) == sha


def test_cli_timings(addon, material, capsys):
    rc, out, err = _run(capsys, "--demo-head", "--timings", material.textgrid)
    assert rc == 0, err
    obj = speaking.find_target(bpy.context)
    assert _keys(obj) > 50 and _sound_strips() == []
    assert [w.name for w in bpy.context.scene.expressive_speech.last_words][:2] == ["Hello", "there"]
    rc, out, err = _run(capsys, "--timings", material.textgrid, "--audio", material.flac, "--start", "200",
                        "--text", TEXT)
    assert rc == 0, err
    (strip,) = _sound_strips()
    assert os.path.samefile(bpy.path.abspath(strip.sound.filepath), material.flac)


@pytest.mark.parametrize("argv,expect", [
    (["--audio", "{missing}", "--text", "Hi"], "does not exist"),
    (["--audio", "{silence}", "--text", "Hello there"], "silence only"),
    (["--audio", "{flac}"], "--audio needs the transcript"),
    (["--timings", "{missing_tg}"], "does not exist"),
    (["--timings", "{bad_tg}"], "line 4"),
])
def test_cli_bad_sources(addon, material, capsys, tmp_path, argv, expect):
    bad = tmp_path / "bad.TextGrid"
    bad.write_text('File type = "ooTextFile"\nObject class = "TextGrid"\n\nxmin = zero\n', encoding="utf-8")
    names = {"missing": str(tmp_path / "gone.wav"), "silence": material.silence, "flac": material.flac,
             "missing_tg": str(tmp_path / "gone.TextGrid"), "bad_tg": str(bad)}
    argv = [a.format(**names) for a in argv]
    rc, out, err = _run(capsys, "--demo-head", *argv)
    assert rc == 1
    assert expect in err and err.count("\n") == 1 and err.startswith("speak: error:"), err
    assert list(bpy.data.objects) == [] and _sound_strips() == []  # not even the demo head was added


def test_cli_system_voice(addon, capsys):
    ok, message, _ = sources.system_voices()
    if not ok:
        pytest.skip(f"no system voices here: {message}")
    rc, out, err = _run(capsys, "--demo-head", "--system-voice", "English (America)", "--text", "Hello there.")
    assert rc == 0, err
    assert _keys(speaking.find_target(bpy.context)) > 10 and len(_sound_strips()) == 1
    rc, out, err = _run(capsys, "--system-voice", "No Such Voice Anywhere", "--text", "Hello there.", "--start", "300")
    assert rc == 1 and "no system voice named" in err and err.count("\n") == 1, err
