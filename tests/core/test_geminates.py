"""A sound two adjacent words share ("this skirt", "Carl lives", "Gus saw") given to the word hand labels give it to
(core/align/geminates.py)."""

import numpy as np

from expressive_speech.core.align.fine import RATE, fine_frames
from expressive_speech.core.align.geminates import KEEP, join_geminates
from expressive_speech.core.align.sphinx import Segment


def _line(first: str, second: str, after: str) -> list[Segment]:
    # "…ih S | S k…" / "…r L | L ih…": the aligner split the shared sound in the middle
    return [Segment("ih", 0.0, 0.1, 0), Segment(first, 0.1, 0.16, 0), Segment(second, 0.16, 0.22, 1),
            Segment(after, 0.22, 0.3, 1)]


def _to_first(out):
    return abs(out[2].start - (0.22 - KEEP)) < 1e-9 and out[2].end == 0.22 and out[1].end == out[2].start


def _to_second(out):
    return abs(out[1].end - (0.1 + KEEP)) < 1e-9 and out[2].start == out[1].end and out[2].end == 0.22


def test_before_a_consonant_the_shared_sound_goes_to_the_word_before():
    # "this skirt", "results start"
    for phone in ("s", "sh", "f"):
        assert _to_first(join_geminates(_line(phone, phone, "k")))


def test_before_a_vowel_the_second_word_starts_where_the_shared_sound_starts():
    # "Gus saw", "Carl lives", "and notoriety", "are right"
    for phone in ("s", "n", "l", "m", "r"):
        assert _to_second(join_geminates(_line(phone, phone, "aa")))
    assert _to_second(join_geminates(_line("s", "s", "aa")[:3]))      # the second word is the sound alone


def test_a_z_before_s_is_one_sibilant():
    # "his scalp": the z devoices into the s
    assert _to_first(join_geminates(_line("z", "s", "k")))
    assert _to_second(join_geminates(_line("s", "z", "uw")))              # "this zoo"


def test_other_pairs_and_one_word_are_left_alone():
    for segs in (_line("t", "t", "aa"), _line("aa", "aa", "k"),
                 [Segment("s", 0.0, 0.1, 0), Segment("s", 0.1, 0.2, 0)],            # inside one word
                 [Segment("z", 0.0, 0.1, 0), Segment("sh", 0.1, 0.2, 1)],           # "does she": not one sound
                 [Segment("s", 0.0, 0.1, 0), Segment("sil", 0.1, 0.2, None), Segment("s", 0.2, 0.3, 1)]):
        assert join_geminates(segs) == segs


def test_every_word_keeps_its_copy():
    out = join_geminates(_line("s", "s", "k") + [Segment("s", 0.3, 0.31, 2), Segment("s", 0.31, 0.33, 3)])
    assert all(s.end > s.start for s in out)
    assert [s.word for s in out] == [0, 0, 1, 1, 2, 3]


def _just_saw(closure: bool):
    # "…ih S T | S aa": 0.10–0.30 s of hiss, with or without 40 ms of silence for the t's closure
    rng = np.random.default_rng(3)
    x = np.concatenate([0.3 * np.sin(np.arange(int(0.1 * RATE)) * 0.2), 0.2 * rng.standard_normal(int(0.2 * RATE)),
                        0.3 * np.sin(np.arange(int(0.2 * RATE)) * 0.15)]).astype(np.float32)
    if closure:
        x[int(0.17 * RATE):int(0.21 * RATE)] = 0.0
    segs = [Segment("ih", 0.0, 0.1, 0), Segment("s", 0.1, 0.11, 0), Segment("t", 0.11, 0.25, 0),
            Segment("s", 0.25, 0.3, 1), Segment("aa", 0.3, 0.5, 1)]
    return join_geminates(segs, fine_frames(x, RATE))


def test_a_stop_without_a_closure_between_two_sibilants_was_not_said():
    out = _just_saw(closure=False)
    assert [s.phone for s in out] == ["ih", "s", "t", "s", "aa"]
    assert abs(out[3].start - (0.1 + 2 * KEEP)) < 1e-9 and out[3].end == 0.3
    assert all(s.end > s.start for s in out)


def test_a_stop_with_its_closure_is_left_alone():
    out = _just_saw(closure=True)
    assert out[3].start == 0.25
