"""Upper face and eyes from the speech: brow raises at stresses and questions, head nods, blinks, gaze.

Everything is a sum of eased pulses (rise, hold, fall) keyed at the pulses' corners; the rules are
rules/gestures.toml (:mod:`.gesture_rules`)."""

from __future__ import annotations

import zlib
from bisect import bisect_left, bisect_right
from dataclasses import dataclass
from functools import lru_cache
from typing import Sequence

import numpy as np

from .gesture_rules import GESTURE_CHANNELS, HEAD_AXES, GestureRules
from .script import Script
from .visemes import MouthTrack

CLOSURE_PHONES = frozenset({"b", "m", "p"})
OWN_ENGINES = ("espeak", "silent")  # backends whose phones carry the engine's own stress marks
# a blink: lids close in ~80 ms, hold briefly, open in ~150 ms (seconds from the blink's moment)
BLINK_SHAPE = ((-0.05, 0.0), (0.03, 1.0), (0.07, 1.0), (0.22, 0.0))
_CH = {name: i for i, name in enumerate(GESTURE_CHANNELS + HEAD_AXES)}


@dataclass(frozen=True)
class Pulse:
    """Rise t0→t1, hold to t2, fall to t3, by ``amount`` on ``channel``."""

    channel: str
    t0: float
    t1: float
    t2: float
    t3: float
    amount: float

    def at(self, t: np.ndarray) -> np.ndarray:
        up = np.clip((t - self.t0) / max(self.t1 - self.t0, 1e-9), 0.0, 1.0)
        down = np.clip((t - self.t2) / max(self.t3 - self.t2, 1e-9), 0.0, 1.0)
        ease = lambda u: 0.5 - 0.5 * np.cos(np.pi * u)  # noqa: E731
        return self.amount * (ease(up) - ease(down))


@dataclass(frozen=True)
class GestureTrack:
    """Keys in seconds: ``values`` over GESTURE_CHANNELS (weights), ``head`` pitch/yaw/roll (degrees)."""

    times: np.ndarray
    values: np.ndarray
    head: np.ndarray

    def channel(self, name: str) -> np.ndarray:
        return self.values[:, GESTURE_CHANNELS.index(name)]


@lru_cache(maxsize=1)
def vowel_test():
    """The bundled phone set's vowel test (which phones can carry an accent in a recording)."""
    from .phonemes import load_phoneset

    return load_phoneset().is_vowel


def word_spans(track: MouthTrack, n_words: int) -> list[tuple[float, float] | None]:
    spans: list[tuple[float, float] | None] = [None] * n_words
    for mp in track:
        if mp.word is not None and 0 <= mp.word < n_words:
            s = spans[mp.word]
            spans[mp.word] = (mp.start, mp.end) if s is None else (min(s[0], mp.start), max(s[1], mp.end))
    return spans


def sentence_ends(script: Script) -> list[tuple[int, bool]]:
    """(word index, is a question) for each word that ends a sentence; the last word always does."""
    out = []
    for i, w in enumerate(script.words):
        nxt = script.words[i + 1].start if i + 1 < len(script.words) else len(script.text)
        tail = w.text[len(w.text.rstrip("?!.…,;:\"')»”’)")):] + script.text[w.end:nxt]  # words keep their punctuation
        if "?" in tail:
            out.append((i, True))
        elif any(c in tail for c in ".!…") or i == len(script.words) - 1:
            out.append((i, False))
    return out


def acoustic_stress(samples: np.ndarray, sample_rate: int, spans: Sequence[tuple[float, float]],
                    threshold: float) -> list[float]:
    """Per vowel span: accent strength in [0, 1] from the recording's own energy and F0 (0 = unaccented).

    A vowel is accented when its z-scored log RMS + z-scored F0 exceeds ``threshold`` and both neighbours'."""
    n = len(spans)
    if n == 0 or samples.size == 0:
        return [0.0] * n
    energy, f0 = np.zeros(n), np.zeros(n)
    for k, (a, b) in enumerate(spans):
        seg = samples[int(a * sample_rate):max(int(b * sample_rate), int(a * sample_rate) + 1)].astype(float)
        energy[k] = np.log(np.sqrt(np.mean(seg ** 2)) + 1e-6)
        f0[k] = _pitch(seg, sample_rate)
    voiced = f0 > 0
    z = _z(energy)
    if voiced.sum() >= 2:
        zf = np.zeros(n)
        zf[voiced] = _z(f0[voiced])
        z = z + zf
    out = []
    for k in range(n):
        left = z[k - 1] if k > 0 else -np.inf
        right = z[k + 1] if k + 1 < n else -np.inf
        hit = z[k] > threshold and z[k] >= left and z[k] >= right
        out.append(float(np.clip(z[k] / (2 * threshold), 0.5, 1.0)) if hit else 0.0)
    return out


