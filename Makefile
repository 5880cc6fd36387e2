# Expressive Speech — build and test commands.
#
#   make test        every test lane (what .ci/run calls):
#                      core lane      pytest tests/core tests/eval in .venv311, bpy made unimportable
#                      Blender 4.5    pytest tests/blender in .venv311 (bpy 4.5.x, numpy<2)
#                      Blender 5.2    pytest tests/blender in .venv313 (bpy 5.2.x, numpy 2)
#                      install lane   make extension, then tests/install in both venvs
#   make extension   wheels for every platform -> dist/expressive_speech-<ver>-<platform>.zip,
#                    built and validated with Blender's own blender_ext.py
#   make demo        the main job: the headless `speak` command on the demo head with PyPI bpy
#                    (no Blender install) -> out/demo/demo.blend, demo.mp4, still.png
#   make demo-core   the core CLI alone (no bpy): out/demo/speech.wav + animation.json
#   make venvs       just create / refresh .venv311 and .venv313
#   make clean       remove dist/, wheels/, out/ (the venvs stay; `make distclean` removes them)
#
# Needs only: this repo, Python 3.11 and Python 3.13 (pyenv 3.13.0, else python3.13
# on PATH), and the package registry. Override with `make PY311=… PY313=…`.

SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
.DEFAULT_GOAL := help
.DELETE_ON_ERROR:

ROOT := $(CURDIR)

PY311 ?= $(shell command -v python3.11 || command -v python3)
PY313 ?= $(shell p="$$(pyenv prefix 3.13.0 2>/dev/null)/bin/python3"; \
                 [ -x "$$p" ] || p="$${PYENV_ROOT:-$$HOME/.pyenv}/versions/3.13.0/bin/python3"; \
                 if [ -x "$$p" ]; then echo "$$p"; else command -v python3.13 || true; fi)

VENV311 := $(ROOT)/.venv311
VENV313 := $(ROOT)/.venv313
PYTHON311 := $(VENV311)/bin/python
PYTHON313 := $(VENV313)/bin/python

# A venv is up to date when its stamp matches the requirements and pyproject.
hash = $(shell cat $(1) | sha256sum | cut -c1-16)
REQ311 := requirements/core.txt requirements/blender45.txt pyproject.toml
REQ313 := requirements/core.txt requirements/blender52.txt pyproject.toml
STAMP311 := $(VENV311)/.stamp-$(call hash,$(REQ311))
STAMP313 := $(VENV313)/.stamp-$(call hash,$(REQ313))

PIP_FLAGS := --disable-pip-version-check --progress-bar off

# Every lane has tests: pytest's exit 5 ("no tests collected") fails a lane like any other.
define pytest_lane
	@echo "=== $(1) ==="
	@rc=0; $(2) -m pytest $(3) || rc=$$?; \
	if [ $$rc -ne 0 ]; then echo "--- $(1): FAILED (pytest exit $$rc) ---"; exit $$rc; fi
endef

.PHONY: help test test-core test-blender45 test-blender52 test-install test-install45 test-install52 extension manifest-wheels \
        demo demo-core venvs sysdeps clean distclean

help:
	@sed -n '2,15p' Makefile | sed 's/^# \{0,1\}//'

# --- environments -----------------------------------------------------------

# Shared libraries the PyPI bpy wheel links against (X11/GL client libs; no
# display is needed). Installed from Debian only when one is missing.
BPY_LIBS := libX11.so.6:libx11-6 libXrender.so.1:libxrender1 libXfixes.so.3:libxfixes3 \
            libXi.so.6:libxi6 libxkbcommon.so.0:libxkbcommon0 libSM.so.6:libsm6 \
            libXext.so.6:libxext6 libGL.so.1:libgl1
