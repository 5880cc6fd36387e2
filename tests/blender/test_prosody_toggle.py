"""The emotional-voice toggle: the panel's property reaches core.Settings; `speak --no-prosody` switches it off."""

from expressive_speech.operators import cli, headless, speaking


def test_the_panel_toggle_reaches_the_core_settings(addon):
    props = addon.expressive_speech
    assert props.use_prosody and speaking.core_settings(props).prosody
    props.use_prosody = False
    assert speaking.core_settings(props).prosody is False


def test_headless_no_prosody_overrides_the_scene(addon):
    args = cli.build_parser().parse_args(["--text", "Hi", "--no-prosody"])
    assert headless.voice_overrides(args)["prosody"] is False
    assert speaking.core_settings(addon.expressive_speech, headless.voice_overrides(args)).prosody is False
    assert "prosody" not in headless.voice_overrides(cli.build_parser().parse_args(["--text", "Hi"]))
