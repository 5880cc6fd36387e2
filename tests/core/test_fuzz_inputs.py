"""Fuzz (hypothesis) of every timing-file reader and the tag parser: random and mutated TextGrid, Rhubarb TSV/JSON,
Moho .dat files and tagged text end in a documented error (a SpeechError) or in finite times; never a traceback."""

import json
import math
import os
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from expressive_speech.core import RuleBook, SpeechError, TagError, parse
from expressive_speech.core import timings_io as T

FUZZ = settings(max_examples=int(os.environ.get("FUZZ_EXAMPLES", "150")), deadline=None, suppress_health_check=[HealthCheck.too_slow])

_DIR = Path(tempfile.mkdtemp(prefix="es-fuzz-"))
_RULES = RuleBook.load()

# numbers a broken exporter or a typo writes
NUMBERS = st.sampled_from(["0", "0.1", "1.2", "-1", "-0.5", "nan", "NaN", "inf", "-inf", "Infinity", "1e999",
                           "-1e999", "100000", "900000000", "1" + "0" * 400, "9" * 5000, "1e-320", ".5", "5.",
                           "0x10", "1_000", "", "abc", '"', "<exists>", "3"])
WORDS = st.sampled_from(['"hello"', '"HH"', '"AH0"', '"sil"', '""', '"<eps>"', '"ʃ"', '"spn"', '"x""y"', "hello",
                         '"IntervalTier"', '"TextTier"', '"words"', '"phones"', "[", "]", "=", ":", "!", "?", "<", ">"])
TOKENS = st.one_of(NUMBERS, WORDS)


def _textgrid_seed() -> str:
    utt = T.load(_seed_tsv(), _RULES.phoneset, text="hello world")[1]
    return T.textgrid_text(utt, _RULES.phoneset)


def _seed_tsv() -> Path:
    path = _DIR / "seed.tsv"
    path.write_text("0.00\tX\n0.10\tA\n0.30\tD\n0.50\tF\n0.80\tX\n")
    return path


SEEDS = {
    ".TextGrid": None,  # filled lazily (needs the reader itself)
    ".tsv": "0.00\tX\n0.10\tA\n0.30\tD\n0.50\tF\n0.80\tX\n",
    ".dat": "MohoSwitch1\n1 rest\n3 AI\n6 MBP\n9 E\n12 rest\n",
    ".json": json.dumps({"metadata": {"duration": 1.0},
                         "mouthCues": [{"start": 0.0, "end": 0.2, "value": "X"}, {"start": 0.2, "end": 0.6,
                                                                                  "value": "D"}]}, indent=1),
}


def _seed(suffix: str) -> str:
    if SEEDS[suffix] is None:
        SEEDS[suffix] = _textgrid_seed()
    return SEEDS[suffix]


@st.composite
def mutated(draw, suffix: str) -> str:
    """The seed file of a format with a few of its lines or tokens replaced, deleted, doubled or cut."""
    lines = _seed(suffix).splitlines()
    for _ in range(draw(st.integers(1, 4))):
        if not lines:
            break
        i = draw(st.integers(0, len(lines) - 1))
        op = draw(st.sampled_from(["token", "token", "token", "delete", "double", "cut", "line"]))
        if op == "token":
            parts = lines[i].split() or [""]
            parts[draw(st.integers(0, len(parts) - 1))] = draw(TOKENS)
            lines[i] = " ".join(parts) if suffix != ".tsv" else "\t".join(parts)
        elif op == "delete":
            del lines[i]
        elif op == "double":
            lines.insert(i, lines[i])
        elif op == "cut":
            lines = lines[:i]
        else:
            lines[i] = draw(st.text(max_size=30))
    return "\n".join(lines) + draw(st.sampled_from(["\n", "", "\r\n"]))


def _check(suffix: str, content: str | bytes, text: str | None = "hi") -> None:
    path = _DIR / f"fuzz{suffix}"
    if isinstance(content, str):
        path.write_text(content, encoding="utf-8", errors="surrogatepass")
    else:
        path.write_bytes(content)
    try:
        timings = T.read_timings(path, _RULES.phoneset, 24.0)
        _, utt = T.load(path, _RULES.phoneset, text=text, fps=24.0)
    except SpeechError as exc:
        assert str(exc) and "\n" not in str(exc)
        return
    times = [t for _, _, s, e, _ in timings.phones for t in (s, e)] + [t for _, s, e in timings.words for t in (s, e)]
    times += [timings.duration, utt.duration] + [t for p in utt.phones for t in (p.start, p.end)]
    times += [t for w in utt.words for t in (w.start, w.end)]
    assert all(math.isfinite(t) and 0 <= t <= T.MAX_SECONDS + 1 for t in times), times


@pytest.mark.parametrize("suffix", [".TextGrid", ".tsv", ".dat", ".json"])
@FUZZ
@given(data=st.data())
def test_mutated_timing_files(suffix, data):
    _check(suffix, data.draw(mutated(suffix)))


@pytest.mark.parametrize("suffix", [".TextGrid", ".tsv", ".dat", ".json"])
@FUZZ
@given(content=st.one_of(st.text(max_size=200), st.binary(max_size=200)))
def test_random_timing_files(suffix, content):
    _check(suffix, content)


JSON_VALUES = st.recursive(
    st.one_of(st.none(), st.booleans(), st.floats(allow_nan=True, allow_infinity=True), st.integers(),
              st.integers(min_value=10 ** 300, max_value=10 ** 400), st.text(max_size=8),
              st.sampled_from(["A", "X", "D", "aa", "hh", "happy", "NaN"])),
    lambda kids: st.one_of(st.lists(kids, max_size=4),
                           st.dictionaries(st.sampled_from(["start", "end", "value", "phone", "text", "emotion",
                                                            "weight", "duration", "ipa"]), kids, max_size=5)),
    max_leaves=20)


@FUZZ
@given(key=st.sampled_from(["mouthCues", "phones", "words", "metadata", "duration"]),
       extra=st.sampled_from(["phones", "words", "metadata", "duration"]), a=JSON_VALUES, b=JSON_VALUES)
def test_structured_json(key, extra, a, b):
    doc = {key: a, extra: b}
    if key == "words":
        doc.setdefault("phones", [])
    _check(".json", json.dumps(doc, indent=1, allow_nan=True))


TAG_PIECES = st.sampled_from(["<", ">", "<<", ">>", "<happy>", "<sad*0.5>", "<angry*", "*", "1e999", "nan", "inf",
                              "<happy*nan>", "<happy*inf>", "<happy*1e999>", "<happy*-0>", "<neutral>", "< happy >",
                              "<surprised * 0.8>", "<HAPPY>", "<hapy>", "<>", "Hi", " ", "Susie", "\n", "\t", "é",
                              "I <<3 you", "0.5", "\x00", "\u200b", "<happy*0.5e1>"])


@FUZZ
@given(pieces=st.lists(TAG_PIECES, max_size=12))
def test_tag_parser_on_mutated_text(pieces):
    text = "".join(pieces)
    try:
        script = parse(text)
    except TagError as exc:
        assert 0 <= exc.position <= max(len(text), 1) and "\n" not in str(exc)
        return
    for w in script.words:
        assert math.isfinite(w.weight) and 0 <= w.weight <= 1
        assert script.text[w.start:w.end] == w.text


@FUZZ
@given(pieces=st.lists(TAG_PIECES, max_size=8), suffix=st.sampled_from([".TextGrid", ".tsv", ".dat", ".json"]))
def test_typed_text_with_a_timing_file(pieces, suffix):
    _check(suffix, _seed(suffix), text="".join(pieces) or None)
