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


def fill(tables, coarticulation=None, visemes=None, expressions=None) -> None:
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
        tables.initialised = True
        validate(tables)
    finally:
        _applying = False


def reset(tables) -> None:
    """The shipped tables (rules/*.toml)."""
    rs = core.rulesets
    book = core.default_rules()
    fill(tables, book.coarticulation, rs.viseme_rows(book.visemes), book.expressions)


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
                    rs.expressions_from_rows(emotion_rows(tables), constraint_rows(tables), ps))


classes = (SpeechRuleRow, SpeechVisemeRow, SpeechEmotionRow, SpeechConstraintRow, SpeechRuleTables)


def register() -> None:
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.Scene.expressive_speech_rules = bpy.props.PointerProperty(type=SpeechRuleTables)


def unregister() -> None:
    del bpy.types.Scene.expressive_speech_rules
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
