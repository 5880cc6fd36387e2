"""The rule tables of the Rules sidebar, stored per scene (`scene.expressive_speech_rules`).

Initialised from rules/*.toml; every edit validates its row (a bad row turns red and is
skipped) and re-animates the spoken lines from their stored timings — no new TTS.
"""

import bpy

from .. import core
from . import hooks

_emotion_items: list[tuple[str, str, str]] = []  # Blender needs the callback's strings kept alive


def _emotions(self, context):
    """The core's emotions, listed on first use (not at register)."""
    if not _emotion_items:
        _emotion_items.extend((e, e.title(), f"the {e} emotion") for e in core.EMOTIONS)
    return _emotion_items

_applying = False


def _changed(self, context):
    """A row changed: validate it, then re-apply the tables live."""
    tables = context.scene.expressive_speech_rules
    validate(tables, self)
    if tables.live and not _applying:
        hooks.reanimate(context, "rules")


class SpeechRuleRow(bpy.types.PropertyGroup):
    enabled: bpy.props.BoolProperty(name="Enabled", default=True, update=_changed)
    name: bpy.props.StringProperty(name="Name", update=_changed)
    direction: bpy.props.EnumProperty(
        name="Direction", update=_changed,
        items=[("backward", "Backward", "The source reaches back to earlier phones (anticipation)"),
               ("forward", "Forward", "The source carries over to later phones")])
    sources: bpy.props.StringProperty(name="Sources", update=_changed,
                                      description="Phone ids, aliases (ee oo h ai) or classes (@vowel), "
                                                  "separated by commas or spaces")
    targets: bpy.props.StringProperty(name="Targets", update=_changed,
                                      description="Phones the source's mouth shape blends into")
    strength: bpy.props.FloatProperty(name="Strength", min=0.0, max=1.0, default=0.5, update=_changed,
                                      description="How much of the source's shape each target takes (1 = overwrite)")
    reach: bpy.props.IntProperty(name="Reach", min=1, max=6, default=6, update=_changed,
                                 description="At most this many phones (Kent 1977: up to six)")
    decay: bpy.props.FloatProperty(name="Decay", min=0.0, max=1.0, default=1.0, update=_changed,
                                   description="Strength × decay for each further phone")
    error: bpy.props.StringProperty(name="Problem")


class SpeechVisemeRow(bpy.types.PropertyGroup):
    # name = the phone id
    recipe: bpy.props.StringProperty(name="Recipe", update=_changed,
                                     description="'aah', '0.5 aah + 0.5 bigaah', or a diphthong "
                                                 "'aah @0.6 -> oohq @0.4'")
    error: bpy.props.StringProperty(name="Problem")


class SpeechEmotionRow(bpy.types.PropertyGroup):
    # name = the emotion
    shapes: bpy.props.StringProperty(name="Shapes", update=_changed,
                                     description="Expression shapes and weights, e.g. 'SmileClosed 0.7, SmileOpen 0.3'")
    error: bpy.props.StringProperty(name="Problem")


class SpeechConstraintRow(bpy.types.PropertyGroup):
    emotion: bpy.props.EnumProperty(name="Emotion", items=_emotions, update=_changed)
    phones: bpy.props.StringProperty(name="Phones", update=_changed,
                                     description="Phones (ids, aliases, @classes) during which these shapes apply")
    shapes: bpy.props.StringProperty(name="Shapes", update=_changed,
                                     description="Shapes used instead of the emotion's own, e.g. 'Anger.upper 1'")
    error: bpy.props.StringProperty(name="Problem")


def _prosody_changed(self, context):
    """A voice row changed: checked, not re-animated (the stored speech keeps its voice); the next Speak uses it."""
    if hasattr(self, "error"):
        error = _prosody_error(self)
        if self.error != error:
            self.error = error


_PCT = {"min": -100.0, "max": 100.0, "subtype": "NONE", "update": _prosody_changed}


