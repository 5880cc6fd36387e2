"""Second alignment pass: phone models trained on the target audio itself, then a banded Viterbi re-segmentation.

The warp against eSpeak places phones to within a few frames; the target's own spectra then decide the exact
boundaries (a synthetic reference never sounds quite like the speaker).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

STATES = 2             # sub-states per phone (onset and offset part); silence has one
# frames: a boundary moves at most this far from where the warp put it. Measured on the Festival dev voices
# (and checked on the held-out Festival and Flite sets): 3 frames (15 ms) and one pass gain 1–2 points of
# viseme agreement; wider bands or more passes trade word-onset p90 for it
BAND = 3
ITERATIONS = 1
MIN_FRAMES = 6         # frames a phone id needs to get a model of its own (else a broad one)
VAR_FLOOR = 0.05       # × the utterance variance


def _states(labels: Sequence[str], starts: np.ndarray, ends: np.ndarray,
            states: int) -> tuple[list, np.ndarray, np.ndarray]:
    """Sub-states (label, part) with their frame ranges, each phone split evenly into ``states``."""
    names, lo, hi = [], [], []
    for lab, s, e in zip(labels, starts, ends):
        k = 1 if lab == "sil" else states
        if k == 1:   # what linspace gives, without its cost (a sixth of a line's re-segmentation)
            names.append((lab, 0))
            lo.append(s)
            hi.append(e)
            continue
        edges = np.linspace(s, e, k + 1)
        for part in range(k):
            names.append((lab, part))
            lo.append(edges[part])
            hi.append(edges[part + 1])
    return names, np.array(lo), np.array(hi)


def _segment_sums(x: np.ndarray, lo: np.ndarray, hi: np.ndarray, group: int = 64):
    """Per state k whose frames round(lo[k])..round(hi[k]) are not empty: (k, frames, sum, sum of squares), summed
    in float64 row by row as each slice's own sum would be, a group of states at a time (small temporaries)."""
    t_total = x.shape[0]
    a = np.clip(np.rint(lo), 0, t_total).astype(np.int64)
    b = np.clip(np.rint(hi), 0, t_total).astype(np.int64)
    keep = np.flatnonzero(b > a)
    for g in range(0, keep.size, group):
        ks = keep[g:g + group]
        r0, r1 = int(a[ks].min()), int(b[ks].max())
        blk = np.zeros((r1 - r0 + 1, x.shape[1]))   # a zero row past the end: reduceat's indices stay in range
        blk[:-1] = x[r0:r1]
        idx = np.stack((a[ks] - r0, b[ks] - r0), axis=1).ravel()
        s1 = np.add.reduceat(blk, idx, axis=0)[::2]
        s2 = np.add.reduceat(blk ** 2, idx, axis=0)[::2]
        for j, k in enumerate(ks):
            yield int(k), int(b[k] - a[k]), s1[j], s2[j]


def _models(x: np.ndarray, names: list, lo: np.ndarray, hi: np.ndarray) -> tuple[dict, np.ndarray, np.ndarray]:
    """Diagonal Gaussians per sub-state name from the frames currently assigned to it."""
    s1 = np.zeros(x.shape[1])
    s2 = np.zeros(x.shape[1])
    for k in range(0, x.shape[0], 1 << 15):   # in blocks: ``x`` may be half floats for an hour
        blk = x[k:k + (1 << 15)].astype(np.float64)
        s1 += blk.sum(axis=0)
        s2 += (blk ** 2).sum(axis=0)
    gmu = s1 / max(x.shape[0], 1)
    gvar = np.maximum(s2 / max(x.shape[0], 1) - gmu ** 2, 0.0) + 1e-6
    sums: dict = {}
    for k, n, f1, f2 in _segment_sums(x, lo, hi):
        s = sums.setdefault(names[k], [0, np.zeros(x.shape[1]), np.zeros(x.shape[1])])
        s[0] += n
        s[1] += f1
        s[2] += f2
    models = {}
    for name, (n, s1, s2) in sums.items():
        if n < MIN_FRAMES:
            continue
        mu = s1 / n
        var = np.maximum(s2 / n - mu ** 2, VAR_FLOOR * gvar)
        # shrink towards the utterance's spread when there are few frames
        w = n / (n + MIN_FRAMES)
        var = w * var + (1 - w) * gvar
        models[name] = (mu, var)
    return models, gmu, gvar


def _loglik(x: np.ndarray, mu: np.ndarray, var: np.ndarray) -> np.ndarray:
    return -0.5 * (((x - mu) ** 2) / var + np.log(var)).sum(axis=1)