def _z(x: np.ndarray) -> np.ndarray:
    sd = x.std()
    return (x - x.mean()) / sd if sd > 1e-9 else np.zeros_like(x)


def _pitch(seg: np.ndarray, sr: int, lo: float = 60.0, hi: float = 400.0) -> float:
    """F0 of a vowel by autocorrelation of its middle 40 ms (0 when unvoiced)."""
    n = int(0.04 * sr)
    if len(seg) > n:
        mid = len(seg) // 2
        seg = seg[mid - n // 2: mid + n // 2]
    seg = seg - seg.mean()
    lag_lo, lag_hi = int(sr / hi), int(sr / lo)
    if len(seg) <= lag_hi + 1 or not seg.any():
        return 0.0
    ac = np.correlate(seg, seg, "full")[len(seg) - 1:]
    lag = lag_lo + int(np.argmax(ac[lag_lo:lag_hi]))
    return sr / lag if ac[lag] > 0.3 * ac[0] else 0.0


def accents(utterance, rules: GestureRules, vowel) -> list[tuple[float, float, int | None]]:
    """(time of the vowel's middle, strength, word) per accented vowel: the engine's stress marks, or for
    audio from elsewhere (a recording, a system voice) the recording's own pitch and energy peaks."""
    if utterance is None:
        return []
    vowels = [p for p in utterance.phones if p.phone != "sil" and (p.stress is not None or vowel(p.phone))]
    if utterance.has_audio and utterance.backend not in OWN_ENGINES:
        strengths = acoustic_stress(utterance.samples, utterance.sample_rate, [(p.start, p.end) for p in vowels],
                                    rules.acoustic_threshold)
    else:
        strengths = [{"primary": 1.0, "secondary": rules.secondary}.get(p.stress or "", 0.0) for p in vowels]
    found = [((p.start + p.end) / 2, s, p.word) for p, s in zip(vowels, strengths) if s > 0]
    kept: list[tuple[float, float, int | None]] = []
    for a in found:  # of two accents closer than min_gap the stronger moves the brows
        if kept and a[0] - kept[-1][0] < rules.accent_gap:
            if a[1] > kept[-1][1]:
                kept[-1] = a
            continue
        kept.append(a)
    return kept


def _pauses(track: MouthTrack, least: float) -> list[tuple[float, float]]:
    return [(mp.start, mp.end) for mp in track if mp.phone == "sil" and mp.end - mp.start >= least]


def _word_finder(spans: list[tuple[float, float] | None]):
    """t → the index of the last word starting at or before t (the first word before it; None: no words)."""
    index = [i for i, s in enumerate(spans) if s is not None]
    starts = [spans[i][0] for i in index]

    def find(t: float) -> int | None:
        return index[max(bisect_right(starts, t) - 1, 0)] if index else None
    return find


def _relax(p: Pulse, starts: list[float], relax: float) -> Pulse:
    """A pulse still up when a pause starts (``starts``: sorted) is back at rest ``relax`` s into it."""
    k = bisect_left(starts, p.t1)
    if k < len(starts) and starts[k] < p.t3:
        a = starts[k]
        t2 = max(p.t1, min(p.t2, a))
        return Pulse(p.channel, p.t0, p.t1, t2, max(t2 + 0.02, min(p.t3, a + relax)), p.amount)
    return p


def gesture_track(script: Script, track: MouthTrack, utterance, rules: GestureRules, strength: float = 1.0,
                  vowel=lambda phone: False, spans: list[tuple[float, float] | None] | None = None) -> GestureTrack:
    """Brow, gaze and head keys for a line: accents, sentence ends, pause relaxing, phrase-start eye darts.
    ``spans``: the words' spans in ``track`` when the caller has them (:func:`word_spans`)."""
    spans = word_spans(track, len(script.words)) if spans is None else spans
    mood = rules.mood_of(script.words)

    pulses: list[Pulse] = []
    for t, s, word in accents(utterance, rules, vowel):
        e = mood(word)
        a, r = rules.attack / e.speed, rules.release / e.speed
        for ch, amount in (("browInnerUp", rules.accent_raise * e.lift), ("browOuterUp", rules.accent_raise * e.lift),
                           ("browDown", e.lower), ("pitch", rules.nod)):
            if amount:
                pulses.append(Pulse(ch, t - a, t, t, t + r, amount * s * e.motion))
    pause_starts = sorted(a for a, _ in _pauses(track, rules.pause_min))
    pulses = [_relax(p, pause_starts, rules.pause_relax) for p in pulses]
    for i, question in sentence_ends(script):
        if spans[i] is None:
            continue
        start, end = spans[i]
        e = mood(i)
        if question:
            for ch in ("browInnerUp", "browOuterUp"):
                pulses.append(Pulse(ch, start, (start + end) / 2, end + rules.question_hold,
                                    end + rules.question_hold + rules.release, rules.question_raise * e.motion))
        else:
            hold = end + rules.statement_hold
            pulses.append(Pulse("browDown", end - 0.15, end, hold, hold + rules.release,
                                rules.statement_lower * e.motion))
            pulses.append(Pulse("pitch", end - 0.2, end, hold, hold + rules.release, rules.statement_head * e.motion))
    pulses += _gaze(script, track, spans, rules, mood)
    # nothing moves after the audio ends (every mesh of a character keeps one strip length): a pulse still up
    # then ends there, as the line ends (a question with raised brows, a statement with the head lowered)
    end = max((mp.end for mp in track), default=0.0)
    t = np.array([(p.t0, p.t1, p.t2, p.t3, p.amount) for p in pulses], dtype=float).reshape(-1, 5)
    ch = np.array([_CH[p.channel] for p in pulses], dtype=int)
    late = t[:, 3] > end
    t[late, :4] = np.minimum(t[late, :4], end)
    times = np.unique(np.maximum(t[:, :4], 0.0))  # every pulse's corners, sorted
    out = np.zeros((len(times), len(_CH)))
    _sum_pulses(t, ch, times, out)
    n = len(GESTURE_CHANNELS)
    return GestureTrack(times, np.clip(out[:, :n] * strength, 0.0, 1.0), out[:, n:] * strength)


def _sum_pulses(t: np.ndarray, ch: np.ndarray, times: np.ndarray, out: np.ndarray) -> None:
    """Add every pulse's value (rows of ``t``: t0, t1, t2, t3, amount; ``ch``: its column) at the keys inside it
    to ``out`` (one vectorised pass: long lines have tens of thousands of pulses, each touching a few keys)."""
    if not len(t):
        return
    i0, i3 = np.searchsorted(times, t[:, 0]), np.searchsorted(times, t[:, 3], side="right")
    n = i3 - i0
    which = np.repeat(np.arange(len(t)), n)
    keys = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n) + np.repeat(i0, n)
    x, r = times[keys], t[which]
    ease = lambda u: 0.5 - 0.5 * np.cos(np.pi * np.clip(u, 0.0, 1.0))  # noqa: E731
    v = r[:, 4] * (ease((x - r[:, 0]) / np.maximum(r[:, 1] - r[:, 0], 1e-9))
                   - ease((x - r[:, 2]) / np.maximum(r[:, 3] - r[:, 2], 1e-9)))
    # bincount adds in the order np.add.at would, into zeros: the same sums, without add.at's slow path
    out += np.bincount(keys * out.shape[1] + ch[which], weights=v, minlength=out.size).reshape(out.shape)


