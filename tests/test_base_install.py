"""The base install (no extras) runs a study with the default scheduler.

A fresh virtual environment gets the project with ``--no-deps`` plus only the
dependencies of ``[project] dependencies`` (pip's cache makes this quick):
nothing of the ``study`` (Dask), ``hosts`` or ``test`` extras is there.
"""

from __future__ import annotations

import csv
import os
import subprocess
import tomllib
import venv
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _run(argv, **kwargs):
    done = subprocess.run(argv, capture_output=True, text=True, timeout=300, check=False,
                          **kwargs)
    assert done.returncode == 0, done.stderr[-2000:]
    return done


@pytest.mark.slow
def test_the_base_install_runs_the_small_study(tmp_path):
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    py = env_dir / "bin" / "python"
    base = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))
    pip = [str(py), "-m", "pip", "install", "-q", "--disable-pip-version-check"]
    _run(pip + base["project"]["dependencies"])
    _run(pip + ["--no-deps", str(REPO)])
    # The extras' modules are absent: the test would prove nothing otherwise.
    absent = subprocess.run([str(py), "-c", "import dask"], capture_output=True, check=False)
    assert absent.returncode != 0
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    out = tmp_path / "study-out"
    _run([str(env_dir / "bin" / "hpamd"), "study", "run",
          str(REPO / "examples" / "study_small.toml"), "--out", str(out), "--quiet"],
         cwd=tmp_path, env=env)
    with open(out / "results.csv", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    # The study file's grid: 2 x 2 x 2 design points under 1 + 2 + 4 motions.
    assert len(rows) == 8 * 7
    assert '"scheduler": "local"' in (out / "study.json").read_text(encoding="utf-8")
