"""Shape tracks: sparse eased keys at any fps, animator controls, clamping, per-frame output."""

import numpy as np
import pytest

from expressive_speech.core import RuleBook, Settings, SettingsError, animate, load_rig, perform, speak
from expressive_speech.core.animation import ease_eval
from expressive_speech.core.gesture_rules import GESTURE_CHANNELS
from expressive_speech.core.rig import ABSTRACT_CHANNELS, rig_from_data

LINE = "<happy>Bob saw two big fish, and smiled."


@pytest.fixture(scope="module")
def rules():
    return RuleBook.load()


@pytest.fixture(scope="module")
def cached(rules):
    return speak(LINE, Settings(), rules)


def run(cached, rules, **kw):
    return animate(*cached, Settings.make(**kw), rules)


def test_keys_are_sparse_one_per_viseme_peak(cached, rules):
    perf = run(cached, rules)
    tr = perf.tracks
    frames = int(np.ceil(tr.frame_end))
    segments = sum(len(mp.segments) for mp in perf.coarticulated)
    mouth = {k: v for k, v in tr.channels.items() if k in tr.mouth_channels}
    key_frames = set()
    for name, (f, v) in mouth.items():
        assert len(f) < frames
        key_frames |= set(f.tolist())
    assert len(key_frames) <= segments + 4
    assert "F,V" in tr.channels and "th" not in tr.channels  # fish has f; nothing here uses th
    # a shape that stays at zero has no keys; a held expression has its keys
    assert "Anger" not in tr.channels and "SmileClosed" in tr.channels


def test_values_are_clamped_to_the_unit_range(cached, rules):
    perf = run(cached, rules, strength=2.0, expression_strength=2.0)
    for f, v in perf.tracks.channels.values():
        assert v.min() >= 0.0 and v.max() <= 1.0
    assert max(v.max() for f, v in perf.tracks.channels.values()) == 1.0


@pytest.mark.parametrize("fps", [23.976, 24, 25, 29.97, 30, 60])
def test_any_fps_keys_land_on_frames_near_the_phone_peaks(cached, rules, fps):
    perf = run(cached, rules, fps=fps)
    tr = perf.tracks
    assert tr.fps == fps and tr.frame_end == pytest.approx(perf.utterance.duration * fps)
    f, v = tr.channels["B,M,P"]
    assert np.all(f == np.round(f))
    closures = [p for p in perf.utterance.phones if p.phone in ("b", "m", "p")]
    for p in closures:
        peak = (p.start + p.end) / 2 * fps
        nearest = f[np.argmin(np.abs(f - peak))]
        assert abs(nearest - peak) <= 1.0
        assert tr.evaluate("B,M,P", [nearest])[0] > 0.9


def test_per_frame_output_matches_the_sparse_curves(cached, rules):
    sparse = run(cached, rules, fps=30).tracks
    dense = run(cached, rules, fps=30, per_frame=True).tracks
    assert dense.channels.keys() == sparse.channels.keys()
    for name, (f, v) in dense.channels.items():
        np.testing.assert_array_equal(f, np.arange(len(f)))
        np.testing.assert_allclose(v, sparse.evaluate(name, f), atol=1e-5)
    assert dense.key_count() > 3 * sparse.key_count()


def test_ease_in_and_out_between_keys():
    t = np.array([0.0, 10.0])
    v = np.array([[0.0], [1.0]])
    x = np.linspace(0, 10, 101)
    y = ease_eval(t, v, x)[:, 0]
    assert np.all(np.diff(y) >= 0)
    assert y[1] - y[0] < 0.005 and y[-1] - y[-2] < 0.005      # slow out of and into each key
    assert y[50] == pytest.approx(0.5) and y[51] - y[50] > 0.015  # fastest in the middle


def test_minimum_hold_merges_short_phones_but_keeps_lip_closures(rules):
    cached = speak("a bib a bob a bub", Settings(rate=400), rules)
    loose = animate(*cached, Settings.make(rate=400, min_hold=0.0, fps=60), rules).tracks
    held = animate(*cached, Settings.make(rate=400, min_hold=0.07, fps=60), rules).tracks
    assert held.key_count() < loose.key_count()
    f = np.unique(np.concatenate([held.channels[k][0] for k in held.mouth_channels if k in held.channels]))
    inner = np.diff(f[1:-1])
    assert inner.min() >= 0.07 * 60 - 1
    # the vowels between fast "b"s merge away; every closure still shuts the lips fully
    for p in (p for p in cached[1].phones if p.phone == "b"):
        around = np.arange(np.floor(p.start * 60) - 3, np.ceil(p.end * 60) + 4)
        assert held.evaluate("B,M,P", around).max() > 0.99


