"""The rig mapping table of a face (`object.expressive_speech_rig`), stored in the .blend.

Every abstract shape (16 mouth shapes, the expressions and their `.upper`/`.lower` halves) with the
shape key(s) and weights it drives on this mesh. Initialised from a rig preset (chosen, or the
auto-detected one, bound with tolerant names so `Phoneme_aah` maps), editable in the sidebar, saved as
and loaded from user presets (the schema of presets/rigs/*.toml). When the table is on, Speak and live
re-animation build their RigPreset from it (:func:`rig_for`).
"""

import math
import os
import re

import bpy

from .. import core
from . import hooks
from .preferences import ADDON_PACKAGE

TYPE_CHECKING = False
if TYPE_CHECKING:
    from ..core import RigPreset

_applying = False  # set while the table is filled, so its update callbacks do not re-animate per row


def _edited(self, context):
    """An entry changed: re-animate the spoken lines live (like the rule tables do)."""
    if _applying or context is None or getattr(context, "scene", None) is None:
        return
    tables = getattr(context.scene, "expressive_speech_rules", None)
    if tables is None or tables.live:
        hooks.reanimate(context, "rig")


class RigEntry(bpy.types.PropertyGroup):
    """One weight: abstract shape → shape key of the mesh."""

    shape: bpy.props.StringProperty(name="Shape", description="Abstract mouth shape or expression")
    key: bpy.props.StringProperty(name="Shape Key", update=_edited,
                                  description="The mesh's shape key this abstract shape drives")
    weight: bpy.props.FloatProperty(name="Weight", default=1.0, min=-1.0, max=1.0, update=_edited,
                                    description="How much of the shape key the abstract shape sets")


class RigTable(bpy.types.PropertyGroup):
    enabled: bpy.props.BoolProperty(name="Use Mapping Table", default=False, update=_edited,
                                    description="Speak with this table instead of the rig preset")
    source: bpy.props.StringProperty(name="Source", description="The preset the table was made from")
    description: bpy.props.StringProperty(name="Description")
    entries: bpy.props.CollectionProperty(type=RigEntry)
    blink_left: bpy.props.StringProperty(name="Blink Left", update=_edited)
    blink_right: bpy.props.StringProperty(name="Blink Right", update=_edited)
    show_all: bpy.props.BoolProperty(name="Show Expression Halves", default=False,
                                     description="Also list the .upper and .lower expression halves")


def table_of(obj) -> RigTable | None:
    return getattr(obj, "expressive_speech_rig", None) if obj is not None else None


def shape_key_names(obj) -> list[str]:
    key = getattr(getattr(obj, "data", None), "shape_keys", None)
    return [kb.name for kb in key.key_blocks[1:]] if key else []


def fill(table: RigTable, rig: "RigPreset", names: list[str] | None = None, enabled: bool = True) -> None:
    """Replace the table with ``rig``'s weights; preset keys are renamed to the mesh's spellings of them
    (``names``); keys the mesh lacks keep the preset's name (and show red)."""
    global _applying
    found = rig.match(names) if names is not None else {}
    _applying = True
    try:
        table.entries.clear()
        for c, shape in enumerate(core.ABSTRACT_CHANNELS):
            for k, key in enumerate(rig.keys):
                w = float(rig.matrix[c, k])
                if w != 0.0:
                    e = table.entries.add()
                    e.shape, e.key, e.weight = shape, found.get(key, key), w
        table.blink_left = found.get(rig.blink.get("left", ""), rig.blink.get("left", ""))
        table.blink_right = found.get(rig.blink.get("right", ""), rig.blink.get("right", ""))
        table.source = rig.id or rig.name
        table.description = rig.description
        table.enabled = enabled
    finally:
        _applying = False


def preset_name_for(obj, choice: str) -> str:
    """A preset name for the rig enum's choice: 'AUTO' is the best tolerant match of the mesh's keys."""
    if choice in ("AUTO", "", None):
        names = shape_key_names(obj)
        return core.detect_rig(names).preset if names else core.DEFAULT_RIG
    return choice


def init_from_preset(obj, preset: str) -> "RigPreset":
    """Fill ``obj``'s table from a shipped preset name, 'AUTO', or a TOML path; raises RuleError."""
    rig = core.load_rig(preset_name_for(obj, preset))
    fill(table_of(obj), rig, shape_key_names(obj))
    return rig


def table_data(table: RigTable) -> dict:
    """The table as preset data (the schema of presets/rigs/*.toml)."""
    shapes: dict[str, dict[str, float]] = {}
    for e in table.entries:
        if e.key and e.shape and e.weight != 0.0:
            row = shapes.setdefault(e.shape, {})
            row[e.key] = row.get(e.key, 0.0) + round(float(e.weight), 6)
    data: dict = {"name": table.source or "mapping table", "shapes": shapes}
    if table.description:
        data["description"] = table.description
    blink = {side: v for side, v in (("left", table.blink_left), ("right", table.blink_right)) if v}
    if blink:
        data["blink"] = blink
    return data


def rig_for(obj, preset: str | None = None, names=None) -> "RigPreset | None":
    """The RigPreset of ``obj``'s mapping table when it is on; else ``preset`` bound to the face's own key names
    when they match only tolerantly (``Phoneme_aah`` for ``aah``); else None (Speak uses the preset as it is).

    ``names``: the shape-key names of the whole character (default: ``obj``'s)."""
    table = table_of(obj)
    if table is None or not table.enabled:
        return bound_preset(preset, shape_key_names(obj) if names is None else list(names)) if preset else None
    data = table_data(table)
    for row in data["shapes"].values():  # two entries of one key may add up past the range
        for k, w in row.items():
            row[k] = max(-1.0, min(1.0, w))
    return core.rig_from_data(data, f"mapping table of '{obj.name}'", f"table:{table.source or 'custom'}")


