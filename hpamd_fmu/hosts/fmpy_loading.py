"""An FMU loaded into fmpy: extracted once per process, its messages kept.

The FMI 2.0 callbacks and the FMI 3.0 ``logMessage`` function keep every
message an FMU logs (fmpy's defaults print them), so that an error can carry
the FMU's own explanation; :class:`hpamd_fmu.hosts.fmpy_master.Instance`
and the tests' harnesses use them.
"""

from __future__ import annotations

import atexit
import contextlib
import ctypes
import shutil
from pathlib import Path

import fmpy
from fmpy import extract, fmi2

__all__ = ["make_callbacks", "make_log_message", "extracted"]


def make_callbacks(sink: list, errors: list | None = None) -> fmi2.fmi2CallbackFunctions:
    """FMI 2.0 callbacks whose logger appends each message to ``sink``.

    fmpy's default callbacks print; these keep the messages, so that an error
    can carry the FMU's own explanation.  The caller keeps the returned
    structure alive as long as the instance.

    Parameters
    ----------
    sink : list
        Every message's text is appended here.
    errors : list, optional
        The texts of messages logged with an error status or worse, too.

    Returns
    -------
    fmpy.fmi2.fmi2CallbackFunctions
        For ``FMU2Slave.instantiate(callbacks=...)``.
    """

    def logger(component, instance_name, status, category, message):
        text = message.decode("utf-8", "replace") if isinstance(message, bytes) else str(message)
        sink.append(text)
        if errors is not None and status >= 3:
            errors.append(text)

    cb = fmi2.fmi2CallbackFunctions()
    cb.logger = fmi2.fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory = fmi2.fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    cb.freeMemory = fmi2.fmi2CallbackFreeMemoryTYPE(fmpy.free)
    with contextlib.suppress(Exception):  # formats printf-style messages
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(ctypes.byref(cb))
    cb._hpamd_logger = logger  # keep the Python function alive with the structure
    return cb


def make_log_message(sink: list, errors: list | None = None):
    """An FMI 3.0 ``logMessage`` callback appending to ``sink`` (errors also to ``errors``).

    Parameters
    ----------
    sink : list
        Every message's text is appended here.
    errors : list, optional
        The texts of messages logged with an error status or worse, too.

    Returns
    -------
    callable
        For ``FMU3Slave.instantiate(logMessage=...)``, which wraps it and keeps
        the wrapper alive with the slave.
    """

    def log_message(env, status, category, message):
        text = message.decode("utf-8", "replace") if isinstance(message, bytes) else str(message)
        sink.append(text)
        if errors is not None and status >= 3:
            errors.append(text)

    return log_message


_EXTRACTED: dict[tuple, str] = {}


def extracted(fmu) -> str:
    """The FMU unzipped once per process (by path, size and modification time).

    Every new folder would make the process load another copy of the FMU's
    shared library; pythonfmu's library keeps a thread and a Python state per
    loaded copy and is never unloaded, so extracting anew for each run or
    instance accumulates copies (and, with many of them, pythonfmu 0.7 has
    been seen to crash in ``fmi2Reset``).  The folders are removed at exit.

    Parameters
    ----------
    fmu : path
        The FMU file.

    Returns
    -------
    str
        The folder it is extracted in.
    """
    path = Path(fmu).resolve()
    st = path.stat()
    key = (str(path), st.st_size, st.st_mtime_ns)
    folder = _EXTRACTED.get(key)
    if folder is None or not Path(folder).is_dir():
        folder = extract(str(path))
        if not _EXTRACTED:
            atexit.register(_remove_extracted)
        _EXTRACTED[key] = folder
    return folder


def _remove_extracted() -> None:
    for folder in _EXTRACTED.values():
        shutil.rmtree(folder, ignore_errors=True)
    _EXTRACTED.clear()