class SpeechProsodyRow(bpy.types.PropertyGroup):
    # name = the emotion; percent against the voice's own (core/prosody.py LIMITS bound them again)
    pitch: bpy.props.FloatProperty(name="Pitch", description="Pitch level change, %", **_PCT)
    range: bpy.props.FloatProperty(name="Range", description="Pitch range change, %", **_PCT)
    rate: bpy.props.FloatProperty(name="Rate", description="Speaking rate change, % (+ = faster)", **_PCT)
    volume: bpy.props.FloatProperty(name="Volume", description="Loudness change, %", **_PCT)
    rise: bpy.props.FloatProperty(name="Rise", description="Pitch added to the last word of a run of the emotion, %",
                                  **_PCT)
    error: bpy.props.StringProperty(name="Problem")


class SpeechGestureValue(bpy.types.PropertyGroup):
    # name = "table.key" of rules/gestures.toml
    value: bpy.props.FloatProperty(name="Value", update=_changed, precision=3)
    error: bpy.props.StringProperty(name="Problem")


class SpeechGestureEmotion(bpy.types.PropertyGroup):
    # name = the emotion; file key `raise` is `lift` here (raise is a Python keyword)
    lift: bpy.props.FloatProperty(name="Raise", min=0.0, max=3.0, update=_changed,
                                  description="Accent brow raise ×")
    lower: bpy.props.FloatProperty(name="Lower", min=0.0, max=1.0, update=_changed, description="browDown per accent")
    speed: bpy.props.FloatProperty(name="Speed", min=0.2, max=5.0, default=1.0, update=_changed,
                                   description="Attack and release this many times faster")
    motion: bpy.props.FloatProperty(name="Motion", min=0.0, max=3.0, default=1.0, update=_changed,
                                    description="Every brow, gaze and head movement ×")
    blink_rate: bpy.props.FloatProperty(name="Blink Rate", min=0.1, max=5.0, default=1.0, update=_changed,
                                        description="Blinks this many times as often")


class SpeechRuleTables(bpy.types.PropertyGroup):
    initialised: bpy.props.BoolProperty(default=False)
    live: bpy.props.BoolProperty(name="Live", default=True,
                                 description="Re-animate the spoken lines as soon as a table changes")
    rules: bpy.props.CollectionProperty(type=SpeechRuleRow)
    rules_index: bpy.props.IntProperty()
    visemes: bpy.props.CollectionProperty(type=SpeechVisemeRow)
    visemes_index: bpy.props.IntProperty()
    emotions: bpy.props.CollectionProperty(type=SpeechEmotionRow)
    emotions_index: bpy.props.IntProperty()
    constraints: bpy.props.CollectionProperty(type=SpeechConstraintRow)
    constraints_index: bpy.props.IntProperty()
    prosody: bpy.props.CollectionProperty(type=SpeechProsodyRow)
    prosody_index: bpy.props.IntProperty()
    prosody_lead_in: bpy.props.FloatProperty(name="Lead-in", min=0.0, max=1.0, default=0.25, update=_prosody_changed,
                                             description="s over which the voice ramps into a new emotion")
    gestures: bpy.props.CollectionProperty(type=SpeechGestureValue)
    gestures_index: bpy.props.IntProperty()
    gesture_emotions: bpy.props.CollectionProperty(type=SpeechGestureEmotion)
    gesture_emotions_index: bpy.props.IntProperty()
    preset_name: bpy.props.StringProperty(name="Preset Name", default="my rules",
                                          description="Name of the user preset to save")


def _rows(collection, fields):
    return [{f: getattr(item, f) for f in fields} for item in collection]


RULE_FIELDS = ("name", "enabled", "direction", "sources", "targets", "strength", "reach", "decay")


def rule_rows(tables):
    return _rows(tables.rules, RULE_FIELDS)


def viseme_rows(tables):
    return [{"phone": v.name, "recipe": v.recipe} for v in tables.visemes]


def emotion_rows(tables):
    return [{"emotion": e.name, "shapes": e.shapes} for e in tables.emotions]


def constraint_rows(tables):
    return _rows(tables.constraints, ("name", "emotion", "phones", "shapes"))


PROSODY_FIELDS = ("pitch", "range", "rate", "volume", "rise")
GESTURE_EMOTION_FIELDS = {"raise": "lift", "lower": "lower", "speed": "speed", "motion": "motion",
                          "blink_rate": "blink_rate"}


