# The two commands of the README: `make run` and `make test`. Both build .venv on first use.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: run test lint typecheck bench screenshot clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

# The real building floors beside the project, when they are there, are offered as worlds too.
MAPS ?= $(wildcard ../shared/data/ipa)

run: $(STAMP)
	$(BIN)/roomgraph serve $(if $(MAPS),--maps $(MAPS))

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

typecheck: $(STAMP)
	$(BIN)/mypy

test: lint typecheck
	$(BIN)/pytest

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_hough.py
	$(BIN)/python benchmarks/bench_explore.py
	$(BIN)/python benchmarks/bench_api.py
	$(BIN)/python benchmarks/bench_viewer.py

# The README's picture of the viewer, from the browser test.
screenshot: $(STAMP)
	ROOMGRAPH_UPDATE_SCREENSHOT=1 $(BIN)/pytest tests/web/test_browser.py

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
