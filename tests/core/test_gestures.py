"""Upper face and eyes from the speech: brows on stresses and questions, emotion scaling, blinks, gaze."""

from dataclasses import replace

import numpy as np
import pytest

from expressive_speech.core import RuleBook, RuleError, Settings, SettingsError, animate, speak
from expressive_speech.core.animation_settings import AnimationSettings
from expressive_speech.core.gesture_rules import gestures_from_data, load_gestures
from expressive_speech.core.gestures import CLOSURE_PHONES, accents, acoustic_stress, blink_times

LINE = "The photographer remembered an elephant on the mountain."
LONG = "Maybe Bob and Pam bumped the map, but my mom probably promised maple pie by the bay. " * 3


@pytest.fixture(scope="module")
def rules():
    return RuleBook.load()


@pytest.fixture(scope="module")
def spoken(rules):
    return {text: speak(text, Settings(), rules) for text in (
        LINE, "<angry>" + LINE, "<sad>" + LINE, "You saw the dog on the hill?", "You saw the dog on the hill.")}


def tracks(spoken, rules, text, **kw):
    kw = {"rig": "arkit", "expression_strength": 0.0, **kw}  # the emotion's own expression off: gestures only
    return animate(*spoken[text], Settings.make(**kw), rules).tracks


def at(tr, name, seconds):
    return tr.evaluate(name, np.asarray(seconds) * tr.fps)


def test_brows_rise_at_stressed_syllables(spoken, rules):
    tr = tracks(spoken, rules, LINE)
    utt = spoken[LINE][1]
    vowel = rules.phoneset.is_vowel
    mids = lambda ps: [(p.start + p.end) / 2 for p in ps]  # noqa: E731
    stressed = mids(p for p in utt.phones if p.stress == "primary")
    unstressed = mids(p for p in utt.phones if vowel(p.phone) and p.stress is None)
    assert len(stressed) >= 3 and len(unstressed) >= 3
    assert at(tr, "browInnerUp", stressed).mean() > 1.5 * at(tr, "browInnerUp", unstressed).mean()
    assert at(tr, "browOuterUpLeft", stressed).mean() > at(tr, "browOuterUpLeft", unstressed).mean()
    assert at(tr, "browInnerUp", stressed).max() <= 0.5  # "a little"
    # the head nods with the stresses: the hook for a head bone, (frame, pitch, yaw, roll)
    assert tr.head.shape[1] == 4 and tr.head[:, 1].max() > 0


def test_a_question_ends_with_raised_brows(spoken, rules):
    q = tracks(spoken, rules, "You saw the dog on the hill?")
    s = tracks(spoken, rules, "You saw the dog on the hill.")
    utt = spoken["You saw the dog on the hill?"][1]
    end = utt.words[-1].end
    assert at(q, "browInnerUp", [end])[0] > at(s, "browInnerUp", [end])[0] + 0.2
    assert at(q, "browOuterUpRight", [end])[0] > 0.3
    # a statement's end relaxes and slightly lowers them
    assert at(s, "browDownLeft", [end])[0] > 0 and at(s, "browInnerUp", [end + 0.5])[0] < 0.05


def test_anger_lowers_the_brows(spoken, rules):
    calm, angry = tracks(spoken, rules, LINE), tracks(spoken, rules, "<angry>" + LINE)
    t = np.linspace(0, spoken[LINE][1].duration, 400)
    assert at(angry, "browDownLeft", t).mean() > at(calm, "browDownLeft", t).mean() + 0.02
    assert at(angry, "browInnerUp", t).mean() < 0.5 * at(calm, "browInnerUp", t).mean()


def test_sad_moves_the_brows_less(spoken, rules):
    calm, sad = tracks(spoken, rules, LINE), tracks(spoken, rules, "<sad>" + LINE)
    t = np.linspace(0, spoken[LINE][1].duration, 400)
    assert at(sad, "browInnerUp", t).var() < 0.5 * at(calm, "browInnerUp", t).var()


def test_gestures_off_no_brow_or_gaze_channels(spoken, rules):
    tr = tracks(spoken, rules, LINE, gestures=False)
    assert not [k for k in tr.channels if k.startswith(("brow", "eyeLook"))]
    assert len(tr.head) == 0
    on = tracks(spoken, rules, LINE)
    assert "browInnerUp" in on.channels
    assert [k for k in on.channels if k.startswith("eyeLook")]  # a saccade at the phrase start
    half = tracks(spoken, rules, LINE, gesture_strength=0.5)
    np.testing.assert_allclose(half.channels["browInnerUp"][1].max(), on.channels["browInnerUp"][1].max() / 2,
                               atol=0.01)


def test_blinks_are_on_by_default_and_never_cover_a_lip_closure(rules):
    assert AnimationSettings().blinks and AnimationSettings().gestures
    perf = animate(*speak(LONG, Settings(), rules), Settings(), rules)
    tr = perf.tracks
    f, v = tr.channels["BlinkLeft"]
    assert ((v[1:] > 0.99) & (v[:-1] < 0.01)).sum() >= 3  # blinks, placed between the closures
    closures = [mp for mp in perf.coarticulated if mp.phone in CLOSURE_PHONES]
    assert len(closures) > 20
    for mp in closures:
        frames = np.arange(np.floor(mp.start * tr.fps), np.ceil(mp.end * tr.fps) + 1)
        assert tr.evaluate("BlinkLeft", frames).max() == 0.0, (mp.phone, mp.start)


