"""View3D ▸ Sidebar ▸ Speech ▸ Rules: the coarticulation, viseme, expression, voice and gesture tables, live."""

import bpy

from .speak import _SpeechPanel


def _row_ops(layout, table):
    col = layout.column(align=True)
    for action, icon in (("ADD", "ADD"), ("REMOVE", "REMOVE"), ("DUPLICATE", "DUPLICATE")):
        op = col.operator("speech.rule_row", text="", icon=icon)
        op.table, op.action = table, action
    col.separator()
    for action, icon in (("UP", "TRIA_UP"), ("DOWN", "TRIA_DOWN")):
        op = col.operator("speech.rule_row", text="", icon=icon)
        op.table, op.action = table, action


def _selected_fields(layout, tables, table: str, names):
    """The table's selected row, its ``names`` drawn below the list; None when no row is selected."""
    rows, index = getattr(tables, table), getattr(tables, f"{table}_index")
    if not 0 <= index < len(rows):
        return None
    item = rows[index]
    col = layout.column()
    col.use_property_split = True
    for name in names:
        col.prop(item, name)
    return item


def _problem(layout, row):
    if row.error:
        box = layout.box()
        box.alert = True
        box.label(text=row.error, icon="ERROR")


class SPEECH_UL_rules(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0, flt_flag=0):
        row = layout.row(align=True)
        row.alert = bool(item.error)
        row.prop(item, "enabled", text="")
        row.prop(item, "name", text="", emboss=False, icon="ERROR" if item.error else "NONE")
        row.label(text="◀" if item.direction == "backward" else "▶")
        row.prop(item, "strength", text="", emboss=False)


class _NamedTextList:
    """A row: the item's name, then one editable text field (``field``)."""

    field = ""
    factor = 0.25

    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0, flt_flag=0):
        row = layout.row(align=True)
        row.alert = bool(item.error)
        split = row.split(factor=self.factor)
        split.label(text=item.name)
        split.prop(item, self.field, text="", emboss=False)


class SPEECH_UL_visemes(_NamedTextList, bpy.types.UIList):
    field, factor = "recipe", 0.2


class SPEECH_UL_emotions(_NamedTextList, bpy.types.UIList):
    field, factor = "shapes", 0.3


class SPEECH_UL_prosody(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0, flt_flag=0):
        row = layout.row(align=True)
        row.alert = bool(item.error)
        split = row.split(factor=0.28)
        split.label(text=item.name)
        nums = split.row(align=True)
        for name in ("pitch", "range", "rate", "volume"):
            nums.prop(item, name, text="", emboss=False)


class SPEECH_UL_gestures(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0, flt_flag=0):
        row = layout.row(align=True)
        row.alert = bool(item.error)
        split = row.split(factor=0.6)
        split.label(text=item.name.replace(".", " · ").replace("_", " "), icon="ERROR" if item.error else "NONE")
        split.prop(item, "value", text="", emboss=False)


class SPEECH_UL_gesture_emotions(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0, flt_flag=0):
        split = layout.split(factor=0.28)
        split.label(text=item.name)
        nums = split.row(align=True)
        for name in ("lift", "lower", "speed", "motion", "blink_rate"):
            nums.prop(item, name, text="", emboss=False)


class SPEECH_UL_constraints(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0, flt_flag=0):
        row = layout.row(align=True)
        row.alert = bool(item.error)
        row.prop(item, "name", text="", emboss=False)
        row.label(text=item.emotion)


class SPEECH_PT_rules(_SpeechPanel, bpy.types.Panel):
    bl_label = "Rules"
    bl_parent_id = "SPEECH_PT_speak"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        tables = context.scene.expressive_speech_rules
        props = context.scene.expressive_speech
        row = layout.row(align=True)
        row.prop(props, "use_coarticulation", text="Coarticulation", toggle=True)
        row.operator("speech.compare_ab", icon="SPLIT_VERTICAL")
        row = layout.row(align=True)
        row.operator("speech.ruleset_preset", text="Presets", icon="PRESET")
        row.operator("speech.ruleset_load", text="", icon="FILE_FOLDER")
        row.operator("speech.ruleset_save", text="", icon="FILE_TICK")
        row.operator("speech.ruleset_save_preset", text="", icon="ADD")
        if not tables.initialised:
            layout.label(text="Using the shipped rules (rules/*.toml)", icon="INFO")
            layout.operator("speech.rules_edit", icon="GREASEPENCIL")
            return
        row = layout.row(align=True)
        row.prop(tables, "live")
        row.operator("speech.rules_apply", text="Apply", icon="FILE_REFRESH")
        op = row.operator("speech.rules_edit", text="Reset", icon="LOOP_BACK")
        op.reset = True


class _RuleTablePanel(_SpeechPanel):
    """A table under Rules: shown once the scene has its own copy of the tables."""

    bl_parent_id = "SPEECH_PT_rules"

    @classmethod
    def poll(cls, context):
        return context.scene.expressive_speech_rules.initialised


