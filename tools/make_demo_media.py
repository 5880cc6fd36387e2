"""The demo head's pictures for the README: a contact sheet of every mouth shape, expression and a blink
(docs/demo_head_sheet.png), the README still (docs/demo.png) and a short video with the voice (out/media/demo.mp4).

Usage: python tools/make_demo_media.py [--tile 160] [--no-video] [--text "<surprised>Hi …"]
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import shutil
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LINE = "<surprised>Hi <happy*0.8>Susie, how are you today?"
SHEET = os.path.join(ROOT, "docs", "demo_head_sheet.png")
STILL = os.path.join(ROOT, "docs", "demo.png")
VIDEO = os.path.join(ROOT, "out", "media", "demo.mp4")
COLUMNS = 5


def _import_package():
    """Import this checkout as `expressive_speech` (an installed copy elsewhere, e.g. another worktree's
    editable install, would draw another head)."""
    spec = importlib.util.find_spec("expressive_speech")
    here = spec is not None and spec.origin and os.path.samefile(os.path.dirname(spec.origin), ROOT)
    if not here:
        link = tempfile.mkdtemp(prefix="es-media-")
        os.symlink(ROOT, os.path.join(link, "expressive_speech"), target_is_directory=True)
        sys.path.insert(0, link)
        importlib.invalidate_caches()
        spec = importlib.util.find_spec("expressive_speech")
        if not os.path.samefile(os.path.dirname(spec.origin), ROOT):
            raise SystemExit(f"make_demo_media: expressive_speech resolves to {spec.origin}, not this checkout")


def tiles() -> list[tuple[str, dict[str, float]]]:
    """(label, shape-key values) of each picture on the sheet: rest, the 16 mouth shapes, the expressions, a blink."""
    from expressive_speech.operators import head_mesh

    out = [("rest", {})]
    out += [(name, {name: 1.0}) for name in head_mesh.SPEECH_MORPHS]
    out += [(name, {name: 1.0}) for name in head_mesh.EXPRESSIONS]
    out += [("blink", {"BlinkLeft": 1.0, "BlinkRight": 1.0})]
    return out


def _label(scene, text: str, z: float):
    import bpy

    curve = bpy.data.curves.new("Label", "FONT")
    curve.body, curve.size, curve.align_x = text, 0.021, "CENTER"
    obj = bpy.data.objects.new("Label", curve)
    obj.location, obj.rotation_euler = (0.0, -0.15, z), (1.5707963, 0.0, 0.0)
    mat = bpy.data.materials.new("Label")
    mat.diffuse_color = (1.0, 1.0, 1.0, 1.0)   # white: readable on the neck and the backdrop
    curve.materials.append(mat)
    scene.collection.objects.link(obj)
    return obj


def contact_sheet(path: str, tile: int) -> str:
    """Render every tile with a front orthographic camera and write them as one PNG grid."""
    import bpy
    import numpy as np

    from expressive_speech.operators import demo_head, preview

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    head = demo_head.build_demo_head(scene)
    head.location = (0.0, 0.0, 0.0)
    data = bpy.data.cameras.new("Sheet Camera")
    data.type, data.ortho_scale = "ORTHO", 0.265
    cam = bpy.data.objects.new("Sheet Camera", data)
    scene.collection.objects.link(cam)
    cam.location, cam.rotation_euler = (0.0, -1.0, 0.002), (1.5707963, 0.0, 0.0)
    scene.camera = cam
    keys = head.data.shape_keys.key_blocks
    pictures = []
    tmp = tempfile.mkdtemp(prefix="es-sheet-")
    try:
        for name, values in tiles():
            for kb in keys[1:]:
                kb.value = values.get(kb.name, 0.0)
            label = _label(scene, name, -0.122)
            still = os.path.join(tmp, "tile.png")
            preview.render_still(scene, head, still, 1, size=tile)
            bpy.data.objects.remove(label)
            img = bpy.data.images.load(still)
            pictures.append(np.array(img.pixels[:], np.float32).reshape(tile, tile, -1)[..., :3])
            bpy.data.images.remove(img)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    rows = -(-len(pictures) // COLUMNS)
    sheet = np.full((rows * tile, COLUMNS * tile, 4), 1.0, np.float32)
    sheet[..., :3] = pictures[0][0, 0]               # the backdrop's colour in the empty cells
    for i, px in enumerate(pictures):
        r, c = divmod(i, COLUMNS)
        sheet[(rows - 1 - r) * tile:(rows - r) * tile, c * tile:(c + 1) * tile, :3] = px   # images are bottom-up
    out = bpy.data.images.new("Demo Head Sheet", COLUMNS * tile, rows * tile, alpha=False)
    out.pixels.foreach_set(sheet.ravel())
    out.filepath_raw, out.file_format = path, "PNG"
    os.makedirs(os.path.dirname(path), exist_ok=True)
    out.save()
    return path


def video(path: str, still: str, text: str) -> int:
    """The headless speak job on the demo head: the video with the voice and the README still."""
    import bpy

    import expressive_speech
    from expressive_speech.operators import cli

    bpy.ops.wm.read_factory_settings(use_empty=True)
    expressive_speech.register()
    try:
        return cli.run(["--demo-head", "--text", text, "--output", os.path.join(os.path.dirname(path), "demo.blend"),
                        "--render", path, "--still", still, "--size", "360"])
    finally:
        expressive_speech.unregister()  # PyPI bpy 4.5 hangs at exit while add-on classes are registered


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tile", type=int, default=160, help="pixels per picture on the sheet (default 160)")
    p.add_argument("--text", default=LINE, help=f"the spoken line of the video (default {LINE!r})")
    p.add_argument("--no-video", action="store_true", help="only the contact sheet")
    args = p.parse_args(argv)
    _import_package()
    print(f"make_demo_media: {contact_sheet(SHEET, args.tile)}")
    if args.no_video:
        return 0
    rc = video(VIDEO, STILL, args.text)
    print(f"make_demo_media: {VIDEO} and {STILL}" if rc == 0 else "make_demo_media: the video failed")
    return rc


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
