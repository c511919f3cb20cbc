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


RESTORE_CODE = """
import gc, json, sys
import scipy.linalg
from threadpoolctl import threadpool_info
from control_design.cli import _blas_threads, main

def threads():
    return sorted(i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas")

before = threads()
with _blas_threads(restore=True):
    inside = threads()
restored = threads()
main(["modal", "--json"])  # a caller's list: the process is left as it was
after_main = threads(), gc.get_freeze_count()
with _blas_threads(restore=False):
    pass
print(json.dumps({"before": before, "inside": inside, "restored": restored,
                  "after_main": after_main, "kept": threads()}), file=sys.stderr)
"""


def test_the_limit_is_lifted_after_a_callers_command_and_kept_at_the_end_of_the_process():
    env = {k: v for k, v in os.environ.items() if k not in (
        "HPAMD_BLAS_THREADS", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    env["OPENBLAS_NUM_THREADS"] = "2"  # a library default above the limit, on any machine
    done = subprocess.run([sys.executable, "-c", RESTORE_CODE], capture_output=True,
                          text=True, env=env, check=True, timeout=120)
    seen = json.loads(done.stderr.strip().splitlines()[-1])
    assert set(seen["before"]) == {2}, seen
    assert set(seen["inside"]) == {1}, seen
    assert seen["restored"] == seen["before"], seen
    assert seen["after_main"] == [seen["before"], 0], seen  # threads back, nothing frozen
    assert set(seen["kept"]) == {1}, seen
