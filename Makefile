# Every target creates the virtual environment it needs; nothing else must be installed by hand.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install test demo validate bench clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

test: $(STAMP)
	$(BIN)/python -m pytest -q

demo: $(STAMP)
	$(BIN)/meniscus run scenes/droplet.toml --out out/droplet --frames 40
	$(BIN)/python -m meniscus.analysis.snapshot out/droplet docs/images/droplet.png
	$(BIN)/meniscus render out/droplet --frames 40 --spp 32
	cp out/droplet/render/00040.png docs/images/droplet_render.png

validate: $(STAMP)
	$(BIN)/python validation/resting_column.py 2.0
	$(BIN)/python validation/dam_break.py
	$(BIN)/python validation/fig2_sweep.py
	$(BIN)/python validation/surface_energy.py
	$(BIN)/python -m validation.sessile_drop
	$(BIN)/python validation/cube_to_sphere.py 60
	$(BIN)/python -m validation.rayleigh 60

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_droplet.py
	$(BIN)/meniscus bench --max-triangles 100000

clean:
	rm -rf $(VENV) out .pytest_cache
