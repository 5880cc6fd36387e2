"""English first pass: PocketSphinx 5 forced alignment (its bundled US-English model and CMUdict) → timed phones."""

from __future__ import annotations

import bisect
import itertools
import os
import re
import tempfile
import threading
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..errors import BackendError
from ..phonemes import PhoneSet
from ..script import Script
from .connected import with_weak_forms

RATE = 16000
FRAME = 0.01            # s: PocketSphinx's frame step
# s of quiet added before and after the audio: a recording that starts with its first word (or a breath) still
# gets the leading silence the model expects, so the first word is not stretched back to the file's start (0.15 s
# is 9 % fewer frames on a 3 s line, but after the pauses and weak forms the tuning speakers' onset p90 rose 31.8 →
# 32.8 ms and boundaries within 20 ms fell 86.4 → 86.0 %)
PAD = 0.3
# s added to every boundary: a frame's analysis window is centred 12.5 ms past its start; on the tuning speakers
# PocketSphinx's boundaries came out 7.5 ms early (median) against hand labels
OFFSET = 0.0075
# the peak level every recording is scaled to for the decoder (−6 dBFS; on the human set 0.25–0.9 align alike)
PEAK = 0.5
DITHER = 4.0 / 32767    # rms of the noise added to it (4 steps of 16-bit audio; 1–8 align clean files alike)
SPHINX_PHONES = frozenset("aa ae ah ao aw ay b ch d dh eh er ey f g hh ih iy jh k l m n ng ow oy p r s sh t th "
                          "uh uw v w y z zh".split())
# our phone ids PocketSphinx's model lacks → the nearest of its own (by mouth and sound); "q" is dropped
NEAREST = {"ax": "ah", "ix": "ih", "dx": "t", "x": "hh", "yy": "uw", "oe": "er", "oeh": "er", "uu": "uw",
           "ny": "n", "ly": "l", "bh": "b", "hy": "hh", "ky": "k", "rr": "r", "rh": "r"}
# Gaussians scored per senone (the model's default 4): 5 places the human set's phone boundaries better (within
# 20 ms after the refinement: +0.3 points tuning, +1.0 check); 8 gains little more for ~20 % more decoding time
TOPN = 5
# pronunciations offered per token, the dictionary's and reduced variants; the acoustic model picks one (human
# set: viseme agreement +0.6 points on the tuning and the check speakers)
MAX_VARIANTS = 8
SEED = "expressive_speech_seed"  # the one word of the dictionary file the decoder starts from
_TOKEN = re.compile(r"[a-z0-9]+(?:'[a-z0-9]+)*'?")
_lock = threading.RLock()
_state: dict[str, object] = {}


@dataclass(frozen=True)
class Segment:
    """A timed unit of the first pass: a phone id ('sil' between words) and the script word it belongs to."""

    phone: str
    start: float
    end: float
    word: int | None


@dataclass(frozen=True)
class FirstPass:
    """PocketSphinx's alignment: contiguous segments, each aligned word's acoustic score per frame and the
    stretches it filled with silence (start, end, score per frame); scores in log base 1.0001, ≤ 0."""

    segments: list[Segment]
    scores: dict[int, float]
    silences: list[tuple[float, float, float]]


def available() -> bool:
    """True when PocketSphinx and its bundled English model can be imported."""
    try:
        import pocketsphinx  # noqa: F401
    except ImportError:
        return False
    return True


def handles(language: str | None) -> bool:
    """English recordings (``en``, ``en-us``, ``en-gb`` …) go through PocketSphinx when it is installed."""
    lang = (language or "en-us").lower()
    return (lang == "en" or lang.startswith("en-") or lang.startswith("en_")) and available()


def _model_dir() -> str:
    import pocketsphinx

    return pocketsphinx.get_model_path("en-us")


def _lines() -> list[str]:
    """CMUdict's lines as PocketSphinx ships them (sorted by word): read once, parsed only where looked up."""
    with _lock:
        lines = _state.get("lines")
        if lines is None:
            with open(os.path.join(_model_dir(), "cmudict-en-us.dict"), encoding="utf-8") as f:
                lines = f.read().splitlines()
            _state["lines"] = lines
        return lines  # type: ignore[return-value]


