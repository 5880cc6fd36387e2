"""The demo head's pixels in a small Workbench render: lids close over the eyes in a blink frame of a spoken line,
the mouth opens onto its dark inside and teeth in `aah`, the brows ride higher under <surprised>."""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from expressive_speech.operators import head_mesh, preview  # noqa: E402

SIZE = 200
SCALE = 0.16    # metres across the frame: the face from the mouth to the brows


@pytest.fixture(scope="module")
def layout():
    """Where the features are on the basis (the same numbers the Blender mesh is built from)."""
    mesh = head_mesh.build_demo_head_mesh()
    v, lm = mesh.vertices, mesh.landmarks
    eyes = v[mesh.vertex_groups["eyes"] > 0]
    left_eye = eyes[eyes[:, 0] > 0]
    return {"eye": left_eye.mean(0), "eye_r": float(np.ptp(left_eye[:, 0]) / 2),
            "mouth_z": float(v[lm["upper_lip_mid"], 2]),
            "mouth_half": float(v[lm["mouth_corner_left"], 0] - v[lm["mouth_corner_right"], 0]) / 2}


@pytest.fixture()
def camera(head, layout):
    """A front orthographic camera on the face, the head at the world origin."""
    scene = bpy.context.scene
    head.location = (0.0, 0.0, 0.0)
    data = bpy.data.cameras.new("Test Camera")
    data.type, data.ortho_scale = "ORTHO", SCALE
    cam = bpy.data.objects.new("Test Camera", data)
    scene.collection.objects.link(cam)
    centre_z = 0.5 * (layout["eye"][2] + layout["mouth_z"])
    cam.location, cam.rotation_euler = (0.0, -1.0, centre_z), (np.pi / 2, 0.0, 0.0)
    scene.camera = cam
    return centre_z


def render(tmp_path, head, frame: int, name: str) -> np.ndarray:
    """(rows bottom-up, cols, rgb) of the scene at `frame`."""
    path = str(tmp_path / f"{name}.png")
    preview.render_still(bpy.context.scene, head, path, frame, size=SIZE)
    img = bpy.data.images.load(path)
    try:
        return np.array(img.pixels[:], np.float32).reshape(SIZE, SIZE, -1)[..., :3]
    finally:
        bpy.data.images.remove(img)


def box(pixels, centre_z, x0, x1, z0, z1):
    """The pixels of a world box (x, z in metres) on the camera's frame."""
    col = lambda x: int(round((x / SCALE + 0.5) * SIZE))  # noqa: E731
    row = lambda z: int(round(((z - centre_z) / SCALE + 0.5) * SIZE))  # noqa: E731
    return pixels[row(z0):row(z1), col(x0):col(x1)]


def luminance(px):
    return px @ np.array([0.2126, 0.7152, 0.0722])


def skin_colour(pixels, centre_z, layout) -> np.ndarray:
    """The median skin colour on the cheek below the left eye (it never moves much)."""
    e = layout["eye"]
    cheek = box(pixels, centre_z, e[0] - 0.006, e[0] + 0.006, e[2] - 0.032, e[2] - 0.022)
    return np.median(cheek.reshape(-1, 3), axis=0)


def skin_tone(pixels, centre_z, layout) -> float:
    return float(luminance(skin_colour(pixels, centre_z, layout)))


def set_keys(head, **values):
    for kb in head.data.shape_keys.key_blocks[1:]:
        kb.value = 0.0
    for name, value in values.items():
        head.data.shape_keys.key_blocks[name].value = value


def not_skin(px, skin: np.ndarray) -> float:
    """Share of pixels far from the skin's colour (iris, pupil, the white of the eye)."""
    return float(np.mean(np.linalg.norm(px - skin, axis=-1) > 0.12))


