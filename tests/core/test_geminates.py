"""A sound two adjacent words share ("this skirt", "Carl lives") given to the word hand labels give it to
(core/align/geminates.py)."""

from expressive_speech.core.align.geminates import KEEP, join_geminates
from expressive_speech.core.align.sphinx import Segment


def _line(phone: str) -> list[Segment]:
    # "…ih S | S k…" / "…r L | L ih…": the aligner split the shared sound in the middle
    return [Segment("ih", 0.0, 0.1, 0), Segment(phone, 0.1, 0.16, 0), Segment(phone, 0.16, 0.22, 1),
            Segment("k", 0.22, 0.3, 1)]


def test_a_shared_sibilant_goes_to_the_word_before():
    out = join_geminates(_line("s"))
    assert abs(out[2].start - (0.22 - KEEP)) < 1e-9 and out[2].end == 0.22
    assert out[1].start == 0.1 and out[1].end == out[2].start


def test_a_shared_nasal_or_l_goes_to_the_word_after():
    for phone in ("n", "l", "m"):
        out = join_geminates(_line(phone))
        assert abs(out[1].end - (0.1 + KEEP)) < 1e-9 and out[2].start == out[1].end and out[2].end == 0.22


def test_other_pairs_and_one_word_are_left_alone():
    for segs in (_line("t"), _line("aa"),
                 [Segment("s", 0.0, 0.1, 0), Segment("s", 0.1, 0.2, 0)],            # inside one word
                 [Segment("z", 0.0, 0.1, 0), Segment("sh", 0.1, 0.2, 1)],           # "does she": not one sound
                 [Segment("s", 0.0, 0.1, 0), Segment("sil", 0.1, 0.2, None), Segment("s", 0.2, 0.3, 1)]):
        assert join_geminates(segs) == segs


def test_every_word_keeps_its_copy():
    out = join_geminates(_line("s") + [Segment("s", 0.3, 0.31, 2), Segment("s", 0.31, 0.33, 3)])
    assert all(s.end > s.start for s in out)
    assert [s.word for s in out] == [0, 0, 1, 1, 2, 3]
