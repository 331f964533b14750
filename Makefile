# Every target creates the virtual environment it needs; nothing else must be installed by hand.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install test demo images validate studies bench blender clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

# Two worker processes, each taking the next test as it finishes the last: much of a test is
# single-threaded set-up (imports, scenes, meshes), which one process overlaps with the other's
# stepping. Not more by default: a test's simulation already uses every core. TEST_WORKERS=0 runs
# the suite in one process.
TEST_WORKERS ?= 2
test: $(STAMP)
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist worksteal

# a run, a snapshot and a render, all in out/ (nothing tracked is touched)
demo: $(STAMP)
	$(BIN)/meniscus run droplet --out out/droplet --frames 40
	$(BIN)/python -m meniscus.analysis.snapshot out/droplet out/droplet/snapshot.png
	$(BIN)/meniscus render out/droplet --frames 40

# the README's pictures, made anew from the demo; the viewer's needs a Chromium (Debian: apt-get install chromium)
images: demo
	cp out/droplet/snapshot.png docs/images/droplet.png
	cp out/droplet/render/00040.png docs/images/droplet_render.png
	$(BIN)/python -m tools.viewer_screenshot out/droplet docs/images/viewer.png --frame 20

# every check runs, each reports its figure against its threshold; fails at the end if one fell short
validate: $(STAMP)
	$(BIN)/python -m validation.checks

# the studies are run one at a time, with their own arguments: this lists them and how
studies: $(STAMP)
	$(BIN)/python -m validation.studies

# the suite (meniscus/bench.py); compare with another checkout: make bench AGAINST=/path/to/checkout
bench: $(STAMP)
ifdef AGAINST
	$(BIN)/meniscus bench --only droplet,teardrops --steps 17 --rounds 20 --against $(AGAINST)
else
	$(BIN)/meniscus bench --max-triangles 100000
endif

# Blender as a Python module, in a venv of its own (bpy 4.5 is built for Python 3.11 and weighs about
# 800 MB): tests/test_blender_client.py imports the USD export with it, and is skipped without it
blender:
	python3.11 -m venv .venv-bpy
	.venv-bpy/bin/pip install --quiet 'bpy>=4.5,<4.6'

clean:
	rm -rf $(VENV) .venv-bpy out .pytest_cache
