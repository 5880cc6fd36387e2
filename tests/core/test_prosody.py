"""Emotional prosody: the rule file, per-word SSML, and the audio itself measured against <neutral>."""

import numpy as np
import pytest

from expressive_speech.core import RuleBook, RuleError, Settings, parse, perform, reperform, speak
from expressive_speech.core.cli import build_parser
from expressive_speech.core.animation_settings import SettingsError
from expressive_speech.core.prosody import (Prosody, load_prosody, needs_ssml, prosody_from_data, to_ssml,
                                            word_prosody)
from expressive_speech.core.speech import espeak
from expressive_speech.core.speech.system import line_voice

from pitch_track import change, f0_track, measure

SENTENCE = "I never thought the weather would change so quickly today."
MOODS = ("angry", "happy", "sad", "fearful", "disgusted", "surprised")
# rule key → the measure it moves and in which direction (rate + = faster = shorter)
MEASURE = {"pitch": ("f0_median", 1), "range": ("f0_range", 1), "rate": ("duration", -1), "volume": ("rms", 1)}


@pytest.fixture(scope="module")
def rules():
    return load_prosody()


@pytest.fixture(scope="module")
def spoken():
    """Each emotion (and <neutral>) speaking the same sentence: emotion → (Script, Utterance)."""
    return {e: speak(f"<{e}>{SENTENCE}") for e in ("neutral",) + MOODS}


@pytest.fixture(scope="module")
def measured(spoken):
    return {e: measure(u.samples, u.sample_rate) for e, (_, u) in spoken.items()}


# --- the rule file ------------------------------------------------------------------------------------

def test_the_shipped_table_follows_murray_and_arnott(rules):
    v = {e: rules.emotions[e].prosody for e in rules.emotions}
    assert v["angry"].pitch > v["happy"].pitch > 0 and v["angry"].range > 0 and v["angry"].rate > 0 < v["angry"].volume
    assert v["sad"].pitch < 0 and v["sad"].range < 0 and v["sad"].rate < 0 and v["sad"].volume < 0
    assert v["fearful"].rate > v["angry"].rate and v["fearful"].pitch >= v["angry"].pitch
    assert v["disgusted"].rate < v["sad"].rate and v["disgusted"].pitch < v["sad"].pitch
    assert rules.emotions["surprised"].rise > 0
    assert v["neutral"] == Prosody()


@pytest.mark.parametrize("data, table, key", [
    ({"emotions": {"jolly": {"pitch": 10}}}, "emotions", "jolly"),
    ({"emotions": {"sad": {"pich": 10}}}, "emotions.sad", "pich"),
    ({"emotions": {"sad": {"rate": -90}}}, "emotions.sad", "rate"),
    ({"emotions": {"sad": {"volume": "loud"}}}, "emotions.sad", "volume"),
    ({"emotions": {}, "ramp": {"lead_in": 2}}, "ramp", "lead_in"),
    ({"emotions": {}, "tempo": {}}, None, "tempo"),
])
def test_a_bad_entry_is_a_rule_error_naming_file_table_and_key(data, table, key):
    with pytest.raises(RuleError) as info:
        prosody_from_data(data, "my/prosody.toml")
    assert (info.value.file, info.value.rule, info.value.key) == ("my/prosody.toml", table, key)


def test_a_rule_folder_can_override_the_voice(tmp_path):
    (tmp_path / "prosody.toml").write_text("[emotions.sad]\nrate = -40\n", encoding="utf-8")
    book = RuleBook.load(tmp_path)
    assert book.prosody.emotions["sad"].prosody.rate == -40 and book.prosody.emotions["angry"].prosody == Prosody()


# --- words → prosody → SSML ---------------------------------------------------------------------------

def test_the_weight_scales_and_the_word_before_a_change_leans_into_it(rules):
    script = parse("<sad>I lost it <happy*0.5>but I won")
    p = word_prosody(script, rules)
    sad, happy = rules.emotions["sad"].prosody, rules.emotions["happy"].prosody
    assert p[0] == p[1] == sad
    assert p[2].pitch == pytest.approx(sad.pitch + rules.lead_in * (happy.pitch * 0.5 - sad.pitch))
    assert p[3] == p[4] == p[5] == Prosody(*(v * 0.5 for v in happy.values()))


def test_surprise_lifts_the_last_word_of_its_run(rules):
    p = word_prosody(parse("<surprised>You did what"), rules)
    base = rules.emotions["surprised"].prosody.pitch
    assert p[0].pitch == p[1].pitch == base and p[2].pitch == base + rules.emotions["surprised"].rise