def test_mouth_opens_onto_its_dark_inside_and_teeth_in_aah(head, camera, layout, tmp_path):
    z, w = layout["mouth_z"], 0.6 * layout["mouth_half"]
    set_keys(head)
    rest = render(tmp_path, head, 1, "rest")
    set_keys(head, aah=1.0)
    aah = render(tmp_path, head, 1, "aah")
    skin = skin_tone(rest, camera, layout)
    mouth_rest = box(rest, camera, -w, w, z - 0.010, z + 0.004)
    mouth_aah = box(aah, camera, -w, w, z - 0.010, z + 0.004)
    dark = lambda px: float(np.mean(luminance(px) < 0.45 * skin))  # noqa: E731
    assert dark(mouth_rest) < 0.15                   # closed lips: only the seam's shadow
    assert dark(mouth_aah) > 0.30 and dark(mouth_aah) > 3 * dark(mouth_rest)   # the mouth's inside shows
    # the upper teeth show under the upper lip: light, colourless pixels (skin and lips are saturated)
    teeth = lambda px: float(np.mean((luminance(px) > 0.8 * skin) & (np.ptp(px, axis=-1) < 0.08)))  # noqa: E731
    upper = lambda px: box(px, camera, -w, w, z - 0.004, z + 0.006)  # noqa: E731
    assert teeth(upper(aah)) > 0.04 and teeth(upper(aah)) > 3 * teeth(upper(rest))


def test_lids_close_over_the_eyes_in_a_spoken_blink(head, camera, layout, tmp_path):
    scene = bpy.context.scene
    scene.frame_set(1)
    assert bpy.ops.speech.speak(text="Well, hello there. I have been waiting for you all day, you know.") \
        == {"FINISHED"}
    kb = head.data.shape_keys.key_blocks["BlinkLeft"]
    values = {}
    for f in range(1, 1 + int(8 * scene.render.fps)):
        scene.frame_set(f)
        values[f] = kb.value
    shut = [f for f, v in values.items() if v > 0.95]
    open_ = [f for f, v in values.items() if v < 0.01]
    assert shut and open_, "the spoken line has no blink"
    closed = render(tmp_path, head, shut[0], "closed")
    opened = render(tmp_path, head, min(open_, key=lambda f: abs(f - shut[0])), "open")
    e, r = layout["eye"], 0.55 * layout["eye_r"]
    skin = skin_colour(opened, camera, layout)
    eye_open = box(opened, camera, e[0] - r, e[0] + r, e[2] - 0.5 * r, e[2] + 0.5 * r)
    eye_shut = box(closed, camera, e[0] - r, e[0] + r, e[2] - 0.5 * r, e[2] + 0.5 * r)
    assert not_skin(eye_open, skin) > 0.5            # iris, pupil and white
    assert not_skin(eye_shut, skin) < min(0.35, 0.5 * not_skin(eye_open, skin))   # the lid's skin (and its line)


def brow_height(pixels, centre_z, layout, skin) -> float:
    """Mean height (metres) of the dark brow pixels in a strip above the left eye."""
    e = layout["eye"]
    z0, z1 = e[2] + 0.008, e[2] + 0.045
    strip = box(pixels, centre_z, e[0] - 0.006, e[0] + 0.006, z0, z1)
    rows, _ = np.nonzero(luminance(strip) < 0.45 * skin)
    assert len(rows) >= 4, "no brow above the eye"
    return z0 + (rows.mean() + 0.5) / SIZE * SCALE


def test_brows_ride_higher_when_surprised(head, camera, layout, tmp_path):
    scene = bpy.context.scene
    heights = {}
    for emotion in ("neutral", "surprised"):
        bpy.ops.speech.clear()
        scene.frame_set(1)
        assert bpy.ops.speech.speak(text=f"<{emotion}>Hi there") == {"FINISHED"}
        frame = 1 + int(0.3 * scene.render.fps)    # within "Hi"
        px = render(tmp_path, head, frame, emotion)
        heights[emotion] = brow_height(px, camera, layout, skin_tone(px, camera, layout))
    assert heights["surprised"] > heights["neutral"] + 0.002


def test_a_question_ends_with_raised_brows_from_the_gesture_rules(head, camera, layout, tmp_path):
    """No emotion: only the gesture rules (rules/gestures.toml) move the brows, on the head's brow keys."""
    from expressive_speech import core

    scene = bpy.context.scene
    text = "<neutral>So you really did that?"
    scene.frame_set(1)
    assert bpy.ops.speech.speak(text=text) == {"FINISHED"}
    words = core.perform(text, core.Settings.make(fps=scene.render.fps)).utterance.words
    fps = scene.render.fps
    at = lambda w: 1 + int(round(0.5 * (w.start + w.end) * fps))  # noqa: E731
    first, last = render(tmp_path, head, at(words[0]), "first"), render(tmp_path, head, at(words[-1]), "last")
    h_first = brow_height(first, camera, layout, skin_tone(first, camera, layout))
    h_last = brow_height(last, camera, layout, skin_tone(last, camera, layout))
    assert h_last > h_first + 0.001