def _gaze(script: Script, track: MouthTrack, spans, rules: GestureRules, mood) -> list[Pulse]:
    """Small saccades at phrase starts (the line's first word, after each pause), the same for the same text."""
    rng = np.random.default_rng(zlib.crc32(script.text.encode("utf-8")) ^ 0x5EED)
    speech = [mp for mp in track if mp.phone != "sil"]
    if not speech:
        return []
    starts = [speech[0].start] + [b for a, b in _pauses(track, rules.blink_pause) if a > speech[0].start]
    word_at = _word_finder(spans)
    out = []
    for t in starts:
        go, angle = rng.random(), rng.uniform(0, 2 * np.pi)
        amp, hold = rng.uniform(rules.gaze_min, rules.gaze_max), rng.uniform(rules.gaze_hold_min, rules.gaze_hold_max)
        if go >= rules.gaze_chance:
            continue
        amp *= mood(word_at(t)).motion
        t0 = max(t - 0.05, 0.0)
        x, y = amp * np.cos(angle), 0.6 * amp * np.sin(angle)
        for ch, v in (("eyeLookRight", x), ("eyeLookLeft", -x), ("eyeLookUp", y), ("eyeLookDown", -y)):
            if v > 0:
                out.append(Pulse(ch, t0, t0 + 0.05, t0 + 0.05 + hold, t0 + 0.17 + hold, float(v)))
    return out


