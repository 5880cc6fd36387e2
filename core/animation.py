"""Mouth + expression → sparse shape-key tracks at the scene's fps, eased in and out between visemes.

Interpolation between keys is a sine ease-in-out (zero slope at every key: smooth
acceleration and deceleration), which Blender reproduces exactly with
``interpolation='SINE'``, ``easing='EASE_IN_OUT'``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .animation_settings import AnimationSettings, SettingsError
from .expressions import EXPRESSION_SHAPES, MOODS, ExpressionRules, emotion_keys
from .gesture_rules import GAZE_CHANNELS, GESTURE_CHANNELS, GestureRules, load_gestures
from .gestures import BLINK_SHAPE, CLOSURE_PHONES, blink_times, gesture_track, vowel_test, word_spans
from .rig import ABSTRACT_CHANNELS, RigPreset
from .script import Script
from .visemes import MOUTH_SHAPES, MouthTrack, Segment

# CLOSURE_PHONES (b m p): a lip closure is never merged away, and no blink covers one
SILENCE_EDGE = 0.06   # s: a long pause closes the mouth this soon after speech stops
TOLERANCE = 1e-4      # values closer than this count as equal (sparse keys)
N_FACE = len(MOUTH_SHAPES) + len(EXPRESSION_SHAPES)  # rig-matrix rows before the gesture channels


@dataclass(frozen=True)
class ShapeTracks:
    """Keys per shape key: ``channels[name] = (frames, values)``; frame 0 is the start of the audio."""

    fps: float
    duration: float
    channels: dict[str, tuple[np.ndarray, np.ndarray]]
    missing: tuple[str, ...] = ()     # abstract shapes used but driving no key of the rig
    mouth_channels: tuple[str, ...] = field(default=())
    # the head-bone hook: rows of (frame, pitch, yaw, roll) in degrees, pitch down positive, yaw to the
    # character's left, roll its head's top to its left; empty = no motion
    head: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    # the eyes for eye bones: rows of (frame, pitch, yaw) in degrees, as the head's (the eyeLook* channels)
    gaze: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    @property
    def frame_end(self) -> float:
        return self.duration * self.fps

    def key_count(self) -> int:
        return sum(len(f) for f, _ in self.channels.values())

    def evaluate(self, name: str, frames) -> np.ndarray:
        """The channel's value at ``frames`` (0 for a channel without keys), as Blender would show it."""
        frames = np.asarray(frames, dtype=float)
        if name not in self.channels:
            return np.zeros_like(frames)
        f, v = self.channels[name]
        return ease_eval(f, v[:, None], frames)[:, 0]


