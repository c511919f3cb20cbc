"""Parameter studies from study files: spec, checks, plan, run, results, schedulers.

The names below load on first use (PEP 562), as in :mod:`control_design`: a
Dask worker that imports :mod:`control_design.sweep.engine` to run a chunk
does not load the study files' parsers, python-control or matplotlib.
"""

__all__ = ["RECORD_KINDS", "GRID_KEYS", "load_study", "validate_study", "RESULTS_VERSION",
           "read_results", "StudyResult", "run_study", "SCHEDULERS", "DEFAULT_CONNECT_TIMEOUT",
           "SchedulerError", "check_scheduler", "dask_client", "run_tasks", "single_threaded_blas",
           "StudyError", "DesignPoint", "StudyRecord", "Study"]


def __getattr__(name: str):
    # Deferred on purpose (plain imports, one per submodule): the first public
    # name used loads its module, not the package import.
    if name == "StudyError":
        from .. import exceptions as module
    elif name in ("GRID_KEYS", "RECORD_KINDS"):
        from . import checks as module
    elif name in ("load_study", "validate_study"):
        from . import load as module
    elif name == "read_results":
        from . import results as module
    elif name in ("StudyResult", "run_study"):
        from . import run as module
    elif name in ("DEFAULT_CONNECT_TIMEOUT", "SCHEDULERS", "SchedulerError", "check_scheduler",
                  "dask_client", "run_tasks", "single_threaded_blas"):
        from . import schedulers as module
    elif name in ("RESULTS_VERSION", "DesignPoint", "Study", "StudyRecord"):
        from . import spec as module
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(module, name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
