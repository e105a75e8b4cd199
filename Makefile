# The two commands of the README:
#   make reproduce   -- the main job (paper reproduction with its report under out/reproduce)
#   make test        -- the test suite
# Each creates the virtual environment when it is missing and installs the project into it.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: reproduce test install bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml constraints.txt
	$(BIN)/python -m pip install --quiet -c constraints.txt torch
	$(BIN)/python -m pip install --quiet -c constraints.txt -e ".[test]"
	touch $(STAMP)

install: $(STAMP)

reproduce: $(STAMP)
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(BIN)/neurodob reproduce --out out/reproduce

test: $(STAMP)
	MUJOCO_GL=$${MUJOCO_GL:-egl} OMP_NUM_THREADS=1 $(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/neurodob bench

clean:
	rm -rf out
