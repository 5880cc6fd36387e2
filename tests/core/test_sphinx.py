"""The English first pass (PocketSphinx 5, bundled model and CMUdict) and the word-ownership repair."""

import numpy as np
import pytest

from expressive_speech.core import RuleBook, Settings, speak
from expressive_speech.core.phonemes import load_phoneset
from expressive_speech.core.script import parse
from expressive_speech.core.speech import synthesize
from expressive_speech.core.speech.recording import align_recording

sphinx = pytest.importorskip("expressive_speech.core.align.sphinx")
needs_sphinx = pytest.mark.skipif(not sphinx.available(), reason="pocketsphinx is not installed")
LINE = "Please call Stella, and ask her to bring these things with her from the store."


@pytest.fixture(scope="module")
def take():
    _, utt = speak(LINE, Settings(voice="en-us", rate=165), RuleBook.load())
    return utt


def test_every_word_of_a_spoken_line_gets_its_own_phones_and_a_duration():
    """eSpeak reports "much" at a character of "too": its phones went to "too" and "much" had no duration."""
    utt = synthesize(parse("I ate too much garlic at the party."), load_phoneset())
    for w in utt.words:
        assert w.end > w.start, w
    assert [p.phone for p in utt.phones if p.word == 3] == ["m", "ah", "ch"]
    assert [p.phone for p in utt.phones if p.word == 2] == ["t", "uw"]


def test_languages_that_go_through_pocketsphinx():
    if not sphinx.available():
        pytest.skip("pocketsphinx is not installed")
    assert sphinx.handles("en-us") and sphinx.handles("en-gb") and sphinx.handles(None)
    assert not sphinx.handles("fr") and not sphinx.handles("de")


@needs_sphinx
def test_tokens_and_pronunciations():
    script = parse("Don't test-run it, O'Brien; zorblaxian 42!")
    toks = sphinx.tokens(script)
    assert [t for t, _ in toks][:4] == ["don't", "test", "run", "it"]
    assert [w for _, w in toks][:4] == [0, 1, 1, 2]
    ps = load_phoneset()
    assert ("d", "ow", "n", "t") in sphinx.pronunciations("don't", ps)
    for word in ("zorblaxian", "42"):   # not in CMUdict: eSpeak's phonemes, mapped to PocketSphinx's phones
        pron = sphinx.pronunciations(word, ps)[0]
        assert len(pron) >= 4 and set(pron) <= sphinx.SPHINX_PHONES, pron


@needs_sphinx
def test_an_english_recording_is_aligned_by_pocketsphinx(take):
    script = parse(LINE)
    fp = sphinx.first_pass(take.samples, take.sample_rate, script, load_phoneset())
    segs, scores = fp.segments, fp.scores
    assert segs[0].start == 0.0 and segs[-1].end == pytest.approx(take.duration, abs=1e-6)
    assert all(a.end == pytest.approx(b.start) for a, b in zip(segs, segs[1:]))
    assert sorted(scores) == list(range(len(script.words)))
    utt = align_recording(script, load_phoneset(), take.samples, take.sample_rate, language="en-us")
    assert [w.text for w in utt.words] == [w.text for w in take.words]
    err = np.array([abs(a.start - b.start) for a, b in zip(utt.words, take.words)])
    assert np.median(err) < 0.03 and err.max() < 0.12, err
    for w in utt.words:
        assert w.end > w.start and any(p.word == w.index for p in utt.phones), w
        assert 0.0 <= w.confidence <= 1.0


@needs_sphinx
def test_a_breath_before_the_first_word_does_not_pull_it_early(take):
    rng = np.random.default_rng(3)
    sr = take.sample_rate
    quiet = rng.normal(0, 3e-4, int(0.6 * sr))
    breath = rng.normal(0, 1.0, int(0.35 * sr))
    breath = np.convolve(breath, np.ones(8) / 8, "same") * np.hanning(breath.size) * 0.02   # a soft inhale
    lead = np.concatenate([quiet[: int(0.3 * sr)], breath, quiet[: int(0.25 * sr)]])
    x = np.concatenate([lead, take.samples]).astype(np.float32)
    utt = align_recording(parse(LINE), load_phoneset(), x, sr, language="en-us")
    truth = lead.size / sr + take.words[0].start
    assert abs(utt.words[0].start - truth) < 0.05, (utt.words[0], truth)
    assert abs(utt.words[1].start - (lead.size / sr + take.words[1].start)) < 0.05


