"""Phone boundaries placed by a linear scorer over candidate times near the first pass's: how far the candidate
is from it and how the spectrum, the energy and three band energies change there, weighed per kind of transition
(weights fitted on the tuning speakers of the human set, tests/eval/human.py)."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .fine import MIN_PHONE, FineFrames, mean_change, running_sum

REACH = 12              # candidates each side, 2.5 ms apart (±30 ms)
SCALE = 0.02            # s: the unit of a candidate's distance
VOWELS = frozenset("aa ae ah ao aw ax ay eh er ey ih ix iy ow oy uh uw".split())
APPROXIMANTS = frozenset("l r w y".split())
NASALS = frozenset("m n ng".split())
SONORANT = VOWELS | APPROXIMANTS | NASALS
GROUPS = ("vowel-vowel", "vowel-approximant", "approximant-vowel", "vowel-nasal", "sonorant-sonorant",
          "sonorant-obstruent", "obstruent-sonorant", "obstruent-obstruent")
FEATURES = ("d", "d2", "change2", "change4", "change8", "change16", "energy2", "energy4", "energy8", "abs_energy4",
            "low4", "mid4", "high4", "tilt4", "low8", "mid8", "high8", "tilt8", "sides4", "sides8")


def group(prev: str, nxt: str) -> int:
    """The kind of transition, an index into GROUPS (vowel-nasal: either way round)."""
    if prev in VOWELS and nxt in VOWELS:
        return 0
    if prev in VOWELS and nxt in APPROXIMANTS:
        return 1
    if prev in APPROXIMANTS and nxt in VOWELS:
        return 2
    if (prev in VOWELS and nxt in NASALS) or (prev in NASALS and nxt in VOWELS):
        return 3
    if prev in SONORANT:
        return 4 if nxt in SONORANT else 5
    return 6 if nxt in SONORANT else 7


def _delta(x: np.ndarray, w: int) -> np.ndarray:
    """Per frame k: x[k + w] - x[k - w] (0 near the ends)."""
    out = np.zeros(x.size)
    if x.size > 2 * w:
        out[w:-w] = x[2 * w:] - x[:-2 * w]
    return out


def frame_features(ff: FineFrames) -> np.ndarray:
    """Per 2.5 ms frame the acoustic features (FEATURES without the two distance terms), each scaled by its
    median absolute value over the line."""
    bands = ff.bands if ff.bands is not None else np.zeros((ff.energy.size, 3), np.float32)
    e = ff.energy.astype(np.float64) / 10.0
    tilt = bands[:, 2].astype(np.float64) - bands[:, 0]
    b = [bands[:, j].astype(np.float64) for j in range(3)] + [tilt]
    cs = running_sum(ff.ceps)
    cols = ([mean_change(ff.ceps, w, cs) for w in (2, 4, 8, 16)] + [_delta(e, 2), _delta(e, 4), _delta(e, 8),
            np.abs(_delta(e, 4))] + [_delta(x, 4) for x in b] + [_delta(x, 8) for x in b])
    x = np.stack(cols, axis=1)
    return x / (np.median(np.abs(x), axis=0) + 1e-6)


def _core(ff: FineFrames, a: float, b: float) -> np.ndarray:
    """Mean cepstrum of the middle half of the span a..b (s)."""
    k0, k1 = ff.frame(a + 0.25 * (b - a)), ff.frame(a + 0.75 * (b - a)) + 1
    k0, k1 = max(k0, 0), min(max(k1, k0 + 1), ff.ceps.shape[0])
    return np.add.reduce(ff.ceps[k0:k1], axis=0) / (k1 - k0) if k1 > k0 else np.zeros(ff.ceps.shape[1])


def sides(ff: FineFrames, ks: np.ndarray, left: tuple[float, float], right: tuple[float, float],
          widths: Sequence[int] = (4, 8)) -> np.ndarray:
    """Per candidate frame (rows) and width ``w`` (columns): how much the ``w`` frames before it sound like the
    middle of the phone on the left and the ``w`` after like the one on the right (differences of cepstral
    distances). The distances are computed once, over the widest reach."""
    a, b = _core(ff, *left), _core(ff, *right)
    n = ff.ceps.shape[0]
    top = max(widths)
    lo_all, hi_all = max(int(ks[0]) - top, 0), min(int(ks[-1]) + top, n)
    c = ff.ceps[lo_all:hi_all]
    # np.linalg.norm's own arithmetic, without its checks (a tenth of the placement's time)
    da, db, dab = c - a, c - b, a - b
    side_all = np.sqrt(np.add.reduce(da * da, axis=1)) - np.sqrt(np.add.reduce(db * db, axis=1))  # > 0: like the right
    scale = np.sqrt(dab.dot(dab)) + 1e-6
    out = np.empty((ks.size, len(widths)))
    first, m = int(ks[0]), ks.size   # ks: consecutive frames
    for j, w in enumerate(widths):
        lo, hi = max(first - w, 0), min(first + m - 1 + w, n)
        side = side_all[lo - lo_all:hi - lo_all]
        cs = np.empty(side.size + 1)
        cs[0] = 0.0
        cs[1:] = np.cumsum(side)
        if lo == first - w and hi == first + m - 1 + w:   # the usual case: every window inside the audio
            before = (cs[w:w + m] - cs[:m]) / w
            after = (cs[2 * w:2 * w + m] - cs[w:w + m]) / w
        else:
            k = ks - lo
            before = (cs[np.clip(k, 0, side.size)] - cs[np.clip(k - w, 0, side.size)]) / w
            after = (cs[np.clip(k + w, 0, side.size)] - cs[np.clip(k, 0, side.size)]) / w
        out[:, j] = (after - before) / scale
    return out


def candidates(feats: np.ndarray, ff: FineFrames, t: float, left: tuple[float, float],
               right: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Candidate times within REACH frames of ``t`` (inside the audio) and their feature rows; ``left`` and
    ``right`` are the spans of the phones either side."""
    k0 = ff.frame(t)
    lo, hi = max(k0 - REACH, 0), min(k0 + REACH + 1, feats.shape[0])
    ks = np.arange(lo, hi)
    ts = ff.time(ks)
    d = (ts - t) / SCALE
    x = np.empty((ks.size, 2 + feats.shape[1] + 2))
    x[:, 0] = d
    x[:, 1] = d * d
    x[:, 2:-2] = feats[lo:hi]
    x[:, -2:] = sides(ff, ks, left, right, (4, 8))
    return ts, x


