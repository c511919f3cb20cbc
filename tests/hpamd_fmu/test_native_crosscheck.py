"""The aarch64 and win64 binaries under emulation give the linux64 bits (make crosscheck)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

_SPEC = importlib.util.spec_from_file_location("emulated_platforms",
                                               Path(__file__).with_name("emulated_platforms.py"))
crosscheck = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(crosscheck)


def test_the_emulated_aarch64_binaries_give_the_linux64_bits():
    """One second of El Centro, coupled, in a folder with a non-ASCII name.

    win64 under wine runs in `make crosscheck` only: its host needs zig to build
    mingw-w64's C runtime first, about five minutes on a fresh cache."""
    report = crosscheck.crosscheck(duration=1.0, emulated=("aarch64-linux",))
    results = report["platforms"]
    if results["aarch64-linux"]["result"] == "skipped":
        pytest.skip("no emulator here: " + results["aarch64-linux"]["reason"])
    assert set(results) == {"linux64", "aarch64-linux"}
    assert results["linux64"]["result"] == "reference"
    assert results["aarch64-linux"]["result"] == "identical bits", results["aarch64-linux"]
    assert results["aarch64-linux"]["steps"] == report["steps"] == 1000
