# Bootstraps .venv on first use, then runs the main job or the checks.
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# The exact versions installed here; pyproject.toml holds the ranges users install within.
CONSTRAINTS := constraints.txt

.PHONY: run test test-fast lint typecheck pytest docs docs-serve bench clean

# torch first and alone, so its pinned build (CPU where a local wheel is offered) is settled
# before anything that depends on it is resolved.
$(STAMP): pyproject.toml $(CONSTRAINTS)
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -c $(CONSTRAINTS) torch
	$(PY) -m pip install --quiet -c $(CONSTRAINTS) -e '.[dev,docs]'
	touch $(STAMP)

# --overwrite: each `make run` trains afresh, replacing the previous runs/fetch-reach (train
# refuses an --out that holds a run without it; use --resume to continue one instead).
run: $(STAMP)
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(VENV)/bin/hindsight train --preset fetch-reach --overwrite \
		--out runs/fetch-reach
	$(VENV)/bin/hindsight eval runs/fetch-reach --episodes 100

lint: $(STAMP)
	$(VENV)/bin/ruff check hindsight tests benchmarks examples
	$(VENV)/bin/ruff format --check hindsight tests benchmarks examples

typecheck: $(STAMP)
	$(VENV)/bin/mypy

pytest: $(STAMP)
	$(VENV)/bin/pytest -q

test: lint typecheck pytest

# The development tier: everything except the slow and learning tests (README, "Tests").
test-fast: $(STAMP)
	$(VENV)/bin/pytest -q -m "not slow and not learning"

# The documentation site, into site/ (--strict: a broken link or reference fails the build).
docs: $(STAMP)
	$(VENV)/bin/mkdocs build --strict

docs-serve: $(STAMP)
	$(VENV)/bin/mkdocs serve

clean:
	rm -rf $(VENV) runs site
