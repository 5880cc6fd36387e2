"""`speech.speak`: speak the sidebar's line (or a Text datablock) on the active face."""

import threading

import bpy

from ..props import preferences
from .. import core
from .target import FaceOperator

LONG_SCRIPT_WORDS = 300  # from here on Speak runs with a progress bar and can be cancelled with Esc


def _text_of(props, op) -> str:
    if op.properties.is_property_set("text"):
        return op.text
    if props.use_text_block:
        if props.text_block is None:
            raise core.SpeechError("'Use Text Datablock' is on but no Text datablock is chosen")
        return props.text_block.as_string()
    return props.text


def _overrides(op) -> dict:
    """Operator properties that were given explicitly override the panel's settings."""
    names = {"voice": "voice", "rate": "rate", "pitch": "pitch", "rig": "rig"}
    out = {core: getattr(op, prop) for prop, core in names.items() if op.properties.is_property_set(prop)}
    if op.properties.is_property_set("coarticulation"):
        out["coarticulation"] = op.coarticulation
    return out


def _character(context, settings):
    """The face's rig (its mapping table, or the preset bound to its names; None: the preset as it is) and the
    character's meshes."""
    from ..props import rig_table
    from . import character

    obj = context.active_object
    meshes = character.character_meshes(obj, getattr(context, "selected_objects", None), context.scene)
    names = [n for m in dict.fromkeys([obj, *meshes]) for n in rig_table.shape_key_names(m)]
    return rig_table.rig_for(obj, settings.rig, names), [obj, *meshes]


def _options(context, props, op) -> "speaking.SpeakOptions":
    from . import sources, speaking

    prefs = preferences.get(context)
    if op.properties.is_property_set("start_frame"):
        start = op.start_frame
    else:
        start = context.scene.frame_current if props.use_current_frame else props.start_frame
    options = speaking.SpeakOptions(
        start_frame=start, add_markers=props.add_markers,
        sync_audio=prefs.sync_audio if prefs else True,
        extend_frame_end=prefs.extend_frame_end if prefs else True,
        audio_folder=prefs.audio_folder if prefs else "//speech/")
    return sources.apply(props, options, op.properties.is_property_set("start_frame"))


class SPEECH_OT_speak(FaceOperator, bpy.types.Operator):
    """Speak the line on the active face: voice in the sequencer, lip-sync and emotions as shape-key keys"""

    bl_idname = "speech.speak"
    bl_label = "Speak"
    bl_options = {"REGISTER", "UNDO"}

    text: bpy.props.StringProperty(name="Text", description="Tagged text (default: the sidebar's)",
                                   options={"SKIP_SAVE"})
    voice: bpy.props.StringProperty(name="Voice", options={"SKIP_SAVE"})
    rate: bpy.props.IntProperty(name="Rate", min=80, max=450, default=175, options={"SKIP_SAVE"})
    pitch: bpy.props.IntProperty(name="Pitch", min=0, max=100, default=50, options={"SKIP_SAVE"})
    rig: bpy.props.StringProperty(name="Rig Preset", options={"SKIP_SAVE"})
    start_frame: bpy.props.IntProperty(name="Start Frame", options={"SKIP_SAVE"})
    coarticulation: bpy.props.BoolProperty(name="Coarticulation", default=True, options={"SKIP_SAVE"})

    def _prepare(self, context):
        from . import sources, speaking

        props = context.scene.expressive_speech
        text = _text_of(props, self)
        settings = speaking.core_settings(props, _overrides(self), context.active_object)
        text = sources.transcript(props, text, settings)  # a timing file's own words when the text is empty
        return props, text, settings, _options(context, props, self)

    def _finish(self, context, props, result) -> set[str]:
        from . import sources, speaking

        obj = context.active_object
        # the line's own start: the NLA strip begins earlier, by the expression's lead-in
        speaking.remember_line(props, result.performance, float(result.action.get(speaking.PROP_START,
                                                                                     result.strip.frame_start)))
        for warning in result.warnings:
            self.report({"WARNING"}, warning)
        low = sources.confidence_report(result.performance)
        if low:
            self.report({"WARNING"}, low)
        self.report({"WARNING"} if result.missing else {"INFO"}, result.summary(obj.name))
        return {"FINISHED"}

    def execute(self, context):
        from . import speaking

        try:
            props, text, settings, options = self._prepare(context)
            rig, meshes = _character(context, settings)
            result = speaking.speak_on(context.scene, context.active_object, text, settings, options,
                                       window_manager=context.window_manager, rig=rig, meshes=meshes)
        except (core.SpeechError, RuntimeError, OSError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        return self._finish(context, props, result)

    def invoke(self, context, event):
        from . import speaking

        try:
            props, text, settings, options = self._prepare(context)
            rig, meshes = _character(context, settings)
        except core.SpeechError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        if len(text.split()) < LONG_SCRIPT_WORDS or context.window is None:
            return self.execute(context)
        # a long script: synthesise in a worker thread, show progress, Esc cancels; the scene
        # is written on the main thread only once everything is ready
        self._state = {"fraction": 0.0, "cancel": False, "done": False, "result": None, "error": None}
        self._job = (props, options, meshes)
        state = self._state
        scene_settings = speaking.settings_for(context.scene, settings)

        def progress(fraction):
            state["fraction"] = fraction
            return not state["cancel"]

        from ..props import rule_tables

        rules = rule_tables.rulebook(context.scene)

        def work():
            try:
                state["result"] = speaking.perform_with(text, scene_settings, rules, progress, rig)
            except Exception as exc:  # reported on the main thread
                state["error"] = exc
            state["done"] = True

        threading.Thread(target=work, daemon=True).start()
        wm = context.window_manager
        wm.progress_begin(0, 100)
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.modal_handler_add(self)
        context.workspace.status_text_set("Speaking… Esc to cancel")
        return {"RUNNING_MODAL"}

    def _end_modal(self, context):
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        context.workspace.status_text_set(None)

    def modal(self, context, event):
        from . import speaking

        state = self._state
        if event.type == "ESC":
            state["cancel"] = True
        if event.type == "TIMER":
            context.window_manager.progress_update(int(state["fraction"] * 100))
        if not state["done"]:
            return {"RUNNING_MODAL"}
        self._end_modal(context)
        error = state["error"]
        if isinstance(error, core.Cancelled) or (state["cancel"] and error is None):
            self.report({"WARNING"}, "Speak cancelled; nothing was changed")
            return {"CANCELLED"}
        if error is not None:
            self.report({"ERROR"}, str(error) if isinstance(error, core.SpeechError) else f"Speak failed: {error}")
            return {"CANCELLED"}
        props, options, meshes = self._job
        try:
            result = speaking.write_performance(context.scene, context.active_object, state["result"], options,
                                                context.window_manager, meshes)
        except (core.SpeechError, RuntimeError, OSError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        return self._finish(context, props, result)


classes = (SPEECH_OT_speak,)
