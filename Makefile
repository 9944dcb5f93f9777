# The two set-up commands of the README: `make demo` and `make test`. Each creates the virtual
# environment in .venv when it is missing (or older than pyproject.toml or the compiled step's
# sources) and installs the project:
# `make demo` what a run needs, `make test` that and the test tools (the dev extras).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.tskill-installed
DEV_STAMP := $(VENV)/.tskill-dev-installed

.PHONY: demo test lint install clean

# the compiled control step is built by the install (about 2 minutes): reinstall when its
# sources change; the dev install builds once and covers the runtime install too
NATIVE := CMakeLists.txt $(wildcard tactile_dsl/*/native_*.cpp tactile_dsl/*/native_*.hpp)

$(STAMP): pyproject.toml $(NATIVE)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e .
	touch $(STAMP)

$(DEV_STAMP): pyproject.toml $(NATIVE)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP) $(DEV_STAMP)

install: $(DEV_STAMP)

## The main job: run the unscrew skill on the simulated Panda, headless; the run record
## (summary.json, plot.png, recording.tsrec) lands in runs/unscrew/.
demo: $(STAMP)
	$(BIN)/tskill validate skills/*.yaml
	$(BIN)/tskill run skills/unscrew.yaml --out runs/unscrew

lint: $(DEV_STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

## The tests (CI runs exactly this): lint, types, then pytest.
test: lint
	$(BIN)/python -m pytest

clean:
	rm -rf $(VENV) .mypy_cache .ruff_cache .pytest_cache .hypothesis
