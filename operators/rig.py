"""Operators of the rig mapping table (Sidebar ▸ Speech ▸ Rig): set it up from a preset, edit rows,
save it as a user rig preset and load one. Every change re-animates the spoken lines when Live is on."""

import os

import bpy

from .. import core
from ..props import rig_table


def _face(context):
    obj = context.active_object
    if obj is None or obj.type != "MESH" or not rig_table.shape_key_names(obj):
        return None
    return obj


def _live(context) -> int:
    from . import live

    tables = getattr(context.scene, "expressive_speech_rules", None)
    return live.reapply(context, "rig") if tables is None or tables.live else 0


_preset_cache: list = []


def _preset_items(self, context):
    _preset_cache.clear()
    _preset_cache.append(("AUTO", "Auto", "The preset that fits most of the face's shape keys (tolerant names)"))
    _preset_cache.extend((n, n.replace("_", " ").title(), f"presets/rigs/{n}.toml") for n in core.available_rigs())
    return _preset_cache


_file_cache: list = []


def _file_items(self, context):
    _file_cache.clear()
    _file_cache.extend((path, label, path) for label, path in rig_table.preset_paths())
    return _file_cache or [("", "None", "")]


class _FaceOp:
    @classmethod
    def poll(cls, context):
        if _face(context) is None:
            cls.poll_message_set("select a mesh with shape keys")
            return False
        return True


class SPEECH_OT_rig_table_setup(_FaceOp, bpy.types.Operator):
    """Fill the face's mapping table from a rig preset (Auto: the best match, with tolerant names) and use it"""

    bl_idname = "speech.rig_table_setup"
    bl_label = "Set Up Mapping Table"
    bl_options = {"REGISTER", "UNDO"}

    preset: bpy.props.EnumProperty(name="Preset", items=_preset_items, options={"SKIP_SAVE"})

    def invoke(self, context, event):
        if not self.properties.is_property_set("preset"):
            choice = context.scene.expressive_speech.rig
            self.preset = choice if choice in core.available_rigs() else "AUTO"
        return self.execute(context)

    def execute(self, context):
        obj = _face(context)
        try:
            rig = rig_table.init_from_preset(obj, self.preset)
        except core.SpeechError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        st = rig_table.status(obj)
        n = _live(context)
        self.report({"WARNING"} if st["missing_keys"] else {"INFO"},
                    f"Mapping table of '{obj.name}' from '{rig.id}': {st['found']} of {st['total']} weights on "
                    f"shape keys of the mesh" + (f"; missing: {', '.join(st['missing_keys'][:8])}"
                                                  if st["missing_keys"] else "")
                    + (f"; re-animated {n} lines" if n else ""))
        return {"FINISHED"}


class SPEECH_OT_rig_table_remove(_FaceOp, bpy.types.Operator):
    """Delete the face's mapping table: Speak uses the rig preset again"""

    bl_idname = "speech.rig_table_remove"
    bl_label = "Remove Mapping Table"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        table = rig_table.table_of(_face(context))
        rig_table._applying = True
        try:
            table.entries.clear()
            table.enabled = False
            table.blink_left = table.blink_right = table.source = table.description = ""
        finally:
            rig_table._applying = False
        _live(context)
        return {"FINISHED"}


class SPEECH_OT_rig_entry(_FaceOp, bpy.types.Operator):
    """Add a shape key to an abstract shape, or remove one of its rows"""

    bl_idname = "speech.rig_entry"
    bl_label = "Mapping Row"
    bl_options = {"REGISTER", "UNDO"}

    action: bpy.props.EnumProperty(items=[("ADD", "Add", ""), ("REMOVE", "Remove", "")])
    shape: bpy.props.StringProperty(name="Shape")
    index: bpy.props.IntProperty(name="Row", default=-1)

    def execute(self, context):
        table = rig_table.table_of(_face(context))
        if self.action == "ADD":
            if self.shape not in core.ABSTRACT_CHANNELS:
                self.report({"ERROR"}, f"unknown abstract shape {self.shape!r}")
                return {"CANCELLED"}
            prior = [i for i, e in enumerate(table.entries) if e.shape == self.shape]
            rig_table._applying = True
            try:
                entry = table.entries.add()
                entry.shape, entry.key, entry.weight = self.shape, "", 1.0
                table.enabled = True
                if prior:  # keep the rows of one shape together
                    table.entries.move(len(table.entries) - 1, prior[-1] + 1)
            finally:
                rig_table._applying = False
        else:
            if not 0 <= self.index < len(table.entries):
                return {"CANCELLED"}
            table.entries.remove(self.index)
            _live(context)
        return {"FINISHED"}


class SPEECH_OT_rig_preset_save(_FaceOp, bpy.types.Operator):
    """Save the mapping table as a user rig preset (the schema of presets/rigs/*.toml)"""

    bl_idname = "speech.rig_preset_save"
    bl_label = "Save Rig Preset"

    name: bpy.props.StringProperty(name="Name", default="my rig")

    def invoke(self, context, event):
        return context.window_manager.invoke_props_dialog(self)

    def execute(self, context):
        obj = _face(context)
        try:
            path = rig_table.save_preset(rig_table.table_of(obj), self.name)
        except (ValueError, OSError, core.SpeechError) as exc:
            self.report({"ERROR"}, f"cannot save the rig preset: {exc}")
            return {"CANCELLED"}
        self.report({"INFO"}, f"Saved rig preset {path}")
        return {"FINISHED"}


class SPEECH_OT_rig_preset_load(_FaceOp, bpy.types.Operator):
    """Fill the mapping table from a rig preset file (shipped or yours); a broken file changes nothing"""

    bl_idname = "speech.rig_preset_load"
    bl_label = "Load Rig Preset"
    bl_options = {"REGISTER", "UNDO"}
    bl_property = "preset"

    preset: bpy.props.EnumProperty(name="Preset", items=_file_items)
    filepath: bpy.props.StringProperty(name="File", subtype="FILE_PATH", options={"SKIP_SAVE"})

    def invoke(self, context, event):
        context.window_manager.invoke_search_popup(self)
        return {"RUNNING_MODAL"}

    def execute(self, context):
        obj = _face(context)
        path = self.filepath or self.preset
        if not path or not os.path.exists(path):
            self.report({"ERROR"}, f"no rig preset file {path!r}")
            return {"CANCELLED"}
        try:
            rig = rig_table.load_preset(obj, path)
        except core.SpeechError as exc:
            self.report({"ERROR"}, f"{exc} — the table was left as it was")
            return {"CANCELLED"}
        n = _live(context)
        st = rig_table.status(obj)
        self.report({"INFO"}, f"Loaded rig preset '{rig.name}' into '{obj.name}': {st['found']} of {st['total']} "
                              "weights on the mesh" + (f"; re-animated {n} lines" if n else ""))
        return {"FINISHED"}


classes = (SPEECH_OT_rig_table_setup, SPEECH_OT_rig_table_remove, SPEECH_OT_rig_entry, SPEECH_OT_rig_preset_save,
           SPEECH_OT_rig_preset_load)
