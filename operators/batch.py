"""`blender -b scene.blend -c speak --batch MANIFEST`: every line of a dialogue script on its character's face.

Exit 0: every line placed (and saved/exported); 1: some lines failed (the others are placed, saved and exported;
each failure is one `speak: error:` line); 2: bad input, nothing written; 3: saving or exporting failed.
"""

import math
import os
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

import bpy

from .. import core
from . import speaking
from .headless import save_blend, voice_overrides, writable_output
from .lines import PROP_MARKER_FRAMES, PROP_MARKERS

EXIT_OK, EXIT_FAILED_LINES, EXIT_BAD_INPUT, EXIT_OUTPUT = 0, 1, 2, 3
PROP_LINE_ID = "speech_batch_id"  # the manifest id, on the line's action
_EXCLUSIVE = ("text", "text_file", "audio", "timings", "system_voice", "chat", "chat_file", "demo_head",
              "render", "still")


def add_arguments(p) -> None:
    """The --batch flags of the speak command."""
    g = p.add_argument_group("batch (a whole dialogue script)")
    g.add_argument("--batch", metavar="MANIFEST", help="speak every line of a manifest (.csv/.tsv/.jsonl: id, text | "
                   "audio+text | timings; character = the face object's name, start = its frame)")
    g.add_argument("--gap", type=float, default=None, metavar="FRAMES",
                   help="frames between one character's lines (default: half a second at the scene's fps)")
    g.add_argument("--silent", action="store_true", help="no audio: phones timed by the duration model")
    g.add_argument("--bake", action="store_true", help="flatten each face's lines into one active action")
    g.add_argument("--export-gltf", metavar="DIR", help="write DIR/<character>.glb, one animation per line id")
    g.add_argument("--dry-run", action="store_true", help="validate the manifest against the scene and stop")
    g.add_argument("--report", metavar="FILE", help="write a JSON report: per line its face, frames, status, "
                   "warnings and error; the outputs; the exit status (written whatever the outcome)")


def wants_batch(argv: list[str]) -> bool:
    """Whether the command line is a batch job (or uses one of its flags without --batch)."""
    flags = ("--batch", "--gap", "--silent", "--bake", "--export-gltf", "--dry-run", "--report")
    return any(a.split("=", 1)[0] in flags for a in argv)


@dataclass
class Placed:
    """One line's outcome."""

    line: object
    face: str
    start: float = 0.0
    end: float = 0.0
    action: object = None
    error: str | None = None
    warnings: list[str] = field(default_factory=list)


def run(argv: list[str], build_parser, context) -> int:
    """The whole batch job; one line per result or error, returns the exit status (never raises)."""
    args = None
    try:
        args = build_parser().parse_args(argv)
        plan = _plan(args, context)
        if args.dry_run:
            print(f"speak: {args.batch}: {len(plan.lines)} lines on {len(plan.faces)} faces: the manifest is valid")
            return _reported(args, EXIT_OK)
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    except core.SpeechError as exc:
        for line in str(exc).splitlines() or ["unknown error"]:
            print(f"speak: error: {_one_line(line)}", file=sys.stderr)
        return _reported(args, EXIT_BAD_INPUT, error=_one_line(exc))
    except Exception as exc:  # noqa: BLE001 - a headless job reports, it does not dump a traceback
        print(f"speak: error: internal error ({type(exc).__name__}): {_one_line(exc)}", file=sys.stderr)
        return _reported(args, EXIT_BAD_INPUT, error=f"internal error ({type(exc).__name__}): {_one_line(exc)}")
    results = [_place(plan, line, context) for line in plan.lines]
    failed = [r for r in results if r.error]
    ok = len(results) - len(failed)
    print(f"speak: batch: {ok} of {len(results)} lines placed" +
          (f", {len(failed)} failed ({', '.join(r.line.id for r in failed[:10])})" if failed else ""))
    outputs: dict = {}
    try:
        _finish(args, plan, results, context.scene, outputs)
    except (core.SpeechError, OSError, RuntimeError, ValueError) as exc:
        print(f"speak: error: {_one_line(exc)}", file=sys.stderr)
        return _reported(args, EXIT_OUTPUT, results, _one_line(exc), outputs)
    return _reported(args, EXIT_FAILED_LINES if failed else EXIT_OK, results, outputs=outputs)


