"""The native pair in every host here, none with LD_PRELOAD, against the sampled-data model.

Hosts: the project's fmpy master, the FMU container (Jacobi and
Gauss-Seidel), libcosim, Ecos (a native C++ engine, from an SSP file) and
the project's own C host (examples/c_host, libc, libdl and libm only, in a
child process with no LD_PRELOAD and no Python variables).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmu_support import built_fmus, design

import control_design as cd
from control_design.multirate import multirate_loop, response_outputs, simulate_multirate
from hpamd_fmu.hosts import host_unavailable, run_host

ROOT = Path(__file__).resolve().parents[2]
H = 0.001
#: El Centro's first 8 s: the peaks (near 2 s) and several periods of every mode.
DURATION = 8.0
#: Whole histories relative to their peak (round-off: the FMUs ship the model's hold).
HISTORY_RTOL = 1e-12

CASES = [("fmpy", "jacobi", 0.001), ("fmpy", "jacobi", 0.0045),
         ("container", "jacobi", 0.001), ("container", "gauss-seidel", 0.001),
         ("container", "gauss-seidel", 0.003), ("libcosim", "jacobi", 0.002),
         ("ecos", "jacobi", 0.001), ("ecos", "jacobi", 0.004)]


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return built_fmus(tmp_path_factory, "native")


@pytest.fixture(scope="module")
def ground():
    return cd.resample(cd.load_record("elcentro"), H).accel[:-1][:round(DURATION / H)]


def _model(scheme, delay, ground, force_limit):
    loop = multirate_loop(design(), H, delay, scheme, force_limit)
    ref = simulate_multirate(loop, ground)
    return response_outputs(design(), ref), ref.force


def _relative(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a) - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize("host,scheme,delay", CASES)
def test_host_runs_the_native_pair_like_the_model(fmus, ground, host, scheme, delay):
    reason = host_unavailable(host)
    if reason:
        pytest.skip(reason)
    result = run_host(host, fmus.controller, fmus.structure, ground, H, scheme,
                      {"delay": delay})
    outputs, force = _model(scheme, delay, ground, fmus.force_limit)
    for name, hist in outputs.items():
        assert _relative(result.outputs[name], hist) <= HISTORY_RTOL, name
    assert _relative(result.force, force) <= HISTORY_RTOL
    np.testing.assert_allclose(result.time, H * np.arange(ground.size + 1), rtol=0, atol=1e-12)


# --- the project's C host ------------------------------------------------------------
def _cc():
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    return cc


@pytest.fixture(scope="module")
def c_host(tmp_path_factory):
    exe = tmp_path_factory.mktemp("c_host") / "fmu_host"
    subprocess.run([_cc(), "-O2", "-o", str(exe), str(ROOT / "examples/c_host/fmu_host.c"),
                    "-ldl", "-lm"], check=True, capture_output=True, timeout=120)
    return exe


def _unzip(fmu, folder: Path) -> str:
    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder)
        return re.search(r'guid="([^"]+)"', z.read("modelDescription.xml").decode())[1]


def _bare_env() -> dict:
    return {k: v for k, v in os.environ.items()
            if k != "LD_PRELOAD" and not k.startswith("PYTHON") and k != "VIRTUAL_ENV"}


def _run_loop(host, ctrl_dir, ctrl_guid, struct_dir, struct_guid, ground):
    run = subprocess.run([str(host), "--loop", str(ctrl_dir), ctrl_guid, str(struct_dir),
                          struct_guid, repr(H)], input="\n".join(repr(float(x)) for x in ground),
                         capture_output=True, text=True, env=_bare_env(), timeout=120)
    assert run.returncode == 0, run.stderr
    return np.array([[float(x) for x in line.split()] for line in run.stdout.splitlines()])


def test_c_host_links_nothing_but_libc_libdl_libm(c_host):
    from elftools.elf.dynamic import DynamicSection
    from elftools.elf.elffile import ELFFile

    with open(c_host, "rb") as fh:
        elf = ELFFile(fh)
        needed = {t.needed for s in elf.iter_sections() if isinstance(s, DynamicSection)
                  for t in s.iter_tags() if t.entry.d_tag == "DT_NEEDED"}
    assert needed <= {"libc.so.6", "libdl.so.2", "libm.so.6"}, needed


def _check_against_model(got, ground, force_limit):
    outputs, force = _model("jacobi", 0.001, ground, force_limit)
    assert got.shape == (ground.size, 5)
    np.testing.assert_allclose(got[:, 0], H * np.arange(1, ground.size + 1), rtol=1e-15)
    for col, name in ((1, "roof_displacement"), (2, "roof_absolute_acceleration"),
                      (3, "amd_stroke")):
        assert _relative(got[:, col], outputs[name][1:]) <= HISTORY_RTOL, name
    assert _relative(got[:, 4], force[1:]) <= HISTORY_RTOL


def test_c_host_runs_the_native_pair_without_python(c_host, fmus, ground, tmp_path):
    ctrl_guid = _unzip(fmus.controller, tmp_path / "c")
    struct_guid = _unzip(fmus.structure, tmp_path / "s")
    got = _run_loop(c_host, tmp_path / "c", ctrl_guid, tmp_path / "s", struct_guid, ground)
    _check_against_model(got, ground, fmus.force_limit)


def test_the_source_fmu_compiles_with_a_plain_cc_and_runs(c_host, fmus, ground, tmp_path):
    # What a tool that builds source FMUs does: compile sources/ (SourceFiles
    # of the model description), link libm, run.
    guids = {}
    for name, fmu in (("c", fmus.controller), ("s", fmus.structure)):
        folder = tmp_path / name
        guids[name] = _unzip(fmu, folder)
        model = "HPAMDController" if name == "c" else "HPAMDStructure"
        lib = folder / "binaries" / "linux64" / f"{model}.so"
        lib.unlink()
        sources = sorted(str(p) for p in (folder / "sources").glob("*.c"))
        subprocess.run([_cc(), "-std=c99", "-O2", "-shared", "-fPIC", f"-I{folder}/sources",
                        *sources, "-o", str(lib), "-lm"], check=True, capture_output=True,
                       timeout=120)
    got = _run_loop(c_host, tmp_path / "c", guids["c"], tmp_path / "s", guids["s"],
                    ground[:3000])
    _check_against_model(got, ground[:3000], fmus.force_limit)