def blink_times(script: Script, track: MouthTrack, duration: float, rules: GestureRules, fps: float,
                anticipation: float = 0.0, snap: bool = True,
                spans: list[tuple[float, float] | None] | None = None) -> list[float]:
    """Blink moments: at phrase boundaries and every min–max interval (shorter when fearful or angry), never
    closer than min_gap, shifted off any b/m/p frame; the same for the same text."""
    rng = np.random.default_rng(zlib.crc32(script.text.encode("utf-8")))
    spans = word_spans(track, len(script.words)) if spans is None else spans
    speech = [mp for mp in track if mp.phone != "sil"]
    first = speech[0].start if speech else 0.0
    phrase = sorted(a + 0.05 for a, _ in _pauses(track, rules.blink_pause) if a > first)
    closures = sorted((np.floor((mp.start - anticipation) * fps), np.ceil((mp.end - anticipation) * fps))
                      for mp in track if mp.phone in CLOSURE_PHONES)  # frames a b/m/p shows on
    c_start = [a for a, _ in closures]
    longest = max((b - a for a, b in closures), default=0.0)
    word_at = _word_finder(spans)
    lo, hi = BLINK_SHAPE[0][0], BLINK_SHAPE[-1][0]

    mood = rules.mood_of(script.words)

    def rate(t: float) -> float:
        w = word_at(t)
        return mood(w).blink_rate if w is not None else 1.0

    def clear(t: float) -> bool:  # the lids are down strictly between the blink's first and last key
        a, b = (t + lo) * fps, (t + hi) * fps
        if snap:
            a, b = np.round(a), np.round(b)
        if not (0 <= t + lo and t + hi < duration):
            return False
        k = bisect_left(c_start, b) - 1  # closures starting before the blink's last key
        while k >= 0 and c_start[k] >= a - longest:
            if closures[k][1] > a:
                return False
            k -= 1
        return True

    def place(t: float) -> float | None:
        for k in range(int(0.8 * fps) + 1):
            for d in ((k,) if k == 0 else (k, -k)):
                if clear(t + d / fps):
                    return t + d / fps
        return None

    out: list[float] = []
    natural = rng.uniform(0.4, 1.5)
    i = 0
    while True:
        if i < len(phrase) and phrase[i] <= natural:
            t, i = phrase[i], i + 1
        else:
            t = natural
        if t + hi >= duration:
            break
        spot = place(t) if not out or t - out[-1] >= rules.blink_gap else None
        if spot is not None and (not out or spot - out[-1] >= rules.blink_gap):
            out.append(spot)
            natural = spot + rng.uniform(rules.blink_min, rules.blink_max) / rate(spot)
        elif t == natural:  # try again after the previous blink's gap, or a little later
            natural = out[-1] + rules.blink_gap if out and t - out[-1] < rules.blink_gap else t + 0.25
    return out