def ease_eval(times: np.ndarray, values: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Sine ease-in-out between keys (rows of ``values``), held flat outside them."""
    x = np.asarray(x, dtype=float)
    if len(times) == 1:
        return np.repeat(values[:1], len(x), axis=0)
    i = np.clip(np.searchsorted(times, x, side="right") - 1, 0, len(times) - 2)
    t0, t1 = times[i], times[i + 1]
    u = np.clip((x - t0) / np.maximum(t1 - t0, 1e-12), 0.0, 1.0)
    s = (0.5 - 0.5 * np.cos(np.pi * u))[:, None]
    return values[i] + s * (values[i + 1] - values[i])


def linear_eval(times: np.ndarray, values: np.ndarray, x: np.ndarray) -> np.ndarray:
    return np.stack([np.interp(x, times, values[:, c]) for c in range(values.shape[1])], axis=1) \
        if values.shape[1] else np.zeros((len(x), 0))


@dataclass
class _Peak:
    time: float
    weights: np.ndarray
    phone: str
    span: float  # how much of the line this key stands for (merging weight)


def mouth_peaks(track: MouthTrack, settings: AnimationSettings, width: int = len(MOUTH_SHAPES),
                hold: frozenset[str] = frozenset()) -> list[_Peak]:
    """One key per viseme (per segment for diphthongs), a closed mouth over pauses and at both ends.
    ``width``: the length of the segments' weight vectors (abstract shapes, or a rig's keys); phones in ``hold``
    are keyed at a quarter and three quarters of their length, so their shape holds over the phone."""
    rest = np.zeros(width)
    peaks: list[_Peak] = []
    for mp in track:
        d = mp.end - mp.start
        if mp.phone == "sil":
            if d > 2.5 * SILENCE_EDGE:
                peaks.append(_Peak(mp.start + SILENCE_EDGE, rest, "sil", d / 2))
                peaks.append(_Peak(mp.end - SILENCE_EDGE, rest, "sil", d / 2))
            else:
                peaks.append(_Peak(mp.start + d / 2, rest, "sil", d))
            continue
        if mp.phone in hold and len(mp.segments) == 1:
            w = mp.segments[0].weights * settings.strength
            peaks.append(_Peak(mp.start + d / 4, w, mp.phone, d / 2))
            peaks.append(_Peak(mp.end - d / 4, w, mp.phone, d / 2))
            continue
        at = 0.0
        for seg in mp.segments:
            peaks.append(_Peak(mp.start + (at + seg.fraction / 2) * d, seg.weights * settings.strength,
                               mp.phone, seg.fraction * d))
            at += seg.fraction
    if settings.anticipation:
        for p in peaks:
            p.time = max(p.time - settings.anticipation, 0.0)
    end = track[-1].end if track else 0.0
    return [_Peak(0.0, rest, "sil", 0.0)] + peaks + [_Peak(end, rest, "sil", 0.0)]


def _merge(a: _Peak, b: _Peak) -> _Peak:
    """Two visemes too close together become one; a lip closure is kept as it is."""
    if (a.phone in CLOSURE_PHONES) != (b.phone in CLOSURE_PHONES):
        return a if a.phone in CLOSURE_PHONES else b
    total = a.span + b.span
    wa = 0.5 if total <= 0 else a.span / total
    phone = a.phone if wa >= 0.5 else b.phone
    return _Peak(a.time * wa + b.time * (1 - wa), a.weights * wa + b.weights * (1 - wa), phone, total)


def _merge_close(peaks: list[_Peak], min_gap: float) -> list[_Peak]:
    out: list[_Peak] = []
    for p in peaks:
        if out and p.time - out[-1].time < min_gap:
            out[-1] = _merge(out[-1], p)
        else:
            out.append(p)
    return out


def merge_peaks(peaks: list[_Peak], min_gap: float) -> list[_Peak]:
    """Merge neighbours closer than ``min_gap``; the closed mouth at the line's two ends stays put."""
    first, last = peaks[0], peaks[-1]
    start, end = first.time, last.time
    # a pause right at either end is the closed mouth already keyed there
    inner = [p for p in sorted(peaks[1:-1], key=lambda p: p.time)
             if not (p.phone == "sil" and (p.time - start < min_gap or end - p.time < min_gap))]
    inner = _merge_close(inner, min_gap)
    if inner:
        inner[0].time = max(inner[0].time, start + min_gap)
        inner[-1].time = min(inner[-1].time, end - min_gap)
        inner = _merge_close(sorted(inner, key=lambda p: p.time), min_gap)
    return [first] + [p for p in inner if start < p.time < end] + [last]


def rig_mouth_track(track: MouthTrack, rig: RigPreset) -> MouthTrack:
    """The mouth track over the rig's keys: a phone of the rig's [phones] table shows that table's shapes,
    every other phone its (coarticulated) abstract shapes through the rig's linear map."""
    mouth_map = rig.matrix[:len(MOUTH_SHAPES)]
    return tuple(mp.with_segments(rig.phones.get(mp.phone)
                                  or tuple(Segment(s.fraction, s.weights @ mouth_map) for s in mp.segments))
                 for mp in track)


