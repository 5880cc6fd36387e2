"""Operators of the Rules sidebar: edit/reset the tables, add/remove/duplicate/move rows,
rule-set presets and files (load/save), re-apply, and the A/B compare face."""

import os

import bpy
from bpy_extras.io_utils import ExportHelper, ImportHelper

from .. import core
from ..props import rule_tables

TABLES = [("rules", "Coarticulation", ""), ("visemes", "Visemes", ""), ("emotions", "Emotions", ""),
          ("constraints", "Constraints", "")]


def _shipped():
    """The shipped rule-set presets (presets/rules/)."""
    return core.PRESETS_DIR / "rules"


def user_presets_dir() -> str:
    """User rule-set presets: the extension's user folder (or, as a legacy add-on, a presets folder)."""
    try:
        base = bpy.utils.extension_path_user(__package__.rsplit(".", 1)[0], path="rule_presets", create=True)
    except (ValueError, RuntimeError, TypeError):
        base = os.path.join(bpy.utils.user_resource("SCRIPTS", path="presets", create=True), "expressive_speech")
    os.makedirs(base, exist_ok=True)
    return base


def preset_items(self, context):
    items = [(f"shipped:{p.stem}", p.stem.replace("_", " ").title(), f"shipped preset {p.name}")
             for p in sorted(_shipped().glob("*.toml"))]
    try:
        user = sorted(f for f in os.listdir(user_presets_dir()) if f.endswith(".toml"))
    except OSError:
        user = []
    items += [(f"user:{f[:-5]}", f"{f[:-5]} (user)", os.path.join(user_presets_dir(), f)) for f in user]
    return items or [("", "None", "")]


def _tables(context):
    return context.scene.expressive_speech_rules


def load_into_tables(tables, path: str) -> list[str]:
    """Validate a rule-set file completely, then replace the tables it has sections for."""
    book = core.default_rules()
    loaded = core.rulesets.load_ruleset(path, book.phoneset)  # raises RuleError; tables untouched then
    if not tables.initialised:
        rule_tables.reset(tables)
    visemes = None
    if "visemes_partial" in loaded:
        current = {r["phone"]: r["recipe"] for r in rule_tables.viseme_rows(tables)}
        for phone, value in loaded["visemes_partial"].items():
            current[book.phoneset.canonical(phone)] = core.rulesets.value_text(value)
        visemes = [{"phone": p, "recipe": r} for p, r in current.items()]
    rule_tables.fill(tables, loaded.get("coarticulation"), visemes, loaded.get("expressions"),
                     loaded.get("prosody"), loaded.get("gestures"))
    return [k for k in ("coarticulation", "visemes_partial", "expressions", "prosody", "gestures") if k in loaded]


def save_tables(tables, path: str) -> list[str]:
    """Write the valid rows as a rule-set file; returns the rows left out because they are red."""
    rule_tables.validate(tables)

    def valid(rows, items):
        return [r for r, item in zip(rows, items) if not item.error]

    skipped = [f"{label} {item.name!r}" for label, items in (("rule", tables.rules), ("viseme", tables.visemes),
                                                            ("emotion", tables.emotions),
                                                            ("constraint", tables.constraints),
                                                            ("voice", tables.prosody), ("gesture", tables.gestures))
               for item in items if item.error]
    shipped = core.default_rules()
    # a red voice or gesture row is saved as shipped (those files need every emotion and setting to round-trip)
    prosody = (rule_tables.prosody_rules(tables, shipped) or core.load_prosody()) if len(tables.prosody) else None
    gestures = (rule_tables.gesture_rules(tables, shipped) or core.load_gestures()) if len(tables.gestures) else None
    text = core.rulesets.dump_ruleset(valid(rule_tables.rule_rows(tables), tables.rules),
                           valid(rule_tables.viseme_rows(tables), tables.visemes),
                           valid(rule_tables.emotion_rows(tables), tables.emotions),
                           valid(rule_tables.constraint_rows(tables), tables.constraints),
                           title=f"Expressive Speech rule set: {os.path.basename(path)}",
                           prosody=(core.rulesets.prosody_rows(prosody), prosody.lead_in) if prosody else None,
                           gestures=core.rulesets.gesture_rows(gestures) if gestures else None)
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text)
    return skipped