OTHER = "Six spoons of fresh snow peas, five thick slabs of blue cheese, and maybe a snack for her brother Bob."


@needs_sphinx
@pytest.mark.parametrize("text, wrong", [
    (LINE, False),
    (OTHER, True),                                                     # another sentence
    ("Please call Stella, and ask her to bring these things.", True),  # a dropped clause
    (LINE + " We also need a small plastic snake and a big toy frog.", True),  # an added clause
])
def test_a_wrong_transcript_says_it_may_not_match(take, text, wrong):
    utt = align_recording(parse(text), load_phoneset(), take.samples, take.sample_rate, language="en-us")
    says = [w for w in utt.warnings if w.startswith("the transcript may not match the audio")]
    assert bool(says) == wrong, utt.warnings
    assert len(utt.words) == len(parse(text).words)


@needs_sphinx
@pytest.mark.parametrize("text, voice", [
    ("Could you please bring me a cup of warm milk before you leave for work tomorrow morning?", "en-us+f3"),
    ("Round the rugged rocks the ragged rascal ran, while everyone watched from the bridge.", "en-gb"),
    ("If the weather stays fine, we will walk along the river and have lunch at the old mill.", "en-gb"),
    ("My grandmother kept seven yellow birds in a cage beside the kitchen window.", "en-us+m3"),
])
def test_correct_lines_in_other_voices_do_not_say_they_may_not_match(text, voice):
    """The confidence rules read PocketSphinx's scores as calibrated: a state pass scoring every second frame
    (ds=2, tried for speed) scored eSpeak's lines ~20 % lower and said "may not match" on all four."""
    _, take = speak(text, Settings(voice=voice, rate=160), RuleBook.load())
    utt = align_recording(parse(text), load_phoneset(), take.samples, take.sample_rate, language="en-us")
    assert not [w for w in utt.warnings if w.startswith("the transcript may not match the audio")], utt.warnings


@needs_sphinx
def test_a_long_recording_with_a_two_word_transcript_says_where_the_rest_is():
    """52 s of speech, two words typed: the warning says the transcript covers only part and where the rest is."""
    from expressive_speech.core.align.confidence import uncovered  # noqa: F401  (the module under test)

    rules = RuleBook.load()
    parts, sr = [], 0
    for k in range(12):
        _, u = speak((LINE, OTHER)[k % 2], Settings(voice="en-us", rate=165), rules)
        parts += [u.samples, np.zeros(int(0.4 * u.sample_rate), np.float32)]
        sr = u.sample_rate
        if sum(p.size for p in parts) / sr > 52:
            break
    audio = np.concatenate(parts)
    duration = audio.size / sr
    utt = align_recording(parse("Please call"), load_phoneset(), audio, sr, language="en-us")
    cover = [w for w in utt.warnings if w.startswith("the transcript covers only part of the audio")]
    assert cover, utt.warnings
    import re

    ranges = [(float(a), float(b)) for a, b in re.findall(r"(\d+\.\d+)–(\d+\.\d+) s", cover[0])]
    assert sum(b - a for a, b in ranges) > 0.8 * duration, cover
    assert all(0.0 <= a < b <= duration + 0.01 for a, b in ranges)
    assert ranges[-1][1] > duration - 1.0   # the speech after the last typed word is named


def test_reduced_vowels_are_offered_as_alternates():
    prons = [("ah", "b", "aw", "t"), ("b", "ah", "t")]
    out = sphinx.reduced_variants(prons)
    assert out[:2] == prons
    assert ("ih", "b", "aw", "t") in out and ("b", "ih", "t") in out
    assert len(out) == len(set(out))
    many = sphinx.reduced_variants([("ah",) * 6], cap=5)
    assert len(many) == 5 and many[0] == ("ah",) * 6
    assert sphinx.reduced_variants([("s", "iy")]) == [("s", "iy")]


