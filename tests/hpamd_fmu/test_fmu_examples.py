"""The examples a user copies run as documented."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from fmu_support import built_fmus, design

ROOT = Path(__file__).resolve().parents[2]


def _run(*args, cwd):
    return subprocess.run([sys.executable, *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


def _check_module():
    import importlib.util

    spec = importlib.util.spec_from_file_location("check_fmu", ROOT / "examples/ci/check_fmu.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_ci_check_imports_only_fmpy_numpy_and_the_standard_library():
    import ast

    tree = ast.parse((ROOT / "examples/ci/check_fmu.py").read_text(encoding="utf-8"))
    roots = {alias.name.split(".")[0] for node in ast.walk(tree)
             if isinstance(node, ast.Import) for alias in node.names}
    roots |= {node.module.split(".")[0] for node in ast.walk(tree)
              if isinstance(node, ast.ImportFrom) and node.level == 0}
    assert roots - set(sys.stdlib_module_names) == {"fmpy", "numpy"}


def test_ci_check_passes_and_its_master_agrees_with_the_toolboxs(tmp_path_factory, tmp_path):
    from control_design.records import load_record, resample
    from hpamd_fmu.hosts import run_host

    fmus = built_fmus(tmp_path_factory, "native")
    record = ROOT / "control_design/data/elcentro_1940_ns.csv"
    run = _run(ROOT / "examples/ci/check_fmu.py", fmus.controller, fmus.structure,
               "--record", record, cwd=tmp_path)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "all checks passed" in run.stdout
    # The script's fmpy-only master against the toolbox's fmpy host (a second master).
    time, accel = _check_module().read_record(str(record))
    peaks = _check_module().cosimulate(str(fmus.controller), str(fmus.structure), time, accel)
    ground = resample(load_record("elcentro"), 0.001).accel[:-1]
    ref = run_host("fmpy", fmus.controller, fmus.structure, ground, 0.001).metrics
    assert peaks["roof_displacement"] == pytest.approx(ref["roof_displacement_peak_m"], rel=1e-9)
    assert peaks["actuator_force"] == pytest.approx(ref["actuator_force_peak_n"], rel=1e-9)


def test_ci_workflow_installs_from_the_repository_and_checks_with_fmpy_alone():
    text = (ROOT / "examples/ci/github-workflow.yml").read_text(encoding="utf-8")
    assert "git+${HPAMD_GIT}" in text and 'bin/hpamd" fmu build --out fmus' in text
    assert 'pip install "fmpy' in text and "ci/check_fmu.py fmus/HPAMDController.fmu" in text
    assert "pip install ." not in text and "hpamd[" not in text


def test_controller_alone_and_cosim_examples(tmp_path_factory, tmp_path):
    fmus = built_fmus(tmp_path_factory)
    run = _run(ROOT / "examples/run_controller_fmpy.py", fmus.controller, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    # The first command (sample at 0, zero input) is 0; the sample at 10 ms acts from 11 ms.
    assert "t =  0.010 s   actuator_force =       0.00 N" in lines
    assert "0.00 N" not in lines[3]
    run = _run(ROOT / "examples/cosim_fmpy.py", fmus.controller.parent, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert "roof_displacement_peak_m" in run.stdout


def test_ci_check_fails_without_a_force_bound_a_platform_or_when_the_force_is_over(
        tmp_path_factory, tmp_path):
    """The force check can fail: no force limit in the build, a bound below the peak;
    and an FMU without every platform's binary is reported."""
    from hpamd_fmu.build import build_fmus

    record = ROOT / "control_design/data/elcentro_1940_ns.csv"
    plain = build_fmus(design(), tmp_path / "plain")  # no force limit: inf
    run = _run(ROOT / "examples/ci/check_fmu.py", plain.controller, plain.structure,
               "--record", record, cwd=tmp_path)
    assert run.returncode == 1 and "force_limit is inf" in run.stdout
    limited = built_fmus(tmp_path_factory, "native")  # 1.5 t
    run = _run(ROOT / "examples/ci/check_fmu.py", limited.controller, limited.structure,
               "--record", record, "--max-force", "5000", cwd=tmp_path)
    assert run.returncode == 1 and "> 5000.0 N" in run.stdout
    linux = build_fmus(design(), tmp_path / "linux", platforms=["linux64"],
                       force_limit=14709.975)
    run = _run(ROOT / "examples/ci/check_fmu.py", linux.controller, linux.structure,
               "--record", record, cwd=tmp_path)
    assert run.returncode == 1 and "no binary for win64" in run.stdout
