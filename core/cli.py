"""`python -m expressive_speech`: tagged text → speech.wav + animation.json, without Blender."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .animation_settings import AnimationSettings
from .errors import SpeechError

TYPE_CHECKING = False
if TYPE_CHECKING:
    from .pipeline import Settings

DEFAULT_LINE = "<surprised>Hi <happy*0.8>Susie"


def build_parser() -> argparse.ArgumentParser:
    from .rig import available_rigs

    d = AnimationSettings()
    p = argparse.ArgumentParser(prog="python -m expressive_speech",
                                description="Speak emotion-tagged text: writes DIR/speech.wav and DIR/animation.json.")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--text", help=f"tagged text, e.g. {DEFAULT_LINE!r} (the default)")
    src.add_argument("--text-file", type=Path, help="read the tagged text from a UTF-8 file")
    p.add_argument("--out", type=Path, default=Path("out"), help="output folder (default: out)")
    p.add_argument("--voice", default="en-us",
                   help="any eSpeak NG voice/language code (default en-us), or system:<name> for an OS voice")
    p.add_argument("--audio", type=Path, help="a recording (WAV, FLAC, OGG, MP3…) to align --text/--text-file to; "
                                              "with --timings, the sound to keep")
    p.add_argument("--timings", type=Path, help="timings from a file: Praat/MFA .TextGrid, Rhubarb .tsv/.json, "
                                                "Moho/Papagayo .dat, or an animation.json (text optional when "
                                                "the file has words)")
    p.add_argument("--timings-fps", type=float, default=24.0, help="frame rate of a Moho .dat file (default 24)")
    p.add_argument("--export", action="append", default=[], type=Path, metavar="FILE",
                   help="also write the timings as FILE.TextGrid or FILE.dat (repeatable)")
    p.add_argument("--list-system-voices", action="store_true", help="list the OS voices (pyttsx3) and exit")
    p.add_argument("--rate", type=int, default=175, help="words per minute, 80–450 (default 175)")
    p.add_argument("--pitch", type=int, default=50, help="0–100, 50 = the voice's own")
    p.add_argument("--silent", action="store_true", help="no audio: phones from phonemizer, timed by the duration model")
    p.add_argument("--fps", type=float, default=d.fps, help="frames per second, e.g. 24, 23.976, 29.97 (default 24)")
    p.add_argument("--rig", default="facegen", help=f"rig preset name or .toml path ({', '.join(available_rigs())})")
    p.add_argument("--rules", type=Path, help="folder with rule files overriding the shipped ones")
    p.add_argument("--strength", type=float, default=d.strength, help="articulation strength (default 1.0)")
    p.add_argument("--min-hold", type=float, default=d.min_hold * 1000, help="minimum viseme hold in ms (default 40)")
    p.add_argument("--anticipation", type=float, default=d.anticipation * 1000,
                   help="mouth leads the audio by this many ms (default 0)")
    p.add_argument("--emotion-ramp", type=float, default=d.emotion_ramp * 1000,
                   help="emotion transition time in ms (default 250)")
    p.add_argument("--per-frame", action="store_true", help="one key per frame instead of sparse keys")
    p.add_argument("--blinks", action=argparse.BooleanOptionalAction, default=d.blinks,
                   help="blinks at phrase boundaries and every 2–6 s on the rig's blink keys (default on)")
    p.add_argument("--gestures", action=argparse.BooleanOptionalAction, default=d.gestures,
                   help="brows, eye darts and head nods from the speech (rules/gestures.toml; default on)")
    p.add_argument("--gesture-strength", type=float, default=d.gesture_strength,
                   help="scales the brows, gaze and head (0–2, default 1)")
    p.add_argument("--no-prosody", action="store_true",
                   help="speak every word in the voice's own pitch, rate and volume (no emotional prosody)")
    p.add_argument("--no-coarticulation", action="store_true", help="switch every coarticulation rule off")
    p.add_argument("--disable-rule", action="append", default=[], metavar="NAME",
                   help="switch one coarticulation rule off (repeatable)")
    p.add_argument("--list-voices", action="store_true", help="list the bundled eSpeak NG voices and exit")
    p.add_argument("--chat", action="store_true",
                   help="conversational agent: read one phrase a line from stdin, print its tagged reply per line "
                        "(with --out, also write each reply as DIR/NNN/speech.wav + animation.json)")
    p.add_argument("--chat-state", type=Path, help="JSON file keeping the agent's mood between runs")
    p.add_argument("--agent", type=Path, help="agent file (default: rules/agent.toml)")
    return p


def chat(args, settings: Settings, rules) -> int:
    """The --chat loop: one reply line per input line; the mood carries across lines."""
    from .agent import Agent, AgentState, load_agent
    from .pipeline import perform
    from .export import write_outputs

    state = None
    if args.chat_state and args.chat_state.exists():
        state = AgentState.from_json(args.chat_state.read_text(encoding="utf-8"))
    agent = Agent(load_agent(args.agent), state)
    out = args.out if args.out_given else None
    for n, line in enumerate(sys.stdin, start=1):
        turn = agent.reply(line.rstrip("\n"))
        print(turn.reply, flush=True)
        if out is not None:
            performance = perform(turn.reply, settings, rules)
            write_outputs(performance, out / f"{n:03d}")
    if args.chat_state:
        try:
            args.chat_state.write_text(agent.state.to_json(), encoding="utf-8")
        except OSError as exc:
            raise SpeechError(f"cannot write {args.chat_state}: {exc.strerror or exc}") from None
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["batch"]:  # `python -m expressive_speech batch MANIFEST --out DIR …` (its client loads
        from .batch.cli import main as batch_main  # only what validating the manifest needs)

        return batch_main(argv[1:])
    from .pipeline import RuleBook, Settings, perform
    args = build_parser().parse_args(argv)
    args.out_given = any(a == "--out" or a.startswith("--out=") for a in argv)
    try:
        if args.list_voices:
            from .speech.espeak import list_voices

            for ident, name, lang in sorted(list_voices(), key=lambda v: v[2]):
                print(f"{lang:12} {ident:24} {name}")
            return 0
        if args.list_system_voices:
            from .speech.system import list_voices as system_voices

            for ident, name, langs in system_voices():
                print(f"{','.join(langs):12} {ident:32} {name}")
            return 0
        if args.text_file:
            try:
                text = args.text_file.read_text(encoding="utf-8")
            except (OSError, UnicodeDecodeError) as exc:
                raise SpeechError(f"cannot read {args.text_file}: {exc}") from None
        elif args.text is not None:
            text = args.text
        elif args.timings:
            from .timings_io import read_timings, script_for

            text = script_for(read_timings(args.timings, (RuleBook.load(args.rules) if args.rules else
                                                           RuleBook.load()).phoneset, args.timings_fps), None).source
        elif args.audio:
            raise SpeechError("--audio needs the transcript of the recording: --text \"…\" or --text-file FILE")
        else:
            text = DEFAULT_LINE
        settings = Settings.make(
            audio=str(args.audio) if args.audio else None, timings=str(args.timings) if args.timings else None,
            timings_fps=args.timings_fps,
            backend="silent" if args.silent else "espeak", voice=args.voice, rate=args.rate, pitch=args.pitch,
            rig=args.rig, coarticulation=not args.no_coarticulation, prosody=not args.no_prosody,
            disabled_rules=tuple(args.disable_rule),
            fps=args.fps, strength=args.strength, min_hold=args.min_hold / 1000.0,
            anticipation=args.anticipation / 1000.0, emotion_ramp=args.emotion_ramp / 1000.0,
            per_frame=args.per_frame, blinks=args.blinks,
            gestures=args.gestures, gesture_strength=args.gesture_strength)
        rules = RuleBook.load(args.rules) if args.rules else None
        if args.chat:
            return chat(args, settings, rules)
        performance = perform(text, settings, rules)
        from .export import write_outputs

        wav, js = write_outputs(performance, args.out)
        if args.export:
            from .timings_io import write_timings

            for target in args.export:
                write_timings(performance, target, phoneset=(rules or RuleBook.load()).phoneset)
    except SpeechError as exc:
        print(f"expressive_speech: error: {exc}", file=sys.stderr)
        return 2
    for warning in performance.warnings:
        print(f"expressive_speech: warning: {warning}", file=sys.stderr)
    tracks = performance.tracks
    print(f"{len(performance.script.words)} words, {len(performance.utterance.phones)} phones, "
          f"{performance.utterance.duration:.2f} s → {len(tracks.channels)} shape keys, {tracks.key_count()} keys"
          f" at {tracks.fps:g} fps: {js}" + (f", {wav}" if wav else ""))
    return 0