def _head(line: str) -> str:
    return line.split(" ", 1)[0].split("(", 1)[0]


def lookup(word: str) -> list[tuple[str, ...]]:
    """CMUdict's pronunciations of ``word`` (lowercase ARPAbet), the main one first; [] when it lacks the word.
    A binary search of the sorted file: no 135 000-entry dictionary is built (start-up 0.8 s → 0.03 s)."""
    lines = _lines()
    k = bisect.bisect_left(lines, word, key=_head)
    out = []
    while k < len(lines) and _head(lines[k]) == word:
        out.append(tuple(lines[k].partition(" ")[2].lower().split()))
        k += 1
    return out


def tokens(script: Script) -> list[tuple[str, int]]:
    """The dictionary tokens of the script's words: (token, word index); "test-run" is two tokens of one word."""
    out = []
    for i, w in enumerate(script.words):
        text = w.text.lower().replace("\u2019", "'").replace("\u2018", "'")
        for tok in _TOKEN.findall(text):
            out.append((tok.rstrip("'") if tok.endswith("'") and not lookup(tok[:-1] + "'") else tok, i))
    return out


def espeak_pronunciation(token: str, phoneset: PhoneSet) -> tuple[str, ...]:
    """A word CMUdict lacks, pronounced by eSpeak NG (en-us) and mapped to PocketSphinx's phones."""
    from ..speech.phonemize import phonemize_words

    units = phonemize_words([token], "en-us")[0]
    out: list[str] = []
    for unit in units:
        parts, _, _ = phoneset.split_ipa(unit)
        for phone, _ in parts:
            phone = NEAREST.get(phone, phone)
            if phone in SPHINX_PHONES:
                out.append(phone)
    return tuple(out)


def pronunciations(token: str, phoneset: PhoneSet) -> list[tuple[str, ...]]:
    """CMUdict's pronunciations of ``token``, else eSpeak's (empty when neither can say it)."""
    prons = lookup(token)
    if prons:
        return prons
    pron = espeak_pronunciation(token, phoneset)
    return [pron] if pron else []


def reduced_variants(prons: Sequence[tuple[str, ...]], cap: int = MAX_VARIANTS) -> list[tuple[str, ...]]:
    """The pronunciations with their reduced vowels as alternates: any ``ah`` said as ``ih`` (CMUdict writes
    most unstressed vowels as AH; speakers often say a high schwa, TIMIT's ix), at most ``cap`` in all."""
    out = list(prons)
    for pron in prons:
        idx = [k for k, p in enumerate(pron) if p == "ah"]
        for r in range(1, len(idx) + 1):
            for sub in itertools.combinations(idx, r):
                if len(out) >= cap:
                    return out
                alt = tuple("ih" if k in sub else p for k, p in enumerate(pron))
                if alt not in out:
                    out.append(alt)
    return out


def _decoder():
    """One PocketSphinx decoder per process: its model, no language model, words added as transcripts need them."""
    dec = _state.get("decoder")
    if dec is None:
        from pocketsphinx import Decoder

        fd, seed = tempfile.mkstemp(suffix=".dict", prefix="expressive-speech-")
        with os.fdopen(fd, "w") as f:   # the decoder wants a dictionary file to start from
            f.write(f"{SEED} AH\n")
        try:
            dec = Decoder(hmm=os.path.join(_model_dir(), "en-us"), dict=seed, lm=None, samprate=RATE,
                          bestpath=False, topn=TOPN, loglevel="FATAL")
        except RuntimeError as exc:
            raise BackendError(f"PocketSphinx could not load its English model: {exc}") from None
        finally:
            os.unlink(seed)
        _state["decoder"] = dec
        _state["words"] = {}
    return dec


