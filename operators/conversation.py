"""The conversation with the face (paper Section 5): the agent's reply spoken after the face's last line, and the
headless `--chat` loop. Loaded on first use (operators/chat.py holds the operators).

The agent (core/agent.py) turns a typed phrase into an emotion-tagged reply that depends on its mood;
the reply is spoken on the face right after its last line: the new line's NLA strip (lead-in included)
starts where the face's last strip of ours ends, or the line starts at the current frame when the face
has spoken nothing yet. The mood (AgentState JSON) and the history live in `scene.expressive_speech_chat`,
so they are saved with the .blend. Nothing is changed when a reply cannot be spoken.
"""

from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass, replace

import bpy

from .. import core
from . import speaking

TYPE_CHECKING = False
if TYPE_CHECKING:
    from ..core import Agent, AgentRules, Settings, Turn

HISTORY_LIMIT = 500  # exchanges kept in the .blend (the agent's own state keeps its last 200)

_rules_cache: dict[str, tuple[float, AgentRules]] = {}


@dataclass
class ChatResult:
    turn: Turn
    speak: speaking.SpeakResult
    start_frame: float

    def summary(self, obj_name: str, agent_name: str) -> str:
        t = self.turn
        return (f'{agent_name} ({obj_name}, frame {self.start_frame:g}): {t.reply}  '
                f'[{t.intent}; mood {t.band}, valence {t.valence:+.2f}]')


def chat_props(scene: bpy.types.Scene):
    return scene.expressive_speech_chat


def agent_rules(path: str | None = None) -> AgentRules:
    """The agent file (default rules/agent.toml), re-read when it changes on disk; RuleError if malformed."""
    path = os.path.abspath(bpy.path.abspath(path)) if path else ""
    try:
        stamp = os.path.getmtime(path) if path else 0.0
    except OSError:
        raise core.SpeechError(f"agent file {path} not found") from None
    cached = _rules_cache.get(path)
    if cached is None or cached[0] != stamp:
        cached = (stamp, core.load_agent(path or None))
        _rules_cache[path] = cached
    return cached[1]


def make_agent(chat) -> Agent:
    """The scene's conversation as a core Agent (a fresh copy of the state: nothing is stored until a reply
    has been spoken)."""
    rules = agent_rules(chat.agent_file)
    state = core.AgentState.from_json(chat.state) if chat.state.strip() else None
    return core.Agent(rules, state)


def last_end(obj: bpy.types.Object) -> float | None:
    """Where the face's last line of ours ends: the greatest end of its NLA strips that play our actions."""
    key = getattr(obj.data, "shape_keys", None)
    if key is None or key.animation_data is None:
        return None
    ours = {a.name_full for a in speaking.our_actions(obj)}
    ends = [s.frame_end for t in key.animation_data.nla_tracks for s in t.strips
            if s.action is not None and s.action.name_full in ours]
    return max(ends) if ends else None


def lead_in(performance, obj: bpy.types.Object) -> float:
    """Frames the line's keys start before its first sound (the expression easing in), ≥ 0."""
    names = set(speaking.shape_key_names(obj))
    firsts = [float(frames[0]) for name, (frames, _values) in performance.tracks.channels.items()
              if name in names and len(frames)]
    return max(0.0, -min(firsts)) if firsts else 0.0


def reply_start(scene: bpy.types.Scene, obj: bpy.types.Object, performance) -> float:
    """The start frame for a reply: its strip begins where the face's last strip ends (a whole frame, so the
    sound and the keys stay on the same frame), or the current frame when the face has no line yet."""
    end = last_end(obj)
    if end is None:
        return float(scene.frame_current)
    return float(math.ceil(end + lead_in(performance, obj) - 1e-3))


def say(scene: bpy.types.Scene, obj: bpy.types.Object | None, phrase: str, settings: Settings,
        options: speaking.SpeakOptions, start_frame: float | None = None, window_manager=None) -> ChatResult:
    """Get the agent's reply to ``phrase`` and speak it on ``obj`` after its last line; store the exchange.

    Raises SpeechError (TargetError when there is no face) and changes nothing then."""
    from ..props import rule_tables

    speaking.check_target(obj)
    chat = chat_props(scene)
    agent = make_agent(chat)
    turn = agent.reply(phrase if isinstance(phrase, str) else "")
    performance = core.perform(turn.reply, speaking.settings_for(scene, settings), rule_tables.rulebook(scene))
    start = float(start_frame) if start_frame is not None else reply_start(scene, obj, performance)
    result = speaking.write_performance(scene, obj, performance, replace(options, start_frame=start),
                                        window_manager)
    # spoken: now the exchange counts
    chat.state = agent.state.to_json()
    entry = chat.history.add()
    entry.name = f"{len(chat.history):03d}"
    entry.phrase = turn.phrase[:1000]
    entry.reply = turn.reply
    entry.reply_text = performance.script.text
    entry.intent, entry.band = turn.intent, turn.band
    entry.valence, entry.arousal = turn.valence, turn.arousal
    entry.frame, entry.face = start, obj.name
    while len(chat.history) > HISTORY_LIMIT:
        chat.history.remove(0)
    chat.active_index = len(chat.history) - 1
    chat.valence, chat.arousal, chat.band = turn.valence, turn.arousal, turn.band
    return ChatResult(turn, result, start)


