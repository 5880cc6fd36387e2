"""Live re-animation: after a rule or control edit, every spoken line is animated again from the
timings stored on its action — no new TTS run — and its keys rewritten in place."""

import time
from dataclasses import replace

import bpy

from .. import core
from ..props import rig_table, rule_tables

TYPE_CHECKING = False
if TYPE_CHECKING:
    from ..core import Settings

AB_PROP = "speech_ab"  # on an A/B copy: "no-coarticulation"

last_timing: dict[str, float] = {}


def reanimate_action(obj: bpy.types.Object, action: bpy.types.Action, rules, settings: "Settings") -> int:
    """Animate one stored line again with ``rules``/``settings``; rewrites the action's keys in place."""
    from . import blender_api as api, bones, character, edits
    from .lines import PROP_SOURCE, PROP_UTTERANCE, store

    script = core.parse(action[PROP_SOURCE])
    utterance = core.load_utterance(action[PROP_UTTERANCE])
    performance = core.animate(script, utterance, settings, rules, rig_table.rig_for(obj, settings.rig))
    key = obj.data.shape_keys
    names = {kb.name for kb in key.key_blocks}
    props = {k: action[k] for k in action.keys()}
    result = api.write_shape_key_action(key, action.name,
                                        {k: v for k, v in performance.tracks.channels.items() if k in names})
    for k, v in props.items():  # the writer resets the action; keep our bookkeeping
        result.action[k] = v
    store(result.action, performance)
    edits.stamp(result.action)
    for track in key.animation_data.nla_tracks if key.animation_data else ():
        for strip in track.strips:
            if strip.action == result.action:
                lo, hi = result.action.frame_range
                strip.action_frame_start, strip.action_frame_end = lo, hi
    total = result.key_count + character.rewrite_followers(result.action, performance.tracks.channels)
    if not obj.get(AB_PROP):  # the side-by-side twin leaves the character's head to the original
        for warning in bones.write_line(obj, result.action, performance,
                                        bones.character_keys(obj, result.action.get(character.PROP_LINE, ""))):
            print(f"Expressive Speech: {warning}")
    return total


def lines_of(scene: bpy.types.Scene, claimed: bool = True):
    """(object, action) for every spoken line of a face in the scene (each face claimed first: a duplicate's
    lines become its own)."""
    from .lines import PROP_UTTERANCE, claim, our_actions

    if claimed:
        claim()
    for obj in scene.objects:
        if obj.type != "MESH" or getattr(obj.data, "shape_keys", None) is None:
            continue
        for action in our_actions(obj):
            if PROP_UTTERANCE in action:
                yield obj, action


def current_settings(scene: bpy.types.Scene, stored: "Settings", obj: bpy.types.Object) -> "Settings":
    """The stored voice with the sidebar's current animation controls (and the A/B copy's own switch)."""
    from . import speaking

    props = scene.expressive_speech
    fps = scene.render.fps / scene.render.fps_base
    panel = speaking.core_settings(props, {"voice": stored.voice, "rate": stored.rate, "pitch": stored.pitch,
                                           "rig": stored.rig, "backend": stored.backend}, obj)
    settings = panel.with_animation(fps=fps)
    if obj.get(AB_PROP) == "no-coarticulation":
        settings = replace(settings, coarticulation=False)
    return settings


def edited_lines(scene: bpy.types.Scene) -> list[tuple[str, str]]:
    """(face, action name) of the lines the animator edited by hand (live re-animation skips them)."""
    from . import edits

    return [(obj.name, a.name) for obj, a in lines_of(scene, claimed=False) if edits.is_edited(a)]


def reapply(context, source: str = "", include_edited: bool = False, only: str = "") -> int:
    """Re-animate every line in the scene with its tables and controls; returns lines redone. Lines the
    animator edited by hand are skipped unless ``include_edited``; ``only``: just the action of that name."""
    from . import bones, edits
    from .lines import stored_settings

    scene = context.scene
    started = time.perf_counter()
    rules = rule_tables.rulebook(scene)
    bones.sweep()  # the head strips of lines deleted by hand
    done = 0
    skipped = 0
    for obj, action in list(lines_of(scene)):
        if only and action.name != only:
            continue
        if not include_edited and edits.is_edited(action):
            skipped += 1
            continue
        try:
            reanimate_action(obj, action, rules, current_settings(scene, stored_settings(action), obj))
            done += 1
        except core.SpeechError as exc:
            print(f"Expressive Speech: {exc}")
    last_timing["seconds"] = time.perf_counter() - started
    last_timing["lines"] = done
    last_timing["skipped_edited"] = skipped
    return done


class SPEECH_OT_reanimate_edited(bpy.types.Operator):
    """Re-animate spoken lines you edited by hand with the current rules (your edits to their keys are replaced)"""

    bl_idname = "speech.reanimate_edited"
    bl_label = "Re-animate Edited Lines"
    bl_options = {"REGISTER", "UNDO"}

    line: bpy.props.StringProperty(name="Line", description="The line's action (default: every edited line)",
                                   options={"SKIP_SAVE"})

    def execute(self, context):
        names = {a for _o, a in edited_lines(context.scene)}
        if self.line and self.line not in names:
            self.report({"ERROR"}, f"'{self.line}' is not a hand-edited spoken line")
            return {"CANCELLED"}
        done = sum(reapply(context, "reanimate-edited", include_edited=True, only=n)
                   for n in ([self.line] if self.line else sorted(names)))
        self.report({"INFO"}, f"Re-animated {done} edited line{'s' * (done != 1)}")
        return {"FINISHED"}


classes = (SPEECH_OT_reanimate_edited,)
