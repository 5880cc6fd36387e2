"""The tag parser: the paper's syntax and every TagError case."""

import pytest

from expressive_speech.core import TagError, parse


def states(text):
    return [(w.text, w.emotion, w.weight) for w in parse(text).words]


def test_paper_example_hi_susie():
    assert states("<surprised>Hi <happy*0.8>Susie") == [("Hi", "surprised", 1.0), ("Susie", "happy", 0.8)]


def test_untagged_leading_words_are_neutral_and_words_inherit_the_last_tag():
    assert states("Well then <sad*0.3>I guess so") == [
        ("Well", "neutral", 0.0), ("then", "neutral", 0.0), ("I", "sad", 0.3), ("guess", "sad", 0.3),
        ("so", "sad", 0.3)]


def test_trailing_tag_applies_at_the_end():
    script = parse("<happy*0.5>Hi Susie<neutral>")
    assert [w.weight for w in script.words] == [0.5, 0.5]
    assert script.end_state == ("neutral", 0.0)
    assert parse("<happy>Hi").end_state == ("happy", 1.0)


def test_case_insensitive_and_spaces_inside_tags():
    assert states("<HAPPY * 0.25>Hi") == [("Hi", "happy", 0.25)]
    assert states("<Angry>Hi") == [("Hi", "angry", 1.0)]


def test_punctuation_and_numbers_are_kept_for_the_engine():
    script = parse("<happy>It costs $42.50, right?")
    assert script.text == "It costs $42.50, right?"
    assert [w.text for w in script.words] == ["It", "costs", "$42.50,", "right?"]


def test_word_spans_index_the_plain_text():
    script = parse("<surprised>Hi <happy>Susie")
    for w in script.words:
        assert script.text[w.start:w.end] == w.text
    assert script.word_at(script.text.index("Susie") + 2) == 1


def test_a_tag_inside_a_word_separates_it():
    assert [w.text for w in parse("Hel<happy>lo").words] == ["Hel", "lo"]


@pytest.mark.parametrize("text, position, needle", [
    ("<hapy>Hi", 1, "did you mean <happy>"),
    ("Hi <suprised>there", 4, "did you mean <surprised>"),
    ("<zzzz>Hi", 1, "expected one of happy, sad"),
    ("<happy*1.5>Hi", 0, "outside [0, 1]"),
    ("<happy*-0.1>Hi", 0, "outside [0, 1]"),
    ("<happy*lots>Hi", 0, "not a number"),
    ("<happy*nan>Hi", 0, "outside [0, 1]"),
    ("Hi <happy", 3, "unclosed '<'"),
    ("Hi <happy there <sad>you", 3, "unclosed '<'"),
    ("Hi > there", 3, "'>' without"),
    ("", 0, "empty text"),
    ("   ", 2, "empty text"),
    ("<happy><sad>", 11, "only tags"),
    ("<>Hi", 0, "malformed tag"),
    ("<happy 0.5>Hi", 0, "malformed tag"),
])
def test_tag_errors_name_the_position_and_what_was_expected(text, position, needle):
    with pytest.raises(TagError) as info:
        parse(text)
    assert info.value.position == position
    assert needle in str(info.value)
    assert f"at character {position + 1}" in str(info.value)


def test_doubled_angle_brackets_are_literal_characters():
    script = parse("<happy>I <<3 you >> them")
    assert script.text == "I <3 you > them"
    assert [w.text for w in script.words] == ["I", "<3", "you", ">", "them"]
    assert all(w.emotion == "happy" for w in script.words)
    # each literal maps back to the first of its two source characters
    assert script.source[script.source_offsets[script.text.index("<")]] == "<"


def test_a_single_bracket_error_names_the_escape():
    with pytest.raises(TagError, match="'<<' for a literal '<'"):
        parse("I <3 you")
    with pytest.raises(TagError, match="'>>' for a literal '>'"):
        parse("3 > 2")


def test_a_script_too_long_for_one_line_says_where_to_split():
    from expressive_speech.core.script import MAX_WORDS

    assert len(parse("la " * MAX_WORDS).words) == MAX_WORDS
    text = "<happy>" + "la " * (MAX_WORDS + 10)
    with pytest.raises(TagError) as err:
        parse(text)
    assert f"{MAX_WORDS + 10} words" in str(err.value) and "batch" in str(err.value)
    assert err.value.position == len("<happy>") + 3 * MAX_WORDS  # the first word past the limit
