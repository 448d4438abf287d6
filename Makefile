# softfix: `make demo` and `make test` set everything up themselves (a virtual environment in .venv).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
RUN    := runs/ring_hook
LINTED := softfix_cli tests benchmarks scenes docs

.PHONY: install lock demo test docs fuzz bench bench-planners bench-bounds bench-bands references crosscheck paper lint clean

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -c constraints.txt -e ".[dev,docs]"
	touch $(STAMP)

install: $(STAMP)

## Re-pin constraints.txt to the newest versions pyproject.toml allows (then run `make test`).
lock:
	rm -rf $(VENV).lock && $(PYTHON) -m venv $(VENV).lock
	$(VENV).lock/bin/python -m pip install --quiet -e ".[dev,docs]"
	grep '^#' constraints.txt > constraints.new
	$(VENV).lock/bin/python -m pip freeze --exclude-editable >> constraints.new
	mv constraints.new constraints.txt && rm -rf $(VENV).lock

## The main job on the ring-hook scene with a small budget: DEMO_STATES states checked per run, a work
## budget that gives the same numbers on any machine however busy (about 6 s of BIT* on an idle core of
## this 2-core machine; the baseline checks faster), the time limit only a cap (about 2-3 minutes on 2 cores).
DEMO_STATES ?= 120000
demo: $(STAMP)
	$(BIN)/softfix simulate configs/ring_hook.yaml --out $(RUN) --frames 10
	$(BIN)/softfix analyze --run $(RUN) --planner all --runs 2 --budget-states $(DEMO_STATES) --time-limit 60
	$(BIN)/softfix report --run $(RUN)
	@echo "demo report: $(RUN)/report/index.html"

## The linters (ruff check and format --check; mypy --strict on softfix_cli, configured in pyproject.toml;
## the layer check, tests/layers.py: each folder of softfix_cli imports only from those below it), then the
## suite, then the manual. (The suite runs before `make docs` regenerates docs/reference/, so that
## tests/test_docs_reference.py sees the committed pages and fails on stale ones.)
test: lint
	$(BIN)/pytest -q
	@$(MAKE) --no-print-directory docs

## The manual → site/: the config and command references generated from the code (docs/gen_reference.py
## → docs/reference/, committed), then MkDocs with --strict (a broken link, anchor or docstring fails).
## The docs tools are pyproject.toml's `docs` extra, installed with the rest by $(STAMP).
docs: $(STAMP)
	@$(BIN)/python docs/gen_reference.py
	@NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --quiet

## Property-based tests with many fresh random examples (a failure prints how to reproduce it).
fuzz: $(STAMP)
	HYPOTHESIS_PROFILE=fuzz $(BIN)/pytest -q tests/test_config_fuzz.py

## Rates, convergence to truths and stored references (5 untuned seeds, BENCH_STATES states checked per
## run: a work budget, the same bounds on any machine; BENCH_STATES=0 for 10 s runs instead), the chains,
## the starfish, issue 36's long runs (3 × 120 s of the fish), jobs 1 vs 2 scaling → benchmarks/RESULTS.md
## (~42 min: 2120 s before the chains' full pipeline, ~3 min, and the long runs, ~4 min, were added);
## then bench-planners (~6 min), bench-bounds (~16 min) and bench-bands (~4 min): ~68 min in all.
BENCH_STATES ?= 200000
bench: $(STAMP)
	BENCH_STATES=$(BENCH_STATES) $(BIN)/python benchmarks/bench.py
	@$(MAKE) --no-print-directory bench-planners
	@$(MAKE) --no-print-directory bench-bounds
	@$(MAKE) --no-print-directory bench-bands

## Every planner of the registry (the paper's two and OMPL's for comparison) alone in the same time
## budget, PLANNERS_SECONDS s (default 10) × PLANNERS_SEEDS seeds (default 3) on three scenes →
## benchmarks/planners.json and its section of RESULTS.md (~8 min on 2 cores).
bench-planners: $(STAMP)
	$(BIN)/python benchmarks/bench.py --planners

## Bands alone → benchmarks/bands.json, bands.png and their section of RESULTS.md: the validation band
## against its closed form and the hourglass band with 3-9 points against band_references.json (~5 min;
## `python benchmarks/bands.py --references` refreshes those first, ~15 min more).
bench-bands: $(STAMP)
	$(BIN)/python benchmarks/bands.py

## The certified lower bounds alone → benchmarks/bounds.json, bounds.png and their section of RESULTS.md:
## each scene's bound in its own process on one core, BOUND_TIME s each (default 60; ~15 min);
## BOUND_LONG=600 adds 600 s runs of the "600 s" column's scenes (~50 min more).
bench-bounds: $(STAMP)
	$(BIN)/python benchmarks/bounds.py

## The references that bench and paper judge against → benchmarks/references.json: long runs of both
## planners with seeds no table uses, then BIT* warm-started from the best path, two at a time (~65 min:
## 4 cold runs per key, the fish's of 180 s, the chains' of 120 s, the ring-hooks' 90 s, the paper's
## frames' 30 s, then 2 rounds of 2 runs half as long; the fish's also follow its drop). Refresh only on
## purpose; `KEYS=...` for some, e.g.
## KEYS="bench/fish_bowl bench/chain2 bench/chain4 bench/chain8 bench/chain12" (~41 min).
references: $(STAMP)
	$(BIN)/python benchmarks/references.py $(KEYS)

## Perturbation trials on every validation scene against its truth → docs/perturb/validation.md (~4 min).
crosscheck: $(STAMP)
	$(BIN)/python benchmarks/crosscheck.py

## The paper's evaluation at its scale → docs/paper/ (figures, summary.md; ~36 min on 2 cores); PAPER_SCALE=0.1
## for a quick look. Every task has a work budget of PAPER_STATES states (PAPER_STATES=0: 4 s time limits instead).
PAPER_STATES ?= 40000
paper: $(STAMP)
	PAPER_STATES=$(PAPER_STATES) $(BIN)/python benchmarks/paper.py

lint: $(STAMP)
	$(BIN)/ruff check $(LINTED)
	$(BIN)/ruff format --check $(LINTED)
	$(BIN)/mypy
	$(BIN)/python tests/layers.py

clean:
	rm -rf $(VENV) runs site .pytest_cache .mypy_cache
