"""Sidebar ▸ Speech ▸ Chat and `speak --chat` on the demo head (bpy 4.5 and 5.2): speech.chat_say through
bpy.ops, the conversation in the .blend, reset, the headless loop (file and stdin) and bad input."""

import io
import json
import os
import sys

import pytest

bpy = pytest.importorskip("bpy")

from expressive_speech import core  # noqa: E402
from expressive_speech.operators import blender_api as api  # noqa: E402
from expressive_speech.operators import cli, conversation, speaking  # noqa: E402

PRAISES = ("You are great", "You're amazing!", "wonderful, well done")


def _chat():
    return bpy.context.scene.expressive_speech_chat


def _strips(obj):
    ad = obj.data.shape_keys.animation_data
    if ad is None:
        return []
    return sorted((s for t in ad.nla_tracks if t.name == speaking.TRACK_NAME for s in t.strips),
                  key=lambda s: s.frame_start)


def _sounds():
    return [s for s in (api._strips(bpy.context.scene) or []) if s.type == "SOUND"]


def _happy(reply: str) -> float:
    return max((w.weight for w in core.parse(reply).words if w.emotion == "happy"), default=0.0)


def _say(phrase):
    return bpy.ops.speech.chat_say(phrase=phrase)


# --- Say ------------------------------------------------------------------------------------------------


def test_three_praises_follow_each_other_and_get_happier(head):
    bpy.context.scene.frame_current = 10
    for phrase in PRAISES:
        assert _say(phrase) == {"FINISHED"}
    strips = _strips(head)
    assert len(strips) == 3
    starts = [s.action[speaking.PROP_START] for s in strips]
    assert starts[0] == 10  # no line yet: the current frame
    for prev, nxt in zip(strips, strips[1:]):
        # the next line's strip (its expression lead-in included) begins where the previous ends
        assert prev.frame_end - 1e-3 <= nxt.frame_start < prev.frame_end + 1.0
    assert starts == sorted(starts) and len(set(starts)) == 3
    assert len(_sounds()) == 3
    assert sorted(round(api.strip_frame_range(s)[0]) for s in _sounds()) == [round(x) for x in starts]
    history = _chat().history
    assert [e.phrase for e in history] == list(PRAISES)
    assert [e.intent for e in history] == ["praise"] * 3
    weights = [_happy(e.reply) for e in history]
    assert weights[0] < weights[1] < weights[2] and weights[2] >= 0.8, weights
    assert [e.valence for e in history] == sorted(e.valence for e in history)
    assert history[-1].band == "happy" and _chat().band == "happy"
    assert _chat().valence == pytest.approx(history[-1].valence)
    assert [e.frame for e in history] == starts
    assert all(e.face == head.name and e.reply_text and "<" not in e.reply_text for e in history)
    # the reply's actions are ordinary lines: the keys are those of Speak for the same text
    assert strips[0].action[speaking.PROP_TEXT] == core.parse(history[0].reply).text
    state = json.loads(_chat().state)
    assert state["turn"] == 3 and state["valence"] > 0.8


def test_reply_follows_a_line_spoken_with_speak(head):
    bpy.context.scene.frame_current = 30
    assert bpy.ops.speech.speak(text="<sad>Hello there") == {"FINISHED"}
    first_end = _strips(head)[0].frame_end
    bpy.context.scene.frame_current = 1  # the current frame does not matter once the face has spoken
    assert _say("hello") == {"FINISHED"}
    strips = _strips(head)
    assert len(strips) == 2
    assert first_end - 1e-3 <= strips[1].frame_start < first_end + 1.0
    assert _chat().history[0].intent == "greeting"


def test_say_uses_and_clears_the_panel_field(head):
    _chat().phrase = "thank you so much"
    assert bpy.ops.speech.chat_say() == {"FINISHED"}
    assert _chat().phrase == ""
    assert _chat().history[0].phrase == "thank you so much" and _chat().history[0].intent == "thanks"
    assert bpy.context.scene.expressive_speech.last_line == _chat().history[0].reply_text


