"""The bundled eSpeak NG backend: the engine's own timings, words, pauses, options, no leaking state."""

import numpy as np
import pytest
import soundfile

from expressive_speech.core import BackendError, RuleBook, Settings, parse, speak
from expressive_speech.core.speech import espeak

LINE = "<surprised>Hi <happy*0.8>Susie, store the strength. Soon!"


@pytest.fixture(scope="module")
def rules():
    return RuleBook.load()


def test_phone_boundaries_are_the_engines_own_events_to_the_sample(rules):
    script, utt = speak(LINE, Settings(), rules)
    raw = espeak.synthesize_script(script, prosody=rules.prosody)  # the line's emotions as the engine spoke them
    sr = raw.sample_rate
    starts = [round(p.start * sr) for p in utt.phones]
    assert all(abs(p.start * sr - s) < 1e-6 for p, s in zip(utt.phones, starts)), "phone times are whole samples"
    events = [ev for ev in raw.events]
    # each eSpeak phoneme starts one of our phones, exactly; the inner boundary of a phoneme we
    # split in two (r-coloured vowels) and merged pauses are the only other differences
    for ev in events:
        if ev.ipa and ev.sample < raw.samples.size:
            assert ev.sample in starts, ev
    split = {s for p, s in zip(utt.phones, starts) if p.ipa and p.ipa not in {e.ipa for e in events}}
    # a phoneme eSpeak reports with no duration takes the end of the one before: its start lies inside that
    folded = [(a.sample, b.sample) for a, b, c in zip(events, events[1:], events[2:])
              if b.ipa and b.sample == c.sample and a.sample < b.sample]
    extra = set(starts) - {e.sample for e in events} - {0} - split
    assert all(any(lo < x < hi for lo, hi in folded) for x in extra), extra


def test_a_syllable_final_l_the_engine_folds_into_its_vowel_gets_time(rules):
    raw = espeak.synthesize("sells")
    zero = [b.ipa for b, c in zip(raw.events, raw.events[1:]) if b.ipa and b.sample == c.sample]
    assert "l" in zero, "eSpeak reports this l with no duration"
    _, utt = speak("sells", Settings(), rules)
    ids = [p.phone for p in utt.phones if p.phone != "sil"]
    assert ids == ["s", "eh", "l", "z"]
    vowel, l = utt.phones[ids.index("eh") + 1], utt.phones[ids.index("l") + 1]
    assert l.end - l.start == pytest.approx(0.4 * (l.end - vowel.start), abs=2 / raw.sample_rate)


def test_audio_length_equals_the_last_phones_end(rules):
    _, utt = speak(LINE, Settings(), rules)
    assert utt.sample_rate == 22050
    assert utt.samples.dtype == np.float32 and utt.samples.ndim == 1
    assert utt.phones[-1].end == pytest.approx(utt.samples.size / utt.sample_rate, abs=0)
    assert utt.duration == utt.phones[-1].end
    assert utt.phones[0].start == 0.0
    for a, b in zip(utt.phones, utt.phones[1:]):
        assert a.end == b.start and a.end > a.start


def test_phones_belong_to_their_words_and_words_are_timed(rules):
    script, utt = speak(LINE, Settings(), rules)
    by_word = {}
    for p in utt.phones:
        if p.word is not None:
            by_word.setdefault(p.word, []).append(p.phone)
    assert by_word[0] == ["hh", "ay"]
    assert by_word[1] == ["s", "uw", "z", "iy"]
    assert by_word[2] == ["s", "t", "ao", "r"]
    assert by_word[5] == ["s", "uw", "n"]
    for w in utt.words:
        assert w.start < w.end
    assert [w.text for w in utt.words] == [w.text for w in script.words]
    # the comma and the full stop are pauses
    assert len([1 for a, b in utt.pauses if b - a > 0.1]) == 2
    comma_pause = [(a, b) for a, b in utt.pauses if utt.words[1].end <= a < utt.words[2].start]
    assert comma_pause and comma_pause[0][1] - comma_pause[0][0] > 0.1


def test_two_utterances_in_a_row_equal_each_alone(rules):
    alone_a = espeak.synthesize("Hello there.", "en-us", 175, 50)
    espeak.synthesize("Something else entirely, slower and lower!", "en-gb", 90, 10)
    again_a = espeak.synthesize("Hello there.", "en-us", 175, 50)
    assert np.array_equal(alone_a.samples, again_a.samples)
    assert alone_a.events == again_a.events