# Other synthesizers for the alignment eval (tests/eval: Festival dev/test voices, Flite): test data only, never
# needed by the extension; when they cannot be installed those eval tests are skipped, with a warning here.
EVAL_PKGS := festival festvox-kallpc16k festvox-kdlpc16k festvox-us-slt-hts flite
sysdeps:
	@missing=""; for pair in $(BPY_LIBS); do lib=$${pair%%:*}; pkg=$${pair##*:}; \
	  ldconfig -p | grep -q "$$lib" || missing="$$missing $$pkg"; done; \
	if [ "$$(id -u)" -eq 0 ]; then SUDO=; else SUDO=sudo; fi; \
	if [ -n "$$missing" ]; then \
	  echo "installing system libraries for bpy:$$missing"; \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq --no-install-recommends $$missing; \
	fi; \
	if ! command -v festival >/dev/null || ! command -v flite >/dev/null \
	   || [ ! -d /usr/share/festival/voices/us/cmu_us_slt_arctic_hts ]; then \
	  echo "installing the alignment eval's other synthesizers: $(EVAL_PKGS)"; \
	  { $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq --no-install-recommends $(EVAL_PKGS); } \
	    || echo "warning: could not install $(EVAL_PKGS): the Festival/Flite eval tests will be skipped"; \
	fi

$(STAMP311):
	@test -n "$(PY311)" || { echo "error: no Python 3.11 found (set PY311=…)"; exit 1; }
	@$(PY311) -c 'import sys; assert sys.version_info[:2] == (3, 11), sys.version' \
	  || { echo "error: $(PY311) is not Python 3.11"; exit 1; }
	@echo "=== .venv311 (Python 3.11, bpy 4.5) ==="
	rm -f $(VENV311)/.stamp-*
	[ -x $(PYTHON311) ] || $(PY311) -m venv $(VENV311)
	$(PYTHON311) -m pip install $(PIP_FLAGS) -q -r requirements/blender45.txt -e .
	touch $@

$(STAMP313):
	@test -n "$(PY313)" || { echo "error: no Python 3.13 found (pyenv 3.13.0 or python3.13; set PY313=…)"; exit 1; }
	@$(PY313) -c 'import sys; assert sys.version_info[:2] == (3, 13), sys.version' \
	  || { echo "error: $(PY313) is not Python 3.13"; exit 1; }
	@echo "=== .venv313 (Python 3.13, bpy 5.2) ==="
	rm -f $(VENV313)/.stamp-*
	[ -x $(PYTHON313) ] || $(PY313) -m venv $(VENV313)
	$(PYTHON313) -m pip install $(PIP_FLAGS) -q -r requirements/blender52.txt -e .
	touch $@

venvs: sysdeps $(STAMP311) $(STAMP313)

# --- tests --------------------------------------------------------------------

# Every lane runs even when an earlier one fails (make -k); the exit status
# is non-zero when any lane failed.
LANES := test-core test-blender45 test-blender52 test-install45 test-install52
test:
	@rc=0; $(MAKE) --no-print-directory -k $(LANES) || rc=$$?; \
	if [ $$rc -eq 0 ]; then echo "=== make test: all lanes passed ==="; \
	else echo "=== make test: FAILED (see the lanes above) ==="; exit $$rc; fi

# The core must work without Blender: the import check runs outside the repo
# (through the editable install) and the core lane runs with a `bpy` stub
# first on sys.path that refuses to import.
NO_BPY := PYTHONPATH=$(ROOT)/tools/no_bpy
test-core: sysdeps $(STAMP311)
	@echo "=== core lane: import without bpy ==="
	cd / && $(PYTHON311) -c "import expressive_speech.core, sys; assert 'bpy' not in sys.modules, 'the core imported bpy'; print('expressive_speech.core from', expressive_speech.core.__file__, '- bpy not imported')"
	cd / && $(NO_BPY) $(PYTHON311) -c "import expressive_speech.core"
	$(call pytest_lane,core lane (Python 3.11; bpy blocked),$(NO_BPY) $(PYTHON311),tests/core tests/eval)

# bpy must import: without it the Blender lanes would only report skips
test-blender45: sysdeps $(STAMP311)
	@$(PYTHON311) -c "import bpy" 2>/dev/null || { echo "error: bpy does not import in .venv311"; exit 1; }
	$(call pytest_lane,Blender 4.5 lane (Python 3.11),$(PYTHON311),tests/blender)

test-blender52: sysdeps $(STAMP313)
	@$(PYTHON313) -c "import bpy" 2>/dev/null || { echo "error: bpy does not import in .venv313"; exit 1; }
	@cd / && $(PYTHON313) -c "import expressive_speech.core, sys; assert 'bpy' not in sys.modules"
	$(call pytest_lane,Blender 5.2 lane (Python 3.13),$(PYTHON313),tests/blender)

test-install: test-install45 test-install52

test-install45: extension
	$(call pytest_lane,installed zip on Blender 4.5,$(PYTHON311),tests/install)

test-install52: extension $(STAMP313)
	$(call pytest_lane,installed zip on Blender 5.2,$(PYTHON313),tests/install)

# --- extension ----------------------------------------------------------------

# Built with Blender 4.5's blender_ext.py; validated with it and, when
# .venv313 exists, with Blender 5.2's too.
extension: sysdeps $(STAMP311)
	$(PYTHON311) tools/build_extension.py --builder $(PYTHON311) \
	  $(if $(wildcard $(PYTHON313)),--blender-ext $(PYTHON313))

# After changing a pin in tools/build_extension.py: rewrite the manifest's wheels list.
manifest-wheels: $(STAMP311)
	$(PYTHON311) tools/build_extension.py --builder $(PYTHON311) --update-manifest

# --- main job -------------------------------------------------------------------

demo: sysdeps $(STAMP311)
	$(PYTHON311) tools/demo.py

demo-core: $(STAMP311)
	$(PYTHON311) -m expressive_speech --text "<surprised>Hi <happy*0.8>Susie" --out out/demo

clean:
	rm -rf dist wheels out build *.egg-info

distclean: clean
	rm -rf $(VENV311) $(VENV313)
