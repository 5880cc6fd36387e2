"""The rule engine and the five rules of paper Figure 2, on synthetic tracks and on real speech."""

import numpy as np
import pytest

from expressive_speech.core import RuleBook, RuleError, Settings, animate, perform, speak
from expressive_speech.core.coarticulation import apply_rule, coarticulate, parse_rule, rules_from_data
from expressive_speech.core.utterance import Phone
from expressive_speech.core.visemes import MOUTH_SHAPES, mouth_track

I = {name: i for i, name in enumerate(MOUTH_SHAPES)}
# the English phone ids (DESIGN.md: ARPAbet, plus the flap, glottal stop and velar fricative)
ENGLISH_PHONES = frozenset("aa ae ah ao aw ax ay b ch d dh eh er ey f g hh ih iy jh k l m n ng ow oy p r s sh t th "
                           "uh uw v w y z zh sil dx q x".split())


@pytest.fixture(scope="module")
def rules():
    return RuleBook.load()


def track(rules, phones):
    timed = [Phone(p, p, i * 0.1, (i + 1) * 0.1, 0) for i, p in enumerate(phones)]
    return mouth_track(timed, rules.visemes)


def rule(rules, name):
    return next(r for r in rules.coarticulation.rules if r.name == name)


def w(mp, shape, segment=0):
    return mp.segments[segment].weights[I[shape]]


def test_the_five_rules_of_figure_2_in_order(rules):
    table = rules.coarticulation
    assert table.names() == ["Overwrite-H", "OO-L", "Round-Vowels-bw", "Round-Vowels-fw", "W"]
    ps = rules.phoneset
    assert rule(rules, "Overwrite-H").sources == ps.classes["vowel"] and rule(rules, "Overwrite-H").targets == {"hh"}
    assert rule(rules, "Overwrite-H").strength == 1.0
    assert (rule(rules, "OO-L").sources, rule(rules, "OO-L").targets) == ({"uw"}, {"l"})
    for name, direction in (("Round-Vowels-bw", "backward"), ("Round-Vowels-fw", "forward")):
        r = rule(rules, name)
        assert r.direction == direction
        assert r.source_names == ("@round_vowel",) and r.sources == ps.classes["round_vowel"]
        # the English members are exactly the paper's; the others are rounded vowels of other
        # languages (front rounded y ø œ …), phone ids English does not have
        assert r.sources & ENGLISH_PHONES == {"ao", "ow", "oy", "uw"}
        extra = r.sources - ENGLISH_PHONES
        assert extra and extra <= set(ps.ids) - ENGLISH_PHONES
        assert extra <= ps.classes["vowel"] & ps.classes["rounded"]
        assert r.targets == {"s", "z", "t", "k", "d", "g"}
    assert rule(rules, "W").targets == {"ay", "aa", "ae", "k", "g", "t", "d"}
    assert all(r.reach <= 6 for r in table.rules)


def test_overwrite_h_gives_h_the_next_vowels_shape(rules):
    t = apply_rule(track(rules, ["hh", "uw"]), rule(rules, "Overwrite-H"))
    np.testing.assert_allclose(t[0].segments[0].weights, t[1].segments[0].weights)
    # backward only: a vowel before h does not reach it
    t = apply_rule(track(rules, ["uw", "hh", "sil"]), rule(rules, "Overwrite-H"))
    assert w(t[1], "eh") == 1.0


def test_oo_l_rounds_the_l_before_oo(rules):
    t = apply_rule(track(rules, ["l", "l", "uw"]), rule(rules, "OO-L"))
    s = rule(rules, "OO-L").strength
    assert w(t[0], "oohq") == pytest.approx(s) and w(t[1], "oohq") == pytest.approx(s)
    assert w(t[0], "n") == pytest.approx(1 - s)
    assert w(apply_rule(track(rules, ["uw", "l"]), rule(rules, "OO-L"))[1], "oohq") == 0


def test_round_vowels_backward_walks_through_targets_and_stops_outside(rules):
    r = rule(rules, "Round-Vowels-bw")
    t = apply_rule(track(rules, ["r", "s", "t", "ao"]), r)
    assert w(t[1], "oh") > 0 and w(t[2], "oh") > 0
    assert w(t[0], "oh") == 0  # r is not a target: the walk stops there
    assert w(t[1], "dst") == pytest.approx(1 - r.strength)


def test_round_vowels_forward_carries_over(rules):
    r = rule(rules, "Round-Vowels-fw")
    t = apply_rule(track(rules, ["uw", "t", "s", "m"]), r)
    assert w(t[1], "oohq") == pytest.approx(r.strength) and w(t[2], "oohq") == pytest.approx(r.strength)
    assert w(t[3], "oohq") == 0
    t = apply_rule(track(rules, ["s", "uw"]), r)
    assert w(t[0], "oohq") == 0  # forward only


def test_w_reaches_back_into_its_targets(rules):
    r = rule(rules, "W")
    t = apply_rule(track(rules, ["ay", "k", "w"]), r)
    assert w(t[1], "w") == pytest.approx(r.strength)
    # a diphthong target is blended over all its segments
    assert w(t[0], "w", 0) == pytest.approx(r.strength) and w(t[0], "w", 1) == pytest.approx(r.strength)


def test_reach_limits_the_walk_and_decay_weakens_it(rules):
    phoneset = rules.phoneset
    r = parse_rule({"name": "x", "direction": "backward", "sources": ["uw"], "targets": ["s", "t"],
                    "strength": 0.5, "reach": 2, "decay": 0.5}, 0, "t.toml", phoneset)
    t = apply_rule(track(rules, ["s", "t", "s", "uw"]), r)
    assert [w(mp, "oohq") for mp in t[:3]] == [0, pytest.approx(0.25), pytest.approx(0.5)]


