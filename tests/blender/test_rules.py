"""The Rules sidebar: tables in the .blend, live re-animation without TTS, presets, A/B compare (real bpy)."""

import pytest

bpy = pytest.importorskip("bpy")

from expressive_speech.core.speech import espeak  # noqa: E402


@pytest.fixture
def face(head):
    return head


@pytest.fixture
def tts_calls(monkeypatch):
    """Counts real eSpeak runs (the engine still runs: this only counts)."""
    calls = []
    real = espeak.synthesize

    def counting(*args, **kwargs):
        calls.append(args[0] if args else kwargs.get("text"))
        return real(*args, **kwargs)

    monkeypatch.setattr(espeak, "synthesize", counting)
    return calls


def values(obj, name, frames):
    scene = bpy.context.scene
    out = []
    for f in frames:
        scene.frame_set(f)
        out.append(round(obj.data.shape_keys.key_blocks[name].value, 4))
    return out


def phone_frame(obj, phone, word=0):
    """Scene frame at the middle of a phone of the face's last line (from the stored timings)."""
    from expressive_speech.core.utterance_io import loads

    action = next(a for a in bpy.data.actions if "speech_utterance" in a)
    utt = loads(action["speech_utterance"])
    p = next(p for p in utt.phones if p.phone == phone and p.word == word)
    fps = bpy.context.scene.render.fps / bpy.context.scene.render.fps_base
    return round(action["speech_start"] + (p.start + p.end) / 2 * fps)


def rule(name):
    return next(r for r in bpy.context.scene.expressive_speech_rules.rules if r.name == name)


def test_tables_start_from_the_shipped_rules(face):
    tables = bpy.context.scene.expressive_speech_rules
    assert not tables.initialised
    bpy.ops.speech.rules_edit()
    assert [r.name for r in tables.rules] == ["Overwrite-H", "OO-L", "Round-Vowels-bw", "Round-Vowels-fw", "W"]
    assert {v.name for v in tables.visemes} >= {"aa", "aw", "sil", "uw"}
    assert next(v for v in tables.visemes if v.name == "aw").recipe == "aah @0.6 -> oohq @0.4"
    assert {e.name for e in tables.emotions} >= {"happy", "angry"} and len(tables.constraints) >= 4
    assert not any(r.error for r in tables.rules)


def test_soon_changes_live_when_its_rule_is_switched_off_and_on(face, tts_calls):
    bpy.ops.speech.speak(text="soon", start_frame=1)
    bpy.ops.speech.rules_edit()
    calls = len(tts_calls)
    f = phone_frame(face, "s")
    on = values(face, "ooh,Q", [f])[0]
    assert on > 0.3
    rule("Round-Vowels-bw").enabled = False
    off = values(face, "ooh,Q", [f])[0]
    assert off < on - 0.2
    rule("Round-Vowels-bw").enabled = True
    assert values(face, "ooh,Q", [f])[0] == pytest.approx(on, abs=1e-4)
    assert len(tts_calls) == calls, "a rule edit must not run the speech engine"


def test_store_rounds_and_strength_does_not_live(face):
    bpy.ops.speech.speak(text="store", start_frame=1)
    bpy.ops.speech.speak(text="strength", start_frame=40)
    bpy.ops.speech.rules_edit()
    store_s, strength_s = phone_frame(face, "t"), None
    from expressive_speech.core.utterance_io import loads

    strength_action = next(a for a in bpy.data.actions if a.get("speech_text") == "strength")
    utt = loads(strength_action["speech_utterance"])
    t = next(p for p in utt.phones if p.phone == "t")
    strength_s = round(40 + (t.start + t.end) / 2 * 24)
    store_action = next(a for a in bpy.data.actions if a.get("speech_text") == "store")
    utt = loads(store_action["speech_utterance"])
    t = next(p for p in utt.phones if p.phone == "t")
    store_s = round(1 + (t.start + t.end) / 2 * 24)
    assert values(face, "oh", [store_s])[0] > 0.1 and values(face, "oh", [strength_s])[0] == 0
    rule("Round-Vowels-bw").enabled = False
    rule("Round-Vowels-fw").enabled = False
    assert values(face, "oh", [store_s])[0] < 0.05
    rule("Round-Vowels-bw").enabled = True
    rule("Round-Vowels-fw").enabled = True
    assert values(face, "oh", [store_s])[0] > 0.1 and values(face, "oh", [strength_s])[0] == 0