def _window_logliks(x: np.ndarray, names: list, models: dict, broad: tuple, wlo: np.ndarray, whi: np.ndarray,
                    rows: int = 2048):
    """Each state's log-likelihoods over its window, in order; computed for a group of states at a time, their
    windows' frames gathered with each row's model (the same arithmetic per row as :func:`_loglik`)."""
    n = len(names)
    lens = whi - wlo
    s = 0
    while s < n:
        e, total = s + 1, int(lens[s])
        while e < n and total + lens[e] <= rows:
            total += int(lens[e])
            e += 1
        counts = lens[s:e]
        offsets = np.cumsum(counts) - counts
        idx = np.arange(total) + np.repeat(wlo[s:e] - offsets, counts)
        mu = np.repeat(np.array([models.get(names[k], broad)[0] for k in range(s, e)]), counts, axis=0)
        var = np.repeat(np.array([models.get(names[k], broad)[1] for k in range(s, e)]), counts, axis=0)
        ll = _loglik(x[idx].astype(np.float32), mu, var)
        for k in range(e - s):
            yield ll[offsets[k]:offsets[k] + counts[k]]
        s = e


def _viterbi(x: np.ndarray, names: list, models: dict, broad: tuple, wlo: np.ndarray,
             whi: np.ndarray) -> np.ndarray | None:
    """Best contiguous segmentation of frames 0..T-1 into the states in order; state s may only use frames
    [wlo[s], whi[s]). Returns each state's first frame (None when the windows leave no path)."""
    t_total = x.shape[0]
    neg = -np.inf
    prev_d = None
    prev_lo = 0
    entries = []
    steps = np.arange(int((whi - wlo).max()) if len(names) else 0)
    for s, e in enumerate(_window_logliks(x, names, models, broad, wlo, whi)):
        lo, m = int(wlo[s]), e.size
        c = np.cumsum(e)
        c_prev = np.empty(m)
        c_prev[:1] = 0.0
        c_prev[1:] = c[:-1]
        p = np.full(m, neg)
        if s == 0:
            if lo == 0:
                p[0] = 0.0
        else:
            # entering state s at frame lo + j: the previous state ended at lo + j - 1
            j0, j1 = max(prev_lo + 1 - lo, 0), min(prev_lo + prev_d.size + 1 - lo, m)
            if j1 > j0:
                p[j0:j1] = prev_d[lo + j0 - 1 - prev_lo:lo + j1 - 1 - prev_lo]
        val = p - c_prev
        acc = np.maximum.accumulate(val)
        idx = np.where(val == acc, steps[:m], 0)
        entries.append((lo, np.maximum.accumulate(idx)))
        prev_d = c + acc
        prev_lo = lo
    n = len(entries)
    if prev_lo + prev_d.size < t_total or not np.isfinite(prev_d[t_total - 1 - prev_lo]):
        return None
    first = np.empty(n, np.int64)
    t = t_total - 1
    for s in range(n - 1, -1, -1):
        lo, arg = entries[s]
        u = lo + int(arg[t - lo])
        first[s] = u
        t = u - 1
    return first


def resegment(x: np.ndarray, labels: Sequence[str], starts: np.ndarray, ends: np.ndarray,
              frame: float, states: int = STATES) -> tuple[np.ndarray, np.ndarray]:
    """Re-segment phones ``labels`` (times ``starts``/``ends`` in s, contiguous, covering ``x``'s frames) on
    the feature rows ``x``, each phone ``states`` sub-states; returns new (starts, ends) in s. Falls back to the
    input where no path exists."""
    t_total = x.shape[0]
    if t_total < 4 or len(labels) == 0:
        return starts, ends
    names, lo, hi = _states(labels, np.asarray(starts) / frame, np.asarray(ends) / frame, states)
    cur_lo, cur_hi = lo.copy(), hi.copy()
    for _ in range(ITERATIONS):
        models, gmu, gvar = _models(x, names, cur_lo, cur_hi)
        wlo = np.clip(np.floor(cur_lo) - BAND, 0, t_total - 1).astype(np.int64)
        whi = np.clip(np.ceil(cur_hi) + BAND, 1, t_total).astype(np.int64)
        wlo[0] = 0
        whi[-1] = t_total
        first = _viterbi(x, names, models, (gmu, gvar * 4.0), wlo, whi)
        if first is None:
            break
        cur_lo = first.astype(np.float64)
        cur_hi = np.append(first[1:], t_total).astype(np.float64)
    # back to phones: a phone starts where its first sub-state does
    out_s, out_e = [], []
    k = 0
    for lab in labels:
        parts = 1 if lab == "sil" else states
        out_s.append(cur_lo[k] * frame)
        out_e.append(cur_hi[k + parts - 1] * frame)
        k += parts
    return np.array(out_s), np.array(out_e)
