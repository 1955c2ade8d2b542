# Set-up and the two main jobs. `make demo` and `make test` each run the set-up first.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup demo test lint bench clean

setup: $(STAMP)

$(STAMP): requirements.txt requirements-dev.txt setup.py
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV) || python3 -m venv $(VENV)
	$(BIN)/python -m pip install --quiet -r requirements-dev.txt
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation --use-pep517 -e .
	touch $(STAMP)

demo: setup
	$(BIN)/nav-subgoal demo

test: setup
	$(BIN)/ruff check nav_subgoal test launch benchmarks setup.py
	$(BIN)/python -m pytest -q -n 2 test

bench: setup
	$(BIN)/python benchmarks/bench_planner.py

clean:
	rm -rf $(VENV) build install log *.egg-info
