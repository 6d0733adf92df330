# AutoPhoto: one venv (.venv) built from environment.txt; every target installs what it needs.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
OUT    ?= out/demo

export MUJOCO_GL ?= egl

.PHONY: install demo test test-fast browser lab lint notebooks docs mutants clean

install: $(STAMP)

# A no-op when neither the pins nor the package metadata changed.
$(STAMP): environment.txt pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r environment.txt
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	@touch $(STAMP)

# The main job: the shipped agent photographs a loft it never saw (pictures, map, meshcat replay).
# The loft and the start are those of the shipped Table II's episode that shows the agent's usual
# result there, not its best: among the episodes in lofts with the majority outcome, the one whose
# score gain is the median (autophoto.evaluation.capture.representative_start).
demo: install
	$(VENV)/bin/autophoto capture --family lofts --seed 2001 --start 63 --out $(OUT)

# The whole chain from nothing into ROOT (autophoto reproduce: data, aesthetic and VEN-like models,
# Table I, view banks, agent, imitation, Table II at 100 episodes a scene, the study, Table III, the
# aesthetics loss ablation),
# resumable: a done stage is skipped, a partial one resumed, a stale one refused. PLAN=1 only prints
# the stages, what ROOT holds already, their durations on our 2-core CPU and the total (about 15 h);
# ONLY="agent imitation" runs those stages only.
ROOT ?= runs/reproduce
PLAN ?=
ONLY ?=
.PHONY: reproduce
reproduce: install
	$(VENV)/bin/autophoto reproduce --root $(ROOT)$(if $(filter-out 0,$(PLAN)), --plan)$(if $(ONLY), --only $(ONLY))

# Lint, the unit tests, then every notebook under nbmake, all with the quick budgets.
test: install lint browser
	AUTOPHOTO_QUICK=1 $(PY) -m pytest -p no:nbmake tests/ -q
	AUTOPHOTO_QUICK=1 $(PY) -m pytest --nbmake --nbmake-kernel=python3 --nbmake-timeout=900 notebooks/ -q

test-fast: install
	AUTOPHOTO_QUICK=1 $(PY) -m pytest -p no:nbmake tests/ -q -m "not slow"

# JupyterLab on 127.0.0.1 only, opened on notebooks/ (also as root, as in a container);
# LAB_ARGS adds options, e.g. make lab LAB_ARGS="--port=8899 --no-browser".
LAB_ARGS ?=
# Headless chromium for the real-browser tests (tests/viz/test_replay_browser.py): installed with apt
# where it is missing and apt can run (as root); otherwise those tests say why they skip.
browser:
	@command -v chromium >/dev/null 2>&1 || { \
	  if command -v apt-get >/dev/null 2>&1 && [ "$$(id -u)" = 0 ]; then \
	    echo "installing chromium (apt) for the browser tests"; \
	    DEBIAN_FRONTEND=noninteractive apt-get update -qq && \
	    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null || \
	    echo "chromium could not be installed: the browser tests will skip"; \
	  else echo "no chromium and no apt as root: the browser tests will skip"; fi; }

lab: install
	$(VENV)/bin/jupyter lab --ip=127.0.0.1 --ServerApp.root_dir=notebooks $(if $(filter 0,$(shell id -u)),--allow-root) $(LAB_ARGS)

# Notebooks are built from notebooks/src/*.py (the source of truth, jupytext's percent format) by
# jupytext, without outputs: --update keeps the ids of the cells that did not change (rebuilding an
# unchanged source changes nothing), then nbconvert clears any outputs a saved run left in the .ipynb.
NB_METADATA := {"jupytext": null, "kernelspec": {"display_name": "Python 3", "language": "python", "name": "python3"}, "language_info": {"name": "python"}}
notebooks: install
	@for src in notebooks/src/*.py; do \
	  nb=notebooks/$$(basename $$src .py).ipynb; \
	  $(VENV)/bin/jupytext --quiet --to ipynb --update --update-metadata '$(NB_METADATA)' $$src -o $$nb && \
	  $(VENV)/bin/jupyter nbconvert --clear-output --inplace --log-level=WARN $$nb && echo "built $$nb" || exit 1; done

# The documentation site, built offline into docs/_build/site (tools/docs.py; open its index.html):
# the API reference (pdoc), every notebook executed as a page with its real budgets against the
# shipped artifacts (DOCS_QUICK=1: the quick ones, as make test runs them), the docs/ pages and the README (index.html);
# the full pages are also published into docs/notebooks/, which git keeps. A page newer than its
# source and the package is kept; DOCS_ARGS adds options, e.g. make docs DOCS_ARGS="--only 02"
# (or --api-only, --force).
DOCS_QUICK ?=
DOCS_ARGS ?=
docs: install
	$(PY) tools/docs.py $(if $(filter 1,$(DOCS_QUICK)),--quick) $(DOCS_ARGS)

# ruff (pyproject.toml [tool.ruff]: SLF001 private access, TID251 banned APIs), then the layers contract
# of pyproject.toml ([tool.importlinter]); make test runs it first.
lint: install
	$(VENV)/bin/ruff check autophoto tests tools
	$(VENV)/bin/lint-imports --no-cache

# Single mutations of the core logic, each in a temporary copy, against the tests that must catch
# them (tools/mutants.py; --list, --only NAME); fails if one is missed. Not part of `make test`.
mutants: install
	$(PY) tools/mutants.py

clean:
	rm -rf $(VENV) out .pytest_cache .ruff_cache .hypothesis *.egg-info
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
