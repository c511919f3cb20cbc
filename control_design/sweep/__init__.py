"""Parameter studies from study files: spec, checks, plan, run, results, schedulers."""

from ..exceptions import StudyError
from .checks import GRID_KEYS, RECORD_KINDS
from .load import load_study, validate_study
from .results import read_results
from .run import StudyResult, run_study
from .schedulers import (
    DEFAULT_CONNECT_TIMEOUT,
    SCHEDULERS,
    SchedulerError,
    check_scheduler,
    dask_client,
    run_tasks,
    single_threaded_blas,
)
from .spec import DesignPoint, Study, StudyRecord

__all__ = ["RECORD_KINDS", "GRID_KEYS", "load_study", "validate_study", "RESULTS_VERSION",
           "read_results", "StudyResult", "run_study", "SCHEDULERS", "DEFAULT_CONNECT_TIMEOUT",
           "SchedulerError", "check_scheduler", "dask_client", "run_tasks", "single_threaded_blas",
           "StudyError", "DesignPoint", "StudyRecord", "Study"]
