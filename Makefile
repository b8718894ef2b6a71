# The README's two commands: `make book` (the book at PROFILE, default `default`) and `make test`.
# Both create .venv from environment.lock first when it is missing or out of date.
PROFILE ?= default
SEED ?= 0
SEEDS ?= 0 1 2
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: setup book notebooks seeds html test lint unit rebuild reader model lock clean

setup: $(STAMP)

$(STAMP): environment.lock pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --require-hashes --no-deps -r environment.lock
	$(PY) -m pip install --quiet --no-deps --no-build-isolation -e .
	$(PY) -m ipykernel install --sys-prefix --name lfpid --display-name "lfpid (.venv)" >/dev/null
	touch $@

notebooks: setup
	$(PY) -m lfpid.book --profile $(PROFILE) --seed $(SEED)

html: setup
	$(VENV)/bin/jupyter-book build . --toc book/_toc.yml -W -n --keep-going

book: notebooks
	$(MAKE) html

# The whole pipeline once per seed of SEEDS (each resumable); the book shows the first seed's
# chapters and, on its page "Across pipeline seeds", the ledger of every seed.
seeds: setup
	$(PY) -m lfpid.book --profile $(PROFILE) --seeds $(SEEDS)
	$(MAKE) html

# ruff with stable-baselines3's rule set and a complexity cap (pyproject.toml)
lint: setup
	$(VENV)/bin/ruff check lfpid tests notebooks reader

unit: setup
	$(PY) -m pytest tests

test: lint unit
	$(MAKE) seeds PROFILE=smoke SEEDS="0 1"
	$(MAKE) rebuild PROFILE=smoke SEED=0
	$(MAKE) reader

# PROFILE's seed SEED built again from empty artifacts and an empty numba cache, as a fresh clone
# builds it: its claims ledger must equal the first build's, wall-clock figures apart.
rebuild: setup
	$(PY) -m lfpid.book.rebuild --profile $(PROFILE) --seed $(SEED)

# The built book read in headless Chromium: pages, figures, error outputs, internal links.
reader: setup
	$(PY) -m pytest reader

# The model `lfpid tune` uses without --model (lfpid/data): chapter 11's choice on its validation
# zoo, exported from the book's artifacts at PROFILE and SEED with its provenance and sha256.
model: setup
	$(PY) -m lfpid.shipped --profile $(PROFILE) --seed $(SEED)

# Regenerate environment.lock from requirements.in (fully pinned, hashed). torch is the CPU
# build that lies in /opt/wheels on these machines (pip's find-links), hence its +cpu pin.
lock:
	$(PY) -m piptools compile --generate-hashes --allow-unsafe --strip-extras --no-emit-index-url \
	  --no-emit-find-links -o environment.lock requirements.in

clean:
	rm -rf _build .build book/executed
