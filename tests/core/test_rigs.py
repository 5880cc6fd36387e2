"""Rig presets: every shipped preset is detected from its own shape keys and speaks with no missing shapes;
tolerant name matching, binding to a mesh's spellings, mixed meshes, malformed files."""

import json
import re

import numpy as np
import pytest

from expressive_speech.core import (RuleBook, RuleError, Settings, animate, available_rigs, detect_rig, load_rig,
                                    normalise_name, rank_rigs, speak)
from expressive_speech.core.cli import main
from expressive_speech.core.expressions import EXPR_INDEX
from expressive_speech.core.rig import ABSTRACT_CHANNELS, CHANNEL_INDEX, rig_from_data
from expressive_speech.core.visemes import MOUTH_SHAPES

LINE = "<happy>Bob saw two big fish, <angry>and smiled."
PRESETS = ["facegen", "arkit", "oculus", "vrchat", "vrm1", "vrm0", "preston_blair", "rhubarb", "mpfb", "vroid"]
ARKIT_52 = """browDownLeft browDownRight browInnerUp browOuterUpLeft browOuterUpRight cheekPuff cheekSquintLeft
cheekSquintRight eyeBlinkLeft eyeBlinkRight eyeLookDownLeft eyeLookDownRight eyeLookInLeft eyeLookInRight
eyeLookOutLeft eyeLookOutRight eyeLookUpLeft eyeLookUpRight eyeSquintLeft eyeSquintRight eyeWideLeft eyeWideRight
jawForward jawLeft jawOpen jawRight mouthClose mouthDimpleLeft mouthDimpleRight mouthFrownLeft mouthFrownRight
mouthFunnel mouthLeft mouthLowerDownLeft mouthLowerDownRight mouthPressLeft mouthPressRight mouthPucker mouthRight
mouthRollLower mouthRollUpper mouthShrugLower mouthShrugUpper mouthSmileLeft mouthSmileRight mouthStretchLeft
mouthStretchRight mouthUpperUpLeft mouthUpperUpRight noseSneerLeft noseSneerRight tongueOut""".split()
OVR_15 = "viseme_sil viseme_PP viseme_FF viseme_TH viseme_DD viseme_kk viseme_CH viseme_SS viseme_nn viseme_RR " \
         "viseme_aa viseme_E viseme_I viseme_O viseme_U".split()
MS_22 = """aa_02 aa_ah_ax_01 ao_03 aw_09 ay_11 d_t_n_19 er_05 ey_eh_uh_04 f_v_18 h_12 k_g_ng_20 l_14 ow_08 oy_10
p_b_m_21 r_13 sh_ch_jh_zh_16 sil_00 s_z_15 th_dh_17 w_uw_07 y_iy_ih_ix_06""".split()


@pytest.fixture(scope="module")
def rules():
    return RuleBook.load()


@pytest.fixture(scope="module")
def cached(rules):
    return speak(LINE, Settings(), rules)


def default_channels(rules) -> set[str]:
    """Every abstract channel the shipped rules can drive: the 16 mouth shapes, emotion defaults, constraints."""
    used = set(MOUTH_SHAPES)
    names = list(EXPR_INDEX)
    for vec in list(rules.expressions.emotions.values()) + [c.shapes for c in rules.expressions.constraints]:
        used |= {names[i] for i in np.flatnonzero(vec)}
    return used


def test_every_preset_ships():
    assert set(PRESETS) <= set(available_rigs())


@pytest.mark.parametrize("name", PRESETS)
def test_preset_maps_every_channel_the_rules_use(name, rules):
    rig = load_rig(name)
    unmapped = set(rig.unmapped())
    assert not default_channels(rules) & unmapped
    assert set(rig.blink) == {"left", "right"} or name in ("preston_blair", "rhubarb")


@pytest.mark.parametrize("name", PRESETS)
def test_mesh_with_exactly_the_preset_keys_is_detected(name):
    rig = load_rig(name)
    match = detect_rig(rig.wanted())
    assert match.preset == name and match.missing == ()
    assert match.mapped == {k: k for k in rig.wanted()}
    preset, mapped, wanted, missing = match   # also a plain tuple
    assert (preset, wanted) == (name, rig.wanted())


@pytest.mark.parametrize("name", PRESETS)
def test_preset_speaks_with_no_missing_shapes(name, cached, rules):
    rig = load_rig(name)
    bound = rig.bind(list(rig.wanted()) + ["Basis", "Key 7"])
    assert bound.keys == rig.keys and np.array_equal(bound.matrix, rig.matrix)
    perf = animate(*cached, Settings(rig=name), rules, rig=bound)
    assert perf.tracks.missing == ()
    assert not any("maps no shape key" in w for w in perf.warnings)
    assert perf.tracks.channels and set(perf.tracks.channels) <= set(rig.wanted())  # blinks are on by default
    for _, values in perf.tracks.channels.values():
        assert values.min() >= 0 and values.max() <= 1