def test_blinks_at_phrase_boundaries_and_faster_when_fearful(rules):
    text = "I walked along the river for a while, and then I sat down to rest. " * 4
    neutral = speak(text, Settings(), rules)
    fearful = speak("<fearful>" + text, Settings(), rules)
    g = load_gestures()
    n = [blink_times(s, animate(s, u, Settings(), rules).coarticulated, u.duration, g, 24.0) for s, u in (
        neutral, fearful)]
    assert len(n[1]) > len(n[0]) >= 4
    assert min(np.diff(n[0])) >= g.blink_gap - 1e-9
    # a pause is a phrase boundary: some blink starts in one
    pauses = [(p.start, p.end) for p in neutral[1].phones if p.phone == "sil" and p.duration >= g.blink_pause]
    assert any(a <= t <= b + 0.2 for t in n[0] for a, b in pauses)
    again = blink_times(neutral[0], animate(*neutral, Settings(), rules).coarticulated, neutral[1].duration, g, 24.0)
    assert again == n[0]  # deterministic: the same text blinks the same way


def test_recording_accents_from_its_own_pitch_and_energy(spoken, rules):
    sr = 16000
    t = np.arange(int(0.15 * sr)) / sr
    spans, parts = [], []
    for k in range(5):
        loud, f0 = (0.8, 220.0) if k == 2 else (0.2, 120.0)
        parts += [loud * np.sin(2 * np.pi * f0 * t), np.zeros(int(0.05 * sr))]
        spans.append((k * 0.2, k * 0.2 + 0.15))
    samples = np.concatenate(parts).astype(np.float32)
    strength = acoustic_stress(samples, sr, spans, 0.6)
    assert strength[2] > 0 and [s for k, s in enumerate(strength) if k != 2] == [0.0] * 4
    # an utterance from elsewhere (a recording) takes its accents from the audio, not the stress marks
    utt = spoken[LINE][1]
    rec = replace(utt, backend="recording", samples=np.zeros_like(utt.samples))
    assert accents(rec, load_gestures(), rules.phoneset.is_vowel) == []
    assert accents(utt, load_gestures(), rules.phoneset.is_vowel)


@pytest.mark.parametrize("data, rule, key, message", [
    ({"emotions": {"furious": {"raise": 0.5}}}, "emotions", "furious", "unknown emotion"),
    ({"emotions": {"angry": {"wobble": 1.0}}}, "emotions.angry", "wobble", "unknown field"),
    ({"emotions": {"angry": {"speed": 9.0}}}, "emotions.angry", "speed", "outside"),
    ({"accent": {"raise": 1.5}}, "accent", "raise", "outside"),
    ({"accent": {"raise": "high"}}, "accent", "raise", "a number"),
    ({"blink": {"min_interval": 8.0, "max_interval": 3.0}}, "blink", "min_interval", "larger"),
    ({"brows": {}}, None, "brows", "unknown field"),
])
def test_rule_file_errors_name_file_table_and_key(data, rule, key, message):
    with pytest.raises(RuleError) as err:
        gestures_from_data(data, "my/gestures.toml")
    assert err.value.file == "my/gestures.toml" and err.value.rule == rule and err.value.key == key
    assert message in str(err.value)


def test_shipped_rules_load_and_settings_are_validated():
    g = load_gestures()
    assert g.emotions["angry"].lower > 0 and g.emotions["sad"].motion < 1 and g.emotions["fearful"].blink_rate > 1
    with pytest.raises(SettingsError, match="gesture_strength"):
        AnimationSettings(gesture_strength=3.0).validate()


def test_gaze_track_in_degrees_for_eye_bones(spoken, rules):
    """The eye darts also come as a (frame, pitch, yaw) track in degrees, on any rig (eye bones need no keys);
    a RuleBook's own gestures table scales it."""
    text = "You saw the dog on the hill?"
    arkit, facegen = tracks(spoken, rules, text), tracks(spoken, rules, text, rig="facegen")
    assert arkit.gaze.shape[1] == 3 and len(arkit.gaze)
    assert np.allclose(arkit.gaze, facegen.gaze)  # not tied to the rig's eyeLook keys
    turn = np.abs(arkit.gaze[:, 1:]).max()
    assert 0 < turn <= rules_gaze_max_degrees()
    wider = replace(rules, gestures=replace(load_gestures(), gaze_degrees=50.0))
    assert np.isclose(np.abs(tracks(spoken, wider, text).gaze[:, 1:]).max(), 2 * turn)
    assert len(tracks(spoken, rules, text, gestures=False).gaze) == 0


def rules_gaze_max_degrees():
    g = load_gestures()
    return g.gaze_max * g.gaze_degrees * 3.0  # the strongest emotion's motion factor at most
