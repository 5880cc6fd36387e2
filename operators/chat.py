"""Chat with the face: `speech.chat_say` and `speech.chat_reset` (the conversation itself: operators/conversation.py,
loaded on first use)."""

import bpy

from .. import core
from .target import FaceOperator

TYPE_CHECKING = False
if TYPE_CHECKING:
    from . import speaking


# --- operators ------------------------------------------------------------------------------------------


def _options(context, props) -> "speaking.SpeakOptions":
    """As for Speak (markers, audio folder and sync from the preferences); the start frame is the chat's."""
    from . import speaking
    from ..props import preferences

    prefs = preferences.get(context)
    return speaking.SpeakOptions(
        start_frame=context.scene.frame_current, add_markers=props.add_markers,
        sync_audio=prefs.sync_audio if prefs else True,
        extend_frame_end=prefs.extend_frame_end if prefs else True,
        audio_folder=prefs.audio_folder if prefs else "//speech/")


class SPEECH_OT_chat_say(FaceOperator, bpy.types.Operator):
    """Say the phrase to the face: it answers by its mood after its last line (voice and keys as for Speak)"""

    bl_idname = "speech.chat_say"
    bl_label = "Say"
    bl_options = {"REGISTER", "UNDO"}

    phrase: bpy.props.StringProperty(name="Phrase", description="What to say (default: the Chat panel's field)",
                                     options={"SKIP_SAVE"})


    def execute(self, context):
        from . import speaking
        from .conversation import agent_rules, chat_props, say

        scene = context.scene
        props, chat = scene.expressive_speech, chat_props(scene)
        from_field = not self.properties.is_property_set("phrase")
        phrase = chat.phrase if from_field else self.phrase
        obj = context.active_object
        try:
            settings = speaking.core_settings(props, None, obj)
            result = say(scene, obj, phrase, settings, _options(context, props),
                         window_manager=context.window_manager)
        except (core.SpeechError, RuntimeError, OSError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        speaking.remember_line(props, result.speak.performance, result.start_frame)
        if from_field:
            chat.phrase = ""
        for warning in result.speak.warnings:
            self.report({"WARNING"}, warning)
        agent_name = agent_rules(chat.agent_file).name
        self.report({"WARNING"} if result.speak.missing else {"INFO"}, result.summary(obj.name, agent_name))
        return {"FINISHED"}


class SPEECH_OT_chat_reset(bpy.types.Operator):
    """Start the conversation over: forget the history and the mood (the spoken lines stay on the face)"""

    bl_idname = "speech.chat_reset"
    bl_label = "Reset Conversation"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        from .conversation import reset

        n = reset(context.scene)
        self.report({"INFO"}, f"Conversation reset ({n} exchange{'s' * (n != 1)} forgotten; mood neutral)")
        return {"FINISHED"}


classes = (SPEECH_OT_chat_say, SPEECH_OT_chat_reset)
