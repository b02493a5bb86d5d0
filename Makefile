# intentguide — the two commands a new user runs: `make demo` and `make test`.
PY ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= out/demo

.PHONY: demo test test-slow test-browser console bench bench-serve lint schemas clean \
        train-waypointer evaluate-waypoints train-reasoner evaluate-reasoner evaluate-e2e

$(BIN)/python:
	@command -v $(PY) >/dev/null 2>&1 || { echo "python3.11 is required (set PY=...)"; exit 1; }
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -q -e ".[test,dev]"
	@touch $(STAMP)

demo: $(STAMP)
	$(BIN)/intentguide plan --scenario default --out $(OUT) --force

# The package's bytecode is compiled first, as pip does for an installed (non-editable)
# package: the suite starts many CLI processes, and where PYTHONDONTWRITEBYTECODE is set
# each would otherwise compile every module it imports (about 0.4 s a process).
test: $(STAMP)
	@$(BIN)/python -m compileall -q src
	@$(BIN)/python -m pytest -n 2 --dist loadfile; rc=$$?; if [ $$rc -eq 5 ]; then echo "no tests collected"; exit 1; fi; exit $$rc

test-slow: $(STAMP)
	$(BIN)/python -m pytest -m slow

# --- operator console: `make console`, then open http://127.0.0.1:8765/ ---
PORT ?= 8765
console: $(STAMP)
	$(BIN)/intentguide serve --host 127.0.0.1 --port $(PORT) --workers $(WORKERS)

# The headless-browser test of the console: Debian's chromium and chromium-driver (installed
# here when missing; no browser is ever downloaded by a tool), driven by selenium.
BROWSER_PKGS := chromium chromium-driver
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
test-browser: $(STAMP)
	@if ! command -v chromium >/dev/null 2>&1 || ! command -v chromedriver >/dev/null 2>&1; then \
	  $(SUDO) apt-get install -y $(BROWSER_PKGS) >/dev/null 2>&1 || \
	  { $(SUDO) apt-get update -q && $(SUDO) apt-get install -y -q $(BROWSER_PKGS); }; fi
	$(BIN)/python -m pytest -m browser tests/browser; rc=$$?; \
	  if [ $$rc -eq 5 ]; then echo "no browser test collected"; exit 1; fi; exit $$rc

bench: $(STAMP)
	OMP_NUM_THREADS=1 $(BIN)/python -m benchmarks.bench_dynamics --record
	OMP_NUM_THREADS=1 $(BIN)/python -m benchmarks.bench_scp --record

bench-serve: $(STAMP)
	OMP_NUM_THREADS=1 $(BIN)/python benchmarks/bench_serve.py --record

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/mypy src/intentguide

schemas: $(STAMP)
	$(BIN)/python -c "from intentguide.schemas import export_json_schemas; export_json_schemas('docs/schemas')"

# --- learned stages: regenerate data and retrain the shipped models (see docs/RESULTS.md) ---
MODELS := src/intentguide/assets/models
WORKERS ?= 2

# The waypointer learns from the paper's distribution and a broad one (chief orbit,
# r_koz and beta over wider ranges; scenario.sampling).
train-waypointer: $(STAMP)
	$(BIN)/intentguide datagen --count 50000 --seed 1 --out data/rollouts --workers $(WORKERS)
	$(BIN)/intentguide datagen --count 25000 --seed 3 --distribution broad \
	  --out data/rollouts-broad --workers $(WORKERS)
	$(BIN)/intentguide train-waypointer --data data/rollouts --data data/rollouts-broad \
	  --out $(MODELS)/waypointer-weighted --weighted --seed 0 --threads 1 & p1=$$!; \
	$(BIN)/intentguide train-waypointer --data data/rollouts --data data/rollouts-broad \
	  --out $(MODELS)/waypointer-unweighted --unweighted --seed 0 --threads 1 & p2=$$!; \
	wait $$p1; r1=$$?; wait $$p2; r2=$$?; [ $$r1 -eq 0 ] && [ $$r2 -eq 0 ]

evaluate-waypoints: $(STAMP)
	$(BIN)/intentguide evaluate waypoints --cases 500 --seed 777 --out out/eval-waypoints \
	  --workers $(WORKERS)

# The reasoning dataset is solved through the frozen, shipped neural waypointer; its prompts
# state the chief's argument of latitude (prompt layout 2). Training: both cores, 28 min.
train-reasoner: $(STAMP)
	$(BIN)/intentguide reasoning-data --scenarios 2500 --seed 2 --out data/reasoning \
	  --waypointer neural --workers $(WORKERS)
	$(BIN)/intentguide train-reasoner --data data/reasoning --out $(MODELS)/reasoner \
	  --threads 2 --max-steps 6841 --seed 0

evaluate-reasoner: $(STAMP)
	$(BIN)/intentguide evaluate reasoner --data data/reasoning --model $(MODELS)/reasoner \
	  --out out/eval-reasoner

evaluate-e2e: $(STAMP)
	$(BIN)/intentguide evaluate e2e --cases 500 --seed 8 --out out/eval-e2e --workers $(WORKERS)

clean:
	rm -rf $(VENV) out .pytest_cache