def prosody_rows(tables):
    return [{"emotion": r.name, **{f: getattr(r, f) for f in PROSODY_FIELDS}} for r in tables.prosody]


def gesture_value_rows(tables):
    return [{"name": r.name, "value": r.value} for r in tables.gestures]


def gesture_emotion_rows(tables):
    return [{"emotion": r.name, **{k: getattr(r, a) for k, a in GESTURE_EMOTION_FIELDS.items()}}
            for r in tables.gesture_emotions]


DUPLICATE = "name: another rule has this name"


def validate(tables, edited=None) -> None:
    """Set each row's `error` ('' when fine). Of rules sharing a name one is kept: never the row just ``edited``
    (the one renamed onto another's name), nor one already marked; the others are marked and skipped."""
    rs = core.rulesets
    phoneset = core.default_rules().phoneset
    rows = list(tables.rules)
    errors = [rs.check_rule_row({f: getattr(row, f) for f in RULE_FIELDS}, phoneset, i) for i, row in enumerate(rows)]
    groups: dict[str, list[int]] = {}
    for i, row in enumerate(rows):
        if not errors[i]:
            groups.setdefault(row.name, []).append(i)
    mine = edited.as_pointer() if edited is not None else None
    for group in groups.values():
        if len(group) > 1:
            ranked = sorted(group, key=lambda i: (rows[i].as_pointer() == mine, rows[i].error == DUPLICATE, i))
            for i in ranked[1:]:
                errors[i] = DUPLICATE
    for row, error in zip(rows, errors):
        if row.error != error:
            row.error = error
    for row in tables.visemes:
        error = rs.check_recipe(row.name, row.recipe, phoneset)
        if row.error != error:
            row.error = error
    for row in tables.emotions:
        error = rs.check_emotion({"emotion": row.name, "shapes": row.shapes}, phoneset)
        if row.error != error:
            row.error = error
    for row in tables.constraints:
        error = rs.check_constraint({"name": row.name, "emotion": row.emotion, "phones": row.phones,
                                     "shapes": row.shapes}, phoneset)
        if row.error != error:
            row.error = error
    _validate_gestures(tables)
    for row in tables.prosody:
        error = _prosody_error(row)
        if row.error != error:
            row.error = error


def _prosody_error(row) -> str:
    try:
        core.rulesets.prosody_from_rows([{"emotion": row.name, **{f: getattr(row, f) for f in PROSODY_FIELDS}}], 0.25)
    except core.RuleError as exc:
        return str(exc)
    return ""


def _validate_gestures(tables) -> None:
    """Each value in its range; then the table as a whole (a minimum above its maximum marks the row named)."""
    rs = core.rulesets
    errors = {row.name: rs.check_gesture_value(row.name, row.value) for row in tables.gestures}
    if not any(errors.values()) and len(tables.gestures):
        try:
            rs.gestures_from_rows(gesture_value_rows(tables), gesture_emotion_rows(tables))
        except core.RuleError as exc:  # e.g. gaze.min_amplitude above gaze.max_amplitude: the row it names
            name = f"{exc.rule}.{exc.key}"
            errors[name if name in errors else tables.gestures[0].name] = exc.reason
    for row in tables.gestures:
        if row.error != errors[row.name]:
            row.error = errors[row.name]


