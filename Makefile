# Two commands for a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
TEST_STAMP := $(VENV)/.installed-test

.PHONY: demo test lint install clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip

# the hook files: the install writes parkrangers-gymnasium.pth from them
HOOK := envs/gymnasium_hook.py envs/build_hook.py

$(STAMP): pyproject.toml $(HOOK) | $(BIN)/python
	$(BIN)/pip install -q -e .
	touch $@

$(TEST_STAMP): pyproject.toml $(HOOK) | $(BIN)/python
	$(BIN)/pip install -q -e '.[test,dev]'
	touch $@ $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	mkdir -p recordings
	$(BIN)/parkrangers run scenes/wildlife_count.toml \
	    --record recordings/wildlife-count.rrd \
	    --report recordings/wildlife-count.report.json \
	    --plot recordings/wildlife-count.png

lint: $(TEST_STAMP)
	$(BIN)/ruff check planner envs execution tests scenes docs examples
	$(BIN)/lint-imports
	$(BIN)/mypy

test: lint
	$(BIN)/python -m pytest -n 2 -q; rc=$$?; if [ $$rc -eq 5 ]; then echo "no tests collected"; exit 1; fi; exit $$rc

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache .mypy_cache