def test_rules_apply_in_table_order_each_reading_the_last(rules):
    # Overwrite-H makes h a copy of uw; then OO-L … the h is not an l; instead check that
    # Round-Vowels-fw, running after -bw, sees the already-blended source phones
    t = coarticulate(track(rules, ["hh", "uw", "t"]), rules.coarticulation)
    np.testing.assert_allclose(t[0].segments[0].weights, t[1].segments[0].weights)
    assert w(t[2], "oohq") == pytest.approx(rule(rules, "Round-Vowels-fw").strength)


def mouth_of(perf, word, phone, key="coarticulated"):
    utt = perf.utterance
    track = getattr(perf, key)
    for p, mp in zip(utt.phones, track):
        if p.word == word and p.phone == phone:
            return mp
    raise AssertionError(f"no {phone} in word {word}")


def test_soon_lips_round_during_the_s(rules):
    perf = perform("soon", Settings(), rules)
    s = mouth_of(perf, 0, "s")
    assert w(s, "oohq") >= 0.5 and w(mouth_of(perf, 0, "s", "mouth"), "oohq") == 0
    # and in the shape keys: ooh,Q is already up at the s's peak
    sp = next(p for p in perf.utterance.phones if p.phone == "s")
    frame = round((sp.start + sp.end) / 2 * perf.tracks.fps)
    assert perf.tracks.evaluate("ooh,Q", [frame])[0] > 0.3
    off = animate(perf.script, perf.utterance, Settings(disabled_rules=("Round-Vowels-bw",)), rules)
    assert w(mouth_of(off, 0, "s"), "oohq") == 0
    assert off.tracks.evaluate("ooh,Q", [frame])[0] < perf.tracks.evaluate("ooh,Q", [frame])[0]


def test_store_rounds_s_t_and_strength_does_not(rules):
    store = perform("store", Settings(), rules)
    strength = perform("strength", Settings(), rules)
    for phone in ("s", "t"):
        assert w(mouth_of(store, 0, phone), "oh") > 0.1
        assert w(mouth_of(strength, 0, phone), "oh") == 0
        assert w(mouth_of(strength, 0, phone), "oohq") == 0
        np.testing.assert_allclose(mouth_of(strength, 0, phone).segments[0].weights,
                                   mouth_of(strength, 0, phone, "mouth").segments[0].weights)


def test_switching_rules_off_one_by_one_and_all(rules):
    script, utt = speak("who stole Luke's quick hat", Settings(), rules)
    base = animate(script, utt, Settings(), rules)
    none = animate(script, utt, Settings(coarticulation=False), rules)
    for a, b in zip(none.coarticulated, none.mouth):
        np.testing.assert_array_equal(a.segments[0].weights, b.segments[0].weights)
    for name in rules.coarticulation.names():
        one_off = animate(script, utt, Settings(disabled_rules=(name,)), rules)
        changed = any(not np.array_equal(a.segments[0].weights, b.segments[0].weights)
                      for a, b in zip(one_off.coarticulated, base.coarticulated))
        assert changed, f"switching {name} off changed nothing on a line that uses it"
    with pytest.raises(RuleError, match="no rule named 'Nope'"):
        animate(script, utt, Settings(disabled_rules=("Nope",)), rules)


GOOD = {"name": "r1", "direction": "backward", "sources": ["uw"], "targets": ["s"], "strength": 0.5}


@pytest.mark.parametrize("change, key, needle", [
    ({"sources": ["uw", "qq"]}, "sources", "unknown phone 'qq'"),
    ({"targets": ["@nasals"]}, "targets", "unknown phone class '@nasals'"),
    ({"direction": "sideways"}, "direction", "'backward' or 'forward'"),
    ({"strength": 1.5}, "strength", "outside [0, 1]"),
    ({"strength": "lots"}, "strength", "expected a number"),
    ({"reach": 7}, "reach", "reach must be 1–6"),
    ({"colour": "red"}, "colour", "unknown field"),
    ({"sources": None}, "sources", "missing field"),
])
def test_rule_errors_name_file_rule_and_key(rules, change, key, needle):
    row = {**GOOD, **change}
    row = {k: v for k, v in row.items() if v is not None}
    with pytest.raises(RuleError) as info:
        rules_from_data({"rule": [row]}, rules.phoneset, "lesson.toml")
    err = info.value
    assert (err.file, err.rule, err.key) == ("lesson.toml", "r1", key)
    assert needle in str(err) and "lesson.toml" in str(err) and "'r1'" in str(err)


def test_rule_file_errors_from_disk(rules, tmp_path):
    path = tmp_path / "coarticulation.toml"
    path.write_text('[[rule]]\nname = "x"\ndirection = "backward"\n')
    with pytest.raises(RuleError, match="coarticulation.toml, rule 'x', key 'sources': missing field"):
        RuleBook.load(tmp_path)
    path.write_text('[[rule]\nname = "x"')
    with pytest.raises(RuleError, match="not valid TOML"):
        RuleBook.load(tmp_path)
    path.write_text('[[rule]]\nname = "x"\ndirection = "forward"\nsources = ["oo"]\ntargets = ["@alveolar"]\n'
                    'strength = 0.25\n')
    book = RuleBook.load(tmp_path)
    assert book.coarticulation.names() == ["x"] and book.coarticulation.rules[0].sources == {"uw"}
