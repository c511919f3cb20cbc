"""The worker processes a study starts keep glibc's heap between chunks."""

import os

import pytest

from control_design.sweep.schedulers import dask_client


def _malloc_environment():
    return {key: os.environ.get(key) for key in ("MALLOC_MMAP_THRESHOLD_",
                                                 "MALLOC_TRIM_THRESHOLD_")}


def test_local_cluster_workers_run_with_the_heap_settings_not_dasks_trimming():
    pytest.importorskip("distributed")
    with dask_client("processes", workers=1) as client:
        (seen,) = client.run(_malloc_environment).values()
    # Dask's own default would be MALLOC_TRIM_THRESHOLD_=65536 and no mmap threshold.
    # glibc's largest dynamic mmap threshold on 64-bit systems, and twice it.
    assert seen == {"MALLOC_MMAP_THRESHOLD_": str(32 * 1024 * 1024),
                    "MALLOC_TRIM_THRESHOLD_": str(64 * 1024 * 1024)}