# weights per GROUPS row, per FEATURES column: a softmax over each boundary's candidates fitted to put the hand
# label's nearest candidate first (L2 0.01), on the tuning speakers of the human set only (tests/eval/
# fit_placement.py). Of the 1614 tuning boundaries this stage places, 81.5 % are within 20 ms left where they
# are, 83.5 % placed by weights fitted without their speaker; on the whole line (tests/eval/human.py) within
# 20 ms went 82.4 → 84.7 % tuning and 84.2 → 84.9 % check against the spectral snap it replaces
# (refitted with the pauses of core/align/pauses.py in place: leaving a speaker out 83.95 % as before, the whole
# line no better on the tuning speakers, 85.0 → 84.9 % on the check ones; these weights kept)
WEIGHTS = np.array([
    (0.053, -0.182, 0.100, 0.110, 0.070, 0.042, -0.089, 0.078, 0.079, 0.101,
     0.061, 0.109, 0.107, 0.077, -0.022, 0.117, 0.097, 0.152, 0.055, 0.075),
    (-0.039, -0.179, 0.028, 0.114, 0.136, 0.027, -0.005, -0.082, -0.073, 0.063,
     0.081, -0.229, 0.093, -0.089, 0.123, -0.096, 0.011, -0.164, 0.102, 0.138),
    (0.090, -0.371, 0.051, 0.108, 0.074, 0.072, 0.228, 0.110, -0.002, -0.152,
     -0.153, 0.181, 0.055, 0.057, -0.186, 0.011, 0.143, 0.188, 0.103, 0.185),
    (-0.013, -0.385, 0.314, 0.277, 0.213, 0.113, -0.146, 0.094, -0.151, 0.619,
     0.012, 0.115, -0.069, -0.010, -0.017, 0.107, -0.012, 0.065, 0.245, 0.281),
    (-0.103, -0.228, 0.082, 0.090, 0.049, 0.034, -0.010, 0.147, 0.006, 0.248,
     -0.084, 0.054, 0.024, 0.080, -0.006, -0.161, -0.005, -0.021, 0.053, 0.053),
    (-0.214, -0.457, 0.116, 0.141, 0.205, 0.220, -0.004, 0.116, -0.263, 0.234,
     -0.145, -0.197, 0.051, 0.076, -0.034, -0.054, 0.160, 0.054, 0.104, 0.255),
    (0.404, -0.481, -0.196, 0.112, 0.212, 0.168, 0.096, 0.134, 0.214, 0.086,
     0.005, 0.149, -0.173, -0.179, 0.010, -0.125, 0.065, -0.215, 0.303, 0.232),
    (0.085, -0.366, -0.096, 0.049, 0.043, 0.081, -0.009, 0.039, 0.075, 0.461,
     0.063, -0.177, -0.048, 0.001, 0.050, -0.174, -0.024, 0.048, 0.090, 0.111),
])


def place(labels: Sequence[str], starts: np.ndarray, end: float, ff: FineFrames,
          weights: np.ndarray | None = None) -> np.ndarray:
    """Each boundary between two phones (not silence) moved to its best-scoring candidate, MIN_PHONE inside both
    neighbours."""
    w = WEIGHTS if weights is None else weights
    out = np.array(starts, np.float64)
    if ff.energy.size < 2 * REACH:
        return out
    feats = frame_features(ff)
    for i in range(1, len(labels)):
        if labels[i] == "sil" or labels[i - 1] == "sil":
            continue
        lo_t, hi_t = out[i - 1] + MIN_PHONE, (out[i + 1] if i + 1 < out.size else end) - MIN_PHONE
        ts, x = candidates(feats, ff, out[i], (out[i - 1], out[i]), (out[i], hi_t + MIN_PHONE))
        ok = (ts >= lo_t) & (ts <= hi_t)
        if not ok.any():
            continue
        score = x @ w[group(labels[i - 1], labels[i])]
        score[~ok] = -np.inf
        out[i] = float(ts[int(np.argmax(score))])
    return out