def _register(dec, token: str, prons: Sequence[tuple[str, ...]]) -> str:
    """The decoder's name for ``token`` with these pronunciations (alternates as ``name(2)`` …)."""
    known: dict = _state["words"]  # type: ignore[assignment]
    key = tuple(prons)
    name = known.get((token, key))
    if name is None:
        safe = token if re.fullmatch(r"[a-z0-9']+", token) else "w"
        name = safe if safe not in {n for n in known.values()} else f"{safe}_{len(known)}"
        for k, pron in enumerate(prons):
            dec.add_word(name if k == 0 else f"{name}({k + 1})", " ".join(p.upper() for p in pron),
                         k == len(prons) - 1)
        known[(token, key)] = name
    return name


def pcm16(samples: np.ndarray, sample_rate: int, pad: float = 0.0) -> bytes:
    """Mono float samples at any rate → 16 kHz 16-bit PCM bytes for the decoder, peaks at PEAK, ``pad`` s of quiet
    each side (noise at the level of the recording's quietest frames)."""
    from .features import resample

    x = np.asarray(samples, np.float32)
    if sample_rate != RATE:
        x = resample(x, sample_rate, RATE)
    if x.size:
        # the decoder's front end is not level-blind: a take recorded 40 dB down lost words (5 of 692 of zero
        # length) and a third of its boundaries within 20 ms; scaled to one peak level, it aligns as loud takes do
        x = x * np.float32(PEAK / max(float(np.max(np.abs(x))), 1e-6))
    if pad > 0 and x.size:
        hop = 160
        n = x.size // hop
        rms = np.sqrt(np.mean(x[:n * hop].reshape(n, hop).astype(np.float64) ** 2, axis=1)) if n else np.ones(1)
        level = max(float(np.percentile(rms, 5)), 1e-4)
        k = int(round(pad * RATE))
        rng = np.random.default_rng(0)
        x = np.concatenate([rng.normal(0.0, level, k), x, rng.normal(0.0, level, k)]).astype(np.float32)
    # a little noise of its own (the same every run): stretches of digital silence (a take 45 dB down rounds its
    # pauses to exact zeros) left the decoder with no path for 4 of the human set's 80 files
    x = x + np.random.default_rng(1).normal(0.0, DITHER, x.size).astype(np.float32)
    return (np.clip(x, -1.0, 1.0) * 32767.0).astype("<i2").tobytes()


def _run(dec, data: bytes) -> None:
    dec.start_utt()
    dec.process_raw(data, full_utt=True)
    dec.end_utt()


def first_pass(samples: np.ndarray, sample_rate: int, script: Script, phoneset: PhoneSet,
               variants: dict[str, list[tuple[str, ...]]] | None = None, duration: float | None = None
               ) -> FirstPass | None:
    """PocketSphinx's forced alignment of the script's words over the whole audio. None when the decoder finds
    no path (a transcript with more to say than the audio holds, or nothing like it).

    ``variants``: pronunciations to offer for a token instead of the dictionary's (and their reductions);
    ``duration``: of the original audio when ``samples`` is a resampled copy (segments end there)."""
    toks = tokens(script)
    if not toks:
        return None
    data = pcm16(samples, sample_rate, PAD)
    if duration is None:
        duration = np.asarray(samples).size / sample_rate
    with _lock:
        dec = _decoder()
        # a fresh front end each line: its state (the noise estimate among it) carried over from the line before,
        # so the same line aligned after other ones moved a few boundaries (4 of 689 segments on 20 human lines),
        # and a batch's bytes depended on which lines a worker had before
        dec.reinit_feat()
        names = []
        kept = []
        said: dict[int, tuple[str, ...]] = {}     # a word's first pronunciation: for one the decoder leaves no time
        for tok, w in toks:
            prons = (variants or {}).get(tok) or reduced_variants(with_weak_forms(pronunciations(tok, phoneset), tok))
            if prons:
                names.append(_register(dec, tok, prons))
                kept.append(w)
                said.setdefault(w, prons[0])
        if not names:
            return None
        try:
            dec.set_align_text(" ".join(names))
            _run(dec, data)
            dec.set_alignment()
            _run(dec, data)
            alignment = dec.get_alignment()
        except RuntimeError:
            return None
        if alignment is None:
            return None
        segs: list[Segment] = []
        scores: dict[int, list[float]] = {}
        silences: list[tuple[float, float, float]] = []
        k = 0
        for entry in alignment:
            name = re.sub(r"\(\d+\)$", "", entry.name)
            filler = name.startswith("<") or name.startswith("[") or name.startswith("+")
            word = None if filler or k >= len(kept) else kept[k]
            if word is not None:
                s = scores.setdefault(word, [0.0, 0.0])
                s[0] += entry.score
                s[1] += entry.duration
                k += 1
            elif entry.duration > 0:
                a = min(max(entry.start * FRAME - PAD + OFFSET, 0.0), duration)
                b = min(max((entry.start + entry.duration) * FRAME - PAD + OFFSET, 0.0), duration)
                if b > a:
                    silences.append((a, b, entry.score / entry.duration))
            for ph in entry:
                lab = "sil" if word is None else ph.name.lower()
                a, b = ph.start * FRAME - PAD + OFFSET, (ph.start + ph.duration) * FRAME - PAD + OFFSET
                segs.append(Segment(lab, min(max(a, 0.0), duration), min(max(b, 0.0), duration), word))
        if k != len(kept):
            return None
    segs = _every_word_timed(_contiguous(segs, duration), said)
    return FirstPass(segs, {w: s / max(n, 1.0) for w, (s, n) in scores.items()}, silences)


