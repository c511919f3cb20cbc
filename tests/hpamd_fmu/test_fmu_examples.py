"""The examples a user copies run as documented."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from fmu_support import built_fmus

ROOT = Path(__file__).resolve().parents[2]


def _run(*args, cwd):
    return subprocess.run([sys.executable, *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


def test_ci_check_builds_validates_and_passes(tmp_path):
    run = _run(ROOT / "examples/ci/check_fmu.py", "--out", tmp_path / "fmus", cwd=tmp_path)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "all checks passed" in run.stdout
    assert (tmp_path / "fmus/HPAMDController.fmu").is_file()


def test_ci_workflow_runs_the_check_script():
    text = (ROOT / "examples/ci/github-workflow.yml").read_text()
    assert "python examples/ci/check_fmu.py" in text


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
    assert "roof_disp_peak_m" in run.stdout
