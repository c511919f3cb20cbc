# The README's quick start: `make reproduce` (the main job) and `make test`.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= reproduce-out

.PHONY: reproduce test lint docs bench clean

$(BIN)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $@

reproduce: $(BIN)/.installed
	$(BIN)/hpamd reproduce --out $(OUT)

test: $(BIN)/.installed
	$(BIN)/python -m ruff check .
	$(BIN)/python -m pytest -q

docs: $(BIN)/.installed
	$(BIN)/hpamd reproduce --out $(OUT) --update-docs docs/REPRODUCTION.md

bench: $(BIN)/.installed
	$(BIN)/python benchmarks/run_all.py

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .ruff_cache