def _every_word_timed(segs: list[Segment], said: dict[int, tuple[str, ...]]) -> list[Segment]:
    """A word the decoder gave no time (placed in the padding past the audio's end, or in no frames at all) gets
    its first pronunciation's phones, evenly, in the half of the segment next to its neighbour: the silence after
    the word before (else that word's last phone), for a first word the silence before the word after (else its
    first phone). Every word then has phones and a duration; the refinement places them."""
    have = {s.word for s in segs if s.word is not None}
    for w in sorted(set(said) - have):
        prev = [k for k, s in enumerate(segs) if s.word is not None and s.word < w]
        nxt = [k for k, s in enumerate(segs) if s.word is not None and s.word > w]
        if prev:
            k = prev[-1] + 1 if prev[-1] + 1 < len(segs) and segs[prev[-1] + 1].phone == "sil" else prev[-1]
            later = k == prev[-1]           # the word takes the host's later half
        elif nxt:
            k = nxt[0] - 1 if nxt[0] > 0 and segs[nxt[0] - 1].phone == "sil" else nxt[0]
            later = k != nxt[0]
        else:
            continue
        host = segs[k]
        mid = (host.start + host.end) / 2
        a, b = (mid, host.end) if later else (host.start, mid)
        cut = np.linspace(a, b, len(said[w]) + 1)
        new = [Segment(ph, float(x), float(y), w) for ph, x, y in zip(said[w], cut[:-1], cut[1:])]
        if later:
            segs[k:k + 1] = [Segment(host.phone, host.start, mid, host.word)] + new
        else:
            segs[k:k + 1] = new + [Segment(host.phone, mid, host.end, host.word)]
    return segs


def _contiguous(segs: list[Segment], duration: float) -> list[Segment]:
    """Gaps become silence, neighbouring silences merge, the last segment reaches the end of the audio."""
    out: list[Segment] = []
    cursor = 0.0
    for s in segs:
        start = max(s.start, cursor)
        if start > cursor + 1e-9:
            out.append(Segment("sil", cursor, start, None))
        end = min(max(s.end, start), duration)
        if end <= start:
            continue
        if s.phone == "sil" and out and out[-1].phone == "sil":
            out[-1] = Segment("sil", out[-1].start, end, None)
        else:
            out.append(Segment(s.phone, start, end, s.word if s.phone != "sil" else None))
        cursor = end
    if cursor < duration - 1e-9:
        if out and out[-1].phone == "sil":
            out[-1] = Segment("sil", out[-1].start, duration, None)
        else:
            out.append(Segment("sil", cursor, duration, None))
    return out
