"""`blender -b face.blend -c speak --text "…"`: the headless job. `run(argv)` is a plain function tests call."""

from __future__ import annotations

import math
import os
import sys

import bpy

from .. import core
from . import sources, speaking
from .headless import audio_folder, find_face, open_mouth_frame, save_blend, voice_overrides, writable_output


def build_parser() -> argparse.ArgumentParser:
    import argparse  # not at register

    class _Parser(argparse.ArgumentParser):
        def error(self, message):  # one line, no usage dump, no SystemExit traceback
            raise core.SpeechError(message)

    p = _Parser(prog="blender -b face.blend -c speak",
                description="Speak an emotion-tagged line on a face's shape keys and save the result.")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--text", help='tagged text, e.g. "<surprised>Hi <happy*0.8>Susie"')
    src.add_argument("--text-file", help="read the tagged text from a UTF-8 file")
    p.add_argument("--object", help="the face (default: the active object, or the only mesh with shape keys)")
    p.add_argument("--demo-head", action="store_true", help="add the built-in demo head when the scene has no face")
    p.add_argument("--voice", default=None, help="eSpeak NG voice or language (default: the scene's, en-us)")
    p.add_argument("--rate", type=int, default=None, help="words per minute (80–450)")
    p.add_argument("--pitch", type=int, default=None, help="0–100, 50 = the voice's own")
    p.add_argument("--rig", default=None, help="rig preset: " + ", ".join(core.available_rigs()))
    p.add_argument("--start", type=int, default=None, help="start frame (default: the scene's current frame)")
    p.add_argument("--markers", action="store_true", help="add a timeline marker per word")
    p.add_argument("--no-coarticulation", action="store_true", help="visemes only, no coarticulation rules")
    p.add_argument("--no-prosody", action="store_true", help="every emotion in the voice's own pitch, rate and volume")
    sources.add_arguments(p)  # --audio, --timings, --system-voice (issue 6)
    p.add_argument("--output", help="save the .blend here (audio goes to a speech/ folder beside it)")
    p.add_argument("--render", help="write a Workbench preview video (.mp4, .mov or .mkv, with the voice) of the line")
    p.add_argument("--still", help="write a still (.png, .jpg, .tif, .bmp) where the mouth is widest open")
    p.add_argument("--size", type=int, default=480, help="preview width and height in pixels (default 480)")
    # issue 5: the conversational agent (operators/conversation.py)
    p.add_argument("--chat", action="store_true",
                   help="answer phrases (one a line, from stdin) with the agent's replies, each spoken after the last")
    p.add_argument("--chat-file", help="--chat, reading the phrases from a UTF-8 file instead of stdin")
    p.add_argument("--agent", help="agent rules file for --chat (default: rules/agent.toml)")
    from . import batch  # issue 15: a whole dialogue script (operators/batch.py)

    batch.add_arguments(p)
    return p


def check_outputs(args) -> None:
    """Every output of the job (--output, --render, --still) is a writable file of a known type, before the work."""
    from . import blender_api as api

    for path, what, extensions in ((args.output, "the .blend", {".blend"}),
                                   (args.render, "the video", set(api.VIDEO_FORMATS)),
                                   (args.still, "the still", set(api.STILL_FORMATS))):
        if path:
            writable_output(path, what, extensions)


def _one_line(text: str) -> str:
    """One line, without the 'Error:' prefix Blender puts on operator errors (ours says 'speak: error:')."""
    line = " ".join(str(text).split())
    while line.lower().startswith("error:"):
        line = line[len("error:"):].lstrip()
    return line or "unknown error"


def run(argv: list[str], context=None) -> int:
    """The whole headless job; prints one line per result or error, returns the exit status."""
    from . import batch

    if batch.wants_batch(argv):  # its own exit codes (operators/batch.py)
        return batch.run(argv, build_parser, context or bpy.context)
    try:
        args = build_parser().parse_args(argv)
        return _run(args, context or bpy.context)
    except core.SpeechError as exc:
        print(f"speak: error: {_one_line(exc)}", file=sys.stderr)
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    except (OSError, RuntimeError) as exc:  # bpy.ops failures (save, render) arrive as RuntimeError
        print(f"speak: error: {_one_line(exc)}", file=sys.stderr)
    except Exception as exc:  # noqa: BLE001 - a headless job reports, it does not dump a traceback
        print(f"speak: error: internal error ({type(exc).__name__}): {_one_line(exc)}", file=sys.stderr)
    return 1


def _read_text(args, props) -> str:
    if args.text_file:
        try:
            with open(args.text_file, encoding="utf-8") as fh:
                return fh.read()
        except UnicodeDecodeError:
            raise core.SpeechError(f"cannot read {args.text_file}: not UTF-8 text") from None
        except OSError as exc:
            raise core.SpeechError(f"cannot read {args.text_file}: {exc.strerror or exc}") from None
    return args.text if args.text is not None else props.text


def _run(args, context) -> int:
    scene = context.scene
    props = scene.expressive_speech
    text = _read_text(args, props)
    if args.size < 16 or args.size > 4096:
        raise core.SpeechError(f"--size {args.size}: expected 16–4096 pixels")
    check_outputs(args)
    if args.chat or args.chat_file:
        from .conversation import headless_chat

        return headless_chat(args, context)
    obj = find_face(args, context)
    overrides = voice_overrides(args)
    overrides.update(sources.cli_overrides(args, scene))
    settings = speaking.core_settings(props, overrides, obj)  # rig Auto: the preset of this face
    text = sources.cli_transcript(args, props, text, settings)
    # the whole pipeline runs before the scene is touched (even before the demo head is added)
    from ..props import rig_table

    performance = speaking.perform_with(text, speaking.settings_for(scene, settings), None, None,
                                        rig_table.rig_for(obj, settings.rig))  # its table, or its own names
    if obj is None:
        from .demo_head import build_demo_head

        obj = build_demo_head(context)
    start_frame = args.start if args.start is not None else scene.frame_current
    options = speaking.SpeakOptions(start_frame=start_frame, add_markers=args.markers,
                                    audio_folder=audio_folder(args))
    options = sources.cli_options(args, props, options)
    start_frame = options.start_frame
    result = speaking.write_performance(scene, obj, performance, options)
    speaking.remember_line(props, performance, start_frame)
    for warning in result.warnings:
        print(f"speak: warning: {_one_line(warning)}", file=sys.stderr)
    print(f"speak: {result.summary(obj.name)}")
    start = int(round(start_frame))
    # the video runs on to the end of the strip, so the expression's release is in it
    end = max(start, int(math.ceil(max(start_frame + performance.tracks.frame_end, result.strip.frame_end))))
    if args.output:
        out = save_blend(args.output)
        print(f"speak: saved {out}")
    if args.still:
        from .preview import render_still

        frame = start + open_mouth_frame(performance)
        render_still(scene, obj, os.path.abspath(args.still), frame, size=args.size, frames=(start, end))
        print(f"speak: still {os.path.abspath(args.still)} (frame {frame})")
    if args.render:
        from .preview import render_video

        render_video(scene, obj, os.path.abspath(args.render), start, end, size=args.size)
        print(f"speak: video {os.path.abspath(args.render)} (frames {start}–{end})")
    return 0


def command(argv: list[str]) -> int:
    """Entry point registered with `bpy.utils.register_cli_command("speak", …)`."""
    return run(list(argv))