@needs_sphinx
def test_weak_forms_of_function_words_are_offered_after_the_dictionarys():
    from expressive_speech.core.align.connected import with_weak_forms

    words = ["had", "your", "bread", "and", "none"]
    prons = [sphinx.lookup(w) for w in words[:4]] + [[]]
    out = [with_weak_forms(p, w) for p, w in zip(prons, words)]
    assert out[0] == prons[0] and out[2] == prons[2]    # no weak form: the dictionary's alone
    assert out[1][:len(prons[1])] == prons[1] and ("y", "er") in out[1]
    assert ("ah", "n") in out[3] and ("n",) in out[3]
    assert out[4] == []                                   # nothing to say stays nothing
    assert all(p for alts in out for p in alts) and all(len(set(a)) == len(a) for a in out)


def _onset_errors(utt, take, lead: float = 0.0) -> np.ndarray:
    assert [w.text for w in utt.words] == [w.text for w in take.words]
    return np.array([abs(a.start - (b.start + lead)) for a, b in zip(utt.words, take.words)])


@needs_sphinx
def test_a_take_recorded_far_too_quietly_aligns_as_a_loud_one(take):
    # 45 dB down in a 16-bit file: what is left of the speech is a few hundred steps of the format (before the
    # decoder's input was scaled to one level: median 16 ms off against 8 at full level)
    x = np.round(take.samples.astype(np.float64) * 0.006 * 32767) / 32767
    utt = align_recording(parse(LINE), load_phoneset(), x.astype(np.float32), take.sample_rate, language="en-us")
    loud = align_recording(parse(LINE), load_phoneset(), take.samples, take.sample_rate, language="en-us")
    err = _onset_errors(utt, take)
    assert np.median(err) <= np.median(_onset_errors(loud, take)) + 0.003, err
    assert all(w.end > w.start for w in utt.words)


@needs_sphinx
def test_a_noisy_take_is_not_cut_up_by_its_quiet_frames(take):
    # white noise 10 dB under the speech: weak sounds are as quiet as the pauses, so nothing may be split at
    # "quiet" frames (before: median 54 ms off)
    rng = np.random.default_rng(5)
    x = take.samples.astype(np.float64)
    level = np.sqrt(np.mean(x[np.abs(x) > 0.02 * np.abs(x).max()] ** 2))
    noisy = (x + rng.normal(0.0, level * 10 ** (-10 / 20), x.size)).astype(np.float32)
    utt = align_recording(parse(LINE), load_phoneset(), noisy, take.sample_rate, language="en-us")
    err = _onset_errors(utt, take)
    assert np.median(err) < 0.03 and err.max() < 0.15, err


def test_a_word_the_decoder_left_no_time_gets_phones_beside_its_neighbour():
    # "… to | us?" with "us" aligned into the padding past the file's end: it takes the silence's first half
    S = sphinx.Segment
    segs = [S("t", 1.7, 1.8, 4), S("uw", 1.8, 2.0, 4), S("sil", 2.0, 2.6, None)]
    out = sphinx._every_word_timed(list(segs), {4: ("t", "uw"), 5: ("ah", "s")})
    assert [(s.phone, s.word) for s in out] == [("t", 4), ("uw", 4), ("ah", 5), ("s", 5), ("sil", None)]
    assert out[2].start == 2.0 and out[3].end == pytest.approx(2.3) and out[4].end == 2.6
    # a first word, no silence before the next: it takes the next word's first phone's first half
    out = sphinx._every_word_timed([S("b", 0.0, 0.2, 1), S("iy", 0.2, 0.4, 1)], {0: ("ah",), 1: ("b", "iy")})
    assert [(s.phone, s.word) for s in out] == [("ah", 0), ("b", 1), ("iy", 1)]
    assert out[0].end == out[1].start == pytest.approx(0.1)
    assert all(a.end == pytest.approx(b.start) for a, b in zip(out, out[1:]))


def test_words_espeak_says_as_one_get_their_own_phones():
    # eSpeak reports "in the", "out of", "that the" as one word: the second had no phones and no duration
    for text in ("Put it in the box, on the table.", "He went out of the house.", "That the movement was more."):
        utt = synthesize(parse(text), load_phoneset())
        for w in utt.words:
            assert w.end > w.start and any(p.word == w.index for p in utt.phones), (text, w)
    utt = synthesize(parse("He went out of the house."), load_phoneset())
    assert [p.phone for p in utt.phones if p.word == 3] == ["ax", "v"]
