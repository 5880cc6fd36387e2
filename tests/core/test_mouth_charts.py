"""2D mouth charts say what their users expect: `rhubarb` shows Rhubarb Lip Sync's documented shape for every
phone of its table (rhubarb/src/animation/animationRules.cpp, getShapeSets), `preston_blair` Papagayo's mouth
(phonemes_preston_blair.py, phoneme_conversion); the [phones] table of a rig preset is validated like the rest."""

import numpy as np
import pytest

from expressive_speech.core import RuleError, Settings, load_rig, perform, rig_from_data

FPS = 30.0
# one word per phone: the line is that word (eSpeak en-us pronunciations)
WORDS = {
    "aa": "spa", "ae": "cat", "ah": "cut", "ao": "law", "aw": "cow", "ay": "eye", "eh": "bed", "er": "bird",
    "ey": "day", "ih": "bit", "iy": "see", "ow": "go", "oy": "boy", "uh": "book", "uw": "two",
    "b": "ebb", "p": "up", "m": "me", "t": "tea", "d": "dee", "k": "key", "g": "geese", "ch": "cheese",
    "jh": "jeep", "f": "fee", "v": "veal", "th": "thin", "dh": "this", "s": "see", "z": "zeal", "sh": "she",
    "zh": "measure", "n": "knee", "ng": "sing", "l": "lee", "r": "read", "y": "yes", "w": "we", "hh": "he",
}
ANY = "ABCDEFGHX"
# Rhubarb's getShapeSets(): one set per segment (diphthongs 60 % / 40 %); a set = any of these shapes (Rhubarb picks
# the one closest to the neighbours). Plosives: the occlusion's set (the release is "any" / "any open").
# Vowels with a duration rule take their short form (eSpeak's are shorter than 0.2 s).
RHUBARB = {
    "ao": ["E"], "aa": ["D"], "iy": ["B"], "uw": ["F"], "eh": ["C"], "ih": ["B"], "uh": ["F"], "ah": ["C"],
    "ae": ["C"], "ey": ["C", "B"], "ay": ["CD", "B"], "ow": ["E", "F"], "aw": ["CD", "E"], "oy": ["E", "B"],
    "er": ["E"], "b": ["A"], "p": ["A"], "m": ["A"], "t": ["BF"], "d": ["BF"], "k": ["BCEFH"], "g": ["BCEFH"],
    "ch": ["BF"], "jh": ["BF"], "f": ["G"], "v": ["G"], "th": ["BF"], "dh": ["BF"], "s": ["BF"], "z": ["BF"],
    "sh": ["BF"], "zh": ["BF"], "hh": [ANY], "n": ["BCFH"], "ng": ["BCEF"], "l": ["H"], "r": ["BEF"],
    "y": ["BCF"], "w": ["F"],
}
# Papagayo's CMU → Preston Blair dictionary: one mouth per phone
PAPAGAYO = {**{p: "AI" for p in "aa ae ah ay ih".split()}, **{p: "E" for p in "eh er ey iy".split()},
            **{p: "O" for p in "ao aw ow".split()}, "uh": "U", "uw": "U", "oy": "WQ", "w": "WQ", "l": "L",
            "b": "MBP", "m": "MBP", "p": "MBP", "f": "FV", "v": "FV"}
PAPAGAYO.update({p: "etc" for p in WORDS if p not in PAPAGAYO})
# the shapes the old linear map showed instead (issue 11): each must now be the documented one
ISSUE_11 = {"ae": "C", "ao": "E", "l": "H", "dh": "B", "oy": "EB"}


def shown(perf, phone: str) -> list[str]:
    """The dominant key at the centre of each segment of the phone's longest occurrence in the line."""
    occ = max((p for p in perf.utterance.phones if p.phone == phone), key=lambda p: p.end - p.start, default=None)
    assert occ is not None, f"{phone!r} not spoken in {WORDS[phone]!r}: {[p.phone for p in perf.utterance.phones]}"
    segments = perf.rig.phones.get(phone) or perf.mouth[perf.utterance.phones.index(occ)].segments
    tracks, names = perf.tracks, list(perf.tracks.channels)
    out, at = [], 0.0
    for seg in segments:
        t = occ.start + (at + seg.fraction / 2) * (occ.end - occ.start)
        at += seg.fraction
        values = [float(tracks.evaluate(k, [t * FPS])[0]) for k in names]
        out.append(names[int(np.argmax(values))] if max(values) > 0.2 else "X")
    return out