def fill(tables, coarticulation=None, visemes=None, expressions=None, prosody=None, gestures=None) -> None:
    """Replace tables with the given core rule objects (None leaves that table alone)."""
    global _applying
    rs = core.rulesets

    _applying = True
    try:
        if coarticulation is not None:
            tables.rules.clear()
            for row in rs.rule_rows(coarticulation):
                item = tables.rules.add()
                for f in RULE_FIELDS:
                    setattr(item, f, row[f])
        if visemes is not None:
            tables.visemes.clear()
            for row in visemes:
                item = tables.visemes.add()
                item.name, item.recipe = row["phone"], row["recipe"]
        if expressions is not None:
            emotions, constraints = rs.expression_rows(expressions)
            tables.emotions.clear()
            for row in emotions:
                item = tables.emotions.add()
                item.name, item.shapes = row["emotion"], row["shapes"]
            tables.constraints.clear()
            for row in constraints:
                item = tables.constraints.add()
                item.name, item.emotion, item.phones, item.shapes = (row["name"], row["emotion"], row["phones"],
                                                                     row["shapes"])
        if prosody is not None:
            tables.prosody.clear()
            for row in rs.prosody_rows(prosody):
                item = tables.prosody.add()
                item.name = row["emotion"]
                for f in PROSODY_FIELDS:
                    setattr(item, f, row[f])
            tables.prosody_lead_in = prosody.lead_in
        if gestures is not None:
            values, emotions = rs.gesture_rows(gestures)
            tables.gestures.clear()
            for row in values:
                item = tables.gestures.add()
                item.name, item.value = row["name"], row["value"]
            tables.gesture_emotions.clear()
            for row in emotions:
                item = tables.gesture_emotions.add()
                item.name = row["emotion"]
                for k, a in GESTURE_EMOTION_FIELDS.items():
                    setattr(item, a, row[k])
        tables.initialised = True
        validate(tables)
    finally:
        _applying = False


def add_new_tables(tables) -> None:
    """A scene whose tables predate the voice and gesture tables gets them (the shipped ones)."""
    book = core.default_rules()
    fill(tables, prosody=(book.prosody or core.load_prosody()) if not len(tables.prosody) else None,
         gestures=(book.gestures or core.load_gestures()) if not len(tables.gestures) else None)


def reset(tables) -> None:
    """The shipped tables (rules/*.toml)."""
    rs = core.rulesets
    book = core.default_rules()
    fill(tables, book.coarticulation, rs.viseme_rows(book.visemes), book.expressions,
         book.prosody or core.load_prosody(), book.gestures or core.load_gestures())


def rulebook(scene):
    """The RuleBook the scene's tables describe (valid rows only), or the shipped one."""
    rs = core.rulesets
    book = core.default_rules()
    tables = getattr(scene, "expressive_speech_rules", None)
    if tables is None or not tables.initialised:
        return book
    ps = book.phoneset
    rules = [r for r, row in zip(rule_rows(tables), tables.rules) if row.error != DUPLICATE]  # the marked twin
    return core.RuleBook(ps, rs.visemes_from_rows(viseme_rows(tables), ps, book.visemes),
                    rs.rules_from_rows(rules, ps),
                    rs.expressions_from_rows(emotion_rows(tables), constraint_rows(tables), ps),
                    prosody_rules(tables, book), gesture_rules(tables, book))


def prosody_rules(tables, book):
    """The voice rows, a red one as shipped (a file saved before they existed has none: the shipped table)."""
    if not len(tables.prosody):
        return book.prosody
    shipped = {r["emotion"]: r for r in core.rulesets.prosody_rows(book.prosody or core.load_prosody())}
    rows = [shipped.get(item.name, r) if item.error else r for r, item in zip(prosody_rows(tables), tables.prosody)]
    try:
        return core.rulesets.prosody_from_rows(rows, tables.prosody_lead_in)
    except core.RuleError:
        return book.prosody


def gesture_rules(tables, book):
    """The gesture rows; a red row keeps the shipped value."""
    if not len(tables.gestures):
        return book.gestures
    shipped = {r["name"]: r["value"] for r in core.rulesets.gesture_rows(book.gestures or core.load_gestures())[0]}
    values = [{"name": r.name, "value": shipped.get(r.name, r.value) if r.error else r.value} for r in tables.gestures
              if r.name in shipped]
    try:
        return core.rulesets.gestures_from_rows(values, gesture_emotion_rows(tables))
    except core.RuleError:
        return book.gestures


classes = (SpeechRuleRow, SpeechVisemeRow, SpeechEmotionRow, SpeechConstraintRow, SpeechProsodyRow,
           SpeechGestureValue, SpeechGestureEmotion, SpeechRuleTables)


def register() -> None:
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.Scene.expressive_speech_rules = bpy.props.PointerProperty(type=SpeechRuleTables)


def unregister() -> None:
    del bpy.types.Scene.expressive_speech_rules
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