def build_tracks(script: Script, track: MouthTrack, onsets, duration: float, expressions: ExpressionRules,
                 rig: RigPreset, settings: AnimationSettings, *, utterance=None,
                 gestures: GestureRules | None = None) -> ShapeTracks:
    """The whole shape-track stage: keys, rig mapping, clamping and sparsification; brows, gaze and blinks
    from the speech (``utterance``: its stress marks or, for a recording, its pitch and energy).

    With a rig that has a [phones] table the mouth is keyed and eased in the rig's own key space (the table's
    phones show its shapes); otherwise in the abstract shapes, mapped to the rig at the end."""
    settings.validate()
    fps = float(settings.fps)
    min_gap = max(settings.min_hold, (1.0 / fps) if settings.snap else 0.0)
    keyed = bool(rig.phones)
    n_mouth = len(rig.keys) if keyed else len(MOUTH_SHAPES)
    # a mouth chart swaps drawings: its lip closures hold closed over the whole phone
    peaks = mouth_peaks(rig_mouth_track(track, rig), settings, n_mouth, CLOSURE_PHONES) if keyed \
        else mouth_peaks(track, settings)
    peaks = merge_peaks(peaks, min_gap)
    mouth_t = np.array([p.time for p in peaks]) * fps
    mouth_v = np.array([p.weights for p in peaks])
    # constraint activation rides on the mouth keys: 1 while a constrained phone is spoken
    activation = np.zeros((len(peaks), len(expressions.constraints)))
    rows: dict[str, list[int]] = {}  # phone → the peaks that speak it
    for r, p in enumerate(peaks):
        rows.setdefault(p.phone, []).append(r)
    for phone, at in rows.items():  # its constraints over the moods, looked up once per phone
        ks = [k for k in (expressions.constraint_index(phone, e) for e in MOODS) if k is not None]
        if ks:
            activation[np.ix_(at, ks)] = 1.0
    mouth_all = np.hstack([mouth_v, activation])
    emo_t, emo_v = emotion_keys(script, onsets, duration, settings.emotion_ramp)
    emo_t = emo_t * fps
    if settings.snap:
        mouth_t = np.round(mouth_t)
        emo_t = np.round(emo_t)
        mouth_t, mouth_all = _dedupe(mouth_t, mouth_all)
        emo_t, emo_v = _dedupe(emo_t, emo_v)
    if settings.per_frame:
        grid = np.arange(0.0, np.floor(duration * fps + 1e-9) + 1.0)
        if grid[-1] < duration * fps - 1e-9 and not settings.snap:
            grid = np.append(grid, duration * fps)
    else:
        grid = np.union1d(mouth_t, emo_t)
    m = ease_eval(mouth_t, mouth_all, grid)
    mouth, act = m[:, :n_mouth], m[:, n_mouth:]
    intensity = linear_eval(emo_t, emo_v, grid) * settings.expression_strength
    expr = np.zeros((len(grid), len(EXPRESSION_SHAPES)))
    for e, emotion in enumerate(MOODS):
        level = intensity[:, e:e + 1]
        if not level.any():
            continue
        own = [k for k, c in enumerate(expressions.constraints) if c.emotion == emotion]
        a = act[:, own] if own else np.zeros((len(grid), 0))
        free = np.clip(1.0 - a.sum(axis=1, keepdims=True), 0.0, 1.0)
        shapes = free * expressions.emotions[emotion][None, :]
        for j, k in enumerate(own):
            shapes = shapes + a[:, j:j + 1] * expressions.constraints[k].shapes[None, :]
        expr += level * shapes
    unmapped = ~rig.matrix.any(axis=1)
    if keyed:
        spoken = [s.weights for mp in track if mp.phone not in rig.phones for s in mp.segments]
        mouth_used = (np.abs(np.array(spoken)).max(axis=0) > TOLERANCE) if spoken \
            else np.zeros(len(MOUTH_SHAPES), bool)
        expr_used = np.abs(expr).max(axis=0) > TOLERANCE if len(grid) else np.zeros(len(EXPRESSION_SHAPES), bool)
        used = np.flatnonzero(np.concatenate([mouth_used, expr_used]))
        values = np.clip(mouth + expr @ rig.matrix[len(MOUTH_SHAPES):N_FACE], 0.0, 1.0)
    else:
        abstract = np.hstack([mouth, expr])
        used = np.flatnonzero(np.abs(abstract).max(axis=0) > TOLERANCE) if len(grid) else np.array([], int)
        values = np.clip(abstract @ rig.matrix[:N_FACE], 0.0, 1.0)
    missing = tuple(ABSTRACT_CHANNELS[i] for i in used if unmapped[i])
    channels = {}
    for c, key in enumerate(rig.keys):
        v = values[:, c]
        if len(v) == 0 or np.abs(v).max() <= TOLERANCE:
            continue
        keep = np.ones(len(v), bool) if settings.per_frame else _significant(v)
        channels[key] = (grid[keep].astype(np.float64), v[keep].astype(np.float32))
    rules = gestures or load_gestures()
    head, gaze = np.zeros((0, 4)), np.zeros((0, 3))
    spans = word_spans(track, len(script.words)) if settings.gestures or (settings.blinks and rig.blink) else None
    if settings.gestures:
        gest = gesture_track(script, track, utterance, rules, settings.gesture_strength, vowel_test(), spans)
        head, gaze = _gesture_channels(channels, gest, rig, fps, settings, grid if settings.per_frame else None,
                                       rules.gaze_degrees)
    if settings.blinks and rig.blink:
        times = blink_times(script, track, duration, rules, fps, settings.anticipation, settings.snap, spans)
        _add_blinks(channels, blink_keys(times, fps, settings.snap),
                    tuple(dict.fromkeys(rig.blink.values())), grid if settings.per_frame else None)
    drives = rig.matrix[:len(MOUTH_SHAPES)].any(axis=0)
    for segments in rig.phones.values():
        drives = drives | np.any([s.weights != 0 for s in segments], axis=0)
    mouth_keys = tuple(k for c, k in enumerate(rig.keys) if drives[c])
    return ShapeTracks(fps, duration, channels, missing, mouth_keys, head, gaze)


