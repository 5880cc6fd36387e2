"""Forced alignment without a model: MFCC + multi-scale banded DTW of audio against an eSpeak rendition of its
transcript whose phone times are known; reference phone boundaries are mapped through the warp path."""

from __future__ import annotations

import bisect
import math
import re
from array import array
from dataclasses import dataclass
from typing import Iterator, Sequence

import numpy as np

from .errors import AudioError, SpeechError
from .phonemes import PhoneSet
from .resegment import resegment
from .script import Script

RATE = 16000            # analysis sample rate
HOP = 80                # 5 ms
WIN = 400               # 25 ms
NFFT = 512
N_MELS = 26
N_CEPS = 13
FMIN, FMAX = 80.0, 7600.0
FRAME = HOP / RATE
MIN_PAUSE = 0.30        # s: silences at least this long are cut out before the DTW …
PAUSE_KEEP = 0.08       # s: … keeping this much of each edge, so boundaries next to them stay in real time
ONSET_LEAD = 0.02       # s: speech after a pause starts this long before the speech mask's edge
RADIUS = 24             # frames: band half-width around the projected coarse path
FULL_CELLS = 4_000_000  # the coarsest level runs unconstrained below this many cells
STEP_PENALTY = 0.15     # × median frame distance, on every non-diagonal step
JOINT_PAUSE = 0.17      # s: silences at least this long fall between words (shorter ones may be a stop's closure)
JOINT_SLACK = 4         # frames either side of a reference word boundary where a pause may fall
PAUSE_COST = 1.0        # × median frame distance: a pause frame aligned inside a word of the reference
# words below this are listed to the user: a fit no better than the worst tenth of correctly transcribed words
# (confidence measures how well a word's audio fits its phones, not how exactly its onset is timed)
CONFIDENCE_THRESHOLD = 0.25
CONFIDENCE_SHIFTS = (0.25, 0.4, 0.55, 0.7, 0.85, 1.0)  # s: reference offsets a word is compared against
# a line whose median word confidence is below this is reported as not matching its audio: on the eval sets
# 95 % of lines aligned to another sentence's audio fall below it, and 95 % of correct ones stay above
MISMATCH_MEDIAN = 0.25
RATIO_GOOD, RATIO_BAD = 0.72, 1.04  # path cost / mismatched cost → confidence 1 and 0
REFERENCE_VOICE = "en-us"
REFERENCE_RATE = 175
# frequency warps of the reference (vocal-tract length: 1.2 ≈ a woman's formants against eSpeak's male voice,
# 1.35 a child's, 0.8 a very deep voice); each is scored along the coarse warp path and the best fitting one
# is aligned. On the held-out Festival female voice this did better than an eSpeak female variant (onset p90
# 62 ms against 70); 1.35 took a child-like voice (Festival and Flite slt, formants ×1.25–1.3) from onset p90
# 108 ms to 50, and 0.8 a very deep one (Flite awb ×0.75) from 110 ms to 52
REFERENCE_WARPS = (1.0, 0.8, 0.9, 1.1, 1.2, 1.35)
# s: mapped boundaries move this much earlier. Labelled speech (Festival's diphone and HTS voices) puts a
# boundary 7–15 ms before eSpeak's events and the spectral change; eSpeak's own renditions put it 2 ms before
# ours. Half the labelled-speech lead serves both conventions within a few ms
LABEL_LEAD = 0.005
SNAP_REACH = 4          # frames: reference boundaries move to the largest spectral change this close


@dataclass(frozen=True)
class Features:
    """Per-frame (5 ms) normalised MFCC + deltas, frame energy in dB and the speech mask."""

    mfcc: np.ndarray       # (frames, 2 * N_CEPS) float16
    energy: np.ndarray     # (frames,) dB
    speech: np.ndarray     # (frames,) bool

    @property
    def frames(self) -> int:
        return int(self.energy.size)


