# The two commands of a fresh clone:
#   make demo   installs (virtual environment in .venv) and runs the main job into out/
#   make test   installs and passes the tests (what CI runs, through .ci/run)
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.pendulab-installed

.PHONY: demo test install system-deps lint bench docs gallery rig-picture clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	# numba's cache, filled once here: the tests and the first run load the kernels (~1 s)
	$(BIN)/python -m pendulab.warmup
	touch $(STAMP)

install: $(STAMP)

# system libraries for off-screen rendering (Mesa EGL) and the report test (Chromium)
system-deps:
	sh .ci/system-deps.sh

demo: $(STAMP) system-deps
	MUJOCO_GL=egl $(BIN)/pendulab demo -o out

# the tests include the docs build (tests/test_docs_site.py: mkdocs build --strict) and the
# example notebooks (tests/test_notebooks.py)
test: $(STAMP) system-deps
	$(BIN)/ruff check .
	MUJOCO_GL=egl $(BIN)/pytest -q -m "not slow" -p no:cacheprovider
	$(BIN)/pendulab --no-progress validate --check

lint: $(STAMP)
	$(BIN)/ruff check .

bench: $(STAMP)
	$(BIN)/python benchmarks/reference_speed.py
	$(BIN)/python benchmarks/engines_speed.py
	$(BIN)/python benchmarks/sweep_speed.py

# the documentation site into site/ (mkdocs.yml; a warning is an error)
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

# the gallery's figures (docs/gallery/*.png, from the scenarios: minutes) and the README's
# picture of the rig (docs/images/rig.png, one MuJoCo frame); both are checked in
gallery: $(STAMP)
	MUJOCO_GL=egl $(BIN)/python docs/hooks/gallery.py

rig-picture: $(STAMP)
	MUJOCO_GL=egl $(BIN)/python docs/hooks/rig_picture.py

clean:
	rm -rf out build site .cache *.egg-info .pytest_cache .ruff_cache
	find . -path ./$(VENV) -prune -o -name '__pycache__' -type d -print | xargs rm -rf
