"""Running study chunks on Dask: in-process, on local processes, or on a cluster.

Each chunk's result is handed back to the caller as it completes (who writes
it to disk at once, so an interruption loses no finished chunk).

* ``"local"`` (default): the chunks run one after the other in this process
  (:class:`InProcessClient`), with no Dask: the base install runs studies;
* the others submit the chunks to a :class:`distributed.Client` and complete
  them in any order with :func:`distributed.as_completed` (the ``study``
  extra):
* ``"processes"``: a :class:`distributed.LocalCluster` of worker processes
  on the loopback interface (127.0.0.1), one thread each;
* anything else: the address of a running ``dask.distributed`` scheduler
  (``tcp://host:8786`` or ``host:8786``); the workers need this package
  installed.  An address that does not answer within ``connect_timeout``
  seconds raises :class:`SchedulerError` naming it.

Worker processes are started by Dask with one BLAS thread
(``distributed.nanny.pre-spawn-environ``); in-process, the chunk function
limits BLAS to one thread itself (:func:`single_threaded_blas`), because the
engine's products are too small for threads to pay off and threads of
other jobs on a busy machine make them much slower.  Both keep glibc's
heap between chunks (:mod:`control_design.heap`): in-process for the run of
the chunks, the workers from their start.
"""

from __future__ import annotations

import contextlib
import logging
import re
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from ..exceptions import extra_hint
from ..heap import kept_heap, malloc_environment

__all__ = [
    "SCHEDULERS",
    "DEFAULT_CONNECT_TIMEOUT",
    "SchedulerError",
    "check_scheduler",
    "dask_client",
    "InProcessClient",
    "run_tasks",
    "single_threaded_blas",
]

#: Named schedulers; any other value is a scheduler address.
from ..constants import SCHEDULERS  # noqa: E402 - re-exported

#: Seconds to wait for a scheduler given by address.
DEFAULT_CONNECT_TIMEOUT: float = 5.0

_ADDRESS = re.compile(r"^(?:(tcp|tls|ws|wss|inproc|ucx)://)?[^\s:/]+(?::\d{1,5})?$")


class SchedulerError(OSError):
    """The Dask scheduler could not be reached or started."""


class InProcessClient:
    """The ``"local"`` scheduler: tasks run in this process, in order, without Dask.

    A Dask in-process cluster would add start-up time and a dependency for
    what is a plain loop here.
    """

    def close(self) -> None:
        """Nothing to release."""


def check_scheduler(scheduler: str) -> str:
    """Return ``scheduler`` if it is ``"local"``, ``"processes"`` or an address, else raise.

    Parameters
    ----------
    scheduler : str
        ``"local"``, ``"processes"`` or a Dask scheduler's address (``host:port``).

    Returns
    -------
    str
        ``scheduler``.
    """
    if not isinstance(scheduler, str) or not scheduler.strip():
        raise ValueError(f"scheduler must be 'local', 'processes' or an address, got "
                         f"{scheduler!r}")
    s = scheduler.strip()
    if s in SCHEDULERS:
        return s
    if not _ADDRESS.match(s):
        raise ValueError(f"scheduler: {s!r} is neither 'local', 'processes' nor a scheduler "
                         f"address such as tcp://127.0.0.1:8786")
    return s


