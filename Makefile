# nsctrl: the README's two commands are `make sim` and `make test`.
PYTHON ?= python3
VENV   := .venv
VPY    := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
OUT    ?= results

.PHONY: all setup sim test derive check-generated docs-results docs-studies check-results schema build bench bench-quick example docs clean

all: test

$(STAMP): pyproject.toml
	@test -x $(VPY) || $(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install --quiet --disable-pip-version-check -e '.[derive,test]'
	@touch $(STAMP)

setup: $(STAMP)  ## the virtual environment with the derive and test extras

sim: $(STAMP)  ## run the chapter's scenario, both controllers, figures in $(OUT)/
	$(VPY) -m nsctrl.sim paper --out $(OUT)

TEST_JOBS ?= logical
test: $(STAMP)  ## the whole test suite (slow tests included), one worker per core (TEST_JOBS=0: serially, in one process)
	$(VPY) -m nsctrl.build >/dev/null  # the shipped libraries first, on every core (a no-op when cached)
	$(VPY) -m pytest -q -n $(TEST_JOBS) --dist loadgroup

derive: $(STAMP)  ## regenerate generated/ from derive/ (SymPy -> CasADi C)
	PYTHONHASHSEED=0 $(VPY) -m derive --out generated

check-generated: $(STAMP)  ## regenerate into a temporary directory; fail on any difference
	@tmp=$$(mktemp -d) && PYTHONHASHSEED=0 $(VPY) -m derive --out $$tmp >/dev/null && \
	  diff -r -x __pycache__ generated $$tmp && rm -rf $$tmp && echo "generated/ is up to date"

docs-results: $(STAMP)  ## write the measured-results blocks of README.md and docs/ from fresh runs
	$(VPY) -m docsgen

docs-studies: $(STAMP)  ## run the shipped studies anew (minutes): their tables in docs/data, figures, and the blocks
	$(VPY) -m docsgen --studies

check-results: $(STAMP)  ## compare those blocks with fresh runs (to their printed digits); fail on any difference
	$(VPY) -m docsgen --check

schema: $(STAMP)  ## the JSON Schemas of robot, scenario and study files (nsctrl/schema/*.json)
	$(VPY) -m nsctrl.schema

build: $(STAMP)  ## compile the generated libraries of every n into the cache
	$(VPY) -m nsctrl.build

bench: $(STAMP)  ## benchmarks (installs the bench extra: mujoco)
	$(VPY) -m pip install --quiet --disable-pip-version-check -e '.[derive,test,bench]'
	$(VPY) -m benchmarks
	$(VPY) -m benchmarks.franka --seconds 60 --out bench-results/franka.json  # docs/franka.md

bench-quick: $(STAMP)  ## the bench's smoke run (CI: its code exercised, its numbers not judged)
	$(VPY) -m benchmarks --quick --no-profile --out bench-results/quick.json --plot bench-results/quick.png

docs: $(STAMP)  ## the documentation site in build/site (mkdocs, warnings are errors)
	NO_MKDOCS_2_WARNING=1 $(VPY) -m mkdocs build --strict

example: $(STAMP)  ## the generated controller in a plain C control loop
	$(MAKE) -C examples run

clean:
	rm -rf $(OUT) build dist *.egg-info examples/bin .pytest_cache
