"""An in-process study keeps glibc's heap between its batches: the same results, few page faults."""

from __future__ import annotations

import ctypes
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from control_design.cli import main
from control_design.heap import HEAP_VARIABLE, kept_heap, malloc_environment


def _is_glibc() -> bool:
    try:
        return hasattr(ctypes.CDLL(None), "gnu_get_libc_version")
    except OSError:
        return False


# A 2,000-case study (20 design points x 100 synthetic records of El Centro's
# length) run twice in a fresh process; the second run's page faults and its
# metrics table.
_STUDY = textwrap.dedent("""
    import json, resource, tempfile
    from control_design.sweep.run import run_study
    from control_design.sweep.spec import Study
    study = Study.from_dict({
        "study": {"name": "heap"},
        "grid": {"r_paper": {"geomspace": [1e-6, 1e-5], "num": 20}, "alpha": 4},
        "records": [{"kind": "kanai-tajimi", "count": 100, "seed": 1, "s0": 0.005,
                     "duration": 31.18}]})
    for _ in range(2):
        with tempfile.TemporaryDirectory() as out:
            before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
            res = run_study(study, out, scheduler="local", progress=False, plot=False)
            faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before
    table = res.table
    print(json.dumps({"faults": faults, "rows": table.num_rows,
                      "columns": {c: table[c].to_pylist() for c in table.column_names}}))
""")


def _run(heap: str, code: str = _STUDY) -> dict:
    """``code``'s last line of JSON, run in a fresh process with ``HPAMD_HEAP=heap``."""
    env = dict(os.environ, **{HEAP_VARIABLE: heap})
    for key in ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_"):
        env.pop(key, None)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, check=True, timeout=300)
    return json.loads(out.stdout.splitlines()[-1])


@pytest.mark.skipif(not _is_glibc(), reason="glibc's mallopt thresholds only")
def test_the_kept_heap_gives_the_same_metrics_with_a_tenth_of_the_page_faults():
    kept, default = _run("kept"), _run("default")
    assert kept["rows"] == 2000
    assert kept["columns"] == default["columns"]  # exactly: the heap is not the arithmetic
    # Measured: 158,000-226,000 faults with glibc's defaults, 4,200-4,700 kept.
    assert kept["faults"] < default["faults"] / 10, (kept["faults"], default["faults"])


def test_default_leaves_the_heap_and_the_workers_environment_alone(monkeypatch):
    monkeypatch.setenv(HEAP_VARIABLE, "default")
    assert malloc_environment() == {}
    with kept_heap():
        pass


def test_a_bad_setting_names_the_variable(monkeypatch):
    monkeypatch.setenv(HEAP_VARIABLE, "huge")
    with pytest.raises(ValueError, match="HPAMD_HEAP='huge': must be 'kept' or 'default'"):
        with kept_heap():
            pass


def test_a_study_with_a_bad_setting_is_refused_before_anything_is_written(
        tmp_path, monkeypatch, capsys):
    monkeypatch.setenv(HEAP_VARIABLE, "huge")
    study = Path(__file__).parents[2] / "examples" / "study_small.toml"
    assert main(["study", "run", str(study), "--out", str(tmp_path / "res")]) == 2
    err = capsys.readouterr().err
    # The study's size line, then the error in one line.
    assert err.strip().splitlines()[-1] == (
        "hpamd: error: HPAMD_HEAP='huge': must be 'kept' or 'default'")
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


# Twenty responses of a 20-storey shear building (42 states: arrays of about
# 1 MiB) to one record in a fresh process, each dropped before the next (with
# glibc's defaults the freed top of the heap then goes back to the system);
# the page faults of the last ten, and the outputs.
_RESPONSES = textwrap.dedent("""
    import json, resource
    import numpy as np
    import control_design as cd
    from control_design.records import load_record, resample
    n, m, k = 20, 1.0e5, 2.0e8
    K = 2 * k * np.eye(n) - k * (np.eye(n, k=1) + np.eye(n, k=-1))
    K[-1, -1] = k
    model = cd.HPAMDModel(structure=(m * np.eye(n), 2e-3 * K, K), mass=0.02 * n * m)
    design = cd.design_controller(model, r=3e-9)
    record = resample(load_record("elcentro"), design.dt)
    for i in range(20):
        if i == 10:
            before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        cd.simulate(design, record)  # dropped at once, as by max(simulate(...).outputs)
    faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before
    outputs = cd.simulate(design, record).outputs
    print(json.dumps({"faults_per_call": faults / 10, "outputs": outputs[:, ::97].tolist()}))
""")


@pytest.mark.skipif(not _is_glibc(), reason="glibc's mallopt thresholds only")
def test_a_public_call_reuses_the_freed_heap_with_the_same_outputs():
    kept, default = _run("kept", _RESPONSES), _run("default", _RESPONSES)
    assert kept["outputs"] == default["outputs"]  # exactly: the heap is not the arithmetic
    # Measured: 528 faults a call with glibc's defaults, 0.0 kept.
    assert kept["faults_per_call"] < default["faults_per_call"] / 10, (kept, default)


def test_a_public_call_refuses_a_bad_setting_too(monkeypatch):
    import control_design as cd

    design = cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=6e-7)
    monkeypatch.setenv(HEAP_VARIABLE, "huge")
    with pytest.raises(ValueError, match="HPAMD_HEAP='huge': must be 'kept' or 'default'"):
        cd.simulate(design, "elcentro")
