"""Timing files: TextGrid (long, short, MFA), Rhubarb TSV/JSON, Moho .dat; round trips; errors with line numbers."""

import json

import pytest

from expressive_speech.core import RuleBook, Settings, animate, perform, speak
from expressive_speech.core import timings_io as T


@pytest.fixture(scope="module")
def rules():
    return RuleBook.load()


@pytest.fixture(scope="module")
def spoken(rules):
    script, utt = speak("<happy>Hello brave new world, <sad*0.5>soon", Settings(), rules)
    return script, utt, animate(script, utt, Settings(), rules)


MFA_SHORT = '''File type = "ooTextFile"
Object class = "TextGrid"

0
1.2
<exists>
2
"IntervalTier"
"words"
0
1.2
3
0
0.1
""
0.1
0.6
"hello"
0.6
1.2
"world"
"IntervalTier"
"phones"
0
1.2
9
0
0.1
"sil"
0.1
0.2
"HH"
0.2
0.3
"AH0"
0.3
0.4
"L"
0.4
0.6
"OW1"
0.6
0.7
"W"
0.7
0.9
"ER1"
0.9
1.0
"L"
1.0
1.2
"D"
'''


def test_mfa_short_textgrid_with_arpabet_stress(rules, tmp_path):
    path = tmp_path / "mfa.TextGrid"
    path.write_text(MFA_SHORT)
    script, utt = T.load(path, rules.phoneset)
    assert script.text == "hello world"
    assert [(p.phone, p.stress) for p in utt.phones][:5] == [("sil", None), ("hh", None), ("ah", None),
                                                              ("l", None), ("ow", "primary")]
    assert [(w.text, w.start, w.end) for w in utt.words] == [("hello", 0.1, 0.6), ("world", 0.6, 1.2)]
    assert [p.word for p in utt.phones] == [None, 0, 0, 0, 0, 1, 1, 1, 1]


def test_textgrid_round_trip_long_format(spoken, rules, tmp_path):
    script, utt, perf = spoken
    path = T.write_timings(perf, tmp_path / "line.TextGrid", phoneset=rules.phoneset)
    assert "intervals [1]:" in path.read_text()
    back_script, back = T.load(path, rules.phoneset, text=script.source)
    assert [p.phone for p in back.phones] == [p.phone for p in utt.phones]
    assert [p.stress for p in back.phones if p.stress] == [p.stress for p in utt.phones if p.stress]
    for a, b in zip(back.phones, utt.phones):
        assert a.start == pytest.approx(b.start, abs=1e-9) and a.end == pytest.approx(b.end, abs=1e-9)
    assert [t for w in back.words for t in (w.start, w.end)] == pytest.approx(
        [t for w in utt.words for t in (w.start, w.end)])
    assert back_script.words[-1].emotion == "sad"


def test_json_round_trip_keeps_words_and_emotions(spoken, rules, tmp_path):
    _, utt, perf = spoken
    path = T.write_timings(perf, tmp_path / "animation.json")
    script, back = T.load(path, rules.phoneset)
    assert [(w.text, w.emotion, w.weight) for w in script.words] == [(w.text, w.emotion, w.weight)
                                                                     for w in perf.script.words]
    assert [p.phone for p in back.phones] == [p.phone for p in utt.phones]


def test_moho_round_trip(spoken, rules, tmp_path):
    _, utt, perf = spoken
    path = T.write_timings(utt, tmp_path / "line.dat", fps=24)
    text = path.read_text().splitlines()
    assert text[0] == "MohoSwitch1" and text[-1].endswith(" rest")
    _, back = T.load(path, rules.phoneset, fps=24)
    again = T.moho_text(back, 24)
    assert again == path.read_text()


def test_rhubarb_tsv_and_json_become_mouth_shapes(rules, tmp_path):
    tsv = tmp_path / "cues.tsv"
    tsv.write_text("0.00\tX\n0.20\tA\n0.35\tD\n0.60\tF\n0.80\tX\n")
    script, utt = T.load(tsv, rules.phoneset, text="<happy>boo")
    assert [p.phone for p in utt.phones] == ["sil", "m", "aa", "uw"]  # the closing X marks the end
    assert utt.words[0].start == pytest.approx(0.2) and utt.words[0].end == pytest.approx(0.8)
    doc = {"metadata": {"duration": 1.0},
           "mouthCues": [{"start": 0.0, "end": 0.2, "value": "X"}, {"start": 0.2, "end": 0.35, "value": "A"},
                         {"start": 0.35, "end": 0.6, "value": "D"}, {"start": 0.6, "end": 1.0, "value": "X"}]}
    js = tmp_path / "cues.json"
    js.write_text(json.dumps(doc, indent=2))
    p = perform("<surprised>ma", Settings(timings=str(js)))
    assert [x.phone for x in p.utterance.phones] == ["sil", "m", "aa", "sil"] and p.utterance.duration == 1.0
    assert set(T.RHUBARB_SHAPES) == set("ABCDEFGHX")


