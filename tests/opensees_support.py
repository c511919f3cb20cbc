"""OpenSees for the tests, in a worker process of its own.

The ``opensees`` wheel brings its own OpenBLAS, built for one thread; loaded
into the test process it would be one more BLAS library there for the tests
of the toolbox's BLAS threads.  Every OpenSees computation of the tests runs
in one spawned worker instead (started at first use, for the session).
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing

_POOL: list = []


def _pool() -> concurrent.futures.ProcessPoolExecutor:
    if not _POOL:
        _POOL.append(concurrent.futures.ProcessPoolExecutor(
            1, mp_context=multiprocessing.get_context("spawn")))
    return _POOL[0]


def call(function, *args, **kwargs):
    """``function(*args, **kwargs)`` in the OpenSees worker."""
    return _pool().submit(function, *args, **kwargs).result()


def _unavailable():
    from control_design.opensees_model import opensees_unavailable

    return opensees_unavailable()


def unavailable() -> str | None:
    """Why OpenSees cannot run here (None: it can), asked in the worker."""
    return call(_unavailable)


def _shear_building(model, hysteresis, substep, record, dt, gain):
    from control_design.opensees_model import OpenSeesShearBuilding

    host = OpenSeesShearBuilding(model, hysteresis, substep)
    return host.run(record, dt, controller=None if gain is None else (lambda k, z: gain @ z))


def shear_building(model, hysteresis, substep, record, dt, gain=None) -> dict:
    """:meth:`OpenSeesShearBuilding.run` of the building, in the worker."""
    return call(_shear_building, model, hysteresis, substep, record, dt, gain)


def _loop(controller, values, script, step, substeps, record):
    from hpamd_fmu.opensees_host import OpenSeesLoop

    return OpenSeesLoop(controller, values, script, step, substeps).run(record)


def opensees_loop(controller, values, script, step, substeps, record) -> dict:
    """:meth:`OpenSeesLoop.run` of a model script with a controller FMU, in the worker."""
    return call(_loop, str(controller), values, str(script), step, substeps, record)
