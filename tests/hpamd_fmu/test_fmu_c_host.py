"""The structure FMU in a host that is not Python (examples/c_host), as docs/FMU.md says."""

from __future__ import annotations

import os
import re
import shutil
import site
import subprocess
import sysconfig
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmu_support import built_fmus, design

from control_design.discretize import zoh_matrices

ROOT = Path(__file__).resolve().parents[2]


def _libpython() -> Path | None:
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return None
    lib = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("INSTSONAME")
    return lib if lib.is_file() else None


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    if _libpython() is None:
        pytest.skip("this Python has no shared libpython (built without --enable-shared)")
    exe = tmp_path_factory.mktemp("c_host") / "fmu_host"
    subprocess.run([cc, "-O2", "-o", str(exe), str(ROOT / "examples/c_host/fmu_host.c"),
                    "-ldl"], check=True, capture_output=True, timeout=120)
    return exe


def _unzip(fmu, folder: Path):
    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder)
        guid = re.search(r'guid="([^"]+)"', z.read("modelDescription.xml").decode()).group(1)
    return guid


def test_c_host_runs_the_structure_fmu_with_libpython_preloaded(host, tmp_path_factory,
                                                                tmp_path):
    fmus = built_fmus(tmp_path_factory)
    guid = _unzip(fmus.structure, tmp_path)
    env = dict(os.environ, LD_PRELOAD=str(_libpython()),
               PYTHONPATH=os.pathsep.join(site.getsitepackages()))
    run = subprocess.run([str(host), str(tmp_path), "HPAMDStructure", guid, "300", "0.001",
                          "1000"], capture_output=True, text=True, env=env, timeout=120)
    assert run.returncode == 0, run.stderr
    got = np.array([[float(x) for x in line.split()] for line in run.stdout.splitlines()])
    # Independent: scipy's exponential, constant 1000 N, no ground motion.
    model = design().model
    A, B = zoh_matrices(model.Ac, model.Bc, 0.001)
    z, want = np.zeros(12), []
    for j in range(300):
        z = A @ z + B[:, 0] * 1000.0
        if (j + 1) % 100 == 0:
            want.append(z[model.state_index("roof_displacement")])
    np.testing.assert_allclose(got[:, 1], want, rtol=1e-10)


def test_c_host_takes_a_relative_fmu_folder(host, tmp_path_factory, tmp_path):
    # The native FMU reads its resources by the URI: a relative folder is
    # made absolute first (file://<relative> names a host, not a folder).
    fmus = built_fmus(tmp_path_factory, kind="native")
    guid = _unzip(fmus.structure, tmp_path)
    args = ["HPAMDStructure", guid, "300", "0.001", "1000"]
    run = subprocess.run([str(host), tmp_path.name, *args], capture_output=True, text=True,
                         timeout=120, cwd=tmp_path.parent)
    assert run.returncode == 0, run.stderr
    absolute = subprocess.run([str(host), str(tmp_path), *args], capture_output=True,
                              text=True, timeout=120)
    assert run.stdout == absolute.stdout and run.stdout.strip()


def test_c_host_without_libpython_fails_with_the_documented_error(host, tmp_path_factory,
                                                                  tmp_path):
    fmus = built_fmus(tmp_path_factory)
    guid = _unzip(fmus.structure, tmp_path)
    env = {k: v for k, v in os.environ.items() if k != "LD_PRELOAD"}
    run = subprocess.run([str(host), str(tmp_path), "HPAMDStructure", guid, "10"],
                         capture_output=True, text=True, env=env, timeout=120)
    assert run.returncode == 1
    assert re.search(r"undefined symbol: _?Py", run.stderr), run.stderr
