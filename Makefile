# The two set-up commands of the README: `make run` and `make test`.  Each
# creates .venv from requirements.txt when it is missing or out of date.
VENV ?= .venv
PYTHON ?= python3
BIN := $(VENV)/bin
REQS := $(VENV)/.requirements-installed
STAMP := $(VENV)/.fullcar_sim-installed
SOURCES := $(shell find fullcar_sim config launch resource -type f -not -name '*.pyc') setup.py setup.cfg package.xml
PIP := $(BIN)/pip --disable-pip-version-check --quiet

.PHONY: run test lint soak bench clean

$(REQS): requirements.txt
	$(PYTHON) -m venv $(VENV)
	$(PIP) install -r requirements.txt
	touch $(REQS)

# A regular (not editable) install: the console scripts land in .venv/bin and
# config/ in .venv/share/fullcar_sim, as on a real install.
$(STAMP): $(REQS) $(SOURCES)
	$(PIP) install --no-deps --no-build-isolation --force-reinstall .
	rm -rf build *.egg-info
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/fullcar-sim study --output results $(ARGS)

test: $(STAMP)
	$(BIN)/python -m pytest $(ARGS)

# The gate CI runs before the tests: ruff (ruff.toml) over the package, bench/
# and test/, and mypy ([mypy] in setup.cfg) over the pure core.
lint: $(REQS)
	$(BIN)/ruff check fullcar_sim bench test launch examples setup.py
	$(BIN)/mypy

soak: $(STAMP)
	$(BIN)/python -m pytest -m slow $(ARGS)

clean:
	rm -rf $(VENV) build install log results

# bench/ is a package run from here, so it (and the nodes it starts) import
# this tree's fullcar_sim, the one just installed.
bench: $(STAMP)
	$(BIN)/python -m bench.run $(if $(QUICK),--quick) $(ARGS)
