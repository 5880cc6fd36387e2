"""Timing files in and out: Praat TextGrid (MFA words/phones), Rhubarb Lip Sync TSV/JSON, Moho/Papagayo .dat,
and the core's animation.json; malformed input is an error naming the file and line."""

from __future__ import annotations

from .jsonfile import read_json
from .moho import read_moho
from .readers import read_timings
from .rhubarb import read_rhubarb_tsv
from .textgrid import read_textgrid
from .timed import build_timed_utterance, load, script_for, utterance_for_script
from .timings import MAX_SECONDS, MOHO_PHONES, PLACEHOLDER_WORD, RHUBARB_SHAPES, Timings, TimingsError, phone_from_label
from .writers import moho_text, textgrid_text, write_timings

__all__ = ["MAX_SECONDS", "MOHO_PHONES", "PLACEHOLDER_WORD", "RHUBARB_SHAPES", "Timings", "TimingsError", "build_timed_utterance",
           "load", "moho_text", "phone_from_label", "read_json", "read_moho", "read_rhubarb_tsv", "read_textgrid",
           "read_timings", "script_for", "textgrid_text", "utterance_for_script", "write_timings"]
