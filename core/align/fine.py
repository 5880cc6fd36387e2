"""Phone boundaries below the first pass's 10 ms frames, on a 2.5 ms hop: speech onsets and ends at silences by
energy, per-transition offsets, and the largest spectral change near each boundary."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from .sphinx import Segment

RATE = 16000
HOP = 40                # 2.5 ms
WIN = 256               # 16 ms: short enough to place a change within a few ms
NFFT = 256
N_MELS, N_CEPS = 24, 13
BANDS = ((0, 6), (6, 14), (14, 24))   # mel bands of FineFrames.bands: low, mid, high
MIN_PHONE = 0.01        # s: no boundary moves closer than this to its phone's other end

# Speech after a silence starts where the energy climbs ONSET_RISE of the way from the silence's floor to the
# next 120 ms's peak, within ONSET_REACH of the first pass. PocketSphinx starts such phones ~30 ms early on
# human speech (the first state of its speech models soaks up the quiet before).
ONSET_RISE = 0.35
ONSET_REACH = 0.06
# … and speech before a silence ends where the energy falls below END_FALL of the way from the last phone's peak
# (within END_PEAK before the first pass's end) to the silence's floor, within END_REACH of the first pass
# (~20 ms late as a rule, but up to 250 ms over a breath or a fading tail at the end of a line: on the tuning
# speakers END_PEAK 0.12 → 0.3 s and END_REACH 0.1 → 0.2 s raised viseme agreement 86.1 → 86.8 %)
END_FALL = 0.5
END_REACH = 0.2
END_PEAK = 0.3
# s added to a boundary between phones of these classes (previous, next): where the first pass's boundaries sit
# against hand labels, fitted on the six tuning speakers of the human set (the check speakers untouched): the
# median offset per class pair, then each pair with ≥ 10 boundaries moved by the shift (2.5 ms grid) that puts the
# most of them within 20 ms, where that gains ≥ 1.5 boundaries. l, r, w and y are classes of their own (into r a
# vowel ends 10 ms earlier, into l 5 ms later; y's glide into its vowel runs 23 ms past the first pass's boundary)
TRANSITION_OFFSET = {
    ("vowel", "fric"): 0.0050, ("stop", "vowel"): 0.0053, ("stop", "fric"): 0.0032, ("nasal", "stop"): -0.0125,
    ("stop", "l"): 0.0066, ("stop", "r"): 0.0066, ("l", "vowel"): -0.0062, ("r", "vowel"): -0.0062,
    ("w", "vowel"): -0.0106, ("y", "vowel"): -0.0231, ("vowel", "vowel"): -0.0039, ("vowel", "nasal"): 0.0045,
    ("nasal", "vowel"): -0.0101, ("nasal", "fric"): 0.0054, ("l", "stop"): -0.0075, ("r", "stop"): -0.0075,
    ("vowel", "l"): 0.0050, ("vowel", "r"): -0.0100, ("fric", "fric"): -0.0075, ("fric", "w"): 0.0125,
    ("stop", "nasal"): 0.0075, ("stop", "stop"): 0.0175,
}
# a boundary then moves to the largest cepstral change nearby, weighed by a Gaussian of SNAP_SIGMA around it
SNAP_SIGMA = 0.012
SNAP_REACH = 0.02
SNAP_SPAN = 4           # frames each side of a boundary whose mean cepstra are compared (10 ms)

CLASSES = {c: frozenset(p.split()) for c, p in {
    "vowel": "aa ae ah ao aw ax ay eh er ey ih ix iy ow oy uh uw", "stop": "b d g k p t dx", "affr": "ch jh",
    "fric": "dh f hh s sh th v z zh", "nasal": "m n ng", "l": "l", "r": "r", "w": "w", "y": "y"}.items()}
_CLASS = {p: c for c, ps in CLASSES.items() for p in ps}


@dataclass(frozen=True)
class FineFrames:
    """Per 2.5 ms frame: normalised cepstra, energy in dB and the log energy of three bands (below ~800 Hz,
    ~800–2700 Hz, above); frame k is centred at ``k * HOP + WIN / 2``."""

    ceps: np.ndarray
    energy: np.ndarray
    bands: np.ndarray | None = None
    _loud: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def loud(self, share: float) -> np.ndarray:
        """features.speech_mask of the energy at ``share``, worked out once per share: the pauses, the line's edges
        and the stops' closures read the same one. Callers do not write into it."""
        mask = self._loud.get(share)
        if mask is None:
            from .features import speech_mask

            mask = self._loud[share] = speech_mask(self.energy, share)
        return mask

    def time(self, k) -> np.ndarray:
        return (np.asarray(k) * HOP + WIN / 2) / RATE

    def frame(self, t: float) -> int:
        return round((float(t) * RATE - WIN / 2) / HOP)   # Python floats: numpy scalars' round() is ~10x slower


