"""Add-on preferences (Edit ▸ Preferences ▸ Add-ons ▸ Expressive Speech)."""

import bpy

# this module lives in <add-on>.props; the add-on is its parent package (bl_ext.<repo>.expressive_speech when
# installed as an extension)
ADDON_PACKAGE = __package__.rpartition(".")[0]


class SpeechPreferences(bpy.types.AddonPreferences):
    bl_idname = ADDON_PACKAGE

    sync_audio: bpy.props.BoolProperty(
        name="Sync Playback to Audio", default=True,
        description="After Speak, set playback to sync to audio and turn audio scrubbing on, "
                    "so what you see while scrubbing or playing matches the voice")
    extend_frame_end: bpy.props.BoolProperty(
        name="Extend Scene End", default=True, description="Extend the scene's end frame to cover a spoken line")
    audio_folder: bpy.props.StringProperty(
        name="Audio Folder", default="//speech/", subtype="DIR_PATH",
        description="Where spoken lines are saved as WAV (// = next to the .blend); unsaved files pack the audio")

    def draw(self, context):
        layout = self.layout
        layout.prop(self, "sync_audio")
        layout.prop(self, "extend_frame_end")
        layout.prop(self, "audio_folder")


classes = (SpeechPreferences,)


def get(context=None) -> "SpeechPreferences | None":
    """This add-on's preferences (None when not registered as an add-on, e.g. in tests)."""
    addon = (context or bpy.context).preferences.addons.get(ADDON_PACKAGE)
    return addon.preferences if addon else None


register, unregister = bpy.utils.register_classes_factory(classes)
