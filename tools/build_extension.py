#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Build the Expressive Speech extension zips (one per platform).

Steps (each one fails loudly, exit status != 0):

1. download the bundled wheels with ``pip download --only-binary=:all: --no-deps``
   for every target platform (linux-x64, macos-arm64, windows-x64) and every
   Python of the Blender versions we support (3.11 = Blender 4.2-4.5,
   3.13 = Blender 5.x) into ``wheels/`` (git-ignored); pure-Python wheels
   end up once, binary ones once per platform and Python;
2. check the dependency closure: every ``Requires-Dist`` of every bundled
   wheel, evaluated for each target platform/Python, is satisfied by a
   bundled wheel (numpy is the only thing Blender provides);
3. check (or with ``--update-manifest`` rewrite) the ``wheels = [...]`` list
   of ``blender_manifest.toml`` so it names exactly the files in ``wheels/``;
4. build one zip per platform with Blender's own
   ``blender_ext.py build --split-platforms`` into ``dist/``;
5. ``blender_ext.py validate`` every zip (with every ``blender_ext.py``
   given, e.g. the ones of Blender 4.5 and 5.2) and check each zip holds
   exactly one wheel of every bundled distribution per Python version.

``blender_ext.py`` ships inside the PyPI ``bpy`` wheel under
``bpy/<ver>/scripts/addons_core/bl_pkg/cli/blender_ext.py``; by default it
is found next to the ``bpy`` importable by this interpreter (without
importing bpy).

Usage::

    python tools/build_extension.py                 # everything
    python tools/build_extension.py --update-manifest
    python tools/build_extension.py --blender-ext .venv313/bin/python  # extra validator