@pytest.fixture(scope="module", params=["rhubarb", "preston_blair"])
def lines(request):
    chart = request.param
    return chart, {p: perform(w, Settings.make(rig=chart, backend="espeak", fps=FPS)) for p, w in WORDS.items()}


def test_every_phone_shows_the_chart_s_documented_shape(lines):
    chart, perfs = lines
    wrong = {}
    for phone, perf in perfs.items():
        got = shown(perf, phone)
        if chart == "rhubarb":
            want = RHUBARB[phone]
            ok = len(got) == len(want) and all(g in w for g, w in zip(got, want))
        else:
            want = [PAPAGAYO[phone]]
            ok = set(got) == set(want)
        if not ok:
            wrong[phone] = (WORDS[phone], got, want)
    assert not wrong, wrong


def test_the_shapes_issue_11_found_wrong_are_the_documented_ones(lines):
    chart, perfs = lines
    if chart != "rhubarb":
        pytest.skip("issue 11 lists Rhubarb's")
    for phone, want in ISSUE_11.items():
        assert "".join(shown(perfs[phone], phone)) == want, phone


def test_lip_closures_hold_over_the_whole_phone(lines):
    chart, perfs = lines
    closed = "A" if chart == "rhubarb" else "MBP"
    perf = perfs["m"]
    m = next(p for p in perf.utterance.phones if p.phone == "m")
    inner = np.linspace(m.start, m.end, 7)[1:-1] * FPS  # not only its centre
    names = list(perf.tracks.channels)
    values = np.stack([perf.tracks.evaluate(k, inner) for k in names], axis=1)
    assert all(names[i] == closed for i in values.argmax(axis=1))


def test_3d_rigs_have_no_phone_table():
    for name in ("facegen", "arkit", "oculus", "vrchat", "vrm1", "vrm0", "mpfb", "vroid"):
        assert load_rig(name).phones == {}, name


def test_the_table_keeps_to_the_chart_when_bound_to_a_mesh():
    rig = load_rig("rhubarb")
    bound = rig.bind(["Head:" + k for k in rig.keys])
    assert bound.keys == tuple("Head:" + k for k in rig.keys)
    for phone, segments in rig.phones.items():
        for a, b in zip(segments, bound.phones[phone]):
            assert a.fraction == b.fraction and np.array_equal(a.weights, b.weights)
    # a mesh without the H drawing: l drives nothing there instead of another shape
    partial = rig.bind([k for k in rig.keys if k != "H"])
    assert "H" not in partial.keys and not partial.phones["l"][0].weights.any()


BASE = {"shapes": {"aah": "open", "bmp": "closed"}}


@pytest.mark.parametrize("phones, needle", [
    ({"qq": "open"}, "'qq'"),                                       # unknown phone
    ({"sil": "open"}, "silence"),                                   # the rest mouth is not a phone's shape
    ({"ae": "wide"}, "unknown shape 'wide'"),                       # not a key of the preset
    ({"ae": {"open": 1.5}}, "[0, 1]"),
    ({"ae": 3}, "expected a shape-key name"),
    ({"oy": [{"shapes": "open", "fraction": 0.6}, {"shapes": "closed", "fraction": 0.6}]}, "add up to 1"),
    ({"oy": [{"shapes": "open", "fraction": 1.0, "ease": 1}]}, "ease"),
    ({"oy": []}, "at least one segment"),
    ({"ae": "open", "AE": "closed"}, "twice"),
])
def test_a_bad_phone_table_names_file_and_key(phones, needle):
    with pytest.raises(RuleError) as err:
        rig_from_data({**BASE, "phones": phones}, "chart.toml", "chart")
    text = str(err.value)
    assert "chart.toml" in text and needle in text, text
    assert next(iter(phones)) in text or "[" in text, text


def test_a_phone_table_accepts_aliases_blends_and_transitions():
    rig = rig_from_data({**BASE, "phones": {"ee": {"open": 0.5, "closed": 0.5},
                                            "oy": [{"shapes": "open", "fraction": 0.6},
                                                   {"shapes": "closed", "fraction": 0.4}]}}, "chart.toml", "chart")
    assert set(rig.phones) == {"iy", "oy"}
    assert rig.phones["iy"][0].weights.tolist() == [0.5, 0.5]
    assert [s.fraction for s in rig.phones["oy"]] == [0.6, 0.4]