@contextlib.contextmanager
def single_threaded_blas():
    """Limit BLAS to one thread for the block (no-op without threadpoolctl)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - threadpoolctl is in the study extra
        yield
        return
    with threadpool_limits(limits=1, user_api="blas"):
        yield


@contextlib.contextmanager
def dask_client(
    scheduler: str = "local",
    workers: int | None = None,
    connect_timeout: float = DEFAULT_CONNECT_TIMEOUT,
) -> Iterator[Any]:
    """A :class:`distributed.Client` for ``scheduler`` (see the module docs).

    Parameters
    ----------
    scheduler : str
        ``"local"``, ``"processes"`` or a scheduler address.
    workers : int, optional
        Worker processes for ``"processes"`` (default 2); ignored otherwise.
    connect_timeout : float
        Seconds to wait for a scheduler address.

    Yields
    ------
    InProcessClient or distributed.Client
        Closed, with any cluster it started, when the block ends.
    """
    scheduler = check_scheduler(scheduler)
    if scheduler == "local":
        yield InProcessClient()
        return
    try:  # deferred on purpose: Dask is the optional 'study' extra
        from distributed import Client, LocalCluster
    except ImportError:
        raise SchedulerError(f"scheduler {scheduler!r} needs Dask: {extra_hint('study')} "
                             f"(or use the default in-process scheduler 'local')") from None

    cluster = None
    # The scheduler always serves HTTP (health, metrics; the dashboard if bokeh
    # is installed): on the loopback interface, on a free port.
    quiet = {"silence_logs": logging.ERROR, "dashboard_address": "127.0.0.1:0"}
    if scheduler == "processes":
        n = 2 if workers is None else int(workers)
        if n < 1:
            raise ValueError(f"workers must be a positive integer, got {workers!r}")
        # Dask's nannies set MALLOC_TRIM_THRESHOLD_=65536 in their workers,
        # which also fixes glibc's mmap threshold at 128 KiB: every numpy
        # temporary above it is mmap-ed and unmapped again, each page of it
        # faulted in anew (measured 1.55x slower on the study engine).  Even
        # glibc's dynamic thresholds return the engine's freed megabytes to
        # the system between chunks.  The workers are ours: they keep their
        # heap (a 10,000-case study in one process: 146,000 page faults and
        # 0.82 s system time by default, 17,500 and 0.25 s with these).
        import dask

        try:
            with dask.config.set({f"distributed.nanny.pre-spawn-environ.{key}": value
                                  for key, value in malloc_environment().items()}):
                cluster = LocalCluster(processes=True, n_workers=n, threads_per_worker=1,
                                       host="127.0.0.1", **quiet)
        except Exception as exc:  # startup failures come in many types
            raise SchedulerError(f"could not start a LocalCluster of {n} processes: "
                                 f"{exc}") from exc
    try:
        if cluster is not None:
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout=connect_timeout)
            except (OSError, TimeoutError) as exc:
                raise SchedulerError(f"scheduler {scheduler} is unreachable (no answer within "
                                     f"{connect_timeout:g} s): {exc}") from None
        try:
            yield client
        finally:
            with _quiet_shutdown():
                client.close()
    finally:
        if cluster is not None:
            with _quiet_shutdown():
                cluster.close()


@contextlib.contextmanager
def _quiet_shutdown():
    """Dask's loggers at CRITICAL while a client or cluster closes.

    A worker or a comm closing while the scheduler stops logs an ERROR with a
    traceback, after the study's results are written: a success that printed
    a traceback.  A failure of the study itself surfaces as an exception of
    its tasks, before this point.
    """
    loggers = [logging.getLogger(name) for name in ("distributed", "tornado", "asyncio")]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels, strict=True):
            lg.setLevel(level)


def run_tasks(
    client,
    fn: Callable,
    tasks: Iterable,
    shared: dict | None = None,
    on_result: Callable[[Any, Any], None] | None = None,
) -> int:
    """Run ``fn(task, **shared)`` for every task and hand each result over as it completes.

    Parameters
    ----------
    client : InProcessClient or distributed.Client
    fn : callable
        Importable on the workers (a module-level function).
    tasks : iterable
        Picklable task descriptions.
    shared : dict, optional
        Large arguments common to all tasks, sent to every worker once
        (``Client.scatter(..., broadcast=True)``).
    on_result : callable, optional
        ``on_result(task, result)``, called in this process in completion
        order.  If it raises (or the user interrupts), the remaining tasks
        are cancelled and the exception propagates.

    Returns
    -------
    int
        Number of tasks completed.
    """
    tasks = list(tasks)
    if not tasks:
        return 0
    if isinstance(client, InProcessClient):
        with kept_heap():
            for task in tasks:
                result = fn(task, **(shared or {}))
                if on_result is not None:
                    on_result(task, result)
        return len(tasks)
    from distributed import as_completed
    kwargs = client.scatter(shared, broadcast=True) if shared else {}
    futures = [client.submit(fn, task, pure=False, **kwargs) for task in tasks]
    task_of = {fut.key: task for fut, task in zip(futures, tasks, strict=True)}
    done = 0
    try:
        for fut in as_completed(futures):
            result = fut.result()
            if on_result is not None:
                on_result(task_of[fut.key], result)
            done += 1
            fut.release()
    except BaseException:
        client.cancel(futures)
        raise
    return done