def auto_preset(names: list[str]) -> str:
    """Rig 'Auto': the shipped preset that maps most of the names (tolerantly) and so drives a mouth shape on
    this face; the default (facegen) when none does."""
    for match in core.rank_rigs(names) if names else []:
        if match.score > 0 and _speaks(core.load_rig(match.preset).bind(names)):
            return match.preset
    return core.DEFAULT_RIG


def _speaks(rig: "RigPreset") -> bool:
    """Whether the rig moves the mouth (a face with expression keys only cannot lip-sync)."""
    return bool(rig.matrix[:len(core.MOUTH_SHAPES)].any())


def bound_preset(preset: str, names: list[str]) -> "RigPreset | None":
    """``preset`` renamed to the mesh's names (core.RigPreset.bind) when some of its keys match only tolerantly."""
    if not names:
        return None
    rig = core.load_rig(preset)
    found = rig.match(names)
    if all(found.get(k, k) == k for k in (*rig.keys, *rig.blink.values())):
        return None  # exact names (or missing ones): the preset as it is
    bound = rig.bind(names)
    return bound if _speaks(bound) else None  # moving no mouth shape: Speak refuses it as it always did


def status(obj) -> dict:
    """For the panel: shapes without a key, entries whose key the mesh lacks, found/total entries."""
    table = table_of(obj)
    have = set(shape_key_names(obj))
    mapped = {e.shape for e in table.entries if e.key}
    missing_keys = sorted({e.key for e in table.entries if e.key and e.key not in have})
    entries = [e for e in table.entries if e.key]
    return {"unmapped": [s for s in core.ABSTRACT_CHANNELS if s not in mapped], "missing_keys": missing_keys,
            "found": sum(1 for e in entries if e.key in have), "total": len(entries)}


# --- preset files -------------------------------------------------------------------------------


def _toml_str(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _toml_key(key: str) -> str:
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else _toml_str(key)


def _num(w: float) -> str:
    if not math.isfinite(w):
        raise ValueError(w)
    text = f"{w:.6g}"
    return text if any(c in text for c in ".e") else text + ".0"


def dumps(data: dict) -> str:
    """Preset data → TOML text (same schema as presets/rigs/*.toml)."""
    lines = [f"# Expressive Speech rig preset: {data.get('name', '')}", "",
             f"name = {_toml_str(data.get('name', 'mapping table'))}"]
    if data.get("description"):
        lines.append(f"description = {_toml_str(data['description'])}")
    lines += ["", "[shapes]"]
    for shape, row in data["shapes"].items():
        if len(row) == 1 and next(iter(row.values())) == 1.0:
            value = _toml_str(next(iter(row)))
        else:
            value = "{ " + ", ".join(f"{_toml_key(k)} = {_num(w)}" for k, w in row.items()) + " }"
        lines.append(f"{_toml_key(shape)} = {value}")
    if data.get("blink"):
        lines += ["", "[blink]"] + [f"{side} = {_toml_str(v)}" for side, v in data["blink"].items()]
    return "\n".join(lines) + "\n"


def user_presets_dir() -> str:
    """User rig presets: the extension's user folder (or, as a legacy add-on, a presets folder)."""
    try:
        base = bpy.utils.extension_path_user(ADDON_PACKAGE, path="rig_presets", create=True)
    except (ValueError, RuntimeError, TypeError):
        base = os.path.join(bpy.utils.user_resource("SCRIPTS", path="presets", create=True),
                            "expressive_speech", "rig_presets")
    os.makedirs(base, exist_ok=True)
    return base


def save_preset(table: RigTable, name: str, folder: str | None = None) -> str:
    """Write the table as ``<name>.toml`` in the user folder; returns the path. Raises ValueError/OSError."""
    stem = re.sub(r"[^\w\- ]+", "_", name).strip()
    if not stem:
        raise ValueError("a preset needs a name")
    data = table_data(table)
    data["name"] = name
    text = dumps(data)
    path = os.path.join(folder or user_presets_dir(), f"{stem}.toml")
    core.rig_from_data(__import__("tomllib").loads(text), path, stem)  # what we write must load
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text)
    return path


def load_preset(obj, path: str) -> "RigPreset":
    """Fill ``obj``'s table from a preset file (validated first: a broken file changes nothing)."""
    rig = core.load_rig(path)
    fill(table_of(obj), rig, shape_key_names(obj))
    return rig


def preset_paths() -> list[tuple[str, str]]:
    """(label, path) of the shipped and the user rig presets."""
    out = [(p.stem, str(p)) for p in sorted(core.RIGS_DIR.glob("*.toml"))]
    try:
        folder = user_presets_dir()
        out += [(f"{f[:-5]} (user)", os.path.join(folder, f)) for f in sorted(os.listdir(folder))
                if f.endswith(".toml")]
    except OSError:
        pass
    return out



classes = (RigEntry, RigTable)


def register() -> None:
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.Object.expressive_speech_rig = bpy.props.PointerProperty(type=RigTable)


def unregister() -> None:
    del bpy.types.Object.expressive_speech_rig
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)


_hint_cache: dict[tuple[str, ...], tuple[str, int]] = {}


def loose_match(obj) -> tuple[str, int]:
    """(preset, keys) of the best preset by tolerant names (``Phoneme_aah`` for ``aah``) — for the panel's hint
    that a mapping table would map more keys than the exact names Speak uses without one."""
    names = tuple(shape_key_names(obj))
    if names not in _hint_cache:
        if len(_hint_cache) > 64:
            _hint_cache.clear()
        match = core.detect_rig(names)
        _hint_cache[names] = (match.preset, match.score)
    return _hint_cache[names]
