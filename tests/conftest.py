"""Shared fixtures; the tests run with single-threaded BLAS.

OpenBLAS starts threads for the toolbox's small (12 x 12 to 100 x 100)
products and spins them; on a shared 2-core machine that makes the suite 2-3x
slower.  The environment variables reach the processes the tests spawn;
threadpoolctl covers a BLAS that was loaded before this file.
"""

import os

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import pytest  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

from control_design import PAPER_CASES, HPAMDModel, design_controller  # noqa: E402

threadpool_limits(1)


@pytest.fixture(scope="session")
def paper_designs():
    """The paper's three designs (output feedback, Δt = 0.01 s)."""
    return {a: design_controller(HPAMDModel(alpha=a), r_paper=r) for a, r in PAPER_CASES.items()}
