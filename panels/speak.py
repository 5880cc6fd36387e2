"""View3D ▸ Sidebar ▸ Speech: the line, the voice, the animator controls and the last line's words."""

import bpy

from ..props import hooks, scene_settings
from .sources import draw_confidence_header, draw_source


class _SpeechPanel:
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Speech"


class SPEECH_PT_speak(_SpeechPanel, bpy.types.Panel):
    bl_label = "Expressive Speech"

    def draw(self, context):
        layout = self.layout
        props = context.scene.expressive_speech
        obj = context.active_object
        layout.prop(props, "use_text_block")
        if props.use_text_block:
            layout.template_ID(props, "text_block", new="text.new", open="text.open")
        else:
            layout.prop(props, "text", text="")
        draw_source(layout, props)
        row = layout.row(align=True)
        row.active = not (props.source == "RECORDING" and props.audio_strip)  # a strip source sets the start
        row.prop(props, "use_current_frame", text="Current Frame")
        sub = row.row(align=True)
        sub.enabled = not props.use_current_frame
        sub.prop(props, "start_frame", text="")
        layout.prop(props, "rig")
        table = getattr(obj, "expressive_speech_rig", None)
        if table is not None and table.enabled and obj.type == "MESH":  # Speech ▸ Rig: the face's own table
            from ..props import rig_table

            st = rig_table.status(obj)
            layout.label(text=f"Mapping table: {st['found']} of {st['total']} weights on shape keys",
                         icon="ERROR" if st["missing_keys"] else "CHECKMARK")
        elif obj is not None and obj.type == "MESH":
            mapped, wanted, missing = scene_settings.rig_match(obj, props.rig)
            icon = "CHECKMARK" if not missing else ("ERROR" if mapped else "CANCEL")
            layout.label(text=f"{mapped} of {wanted} shape keys mapped", icon=icon)
            if missing and getattr(obj.data, "shape_keys", None):
                from ..props import rig_table

                preset, loose = rig_table.loose_match(obj)
                if loose > mapped:  # tolerant names (Phoneme_aah …) would map more: offer the table
                    layout.operator("speech.rig_table_setup", icon="PRESET",
                                    text=f"Map {loose} keys like {preset} (table)").preset = preset
        col = layout.column()
        col.scale_y = 1.4
        col.operator("speech.speak", icon="PLAY_SOUND")
        row = layout.row(align=True)
        row.operator("speech.clear", icon="TRASH")
        row.operator("speech.bake", icon="ACTION")
        edited = hooks.edited_lines(context.scene)
        if edited:  # live re-animation leaves lines the animator edited by hand alone
            box = layout.box()
            box.label(text=f"{len(edited)} line{'s' * (len(edited) != 1)} edited by hand (not re-animated):",
                      icon="GREASEPENCIL")
            for face, action in edited[:8]:
                row = box.row()
                row.label(text=f"{face}: {action}")
                row.operator("speech.reanimate_edited", text="", icon="FILE_REFRESH").line = action
            box.operator("speech.reanimate_edited", text="Re-animate All Edited", icon="FILE_REFRESH")
        if obj is None or obj.type != "MESH" or not getattr(obj.data, "shape_keys", None):
            box = layout.box()
            box.label(text="Select a mesh with shape keys", icon="INFO")
            box.operator("speech.add_demo_head", icon="USER")


class SPEECH_PT_voice(_SpeechPanel, bpy.types.Panel):
    bl_label = "Voice"
    bl_parent_id = "SPEECH_PT_speak"

    def draw(self, context):
        layout = self.layout
        props = context.scene.expressive_speech
        layout.use_property_split = True
        layout.active = props.source in ("ESPEAK", "SYSTEM")  # a recording or timing file has its own voice
        layout.prop(props, "voice")
        layout.prop(props, "rate")
        layout.prop(props, "pitch")
        layout.prop(props, "use_prosody")


class SPEECH_PT_animation(_SpeechPanel, bpy.types.Panel):
    bl_label = "Animation"
    bl_parent_id = "SPEECH_PT_speak"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        props = context.scene.expressive_speech
        layout.use_property_split = True
        for name in ("strength", "expression_strength", "min_hold", "anticipation", "emotion_ramp",
                     "use_coarticulation", "use_blinks", "use_gestures", "gesture_strength", "add_markers"):
            layout.prop(props, name)
        obj = context.active_object
        rig = obj.find_armature() if obj is not None and obj.type == "MESH" else None
        rig = rig or (obj.parent if obj is not None and obj.parent is not None and obj.parent.type == "ARMATURE"
                      else None)
        if rig is not None:  # the character's head and eye bones (empty fields: found by name)
            layout.prop_search(rig, "speech_head_bone", rig.data, "bones")
            layout.prop(rig, "speech_eye_bones")


class SPEECH_PT_last_line(_SpeechPanel, bpy.types.Panel):
    bl_label = "Last Line"
    bl_parent_id = "SPEECH_PT_speak"

    @classmethod
    def poll(cls, context):
        return bool(context.scene.expressive_speech.last_words)

    def draw(self, context):
        layout = self.layout
        draw_confidence_header(layout, context.scene.expressive_speech.last_words)
        col = layout.column(align=True)
        for word in context.scene.expressive_speech.last_words[:60]:
            row = col.row()
            row.alert = word.low_confidence  # aligned with low confidence: marked red, with its confidence
            row.label(text=word.name + (f" ({word.confidence:.2f})" if word.low_confidence else ""),
                      icon="ERROR" if word.low_confidence else "NONE")
            weight = f" {word.weight:.2g}" if word.emotion != "neutral" else ""
            row.label(text=f"{word.emotion}{weight}")
            row.label(text=f"{word.frame:.0f}")


classes = (SPEECH_PT_speak, SPEECH_PT_voice, SPEECH_PT_animation, SPEECH_PT_last_line)
