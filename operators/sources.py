"""Where a line's voice and timings come from: the bundled voice, a system voice, a recording (a file or a
sound strip already in the sequencer) or a timing file. The Speak operator, the headless command and the
panel call this; it turns the scene's source settings into core Settings values and speaking options.

A recording is the user's own file: the sound strip plays it where it is (never copied over, deleted or
re-saved, unless Blender cannot play its format); a sound strip chosen as the source stays as it is and the
line starts where its audio starts. A packed sound is written to a temporary file only so the core can read it.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass

import bpy

from .. import core
from . import blender_api as api
from .lines import temp_audio_dir

# the identifiers of the Speak panel's source selector (properties.SpeechSettings.source)
BUNDLED, SYSTEM, RECORDING, TIMINGS = "ESPEAK", "SYSTEM", "RECORDING", "TIMINGS"
# formats Blender plays itself (audaspace: libsndfile + ffmpeg); anything else soundfile reads is converted
BLENDER_PLAYS = {".wav", ".flac", ".ogg", ".oga", ".opus", ".mp3", ".mp2", ".aif", ".aiff", ".aifc", ".m4a",
                 ".aac", ".ac3", ".wma", ".mka", ".webm", ".mp4", ".mkv", ".mov"}


class SourceError(core.SpeechError):
    """The chosen source is incomplete (no file, no such strip …)."""


@dataclass(frozen=True)
class Source:
    """A resolved source: core Settings values, and what the scene gets besides the keys."""

    values: dict                 # backend / audio / timings / voice for core Settings
    sound_path: str = ""         # the user's file for the new sound strip, as Blender should store it
    strip: str = ""              # a sound strip already in the sequencer that plays the line (no new strip)
    start_frame: float | None = None  # where that strip's audio starts


# ---------------------------------------------------------------- files and strips

def _abspath(path: str, library=None) -> str:
    return os.path.normpath(bpy.path.abspath(path, library=library)) if path else ""


def sound_strips(scene: bpy.types.Scene) -> list:
    """The scene's top-level sound strips."""
    strips = api._strips(scene)
    return [s for s in strips if s.type == "SOUND"] if strips is not None else []


def sound_file(sound: bpy.types.Sound) -> str:
    """A file the core can read for a sound datablock: its own file, or its packed data written to a temp file."""
    packed = sound.packed_file
    if packed is not None:
        data = packed.data
        ext = os.path.splitext(sound.filepath)[1].lower() or ".wav"
        folder = os.path.join(temp_audio_dir(), "packed")
        path = os.path.join(folder, f"{hashlib.sha1(data).hexdigest()[:16]}{ext}")
        if not os.path.isfile(path) or os.path.getsize(path) != len(data):
            os.makedirs(folder, exist_ok=True)
            tmp = path + ".part"
            with open(tmp, "wb") as fh:
                fh.write(data)
            os.replace(tmp, path)
        return path
    path = _abspath(sound.filepath, sound.library)
    if not path or not os.path.isfile(path):
        raise SourceError(f"sound '{sound.name}' has no readable file ({sound.filepath or 'no path'}): "
                          "relink or pack it, or choose the recording's file")
    return path


def find_sound_strip(scene: bpy.types.Scene, name: str):
    strip = next((s for s in sound_strips(scene) if s.name == name), None)
    if strip is None or strip.sound is None:
        raise SourceError(f"no sound strip named '{name}' in the sequencer of scene '{scene.name}'")
    return strip


def _user_sound(path: str, what: str) -> tuple[str, str]:
    """(absolute path for the core, path for the sound strip: the user's own, '' when it must be converted)."""
    absolute = _abspath(path)
    if not os.path.exists(absolute):
        raise SourceError(f"{what} {absolute} does not exist")
    if os.path.isdir(absolute):
        raise SourceError(f"{what} {absolute} is a folder, not an audio file")
    plays = os.path.splitext(absolute)[1].lower() in BLENDER_PLAYS
    return absolute, (path if plays else "")


