# Every target sets up .venv on first use (a fresh machine needs only Python 3.11 and pip).
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test test-fast lint bench clean setup models

setup: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/pyroswarm demo

test: $(STAMP)
	$(PY) -m pytest -q

# the suite without the tests marked slow (a few seconds each): for the edit-test loop, not for CI
test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not slow"

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests benchmarks examples tools
	$(VENV)/bin/ruff format --check src tests benchmarks examples tools
	$(PY) tools/typecheck.py

bench: $(STAMP)
	$(PY) benchmarks/bench_fire_fidelity.py
	$(PY) benchmarks/bench_fire_speed.py

# The shipped default predictors: one dataset, then Convex-NN-S and Convex-NN-SQ (each <= 10 min).
MODELS := src/pyroswarm/predict/models
models: $(STAMP)
	mkdir -p build $(MODELS)
	$(VENV)/bin/pyroswarm dataset --environments 75 --fires 8 --quench-variants 2 --seed 2026 --out build/train.npz
	$(VENV)/bin/pyroswarm train --model s --data build/train.npz --seed 0 --time-budget 540 --out $(MODELS)/convex_nn_s.pt
	$(VENV)/bin/pyroswarm train --model sq --data build/train.npz --seed 0 --time-budget 540 --out $(MODELS)/convex_nn_sq.pt

clean:
	rm -rf $(VENV) build src/*.egg-info .pytest_cache