class SPEECH_OT_rules_edit(bpy.types.Operator):
    """Copy the shipped rule tables (rules/*.toml) into this scene to edit them (Reset: back to the shipped ones)"""

    bl_idname = "speech.rules_edit"
    bl_label = "Edit Rules"
    bl_options = {"REGISTER", "UNDO"}

    reset: bpy.props.BoolProperty(name="Reset", default=False)

    def execute(self, context):
        from . import live

        tables = _tables(context)
        if tables.initialised and not self.reset:
            rule_tables.add_new_tables(tables)  # tables from before the voice and gesture rows
            return {"FINISHED"}
        rule_tables.reset(tables)
        n = live.reapply(context, "reset") if tables.live else 0
        self.report({"INFO"}, f"Rule tables {'reset to' if self.reset else 'copied from'} rules/*.toml"
                              + (f"; re-animated {n} lines" if n else ""))
        return {"FINISHED"}


class SPEECH_OT_rule_row(bpy.types.Operator):
    """Add, remove, duplicate or move a row of a rule table (coarticulation rules apply in table order)"""

    bl_idname = "speech.rule_row"
    bl_label = "Rule Row"
    bl_options = {"REGISTER", "UNDO"}

    table: bpy.props.EnumProperty(items=TABLES)
    action: bpy.props.EnumProperty(items=[("ADD", "Add", ""), ("REMOVE", "Remove", ""),
                                          ("DUPLICATE", "Duplicate", ""), ("UP", "Move Up", ""),
                                          ("DOWN", "Move Down", "")])

    def execute(self, context):
        from . import live

        tables = _tables(context)
        if not tables.initialised:
            rule_tables.reset(tables)
        rows = getattr(tables, self.table)
        index_name = f"{self.table}_index"
        index = getattr(tables, index_name)
        rule_tables._applying = True
        try:
            if self.action == "ADD":
                item = rows.add()
                if self.table == "rules":
                    item.name, item.direction, item.sources, item.targets = f"Rule {len(rows)}", "backward", "", ""
                elif self.table == "constraints":
                    item.name = f"Constraint {len(rows)}"
                index = len(rows) - 1
            elif not (0 <= index < len(rows)):
                self.report({"WARNING"}, "No row selected")
                return {"CANCELLED"}
            elif self.action == "REMOVE":
                rows.remove(index)
                index = min(index, len(rows) - 1)
            elif self.action == "DUPLICATE":
                src = rows[index]
                item = rows.add()
                for prop in src.bl_rna.properties:
                    if not prop.is_readonly and prop.identifier != "rna_type":
                        setattr(item, prop.identifier, getattr(src, prop.identifier))
                if hasattr(item, "name") and self.table in ("rules", "constraints"):
                    item.name = src.name + " copy"
                rows.move(len(rows) - 1, index + 1)
                index += 1
            elif self.action in ("UP", "DOWN"):
                target = index - 1 if self.action == "UP" else index + 1
                if 0 <= target < len(rows):
                    rows.move(index, target)
                    index = target
        finally:
            rule_tables._applying = False
        setattr(tables, index_name, max(index, 0))
        rule_tables.validate(tables)
        if tables.live:
            live.reapply(context, "rows")
        return {"FINISHED"}


class SPEECH_OT_rules_apply(bpy.types.Operator):
    """Re-animate every spoken line in the scene with the current tables and controls (no new TTS)"""

    bl_idname = "speech.rules_apply"
    bl_label = "Re-apply Rules"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        from . import live

        n = live.reapply(context, "apply")
        ms = live.last_timing.get("seconds", 0.0) * 1000
        self.report({"INFO"}, f"Re-animated {n} spoken line{'s' * (n != 1)} in {ms:.0f} ms")
        return {"FINISHED"}


class SPEECH_OT_ruleset_preset(bpy.types.Operator):
    """Load a rule-set preset (shipped: paper, none, strong; or one of yours)"""

    bl_idname = "speech.ruleset_preset"
    bl_label = "Load Rule Preset"
    bl_options = {"REGISTER", "UNDO"}
    bl_property = "preset"

    preset: bpy.props.EnumProperty(name="Preset", items=preset_items)

    def invoke(self, context, event):
        context.window_manager.invoke_search_popup(self)
        return {"RUNNING_MODAL"}

    def execute(self, context):
        kind, _, name = self.preset.partition(":")
        folder = str(_shipped()) if kind == "shipped" else user_presets_dir()
        path = os.path.join(folder, f"{name}.toml")
        return _load(self, context, path)


def _load(op, context, path: str):
    from . import live

    tables = _tables(context)
    try:
        sections = load_into_tables(tables, path)
    except (core.RuleError, core.SpeechError) as exc:
        op.report({"ERROR"}, f"{exc} — the tables were left as they were")
        return {"CANCELLED"}
    n = live.reapply(context, "preset") if tables.live else 0
    op.report({"INFO"}, f"Loaded {os.path.basename(path)} ({', '.join(sections) or 'empty'})"
                        + (f"; re-animated {n} lines" if n else ""))
    return {"FINISHED"}