def test_hi_susie_smile_follows_the_constraint_table(face):
    bpy.ops.speech.speak(text="<surprised>Hi <happy>Susie", start_frame=1)
    bpy.ops.speech.rules_edit()
    tables = bpy.context.scene.expressive_speech_rules
    f = phone_frame(face, "uw", word=1)
    with_constraint = values(face, "SmileClosed", [f])[0]
    index = next(i for i, c in enumerate(tables.constraints) if c.name == "Smile-rounding")
    tables.constraints_index = index
    bpy.ops.speech.rule_row(table="constraints", action="REMOVE")
    without = values(face, "SmileClosed", [f])[0]
    assert without > with_constraint + 0.1
    bpy.ops.speech.rules_edit(reset=True)
    assert values(face, "SmileClosed", [f])[0] == pytest.approx(with_constraint, abs=1e-4)
    # the emotion table too: a stronger smile for happy shows at once
    happy = next(e for e in tables.emotions if e.name == "happy")
    happy.shapes = "SmileClosed 1"
    assert values(face, "SmileClosed", [f + 4])[0] > 0.9


def test_a_bad_entry_turns_the_row_red_and_is_skipped(face):
    bpy.ops.speech.speak(text="soon", start_frame=1)
    bpy.ops.speech.rules_edit()
    f = phone_frame(face, "s")
    before = values(face, "ooh,Q", [f])[0]
    r = rule("Round-Vowels-bw")
    r.sources = "ao, ow, qq"
    assert "unknown phone 'qq'" in r.error
    assert values(face, "ooh,Q", [f])[0] < before  # the broken rule is skipped
    r.sources = "ao, ow, oy, uw"
    assert r.error == "" and values(face, "ooh,Q", [f])[0] == pytest.approx(before, abs=1e-4)
    visemes = bpy.context.scene.expressive_speech_rules.visemes
    aw = next(v for v in visemes if v.name == "aw")
    aw.recipe = "aah @0.6 -> oohq @0.3"
    assert "add up to 1" in aw.error


def test_rows_add_duplicate_move_remove(face):
    bpy.ops.speech.rules_edit()
    tables = bpy.context.scene.expressive_speech_rules
    tables.rules_index = 0
    bpy.ops.speech.rule_row(table="rules", action="DUPLICATE")
    assert [r.name for r in tables.rules][:2] == ["Overwrite-H", "Overwrite-H copy"]
    bpy.ops.speech.rule_row(table="rules", action="DOWN")
    assert tables.rules[2].name == "Overwrite-H copy" and tables.rules_index == 2
    bpy.ops.speech.rule_row(table="rules", action="UP")
    bpy.ops.speech.rule_row(table="rules", action="REMOVE")
    assert [r.name for r in tables.rules] == ["Overwrite-H", "OO-L", "Round-Vowels-bw", "Round-Vowels-fw", "W"]
    bpy.ops.speech.rule_row(table="rules", action="ADD")
    assert tables.rules[-1].error  # a new rule needs sources and targets


def test_presets_round_trip_and_a_broken_file_changes_nothing(face, tmp_path):
    bpy.ops.speech.rules_edit()
    tables = bpy.context.scene.expressive_speech_rules
    rule("OO-L").strength = 0.33
    rule("W").enabled = False
    next(v for v in tables.visemes if v.name == "ae").recipe = "0.4 ee + 0.6 bigaah"
    next(r for r in tables.prosody if r.name == "sad").rate = -33.0
    next(r for r in tables.gestures if r.name == "accent.nod").value = 4.5
    next(r for r in tables.gesture_emotions if r.name == "angry").motion = 2.5
    snapshot = lambda: ([tuple(getattr(r, f) for f in ("name", "enabled", "direction", "sources", "targets",
                                                       "strength", "reach", "decay")) for r in tables.rules],
                        [(v.name, v.recipe) for v in tables.visemes],
                        [(c.name, c.emotion, c.phones, c.shapes) for c in tables.constraints],
                        [(e.name, e.shapes) for e in tables.emotions],
                        [(r.name, round(r.rate, 4), round(r.pitch, 4)) for r in tables.prosody],
                        [(r.name, round(r.value, 4)) for r in tables.gestures],
                        [(r.name, round(r.motion, 4)) for r in tables.gesture_emotions])
    saved = snapshot()
    path = tmp_path / "lesson.toml"
    assert bpy.ops.speech.ruleset_save(filepath=str(path)) == {"FINISHED"}
    bpy.ops.speech.ruleset_preset(preset="shipped:none")
    assert len(tables.rules) == 0
    bpy.ops.speech.rules_edit(reset=True)  # the voice and gesture tables too (the presets leave them alone)
    assert next(r for r in tables.gestures if r.name == "accent.nod").value != 4.5
    bpy.ops.speech.ruleset_load(filepath=str(path))
    assert snapshot() == saved
    broken = tmp_path / "broken.toml"
    broken.write_text('[[rule]]\nname = "X"\ndirection = "sideways"\nsources = ["uw"]\ntargets = ["s"]\n'
                      'strength = 0.5\n')
    with pytest.raises(RuntimeError, match=r"broken.toml, rule 'X', key 'direction'"):
        bpy.ops.speech.ruleset_load(filepath=str(broken))
    assert snapshot() == saved
    bpy.ops.speech.ruleset_save_preset(name="lesson one")
    from expressive_speech.operators.rules import preset_items

    assert "user:lesson one" in [i[0] for i in preset_items(None, bpy.context)]
    bpy.ops.speech.ruleset_preset(preset="shipped:strong")
    assert all(r.reach == 6 for r in tables.rules)
    bpy.ops.speech.ruleset_preset(preset="user:lesson one")
    assert snapshot() == saved


