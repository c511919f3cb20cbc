"""A running command limits every BLAS library to HPAMD_BLAS_THREADS (default 1).

scipy's own OpenBLAS (expm, solve) is loaded by the command's deferred
imports; threadpoolctl limits only the libraries loaded when it is called, so
the limit must cover it too.  Checked in a fresh interpreter, where scipy is
not loaded yet.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

CODE = """
import json, sys
from control_design.cli import _blas_threads
with _blas_threads():
    import scipy.linalg  # what a command loads after the limit is set
    from threadpoolctl import threadpool_info
    pools = [i for i in threadpool_info() if i["user_api"] == "blas"]
    print(json.dumps([(i["filepath"], i["num_threads"]) for i in pools]))
"""


@pytest.mark.parametrize(("setting", "expected"), [(None, 1), ("1", 1)])
def test_every_blas_library_runs_the_set_number_of_threads(setting, expected):
    # Without the test suite's OPENBLAS_NUM_THREADS=1 (conftest), as a user runs it.
    env = {k: v for k, v in os.environ.items() if k not in (
        "HPAMD_BLAS_THREADS", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    if setting is not None:
        env["HPAMD_BLAS_THREADS"] = setting
    done = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True,
                          env=env, check=True, timeout=60)
    pools = json.loads(done.stdout)
    assert any("scipy" in path for path, _ in pools), pools  # scipy's own BLAS is seen
    assert {n for _, n in pools} == {expected}, pools
