# The two commands of the README: `make book` and `make test`.
# Both create the local virtual environment from environment.txt on first use;
# `make test` also installs Debian's chromium for the browser test of the site.
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
CHROMIUM := /usr/bin/chromium
# Small matrices everywhere: one BLAS thread avoids oversubscribing the two cores.
export OPENBLAS_NUM_THREADS := 1
# flatnr's cache of generated code stays in the checkout (README: the cache).
export FLATNR_CACHE ?= $(CURDIR)/_build/flatnr-cache
SUDO := $(if $(filter 0,$(shell id -u)),,sudo)
# What `make test` keeps of nbval's run for its book build: a jupyter-cache of the
# executed notebooks and the build configuration that reads it.
EXECUTED := _build/executed

.PHONY: book test nbval unit unit-and-notebooks other-notebooks half-of-notebooks \
	other-half rendered-book packaging browser unit-beside-browser

# --no-compile: Python writes the bytecode of the modules it imports on first use instead of
# pip compiling every installed file (about 45 s of CPU less; the first imports take ~7 s more).
$(STAMP): environment.txt pyproject.toml
	python3 -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-compile \
		-r environment.txt
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	touch $(STAMP)

$(CHROMIUM):
	$(SUDO) apt-get update -qq
	DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq chromium

# Strict build, warnings are errors. Every notebook is executed first, once, under nbval
# in two processes side by side (one per core), and the build renders what they stored
# (see `test`); `jupyter-book build .` alone would execute them itself, one by one.
book: $(STAMP)
	rm -rf $(EXECUTED)
	$(MAKE) --no-print-directory -j2 --output-sync=target half-of-notebooks other-half
	$(BIN)/python -c "$$CACHE_CONFIG" $(EXECUTED)
	$(BIN)/jupyter-book build . --config $(EXECUTED)/_config.yml --all -W -n --keep-going

nbval: $(STAMP)
	$(BIN)/python -m pytest --nbval-lax --nbval-current-env notebooks

unit: $(STAMP)
	$(BIN)/python -m pytest tests --ignore=tests/browser

# nbval that also stores every notebook whose cells all passed, with its outputs, in the
# jupyter-cache $(EXECUTED)/cache (notebooks/conftest.py). The cell timeout is the
# book's (execute: timeout in _config.yml).
NBVAL := --nbval-lax --nbval-current-env --nbval-cell-timeout=300 \
	--nbval-jupyter-cache=$(EXECUTED)/cache
# make test runs two pytest processes side by side, one per core: the unit tests with
# the notebooks below, and the other notebooks. Move notebooks between the two to keep
# them about equally long (the durations are printed at the end of each).
BESIDE_UNIT := notebooks/09_performance.ipynb notebooks/05_equivalence.ipynb
OTHER_NOTEBOOKS := $(filter-out $(BESIDE_UNIT),$(sort $(wildcard notebooks/*.ipynb)))
# A core is free beside the strict build (the packaging test beside it is shorter) and
# beside the browser test: these unit tests run there instead of beside the notebooks,
# from a cache of generated code the notebooks have filled. Move files between the
# three lists to keep each stage's two processes about equally long.
UNIT_BESIDE_BUILD := tests/test_kernels.py tests/test_figures.py
UNIT_BESIDE_BROWSER := tests/test_tracking_error.py tests/test_safety.py tests/test_barriers.py \
	tests/test_real_conditions.py tests/test_control_systems.py
# The property tests replay the same examples every run, fewer of them (tests/conftest.py).
HYPOTHESIS := --hypothesis-profile=ci

# make book splits the notebooks into two halves of about equal length.
HALF := notebooks/16_errata.ipynb notebooks/05_equivalence.ipynb notebooks/03_root_loci.ipynb \
	notebooks/01_nr_background.ipynb notebooks/02_flatness.ipynb
OTHER_HALF := $(filter-out $(HALF),$(sort $(wildcard notebooks/*.ipynb)))

half-of-notebooks: $(STAMP)
	$(BIN)/python -m pytest $(NBVAL) $(HALF)

other-half: $(STAMP)
	$(BIN)/python -m pytest $(NBVAL) $(OTHER_HALF)

unit-and-notebooks: $(STAMP)
	$(BIN)/python -m pytest tests --ignore=tests/browser --ignore=tests/test_packaging.py \
		$(addprefix --ignore=,$(UNIT_BESIDE_BUILD) $(UNIT_BESIDE_BROWSER)) $(HYPOTHESIS) \
		$(NBVAL) $(BESIDE_UNIT) --durations=5

other-notebooks: $(STAMP)
	$(BIN)/python -m pytest $(NBVAL) $(OTHER_NOTEBOOKS) --durations=5

# _config.yml with execution `cache` (the outputs nbval stored) instead of `force`, written
# to $(EXECUTED)/_config.yml; local extensions resolve from the config file's folder,
# so their paths become absolute.
define CACHE_CONFIG
import os, sys, yaml
executed = sys.argv[1]
os.makedirs(executed, exist_ok=True)
with open("_config.yml", encoding="utf-8") as source:
    config = yaml.safe_load(source)
config["execute"].update(execute_notebooks="cache", cache=os.path.abspath(f"{executed}/cache"))
extensions = config.get("sphinx", {}).get("local_extensions", {})
extensions.update({name: os.path.abspath(path) for name, path in extensions.items()})
with open(f"{executed}/_config.yml", "w", encoding="utf-8") as target:
    yaml.safe_dump(config, target, allow_unicode=True, sort_keys=False)
endef
export CACHE_CONFIG

# Each notebook is executed once, by nbval; the strict build then renders the outputs nbval
# stored instead of executing the notebooks again, and the browser test opens that site.
# The unit tests run beside nbval (two processes, see BESIDE_UNIT), beside the build and
# beside the browser test (UNIT_BESIDE_BUILD, UNIT_BESIDE_BROWSER), the output of each
# printed whole when it ends; a step that fails stops the run before the next one.
test: $(STAMP) $(CHROMIUM)
	$(BIN)/ruff check flatnr tests notebooks/conftest.py
	rm -rf $(EXECUTED)
	$(MAKE) --no-print-directory -j2 --output-sync=target unit-and-notebooks other-notebooks
	$(MAKE) --no-print-directory -j2 --output-sync=target rendered-book packaging
	$(MAKE) --no-print-directory -j2 --output-sync=target browser unit-beside-browser

# The strict build of what nbval stored, beside the packaging test (a clean pip install in
# a new virtual environment) and the unit tests of UNIT_BESIDE_BUILD.
rendered-book: $(STAMP)
	$(BIN)/python -c "$$CACHE_CONFIG" $(EXECUTED)
	$(BIN)/jupyter-book build . --config $(EXECUTED)/_config.yml --all -W -n --keep-going

packaging: $(STAMP)
	$(BIN)/python -m pytest tests/test_packaging.py $(UNIT_BESIDE_BUILD) $(HYPOTHESIS) --durations=5

browser: $(STAMP) $(CHROMIUM)
	$(BIN)/python -m pytest tests/browser

unit-beside-browser: $(STAMP)
	$(BIN)/python -m pytest $(UNIT_BESIDE_BROWSER) $(HYPOTHESIS) --durations=5
