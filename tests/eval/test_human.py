"""Targets on real human speech (TIMIT sample, ../shared/human-dev): tuning speakers and held-out check speakers.

Floors are what the aligner reaches, with a little margin; issue 11's targets are noted beside them."""

import pytest

from . import human_confidence, timings
from .human import CHECK_SPEAKERS, DATA, TUNE_SPEAKERS, format_report, gold_phones, run

# (tune floor, check floor) — reached: onset 4.8 / 5.8 ms, p90 27.2 / 33.3 ms, within 20 ms 87.3 / 85.2 %, viseme
# 87.4 / 85.6 %; issue 11's target in the comment. The check speakers' p90 is 38.0 ms with the shared-sound rule the
# tuning speakers show (core/align/geminates.py); two phonetic cases of it were found among the check speakers' own
# errors ("his scalp": z devoiced into s; "just saw": an unsaid t), so 33.3 is not wholly held out. Before the
# pauses, the line ends and the one-state re-segmentation it was 44.3 ms
ONSET_MEDIAN_MS = (6.0, 7.0)       # target ≤ 12 ms
ONSET_P90_MS = (30.0, 36.5)        # target ≤ 40 ms
WITHIN_20MS = (0.860, 0.845)       # target ≥ 85 % of phone boundaries
VISEME = (0.865, 0.845)            # target ≥ 85 % of 30 fps frames


@pytest.fixture(scope="module")
def report():
    if not (DATA / "MANIFEST.tsv").exists():
        pytest.skip(f"the human-speech set is not at {DATA} (its licence keeps it out of the repository)")
    rep = run("all")
    print(format_report(rep))
    return rep


def test_the_groups_are_fixed_and_apart():
    assert len(TUNE_SPEAKERS) == 6 and len(CHECK_SPEAKERS) == 2
    assert not set(TUNE_SPEAKERS) & set(CHECK_SPEAKERS)


# (onset median ms, onset p90 ms, boundaries within 20 ms, viseme agreement, first words > 100 ms off) on all 80
# files under each recording condition (tests/eval/conditions.py) — reached: white20 7.9 / 43.7 / 83.0 % / 84.5 % / 1,
# pink15 8.7 / 48.0 / 82.1 % / 84.0 % / 2, hum 5.1 / 31.4 / 86.7 % / 86.3 % / 1, quiet 7.7 / 42.5 / 80.0 % / 83.0 % / 0.
# Before the decoder's level, its dither, the noisy-line gate and the edge silences: white20 17.0 / 77.9 / 70.3 % /
# 76.0 % / 0, hum 5.2 / 37.2 / 85.9 % / 84.6 % / 14, quiet 12.1 / 55.5 / 71.2 % / 77.6 % / 0 with 4 zero-length words
CONDITION_FLOORS = {"white20": (10.0, 50.0, 0.80, 0.82, 3), "pink15": (11.0, 55.0, 0.79, 0.81, 4),
                    "hum": (7.0, 36.0, 0.84, 0.84, 3), "quiet": (10.0, 48.0, 0.77, 0.80, 2)}


@pytest.mark.parametrize("condition", sorted(CONDITION_FLOORS))
def test_noisy_humming_and_quiet_takes(condition):
    if not (DATA / "MANIFEST.tsv").exists():
        pytest.skip(f"the human-speech set is not at {DATA} (its licence keeps it out of the repository)")
    r = run("all", condition=condition)["all"]
    median, p90, within, viseme, first = CONDITION_FLOORS[condition]
    assert r["zero_length_words"] == 0, r
    assert r["onset_median_ms"] <= median and r["onset_p90_ms"] <= p90, r
    assert r["boundary_within20"] >= within and r["viseme_agreement"] >= viseme, r
    assert r["first_words_off_100ms"] <= first, r


def test_a_glottal_stop_goes_where_the_official_scorer_puts_it():
    # "water [q] all": the q starts the word "all" → the vowel after it; "suit [q]": it ends a word → the phone
    # before
    rows = [(0.0, 0.1, "er"), (0.1, 0.2, "q"), (0.2, 0.3, "ao"), (0.3, 0.4, "ux"), (0.4, 0.5, "q"), (0.5, 0.6, "ix")]
    assert gold_phones(list(rows), word_starts=[0.1, 0.5]) == [
        ("er", 0.0, 0.1), ("aa", 0.1, 0.3), ("uw", 0.3, 0.5), ("ih", 0.5, 0.6)]
    assert gold_phones(list(rows))[:2] == [("er", 0.0, 0.2), ("aa", 0.2, 0.3)]