def _mel_bank() -> np.ndarray:
    def mel(f):
        return 2595.0 * np.log10(1.0 + f / 700.0)

    edges = 700.0 * (10 ** (np.linspace(mel(80.0), mel(7600.0), N_MELS + 2) / 2595.0) - 1.0)
    freqs = np.fft.rfftfreq(NFFT, 1.0 / RATE)
    lo, mid, hi = edges[:-2, None], edges[1:-1, None], edges[2:, None]
    return np.maximum(0.0, np.minimum((freqs - lo) / (mid - lo), (hi - freqs) / (hi - mid))).astype(np.float32)


_BANK = _mel_bank()
_DCT = np.cos(np.pi / N_MELS * (np.arange(N_MELS)[None, :] + 0.5) * np.arange(N_CEPS)[:, None]).astype(np.float32)
_WINDOW = np.hamming(WIN).astype(np.float32)


def fine_frames(samples: np.ndarray, sample_rate: int) -> FineFrames:
    """Cepstra and energy of pre-emphasised audio every 2.5 ms (16 ms Hamming window)."""
    from .features import BLOCK, resample, spectrum

    x = np.asarray(samples, np.float32)
    if sample_rate != RATE:
        x = resample(x, sample_rate, RATE)
    x = np.append(x[:1], x[1:] - 0.97 * x[:-1]).astype(np.float32)
    if x.size < WIN:
        x = np.pad(x, (0, WIN - x.size))
    frames = np.lib.stride_tricks.sliding_window_view(x, WIN)[::HOP]
    mean_power, mel = np.empty(frames.shape[0]), np.empty((frames.shape[0], N_MELS))
    for a in range(0, frames.shape[0], BLOCK):
        power = spectrum(frames[a:a + BLOCK], _WINDOW, NFFT)
        mean_power[a:a + BLOCK] = np.add.reduce(power, axis=1) / power.shape[1]   # mean()'s arithmetic
        mel[a:a + BLOCK] = power @ _BANK.T
    energy = 10.0 * np.log10(mean_power + 1e-10)
    logmel = np.log(mel + 1e-8)
    ceps = logmel @ _DCT.T
    ceps = (ceps - ceps.mean(axis=0)) / (ceps.std(axis=0) + 1e-6)
    bands = np.stack([logmel[:, a:b].mean(axis=1) for a, b in BANDS], axis=1)
    return FineFrames(ceps.astype(np.float32), energy.astype(np.float32), bands.astype(np.float32))


def refine_boundaries(segs: Sequence[Segment], ff: FineFrames, snap: Callable | None = None,
                      energy: bool = True) -> list[Segment]:
    """The whole refinement in order: onsets after silences, transition offsets, boundaries between phones
    placed by ``snap`` (default: the spectral snap), ends before silences (the onsets and ends only with
    ``energy``). Labels, words and the number of segments stay as they are."""
    starts = np.array([s.start for s in segs], np.float64)
    labels = [s.phone for s in segs]
    ends_at = segs[-1].end if segs else 0.0
    if energy:
        starts = speech_onsets(labels, starts, ends_at, ff)
    starts = transition_offsets(labels, starts, ends_at)
    starts = (snap or spectral_snap)(labels, starts, ends_at, ff)
    if energy:
        starts = speech_ends(labels, starts, ends_at, ff)
    ends = np.append(starts[1:], ends_at)
    return [Segment(s.phone, float(a), float(b), s.word) for s, a, b in zip(segs, starts, ends)]


def _bounds(starts: np.ndarray, i: int, end: float) -> tuple[float, float]:
    """Where boundary ``i`` may go: MIN_PHONE inside both neighbours (a silence may shrink to 5 ms)."""
    nxt = starts[i + 1] if i + 1 < starts.size else end
    return starts[i - 1] + 0.005, nxt - MIN_PHONE


def speech_onsets(labels: Sequence[str], starts: np.ndarray, end: float, ff: FineFrames) -> np.ndarray:
    """Each phone after a silence starts where the energy has risen ONSET_RISE of the way to its peak."""
    out = np.array(starts, np.float64)
    e, n = ff.energy, ff.energy.size
    for i in range(1, len(labels)):
        if labels[i - 1] != "sil" or labels[i] == "sil":
            continue
        t = out[i]
        lo_t, hi_t = _bounds(out, i, end)
        if lo_t >= hi_t:
            continue
        lo, hi = max(ff.frame(max(t - ONSET_REACH, lo_t)), 0), min(ff.frame(min(t + ONSET_REACH, hi_t)), n - 1)
        top = min(ff.frame(t + 0.12), n - 1)
        quiet = ff.frame(t)
        if hi <= lo or top <= lo or quiet <= 0:
            continue
        before = e[max(ff.frame(out[i - 1]), quiet - 40, 0):quiet]   # the silence's last 100 ms at most
        if before.size == 0:
            continue
        floor = float(np.percentile(before, 20))
        peak = lo + int(np.argmax(e[lo:top]))
        level = floor + ONSET_RISE * (float(e[peak]) - floor)
        k = min(peak, hi)
        while k > lo and e[k - 1] >= level:
            k -= 1
        out[i] = min(max(float(ff.time(k)), lo_t), hi_t)
    return out


