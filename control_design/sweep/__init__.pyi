"""The public names of :mod:`control_design.sweep`, each loaded on first use."""

from ..exceptions import StudyError as StudyError
from .load import load_study as load_study
from .load import validate_study as validate_study
from .parse import GRID_KEYS as GRID_KEYS
from .record_tables import RECORD_KINDS as RECORD_KINDS
from .results import read_results as read_results
from .run import StudyResult as StudyResult
from .run import run_study as run_study
from .schedulers import DEFAULT_CONNECT_TIMEOUT as DEFAULT_CONNECT_TIMEOUT
from .schedulers import SCHEDULERS as SCHEDULERS
from .schedulers import SchedulerError as SchedulerError
from .schedulers import check_scheduler as check_scheduler
from .schedulers import dask_client as dask_client
from .schedulers import run_tasks as run_tasks
from .schedulers import single_threaded_blas as single_threaded_blas
from .spec import RESULTS_VERSION as RESULTS_VERSION
from .spec import DesignPoint as DesignPoint
from .spec import Study as Study
from .spec import StudyRecord as StudyRecord
