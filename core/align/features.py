"""The aligner's view of audio: band-limited resampling to 16 kHz, 5 ms MFCC frames (+ deltas, per vocal-tract
warp), frame energy and the speech mask."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Iterator, Sequence

import numpy as np

RATE = 16000            # analysis sample rate
HOP = 80                # 5 ms
WIN = 400               # 25 ms
NFFT = 512
N_MELS = 26
N_CEPS = 13
FMIN, FMAX = 80.0, 7600.0
FRAME = HOP / RATE
# frames per FFT block: temporaries this small are reused from the heap, not faulted in afresh (MB-sized ones
# cost ~5 µs a page here, a third of a line's front end)
BLOCK = 64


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
        return normalise(self.ceps, self.energy)


# ---------------------------------------------------------------- resampling

def resample_blocks(x: np.ndarray, sr_in: int, sr_out: int) -> Iterator[np.ndarray]:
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
    core, margin = _block(p, q)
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


@functools.lru_cache(maxsize=None)
def _block(p: int, q: int) -> tuple[int, int]:
    """Input samples per resampling block (a multiple of ``q``, ~65536) and of margin each side (~1024): the
    nearest block whose FFT lengths in and out have no prime factor above 11. 48 kHz input (p/q = 1/3) would
    otherwise transform 3 · 13 · 1733 samples: ~15x slower, 58 ms for a 3-second line."""
    margin = q * max(1, -(-1024 // q))
    c0 = max(1, 65536 // q)
    for c in sorted(range(max(1, c0 - 2048), c0 + 2048), key=lambda c: (abs(c - c0), c)):
        n = c * q + 2 * margin
        if _smooth(n) and _smooth(n // q * p):
            return c * q, margin
    return c0 * q, margin


def _smooth(n: int) -> bool:
    for f in (2, 3, 5, 7, 11):
        while n % f == 0:
            n //= f
    return n == 1


def resample(x: np.ndarray, sr_in: int, sr_out: int = RATE) -> np.ndarray:
    """``x`` at ``sr_in`` Hz → float32 at ``sr_out`` Hz (FFT, band-limited)."""
    blocks = list(resample_blocks(x, sr_in, sr_out))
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


def spectrum(frames: np.ndarray, window: np.ndarray, nfft: int) -> np.ndarray:
    """Power spectra (float64) of windowed float32 frames zero-padded to ``nfft``. The FFT computes in float64
    either way (numpy 1.x; 2.x would compute float32 input in float32), but converting float32 frames inside it
    cost ~1000 page faults a call; it gets them here windowed, converted and padded in one buffer."""
    buf = np.zeros((frames.shape[0], nfft))
    np.multiply(frames, window, out=buf[:, :frames.shape[1]])   # float32 products, stored as float64
    power = np.abs(np.fft.rfft(buf))
    return np.square(power, out=power)


def raw_frames(blocks: Iterator[np.ndarray], n_samples: int,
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
            power = np.empty((b - a, NFFT // 2 + 1), np.float32)
            for c in range(0, b - a, BLOCK):
                p = spectrum(frames[c:c + BLOCK], _WINDOW, NFFT)
                energy[done + a + c:done + a + c + p.shape[0]] = 10.0 * np.log10(p[:, _LEVEL] @ _DEEMPH + 1e-10)
                power[c:c + p.shape[0]] = p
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


def levels(energy: np.ndarray) -> tuple[float, float]:
    """(noise floor, speech level) in dB of per-frame energies (5th and 95th percentiles, the floor at most 70 dB
    down)."""
    top = float(np.percentile(energy, 95))
    # the noise floor of the live signal: digital silence (padding, gated synthesizer output) would drag a
    # percentile far below a synthesizer's or a room's own floor and let quiet pauses count as speech
    # (unless the live signal has no quieter part of its own: then the digital silence is the floor)
    floor = float(np.percentile(energy, 5))
    live = energy[energy > -90.0]
    if live.size >= 10:
        live_floor = float(np.percentile(live, 5))
        if top - live_floor >= 20.0:
            floor = live_floor
    return max(floor, top - 70.0), top


def speech_mask(energy: np.ndarray, share: float = 0.3) -> np.ndarray:
    """Frames louder than an adaptive threshold ``share`` of the way from the noise floor to the speech level."""
    if energy.size == 0:
        return np.zeros(0, bool)
    floor, top = levels(energy)
    threshold = floor + max(share * (top - floor), 6.0)
    loud = energy > threshold
    # close 1–2 frame gaps and drop isolated clicks
    k = np.convolve(loud.astype(np.int8), np.ones(5, np.int8), "full")[2:-2]  # ("same" pads short input to 5)
    return (k >= 3) | (loud & (k >= 2))


def features(samples: np.ndarray, sample_rate: int) -> Features:
    """Normalised MFCC + deltas of mono ``samples`` (statistics from the speech frames only)."""
    samples = np.asarray(samples, dtype=np.float32)
    n16 = int(round(samples.size * RATE / sample_rate))
    ceps, energy = raw_frames(resample_blocks(samples, sample_rate, RATE), n16)
    return normalise(ceps[0], energy)


def normalise(ceps: np.ndarray, energy: np.ndarray) -> Features:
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