def test_coarticulation_toggle_and_ab_compare(face):
    bpy.ops.speech.speak(text="soon", start_frame=1)
    f = phone_frame(face, "s")
    on = values(face, "ooh,Q", [f])[0]
    props = bpy.context.scene.expressive_speech
    props.use_coarticulation = False
    off = values(face, "ooh,Q", [f])[0]
    assert off < on - 0.2
    props.use_coarticulation = True
    assert values(face, "ooh,Q", [f])[0] == pytest.approx(on, abs=1e-4)
    assert bpy.ops.speech.compare_ab() == {"FINISHED"}
    copy = bpy.data.objects["DemoHead (no coarticulation)"]
    assert copy.location.x > face.location.x
    assert values(copy, "ooh,Q", [f])[0] == pytest.approx(off, abs=1e-4)
    assert values(face, "ooh,Q", [f])[0] == pytest.approx(on, abs=1e-4)  # the original is untouched
    # the copy has actions of its own; clearing it leaves the original speaking
    bpy.context.view_layer.objects.active = copy
    bpy.ops.speech.clear()
    assert values(face, "ooh,Q", [f])[0] == pytest.approx(on, abs=1e-4)


def test_animation_controls_are_live(face, tts_calls):
    bpy.ops.speech.speak(text="Bob", start_frame=1)
    calls = len(tts_calls)
    f = phone_frame(face, "b")
    full = values(face, "B,M,P", [f])[0]
    bpy.context.scene.expressive_speech.strength = 0.5
    assert values(face, "B,M,P", [f])[0] == pytest.approx(full * 0.5, abs=1e-3)
    assert len(tts_calls) == calls


def test_stored_timings_survive_save_and_reload(face, tmp_path):
    bpy.ops.speech.speak(text="soon", start_frame=1)
    path = tmp_path / "face.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.open_mainfile(filepath=str(path))
    obj = bpy.data.objects["DemoHead"]
    f = phone_frame(obj, "s")
    on = values(obj, "ooh,Q", [f])[0]
    bpy.context.scene.expressive_speech.use_coarticulation = False
    assert values(obj, "ooh,Q", [f])[0] < on - 0.2


def test_apply_reanimates_after_edits_made_with_live_off(face, tts_calls):
    bpy.ops.speech.speak(text="soon", start_frame=1)
    bpy.ops.speech.rules_edit()
    tables = bpy.context.scene.expressive_speech_rules
    f = phone_frame(face, "s")
    on = values(face, "ooh,Q", [f])[0]
    tables.live = False
    rule("Round-Vowels-bw").enabled = False
    assert values(face, "ooh,Q", [f])[0] == pytest.approx(on, abs=1e-4)  # not applied yet
    calls = len(tts_calls)
    assert bpy.ops.speech.rules_apply() == {"FINISHED"}
    assert values(face, "ooh,Q", [f])[0] < on - 0.2
    assert len(tts_calls) == calls