# ---------------------------------------------------------------- scene settings → core

def resolve(props, scene: bpy.types.Scene | None = None) -> Source:
    """The scene's source settings (``scene.expressive_speech``) resolved; SourceError when incomplete."""
    scene = scene or props.id_data
    kind = getattr(props, "source", BUNDLED)
    if kind == SYSTEM:
        name = props.system_voice.strip()
        return Source({"backend": "system", "voice": "system:" + name})
    if kind == RECORDING:
        if props.audio_strip:
            strip = find_sound_strip(scene, props.audio_strip)
            fps = scene.render.fps / scene.render.fps_base
            start = api.sound_strip_audio_start(strip, fps)
            return Source({"backend": "recording", "audio": sound_file(strip.sound)}, strip=strip.name,
                          start_frame=start)
        if not props.audio_file.strip():
            raise SourceError("the source is a recording: choose its audio file or a sound strip of the sequencer")
        absolute, shown = _user_sound(props.audio_file, "recording")
        return Source({"backend": "recording", "audio": absolute}, sound_path=shown)
    if kind == TIMINGS:
        if not props.timings_file.strip():
            raise SourceError("the source is a timing file: choose a .TextGrid, Rhubarb .tsv/.json or Moho .dat")
        values = {"backend": "timings", "timings": _abspath(props.timings_file),
                  "timings_fps": scene.render.fps / scene.render.fps_base}
        shown = ""
        if props.timings_audio.strip():
            values["audio"], shown = _user_sound(props.timings_audio, "audio file")
        return Source(values, sound_path=shown)
    return Source({})


def core_values(props) -> dict:
    """Core Settings values of the scene's source (the voice for a system voice, files for the others)."""
    return dict(resolve(props).values)


def apply(props, options, explicit_start: bool = False, source: Source | None = None):
    """Speaking options for the scene's source: the user's sound file, or the strip that already plays it
    (the line then starts where its audio starts unless a start frame was given)."""
    source = source or resolve(props)
    options.user_audio = source.sound_path
    options.source_strip = source.strip
    if source.start_frame is not None and not explicit_start:
        options.start_frame = source.start_frame
    return options


def transcript(props, text: str, settings=None) -> str:
    """A timing file with words needs no typed text: its own words are spoken when the text is empty."""
    timings = getattr(settings, "timings", None) if settings is not None else None
    if text.strip() or not timings:
        return text
    timed = core.read_timings(timings, core.default_rules().phoneset, settings.timings_fps)
    return core.script_for(timed, None).source


# ---------------------------------------------------------------- confidence

def low_confidence(performance, threshold: float | None = None) -> list[tuple[str, float, float]]:
    """(word, onset s, confidence) of the aligned words below the threshold."""
    limit = core.CONFIDENCE_THRESHOLD if threshold is None else threshold
    return [(w.text, w.start, w.confidence) for w in performance.utterance.words
            if w.confidence is not None and w.confidence < limit]


def remember_confidence(settings_group, performance) -> None:
    """Mark the Last Line list's words with their alignment confidence (-1: not aligned)."""
    low = {w.index for w in performance.utterance.words
           if w.confidence is not None and w.confidence < core.CONFIDENCE_THRESHOLD}
    for item, w in zip(settings_group.last_words, performance.utterance.words):
        if hasattr(item, "confidence"):
            item.confidence = -1.0 if w.confidence is None else float(w.confidence)
            item.low_confidence = w.index in low


def confidence_report(performance) -> str | None:
    """One line naming the low-confidence words, unless the core's warnings already name them."""
    low = low_confidence(performance)
    if not low or any("low confidence" in w for w in performance.warnings):
        return None
    listed = ", ".join(f"'{t}' ({c:.2f})" for t, _, c in low[:12])
    return f"{len(low)} word(s) aligned with low confidence: {listed}"


