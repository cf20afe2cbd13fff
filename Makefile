# kneebook: `make book` builds the site into book/_build/html, `make test` runs every test.
# Both create .venv on first use (Python >= 3.10) and reinstall requirements.txt whenever it changes.
#   make book CI=1     execute every chapter afresh (CI sets CI=true, which does the same)
#   make PYTHON=python3.12 book   choose the interpreter for a new .venv

PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.requirements-installed
# Execution mode for the chapters: cached locally, forced when CI is set (read by kneelib/viz/sphinx_ext.py).
EXECUTE := $(if $(CI),force,)

.PHONY: help venv book test lab clean distclean

help:
	@echo "make book   build the book into book/_build/html (every chapter executed; cached locally)"
	@echo "make test   run the tests and kneelib's doctests (KNEELIB_FAST=1: short simulations)"
	@echo "make budgets  site size, largest page and scenes against their budgets (BUILD=1: build times too, minutes)"
	@echo "make lab    open the chapters in JupyterLab (needs: $(PY) -m pip install jupyterlab jupytext)"
	@echo "make clean  remove the built site, scenes and execution cache; distclean also removes .venv"

venv: $(STAMP)

$(STAMP): requirements.txt pyproject.toml
	@if [ ! -x $(PY) ]; then \
	  $(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 10))' 2>/dev/null || { \
	    echo "error: kneebook needs Python >= 3.10; '$(PYTHON)' is $$($(PYTHON) --version 2>&1)." \
	         "Run e.g. 'make PYTHON=python3.11 $(MAKECMDGOALS)'." >&2; exit 1; }; \
	  echo "creating $(VENV) with $$($(PYTHON) --version)"; \
	  $(PYTHON) -m venv $(VENV); \
	fi
	$(PY) -m pip install --disable-pip-version-check -q -r requirements.txt
	$(PY) -m pip install --disable-pip-version-check -q --no-deps -e .
	@touch $(STAMP)

book: venv
	KNEELIB_EXECUTE=$(EXECUTE) $(VENV)/bin/jupyter-book build book -W -n --keep-going
	@echo "site: $(CURDIR)/book/_build/html/index.html"

test: venv
	KNEELIB_FAST=1 $(PY) -m pytest

.PHONY: budgets
budgets: venv
	$(PY) benchmarks/budgets.py $(if $(BUILD),--build,)

lab: venv
	@test -x $(VENV)/bin/jupyter-lab || { echo "run: $(PY) -m pip install jupyterlab jupytext" >&2; exit 1; }
	PYTHONPATH=$(CURDIR) $(VENV)/bin/jupyter-lab book

clean:
	rm -rf book/_build .pytest_cache

distclean: clean
	rm -rf $(VENV)