def speech_ends(labels: Sequence[str], starts: np.ndarray, end: float, ff: FineFrames) -> np.ndarray:
    """Each silence after speech starts where the energy has fallen END_FALL of the way from the peak of the phone
    before it to the silence's floor."""
    out = np.array(starts, np.float64)
    e, n = ff.energy, ff.energy.size
    for i in range(1, len(labels)):
        if labels[i] != "sil" or labels[i - 1] == "sil":
            continue
        t = out[i]
        sil_end = out[i + 1] if i + 1 < out.size else end
        lo_t, hi_t = out[i - 1] + MIN_PHONE, sil_end - 0.005
        if lo_t >= hi_t:
            continue
        lo, hi = max(ff.frame(max(t - END_REACH, lo_t)), 0), min(ff.frame(min(t + END_REACH, hi_t)), n - 1)
        top_lo = max(ff.frame(max(t - END_PEAK, out[i - 1])), 0)   # the last phone's own peak
        quiet_lo, quiet_hi = ff.frame(t), min(ff.frame(sil_end), n)
        if hi <= lo or hi <= top_lo or quiet_hi <= quiet_lo + 1:
            continue
        floor = float(np.percentile(e[quiet_lo:min(quiet_hi, quiet_lo + 40)], 20))
        peak = top_lo + int(np.argmax(e[top_lo:hi]))
        level = floor + END_FALL * (float(e[peak]) - floor)
        k = max(peak, lo)
        while k < hi and e[k + 1] >= level:
            k += 1
        out[i] = min(max(float(ff.time(k + 1)), lo_t), hi_t)
    return out


def transition_offsets(labels: Sequence[str], starts: np.ndarray, end: float) -> np.ndarray:
    """Boundaries between two phones moved by TRANSITION_OFFSET of their classes."""
    out = np.array(starts, np.float64)
    for i in range(1, len(labels)):
        shift = TRANSITION_OFFSET.get((_CLASS.get(labels[i - 1], ""), _CLASS.get(labels[i], "")), 0.0)
        if shift:
            lo_t, hi_t = out[i - 1] + MIN_PHONE, (out[i + 1] if i + 1 < out.size else end) - MIN_PHONE
            if lo_t < hi_t:
                out[i] = min(max(out[i] + shift, lo_t), hi_t)
    return out


def mean_change(c: np.ndarray, w: int, cs: np.ndarray | None = None) -> np.ndarray:
    """Per frame k: the distance between the mean of the ``w`` frames after k and of the ``w`` before (one peak at
    a sudden change; two frames ``w`` apart would peak twice, either side of it, while one of them straddles it).
    ``cs``: :func:`running_sum` of ``c`` when the caller has it."""
    n = c.shape[0]
    out = np.zeros(n)
    if n <= 2 * w + 1:
        return out
    cs = running_sum(c) if cs is None else cs
    m = n - 2 * w - 1   # frames k = w … n - w - 2
    out[w:n - w - 1] = np.linalg.norm((cs[2 * w + 1:2 * w + 1 + m] - cs[w + 1:w + 1 + m]) - (cs[w:w + m] - cs[:m]),
                                      axis=1) / w
    return out


def running_sum(c: np.ndarray) -> np.ndarray:
    """Row k: the sum (float64) of the first k rows of ``c``."""
    return np.vstack([np.zeros((1, c.shape[1])), np.cumsum(c, axis=0, dtype=np.float64)])


def spectral_snap(labels: Sequence[str], starts: np.ndarray, end: float, ff: FineFrames) -> np.ndarray:
    """Boundaries between two phones moved to the largest cepstral change within SNAP_REACH (near ones weigh
    more)."""
    out = np.array(starts, np.float64)
    c, n, w = ff.ceps, ff.ceps.shape[0], SNAP_SPAN
    if n <= 2 * w + 1:
        return out
    change = mean_change(c, w)
    for i in range(1, len(labels)):
        if labels[i] == "sil" or labels[i - 1] == "sil":
            continue
        t = out[i]
        lo_t, hi_t = out[i - 1] + MIN_PHONE, (out[i + 1] if i + 1 < out.size else end) - MIN_PHONE
        ks = np.arange(max(ff.frame(max(t - SNAP_REACH, lo_t)), w), min(ff.frame(min(t + SNAP_REACH, hi_t)), n - w - 1) + 1)
        if ks.size == 0:
            continue
        ts = ff.time(ks)
        ok = (ts >= lo_t) & (ts <= hi_t)
        if not ok.any():
            continue
        weight = change[ks] * np.exp(-0.5 * ((ts - t) / SNAP_SIGMA) ** 2)
        weight[~ok] = -1.0
        out[i] = float(ts[int(np.argmax(weight))])
    return out
