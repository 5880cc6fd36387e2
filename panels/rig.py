"""View3D ▸ Sidebar ▸ Speech ▸ Rig: the mapping table of the active face (abstract shape → shape keys)."""

import bpy

from ..props import rig_table

MOUTH = ("aah", "bmp", "bigaah", "chjsh", "dst", "ee", "eh", "fv", "i", "k", "n", "oh", "oohq", "r", "th", "w")
EXPRESSIONS = ("Anger", "Disgust", "Fear", "Sad", "SmileClosed", "SmileOpen", "Surprise")


class SPEECH_PT_rig(bpy.types.Panel):
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Speech"
    bl_label = "Rig"
    bl_parent_id = "SPEECH_PT_speak"
    bl_options = {"DEFAULT_CLOSED"}

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return obj is not None and obj.type == "MESH" and bool(getattr(obj.data, "shape_keys", None))

    def draw(self, context):
        layout = self.layout
        obj = context.active_object
        table = rig_table.table_of(obj)
        keys = obj.data.shape_keys
        if table is None:
            return
        if not table.entries:
            layout.label(text="Speak uses the rig preset above", icon="INFO")
            layout.operator("speech.rig_table_setup", icon="PRESET")
            layout.operator("speech.rig_preset_load", icon="FILEBROWSER")
            return
        row = layout.row(align=True)
        row.prop(table, "enabled", text="Use Table")
        row.label(text=f"from {table.source or 'custom'}")
        row = layout.row(align=True)
        row.operator("speech.rig_table_setup", text="Reset", icon="FILE_REFRESH")
        row.operator("speech.rig_preset_load", text="Load", icon="FILEBROWSER")
        row.operator("speech.rig_preset_save", text="Save", icon="FILE_TICK")
        row.operator("speech.rig_table_remove", text="", icon="X")
        st = rig_table.status(obj)
        icon = "CHECKMARK" if not st["missing_keys"] and not st["unmapped"] else "ERROR"
        layout.label(text=f"{st['found']} of {st['total']} weights on shape keys of '{obj.name}'", icon=icon)
        if st["missing_keys"]:
            box = layout.box()
            box.alert = True
            box.label(text="Missing: " + ", ".join(st["missing_keys"][:6])
                      + (" …" if len(st["missing_keys"]) > 6 else ""))
        layout.prop(table, "show_all")
        rows: dict[str, list[int]] = {}
        for i, e in enumerate(table.entries):
            rows.setdefault(e.shape, []).append(i)
        shapes = MOUTH + EXPRESSIONS
        if table.show_all:
            shapes += tuple(f"{e}.{h}" for h in ("upper", "lower") for e in EXPRESSIONS)
        have = {kb.name for kb in keys.key_blocks}
        col = layout.column(align=True)
        for shape in shapes:
            box = col.box()
            head = box.row(align=True)
            head.label(text=shape)
            op = head.operator("speech.rig_entry", text="", icon="ADD", emboss=False)
            op.action, op.shape = "ADD", shape
            if not rows.get(shape):
                r = box.row()
                r.alert = True
                r.label(text="no shape key", icon="ERROR")
                continue
            for i in rows[shape]:
                e = table.entries[i]
                r = box.row(align=True)
                r.alert = not e.key or e.key not in have
                r.prop_search(e, "key", keys, "key_blocks", text="")
                r.prop(e, "weight", text="")
                op = r.operator("speech.rig_entry", text="", icon="REMOVE")
                op.action, op.index = "REMOVE", i
        box = layout.box()
        box.label(text="Blinks")
        for side in ("left", "right"):
            r = box.row()
            value = getattr(table, f"blink_{side}")
            r.alert = bool(value) and value not in have
            r.prop_search(table, f"blink_{side}", keys, "key_blocks", text=side.title())


classes = (SPEECH_PT_rig,)
