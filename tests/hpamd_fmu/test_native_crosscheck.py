"""The aarch64 and win64 binaries under emulation give the linux64 bits (make crosscheck)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

_SPEC = importlib.util.spec_from_file_location("emulated_platforms",
                                               Path(__file__).with_name("emulated_platforms.py"))
crosscheck = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(crosscheck)


@pytest.mark.slow
def test_emulated_platforms_give_the_linux64_bits():
    """One second of El Centro, coupled, in a folder with a non-ASCII name."""
    report = crosscheck.crosscheck(duration=1.0)
    results = report["platforms"]
    ran = [p for p in ("aarch64-linux", "win64") if results[p]["result"] != "skipped"]
    if not ran:
        pytest.skip("no emulator here: " + "; ".join(
            f"{p}: {results[p]['reason']}" for p in ("aarch64-linux", "win64")))
    assert results["linux64"]["result"] == "reference"
    for p in ran:
        assert results[p]["result"] == "identical bits", results[p]
        assert results[p]["steps"] == report["steps"] == 1000