def reset(scene: bpy.types.Scene) -> int:
    """Forget the conversation (history and mood); the spoken lines stay. Returns how many exchanges went."""
    chat = chat_props(scene)
    n = len(chat.history)
    chat.history.clear()
    chat.state = ""
    chat.active_index = 0
    chat.valence, chat.arousal, chat.band = 0.0, 0.0, "neutral"
    return n


# --- headless: blender -b face.blend -c speak --chat [--chat-file FILE] ---------------------------------------


def _phrases(args):
    """The phrases, one a line (stdin, or --chat-file read as UTF-8); every line counts, a blank one too."""
    if args.chat_file:
        try:
            with open(args.chat_file, encoding="utf-8") as fh:
                lines = fh.read().splitlines()
        except UnicodeDecodeError:
            raise core.SpeechError(f"cannot read {args.chat_file}: not UTF-8 text") from None
        except OSError as exc:
            raise core.SpeechError(f"cannot read {args.chat_file}: {exc.strerror or exc}") from None
        yield from lines
        return
    for line in sys.stdin:
        yield line.rstrip("\r\n")


def run_chat(args, context, out=print) -> tuple[bpy.types.Object, list[ChatResult]]:
    """The --chat loop of the headless command: each reply spoken after the previous, one line printed each.

    Returns the face and the results; raises SpeechError on the first failure (earlier replies stay)."""
    from .headless import audio_folder, find_face, voice_overrides

    if args.text is not None or args.text_file:
        raise core.SpeechError("--chat answers phrases from stdin or --chat-file: it takes no --text/--text-file")
    scene = context.scene
    props = scene.expressive_speech
    chat = chat_props(scene)
    if args.agent:
        chat.agent_file = os.path.abspath(args.agent)
    rules = agent_rules(chat.agent_file)  # a malformed agent file fails before anything is read or touched
    if chat.state.strip():
        core.AgentState.from_json(chat.state)
    obj = find_face(args, context)
    if obj is None:
        from .demo_head import build_demo_head

        obj = build_demo_head(context)
    settings = speaking.core_settings(props, voice_overrides(args), obj)
    options = speaking.SpeakOptions(start_frame=0, add_markers=args.markers, audio_folder=audio_folder(args))
    results = []
    for n, phrase in enumerate(_phrases(args), start=1):
        start = args.start if (n == 1 and args.start is not None) else None
        try:
            result = say(scene, obj, phrase, settings, options, start_frame=start)
        except core.SpeechError as exc:
            raise core.SpeechError(f"phrase {n}: {exc}") from None
        results.append(result)
        speaking.remember_line(props, result.speak.performance, result.start_frame)
        for warning in result.speak.warnings:
            print(f"speak: warning: {' '.join(str(warning).split())}", file=sys.stderr)
        out(f"speak: {n}: {result.summary(obj.name, rules.name)}", flush=True)
    if not results:
        raise core.SpeechError("--chat: no phrases (one a line on stdin, or in --chat-file)")
    return obj, results


def headless_chat(args, context) -> int:
    """`speak --chat`: the conversation, then --output / --render / --still as for a single line."""
    from .headless import open_mouth_frame, save_blend

    scene = context.scene
    obj, results = run_chat(args, context)
    first, last = results[0], results[-1]
    if args.output:
        print(f"speak: saved {save_blend(args.output)}")
    if args.still:
        from .preview import render_still

        frame = int(round(last.start_frame)) + open_mouth_frame(last.speak.performance)
        spoken = (int(math.floor(first.start_frame)), int(math.ceil(max(r.speak.strip.frame_end for r in results))))
        render_still(scene, obj, os.path.abspath(args.still), frame, size=args.size, frames=spoken)
        print(f"speak: still {os.path.abspath(args.still)} (frame {frame}, the last reply)")
    if args.render:
        from .preview import render_video

        start = int(math.floor(min(first.start_frame, first.speak.strip.frame_start)))
        end = max(start, int(math.ceil(max(r.speak.strip.frame_end for r in results))))
        render_video(scene, obj, os.path.abspath(args.render), start, end, size=args.size)
        print(f"speak: video {os.path.abspath(args.render)} (frames {start}–{end})")
    return 0


__all__ = ["ChatResult", "agent_rules", "headless_chat", "last_end", "lead_in", "make_agent", "reply_start", "reset",
           "run_chat", "say"]
