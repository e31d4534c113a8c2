# Two entry points that work on a fresh machine: `make demo` and `make test`.
# Both create .venv themselves (Python 3.11+).
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
OUT    := out

.PHONY: demo test setup setup-test reproduce bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip 'setuptools>=77' wheel  # wheel builds (tests/test_readme.py)

# core install (numpy, scipy, numba, matplotlib)
$(VENV)/.core: pyproject.toml | $(BIN)/python
	$(BIN)/pip install -q -e .
	touch $@

# everything the tests use, optional extras included, so that their tests run, not skip
$(VENV)/.all: pyproject.toml | $(BIN)/python
	$(BIN)/pip install -q -e '.[all]'
	touch $@ $(VENV)/.core

setup: $(VENV)/.core
setup-test: $(VENV)/.all

## demo: design a manipulator for the paper's Fig. 4 task, print it, draw it, export a URDF
demo: setup
	@mkdir -p $(OUT)
	$(BIN)/modarm design examples/paper-fig4.task --seed 1 -o $(OUT)/paper-fig4-design.json
	$(BIN)/modarm render $(OUT)/paper-fig4-design.json --point 2 -o $(OUT)/paper-fig4-design.png
	$(BIN)/modarm export $(OUT)/paper-fig4-design.json -o $(OUT)/paper-fig4-design.urdf
	@echo "results in $(OUT)/"

## test: the whole test suite, optional extras installed
test: setup-test
	$(BIN)/python -m pytest -q -n auto --dist loadfile

reproduce: setup
	$(BIN)/modarm reproduce

bench: setup-test
	for b in benchmarks/*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
