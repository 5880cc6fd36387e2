"""Rule tables as sidebar rows, recipe text, and rule-set files (shipped presets, save → load)."""

from pathlib import Path

import numpy as np
import pytest

from expressive_speech.core import RuleBook, RuleError, Settings, animate, speak
from expressive_speech.core import rulesets as rs

PRESETS = Path(rs.__file__).resolve().parent.parent / "presets" / "rules"


@pytest.fixture(scope="module")
def book():
    return RuleBook.load()


def test_rule_rows_round_trip(book):
    rows = rs.rule_rows(book.coarticulation)
    again = rs.rules_from_rows(rows, book.phoneset)
    assert again.names() == book.coarticulation.names()
    for a, b in zip(again.rules, book.coarticulation.rules):
        assert (a.sources, a.targets, a.strength, a.reach, a.direction) == (b.sources, b.targets, b.strength,
                                                                            b.reach, b.direction)


@pytest.mark.parametrize("change, reason", [
    ({"sources": "uw, qq"}, "sources: unknown phone 'qq'"),
    ({"targets": "@nasals"}, "targets: unknown phone class"),
    ({"sources": ""}, "sources: expected a non-empty list"),
    ({"strength": 1.5}, "strength: 1.5 is outside [0, 1]"),
])
def test_a_bad_row_says_why_and_is_skipped(book, change, reason):
    rows = rs.rule_rows(book.coarticulation)
    rows[2].update(change)
    assert reason in rs.check_rule_row(rows[2], book.phoneset)
    table = rs.rules_from_rows(rows, book.phoneset)
    assert rows[2]["name"] not in table.names() and len(table.rules) == len(rows) - 1


def test_recipe_text_round_trips_for_every_phone(book):
    for phone, segments in book.visemes.recipes.items():
        text = rs.recipe_text(segments)
        assert rs.check_recipe(phone, text, book.phoneset) == "", (phone, text)
    assert rs.recipe_text(book.visemes.recipe("aa")) == "0.5 aah + 0.5 bigaah"
    assert rs.recipe_text(book.visemes.recipe("aw")) == "aah @0.6 -> oohq @0.4"
    rows = rs.viseme_rows(book.visemes)
    rebuilt = rs.visemes_from_rows(rows, book.phoneset, book.visemes)
    for phone, segments in book.visemes.recipes.items():
        for a, b in zip(rebuilt.recipe(phone), segments):
            assert a.fraction == b.fraction and np.allclose(a.weights, b.weights)


@pytest.mark.parametrize("text, reason", [("yawn", "unknown mouth shape 'yawn'"),
                                          ("aah @0.6 -> oohq @0.3", "add up to 1"),
                                          ("aah -> oohq", "needs '@fraction'"),
                                          ("x aah + 0.5 bigaah", "expected 'weight shape'")])
def test_bad_recipes_say_why(book, text, reason):
    assert reason in rs.check_recipe("aw", text, book.phoneset)


def test_edited_tables_change_the_animation_without_new_tts(book):
    script, utt = speak("store", Settings(), book)
    base = animate(script, utt, Settings(), book)
    rows = rs.rule_rows(book.coarticulation)
    for r in rows:
        r["enabled"] = r["name"] != "Round-Vowels-bw"
    edited = RuleBook(book.phoneset, book.visemes, rs.rules_from_rows(rows, book.phoneset), book.expressions)
    off = animate(script, utt, Settings(), edited)
    assert not np.array_equal(base.tracks.channels["oh"][1], off.tracks.channels.get("oh", ([], []))[1])
    emotions, constraints = rs.expression_rows(book.expressions)
    again = rs.expressions_from_rows(emotions, constraints, book.phoneset)
    assert [c.name for c in again.constraints] == [c.name for c in book.expressions.constraints]


def test_shipped_presets_load(book):
    names = {p.stem for p in PRESETS.glob("*.toml")}
    assert {"paper", "none", "strong"} <= names
    paper = rs.load_ruleset(PRESETS / "paper.toml", book.phoneset)["coarticulation"]
    assert paper.names() == book.coarticulation.names()
    assert rs.load_ruleset(PRESETS / "none.toml", book.phoneset)["coarticulation"].rules == ()
    strong = rs.load_ruleset(PRESETS / "strong.toml", book.phoneset)["coarticulation"]
    assert all(r.reach == 6 for r in strong.rules)
    assert all(s.strength >= p.strength for s, p in zip(strong.rules, paper.rules))


def test_save_then_load_gives_identical_tables(book, tmp_path):
    rules = rs.rule_rows(book.coarticulation)
    rules[1]["enabled"] = False
    visemes = rs.viseme_rows(book.visemes)
    emotions, constraints = rs.expression_rows(book.expressions)
    path = tmp_path / "lesson.toml"
    path.write_text(rs.dump_ruleset(rules, visemes, emotions, constraints), encoding="utf-8")
    loaded = rs.load_ruleset(path, book.phoneset)
    assert rs.rule_rows(loaded["coarticulation"]) == rules
    assert rs.expression_rows(loaded["expressions"]) == (emotions, constraints)
    assert {k: rs.recipe_text(rs.visemes_from_rows([], book.phoneset, book.visemes).recipe(k))
            for k in loaded["visemes_partial"]} == {r["phone"]: r["recipe"] for r in visemes}


def test_a_malformed_rule_set_names_file_rule_and_key(book, tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text('[[rule]]\nname = "Mine"\ndirection = "backward"\nsources = ["uw"]\ntargets = ["zz"]\n'
                    'strength = 0.5\n')
    with pytest.raises(RuleError) as info:
        rs.load_ruleset(path, book.phoneset)
    assert (info.value.file, info.value.rule, info.value.key) == (str(path), "Mine", "targets")
    path.write_text('colour = "red"\n')
    with pytest.raises(RuleError, match="unknown field"):
        rs.load_ruleset(path, book.phoneset)


def test_voice_and_gesture_rows_round_trip_through_a_rule_set_file(tmp_path):
    from dataclasses import replace

    from expressive_speech.core import load_gestures, load_prosody

    book = RuleBook.load()
    values, emotions = rs.gesture_rows(replace(load_gestures(), nod=4.0))
    emotions = [{**r, "motion": 0.5} if r["emotion"] == "sad" else r for r in emotions]
    voices = [{**r, "rate": -20.0} if r["emotion"] == "sad" else r for r in rs.prosody_rows(load_prosody())]
    path = tmp_path / "lesson.toml"
    path.write_text(rs.dump_ruleset(prosody=(voices, 0.4), gestures=(values, emotions)), encoding="utf-8")
    loaded = rs.load_ruleset(path, book.phoneset)
    assert set(loaded) == {"prosody", "gestures"}
    assert loaded["gestures"].nod == 4.0 and loaded["gestures"].emotions["sad"].motion == 0.5
    assert loaded["prosody"].emotions["sad"].prosody.rate == -20.0 and loaded["prosody"].lead_in == 0.4
    assert rs.gesture_rows(loaded["gestures"]) == (values, emotions)
    assert rs.prosody_rows(loaded["prosody"]) == voices
    path.write_text("[gestures.gaze]\nchance = 3\n", encoding="utf-8")
    with pytest.raises(RuleError, match="chance"):
        rs.load_ruleset(path, book.phoneset)