def test_anticipation_moves_the_mouth_ahead_of_the_audio(cached, rules):
    on = run(cached, rules, fps=100, anticipation=0.05).tracks
    off = run(cached, rules, fps=100).tracks
    f_on = on.channels["F,V"][0][np.argmax(on.channels["F,V"][1])]
    f_off = off.channels["F,V"][0][np.argmax(off.channels["F,V"][1])]
    assert f_off - f_on == pytest.approx(5, abs=1)
    # the emotion itself is not shifted (only constraints riding on the mouth are)
    end = round(off.frame_end)
    np.testing.assert_allclose(on.evaluate("SmileClosed", [0, end]), off.evaluate("SmileClosed", [0, end]), atol=1e-6)


def test_articulation_strength_scales_the_mouth(cached, rules):
    full = run(cached, rules).tracks
    half = run(cached, rules, strength=0.5).tracks
    f, v = full.channels["B,M,P"]
    np.testing.assert_allclose(half.evaluate("B,M,P", f), v * 0.5, atol=1e-5)


def test_the_mouth_is_closed_at_both_ends_and_over_long_pauses(rules):
    perf = perform("Stop. Look.", Settings(), rules)
    tr = perf.tracks
    pause = max(perf.utterance.pauses, key=lambda p: p[1] - p[0])
    mid = (pause[0] + pause[1]) / 2 * tr.fps
    for name in tr.mouth_channels:
        assert tr.evaluate(name, [0, mid, round(tr.frame_end)]).max() < 1e-6


def test_bad_settings_are_one_clear_error(cached, rules):
    for kw, needle in (({"fps": 0}, "fps"), ({"strength": -1}, "strength"), ({"emotion_ramp": 0}, "emotion_ramp")):
        with pytest.raises(SettingsError, match=needle):
            run(cached, rules, **kw)
    with pytest.raises(SettingsError, match="unknown setting 'colour'"):
        Settings.make(colour="red")


def test_rig_maps_abstract_shapes_linearly_and_reports_missing(cached, rules):
    rig = rig_from_data({"shapes": {"aah": {"jawOpen": 0.6}, "bigaah": {"jawOpen": 1.0, "mouthWide": 0.5},
                                    "B2": "mouthClose"}}, "tiny.toml", "tiny")
    perf = animate(*cached, Settings(), rules, rig=rig)
    assert set(perf.tracks.channels) <= {"jawOpen", "mouthWide", "mouthClose"}
    assert "mouthClose" in perf.tracks.channels
    assert any("maps no shape key for" in w and "SmileClosed" in w for w in perf.warnings)
    facegen = load_rig("facegen")
    # FaceGen's gesture channels name ARKit brow/look keys (the demo head has them); bound to a FaceGen head
    # without them they stay unmapped
    assert facegen.unmapped() == [c for c in ABSTRACT_CHANNELS if c.endswith(".lower")]
    plain = facegen.bind([k for k in facegen.keys if not k.startswith(("brow", "eyeLook"))])
    assert plain.unmapped() == [c for c in ABSTRACT_CHANNELS if c.endswith(".lower")] + list(GESTURE_CHANNELS)


def test_blinks_on_the_rigs_blink_keys(rules):
    cached = speak("The quick brown fox jumps over the lazy dog. " * 3, Settings(), rules)
    off = animate(*cached, Settings.make(blinks=False), rules).tracks
    assert "BlinkLeft" not in off.channels
    on = animate(*cached, Settings(), rules).tracks  # blinks are on by default
    f, v = on.channels["BlinkLeft"]
    np.testing.assert_array_equal(on.channels["BlinkRight"][0], f)
    closed = f[v > 0.99]
    seconds = cached[1].duration
    # at phrase boundaries and every 2–6 s (each blink holds two closed keys), at least 1.2 s apart
    assert 1 <= len(closed) / 2 <= seconds / 1.2 + 1
    gaps = np.diff(closed[::2]) / on.fps
    assert gaps.min() >= 1.2 - 1.5 / on.fps and gaps.max() <= 6.0 + 0.8 + 0.1
    assert v.min() == 0.0 and v.max() == 1.0
    again = animate(*cached, Settings.make(blinks=True), rules).tracks
    np.testing.assert_array_equal(again.channels["BlinkLeft"][1], v)  # the same line blinks the same way
    # the mouth is untouched by blinking
    for name in on.mouth_channels:
        if name in off.channels:
            np.testing.assert_array_equal(on.channels[name][1], off.channels[name][1])
