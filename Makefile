# The two commands of the README:
#   make reproduce   -- the main job (paper reproduction with its report under out/reproduce)
#   make test        -- the test suite
# Also (CI runs make docs; make test builds the docs and the wheel too, in tests/test_docs.py and test_wheel.py):
#   make docs        -- the docs site into out/site, warnings as errors (mkdocs build --strict)
#   make wheel       -- dist/neurodob-*.whl, installed with its dependencies through the lock into a new venv
#                       (out/wheel-venv: minutes, about 2 GB) and smoke-tested there, outside the clone
# Each creates the virtual environment when it is missing and installs the project into it through
# the lock (constraints.txt: every package pinned exactly).
# For maintainers (not CI):
#   make lock          -- regenerate constraints.txt at the newest versions pyproject.toml allows
#   make test-latest   -- a fresh venv without the lock (.venv-latest) and the suite on those versions
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: reproduce test install bench clean lock test-latest docs wheel

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml constraints.txt
	$(BIN)/python -m pip install --quiet -c constraints.txt -e ".[test]"
	touch $(STAMP)

install: $(STAMP)

reproduce: $(STAMP)
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(BIN)/neurodob reproduce --out out/reproduce

test: $(STAMP)
	MUJOCO_GL=$${MUJOCO_GL:-egl} OMP_NUM_THREADS=1 $(BIN)/python -m pytest -q

docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/python -m mkdocs build --strict

WHEEL_VENV := out/wheel-venv
wheel: $(STAMP)
	rm -rf dist $(WHEEL_VENV)
	$(BIN)/python -m build --wheel --no-isolation --skip-dependency-check --outdir dist .
	$(PYTHON) -m venv $(WHEEL_VENV)
	$(WHEEL_VENV)/bin/python -m pip install --quiet -c constraints.txt dist/neurodob-*.whl
	cd $(WHEEL_VENV) && bin/neurodob --help > /dev/null
	cd $(WHEEL_VENV) && bin/python -c "import neurodob; neurodob.load_road; print('neurodob', neurodob.__version__, 'from', neurodob.__file__)"
	cd $(WHEEL_VENV) && ! bin/python -c "import tasks" 2> /dev/null
	@echo "wheel ok: dist/$$(ls dist)"

bench: $(STAMP)
	$(BIN)/neurodob bench

lock:
	PYTHON=$(PYTHON) tools/lock.sh constraints.txt

test-latest:
	PYTHON=$(PYTHON) tools/lock.sh --venv .venv-latest
	.venv-latest/bin/python -m pip freeze --exclude-editable > .venv-latest/versions.txt
	MUJOCO_GL=$${MUJOCO_GL:-egl} OMP_NUM_THREADS=1 .venv-latest/bin/python -m pytest -q

clean:
	rm -rf out
