"""The C core once under AddressSanitizer and UndefinedBehaviorSanitizer: a coupled
El Centro run in the C host and the misuse cases of the bare ctypes host."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmu_support import design

from hpamd_fmu import native
from hpamd_fmu.build import build_fmus

ROOT = Path(__file__).resolve().parents[2]
MISUSE = Path(__file__).with_name("misuse_host.py")
FLAGS = ["-g", "-O1", "-fno-omit-frame-pointer", "-fsanitize=address,undefined",
         "-fno-sanitize-recover=undefined"]


def _cc() -> str:
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler")
    return cc


def _runtime(cc: str, name: str) -> str:
    path = subprocess.run([cc, f"-print-file-name={name}"], capture_output=True,
                          text=True).stdout.strip()
    if not os.path.isabs(path) or not os.path.exists(path):
        pytest.skip(f"the compiler has no {name} (AddressSanitizer / UBSan runtime)")
    return path


@pytest.fixture(scope="module")
def sanitized(tmp_path_factory):
    """The pair unzipped, each binary replaced by one built from its sources with the
    sanitizers; the C host built with them too."""
    if native.host_platform() != "linux64":
        pytest.skip("the sanitized binaries replace the linux64 ones")
    cc = _cc()
    work = tmp_path_factory.mktemp("asan")
    built = build_fmus(design(), work / "fmus", platforms=["linux64"], force_limit=14709.975)
    dirs, guids = {}, {}
    for fmu in (built.controller, built.structure):
        model = fmu.stem
        folder = work / model
        with zipfile.ZipFile(fmu) as z:
            z.extractall(folder)
            guids[model] = z.read("modelDescription.xml").decode().split('guid="')[1][:38]
        src = folder / "sources"
        run = subprocess.run([cc, "-std=c99", "-shared", "-fPIC", *FLAGS, "-I", str(src)]
                             + sorted(str(p) for p in src.glob("*.c"))
                             + ["-o", str(folder / "binaries/linux64" / f"{model}.so"), "-lm"],
                             capture_output=True, text=True, timeout=600)
        if run.returncode != 0:
            pytest.skip(f"the compiler cannot build with the sanitizers: {run.stderr[-300:]}")
        dirs[model] = folder
    host = work / "fmu_host"
    subprocess.run([cc, "-std=c99", *FLAGS, "-o", str(host),
                    str(ROOT / "examples/c_host/fmu_host.c"), "-ldl", "-lm"],
                   check=True, capture_output=True, timeout=300)
    preload = ":".join(_runtime(cc, n) for n in ("libasan.so", "libubsan.so"))
    return {"dirs": dirs, "guids": guids, "host": host, "preload": preload}


_ENV = {"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=1",
        "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1"}


def _clean(run: subprocess.CompletedProcess) -> None:
    text = run.stderr
    assert "AddressSanitizer" not in text and "runtime error" not in text, text[-3000:]
    assert run.returncode == 0, text[-3000:]


def test_a_coupled_el_centro_run_is_clean(sanitized):
    from control_design.records import load_record, resample

    ground = resample(load_record("elcentro"), 0.001).accel[:-1][:10000]
    d, g = sanitized["dirs"], sanitized["guids"]
    run = subprocess.run([str(sanitized["host"]), "--loop", str(d["HPAMDController"]),
                          g["HPAMDController"], str(d["HPAMDStructure"]), g["HPAMDStructure"],
                          "0.001"], input="\n".join(map(repr, ground.tolist())) + "\n",
                         capture_output=True, text=True, env={**os.environ, **_ENV},
                         timeout=1200)
    _clean(run)
    assert len(run.stdout.splitlines()) == ground.size
    # The sanitized binaries compute what the shipped ones do (no sanitizer moves a bit).
    peak = max(abs(float(line.split()[1])) for line in run.stdout.splitlines())
    assert 0.005 < peak < 0.05


@pytest.mark.parametrize("model", ["HPAMDController", "HPAMDStructure"])
@pytest.mark.parametrize("scenario,count", [("garbage-state", 1), ("unknown-vr", 1),
                                            ("unfreed-states", 300), ("cycles", 200)])
def test_the_misuse_cases_are_clean(sanitized, model, scenario, count):
    # Leaks of the interpreter itself are not the FMU's: the leak check is for the host.
    env = {**os.environ, **_ENV, "ASAN_OPTIONS": "detect_leaks=0:abort_on_error=1",
           "LD_PRELOAD": sanitized["preload"]}
    run = subprocess.run([sys.executable, str(MISUSE), scenario,
                          str(sanitized["dirs"][model]), model, sanitized["guids"][model],
                          str(count)], capture_output=True, text=True, env=env, timeout=1200)
    _clean(run)
    assert json.loads(run.stdout.strip().splitlines()[-1])