def test_ssml_escapes_the_text_and_maps_back_to_it(rules):
    script = parse("<angry>Tom & Jerry << you >> me")
    assert script.text == "Tom & Jerry < you > me"
    ssml, origin = to_ssml(script.text, script.words, word_prosody(script, rules))
    assert ssml.startswith("<prosody ") and ssml.endswith("</prosody>")
    assert "&amp;" in ssml and "&lt;" in ssml and "&gt;" in ssml and "& " not in ssml
    assert len(origin) == len(ssml)
    at = ssml.index(">") + 1
    for w in script.words:  # every word's first character maps back onto it
        at = ssml.index(w.text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;"), at)
        assert origin[at] == w.start


def test_an_element_closes_before_the_sentence_end(rules):
    script = parse("<sad>Oh no. <happy>Yes!")
    ssml, _ = to_ssml(script.text, script.words, word_prosody(script, rules))
    assert "no</prosody>." in ssml and ssml.endswith("Yes</prosody>!")


def test_neutral_needs_no_ssml(rules):
    assert not needs_ssml(word_prosody(parse("<neutral>Hello <happy*0>there"), rules))


# --- the audio ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("text", [SENTENCE, f"<neutral>{SENTENCE}", "Tom && Jerry << you."])
def test_untagged_and_neutral_text_sound_exactly_as_before(text):
    plain = espeak.synthesize(parse(text).text)
    assert np.array_equal(speak(text)[1].pcm, plain.pcm)
    assert np.array_equal(speak(text, Settings(prosody=False))[1].pcm, plain.pcm)


def test_no_prosody_speaks_an_emotion_in_the_voices_own_voice(spoken):
    _, off = speak(f"<angry>{SENTENCE}", Settings(prosody=False))
    assert np.array_equal(off.pcm, spoken["neutral"][1].pcm)
    assert not np.array_equal(spoken["angry"][1].pcm, off.pcm)


@pytest.mark.parametrize("emotion", MOODS)
def test_each_emotion_moves_the_voice_the_way_its_table_says(emotion, rules, measured):
    moved = change(measured["neutral"], measured[emotion])
    voice = rules.emotions[emotion].prosody
    checked = 0
    for key, (name, sign) in MEASURE.items():
        value = getattr(voice, key)
        if abs(value) >= 5:
            assert np.sign(moved[name]) == np.sign(value) * sign, (emotion, key, value, moved)
            assert abs(moved[name]) > 0.02, (emotion, key, moved)
            checked += 1
    assert checked >= 2


def test_surprise_ends_higher_than_neutral(spoken):
    def last_word_f0(utterance):
        w = utterance.words[-1]
        sr = utterance.sample_rate
        return float(np.median(f0_track(utterance.samples[int(w.start * sr):int(w.end * sr)], sr)))

    assert last_word_f0(spoken["surprised"][1]) > 1.3 * last_word_f0(spoken["neutral"][1])


def test_half_weight_is_half_way(measured):
    _, half = speak(f"<angry*0.5>{SENTENCE}")
    m = measure(half.samples, half.sample_rate)
    assert measured["neutral"].f0_median < m.f0_median < measured["angry"].f0_median
    assert measured["neutral"].rms < m.rms < measured["angry"].rms


@pytest.mark.parametrize("emotion", MOODS)
def test_phone_and_word_timings_still_line_up(emotion, spoken):
    script, utt = spoken[emotion]
    starts = [w.start for w in utt.words]
    assert starts == sorted(starts) and all(w.end > w.start for w in utt.words)
    assert {p.word for p in utt.phones if p.word is not None} == set(range(len(script.words)))
    assert [w.text for w in utt.words] == [w.text for w in script.words]
    # every phoneme event of the engine starts a phone at its own sample
    raw = espeak.synthesize_script(script, prosody=load_prosody())
    phone_starts = {round(p.start * utt.sample_rate) for p in utt.phones}
    events = [ev for ev in raw.events if ev.ipa]
    assert len(events) > 20 and all(ev.sample in phone_starts for ev in events)


def test_event_positions_map_back_to_the_plain_text():
    """Louder speech (one element for the line) has the plain text's phonemes at the same characters, shifted by
    the few milliseconds eSpeak pauses where a parameter changes."""
    script = parse("<angry>Tom & Jerry << you, and me >> them.")
    loud = prosody_from_data({"emotions": {"angry": {"volume": 40}}}, "test")
    plain = espeak.synthesize(script.text)
    ssml = espeak.synthesize_script(script, prosody=loud)
    a = [(e.ipa, e.char) for e in plain.events if e.ipa]
    assert [(e.ipa, e.char) for e in ssml.events if e.ipa] == a and len(a) > 15
    shift = {b.sample - p.sample for b, p in zip(ssml.events, plain.events) if p.ipa}
    assert len(shift) == 1 and 0 <= shift.pop() < 0.01 * plain.sample_rate
    assert np.abs(ssml.samples).max() > 1.2 * np.abs(plain.samples).max()


# --- settings, CLI, aligner, system voices ----------------------------------------------------------------

def test_prosody_is_a_voice_setting_reperform_will_not_fake():
    perf = perform("<sad>Hello there")
    with pytest.raises(SettingsError, match="speak the line again"):
        reperform(perf, Settings(prosody=False))


def test_cli_no_prosody():
    assert build_parser().parse_args(["--no-prosody"]).no_prosody
    assert not build_parser().parse_args([]).no_prosody


def test_the_reference_aligner_speaks_the_neutral_voice(monkeypatch):
    import importlib

    reference = importlib.import_module("expressive_speech.core.align.reference")

    calls = []
    real = espeak.synthesize

    def spy(text, *args, **kwargs):
        calls.append((text, kwargs.get("ssml", False)))
        return real(text, *args, **kwargs)

    monkeypatch.setattr(espeak, "synthesize", spy)
    reference.reference(parse("<angry>Hello there"), RuleBook.load().phoneset)
    assert calls == [("Hello there", False)]


def test_system_voices_get_rate_and_volume(rules):
    assert line_voice(parse("<angry>Hey you"), 175, None) == (175, 1.0)
    rate, volume = line_voice(parse("<sad>Oh no"), 175, rules)
    assert rate < 175 and volume < 1.0
    rate, volume = line_voice(parse("<fearful>Run"), 175, rules)
    assert rate > 175 and volume == 1.0
