"""The Speak panel's source selector: bundled voice, system voice, recording (file or sound strip), timing file."""

from __future__ import annotations

from ..props import scene_settings


def draw_source(layout, props) -> None:
    """The selector and the chosen source's fields (the panel only draws; operators/sources.py resolves)."""
    layout.prop(props, "source")
    kind = props.source
    if kind == "SYSTEM":
        ok, message = scene_settings.system_voice_status()
        if ok:
            layout.prop(props, "system_voice", text="Voice", icon="SPEAKER")
        else:
            box = layout.box()
            box.alert = True
            box.label(text="System voices are not available on this system", icon="ERROR")
            box.label(text=message[:100])
            box.alert = False
            box.prop_enum(props, "source", "ESPEAK", text="Use the Bundled Voice", icon="PLAY_SOUND")
    elif kind == "RECORDING":
        col = layout.column(align=True)
        row = col.row(align=True)
        row.active = not props.audio_strip
        row.prop(props, "audio_file", text="")
        col.prop(props, "audio_strip", text="", icon="SEQUENCE")
        if props.audio_strip:
            layout.label(text="Starts where the strip's audio starts", icon="INFO")
        layout.label(text="The text is the recording's transcript", icon="INFO")
    elif kind == "TIMINGS":
        col = layout.column(align=True)
        col.prop(props, "timings_file", text="")
        col.prop(props, "timings_audio", text="Audio")
        if not props.timings_audio:
            layout.label(text="No audio: no sound strip", icon="INFO")
        layout.label(text="Empty text: the file's own words", icon="INFO")


def draw_confidence_header(layout, words) -> None:
    """Above the Last Line list: how many words the alignment was unsure of."""
    low = sum(1 for w in words if w.low_confidence)
    if low:
        row = layout.row()
        row.alert = True
        row.label(text=f"{low} word{'s' * (low != 1)} aligned with low confidence: check them", icon="ERROR")
