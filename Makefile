# Two entry points that work on a fresh machine: `make demo` and `make test`.
# Both create .venv themselves (Python 3.11+).
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
OUT    := out

.PHONY: demo test setup setup-test reproduce bench clean

# pip without its version check and without compiling every installed module to bytecode
# at install time (Python compiles what it imports, once): most of a fresh install's time
PIP    := $(BIN)/python -m pip --disable-pip-version-check
PIP_INSTALL := $(PIP) install -q --no-compile

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

# core install (numpy, scipy, numba, matplotlib)
$(VENV)/.core: pyproject.toml | $(BIN)/python
	$(PIP_INSTALL) -e .
	touch $@

# everything the tests use, optional extras included, so that their tests run, not skip;
# setuptools and wheel: tests/test_readme.py builds the wheel without build isolation
$(VENV)/.all: pyproject.toml | $(BIN)/python
	$(PIP_INSTALL) --upgrade pip 'setuptools>=77' wheel
	$(PIP_INSTALL) -e '.[all]'
	touch $@ $(VENV)/.core

setup: $(VENV)/.core
setup-test: $(VENV)/.all
	@# the 3-D view's tests load its page in headless Chromium (Debian's package)
	@command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1 || \
	  if command -v apt-get >/dev/null 2>&1 && [ "$$(id -u)" = 0 ]; then \
	    echo "installing chromium for the 3-D view's browser tests (apt-get)"; \
	    export DEBIAN_FRONTEND=noninteractive; \
	    apt-get install -y -q chromium >/dev/null 2>&1 || \
	      { apt-get update -q >/dev/null && apt-get install -y -q chromium >/dev/null; } || \
	      echo "WARNING: apt-get could not install chromium: the browser tests will be skipped"; \
	  else \
	    echo "WARNING: no chromium and no apt-get as root: the 3-D view's browser tests will be skipped (install chromium)"; \
	  fi

## demo: design a manipulator for the paper's Fig. 4 task, print it, draw it, export a URDF
demo: setup
	@mkdir -p $(OUT)
	$(BIN)/modarm design examples/paper-fig4.task --seed 1 -o $(OUT)/paper-fig4-design.json
	$(BIN)/modarm render $(OUT)/paper-fig4-design.json --point 2 -o $(OUT)/paper-fig4-design.png
	$(BIN)/modarm export $(OUT)/paper-fig4-design.json -o $(OUT)/paper-fig4-design.urdf
	@echo "results in $(OUT)/"

## test: the whole test suite, optional extras installed
## (one numba cache for the whole run, also the README's wheel install's: tests/test_readme.py;
## the 15 slowest tests are listed at the end: where the suite's time goes)
test: setup-test
	NUMBA_CACHE_DIR=$(CURDIR)/$(VENV)/numba-cache $(BIN)/python -m pytest -q -n auto --dist loadgroup --no-loadscope-reorder --durations=15

reproduce: setup
	$(BIN)/modarm reproduce

## bench: every benchmark with --record, then benchmarks/RESULTS.md and the README's tables
## from the records (BASELINE=DIR: a checkout of the previous code, for the ratios;
## demo_time.py times `make demo` on a fresh clone (about a minute, wheels from the registry);
## CI_TIME=1 also times .ci/run on a fresh clone, about 12 minutes; TIMOR_GA=1 reruns timor's
## GA beside modarm in benchmarks/cobra.py, about 50 minutes, else its last record is kept;
## cobra.py checks the exported solutions with timor's checker when MODARM_TIMOR_PYTHON is set)
BASELINE ?=
CI_TIME ?=
TIMOR_GA ?=
bench: setup-test
	$(BIN)/python benchmarks/kinematics.py --record
	$(BIN)/python benchmarks/geometry.py --record
	$(BIN)/python benchmarks/design.py --record $(if $(BASELINE),--baseline $(BASELINE))
	$(BIN)/python benchmarks/design.py --search fast --record $(if $(BASELINE),--baseline $(BASELINE))
	$(BIN)/python benchmarks/ftdesign.py --record $(if $(BASELINE),--baseline $(BASELINE))
	$(BIN)/python benchmarks/ftdesign.py --ft-margin 0.06 --seeds 1-5 --record
	$(BIN)/python benchmarks/ftws.py --record $(if $(BASELINE),--baseline $(BASELINE))
	$(BIN)/python benchmarks/ftws.py --certify --record
	$(BIN)/python benchmarks/trajectory.py --record $(if $(BASELINE),--baseline $(BASELINE))
	$(BIN)/python benchmarks/scale.py --record
	$(BIN)/python benchmarks/first_run.py --record
	$(BIN)/python benchmarks/demo_time.py --record
	$(if $(CI_TIME),$(BIN)/python benchmarks/ci_time.py --record)
	$(BIN)/python benchmarks/reproduce.py --record
	$(BIN)/python benchmarks/certify.py --record
	$(BIN)/python benchmarks/physical.py --chains 6 --repeat 3 --record
	$(BIN)/python benchmarks/fuzz.py --record
	$(BIN)/python benchmarks/cobra.py --record $(if $(TIMOR_GA),,--no-timor-ga)
	$(BIN)/python benchmarks/cobra.py --task PTP_3 --seeds 1-3 --no-timor-ga --record
	$(BIN)/python benchmarks/results.py

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
