"""Audio files in: anything soundfile reads, at any rate, as mono float32."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import AudioError

BLOCK = 1 << 20


def read_audio(path: str | Path) -> tuple[np.ndarray, int]:
    """Any file soundfile reads (WAV, FLAC, OGG, MP3 …), any rate → mono float32 and its rate (read in blocks)."""
    import soundfile

    path = Path(path)
    if not path.exists():
        raise AudioError(f"audio file {path} does not exist")
    if path.is_dir():
        raise AudioError(f"{path} is a folder, not an audio file")
    try:
        with soundfile.SoundFile(str(path)) as f:
            sr, channels, frames = f.samplerate, f.channels, f.frames
            if frames <= 0 or sr <= 0:
                raise AudioError(f"audio file {path} is empty")
            out = np.empty(frames, np.float32)
            n = 0
            while True:  # stereo is mixed down block by block: an hour of 48 kHz stereo never sits in memory
                block = f.read(BLOCK, dtype="float32", always_2d=True)
                if block.shape[0] == 0:
                    break
                mono = block[:, 0] if channels == 1 else block.mean(axis=1)
                out[n:n + mono.size] = mono[:frames - n]
                n += mono.size
            return out[:n], int(sr)
    except AudioError:
        raise
    except (RuntimeError, soundfile.LibsndfileError if hasattr(soundfile, "LibsndfileError") else RuntimeError,
            OSError, ValueError) as exc:
        raise AudioError(f"cannot read audio file {path}: {exc}") from None