def test_mood_survives_save_and_reopen(head, tmp_path):
    for phrase in PRAISES[:2]:
        assert _say(phrase) == {"FINISHED"}
    valence, state, name = _chat().valence, _chat().state, head.name
    end = _strips(head)[-1].frame_end
    path = str(tmp_path / "chat.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    assert len(_chat().history) == 0
    bpy.ops.wm.open_mainfile(filepath=path)
    assert [e.phrase for e in _chat().history] == list(PRAISES[:2])
    assert _chat().state == state and _chat().valence == pytest.approx(valence)
    obj = bpy.data.objects[name]
    bpy.context.view_layer.objects.active = obj
    assert _say(PRAISES[2]) == {"FINISHED"}
    history = _chat().history
    assert len(history) == 3 and history[2].valence > history[1].valence
    assert _happy(history[2].reply) > _happy(history[1].reply)
    assert end - 1e-3 <= _strips(obj)[-1].frame_start < end + 1.0


def test_reset_forgets_history_and_mood_not_lines(head):
    first = None
    for phrase in PRAISES:
        assert _say(phrase) == {"FINISHED"}
        first = first or _chat().history[0].reply
    assert bpy.ops.speech.chat_reset() == {"FINISHED"}
    assert len(_chat().history) == 0 and _chat().state == ""
    assert _chat().valence == 0 and _chat().band == "neutral"
    assert len(_strips(head)) == 3  # the spoken lines stay
    assert _say(PRAISES[0]) == {"FINISHED"}
    assert _chat().history[0].reply == first  # a new conversation, same seed: the same first reply
    assert len(_strips(head)) == 4


def test_insult_lowers_the_mood(head):
    for phrase in ("you are stupid", "I hate you, idiot"):
        assert _say(phrase) == {"FINISHED"}
    history = _chat().history
    assert [e.intent for e in history] == ["insult", "insult"]
    assert history[-1].valence < 0 and history[-1].band in ("sad", "angry")
    emotions = {w.emotion for w in core.parse(history[-1].reply).words}
    assert emotions & {"sad", "angry"}


# --- bad input ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("phrase", ["", "   ", "?!"])
def test_empty_phrase_gets_a_sensible_reply(head, phrase):
    assert _say(phrase) == {"FINISHED"}
    entry = _chat().history[0]
    assert entry.reply.strip() and entry.reply_text.strip()
    assert len(_strips(head)) == 1


def test_typed_tags_are_text(head):
    phrase = "<angry>you are great</angry> <happy*9>"
    assert _say(phrase) == {"FINISHED"}
    entry = _chat().history[0]
    assert entry.phrase == phrase  # stored as typed
    assert entry.intent == "praise"  # the tag did not make it an insult, nor an error
    assert "angry" not in {w.emotion for w in core.parse(entry.reply).words}
    assert _say("<angry>") == {"FINISHED"}
    assert _chat().history[1].phrase == "<angry>"


def test_long_and_non_latin_phrases(head):
    assert _say("привет") == {"FINISHED"}
    assert _chat().history[0].intent == "greeting"
    assert _say("blah " * 2000) == {"FINISHED"}
    assert len(_chat().history) == 2


def test_no_face_is_a_clear_error_and_changes_nothing(addon):
    assert not bpy.ops.speech.chat_say.poll()
    with pytest.raises(RuntimeError, match="no active object"):
        _say("hello")
    bpy.ops.mesh.primitive_cube_add()
    with pytest.raises(RuntimeError, match="no shape keys"):
        _say("hello")
    with pytest.raises(speaking.TargetError, match="no active object"):
        conversation.say(bpy.context.scene, None, "hello", core.Settings.make(), speaking.SpeakOptions(start_frame=1))
    assert len(_chat().history) == 0 and _chat().state == ""


def test_bad_agent_file_names_the_key_and_changes_nothing(head, tmp_path):
    assert _say("hello") == {"FINISHED"}
    state = _chat().state
    bad = tmp_path / "agent.toml"
    bad.write_text('name = "X"\nseed = 1\nbogus = 3\n', encoding="utf-8")
    _chat().agent_file = str(bad)
    with pytest.raises(RuntimeError, match="bogus"):
        _say("you are great")
    assert _chat().state == state and len(_chat().history) == 1 and len(_strips(head)) == 1
    _chat().agent_file = str(tmp_path / "missing.toml")
    with pytest.raises(RuntimeError, match="not found"):
        _say("you are great")
    _chat().agent_file = ""
    assert _say("you are great") == {"FINISHED"}


def test_unreadable_saved_state_is_an_error(head):
    _chat().state = "{not json"
    with pytest.raises(RuntimeError, match="conversation state"):
        _say("hello")
    assert len(_strips(head)) == 0


def test_registered_in_the_speech_tab(addon):
    panel = bpy.types.SPEECH_PT_chat
    assert panel.bl_category == "Speech" and panel.bl_parent_id == "SPEECH_PT_speak"
    assert hasattr(bpy.types, "SPEECH_UL_chat")
    assert bpy.ops.speech.chat_reset.poll()


# --- headless -------------------------------------------------------------------------------------------


def _run(capsys, *argv):
    rc = cli.run(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_headless_chat_file(head, tmp_path, capsys):
    phrases = tmp_path / "talk.txt"
    phrases.write_text("\n".join(PRAISES) + "\n", encoding="utf-8")
    out_blend = tmp_path / "out" / "talk.blend"
    rc, out, err = _run(capsys, "--chat-file", str(phrases), "--output", str(out_blend))
    assert rc == 0, err
    lines = [line for line in out.splitlines() if line.startswith("speak: ") and "saved" not in line]
    assert len(lines) == 3 and all("praise" in line for line in lines)
    strips = _strips(head)
    assert len(strips) == 3
    for prev, nxt in zip(strips, strips[1:]):
        assert prev.frame_end - 1e-3 <= nxt.frame_start < prev.frame_end + 1.0
    weights = [_happy(e.reply) for e in _chat().history]
    assert weights == sorted(weights) and weights[0] < weights[2]
    assert os.path.exists(out_blend) and not os.path.exists(str(out_blend) + "1")
    bpy.ops.wm.open_mainfile(filepath=str(out_blend))
    assert [e.phrase for e in _chat().history] == list(PRAISES)
    assert all(s.filepath.startswith("//speech") for s in bpy.data.sounds)


def test_headless_chat_stdin_goes_on_from_the_file(head, capsys, monkeypatch):
    assert _say("hello") == {"FINISHED"}
    capsys.readouterr()
    monkeypatch.setattr(sys, "stdin", io.StringIO("you are great\nthanks\n"))
    rc, out, err = _run(capsys, "--chat")
    assert rc == 0, err
    lines = out.strip().splitlines()
    assert len(lines) == 2 and lines[0].startswith("speak: 1: ") and "[thanks;" in lines[1]
    assert [e.intent for e in _chat().history] == ["greeting", "praise", "thanks"]
    assert len(_strips(head)) == 3


def test_headless_chat_demo_head_and_start(addon, capsys, monkeypatch):
    monkeypatch.setattr(sys, "stdin", io.StringIO("hi\n\n"))
    rc, out, err = _run(capsys, "--chat", "--demo-head", "--start", "100")
    assert rc == 0, err
    assert len(out.strip().splitlines()) == 2
    obj = bpy.data.objects["DemoHead"]
    starts = [s.action[speaking.PROP_START] for s in _strips(obj)]
    assert starts[0] == 100 and starts[1] > 100
    assert [e.intent for e in _chat().history] == ["greeting", "empty"]


@pytest.mark.parametrize("argv, message", [
    (("--chat-file", "/nonexistent/talk.txt"), "cannot read /nonexistent/talk.txt"),
    (("--chat", "--text", "hi"), "no --text"),
])
def test_headless_chat_errors_are_one_line(head, capsys, argv, message):
    rc, out, err = _run(capsys, *argv)
    assert rc != 0
    assert err.count("\n") == 1 and err.startswith("speak: error: ") and message in err
    assert len(_strips(head)) == 0 and len(_chat().history) == 0


def test_headless_chat_without_face_or_phrases(addon, capsys, monkeypatch):
    monkeypatch.setattr(sys, "stdin", io.StringIO("hello\n"))
    rc, out, err = _run(capsys, "--chat")
    assert rc != 0 and err.count("\n") == 1 and "no mesh with shape keys" in err
    assert len(_chat().history) == 0
    bpy.ops.speech.add_demo_head()
    capsys.readouterr()
    monkeypatch.setattr(sys, "stdin", io.StringIO(""))
    rc, out, err = _run(capsys, "--chat")
    assert rc != 0 and err.count("\n") == 1 and "no phrases" in err


# --- the panel draws (a recording stand-in for UILayout: no window headless) ---------------------------------


class _Layout:
    def __init__(self, log):
        self.log = log

    def __setattr__(self, name, value):
        object.__setattr__(self, name, value)

    def __getattr__(self, name):
        def call(*args, **kwargs):
            self.log.append((name, args, kwargs))
            return _Layout(self.log)

        return call


def _draw(context):
    from types import SimpleNamespace

    from expressive_speech.panels import chat as chat_panel

    log = []
    chat_panel.SPEECH_PT_chat.draw(SimpleNamespace(layout=_Layout(log)), context)
    return log


def test_panel_draws_mood_history_field_and_buttons(head):
    log = _draw(bpy.context)
    assert ("label", (), {"text": "Say something to the face", "icon": "INFO"}) in log
    ops = [args[0] for name, args, _ in log if name == "operator"]
    assert ops == ["speech.chat_say", "speech.chat_reset"]
    assert any(name == "prop" and args[1] == "phrase" for name, args, _ in log)
    for phrase in PRAISES:
        assert _say(phrase) == {"FINISHED"}
    log = _draw(bpy.context)
    assert any(name == "template_list" and args[0] == "SPEECH_UL_chat" for name, args, _ in log)
    bars = [kw for name, _, kw in log if name == "progress"]
    assert bars and bars[0]["factor"] > 0.9 and bars[0]["text"].startswith("Happy")
    texts = [kw.get("text", "") for name, _, kw in log if name == "label"]
    assert f"You: {PRAISES[2]}" in texts and any(t.startswith("Reply: <") for t in texts)


def test_history_list_rows_and_search(head):
    from types import SimpleNamespace

    from expressive_speech.panels import chat as chat_panel

    for phrase in ("hello", "you are great"):
        assert _say(phrase) == {"FINISHED"}
    ul = chat_panel.SPEECH_UL_chat
    log = []
    entry = _chat().history[1]
    ul.draw_item(None, bpy.context, _Layout(log), _chat(), entry, 0, _chat(), "active_index", 1)
    labels = [kw["text"] for name, _, kw in log if name == "label"]
    assert labels == ["you are great", entry.reply_text]
    fake = SimpleNamespace(filter_name="GREAT", bitflag_filter_item=1 << 30)
    flags, order = ul.filter_items(fake, bpy.context, _chat(), "history")
    assert flags == [0, 1 << 30] and order == []