# ---------------------------------------------------------------- system voices (lazy)

_system: dict = {}


def system_voices() -> tuple[bool, str, list[tuple[str, str]]]:
    """(available, message, [(voice id, label)]) of the OS voices; asked once, never at register."""
    if "state" not in _system:
        try:
            prefix = core.SYSTEM_VOICE_PREFIX
            voices = [(vid[len(prefix):], f"{name} ({', '.join(langs)})" if langs else name)
                      for vid, name, langs in core.list_system_voices()]
            _system["state"] = (True, f"{len(voices)} system voices", voices) if voices else \
                (False, "the system speech engine has no voices", [])
        except core.SpeechError as exc:
            _system["state"] = (False, str(exc).split(";")[0], [])
        except Exception as exc:  # noqa: BLE001 — a broken engine must not break the panel
            _system["state"] = (False, f"the system speech engine failed ({type(exc).__name__}: {exc})", [])
    return _system["state"]


def system_voice_search(edit_text: str) -> list[tuple[str, str]]:
    ok, _, voices = system_voices()
    needle = edit_text.lower()
    return [(vid, label) for vid, label in voices if needle in vid.lower() or needle in label.lower()] if ok else []


def audio_strip_search(scene: bpy.types.Scene, edit_text: str) -> list[tuple[str, str]]:
    needle = edit_text.lower()
    out = []
    for s in sound_strips(scene):
        if needle in s.name.lower():
            path = s.sound.filepath if s.sound is not None else ""
            out.append((s.name, ("packed " if s.sound is not None and s.sound.packed_file else "") + path))
    return out


# ---------------------------------------------------------------- headless `-c speak`

def add_arguments(parser) -> None:
    """--audio / --timings / --timings-audio for `blender -b … -c speak` (operators/cli.py)."""
    parser.add_argument("--audio", help="a recording (WAV, FLAC, OGG, MP3 …) to align --text/--text-file to; the "
                                        "sound strip plays this file as it is")
    parser.add_argument("--timings", help="timings from a file: Praat/MFA .TextGrid, Rhubarb .tsv/.json, Moho .dat "
                                          "(without --text: the file's own words); with --audio, that is its sound")
    parser.add_argument("--system-voice", help="speak with an operating-system voice (pyttsx3), aligned; same as "
                                               "--voice system:NAME")


def cli_overrides(args, scene: bpy.types.Scene) -> dict:
    """Core Settings values for the command's source flags ({} = the scene's own source settings)."""
    if args.timings:
        out = {"backend": "timings", "timings": os.path.abspath(args.timings), "audio": None,
               "timings_fps": scene.render.fps / scene.render.fps_base}
        if args.audio:
            out["audio"], _ = _user_sound(args.audio, "audio file")
        return out
    if args.audio:
        if args.text is None and args.text_file is None:
            raise SourceError("--audio needs the transcript of the recording: --text \"…\" or --text-file FILE")
        return {"backend": "recording", "audio": _user_sound(args.audio, "recording")[0], "timings": None}
    if args.system_voice is not None:
        return {"backend": "system", "voice": "system:" + args.system_voice, "audio": None, "timings": None}
    if args.voice is not None:  # a voice given on the command line: that voice, whatever the scene's source
        return {"backend": "espeak", "audio": None, "timings": None}
    return {}


def cli_transcript(args, props, text: str, settings) -> str:
    """--timings without --text speaks the file's own words."""
    if args.timings and args.text is None and args.text_file is None:
        return transcript(props, "", settings)
    return text


def cli_options(args, props, options):
    """The sound strip for the command's source: the user's --audio file as it is, or the scene's source."""
    if args.timings or args.audio or args.system_voice is not None or args.voice is not None:
        options.user_audio = _user_sound(args.audio, "audio file")[1] if args.audio else ""
        options.source_strip = ""
        return options
    return apply(props, options, explicit_start=args.start is not None)