def _gesture_channels(channels: dict, gest, rig: RigPreset, fps: float, settings: AnimationSettings,
                      grid, gaze_degrees: float) -> tuple[np.ndarray, np.ndarray]:
    """Brow and gaze keys added onto the rig keys they map to (over any expression on them); the head rows and
    the gaze rows in degrees (for eye bones)."""
    frames = gest.times * fps
    values = np.hstack([gest.values, gest.head])
    if settings.snap and len(frames):
        frames, values = _dedupe(np.round(frames), values)
    n = gest.values.shape[1]
    mapped = values[:, :n] @ rig.matrix[N_FACE:]
    for c in np.flatnonzero(rig.matrix[N_FACE:].any(axis=0)):
        v = mapped[:, c]
        if len(v) and np.abs(v).max() > TOLERANCE:
            keep = _significant(v)
            _add_blinks(channels, (frames[keep], v[keep]), (rig.keys[c],), grid, add=True)
    head = values[:, n:]
    col = {name: values[:, GESTURE_CHANNELS.index(name)] for name in GAZE_CHANNELS}
    eyes = np.column_stack([col["eyeLookDown"] - col["eyeLookUp"], col["eyeLookLeft"] - col["eyeLookRight"]])
    eyes = eyes * gaze_degrees
    moving = lambda rows: len(frames) and np.abs(rows).max() > TOLERANCE  # noqa: E731
    return (np.column_stack([frames, head]) if moving(head) else np.zeros((0, 4)),
            np.column_stack([frames, eyes]) if moving(eyes) else np.zeros((0, 3)))


# a blink: lids close in ~80 ms, hold briefly, open in ~150 ms (seconds from the blink's moment)
BLINK_SHAPE = ((-0.05, 0.0), (0.03, 1.0), (0.07, 1.0), (0.22, 0.0))


def blink_keys(times, fps: float, snap: bool) -> tuple[np.ndarray, np.ndarray]:
    """Blink key frames and values for blinks at ``times`` (s; see :func:`.gestures.blink_times`)."""
    frames, values = [], []
    for t in times:
        for dt, v in BLINK_SHAPE:
            frames.append((t + dt) * fps)
            values.append(v)
    f = np.array(frames)
    if snap and len(f):
        f = np.round(f)
    v = np.array(values, dtype=float)
    if len(f):
        f, v2 = _dedupe(f, v[:, None])
        v = v2[:, 0]
    return f, v


def _add_blinks(channels: dict, blink: tuple[np.ndarray, np.ndarray], keys: tuple[str, ...], grid,
                add: bool = False) -> None:
    """Blink (``add``: gesture) keys onto shape keys, over (the max of, or added to) what already drives them."""
    bf, bv = blink
    if not len(bf):
        return
    for key in keys:
        if key in channels:
            f0, v0 = channels[key]
            frames = np.union1d(f0, bf) if grid is None else f0
            old = ease_eval(f0, v0[:, None].astype(float), frames)[:, 0]
            new = ease_eval(bf, bv[:, None], frames)[:, 0]
            both = np.clip(old + new, 0.0, 1.0) if add else np.maximum(old, new)
            channels[key] = (frames, both.astype(np.float32))
        else:
            frames = bf if grid is None else grid
            values = bv if grid is None else ease_eval(bf, bv[:, None], grid)[:, 0]
            channels[key] = (frames.astype(np.float64), np.clip(values, 0.0, 1.0).astype(np.float32))


def _dedupe(times: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows at the same time → one row (the mean)."""
    uniq, inverse = np.unique(times, return_inverse=True)
    if len(uniq) == len(times):
        return times, values
    out = np.zeros((len(uniq), values.shape[1]))
    np.add.at(out, inverse, values)
    return uniq, out / np.bincount(inverse)[:, None]


def _significant(v: np.ndarray) -> np.ndarray:
    """Keys that shape the curve: drop the inside of flat runs (ease interpolation keeps them flat)."""
    keep = np.ones(len(v), bool)
    if len(v) > 2:
        same_prev = np.abs(v[1:-1] - v[:-2]) <= TOLERANCE
        same_next = np.abs(v[1:-1] - v[2:]) <= TOLERANCE
        keep[1:-1] = ~(same_prev & same_next)
    return keep