@pytest.mark.parametrize("name", PRESETS)
def test_cli_rig_channels_are_the_rigs_keys(name, tmp_path):
    assert main(["--text", LINE, "--rig", name, "--out", str(tmp_path)]) == 0
    doc = json.loads((tmp_path / "animation.json").read_text())
    assert doc["rig"] == name and doc["channels"]
    assert set(doc["channels"]) <= set(load_rig(name).wanted())  # the keys, and the blink keys (on by default)
    assert not any("maps no shape key" in w for w in doc["warnings"])


@pytest.mark.parametrize("name", ["oculus", "mpfb"])
def test_arkit_expressions_agree_across_presets(name):
    arkit, other = load_rig("arkit"), load_rig(name)
    for channel in ABSTRACT_CHANNELS[len(MOUTH_SHAPES):]:
        row = CHANNEL_INDEX[channel]
        a = {k: w for k, w in zip(arkit.keys, arkit.matrix[row]) if w}
        b = {k: w for k, w in zip(other.keys, other.matrix[row]) if w}
        assert a == b, channel
    assert arkit.blink == other.blink


def test_expressions_are_upper_plus_lower_where_the_rig_splits_them():
    for name in ("arkit", "vroid"):
        rig = load_rig(name)
        for e in ("Anger", "Disgust", "Fear", "Sad", "SmileClosed", "SmileOpen", "Surprise"):
            full = rig.matrix[CHANNEL_INDEX[e]]
            halves = rig.matrix[CHANNEL_INDEX[f"{e}.upper"]] + rig.matrix[CHANNEL_INDEX[f"{e}.lower"]]
            assert np.allclose(full, halves), (name, e)


@pytest.mark.parametrize("mesh, expected", [
    (ARKIT_52 + OVR_15, "oculus"),                 # Ready Player Me: ARKit 52 + Oculus visemes
    (ARKIT_52 + OVR_15 + MS_22, "mpfb"),           # MPFB with faceunits01 + visemes02 + visemes01
    (ARKIT_52 + MS_22, "mpfb"),
    (ARKIT_52, "arkit"),
    ([f"Phoneme_{n}" for n in "aah B,M,P bigaah ch,J,sh D,S,T ee eh F,V i K N oh ooh,Q R th W".split()], "facegen"),
    (["vrc.v_" + v for v in "sil pp ff th dd kk ch ss nn rr aa e ih oh ou".split()] + ["Blink"], "vrchat"),
    (["A", "I", "U", "E", "O", "Joy", "Angry", "Sorrow", "Fun", "Blink", "Blink_L", "Blink_R"], "vrm0"),
])
def test_real_world_meshes(mesh, expected):
    assert detect_rig(mesh).preset == expected


def test_nothing_matches_means_facegen():
    match = detect_rig(["Basis", "Key 1", "Nose.grow"])
    assert match.preset == "facegen" and match.score == 0 and match.mapped == {}
    assert set(match.missing) == set(load_rig("facegen").wanted())


def test_mixed_mesh_reports_what_is_missing(cached, rules):
    arkit = load_rig("arkit")
    half = [k for k in arkit.wanted() if not k.startswith("mouth")]   # brows, eyes, cheeks, nose, jaw, tongue
    assert len(arkit.wanted()) / 3 < len(half) < len(arkit.wanted())
    mesh = ["Basis"] + half + ["Phoneme_aah", "Phoneme_B,M,P", "BlinkLeft", "junk", "Key 12"]
    match = detect_rig(mesh)
    assert match.preset == "arkit"
    assert set(match.mapped) == set(half) and set(match.missing) == set(arkit.wanted()) - set(half)
    bound = arkit.bind(mesh)
    assert set(bound.keys) <= set(mesh) and set(bound.keys) == set(half) & set(arkit.keys)
    perf = animate(*cached, Settings(), rules, rig=bound)
    assert set(perf.tracks.channels) <= set(half)
    lost = set(perf.tracks.missing)
    expected_lost = {c for c in default_channels(rules) if not bound.matrix[CHANNEL_INDEX[c]].any()}
    assert lost and lost <= expected_lost and "bmp" in lost   # the lip closure is mouth-only
    assert any("maps no shape key for" in w for w in perf.warnings)
    # ranking lists every preset, the FaceGen keys found too
    ranked = {m.preset: m for m in rank_rigs(mesh)}
    assert set(ranked) == set(available_rigs())
    gestures = {k: k for k in half if k.startswith(("brow", "eyeLook"))}   # facegen maps the ARKit gesture names
    assert ranked["facegen"].mapped == {"aah": "Phoneme_aah", "B,M,P": "Phoneme_B,M,P", "BlinkLeft": "BlinkLeft",
                                        **gestures}
    assert ranked["arkit"].score > ranked["facegen"].score