def _reported(args, code: int, results: list[Placed] = (), error: str | None = None,
              outputs: dict | None = None) -> int:
    """Write ``--report`` (atomically: a farm never reads half a report) and return ``code``; a report that
    cannot be written is an output failure (its path was checked with the others: bad input says so already)."""
    if args is None or not getattr(args, "report", None):
        return code
    import json

    lines = [{"id": r.line.id, "line": r.line.lineno, "face": r.face, "status": "failed" if r.error else "ok",
              "start": r.start if not r.error else None, "end": r.end if not r.error else None,
              "warnings": [_one_line(w) for w in r.warnings], "error": r.error} for r in results]
    doc = {"manifest": args.batch, "exit": code, "error": error,
           "summary": {"lines": len(lines), "placed": sum(e["status"] == "ok" for e in lines),
                       "failed": sum(e["status"] == "failed" for e in lines)},
           "outputs": outputs or {}, "lines": lines}
    path = Path(args.report).absolute()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        core.write_atomic(path, json.dumps(doc, indent=1, ensure_ascii=False).encode("utf-8"))
    except OSError as exc:
        if code == EXIT_BAD_INPUT:
            return code
        print(f"speak: error: cannot write the report {path}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_OUTPUT
    print(f"speak: report {path}")
    return code


def _one_line(text) -> str:
    return " ".join(str(text).split()) or "unknown error"


@dataclass
class _Plan:
    args: object
    lines: list
    faces: dict            # character name ("" = default face) → object
    overrides: dict        # core Settings values from the command line
    cursor: dict           # next free frame per face name
    gap: float
    rules: object
    fps: float
    args_props: object = None  # the scene's settings (scene.expressive_speech)


def _plan(args, context) -> _Plan:
    """Validate everything before anything is written: the options, the manifest against the core and the scene."""
    scene = context.scene
    given = [f"--{n.replace('_', '-')}" for n in _EXCLUSIVE if getattr(args, n, None)]
    if given:
        raise core.SpeechError(f"--batch takes text, audio and timings from the manifest: drop {', '.join(given)}")
    if not args.batch:
        raise core.SpeechError("--gap, --silent, --bake, --export-gltf and --dry-run go with --batch MANIFEST")
    if not args.output and not args.export_gltf and not args.dry_run:
        raise core.SpeechError("--batch needs --output FILE.blend and/or --export-gltf DIR (else nothing is kept)")
    for path, what, extensions in ((args.output, "the .blend", {".blend"}),
                                   (args.export_gltf and os.path.join(args.export_gltf, "x.glb"), "the glTF", None),
                                   (args.report, "the report", None)):
        if path:
            writable_output(path, what, extensions)
    fps = scene.render.fps / scene.render.fps_base
    gap = args.gap if args.gap is not None else round(0.5 * fps)
    if gap < 0 or not math.isfinite(gap):
        raise core.SpeechError(f"--gap {args.gap}: expected 0 frames or more")
    props = scene.expressive_speech
    overrides = voice_overrides(args)
    overrides.update({"backend": "silent" if args.silent else "espeak", "audio": None, "timings": None})
    faces: dict[str, bpy.types.Object | None] = {}
    face_errors: dict[str, str] = {}

    def face_for(name: str | None) -> bpy.types.Object | None:
        key = name or ""
        if key not in faces and key not in face_errors:
            try:
                faces[key] = speaking.find_target(context, name or args.object)
                if args.bake:
                    _check_bakeable(faces[key])
            except core.SpeechError as exc:
                face_errors[key] = (str(exc) if name else f"no character given, and {exc}")
        return faces.get(key)

    checker = core.ManifestChecker(core.BatchConfig({"voice": overrides.get("voice", props.voice)}))

    def check(line) -> list[tuple[str, str]]:
        problems = list(checker(line))
        if face_for(line.character) is None:
            problems.append(("character", face_errors[line.character or ""]))
        return problems

    manifest = Path(args.batch)
    core.validate_manifest(manifest, check)  # one ManifestError naming each bad row and column
    lines = list(core.read_manifest(manifest, check_files=False))
    start = float(args.start if args.start is not None else scene.frame_current)
    from ..props import rule_tables

    return _Plan(args, lines, faces, overrides, {k: start for k in faces}, gap, rule_tables.rulebook(scene), fps, props)


def _check_bakeable(obj) -> None:
    from .baked import BAKED_PROP

    anim = obj.data.shape_keys.animation_data
    if anim is not None and anim.action is not None and not anim.action.get(BAKED_PROP):
        raise speaking.TargetError(f"--bake: '{obj.name}' shape keys already have an active action "
                                   f"('{anim.action.name}'); push it down to the NLA first")


def _line_settings(plan: _Plan, line, obj) -> tuple[core.Settings, speaking.SpeakOptions, str]:
    """Core settings, speak options and text of one manifest line on its face."""
    values: dict = {}
    if line.voice or line.language:
        values["voice"] = line.voice or line.language
        if values["voice"].startswith(core.SYSTEM_VOICE_PREFIX):
            values["backend"] = "system"
    if line.rig:
        values["rig"] = line.rig
    user_audio = ""
    if line.timings:
        values.update(backend="timings", timings=str(line.timings), audio=str(line.audio) if line.audio else None,
                      timings_fps=plan.fps)
        user_audio = str(line.audio) if line.audio else ""
    elif line.audio:
        values.update(backend="recording", audio=str(line.audio))
        user_audio = str(line.audio)
    key = line.character or ""
    settings = speaking.core_settings(plan.args_props, {**plan.overrides, **values}, obj)
    text = line.text
    if text is None:  # a timing file alone: its own words
        text = core.script_for(core.read_timings(str(line.timings), plan.rules.phoneset, plan.fps), None).source
    start = float(line.start) if line.start is not None else plan.cursor[key]
    options = speaking.SpeakOptions(start_frame=start, add_markers=plan.args.markers,
                                    audio_folder=_audio_folder(plan.args), user_audio=user_audio)
    return settings, options, text


def _audio_folder(args) -> str:
    return os.path.join(os.path.dirname(os.path.abspath(args.output)), "speech") if args.output else "//speech/"


def _place(plan: _Plan, line, context) -> Placed:
    """Speak one line on its face; a failure is reported and leaves the scene as it was."""
    from ..props import rig_table

    key = line.character or ""
    obj = plan.faces[key]
    placed = Placed(line, obj.name)
    try:
        settings, options, text = _line_settings(plan, line, obj)
        rig = None if line.rig else rig_table.rig_for(obj)
        performance = speaking.perform_with(text, speaking.settings_for(context.scene, settings), plan.rules, None,
                                            rig)
        result = speaking.write_performance(context.scene, obj, performance, options)
    except Exception as exc:  # noqa: BLE001 - one bad line never stops the others
        why = str(exc) if isinstance(exc, core.SpeechError) else f"internal error ({type(exc).__name__}): {exc}"
        placed.error = _one_line(why)
        print(f"speak: error: {plan.args.batch}, line {line.lineno} (id {line.id}): {placed.error}", file=sys.stderr)
        return placed
    action = result.action
    action[PROP_LINE_ID] = line.id
    marker = context.scene.timeline_markers.new(line.id, frame=int(round(options.start_frame)))
    action[PROP_MARKERS] = [*action.get(PROP_MARKERS, []), marker.name]  # Clear and re-Speak remove it too
    if PROP_MARKER_FRAMES in action:
        action[PROP_MARKER_FRAMES] = [*action[PROP_MARKER_FRAMES], marker.frame]
    length = performance.utterance.duration * performance.tracks.fps
    placed.start, placed.end = options.start_frame, max(result.strip.frame_end, options.start_frame + length)
    placed.action = action
    plan.cursor[key] = math.ceil(placed.end) + plan.gap
    placed.warnings = list(result.warnings)
    if line.fps is not None and abs(line.fps - plan.fps) > 1e-6:
        placed.warnings.append(f"fps {line.fps:g} ignored: the scene runs at {plan.fps:g} fps")
    for warning in placed.warnings:
        print(f"speak: warning: line {line.lineno} (id {line.id}): {_one_line(warning)}", file=sys.stderr)
    print(f"speak: {line.id}: '{obj.name}' frames {placed.start:g}–{placed.end:g}")
    return placed


def _finish(args, plan: _Plan, results: list[Placed], scene, outputs: dict) -> None:
    """Bake, save, export: what was placed is kept even when some lines failed; ``outputs`` gets the files."""
    by_face: dict[str, list[Placed]] = {}
    for r in results:
        if r.error is None:
            by_face.setdefault(r.face, []).append(r)
    if not by_face:
        return  # nothing placed: nothing to save (the farm sees the failures and exit 1)
    if args.bake:
        from .manage import bake_lines

        for name in by_face:
            bake_lines(scene, bpy.data.objects[name])
    if args.output:
        outputs["blend"] = str(save_blend(args.output))
        print(f"speak: saved {outputs['blend']}")
    if args.export_gltf:
        from . import blender_api as api
        from . import bones, character

        folder = os.path.abspath(args.export_gltf)
        os.makedirs(folder, exist_ok=True)
        for name, placed in by_face.items():
            path = os.path.join(folder, _file_name(name) + ".glb")
            face = bpy.data.objects[name]
            line_clips = [(r.line.id, r.action) for r in placed]
            armature, bone_clips = bones.bone_clips(face, line_clips)
            followers = character.follower_clips(face, line_clips)
            clips = api.export_shape_key_clips(face, line_clips, path, armature, bone_clips, followers)
            outputs.setdefault("gltf", {})[name] = {"file": path, "clips": list(clips)}
            print(f"speak: glTF {path} ({len(clips)} clips)")


def _file_name(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._") or "face"
