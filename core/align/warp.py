"""Target audio against the reference: the warp path that maps the reference's phone times onto the target, and a
0–1 confidence per word from how much better the path fits than shifted ones."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .dtw import RADIUS, STEP_PENALTY, dtw_best, path_distances
from .features import FRAME, Features, Rendition, pause_runs

MIN_PAUSE = 0.30        # s: silences at least this long are cut out before the DTW …
PAUSE_KEEP = 0.08       # s: … keeping this much of each edge, so boundaries next to them stay in real time
JOINT_PAUSE = 0.17      # s: silences at least this long fall between words (shorter ones may be a stop's closure)
JOINT_SLACK = 4         # frames either side of a reference word boundary where a pause may fall
CONFIDENCE_SHIFTS = (0.25, 0.4, 0.55, 0.7, 0.85, 1.0)  # s: reference offsets a word is compared against
RATIO_GOOD, RATIO_BAD = 0.72, 1.04  # path cost / mismatched cost → confidence 1 and 0


def _kept_frames(n: int, runs: np.ndarray, keep: int) -> np.ndarray:
    """Indices of the frames left after cutting the middle out of every run (file edges: all but ``keep``)."""
    mask = np.ones(n, bool)
    for s, e in runs:
        if s == 0 and e == n:
            continue
        a = 0 if s == 0 else s + keep
        b = n if e == n else e - keep
        if b > a:
            mask[a:b] = False
    return np.flatnonzero(mask)


@dataclass(frozen=True)
class Alignment:
    """Reference phone times mapped onto the target audio, with a 0–1 confidence per word."""

    boundaries: np.ndarray            # target times of the reference boundaries (same order as given)
    confidence: np.ndarray            # per reference span given in ``spans``
    pauses: tuple[tuple[float, float], ...]   # long silences found in the target (s)
    speech: tuple[float, float]       # first and last speech time in the target


def _frame_times_to_index(t: np.ndarray) -> np.ndarray:
    return np.asarray(t, dtype=np.float64) / FRAME


def warp(target: Features, reference: Features | Sequence[Features | Rendition], ref_times: np.ndarray,
         spans: Sequence[tuple[float, float]], radius: int = RADIUS,
         joints: Sequence[tuple[float, float]] | None = None) -> Alignment:
    """Align ``target`` to ``reference`` (or the best fitting of several renditions: Features, then Renditions)
    and map ``ref_times`` (s) to target times; confidence per span.

    ``joints``: reference time ranges (s) between words; the target's long pauses are kept to them and to
    the reference's own silences (a speaker pauses between words, not inside one).
    """
    references = [reference] if isinstance(reference, Features) else list(reference)
    reference = references[0]
    min_pause = int(round(MIN_PAUSE / FRAME))
    keep = int(round(PAUSE_KEEP / FRAME))
    t_runs = pause_runs(target.speech, min_pause)
    r_runs = pause_runs(reference.speech, min_pause)
    t_idx = _kept_frames(target.frames, t_runs, keep)
    r_idx = _kept_frames(reference.frames, r_runs, keep)
    a = target.mfcc[t_idx]
    b = reference.mfcc[r_idx]
    rest = joint = None
    if joints is not None:
        in_pause = np.zeros(target.frames, bool)
        for s, e in pause_runs(target.speech, int(round(JOINT_PAUSE / FRAME))):
            in_pause[s:e] = True
        rest = (in_pause & ~target.speech)[t_idx]
        ok = ~reference.speech.copy()
        for s, e in joints:
            ok[max(int(s / FRAME) - JOINT_SLACK, 0):int(math.ceil(e / FRAME)) + JOINT_SLACK] = True
        joint = ok[r_idx]
    # the renditions (frequency-warped: other vocal-tract lengths) compete; the best fitting one is aligned
    candidates = [b] + [(lambda r=r: r.features().mfcc[r_idx]) for r in references[1:]]
    pi, pj, pc, chosen, b = dtw_best(a, candidates, radius, STEP_PENALTY, rest, joint)
    m = b.shape[0]
    first = np.full(m, np.iinfo(np.int64).max)
    last = np.full(m, -1)
    np.minimum.at(first, pj, pi)
    np.maximum.at(last, pj, pi)
    # reference time → kept reference frame (fractional) → target kept frame → target time
    x = _frame_times_to_index(ref_times)
    k = np.clip(np.floor(x).astype(np.int64), 0, reference.frames - 1)
    frac = np.clip(x - k, 0.0, 1.0)
    pos = np.searchsorted(r_idx, k)           # dropped reference frames map to the next kept one
    inside = (pos < r_idx.size) & (r_idx[np.minimum(pos, r_idx.size - 1)] == k)
    frac = np.where(inside, frac, 0.0)
    pos = np.minimum(pos, m - 1)
    ti = first[pos] + frac * (last[pos] + 1 - first[pos])
    # reference frames sharing one target frame (a horizontal run) share it in order, not all from its start
    n_t = int(pi.max()) + 1 if pi.size else 0
    cmin = np.full(n_t, m, np.int64)
    cmax = np.full(n_t, -1, np.int64)
    np.minimum.at(cmin, pi, pj)
    np.maximum.at(cmax, pi, pj)
    single = first[pos] == last[pos]
    row = np.where(single, first[pos], 0)
    run = np.where(single, cmax[row] - cmin[row] + 1, 1)
    ti = np.where(single & (run > 1), first[pos] + (pos - cmin[row] + frac) / np.maximum(run, 1), ti)
    tk = np.clip(np.floor(ti).astype(np.int64), 0, t_idx.size - 1)
    tf = ti - tk
    target_frames = t_idx[tk] + tf
    times = np.maximum.accumulate(target_frames * FRAME)
    # per-span confidence: path cost against the cost of the same target frames with wrong reference frames
    conf = _confidence(a, b, pi, pj, pc, r_idx, spans)
    frames_t = target.frames * FRAME
    pauses = tuple((float(s * FRAME), float(e * FRAME)) for s, e in t_runs)
    sp = np.flatnonzero(target.speech)
    speech = (float(sp[0] * FRAME), float((sp[-1] + 1) * FRAME)) if sp.size else (0.0, frames_t)
    return Alignment(np.minimum(times, frames_t), conf, pauses, speech)


def _confidence(a, b, pi, pj, pc, r_idx, spans) -> np.ndarray:
    """Per span: its path cost over the cost of the same target frames against reference frames a quarter
    to one second away, the best such shift (a transcript that is not what is spoken fits about as well
    shifted as where the warp put it; the right one fits clearly better where it is)."""
    m = b.shape[0]
    bounds = []
    for s, e in spans:
        a0 = int(np.searchsorted(r_idx, int(s / FRAME)))
        a1 = max(int(np.searchsorted(r_idx, int(math.ceil(e / FRAME)))), a0 + 1)
        bounds.append((min(a0, m - 1), min(a1, m)))
    lo_b = np.array([x[0] for x in bounds], np.int64)
    hi_b = np.array([x[1] for x in bounds], np.int64)

    def per_span(weights):
        cum = np.concatenate(([0.0], np.cumsum(np.bincount(pj, weights=weights, minlength=m))))
        return cum[hi_b] - cum[lo_b]

    num = per_span(pc)
    den = np.full(len(spans), np.inf)
    for t in CONFIDENCE_SHIFTS:
        for sign in (-1, 1):
            shifted = np.clip(pj + sign * int(round(t / FRAME)), 0, m - 1)
            den = np.minimum(den, per_span(path_distances(a, b, pi, shifted)))
    out = np.where(den > 0, num / np.where(den > 0, den, 1.0), 1.0)
    # Measured on the CI set and two Festival cases: the ratio has median 0.73 (p90 0.96) on words that are
    # spoken as written and median 1.03 (p10 0.85) when the transcript is another sentence.
    return np.clip((RATIO_BAD - out) / (RATIO_BAD - RATIO_GOOD), 0.0, 1.0)
