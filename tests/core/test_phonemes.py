"""The phone set: aliases, classes, and the eSpeak en-us IPA map (every symbol mapped, none dropped)."""

import pytest

from expressive_speech.core import RuleBook, Settings, parse
from expressive_speech.core.phonemes import load_phoneset
from expressive_speech.core.utterance import TimedSymbol, build_utterance
from expressive_speech.core.speech.phonemize import phonemize_words

# Words chosen to make eSpeak en-us emit each of its phonemes (the r-coloured vowels,
# syllabic n, the flap, the glottal stop, ᵻ, ɐ, iə …), plus ordinary running text.
CORPUS = """
father cat cut dog foul ago bite bee cheese dee thee pet fur ate fee green help fill feel
gee key lee me knee sing go toy pee read sea she tea theta foot too vee we yard zee seizure
butter better water city button garden kitten mountain cotton bottle little wanted roses
ideal idea fire hire tired car star far heart door more four pure tour cure here near beer
there where hair air sure poor beard weird fiery flower power our hour realise media area
the a an about of to and in that is was he for it with as his on be at by I this had not
are but from or have an they which one you were her all she there would their we him been
has when who will more no if out so said what up its about into than them can only other
new some could time these two may then do first any my now such like our over man me even
most made after also did many before must through back years where much your way well down
should because each just those people Mr how too little state good very make world still own
see men work long get here between both life being under never day same another know while
last might us great old year off come since against go came right used take three himself
loch Llanelli uh-oh naïve café résumé Dvořák jalapeño Zhivago genre beige rouge azure vision
""".split()


@pytest.fixture(scope="module")
def phoneset():
    return load_phoneset()


def test_aliases_and_classes_resolve(phoneset):
    assert phoneset.resolve("ee") == {"iy"} and phoneset.resolve("oo") == {"uw"}
    assert phoneset.resolve("h") == {"hh"} and phoneset.resolve("ai") == {"ay"}
    assert {"aa", "uw", "ay"} <= phoneset.resolve("@vowel")
    # the paper's rounding sources, plus the rounded vowels of other languages (not English phones)
    assert phoneset.resolve("@round_vowel") == {"ao", "ow", "oy", "uw"} | {"yy", "oe", "oeh"}
    assert not phoneset.resolve("@vowel") & phoneset.resolve("@consonant")
    with pytest.raises(ValueError, match="unknown phone 'qq'"):
        phoneset.resolve("qq")
    with pytest.raises(ValueError, match="unknown phone class '@vowels'"):
        phoneset.resolve("@vowels")


def test_stress_and_length_marks_are_handled(phoneset):
    assert phoneset.split_ipa("ˈuː") == ([("uw", "uː")], "primary", [])
    assert phoneset.split_ipa("ˌɑː")[0] == [("aa", "ɑː")]
    # a long vowel we have no entry for: the length mark is dropped after the vowel is mapped
    assert phoneset.split_ipa("ɛː")[0] == [("eh", "ɛ")]


def test_one_espeak_phoneme_can_be_several_phones(phoneset):
    assert [p for p, _ in phoneset.split_ipa("ˈɔːɹ")[0]] == ["ao", "r"]
    assert [p for p, _ in phoneset.split_ipa("aɪɚ")[0]] == ["ay", "er"]
    # not in the table as a whole: split into the longest known symbols
    assert [p for p, _ in phoneset.split_ipa("ʃiə")[0]] == ["sh", "iy", "ax"]


def test_every_symbol_espeak_en_us_emits_is_mapped(phoneset):
    units = {u for word in phonemize_words(CORPUS, "en-us") for u in word}
    bare = {u.replace("ˈ", "").replace("ˌ", "") for u in units}
    assert len(bare) >= 55, f"corpus should exercise most of eSpeak's en-us phonemes, got {sorted(bare)}"
    unknown = {u: phoneset.split_ipa(u)[2] for u in bare if phoneset.split_ipa(u)[2]}
    assert unknown == {}
    # and every one of them is a direct entry of the table, not a guess by splitting
    assert sorted(bare - set(phoneset.ipa)) == []


def test_an_unmapped_symbol_is_reported_by_name_never_dropped(phoneset):
    parts, _, unknown = phoneset.split_ipa("ʘa")
    assert unknown == ["ʘ"]
    assert [p for p, _ in parts] == [phoneset.fallback, "ae"]
    script = parse("click")
    utt = build_utterance(script, [TimedSymbol("ʘ", 0.1, 0.2, 0)], phoneset, samples=__import__("numpy").zeros(0),
                          sample_rate=0, duration=0.3, voice="x", rate=175, pitch=50, backend="test")
    assert [p.phone for p in utt.phones] == ["sil", phoneset.fallback, "sil"]
    assert len(utt.warnings) == 1
    assert "U+0298 LATIN LETTER BILABIAL CLICK" in utt.warnings[0] and "'click'" in utt.warnings[0]


def test_running_text_has_no_warnings():
    rules = RuleBook.load()
    from expressive_speech.core import speak

    _, utt = speak(" ".join(CORPUS), Settings(), rules)
    assert utt.warnings == ()
    assert {p.phone for p in utt.phones} <= set(rules.phoneset.ids)