@dataclass(frozen=True)
class Rendition:
    """Raw cepstra of another rendition of the same audio frames (a frequency-warped reference), normalised
    only when asked: the alternatives of an hour-long reference stay small until one is chosen."""

    ceps: np.ndarray       # (frames, N_CEPS) float16
    energy: np.ndarray

    def features(self) -> Features:
        return _normalise(self.ceps, self.energy)


# ---------------------------------------------------------------- resampling

def _resample_blocks(x: np.ndarray, sr_in: int, sr_out: int) -> Iterator[np.ndarray]:
    """Band-limited resampling by FFT on overlapping blocks (memory stays flat for hour-long input)."""
    x = np.asarray(x, dtype=np.float32)
    n_out_total = int(round(x.size * sr_out / sr_in))
    if sr_in == sr_out:
        for s in range(0, x.size, 1 << 20):
            yield x[s:s + (1 << 20)]
        return
    g = math.gcd(int(sr_in), int(sr_out))
    p, q = sr_out // g, sr_in // g
    if q > 8192:  # odd rates: no short exact block period; linear interpolation is enough for analysis
        step = sr_in / sr_out
        for s in range(0, n_out_total, 1 << 18):
            pos = np.arange(s, min(s + (1 << 18), n_out_total)) * step
            yield np.interp(pos, np.arange(x.size), x).astype(np.float32)
        return
    core = q * max(1, 65536 // q)
    margin = q * max(1, -(-1024 // q))
    out_core, out_margin = core * p // q, margin * p // q
    produced = 0
    taper = None
    for s in range(0, x.size, core):
        seg = x[max(s - margin, 0):s + core + margin]
        lead = margin - (s - max(s - margin, 0))
        seg = np.pad(seg, (lead, core + 2 * margin - lead - seg.size))
        n_in = seg.size
        n_out = n_in * p // q
        spec = np.fft.rfft(seg)
        keep = min(spec.size, n_out // 2 + 1)
        spec = spec[:keep]
        if taper is None or taper.size != keep:
            edge = max(keep // 20, 1)  # raised-cosine roll-off at the new Nyquist: less ringing
            taper = np.ones(keep)
            taper[-edge:] = 0.5 + 0.5 * np.cos(np.linspace(0, np.pi, edge))
        y = np.fft.irfft(spec * taper, n_out) * (n_out / n_in)
        y = y[out_margin:out_margin + out_core].astype(np.float32)
        y = y[:max(n_out_total - produced, 0)]
        produced += y.size
        yield y


def resample(x: np.ndarray, sr_in: int, sr_out: int = RATE) -> np.ndarray:
    """``x`` at ``sr_in`` Hz → float32 at ``sr_out`` Hz (FFT, band-limited)."""
    blocks = list(_resample_blocks(x, sr_in, sr_out))
    return np.concatenate(blocks) if blocks else np.zeros(0, np.float32)


# ---------------------------------------------------------------- features

def _mel_filters(warp: float = 1.0) -> np.ndarray:
    """Triangular mel filters; ``warp`` > 1 reads the spectrum lower down, as if the vocal tract were shorter
    (every formant moved up by that factor)."""
    def mel(f):
        return 2595.0 * np.log10(1.0 + f / 700.0)

    edges = 700.0 * (10 ** (np.linspace(mel(FMIN), mel(FMAX), N_MELS + 2) / 2595.0) - 1.0) / warp
    freqs = np.fft.rfftfreq(NFFT, 1.0 / RATE)
    lo, mid, hi = edges[:-2, None], edges[1:-1, None], edges[2:, None]
    bank = np.maximum(0.0, np.minimum((freqs - lo) / (mid - lo), (hi - freqs) / (hi - mid)))
    return bank.astype(np.float32)


_MEL = _mel_filters()
_DCT = (np.cos(np.pi / N_MELS * (np.arange(N_MELS)[None, :] + 0.5) * np.arange(N_CEPS)[:, None])
        * np.sqrt(2.0 / N_MELS)).astype(np.float32)
_LIFTER = (1 + 11.0 * np.sin(np.pi * np.arange(N_CEPS) / 22.0)).astype(np.float32)
_WINDOW = np.hamming(WIN).astype(np.float32)
_FREQS = np.fft.rfftfreq(NFFT, 1.0 / RATE)
# frame energy for the speech mask: the pre-emphasis undone and only 100 Hz–4 kHz, where voiced speech has its
# energy (a pre-emphasised full band is dominated by white noise: 7 dB between speech and pauses at 20 dB SNR)
_LEVEL = (_FREQS >= 100) & (_FREQS <= 4000)
_DEEMPH = (1.0 / np.abs(1.0 - 0.97 * np.exp(-2j * np.pi * _FREQS / RATE)) ** 2)[_LEVEL].astype(np.float32)


def _raw_frames(blocks: Iterator[np.ndarray], n_samples: int,
                warps: Sequence[float] = (1.0,)) -> tuple[np.ndarray, np.ndarray]:
    """Cepstra (lifted; one set per frequency warp, shape (warps, frames, N_CEPS)) and energy in dB of every
    5 ms frame of a 16 kHz stream."""
    n_frames = n_samples // HOP
    banks = [_MEL if w == 1.0 else _mel_filters(w) for w in warps]
    ceps = np.empty((len(banks), n_frames, N_CEPS), np.float32)
    energy = np.empty(n_frames, np.float32)
    carry = np.zeros(0, np.float32)
    last = np.float32(0.0)
    done = 0

    def run(buf: np.ndarray) -> int:
        nonlocal done
        count = min((buf.size - WIN) // HOP + 1 if buf.size >= WIN else 0, n_frames - done)
        for a in range(0, count, 4096):
            b = min(a + 4096, count)
            frames = np.lib.stride_tricks.sliding_window_view(buf[a * HOP:(b - 1) * HOP + WIN], WIN)[::HOP]
            power = np.abs(np.fft.rfft(frames * _WINDOW, NFFT)) ** 2
            energy[done + a:done + b] = 10.0 * np.log10(power[:, _LEVEL] @ _DEEMPH + 1e-10)
            power = power.astype(np.float32)
            for w, bank in enumerate(banks):
                logmel = np.log(power @ bank.T + 1e-8)
                ceps[w, done + a:done + b] = (logmel @ _DCT.T) * _LIFTER
        done += count
        return count

    for block in _with_tail(blocks, pad=WIN):
        if block.size == 0:
            continue
        emph = np.empty_like(block)
        emph[0] = block[0] - 0.97 * last
        emph[1:] = block[1:] - 0.97 * block[:-1]
        last = block[-1]
        buf = np.concatenate((carry, emph))
        used = run(buf)
        carry = buf[used * HOP:]
    return ceps[:, :done], energy[:done]


def _with_tail(blocks: Iterator[np.ndarray], pad: int) -> Iterator[np.ndarray]:
    yield from blocks
    yield np.zeros(pad, np.float32)  # the last frames see zeros past the end


def speech_mask(energy: np.ndarray) -> np.ndarray:
    """Frames louder than an adaptive threshold between the noise floor and the speech level."""
    if energy.size == 0:
        return np.zeros(0, bool)
    top = float(np.percentile(energy, 95))
    # the noise floor of the live signal: digital silence (padding, gated synthesizer output) would drag a
    # percentile far below a synthesizer's or a room's own floor and let quiet pauses count as speech
    # (unless the live signal has no quieter part of its own: then the digital silence is the floor)
    floor = float(np.percentile(energy, 5))
    live = energy[energy > -90.0]
    if live.size >= 10 and top - float(np.percentile(live, 5)) >= 20.0:
        floor = float(np.percentile(live, 5))
    floor = max(floor, top - 70.0)
    threshold = floor + max(0.3 * (top - floor), 6.0)
    loud = energy > threshold
    # close 1–2 frame gaps and drop isolated clicks
    k = np.convolve(loud.astype(np.int8), np.ones(5, np.int8), "full")[2:-2]  # ("same" pads short input to 5)
    return (k >= 3) | (loud & (k >= 2))


def features(samples: np.ndarray, sample_rate: int) -> Features:
    """Normalised MFCC + deltas of mono ``samples`` (statistics from the speech frames only)."""
    samples = np.asarray(samples, dtype=np.float32)
    n16 = int(round(samples.size * RATE / sample_rate))
    ceps, energy = _raw_frames(_resample_blocks(samples, sample_rate, RATE), n16)
    return _normalise(ceps[0], energy)


def _normalise(ceps: np.ndarray, energy: np.ndarray) -> Features:
    speech = speech_mask(energy)
    stats = ceps[speech] if speech.sum() >= 10 else ceps
    if stats.shape[0] == 0:
        return Features(np.zeros((0, 2 * N_CEPS), np.float16), energy, speech)
    mu = stats.mean(axis=0, dtype=np.float64)
    sd = stats.std(axis=0, dtype=np.float64) + 1e-3
    del stats
    n = ceps.shape[0]
    feats = np.empty((n, 2 * N_CEPS), np.float16)  # half floats: an hour fits in memory
    block = 1 << 15
    for s in range(0, n, block):  # in blocks (with the deltas' two frames of context): no full-size temporaries
        a, e = max(s - 2, 0), min(s + block + 2, n)
        static = ((ceps[a:e] - mu) / sd).astype(np.float32)
        if a == 0 or e == n:
            static = np.pad(static, ((2 - (s - a), 2 - (e - min(s + block, n))), (0, 0)), mode="edge")
        core = static[2:-2]
        feats[s:s + core.shape[0], :N_CEPS] = core
        feats[s:s + core.shape[0], N_CEPS:] = ((static[3:-1] - static[1:-3]) + 2.0 * (static[4:] - static[:-4])) / 5.0
    return Features(feats, energy, speech)


# ---------------------------------------------------------------- pauses

def pause_runs(speech: np.ndarray, min_frames: int) -> np.ndarray:
    """(start, end) frame ranges of non-speech runs of at least ``min_frames`` (edges of the file always)."""
    if speech.size == 0:
        return np.zeros((0, 2), int)
    d = np.diff(np.concatenate(([1], speech.astype(np.int8), [1])))
    starts, ends = np.flatnonzero(d == -1), np.flatnonzero(d == 1)
    length = ends - starts
    edge = (starts == 0) | (ends == speech.size)
    keep = (length >= min_frames) | (edge & (length > 0))
    return np.stack((starts[keep], ends[keep]), axis=1)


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


# ---------------------------------------------------------------- DTW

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


# ---------------------------------------------------------------- alignment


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


# ---------------------------------------------------------------- transcript → aligned utterance

CHUNK_CHARS = 800


def _chunks(text: str) -> list[tuple[int, int]]:
    """Character ranges of ``text`` split after sentence ends, each about CHUNK_CHARS long."""
    if len(text) <= CHUNK_CHARS:
        return [(0, len(text))]
    ends = [m.end() for m in re.finditer(r"[.!?;:]+[\"')\]]*\s+", text)]
    # unpunctuated text (a speech recogniser's transcript) is cut after a comma, else after a space
    commas = [m.end() for m in re.finditer(r",\s+", text)]
    spaces = [m.end() for m in re.finditer(r"\s+", text)]
    out, start = [], 0
    while len(text) - start > 2 * CHUNK_CHARS:
        for cuts in (ends, commas, spaces):
            i = bisect.bisect_left(cuts, start + CHUNK_CHARS)
            if i < len(cuts) and cuts[i] <= start + 2 * CHUNK_CHARS:
                out.append((start, cuts[i]))
                start = cuts[i]
                break
        else:
            out.append((start, start + 2 * CHUNK_CHARS))   # one 1600-character word: cut anyway
            start += 2 * CHUNK_CHARS
    for c in ends:
        if c - start >= CHUNK_CHARS:
            out.append((start, c))
            start = c
    if start < len(text):
        out.append((start, len(text)))
    return out


def reference(script: Script, phoneset: PhoneSet, voice: str = REFERENCE_VOICE, rate: int = REFERENCE_RATE,
              warps: Sequence[float] = (1.0,)):
    """The transcript spoken by the bundled eSpeak, sentence groups at a time: (Features, Utterance without audio).

    With several frequency ``warps`` the first item is a list: the Features of the first warp, then a
    Rendition of each other."""
    from .speech import espeak
    from .utterance import TimedSymbol, build_utterance

    symbols: list[TimedSymbol] = []
    ceps: list[list[np.ndarray]] = [[] for _ in warps]
    energy = []
    offset = 0
    sr = 22050
    for a, b in _chunks(script.text):
        piece = script.text[a:b]
        if not piece.strip():
            continue
        raw = espeak.synthesize(piece, voice, rate, 50)
        sr = raw.sample_rate
        unit = HOP * sr // math.gcd(HOP * sr, RATE)  # whole 5 ms frames at the analysis rate
        n = raw.samples.size
        padded = -(-max(n, 1) // unit) * unit
        x = np.pad(raw.samples, (0, padded - n))
        events = raw.events
        for i, ev in enumerate(events):
            end = events[i + 1].sample if i + 1 < len(events) else n
            symbols.append(TimedSymbol(ev.ipa, (offset + ev.sample) / sr, (offset + end) / sr, ev.char + a))
        c, e = _raw_frames(_resample_blocks(x, sr, RATE), int(round(padded * RATE / sr)), warps)
        for w in range(len(warps)):
            ceps[w].append(c[w].astype(np.float16))
        energy.append(e)
        offset += padded
        del raw, x
    energy = np.concatenate(energy)
    per_warp = []
    for w in range(len(warps)):
        per_warp.append(np.concatenate(ceps[w]))
        ceps[w] = None
    feats = _normalise(per_warp[0], energy)
    if len(warps) > 1:
        feats = [feats] + [Rendition(c, energy) for c in per_warp[1:]]
    utt = build_utterance(script, symbols, phoneset, samples=np.zeros(0, np.float32), sample_rate=sr,
                          duration=offset / sr, voice=voice, rate=rate, pitch=50, backend="espeak")
    return feats, utt


STOPS = frozenset({"b", "d", "g", "p", "t", "k", "ch", "jh"})
CLOSURE_MAX = 0.15      # s: longest stop closure looked for before eSpeak's release-time stop event
CLOSURE_DROP = 20.0     # dB below the preceding phone's peak: the closure's silence or voice bar
CLOSURE_MIN_DROP = 10.0  # dB: a smaller dip than this is no closure


def closure_onsets(phones: Sequence[tuple[str, float, float]], energy: np.ndarray) -> np.ndarray:
    """Phone start times with every stop (and affricate) starting where its closure does.

    eSpeak times a stop from its release and leaves the closure's silence in the phone before; speech
    labelling (and the lips: the b/m/p closure *is* the mouth shape) counts the closure as part of the stop.
    ``phones`` are (id, start, end) over the audio whose 5 ms frame energies (dB) are ``energy``.
    """
    starts = np.array([p[1] for p in phones], np.float64)
    for i in range(1, len(phones)):
        ph, t = phones[i][0], phones[i][1]
        prev = phones[i - 1]
        if ph not in STOPS or prev[0] == "sil":
            continue
        lo_t = max(prev[1] + 0.02, t - CLOSURE_MAX)
        k_lo, k_hi = int(math.ceil(lo_t / FRAME)), min(int(round(t / FRAME)) + 1, energy.size)
        p0 = int(prev[1] / FRAME)
        if k_hi - k_lo < 2 or p0 >= k_hi:
            continue
        # the closure: energy well below the phone before it (a vowel's peak is 20 dB up; a fricative's or a
        # released stop's noise may stand only ~10 dB over the closure, so halfway down counts too)
        peak = float(energy[p0:k_hi].max())
        floor = float(energy[k_lo:k_hi].min())
        level = peak - CLOSURE_DROP
        if peak - floor >= CLOSURE_MIN_DROP:
            level = max(level, 0.5 * (peak + floor))
        low = energy[k_lo:k_hi] < level
        if not low.any():
            continue
        j = int(np.flatnonzero(low)[-1])
        while j > 0 and low[j - 1]:
            j -= 1
        starts[i] = min(max((k_lo + j) * FRAME, starts[i - 1] + FRAME), t)
    return starts


def spectral_snap(labels, starts, original, feats: Features, reach: int) -> np.ndarray:
    """Phone starts moved to the largest spectral change within ``reach`` frames (not stops' closures)."""
    m = feats.mfcc[:, :N_CEPS].astype(np.float32)
    n = m.shape[0]
    # d[k]: the change from frame k-2 to frame k+1
    d = np.zeros(n + 1)
    d[2:n - 1] = np.linalg.norm(m[3:] - m[:-3], axis=1)[: n - 3]  # m[k+1] - m[k-2] at index k
    out = np.array(starts, np.float64)
    shift = WIN / 2 / RATE - FRAME / 2   # the change between frames k-2 and k+1 is centred here past k * FRAME
    for i in range(1, len(labels)):
        if labels[i] == "sil" or labels[i - 1] == "sil" or out[i] != original[i]:
            continue
        k = int(round((out[i] - shift) / FRAME))
        a, b = max(k - reach, 1), min(k + reach + 1, n - 1)
        if b <= a:
            continue
        j = a + int(np.argmax(d[a:b]))
        out[i] = j * FRAME + shift
    out[1:] = np.maximum(out[1:], out[:-1] + 0.5 * FRAME)
    return out


LIQUIDS = frozenset({"l", "r"})
LIQUID_SHARE = 0.4      # of a vowel + liquid span, at least, for the liquid


def _liquid_onsets(phones, starts: np.ndarray, phoneset: PhoneSet) -> np.ndarray:
    """eSpeak gives a liquid after a vowel of its word about a quarter of the two (its r-coloured vowels split
    the same way); speech labels and other synthesizers give it 0.4–0.55, the vowel's glide into it counted
    with the liquid. The reference's liquid starts earlier accordingly."""
    out = np.array(starts, np.float64)
    for i in range(1, len(phones)):
        p, v = phones[i], phones[i - 1]
        if p.phone in LIQUIDS and p.word is not None and v.word == p.word and phoneset.is_vowel(v.phone):
            end = out[i + 1] if i + 1 < len(out) else p.end
            out[i] = min(out[i], end - LIQUID_SHARE * (end - out[i - 1]))
    return out


def _peak(x: np.ndarray) -> float:
    """Largest absolute sample, block by block (np.abs of an hour of audio would be a 300 MB copy)."""
    step = 1 << 20
    return max((float(np.abs(x[s:s + step]).max()) for s in range(0, x.size, step)), default=0.0)


def _joints(phones, starts: np.ndarray) -> list[tuple[float, float]]:
    """Reference time ranges between consecutive words: last phone of one word to the (closure) start of the next."""
    out = []
    last_end = None
    prev_word = None
    for p, s in zip(phones, starts):
        if p.word is None:
            continue
        if p.word != prev_word:
            if last_end is not None:
                out.append((min(last_end, s), max(last_end, s)))
            prev_word = p.word
        last_end = p.end
    return out


def _speech_frames(f: Features) -> int:
    runs = pause_runs(f.speech, int(round(MIN_PAUSE / FRAME)))
    return max(int(f.frames - (runs[:, 1] - runs[:, 0]).sum()) if runs.size else f.frames, 1)


def align_transcript(samples: np.ndarray, sample_rate: int, script: Script, phoneset: PhoneSet, *,
                     backend: str = "recording", voice: str = "", rate: int = 0, pitch: int = 0,
                     threshold: float = CONFIDENCE_THRESHOLD, reference_voice: str = REFERENCE_VOICE,
                     keep_samples: bool = True):
    """Mono audio + parsed transcript → Utterance with aligned phones and words (``WordTiming.confidence``)."""
    from .utterance import Phone, Utterance, word_timings

    samples = np.asarray(samples, dtype=np.float32)
    duration = samples.size / sample_rate
    if duration < 0.1:
        raise AudioError(f"the audio is {1000 * duration:.0f} ms long: too short to hold speech to align")
    target = features(samples, sample_rate)
    if target.frames < 5 or target.speech.sum() < 5 or _peak(samples) < 1e-4:
        raise AudioError("the audio contains no speech (silence only): nothing to align the transcript to")
    if not any(ch.isalnum() for ch in script.text):
        raise SpeechError(f"the transcript {script.text!r} has no words to align (only punctuation or spaces)")
    ref_feats, ref = reference(script, phoneset, reference_voice, REFERENCE_RATE, warps=REFERENCE_WARPS)
    if not any(p.phone != "sil" for p in ref.phones) or _speech_frames(ref_feats[0]) < 5:
        raise SpeechError(f"the transcript {script.text!r} gives nothing to speak: no phones to align")
    # speak the reference about as fast as the target: the warp then stays near the diagonal
    ratio = _speech_frames(ref_feats[0]) / _speech_frames(target)
    if abs(ratio - 1.0) > 0.12:
        new_rate = int(np.clip(round(REFERENCE_RATE * ratio), 80, 450))
        if new_rate != REFERENCE_RATE:
            del ref_feats, ref   # an hour's reference is ~100 MB: not two at once
            ref_feats, ref = reference(script, phoneset, reference_voice, new_rate, warps=REFERENCE_WARPS)
    phones = ref.phones
    starts0 = np.array([p.start for p in phones])
    moved = closure_onsets([(p.phone, p.start, p.end) for p in phones], ref_feats[0].energy)
    # eSpeak reports a phone after its transition has begun (liquids, glides, nasals: 10–25 ms late against
    # speech labels); the reference's own largest spectral change nearby marks the boundary instead
    moved = spectral_snap([p.phone for p in phones], moved, starts0, ref_feats[0], SNAP_REACH)
    moved = _liquid_onsets(phones, moved, phoneset)
    edges = np.append(moved, phones[-1].end)
    closed = (starts0 - moved)[(starts0 - moved) > FRAME]
    spans = [(w.start, w.end) for w in ref.words]
    al = warp(target, ref_feats, edges, spans, joints=_joints(phones, moved))
    times = np.clip(al.boundaries - LABEL_LEAD, 0.0, duration)
    times[0], times[-1] = 0.0, duration
    out = _fit_pauses([(p.phone, p.ipa, p.word, p.stress) for p in phones], times, al, duration)
    # the boundaries settle on the speaker's own spectra: phone models from this audio, a short Viterbi pass
    ns, ne = resegment(target.mfcc, [o[0][0] for o in out], np.array([o[1] for o in out]),
                       np.array([o[2] for o in out]), FRAME)
    ns[0], ne[-1] = 0.0, duration
    out = [(o[0], float(a), float(b)) for o, a, b in zip(out, ns, ne)]
    # a stop after silence starts with a closure the audio cannot show (silence either way): give it the
    # reference's typical closure (the median eSpeak closure of this transcript), so the lips close before
    # the release as they do inside speech
    lead = float(np.median(closed)) if closed.size else 0.0
    for i in range(1, len(out)):
        (lab, s0, e0), (plab, ps0, pe0) = out[i], out[i - 1]
        if lab[0] in STOPS and plab[0] == "sil" and pe0 - ps0 > 2 * lead:
            out[i - 1] = (plab, ps0, s0 - lead)
            out[i] = (lab, s0 - lead, e0)
    phone_objs = tuple(Phone(ph, ipa, s, e, w, st) for (ph, ipa, w, st), s, e in out)
    words = word_timings(script, phone_objs, al.confidence)
    conf = tuple(w.confidence for w in words)
    warnings = list(ref.warnings)
    low = [(w, c) for w, c in zip(words, conf) if c < threshold]
    if len(words) >= 3 and float(np.median(conf)) < MISMATCH_MEDIAN:
        if max(conf) < 0.05:
            raise AudioError("the transcript does not match the audio: no word could be aligned with any "
                             "confidence (check that the text is what is spoken)")
        warnings.append(f"the transcript may not match the audio: {len(low)} of {len(words)} words aligned "
                        f"with low confidence (below {threshold:g}); check the text")
    elif low:
        listed = ", ".join(f"{w.text!r} at {w.start:.2f} s ({c:.2f})" for w, c in low[:12])
        more = f" and {len(low) - 12} more" if len(low) > 12 else ""
        warnings.append(f"{len(low)} word(s) aligned with low confidence: {listed}{more}")
    pauses = tuple((p.start, p.end) for p in phone_objs if p.phone == "sil")
    utt = Utterance(script.text, samples if keep_samples else np.zeros(0, np.float32), sample_rate, duration,
                    phone_objs, tuple(words), pauses, voice, rate, pitch, backend, tuple(warnings))
    return utt


def _fit_pauses(labels: list, times: np.ndarray, al: Alignment, duration: float) -> list:
    """Phones with mapped times, made to leave the target's long pauses and edge silences as ``sil``."""
    starts, ends = times[:-1].copy(), times[1:].copy()
    regions = list(al.pauses)
    if not regions or regions[0][0] > 0.0:
        regions.insert(0, (0.0, al.speech[0]))
    if regions[-1][1] < duration - 1e-9:
        regions.append((al.speech[1], duration))
    speechy = np.array([lab[0] != "sil" for lab in labels])
    # the speech mask finds a pause's edges a little inside it (weak onsets and decays under its threshold):
    # within half the kept margin the warp decides, not the mask
    # a phone the warp puts deeper into the pause is cut at the pause's start (+ trust) or starts at its end
    # less ONSET_LEAD (soft onsets — fricatives, h — sit under the mask's threshold, while a sharp one is found
    # up to a window early; 20 ms did best on the eval sets)
    trust = PAUSE_KEEP / 2
    for ps0, pe0 in regions:
        ps = ps0 if ps0 <= 0.0 else ps0 + trust
        pe = pe0 if pe0 >= duration - 1e-9 else pe0 - trust
        if pe <= ps:
            continue
        cs, ce = ps, (pe0 if pe0 >= duration - 1e-9 else pe0 - ONSET_LEAD)   # where clipped phones end / start
        hit = np.flatnonzero(speechy & (starts < pe) & (ends > ps))
        mid = 0.5 * (ps + pe)
        for k in hit:
            s, e = starts[k], ends[k]
            # which side of the pause the phone belongs to: its word's side if the rest of the word is on
            # one side, else the side it overlaps more outside the pause (a stop's closure maps into the
            # silence, so a word-initial stop can straddle it), else the nearer edge
            before, after = max(min(e, ps) - s, 0.0), max(e - max(s, pe), 0.0)
            side = "before" if before > after else "after" if after > before else (
                "before" if 0.5 * (s + e) < mid else "after")
            w = labels[k][2]
            if w is not None:
                mates = [j for j in range(len(labels)) if labels[j][2] == w and j != k]
                later = any(times[j] >= pe - 1e-9 for j in mates)
                earlier = any(times[j + 1] <= ps + 1e-9 for j in mates)
                if later != earlier:
                    side = "after" if later else "before"
            # (at least a frame each: a phone mapped into the silence is kept, not dropped)
            if side == "before":
                starts[k], ends[k] = min(s, cs - FRAME), cs
            else:
                starts[k], ends[k] = ce, max(e, ce + FRAME)
    # rebuild a contiguous sequence: speech phones keep their times, gaps become silence
    out = []
    cursor = 0.0
    order = np.flatnonzero(speechy)
    for k in order:
        s = max(starts[k], cursor)
        e = max(ends[k], s)
        if s > cursor + 1e-6:
            out.append((("sil", "", None, None), cursor, s))
        if e > s:
            out.append((labels[k], s, e))
        cursor = max(cursor, e)
    if duration > cursor + 1e-6:
        out.append((("sil", "", None, None), cursor, duration))
    merged = []
    for item in out:
        if merged and item[0][0] == "sil" and merged[-1][0][0] == "sil":
            merged[-1] = (merged[-1][0], merged[-1][1], item[2])
        else:
            merged.append(item)
    return [(lab, float(s), float(e)) for lab, s, e in merged]
