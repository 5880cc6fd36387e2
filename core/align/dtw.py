"""Multi-scale banded dynamic time warping of feature rows: O((n + m) · radius) time and memory, with pauses kept
to the joints of the other sequence and a choice among several renditions of it."""

from __future__ import annotations

from array import array
from typing import Sequence

import numpy as np

RADIUS = 24             # frames: band half-width around the projected coarse path
FULL_CELLS = 4_000_000  # the coarsest level runs unconstrained below this many cells
STEP_PENALTY = 0.15     # × median frame distance, on every non-diagonal step
PAUSE_COST = 1.0        # × median frame distance: a pause frame aligned inside a word of the reference


def _band_dtw(a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray, penalty: float,
              rest: np.ndarray | None = None, joint: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """DTW of rows of ``a`` against ``b`` restricted to columns [lo[i], hi[i]) of row i.

    Rows flagged ``rest`` (frames of a long pause) cost extra away from the columns flagged ``joint``
    (word boundaries and silences of ``b``): a pause in ``a`` can only fall between words of ``b``.

    Row by row: the horizontal recurrence D[j] = c[j] + min(E[j], D[j-1] + pen) is a running minimum
    of prefix sums, so each row is a handful of numpy calls. Returns the path (i, j) and its costs.
    """
    n, m = a.shape[0], b.shape[0]
    widths = hi - lo
    offsets = np.concatenate(([0], np.cumsum(widths)))
    total = int(offsets[-1])
    dirs = np.empty(total, np.int8)   # 0 diagonal, 1 vertical, 2 horizontal: the only array per cell
    a_sq, b_sq = _squared_norms(a), _squared_norms(b)

    def distances(r0: int, r1: int) -> np.ndarray:
        """Band cells of rows r0..r1, row after row: blocks of rows times their column span (one matrix
        product each, half floats widened once per block), then the band's cells picked out."""
        out = []
        for q0 in range(r0, r1, 64):
            q1 = min(q0 + 64, r1)
            c0, c1 = int(lo[q0:q1].min()), int(hi[q0:q1].max())
            g = a[q0:q1].astype(np.float32) @ b[c0:c1].astype(np.float32).T
            d2 = a_sq[q0:q1, None] + b_sq[None, c0:c1] - 2.0 * g
            s0, e0 = int(offsets[q0]), int(offsets[q1])
            rows = np.repeat(np.arange(q1 - q0), widths[q0:q1])
            cols = np.arange(s0, e0) - np.repeat(offsets[q0:q1] - lo[q0:q1] + c0, widths[q0:q1])
            out.append(d2[rows, cols])
        return np.sqrt(np.maximum(np.concatenate(out), 0.0))

    starts = np.unique(np.linspace(0, max(n - 25, 0), 8).astype(np.int64))
    scale = float(np.median(np.concatenate([distances(int(r), min(int(r) + 25, n)) for r in starts]))) or 1.0
    pen = penalty * scale
    extra = PAUSE_COST * scale
    flagged = rest is not None and joint is not None
    inf = np.inf
    prev = np.full(m + 1, inf)   # prev[j + 1] = D[i-1, j]; prev[0] = D[i-1, -1] = inf
    cur = np.full(m + 1, inf)
    chunk = max(1, 200_000 // max(int(widths.max()), 1))  # gathered features stay ~20 MB
    # compact per-row tables with fast element access (Python lists of an hour's rows would cost ~100 MB)
    off_l, lo_l, hi_l = (array("q", np.asarray(x, np.int64).tobytes()) for x in (offsets, lo, hi))
    for r0 in range(0, n, chunk):
        r1 = min(r0 + chunk, n)
        base = off_l[r0]
        cp = distances(r0, r1).astype(np.float64) + pen   # local cost + the step penalty
        if flagged:
            for i in np.flatnonzero(rest[r0:r1]) + r0:
                l, h = lo_l[i], hi_l[i]
                cp[off_l[i] - base:off_l[i + 1] - base] += np.where(joint[l:h], 0.0, extra)
        cs = np.concatenate(([0.0], np.cumsum(cp)))
        for i in range(r0, r1):
            l, h = lo_l[i], hi_l[i]
            o0, o1 = off_l[i] - base, off_l[i + 1] - base
            c = cp[o0:o1]
            sp = cs[o0 + 1:o1 + 1] - cs[o0]      # prefix sums of c within the row
            if i == 0:
                diag = np.full(h - l, inf)
                up = diag.copy()
                if l == 0:
                    diag[0] = 0.0
            else:
                diag = prev[l:h]
                up = prev[l + 1:h + 1] + pen
            val = np.minimum(diag, up) - sp + c
            acc = np.minimum.accumulate(val)
            dirs[off_l[i]:off_l[i + 1]] = np.where(val > acc, 2, diag > up)
            if i > 0:
                prev[lo_l[i - 1] + 1:hi_l[i - 1] + 1] = inf
            cur[l + 1:h + 1] = sp - pen + acc
            prev, cur = cur, prev
    # backtrack from the last cell
    pi, pj = array("q", [n - 1]), array("q", [m - 1])
    i, j = n - 1, m - 1
    dview = memoryview(dirs)
    while i > 0 or j > 0:
        d = dview[off_l[i] + j - lo_l[i]]
        if d == 0:
            i -= 1
            j -= 1
        elif d == 1:
            i -= 1
        else:
            j -= 1
        if j < lo_l[i]:  # guards against a window that does not reach back (never on valid bands)
            j = lo_l[i]
        pi.append(i)
        pj.append(j)
    pi_a = np.frombuffer(pi, np.int64)[::-1].copy()
    pj_a = np.frombuffer(pj, np.int64)[::-1].copy()
    return pi_a, pj_a, path_distances(a, b, pi_a, pj_a)


def path_distances(a: np.ndarray, b: np.ndarray, pi: np.ndarray, pj: np.ndarray) -> np.ndarray:
    """Euclidean distances between rows a[pi] and b[pj], in blocks (no path-long float copies)."""
    out = np.empty(pi.size, np.float32)
    for s in range(0, pi.size, 1 << 15):
        i, j = pi[s:s + (1 << 15)], pj[s:s + (1 << 15)]
        out[s:s + i.size] = np.linalg.norm(a[i].astype(np.float32) - b[j].astype(np.float32), axis=1)
    return out


def _squared_norms(x: np.ndarray) -> np.ndarray:
    out = np.empty(x.shape[0], np.float32)
    for s in range(0, x.shape[0], 1 << 16):
        out[s:s + (1 << 16)] = (x[s:s + (1 << 16)].astype(np.float32) ** 2).sum(axis=1)
    return out


def _windows_from_path(pi: np.ndarray, pj: np.ndarray, n: int, m: int, radius: int) -> tuple[np.ndarray, np.ndarray]:
    """Row windows at twice the resolution around a coarse path, widened by ``radius``."""
    lo = np.full(n, m, np.int64)
    hi = np.zeros(n, np.int64)
    for di in (0, 1):
        rows = np.minimum(2 * pi + di, n - 1)
        np.minimum.at(lo, rows, 2 * pj)
        np.maximum.at(hi, rows, np.minimum(2 * pj + 2, m))
    lo = np.maximum(lo - radius, 0)
    hi = np.minimum(hi + radius, m)
    # spread the window over neighbouring rows too (radius in both directions)
    lo = _running(lo, radius, np.minimum)
    hi = _running(hi, radius, np.maximum)
    return _valid_band(lo, hi, m)


def _running(x: np.ndarray, r: int, op) -> np.ndarray:
    """Running min/max over a window of ±r rows."""
    p = np.pad(x, r, mode="edge")
    return op.reduce(np.lib.stride_tricks.sliding_window_view(p, 2 * r + 1), axis=1)


def _valid_band(lo: np.ndarray, hi: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    lo = np.maximum.accumulate(np.clip(lo, 0, m - 1))
    hi = np.maximum.accumulate(np.clip(hi, 1, m))
    lo[0] = 0
    hi[-1] = m
    hi = np.maximum(hi, lo + 1)
    # every row must touch the previous row's window (lo[i] <= hi[i-1]) so a path exists
    lo[1:] = np.minimum(lo[1:], hi[:-1])
    return lo, hi


def dtw(a: np.ndarray, b: np.ndarray, radius: int = RADIUS, penalty: float = STEP_PENALTY,
        rest: np.ndarray | None = None, joint: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Multi-scale banded DTW path of feature rows ``a`` (n) against ``b`` (m): time and memory O((n + m) · radius).

    ``rest`` (n) and ``joint`` (m), if given, keep pauses of ``a`` at the joints of ``b`` (see ``_band_dtw``).
    """
    n, m = a.shape[0], b.shape[0]
    if n * m <= FULL_CELLS or min(n, m) < 4 * radius:
        return _band_dtw(a, b, np.zeros(n, np.int64), np.full(n, m, np.int64), penalty, rest, joint)
    ca, crest, cjoint = _coarser(a, rest, joint)
    pi, pj, _ = dtw(ca, _halve(b), radius, penalty, crest, cjoint)
    lo, hi = _windows_from_path(pi, pj, n, m, radius)
    return _band_dtw(a, b, lo, hi, penalty, rest, joint)


def dtw_best(a: np.ndarray, candidates: Sequence, radius: int = RADIUS, penalty: float = STEP_PENALTY,
             rest: np.ndarray | None = None, joint: np.ndarray | None = None):
    """DTW of ``a`` against whichever of ``candidates`` (renditions of one sequence, frame for frame: arrays,
    or callables that make one) fits it best, judged along the coarse path of the first.

    Returns (path i, path j, costs, index of the candidate, its rows)."""
    first = candidates[0]
    n, m = a.shape[0], first.shape[0]

    def rows(k):
        c = candidates[k]
        return c() if callable(c) else c

    def cost(x, pa, pb, c):
        return float(path_distances(x, c, pa, pb).mean())

    if len(candidates) == 1:
        return (*dtw(a, first, radius, penalty, rest, joint), 0, first)
    if n * m <= FULL_CELLS or min(n, m) < 4 * radius:
        every = [rows(k) for k in range(len(candidates))]   # a short problem: all fit in memory at once
        pi, pj, pc = dtw(a, first, radius, penalty, rest, joint)
        k = int(np.argmin([cost(a, pi, pj, c) for c in every]))
        if k:
            pi, pj, pc = dtw(a, every[k], radius, penalty, rest, joint)
        return pi, pj, pc, k, every[k]
    ca, crest, cjoint = _coarser(a, rest, joint)
    coarse = [_halve(first)]
    pi, pj, _ = dtw(ca, coarse[0], radius, penalty, crest, cjoint)
    scores = [cost(ca, pi, pj, coarse[0])]
    for k in range(1, len(candidates)):
        coarse.append(_halve(rows(k)))   # the full-resolution rows are dropped again at once
        scores.append(cost(ca, pi, pj, coarse[k]))
    k = int(np.argmin(scores))
    if k:  # the coarse path again with the chosen rendition: the fine band follows its own warp
        pi, pj, _ = dtw(ca, coarse[k], radius, penalty, crest, cjoint)
    del coarse
    b = rows(k) if k else first
    lo, hi = _windows_from_path(pi, pj, n, m, radius)
    return (*_band_dtw(a, b, lo, hi, penalty, rest, joint), k, b)


def _coarser(a: np.ndarray, rest: np.ndarray | None, joint: np.ndarray | None):
    """The next coarser level: ``a`` at half the frames, a pause row only where both halves are, a joint
    column where either is."""
    return (_halve(a), None if rest is None else _halve_flags(rest, np.logical_and),
            None if joint is None else _halve_flags(joint, np.logical_or))


def _halve_flags(x: np.ndarray, op) -> np.ndarray:
    n = x.size // 2 * 2
    h = op(x[:n:2], x[1:n:2])
    return np.concatenate((h, x[-1:])) if x.size % 2 else h


def _halve(x: np.ndarray) -> np.ndarray:
    n = x.shape[0] // 2 * 2
    h = 0.5 * (x[:n:2] + x[1:n:2])
    if x.shape[0] % 2:
        h = np.concatenate((h, x[-1:]))
    return h