"""

from __future__ import annotations

import argparse
import glob
import importlib.util
import os
import re
import shutil
import subprocess
import sys
import tempfile
import tomllib
import zipfile
from email.parser import Parser

try:  # pip vendors packaging; a plain install may have it too.
    from packaging.markers import Marker  # type: ignore
    from packaging.requirements import Requirement  # type: ignore
    from packaging.utils import canonicalize_name  # type: ignore
    from packaging.version import Version  # type: ignore
except ImportError:  # pragma: no cover
    from pip._vendor.packaging.markers import Marker  # type: ignore  # noqa: F401
    from pip._vendor.packaging.requirements import Requirement  # type: ignore
    from pip._vendor.packaging.utils import canonicalize_name  # type: ignore
    from pip._vendor.packaging.version import Version  # type: ignore

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MANIFEST = os.path.join(ROOT, "blender_manifest.toml")
WHEELS_DIR = os.path.join(ROOT, "wheels")
DIST_DIR = os.path.join(ROOT, "dist")

PYTHONS = ("3.11", "3.13")  # Blender 4.2-4.5 LTS, Blender 5.x

# Blender platform -> pip --platform tags (first match wins in pip) and the
# environment used to evaluate dependency markers for that platform.
PLATFORMS: dict[str, dict] = {
    "linux-x64": {
        "pip": ["manylinux_2_28_x86_64", "manylinux2014_x86_64"],
        "env": {"sys_platform": "linux", "platform_system": "Linux",
                "os_name": "posix", "platform_machine": "x86_64"},
    },
    "macos-arm64": {
        "pip": ["macosx_11_0_arm64"],
        "env": {"sys_platform": "darwin", "platform_system": "Darwin",
                "os_name": "posix", "platform_machine": "arm64"},
    },
    "windows-x64": {
        "pip": ["win_amd64"],
        "env": {"sys_platform": "win32", "platform_system": "Windows",
                "os_name": "nt", "platform_machine": "AMD64"},
    },
}

# The bundled distributions, pinned (the wheel list in the manifest must not
# drift when PyPI publishes something new). ``None`` = every platform.
WHEELS: list[tuple[str, str, tuple[str, ...] | None]] = [
    # speech engine + phonemizer (espeak backend) and its runtime deps
    ("espeakng-loader", "0.2.4", None),
    ("phonemizer", "3.4.0", None),
    ("joblib", "1.6.0", None),
    ("cloudpickle", "3.1.3", None),       # joblib's
    ("attrs", "26.1.0", None),
    ("dlinfo", "2.0.0", None),
    ("typing-extensions", "4.16.0", None),
    # audio files (the soundfile wheels bundle libsndfile)
    ("soundfile", "0.14.0", None),
    ("cffi", "2.1.1", None),
    ("pycparser", "3.12", None),
    # English forced alignment of recordings: PocketSphinx with its US-English
    # acoustic model and CMUdict inside the wheel (~29 MB each)
    ("pocketsphinx", "5.1.1", None),
    # the OS voice
    ("pyttsx3", "2.99", None),
    ("comtypes", "1.4.17", ("windows-x64",)),
    ("pypiwin32", "223", ("windows-x64",)),
    # NOTE: pywin32 relies on its pywin32.pth (adds win32/, win32/lib/, pythonwin/
    # to sys.path); Blender only appends the wheels' site-packages to sys.path and
    # runs no .pth, so code that imports pyttsx3's sapi5 driver (pythoncom) must
    # call site.addsitedir() on that site-packages first.
    ("pywin32", "312", ("windows-x64",)),
    # pyttsx3 asks for the `pyobjc` meta-package (~150 framework wheels);
    # its drivers (nsss, avspeech) import only objc, Foundation, AppKit,
    # CoreFoundation, PyObjCTools and AVFoundation: bundle those and the
    # frameworks AVFoundation itself requires.
    ("pyobjc-core", "13.1", ("macos-arm64",)),
    ("pyobjc-framework-Cocoa", "13.1", ("macos-arm64",)),
    ("pyobjc-framework-AVFoundation", "12.2.2", ("macos-arm64",)),
    ("pyobjc-framework-CoreAudio", "12.2.2", ("macos-arm64",)),
    ("pyobjc-framework-CoreMedia", "12.2.2", ("macos-arm64",)),
    ("pyobjc-framework-Quartz", "13.0", ("macos-arm64",)),
]

# Requirements that are satisfied without a bundled wheel of that name.
PROVIDED = {
    "numpy": "ships with Blender",
    # pocketsphinx's requirement for its microphone class (AudioFile/Endpointer import it on use);
    # the aligner reads files only and never imports it
    "sounddevice": "never imported",
}
SUBSTITUTED = {
    # requirement name -> bundled distributions standing in for it
    "pyobjc": ("pyobjc-core", "pyobjc-framework-cocoa", "pyobjc-framework-avfoundation"),
}


class BuildError(Exception):
    pass


def log(msg: str) -> None:
    print("[build_extension] " + msg, flush=True)


def run(cmd: list[str], **kw) -> subprocess.CompletedProcess:
    log("$ " + " ".join(cmd))
    proc = subprocess.run(cmd, **kw)
    if proc.returncode != 0:
        raise BuildError("command failed (exit {}): {}".format(proc.returncode, " ".join(cmd)))
    return proc


# ---------------------------------------------------------------------------
# wheels

def wheel_dist_name(filename: str) -> str:
    return canonicalize_name(filename.split("-")[0])


def wheel_tags(filename: str) -> tuple[str, str, str]:
    parts = filename[:-4].split("-")
    return parts[-3], parts[-2], parts[-1]


def wheel_platforms(filename: str) -> set[str]:
    """Blender platforms a wheel file is for (all of them for ``any``)."""
    _, _, plat = wheel_tags(filename)
    if plat == "any":
        return set(PLATFORMS)
    out = set()
    for tag in plat.split("."):
        if tag.startswith(("manylinux", "musllinux", "linux")) and tag.endswith("x86_64"):
            out.add("linux-x64")
        elif tag.startswith("macosx_") and tag.endswith(("_arm64", "_universal2")):
            out.add("macos-arm64")
        elif tag == "win_amd64":
            out.add("windows-x64")
    return out


def wheel_pythons(filename: str) -> set[str]:
    """Python versions (of PYTHONS) a wheel works on, as Blender decides it."""
    pytag, abi, _ = wheel_tags(filename)
    out = set()
    for py in PYTHONS:
        major, minor = py.split(".")
        for t in pytag.split("."):
            if t in ("py3", "py2.py3", "cp3") or t == "cp" + major + minor:
                out.add(py)
            elif abi == "abi3" and t.startswith("cp3") and int(t[3:]) <= int(minor):
                out.add(py)
    return out


def download_wheels() -> list[str]:
    os.makedirs(WHEELS_DIR, exist_ok=True)
    wanted: set[str] = set()
    with tempfile.TemporaryDirectory(prefix="es-wheels-") as tmp:
        for plat, info in PLATFORMS.items():
            specs = ["{}=={}".format(n, v) for n, v, only in WHEELS if only is None or plat in only]
            for py in PYTHONS:
                dest = os.path.join(tmp, plat + "-" + py)
                cmd = [sys.executable, "-m", "pip", "download", "--disable-pip-version-check",
                       "--only-binary=:all:", "--no-deps", "--implementation", "cp",
                       "--python-version", py, "--abi", "cp" + py.replace(".", ""),
                       "--abi", "abi3", "--abi", "none", "--dest", dest]
                for p in info["pip"]:
                    cmd += ["--platform", p]
                run(cmd + specs, stdout=subprocess.DEVNULL)
                got = sorted(os.listdir(dest))
                got_names = {wheel_dist_name(f) for f in got}
                missing = {canonicalize_name(s.split("==")[0]) for s in specs} - got_names
                if missing:
                    raise BuildError("no wheel for {} on {} / Python {}".format(sorted(missing), plat, py))
                for f in got:
                    if not f.endswith(".whl"):
                        raise BuildError("pip downloaded a non-wheel: " + f)
                    if plat not in wheel_platforms(f) or py not in wheel_pythons(f):
                        raise BuildError("pip picked {} which Blender would not use on {} / Python {}"
                                         .format(f, plat, py))
                    wanted.add(f)
                    target = os.path.join(WHEELS_DIR, f)
                    if not os.path.exists(target):
                        shutil.copy2(os.path.join(dest, f), target)
    # Drop stale wheels (old pins) so the manifest check sees only what we bundle.
    for f in os.listdir(WHEELS_DIR):
        if f not in wanted:
            log("removing stale wheels/" + f)
            os.remove(os.path.join(WHEELS_DIR, f))
    files = sorted(wanted)
    log("{} wheels in wheels/ ({:.1f} MB)".format(
        len(files), sum(os.path.getsize(os.path.join(WHEELS_DIR, f)) for f in files) / 1e6))
    return files


def wheel_metadata(path: str) -> tuple[str, str, list[str]]:
    with zipfile.ZipFile(path) as zf:
        name = next(n for n in zf.namelist()
                    if n.count("/") == 1 and n.endswith(".dist-info/METADATA"))
        meta = Parser().parsestr(zf.read(name).decode("utf-8"))
    return meta["Name"], meta["Version"], meta.get_all("Requires-Dist") or []


def check_closure(files: list[str]) -> None:
    """Every runtime requirement of every bundled wheel is bundled (or Blender's)."""
    meta = {f: wheel_metadata(os.path.join(WHEELS_DIR, f)) for f in files}
    problems = []
    for plat, info in PLATFORMS.items():
        for py in PYTHONS:
            here = [f for f in files if plat in wheel_platforms(f) and py in wheel_pythons(f)]
            have: dict[str, list[str]] = {}
            for f in here:
                have.setdefault(canonicalize_name(meta[f][0]), []).append(meta[f][1])
            for n, vs in have.items():
                if len(vs) != 1:
                    problems.append("{} / {}: {} wheels of {}".format(plat, py, len(vs), n))
            for n, _, only in WHEELS:
                if (only is None or plat in only) and canonicalize_name(n) not in have:
                    problems.append("{} / {}: no wheel of {}".format(plat, py, n))
            env = dict(info["env"], python_version=py, python_full_version=py + ".0",
                       implementation_name="cpython", platform_python_implementation="CPython",
                       extra="")
            meant_for = {canonicalize_name(n): (only is None or plat in only) for n, _, only in WHEELS}
            for f in here:
                if not meant_for.get(canonicalize_name(meta[f][0]), True):
                    # e.g. the pure-Python pypiwin32/comtypes wheels: Blender puts every
                    # `any` wheel in every platform's zip, but they only run on Windows.
                    continue
                for line in meta[f][2]:
                    req = Requirement(line)
                    if req.marker is not None and not req.marker.evaluate(env):
                        continue
                    rn = canonicalize_name(req.name)
                    if rn in PROVIDED:
                        continue
                    if rn in SUBSTITUTED:
                        lack = [s for s in SUBSTITUTED[rn] if s not in have]
                        if lack:
                            problems.append("{} / {}: {} needs {} (substituted by {}), missing {}"
                                            .format(plat, py, meta[f][0], req, SUBSTITUTED[rn], lack))
                        continue
                    if rn not in have:
                        problems.append("{} / {}: {} requires {!s}, which is not bundled"
                                        .format(plat, py, meta[f][0], req))
                    elif not req.specifier.contains(Version(have[rn][0]), prereleases=True):
                        problems.append("{} / {}: {} requires {!s}, bundled {}"
                                        .format(plat, py, meta[f][0], req, have[rn][0]))
    if problems:
        raise BuildError("dependency closure is incomplete:\n  " + "\n  ".join(problems))
    log("dependency closure complete for {} platforms x Python {}".format(len(PLATFORMS), "/".join(PYTHONS)))


# ---------------------------------------------------------------------------
# manifest

WHEELS_BLOCK = re.compile(r"^wheels\s*=\s*\[[^\]]*\]\n", re.M)


def manifest_wheels_text(files: list[str]) -> str:
    return "wheels = [\n" + "".join('  "./wheels/{}",\n'.format(f) for f in files) + "]\n"


def check_manifest(files: list[str], update: bool) -> None:
    with open(MANIFEST, "rb") as fh:
        manifest = tomllib.load(fh)
    listed = manifest.get("wheels", [])
    expected = ["./wheels/" + f for f in files]
    if sorted(listed) == expected:
        log("manifest lists exactly the {} bundled wheels".format(len(files)))
        return
    if not update:
        extra = sorted(set(listed) - set(expected))
        missing = sorted(set(expected) - set(listed))
        raise BuildError(
            "blender_manifest.toml `wheels` does not match wheels/:\n"
            "  listed but not downloaded: {}\n  downloaded but not listed: {}\n"
            "run `python tools/build_extension.py --update-manifest` (or `make manifest-wheels`)"
            .format(extra or "-", missing or "-"))
    with open(MANIFEST, encoding="utf-8") as fh:
        text = fh.read()
    new_block = manifest_wheels_text(files)
    if WHEELS_BLOCK.search(text):
        text = WHEELS_BLOCK.sub(lambda m: new_block, text, count=1)
    else:
        raise BuildError("blender_manifest.toml has no `wheels = [...]` block to update")
    with open(MANIFEST, "w", encoding="utf-8") as fh:
        fh.write(text)
    log("updated the manifest's wheels list ({} wheels)".format(len(files)))


# ---------------------------------------------------------------------------
# blender_ext.py

def find_blender_ext(python_or_script: str | None) -> tuple[str, str]:
    """Return (python, blender_ext.py) for a bpy-carrying Python or a script path."""
    if python_or_script and python_or_script.endswith(".py"):
        if not os.path.isfile(python_or_script):
            raise BuildError("no such blender_ext.py: " + python_or_script)
        return sys.executable, python_or_script
    if python_or_script:
        code = ("import importlib.util,os;s=importlib.util.find_spec('bpy');"
                "print(os.path.dirname(s.origin) if s else '')")
        proc = subprocess.run([python_or_script, "-c", code], capture_output=True, text=True)
        bpy_dir = proc.stdout.strip()
        python = python_or_script
    else:
        spec = importlib.util.find_spec("bpy")
        bpy_dir = os.path.dirname(spec.origin) if spec and spec.origin else ""
        python = sys.executable
    if not bpy_dir:
        raise BuildError("bpy is not installed in {} (needed for blender_ext.py); "
                         "run `make venvs` or pass --blender-ext".format(python_or_script or sys.executable))
    hits = sorted(glob.glob(os.path.join(bpy_dir, "*", "scripts", "addons_core", "bl_pkg", "cli", "blender_ext.py")))
    if not hits:
        raise BuildError("blender_ext.py not found under " + bpy_dir)
    return python, hits[-1]


def blender_ext_version(script: str) -> str:
    # .../bpy/<ver>/scripts/addons_core/bl_pkg/cli/blender_ext.py
    return script.split(os.sep)[-6]


def build_zips(python: str, script: str) -> list[str]:
    with open(MANIFEST, "rb") as fh:
        manifest = tomllib.load(fh)
    pkg_id, version = manifest["id"], manifest["version"]
    os.makedirs(DIST_DIR, exist_ok=True)
    for old in glob.glob(os.path.join(DIST_DIR, "{}-*.zip".format(pkg_id))):
        os.remove(old)
    run([python, script, "build", "--source-dir", ROOT, "--output-dir", DIST_DIR, "--split-platforms"])
    zips = []
    for plat in manifest["platforms"]:
        z = os.path.join(DIST_DIR, "{}-{}-{}.zip".format(pkg_id, version, plat.replace("-", "_")))
        if not os.path.isfile(z):
            raise BuildError("blender_ext.py build did not write " + z + "; dist/ has "
                             + ", ".join(sorted(os.listdir(DIST_DIR))))
        zips.append(z)
    return zips


FORBIDDEN_IN_ZIP = re.compile(r"(^|/)(tests|\.ci|tools|requirements|\.venv[^/]*|__pycache__|\.git|dist|out|"
                              r"\.pytest_cache|\.hypothesis|[^/]*\.egg-info)(/|$)|\.pyc$|^Makefile$|^pyproject\.toml$")


def check_zip(z: str, plat: str, files: list[str]) -> None:
    with zipfile.ZipFile(z) as zf:
        names = zf.namelist()
        with zf.open("blender_manifest.toml") as fh:
            inner = tomllib.load(fh)
    bad = [n for n in names if FORBIDDEN_IN_ZIP.search(n)]
    if bad:
        raise BuildError("{} contains files that must stay out: {}".format(os.path.basename(z), bad[:10]))
    for must in ("__init__.py", "blender_manifest.toml"):
        if must not in names:
            raise BuildError("{} has no {}".format(os.path.basename(z), must))
    whl_in_zip = sorted(os.path.basename(n) for n in names if n.startswith("wheels/") and n.endswith(".whl"))
    expected = sorted(f for f in files if plat in wheel_platforms(f))
    if whl_in_zip != expected:
        raise BuildError("{}: wheels {} != expected {}".format(os.path.basename(z), whl_in_zip, expected))
    # --split-platforms leaves the source lists alone and writes the zip's own
    # lists into a [build.generated] table, which Blender reads on install.
    generated = inner.get("build", {}).get("generated", {})
    inner_wheels = generated.get("wheels", inner.get("wheels", []))
    inner_platforms = generated.get("platforms", inner.get("platforms"))
    if sorted(os.path.basename(w) for w in inner_wheels) != expected:
        raise BuildError("{}: its manifest does not list its wheels".format(os.path.basename(z)))
    if inner_platforms != [plat]:
        raise BuildError("{}: manifest platforms {} != [{!r}]".format(os.path.basename(z), inner_platforms, plat))


def validate(python: str, script: str, z: str) -> None:
    run([python, script, "validate", z])


# ---------------------------------------------------------------------------

def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--update-manifest", action="store_true",
                    help="rewrite the manifest's wheels list from wheels/ instead of failing on a mismatch")
    ap.add_argument("--builder", metavar="PYTHON_OR_SCRIPT",
                    help="a Python with bpy installed, or a blender_ext.py path, to build with "
                         "(default: the bpy of this interpreter)")
    ap.add_argument("--blender-ext", action="append", default=[], metavar="PYTHON_OR_SCRIPT",
                    help="also validate the zips with this bpy's blender_ext.py (repeatable)")
    ap.add_argument("--skip-download", action="store_true", help="use wheels/ as it is (offline)")
    args = ap.parse_args(argv)
    try:
        if args.skip_download:
            files = sorted(f for f in os.listdir(WHEELS_DIR) if f.endswith(".whl"))
            if not files:
                raise BuildError("wheels/ is empty; run without --skip-download")
        else:
            files = download_wheels()
        check_closure(files)
        check_manifest(files, args.update_manifest)
        python, script = find_blender_ext(args.builder)
        log("building with blender_ext.py of bpy {} ({})".format(blender_ext_version(script), script))
        zips = build_zips(python, script)
        validators = [(python, script)] + [find_blender_ext(x) for x in args.blender_ext]
        for z, plat in zip(zips, tomllib.load(open(MANIFEST, "rb"))["platforms"]):
            check_zip(z, plat, files)
            for vpy, vscript in validators:
                log("validating {} with blender_ext.py of bpy {}".format(os.path.basename(z),
                                                                       blender_ext_version(vscript)))
                validate(vpy, vscript, z)
        for z in zips:
            log("OK {} ({:.1f} MB)".format(os.path.relpath(z, ROOT), os.path.getsize(z) / 1e6))
    except BuildError as ex:
        print("build_extension: error: " + str(ex), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