def _save(op, tables, path: str, what: str):
    try:
        skipped = save_tables(tables, path)
    except OSError as exc:
        op.report({"ERROR"}, f"cannot write {path}: {exc.strerror or exc}")
        return {"CANCELLED"}
    if skipped:
        op.report({"WARNING"}, f"Left out {len(skipped)} red rows: {', '.join(skipped[:5])}")
    op.report({"INFO"}, f"Saved {what}")
    return {"FINISHED"}


class SPEECH_OT_ruleset_load(bpy.types.Operator, ImportHelper):
    """Load a rule-set TOML file (the schema of rules/*.toml); a broken file changes nothing"""

    bl_idname = "speech.ruleset_load"
    bl_label = "Load Rule Set"
    bl_options = {"REGISTER", "UNDO"}
    filename_ext = ".toml"
    filter_glob: bpy.props.StringProperty(default="*.toml", options={"HIDDEN"})

    def execute(self, context):
        return _load(self, context, self.filepath)


class SPEECH_OT_ruleset_save(bpy.types.Operator, ExportHelper):
    """Save the rule tables as a TOML rule set (the schema of rules/*.toml)"""

    bl_idname = "speech.ruleset_save"
    bl_label = "Save Rule Set"
    filename_ext = ".toml"
    filter_glob: bpy.props.StringProperty(default="*.toml", options={"HIDDEN"})

    def execute(self, context):
        tables = _tables(context)
        if not tables.initialised:
            rule_tables.reset(tables)
        return _save(self, tables, self.filepath, f"rule set {self.filepath}")
        return {"FINISHED"}


class SPEECH_OT_ruleset_save_preset(bpy.types.Operator):
    """Save the rule tables as a user preset"""

    bl_idname = "speech.ruleset_save_preset"
    bl_label = "Save as Preset"

    name: bpy.props.StringProperty(name="Name", default="my rules")

    def execute(self, context):
        tables = _tables(context)
        if not tables.initialised:
            rule_tables.reset(tables)
        safe = "".join(c if c.isalnum() or c in " -_" else "_" for c in self.name).strip() or "preset"
        path = os.path.join(user_presets_dir(), f"{safe}.toml")
        return _save(self, tables, path, f"preset '{safe}' ({path})")
        return {"FINISHED"}


class SPEECH_OT_compare_ab(bpy.types.Operator):
    """A/B: a copy of the face beside it speaking the same lines without coarticulation (paper Figure 3)"""

    bl_idname = "speech.compare_ab"
    bl_label = "A/B Compare"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        from . import speaking

        obj = context.active_object
        if obj is None or obj.type != "MESH" or not speaking.our_actions(obj):
            cls.poll_message_set("Speak a line on the active face first")
            return False
        return True

    def execute(self, context):
        obj = context.active_object
        copy = make_ab_copy(context, obj)
        self.report({"INFO"}, f"'{copy.name}' speaks the same lines without coarticulation")
        return {"FINISHED"}


def make_ab_copy(context, obj: bpy.types.Object) -> bpy.types.Object:
    """Duplicate ``obj`` to its side (or refresh the existing copy) and re-animate its lines with rules off."""
    from . import live, manage, speaking
    from .lines import PROP_UTTERANCE, stored_settings

    name = speaking.fit(f"{obj.name} (no coarticulation)")
    old = bpy.data.objects.get(name)
    if old is not None and old.get(live.AB_PROP):
        manage.clear_lines(context.scene, old, linked=False)  # its own lines, not the original's
        bpy.data.objects.remove(old)
    copy = obj.copy()
    copy.data = obj.data.copy()
    copy.name = name
    copy[live.AB_PROP] = "no-coarticulation"
    for collection in obj.users_collection:
        collection.objects.link(copy)
    width = max(obj.dimensions.x, 0.1)
    copy.location.x = obj.location.x + 1.3 * width
    # the copied Key plays the original's actions: claim gives the twin private copies of its lines (their
    # sound strips, markers and WAVs stay the original's), then they are re-animated with the twin's rules
    speaking.claim(copy)
    for action in speaking.our_actions(copy):
        if PROP_UTTERANCE not in action:
            continue
        try:
            live.reanimate_action(copy, action, rule_tables.rulebook(context.scene),
                                  live.current_settings(context.scene, stored_settings(action), copy))
        except core.SpeechError as exc:
            print(f"Expressive Speech: {exc}")
    return copy


classes = (SPEECH_OT_rules_edit, SPEECH_OT_rule_row, SPEECH_OT_rules_apply, SPEECH_OT_ruleset_preset,
           SPEECH_OT_ruleset_load, SPEECH_OT_ruleset_save, SPEECH_OT_ruleset_save_preset, SPEECH_OT_compare_ab)
