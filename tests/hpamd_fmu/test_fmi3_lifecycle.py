"""FMI 3.0 lifecycles in a child process (a bare ctypes host): no crash, bounded memory."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmu_support import built_fmus3

from hpamd_fmu.native import host_platform

HOST = Path(__file__).with_name("fmi3_misuse_host.py")
#: The bound on growth over 10,000 instantiate/free cycles (as for FMI 2.0).
CYCLE_GROWTH_KIB = 5 * 1024
MODELS = ("HPAMDController", "HPAMDStructure")

pytestmark = pytest.mark.skipif(host_platform(3) != "x86_64-linux",
                                reason="the bare host loads the x86_64-linux binary")


@pytest.fixture(scope="module")
def unzipped(tmp_path_factory):
    fmus = built_fmus3(tmp_path_factory, "native")
    out = {}
    for model, fmu in (("HPAMDController", fmus.controller), ("HPAMDStructure", fmus.structure)):
        folder = tmp_path_factory.mktemp(f"{model}3")
        with zipfile.ZipFile(fmu) as z:
            z.extractall(folder)
            token = re.search(r'instantiationToken="([^"]+)"',
                              z.read("modelDescription.xml").decode())[1]
        out[model] = (folder, token)
    return out


def _run(unzipped, model, scenario, count) -> dict:
    folder, token = unzipped[model]
    run = subprocess.run([sys.executable, str(HOST), scenario, str(folder), model, token,
                          str(count)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, f"exit {run.returncode}: {run.stderr[-2000:]}"
    return json.loads(run.stdout.splitlines()[-1])


@pytest.mark.parametrize("model", MODELS)
def test_ten_thousand_instantiate_free_cycles(unzipped, model):
    out = _run(unzipped, model, "cycles", 10_000)
    growth = out["rss_after_kib"] - out["rss_before_kib"]
    assert growth < CYCLE_GROWTH_KIB, f"{growth} KiB over 10,000 cycles"


@pytest.mark.parametrize("model", MODELS)
def test_thousands_of_unfreed_states_then_a_clean_exit(unzipped, model):
    assert _run(unzipped, model, "unfreed-states", 5000)["states"] == 5000