def test_bind_renames_to_the_meshs_spellings(cached, rules):
    facegen = load_rig("facegen")
    mesh = ["Phoneme_" + k for k in facegen.keys[:16]] + ["Expression-" + k for k in facegen.keys[16:]]
    mesh += ["Blink_L", "Blink_R"]
    bound = facegen.bind(mesh)
    assert bound.keys == tuple(mesh[:-2]) and bound.blink == {"left": "Blink_L", "right": "Blink_R"}
    assert np.array_equal(bound.matrix, facegen.matrix)
    perf = animate(*cached, Settings(), rules, rig=bound)
    assert perf.tracks.missing == () and "Phoneme_aah" in perf.tracks.channels
    assert set(perf.tracks.channels) <= set(mesh)


def test_bind_prefers_the_exact_spelling_and_merges_aliases():
    facegen = load_rig("facegen")
    both = facegen.bind(["ee", "Ee", "Eee"])
    assert both.keys == ("ee",)
    tri = facegen.bind(["Aah", "BigAah", "BMP", "ChJSh", "DST", "Eee", "Eh", "FV", "I", "K", "N", "Oh", "OohQ", "R",
                        "Th", "W", "Anger", "Disgust", "Fear", "Happy", "Sad", "Surprise", "BlinkLeft", "BlinkRight"])
    assert "Eee" in tri.keys and "Happy" in tri.keys
    happy = tri.matrix[:, tri.keys.index("Happy")]
    assert happy[CHANNEL_INDEX["SmileClosed"]] == 1 and happy[CHANNEL_INDEX["SmileOpen"]] == 1
    assert detect_rig(tri.keys).preset == "facegen"
    arkit = load_rig("arkit").bind(["mouthSmile_L", "mouthSmile_R", "eyeBlink_L", "eyeBlink_R"])
    assert arkit.keys == ("mouthSmile_L", "mouthSmile_R")
    assert arkit.blink == {"left": "eyeBlink_L", "right": "eyeBlink_R"}


@pytest.mark.parametrize("name, folded", [
    ("Phoneme_B,M,P", "bmp"), ("phoneme aah", "aah"), ("PhonemeAah", "aah"), ("ooh,Q", "oohq"),
    ("Expression-SmileOpen", "smileopen"), ("expression SmileOpen", "smileopen"), ("Anger.upper", "angerupper"),
    ("viseme_PP", "pp"), ("Viseme PP", "pp"), ("VISEME-pp", "pp"), ("vrc.v_aa", "aa"), ("VRC.V_AA", "aa"),
    ("vrc.blink_left", "blinkl"), ("BlinkLeft", "blinkl"), ("Blink_L", "blinkl"), ("blinkLeft", "blinkl"),
    ("mouthSmileLeft", "mouthsmilel"), ("mouthSmile_L", "mouthsmilel"), ("blendShape1.jawOpen", "jawopen"),
    ("Head:jawOpen", "jawopen"), ("Fcl_EYE_Close_R", "fcleyecloser"),
    # left alone: a bare category word, a word that only starts like one, a bare "Left"
    ("Expression", "expression"), ("visemeless", "visemeless"), ("Left", "left"), ("Basis", "basis"),
])
def test_normalise_name(name, folded):
    assert normalise_name(name) == folded


def test_ties_go_to_the_exact_spelling_then_the_larger_preset():
    small = rig_from_data({"shapes": {"aah": "aah"}}, "small.toml", "small")
    large = rig_from_data({"shapes": {"aah": "aah", "bmp": "closed"}}, "large.toml", "large")
    other = rig_from_data({"shapes": {"aah": "Phoneme aah"}}, "other.toml", "other")
    assert [m.preset for m in rank_rigs(["aah"], [small, other, large])] == ["large", "small", "other"]
    assert [m.preset for m in rank_rigs(["Phoneme_aah"], [small, other])] == ["other", "small"]


@pytest.mark.parametrize("text, key, message", [
    ('[shapes]\naah = { jawOpen = 1.5 }\n', "aah", "in [-1, 1]"),
    ('[shapes]\nsmirk = "Smirk"\n', "smirk", "unknown abstract shape"),
    ('[shapes]\naah = 3\n', "aah", "shape-key name"),
    ('[shapes]\naah = {}\n', "aah", "shape-key name"),
    ('[shapes]\naah = "aah"\n[blink]\nmiddle = "Blink"\n', "middle", "unknown field"),
    ('[shapes]\naah = "aah"\n[blink]\nleft = 1\n', "left", "a string"),
    ('[shapes]\naah = "aah"\n[aliases]\nbmp = ["BMP"]\n', "bmp", "not a shape key"),
    ('[shapes]\naah = "aah"\n[aliases]\naah = "Aah"\n', "aah", "list"),
    ('colour = "red"\n[shapes]\naah = "aah"\n', "colour", "unknown field"),
    ('[shapes\naah = "aah"\n', None, "not valid TOML"),
])
def test_malformed_preset_names_file_and_key(tmp_path, text, key, message):
    path = tmp_path / "broken.toml"
    path.write_text(text)
    with pytest.raises(RuleError, match=re.escape(message)) as info:
        load_rig(path)
    assert info.value.file == str(path) and str(path) in str(info.value)
    assert info.value.key == key
    if key:
        assert repr(key) in str(info.value)
