# Two entry points for a fresh clone with nothing installed but Python 3.11:
#   make run   installs everything into .venv and runs the main job: the Quiz domain's figures, then the
#              paper's experiment (hmarl reproduce: Figure 2 and the +27 % / +8 %, into runs/reproduce__{time})
#   make test  installs everything into .venv and runs the test suite (lint, types, tests)
#   make check the fast lane: lint, types and every test not marked slow (a test is slow past 10 s alone)
#   make install  only installs (the README's first look starts from it)
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
EXTRAS := $(VENV)/.installed-extras

.PHONY: install run test check lint bench clean chromium

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	# -qq: errors only. pip warns about every configured package index it cannot read (some machines configure
	# local ones that are absent); nothing of the project's warns, and an error still shows and stops the install.
	$(BIN)/python -m pip install -qq --upgrade pip
	# The CPU build first: a plain torch requirement would otherwise pull a multi-GB CUDA build.
	$(BIN)/python -m pip install -qq torch==2.13.0
	$(BIN)/python -m pip install -qq -e '.[dev]'
	touch $(STAMP)

# The optional extras, so that the tests exercise them: Ray (--ray), PettingZoo and the browser study (web).
# make run needs none of them.
$(EXTRAS): $(STAMP)
	$(BIN)/python -m pip install -qq -e '.[dev,ray,pettingzoo,web]'
	touch $(EXTRAS)

install: $(STAMP)

run: $(STAMP)
	$(BIN)/hmarl domain stats configs/domains/quiz.yaml
	$(BIN)/hmarl reproduce

lint: $(EXTRAS)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

# The browser test drives Debian's chromium (Playwright's own browser download is not reachable here): installed
# when it is missing and this is root (as CI is); elsewhere the test is skipped with a line naming the package.
chromium:
	@command -v chromium >/dev/null 2>&1 || [ "$$(id -u)" != 0 ] || \
		(apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null)

test: lint chromium
	$(BIN)/python -m pytest -n auto

check: lint
	$(BIN)/python -m pytest -n auto -m "not slow"

# Stable-Baselines3 (the `bench` extra) for the Taxi rows against its DQN; without it they are skipped.
bench: $(STAMP)
	$(BIN)/python -m pip install -qq -e '.[bench]'
	$(BIN)/python scripts/bench.py

clean:
	rm -rf $(VENV)
