"""Host misuse and long lifecycles in a child process: never a crash, bounded memory."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmu_support import built_fmus

HOST = Path(__file__).with_name("misuse_host.py")
#: The required bound on growth over 10,000 instantiate/free cycles.
CYCLE_GROWTH_KIB = 5 * 1024


@pytest.fixture(scope="module")
def unzipped(tmp_path_factory):
    fmus = built_fmus(tmp_path_factory, "native")
    out = {}
    for model, fmu in (("HPAMDController", fmus.controller), ("HPAMDStructure", fmus.structure)):
        folder = tmp_path_factory.mktemp(model)
        with zipfile.ZipFile(fmu) as z:
            z.extractall(folder)
            guid = re.search(r'guid="([^"]+)"', z.read("modelDescription.xml").decode())[1]
        out[model] = (folder, guid)
    return out


def _run(unzipped, model, scenario, count=1) -> dict:
    folder, guid = unzipped[model]
    run = subprocess.run([sys.executable, str(HOST), scenario, str(folder), model, guid,
                          str(count)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, f"exit {run.returncode}: {run.stderr[-2000:]}"
    return json.loads(run.stdout.splitlines()[-1])


MODELS = ("HPAMDController", "HPAMDStructure")


@pytest.mark.parametrize("model", MODELS)
def test_garbage_states_are_refused_and_free_is_safe(unzipped, model):
    out = _run(unzipped, model, "garbage-state")
    assert out["statuses"] == [3, 3, 3, 3]  # fmi2Error, then a clean free and exit
    assert any("serialized state" in m for m in out["messages"])


@pytest.mark.parametrize("model", MODELS)
def test_unknown_value_references_then_free(unzipped, model):
    out = _run(unzipped, model, "unknown-vr")
    assert out["statuses"] == [3, 3]
    assert any("unknown Real value reference 4000000" in m for m in out["messages"])


@pytest.mark.parametrize("model", MODELS)
def test_thousands_of_unfreed_states_then_exit(unzipped, model):
    assert _run(unzipped, model, "unfreed-states", 5000)["states"] == 5000


@pytest.mark.slow
@pytest.mark.parametrize("model", MODELS)
def test_ten_thousand_instantiate_free_cycles(unzipped, model):
    out = _run(unzipped, model, "cycles", 10_000)
    growth = out["rss_after_kib"] - out["rss_before_kib"]
    assert growth < CYCLE_GROWTH_KIB, f"{growth} KiB over 10,000 cycles"
