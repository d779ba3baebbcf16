# Two commands do all set-up on a fresh machine:
#   make book   builds the executed book and prints the path of its index.html
#   make test   runs the whole test suite (including a full offline book build)
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
MATHJAX_VERSION := 3.2.2
MATHJAX := book/_mathjax/tex-svg-full.js
BOOK_HTML := book/_build/html/index.html
PYTEST_ARGS ?=

.PHONY: all book test browser bench check ablation seeds mutate lint clean distclean

all: test

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e ".[test,book,deep]"
	touch $(STAMP)

# MathJax 3 from the npm registry, served by the book itself (no CDN at read time).
$(MATHJAX):
	mkdir -p build/npm book/_mathjax
	npm install --silent --no-audit --no-fund --prefix build/npm mathjax@$(MATHJAX_VERSION)
	cp build/npm/node_modules/mathjax/es5/tex-svg-full.js $@

book: $(STAMP) $(MATHJAX)
	$(BIN)/jupyter-book build book -W -n --keep-going
	@echo "The book: $(abspath $(BOOK_HTML))"

# Chromium for tests/test_browser.py, from Debian's packages (a browser that downloads its
# own build does not run on these machines); RLREF_CHROMIUM may name another binary.
browser:
	@test -n "$$RLREF_CHROMIUM" || command -v chromium >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "installing Chromium for the browser tests (apt-get install chromium)"; \
	    export DEBIAN_FRONTEND=noninteractive; \
	    apt-get install -y -q chromium >/dev/null 2>&1 || \
	      { apt-get update -q >/dev/null && apt-get install -y -q chromium >/dev/null; }; \
	  else \
	    echo "make test: the browser tests need Chromium: run 'sudo apt-get install chromium'," \
	      "or set RLREF_CHROMIUM to a Chromium binary" >&2; exit 1; \
	  fi; }

# The tests that read the built book share one build: --dist loadgroup sends them to one worker.
test: $(STAMP) $(MATHJAX) browser
	$(BIN)/python -m pytest -n 2 --dist loadgroup $(PYTEST_ARGS)

# Planning-at-scale benchmark (several minutes; not part of `make test`).
bench: $(STAMP)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e ".[bench,deep]"
	$(BIN)/python tests/bench_planning.py
	$(BIN)/python tests/bench_learning.py
	$(BIN)/python tests/bench_mcts.py
	$(BIN)/python tests/bench_deep.py

check: $(STAMP)
	$(BIN)/rlref check

# The Rainbow ablation the DQN chapter plots (35 training runs, about 10 minutes; not part of
# `make test`): rewrites book/data/rainbow_ablation.json (tools/rainbow_ablation.py).
ablation: $(STAMP)
	$(BIN)/python -m tools.rainbow_ablation

# Every theorem on the reference and every statistical test (marked `statistical`: each states
# its false-failure bound) under SEEDS fresh seeds. The default run checks each theorem on its
# fixed Hypothesis seed, in the book, and each statistical test on its fixed numpy seeds; here
# both are replaced by a fresh one per round (--hypothesis-seed, and RLREF_SEED, which offsets
# every seed of tests/seeds.py). A failure names its seed, which replays it with
#   RLREF_SEED=<seed> .venv/bin/python -m pytest -m 'fresh_seeds or statistical' --hypothesis-seed=<seed>
SEEDS ?= 20
seeds: $(STAMP)
	@failed=""; for i in $$(seq $(SEEDS)); do \
	  s=$$(od -An -N4 -tu4 /dev/urandom | tr -d ' '); \
	  echo "seed $$s ($$i of $(SEEDS))"; \
	  RLREF_SEED=$$s $(BIN)/python -m pytest -n 2 -q -p no:cacheprovider -m 'fresh_seeds or statistical' \
	    --hypothesis-seed=$$s $(PYTEST_ARGS) || failed="$$failed $$s"; \
	done; \
	if [ -n "$$failed" ]; then echo "make seeds: failures under the seeds$$failed" >&2; exit 1; fi; \
	echo "make seeds: $(SEEDS) seeds, no failure"

# Mutation testing of reference/ with cosmic-ray, against the theorems and against the tests
# (not part of `make test`; see README.md for what a run costs). A subset, e.g.:
#   make mutate MUTATE_MODULES="reference/bellman.py reference/exploration.py" MUTATE_SAMPLE=30
# Variables: MUTATE_MODULES, MUTATE_SUITES (theorems tests), MUTATE_SAMPLE (a count or a
# fraction per module), MUTATE_SEED, MUTATE_EXAMPLES, MUTATE_TIME_LIMIT, MUTATE_AFTER_THEOREMS
# (1: the tests run only what the theorems left alive), MUTATE_SKIP_EQUIVALENTS (1: nor the
# listed equivalents, which the tests then do not check), MUTATE_JOBS (modules run at once);
# MUTATE_ARGS=--resume goes on with an interrupted run ("--resume --recheck-survivors": only
# what survived runs again). The report: build/mutate/report.md (see tools/mutate).
MUTATE_ARGS ?=
mutate: $(STAMP)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e ".[mutate]"
	MUTATE_MODULES="$(MUTATE_MODULES)" MUTATE_SUITES="$(MUTATE_SUITES)" MUTATE_SAMPLE="$(MUTATE_SAMPLE)" \
	MUTATE_SEED="$(MUTATE_SEED)" MUTATE_EXAMPLES="$(MUTATE_EXAMPLES)" MUTATE_TIME_LIMIT="$(MUTATE_TIME_LIMIT)" \
	MUTATE_AFTER_THEOREMS="$(MUTATE_AFTER_THEOREMS)" MUTATE_JOBS="$(MUTATE_JOBS)" \
	MUTATE_SKIP_EQUIVALENTS="$(MUTATE_SKIP_EQUIVALENTS)" \
	$(BIN)/python -m tools.mutate $(MUTATE_ARGS)

lint: $(STAMP)
	$(BIN)/ruff check reference theory tests book/_ext tools
	$(BIN)/mypy

clean:
	rm -rf book/_build build .pytest_cache .hypothesis

distclean: clean
	rm -rf $(VENV) book/_mathjax