class SPEECH_PT_rules_coarticulation(_RuleTablePanel, bpy.types.Panel):
    bl_label = "Coarticulation"

    def draw(self, context):
        layout = self.layout
        tables = context.scene.expressive_speech_rules
        row = layout.row()
        row.template_list("SPEECH_UL_rules", "", tables, "rules", tables, "rules_index", rows=5)
        _row_ops(row, "rules")
        item = _selected_fields(layout, tables, "rules",
                                ("direction", "sources", "targets", "strength", "reach", "decay"))
        if item is not None:
            _problem(layout, item)


class SPEECH_PT_rules_visemes(_RuleTablePanel, bpy.types.Panel):
    bl_label = "Visemes"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        tables = context.scene.expressive_speech_rules
        layout.template_list("SPEECH_UL_visemes", "", tables, "visemes", tables, "visemes_index", rows=6)
        if 0 <= tables.visemes_index < len(tables.visemes):
            item = tables.visemes[tables.visemes_index]
            layout.prop(item, "recipe", text=item.name)
            _problem(layout, item)


class SPEECH_PT_rules_expressions(_RuleTablePanel, bpy.types.Panel):
    bl_label = "Expressions"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        tables = context.scene.expressive_speech_rules
        layout.label(text="Emotion → expression shapes")
        layout.template_list("SPEECH_UL_emotions", "", tables, "emotions", tables, "emotions_index", rows=4)
        if 0 <= tables.emotions_index < len(tables.emotions):
            item = tables.emotions[tables.emotions_index]
            layout.prop(item, "shapes", text=item.name)
            _problem(layout, item)
        layout.label(text="Constraints (phones × emotion → shapes)")
        row = layout.row()
        row.template_list("SPEECH_UL_constraints", "", tables, "constraints", tables, "constraints_index", rows=4)
        _row_ops(row, "constraints")
        item = _selected_fields(layout, tables, "constraints", ("emotion", "phones", "shapes"))
        if item is not None:
            _problem(layout, item)
        layout.operator("speech.make_half_shapes", icon="MOD_MASK")


class _NewTablePanel(_SpeechPanel):
    """The voice and gesture tables (a scene whose tables predate them offers to add them)."""

    bl_parent_id = "SPEECH_PT_rules"
    bl_options = {"DEFAULT_CLOSED"}
    table = ""

    @classmethod
    def poll(cls, context):
        return context.scene.expressive_speech_rules.initialised

    def draw(self, context):
        tables = context.scene.expressive_speech_rules
        if not len(getattr(tables, self.table)):
            self.layout.operator("speech.rules_edit", text="Add This Table", icon="ADD")
            return
        self.draw_table(context, self.layout, tables)


class SPEECH_PT_rules_prosody(_NewTablePanel, bpy.types.Panel):
    bl_label = "Voice per Emotion"
    table = "prosody"

    def draw_table(self, context, layout, tables):
        layout.prop(context.scene.expressive_speech, "use_prosody")
        layout.label(text="Applies on the next Speak (stored lines keep their voice)", icon="INFO")
        split = layout.split(factor=0.28)
        split.label(text="%")
        heads = split.row(align=True)
        for name in ("Pitch", "Range", "Rate", "Volume"):
            heads.label(text=name)
        layout.template_list("SPEECH_UL_prosody", "", tables, "prosody", tables, "prosody_index", rows=4)
        item = _selected_fields(layout, tables, "prosody", ("pitch", "range", "rate", "volume", "rise"))
        if item is not None:
            _problem(layout, item)
        layout.use_property_split = True
        layout.prop(tables, "prosody_lead_in")


class SPEECH_PT_rules_gestures(_NewTablePanel, bpy.types.Panel):
    bl_label = "Brows, Head and Eyes"
    table = "gestures"

    def draw_table(self, context, layout, tables):
        props = context.scene.expressive_speech
        row = layout.row(align=True)
        row.prop(props, "use_gestures", toggle=True)
        row.prop(props, "use_blinks", toggle=True)
        layout.prop(props, "gesture_strength")
        layout.label(text="rules/gestures.toml (head in degrees, times in s)")
        layout.template_list("SPEECH_UL_gestures", "", tables, "gestures", tables, "gestures_index", rows=6)
        if 0 <= tables.gestures_index < len(tables.gestures):
            _problem(layout, tables.gestures[tables.gestures_index])
        layout.label(text="Per emotion: raise, lower, speed, motion, blinks")
        layout.template_list("SPEECH_UL_gesture_emotions", "", tables, "gesture_emotions", tables,
                             "gesture_emotions_index", rows=4)
        _selected_fields(layout, tables, "gesture_emotions", ("lift", "lower", "speed", "motion", "blink_rate"))


classes = (SPEECH_UL_rules, SPEECH_UL_visemes, SPEECH_UL_emotions, SPEECH_UL_constraints, SPEECH_UL_prosody,
           SPEECH_UL_gestures, SPEECH_UL_gesture_emotions, SPEECH_PT_rules, SPEECH_PT_rules_coarticulation,
           SPEECH_PT_rules_visemes, SPEECH_PT_rules_expressions, SPEECH_PT_rules_prosody, SPEECH_PT_rules_gestures)
