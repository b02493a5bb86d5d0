# intentguide — the two commands a new user runs: `make demo` and `make test`.
PY ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= out/demo

.PHONY: demo test test-slow bench lint schemas clean

$(BIN)/python:
	@command -v $(PY) >/dev/null 2>&1 || { echo "python3.11 is required (set PY=...)"; exit 1; }
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -q -e ".[test,dev]"
	@touch $(STAMP)

demo: $(STAMP)
	$(BIN)/intentguide plan --scenario default --out $(OUT)

test: $(STAMP)
	@$(BIN)/python -m pytest; rc=$$?; if [ $$rc -eq 5 ]; then echo "no tests collected"; exit 1; fi; exit $$rc

test-slow: $(STAMP)
	$(BIN)/python -m pytest -m slow

bench: $(STAMP)
	OMP_NUM_THREADS=1 $(BIN)/python benchmarks/bench_dynamics.py --record
	OMP_NUM_THREADS=1 $(BIN)/python benchmarks/bench_scp.py --record

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/mypy src/intentguide

schemas: $(STAMP)
	$(BIN)/python -c "from intentguide.schemas import export_json_schemas; export_json_schemas('docs/schemas')"

clean:
	rm -rf $(VENV) out .pytest_cache
