"""The conversation of Sidebar ▸ Speech ▸ Chat, stored per scene (`scene.expressive_speech_chat`).

The mood is the core's AgentState as JSON (`state`); the history mirrors each exchange for the panel.
Both are saved with the .blend, so a conversation goes on after the file is reopened.
"""

import bpy


class SpeechChatEntry(bpy.types.PropertyGroup):
    """One exchange: what the user typed and what the face answered."""

    phrase: bpy.props.StringProperty(name="Phrase", description="What was typed")
    reply: bpy.props.StringProperty(name="Reply", description="The agent's reply, with its emotion tags")
    reply_text: bpy.props.StringProperty(name="Reply Text", description="The reply without tags")
    intent: bpy.props.StringProperty(name="Intent", description="What the agent understood")
    band: bpy.props.StringProperty(name="Mood", description="The mood band the reply was chosen for")
    valence: bpy.props.FloatProperty(name="Valence", min=-1.0, max=1.0, description="Mood after this exchange")
    arousal: bpy.props.FloatProperty(name="Arousal", min=0.0, max=1.0, description="Arousal after this exchange")
    frame: bpy.props.FloatProperty(name="Frame", description="Frame the reply starts at")
    face: bpy.props.StringProperty(name="Face", description="The object that spoke the reply")


class SpeechChatSettings(bpy.types.PropertyGroup):
    phrase: bpy.props.StringProperty(
        name="Phrase", default="",
        description="Type a phrase for the face to answer (tags you type are read as plain text)")
    state: bpy.props.StringProperty(name="Mood State", default="",
                                    description="The agent's mood (JSON); empty = a new conversation")
    history: bpy.props.CollectionProperty(type=SpeechChatEntry)
    active_index: bpy.props.IntProperty(name="Exchange", default=0, min=0)
    # mirrors of the state, for drawing (the JSON above is what counts)
    valence: bpy.props.FloatProperty(name="Valence", default=0.0, min=-1.0, max=1.0,
                                     description="How pleased the agent is: -1 hurt … +1 delighted")
    arousal: bpy.props.FloatProperty(name="Arousal", default=0.0, min=0.0, max=1.0,
                                     description="How stirred up the agent is")
    band: bpy.props.StringProperty(name="Mood", default="neutral")
    agent_file: bpy.props.StringProperty(
        name="Agent File", default="", subtype="FILE_PATH",
        description="Agent rules (TOML, like rules/agent.toml); empty = the shipped agent")


classes = (SpeechChatEntry, SpeechChatSettings)


def register() -> None:
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.Scene.expressive_speech_chat = bpy.props.PointerProperty(type=SpeechChatSettings)


def unregister() -> None:
    del bpy.types.Scene.expressive_speech_chat
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