def test_blinks_toggle_keys_the_demo_heads_blink_keys_live(face):
    bpy.context.scene.expressive_speech.use_blinks = False  # on by default: this test switches them on live
    bpy.ops.speech.speak(text="The quick brown fox jumps over the lazy dog, twice over.", start_frame=1)
    frames = range(1, 90)
    assert max(values(face, "BlinkLeft", frames)) == 0.0
    bpy.context.scene.expressive_speech.use_blinks = True
    closed = values(face, "BlinkLeft", frames)
    assert max(closed) == pytest.approx(1.0, abs=1e-3) and closed == values(face, "BlinkRight", frames)


def gesture_row(name):
    return next(r for r in bpy.context.scene.expressive_speech_rules.gestures if r.name == name)


def test_voice_and_gesture_tables_start_from_the_shipped_rules(face):
    from expressive_speech.core import load_gestures, load_prosody

    bpy.ops.speech.rules_edit()
    tables = bpy.context.scene.expressive_speech_rules
    shipped = load_prosody().emotions
    assert {r.name for r in tables.prosody} == set(shipped)
    angry = next(r for r in tables.prosody if r.name == "angry")
    assert (angry.pitch, angry.rate, angry.volume) == pytest.approx(
        (shipped["angry"].prosody.pitch, shipped["angry"].prosody.rate, shipped["angry"].prosody.volume))
    assert gesture_row("accent.nod").value == pytest.approx(load_gestures().nod)
    assert {r.name for r in tables.gesture_emotions} >= {"angry", "sad", "surprised"}
    assert not any(r.error for r in (*tables.prosody, *tables.gestures))


def test_a_gesture_row_reanimates_live_without_speech(face, tts_calls):
    text = "The quick brown fox jumps over the lazy dog, twice over. Then it sleeps, and it dreams."
    bpy.ops.speech.speak(text=text, start_frame=1)
    bpy.ops.speech.rules_edit()
    calls = len(tts_calls)
    frames = range(1, 200)
    before = values(face, "BlinkLeft", frames)
    assert max(before) > 0.9
    gesture_row("blink.phrase_pause").value = 5.0  # no pause is this long: no blink at a phrase boundary
    gesture_row("blink.max_interval").value = 60.0  # and none every few seconds
    gesture_row("blink.min_interval").value = 59.0
    fewer = values(face, "BlinkLeft", frames)
    assert sum(fewer) < sum(before) - 1.0
    assert len(tts_calls) == calls, "a gesture edit must not run the speech engine"
    bpy.ops.speech.rules_edit(reset=True)
    assert values(face, "BlinkLeft", frames) == before


def test_a_bad_gesture_value_turns_red_and_keeps_the_shipped_one(face):
    bpy.ops.speech.speak(text="The quick brown fox jumps over the lazy dog.", start_frame=1)
    bpy.ops.speech.rules_edit()
    frames = range(1, 80)
    before = values(face, "BlinkLeft", frames)
    row = gesture_row("gaze.chance")
    row.value = 7.0  # a chance above 1
    assert "outside" in row.error
    low, high = gesture_row("gaze.min_amplitude"), gesture_row("gaze.max_amplitude")
    row.value = 0.8
    assert not row.error
    low.value, high.value = 0.5, 0.2  # the minimum above the maximum: the minimum's row says so
    assert low.error and "larger" in low.error
    assert values(face, "BlinkLeft", frames) == before


def test_a_voice_row_applies_on_the_next_speak(face, tts_calls):
    bpy.ops.speech.speak(text="<neutral>One two three four five six.", start_frame=1)
    bpy.ops.speech.rules_edit()
    first = next(a for a in bpy.data.actions if "speech_utterance" in a)
    keys = dict(first.items())["speech_utterance"]
    calls = len(tts_calls)
    neutral = next(r for r in bpy.context.scene.expressive_speech_rules.prosody if r.name == "neutral")
    neutral.rate = 80.0  # much faster
    angry = next(r for r in bpy.context.scene.expressive_speech_rules.prosody if r.name == "angry")
    angry.pitch = -95.0  # below the table's range: red, spoken as shipped
    assert "pitch" in angry.error and not neutral.error
    assert len(tts_calls) == calls and first["speech_utterance"] == keys  # not re-spoken, not re-animated
    from expressive_speech.core.utterance_io import loads

    slow = loads(first["speech_utterance"]).duration
    bpy.ops.speech.speak(text="<neutral>One two three four five six.", start_frame=1)
    now = next(a for a in bpy.data.actions if "speech_utterance" in a)
    assert loads(now["speech_utterance"]).duration < 0.8 * slow