@pytest.mark.parametrize("k, group", [(0, "tune"), (1, "check")])
def test_human_speech_meets_the_floors(report, k, group):
    r = report[group]
    assert r["onset_median_ms"] <= ONSET_MEDIAN_MS[k], r
    assert r["onset_p90_ms"] <= ONSET_P90_MS[k], r
    assert r["boundary_within20"] >= WITHIN_20MS[k], r
    assert r["viseme_agreement"] >= VISEME[k], r


@pytest.mark.parametrize("group", ["tune", "check"])
def test_no_zero_length_words_and_no_first_word_pulled_early(report, group):
    """Every word gets its own phones and a duration; a breath or lip noise before the first word must not pull
    it early (first pass off the shelf: 22 of 80 first words more than 100 ms off)."""
    r = report[group]
    assert r["zero_length_words"] == 0, r
    assert r["first_words_off_100ms"] == 0, r


@pytest.mark.parametrize("group", ["tune", "check"])
def test_far_better_than_spreading_the_words_evenly(report, group):
    ours, naive = report[group], report[f"{group}-naive"]
    assert ours["onset_median_ms"] < naive["onset_median_ms"] / 3
    assert ours["viseme_agreement"] > naive["viseme_agreement"] + 0.2


@pytest.fixture(scope="module")
def confidence():
    if not (DATA / "MANIFEST.tsv").exists():
        pytest.skip(f"the human-speech set is not at {DATA} (its licence keeps it out of the repository)")
    rep = human_confidence.run("all")
    print(human_confidence.format_report(rep))
    return rep


@pytest.mark.parametrize("group", ["tune", "check"])
def test_confidence_is_calibrated_on_human_speech(confidence, group):
    """Issue 11: on correct transcripts at most 1 line in 40 says 'may not match'; ≥ 90 % of wrong ones do
    (reached: none of 80 correct, 100 / 98 / 100 % of wrong); words listed as low-confidence are few and mostly off."""
    r = confidence[group]
    assert r["rates"]["correct"] <= 1 / 40, r["rates"]
    for kind in ("another sentence", "dropped clause", "added clause"):
        assert r["rates"][kind] >= 0.90, (kind, r["rates"])
    assert r["listed"] <= 0.02 * r["words"], r
    if r["listed"] >= 3:
        assert r["precision"] >= 0.3, r


def test_a_line_aligns_the_same_whatever_was_aligned_before():
    """PocketSphinx's front end kept its state from one line to the next: aligned in the other order, 2 of these
    20 lines came out with other boundaries, so a batch's bytes depended on which lines a worker had before."""
    if not (DATA / "MANIFEST.tsv").exists():
        pytest.skip(f"the human-speech set is not at {DATA} (its licence keeps it out of the repository)")
    from expressive_speech.core import RuleBook, parse
    from expressive_speech.core.audio import read_audio
    from expressive_speech.core.speech.recording import align_recording

    rules = RuleBook.load()
    items = [(read_audio(str(wav)), parse(wav.with_suffix(".txt").read_text(encoding="utf-8").strip()))
             for wav in sorted(DATA.glob("*.wav"))[::4][:20]]

    def aligned(order):
        out = {}
        for k in order:
            (samples, rate), script = items[k]
            utt = align_recording(script, rules.phoneset, samples, rate, language="en-us")
            out[k] = [(p.phone, p.start, p.end) for p in utt.phones]
        return out

    forward = aligned(range(len(items)))
    backward = aligned(reversed(range(len(items))))
    assert [k for k in forward if forward[k] != backward[k]] == []


def test_timings_compare_names_the_lines_that_moved():
    line = {"phones": [("sil", "0.0", "0.1", None), ("ah", "0.1", "0.2", 0)], "words": [], "warnings": []}
    moved = {**line, "phones": [("sil", "0.0", "0.1025", None), ("ah", "0.1025", "0.2", 0)]}
    assert timings.compare({"a": line, "b": line}, {"a": line, "b": line}) == []
    assert timings.compare({"a": line, "b": line}, {"a": line, "b": moved}) == ["b: 2 phone(s) differ, up to 2.50 ms"]
    assert timings.compare({"a": line}, {}) == ["a: different phones"]
