# The README's quick start: `make reproduce` (the main job) and `make test`.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= reproduce-out

.PHONY: reproduce test test-quick lint docs bench native native-check crosscheck clean

$(BIN)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $@

reproduce: $(BIN)/.installed
	$(BIN)/hpamd reproduce --out $(OUT)

test: $(BIN)/.installed
	$(BIN)/python -m ruff check .
	$(BIN)/python -m pytest -q -n auto --dist loadfile

# The quick subset (about 2 minutes): everything but the end-to-end runs marked slow.
test-quick: $(BIN)/.installed
	$(BIN)/python -m ruff check .
	$(BIN)/python -m pytest -q -n auto --dist loadfile -m "not slow"

# The native FMUs' binaries for every platform, shipped in hpamd_fmu/binaries
# (zig from the ziglang package; a test rebuilds them and compares).
native: $(BIN)/.installed
	$(BIN)/python -m hpamd_fmu.native ship

# Every shipped binary rebuilt and compared byte for byte (the suite rebuilds linux64 only).
native-check: $(BIN)/.installed
	$(BIN)/python -m hpamd_fmu.native check

# The aarch64 and win64 binaries run under qemu-aarch64 and wine against the
# linux64 ones (Debian: qemu-user-static libc6-arm64-cross wine64); docs/FMU.md.
crosscheck: $(BIN)/.installed
	$(BIN)/python tests/hpamd_fmu/emulated_platforms.py

docs: $(BIN)/.installed
	$(BIN)/hpamd reproduce --out $(OUT) --update-docs docs/REPRODUCTION.md

bench: $(BIN)/.installed
	$(BIN)/python benchmarks/run_all.py

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .ruff_cache