@pytest.mark.parametrize("name, content, needle", [
    ("a.TextGrid", 'File type = "ooTextFile"\nObject class = "TextGrid"\n\nxmin = 0\nxmax = oops\n', "line 5"),
    ("b.TextGrid", 'File type = "ooTextFile"\nObject class = "Pitch"\n', "line 2"),
    ("c.TextGrid", MFA_SHORT.replace('0.3\n0.4\n"L"', '0.3\n0.25\n"L"'), "line 36: interval ends"),
    ("d.tsv", "0.00\tX\n0.10\tQ\n", "line 2: unknown Rhubarb mouth shape 'Q'"),
    ("e.tsv", "0.00\tX\nzero\tA\n", "line 2: time 'zero' is not a number"),
    ("f.json", '{\n "mouthCues": [\n  {"start": 0, "end": 1, "value": "A"},\n  {"start": 1}\n ]\n}', "line 4"),
    ("g.json", '{\n "mouthCues": [\n', "line 3: invalid JSON"),
    ("h.dat", "MohoSwitch1\n1 rest\n5 AI\nx MBP\n", "line 4"),
    ("i.dat", "MohoSwitch1\n1 rest\n5 XYZ\n", "line 3: unknown phoneme 'XYZ'"),
    ("j.dat", "Moho\n", "line 1"),
])
def test_malformed_files_name_the_line(rules, tmp_path, name, content, needle):
    path = tmp_path / name
    path.write_text(content)
    with pytest.raises(T.TimingsError, match=needle.replace("(", r"\(")):
        T.load(path, rules.phoneset, text="hi")


def test_unknown_extension_and_missing_file(rules, tmp_path):
    with pytest.raises(T.TimingsError, match="does not exist"):
        T.read_timings(tmp_path / "none.TextGrid", rules.phoneset)
    (tmp_path / "x.srt").write_text("1")
    with pytest.raises(T.TimingsError, match="unknown timing file type"):
        T.read_timings(tmp_path / "x.srt", rules.phoneset)


# issue 12 item 9: absurd or non-finite times are one error with the file and line, never a traceback
@pytest.mark.parametrize("name, content, needle", [
    ("k.dat", "MohoSwitch1\n1 rest\n900000000 AI\n", "line 3: frame 900000000"),
    ("l.dat", "MohoSwitch1\n1 rest\n" + "9" * 5000 + " AI\n", "line 3: frame 9999"),
    ("m.TextGrid", MFA_SHORT.replace("\n0\n1.2\n<exists>", "\n0\n100000\n<exists>"), "line 5: xmax 100000"),
    ("n.TextGrid", MFA_SHORT.replace('0.1\n0.6\n"hello"', '0.1\n1e999\n"hello"'), "line 17: interval xmax inf"),
    ("o.TextGrid", MFA_SHORT.replace("<exists>\n2\n", "<exists>\n1e999\n"), "line 7: the number of tiers"),
    ("p.tsv", "0.00\tX\nnan\tA\n", "line 2: time nan"),
    ("q.tsv", "0.00\tX\ninf\tA\n", "line 2: time inf"),
    ("r.tsv", "0.00\tX\n1e999\tA\n", "line 2: time inf"),
    ("s.json", '{\n "mouthCues": [\n  {"start": 0, "end": NaN, "value": "A"}\n ]\n}', "line 3: end nan"),
    ("t.json", '{\n "mouthCues": [\n  {"start": 0, "end": 1e999, "value": "A"}\n ]\n}', "line 3: end inf"),
    ("u.json", '{"mouthCues": [{"start": 0, "end": 1' + "0" * 400 + ', "value": "A"}]}', "line 1"),
    ("v.json", '{"mouthCues": [{"start": 0, "end": 1, "value": "A"}], "metadata": {"duration": "x"}}', "duration"),
    ("w.json", '{"phones": 5}', "'phones' must be a list"),
    ("x.json", '{"phones": [{"phone": "aa", "start": 0, "end": Infinity}]}', "line 1: end inf"),
    ("y.json", "[" * 100000, "line 1"),
    ("z.json", '{"mouthCues": [{"start": ' + "9" * 5000 + '}]}', "line 1: invalid JSON"),
])
def test_absurd_times_are_one_error_with_the_line(rules, tmp_path, name, content, needle):
    path = tmp_path / name
    path.write_text(content)
    with pytest.raises(T.TimingsError, match=needle.replace("(", r"\(")) as err:
        T.load(path, rules.phoneset, text="hi")
    assert name in str(err.value)


WORDS_ONLY = MFA_SHORT.split('"IntervalTier"\n"phones"')[0].replace("<exists>\n2\n", "<exists>\n1\n")


def test_words_only_textgrid_pronounces_each_word_in_its_span(rules, tmp_path):
    # issue 12 item 10: no phone tier → each word's phones, within the word's time, and a warning saying so
    path = tmp_path / "words.TextGrid"
    path.write_text(WORDS_ONLY)
    script, utt = T.load(path, rules.phoneset)
    spoken = [p for p in utt.phones if p.phone != "sil"]
    assert [p.phone for p in spoken][0] == "hh" and {"l", "w"} <= {p.phone for p in spoken}
    for p in spoken:
        word = utt.words[p.word]
        assert word.start - 1e-9 <= p.start < p.end <= word.end + 1e-9
    assert spoken[0].start == pytest.approx(0.1) and spoken[-1].end == pytest.approx(1.2)
    assert any("no phones" in w for w in utt.warnings)
    p = perform("hello world", Settings(timings=str(path)))
    assert p.tracks.channels and any("no phones" in w for w in p.warnings)


def test_typed_text_that_is_not_the_files_words_warns(rules, tmp_path):
    path = tmp_path / "mfa.TextGrid"
    path.write_text(MFA_SHORT)
    _, utt = T.load(path, rules.phoneset, text="hello world")
    assert not any("does not match" in w for w in utt.warnings)
    _, utt = T.load(path, rules.phoneset, text="<happy>goodbye world")
    (warning,) = [w for w in utt.warnings if "does not match" in w]
    assert "'goodbye'" in warning and "'hello'" in warning and "1 of 2" in warning