def test_rate_pitch_and_voice_change_the_result(rules):
    base = espeak.synthesize("The quick brown fox jumps over the lazy dog.")
    slow = espeak.synthesize("The quick brown fox jumps over the lazy dog.", rate=100)
    assert slow.samples.size > 1.4 * base.samples.size
    high = espeak.synthesize("The quick brown fox jumps over the lazy dog.", pitch=90)
    assert not np.array_equal(high.samples[: base.samples.size], base.samples[: high.samples.size])
    spanish = espeak.synthesize("Hola, ¿qué tal?", voice="es")
    assert [e.ipa for e in spanish.events if e.ipa][:2] == ["ˈo", "l"]


def test_bad_voice_rate_and_pitch_are_clear_errors():
    with pytest.raises(BackendError, match="unknown eSpeak voice 'vulcan'"):
        espeak.synthesize("Hi", voice="vulcan")
    with pytest.raises(BackendError, match="rate 20 words per minute"):
        espeak.synthesize("Hi", rate=20)
    with pytest.raises(BackendError, match="pitch 300"):
        espeak.synthesize("Hi", pitch=300)
    # the engine still works after refusing
    assert espeak.synthesize("Hi").samples.size > 0


def test_voices_are_listed():
    voices = espeak.list_voices()
    langs = {lang for _, _, lang in voices}
    assert {"en-us", "en-gb", "es", "fr-fr", "de", "cmn", "ja"} <= langs
    assert len(voices) > 100


def test_wav_round_trips_with_soundfile(rules, tmp_path):
    _, utt = speak("Hi Susie", Settings(), rules)
    path = utt.save_wav(tmp_path / "sub" / "hi.wav")
    data, sr = soundfile.read(str(path), dtype="float32")
    assert sr == utt.sample_rate and data.shape == utt.samples.shape
    assert np.max(np.abs(data - utt.samples)) < 1.0 / 32767 + 1e-6


def test_unicode_text_positions_map_to_words(rules):
    script, utt = speak("Café naïve où Bob", Settings(), rules)
    words = [sorted({p.word for p in utt.phones if p.word is not None})]
    assert words == [[0, 1, 2, 3]]
    assert [p.phone for p in utt.phones if p.word == 3] == ["b", "aa", "b"]


def test_progress_is_reported_and_cancel_stops_the_engine(rules):
    from expressive_speech.core import Cancelled, perform

    text = "One two three four five six seven eight nine ten. " * 40
    seen = []
    perform(text, Settings(), rules, progress=lambda f: seen.append(f) or True)
    assert len(seen) > 10 and seen == sorted(seen) and seen[-1] > 0.95
    calls = []

    def stop_early(fraction):
        calls.append(fraction)
        return fraction < 0.2

    with pytest.raises(Cancelled, match="nothing was changed"):
        perform(text, Settings(), rules, progress=stop_early)
    assert calls[-1] >= 0.2 and len(calls) < len(seen)
    # the next line is unaffected
    assert perform("Hi", Settings(), rules).utterance.duration > 0.1


def test_a_word_the_engine_places_early_keeps_its_phones(rules):
    # eSpeak reports "much" in "so much" one character early, inside "so"
    _, utt = speak("I love you so much.", Settings(), rules)
    by_word = {}
    for p in utt.phones:
        if p.word is not None:
            by_word.setdefault(p.word, []).append(p.phone)
    assert by_word[3] == ["s", "ow"] and by_word[4] == ["m", "ah", "ch"]
    assert all(w.end > w.start for w in utt.words)
    # a word the engine speaks as two (a hyphenated compound) stays one word
    _, utt = speak("a well-known man", Settings(), rules)
    words = [[p.phone for p in utt.phones if p.word == i] for i in range(3)]
    assert words[1][:2] == ["w", "eh"] and words[1][-2:] == ["ow", "n"] and words[2] == ["m", "ae", "n"]


def test_the_same_line_is_the_same_audio_a_second_later(rules):
    # eSpeak seeds its noise (breathy variants such as +f3) from the clock unless given a seed
    import time

    settings = Settings(voice="en-us+f3", rate=150, pitch=60)
    _, first = speak("She sells sea shells.", settings, rules)
    time.sleep(1.1)
    _, again = speak("She sells sea shells.", settings, rules)
    assert np.array_equal(first.samples, again.samples)
