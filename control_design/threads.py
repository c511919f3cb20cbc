"""BLAS threads inside the toolbox's own calls.

The toolbox's products are 12 x 12 to 100 x 100 matrices: OpenBLAS's threads
cost more than they give there, and on a busy machine they spin (measured
here: ``simulate`` 12 ms with the library's default threads under load
against 2.6 ms with one).  :func:`limited_blas_threads` sets the BLAS
libraries to ``HPAMD_BLAS_THREADS`` threads (default 1) for the duration of
a call and restores the caller's setting afterwards, so a user's own numpy
work keeps the library's threads.  threadpoolctl does the setting; its
controller is made once per process (about 1.5 ms), a limit and its
restoration then cost some 20 µs.
"""

from __future__ import annotations

import contextlib
import functools
import os
import threading
from collections.abc import Callable, Iterator

__all__ = ["limited_blas_threads", "with_limited_blas_threads", "BLAS_THREADS_VARIABLE",
           "blas_thread_count"]

#: Environment variable: a positive integer (default 1) or ``default`` (the
#: BLAS library's own choice, no limit).
BLAS_THREADS_VARIABLE = "HPAMD_BLAS_THREADS"

_state = threading.local()
_controller = []


def blas_thread_count() -> int | None:
    """The threads ``HPAMD_BLAS_THREADS`` asks for (None: ``default``, no limit).

    Returns
    -------
    int or None

    Raises
    ------
    ValueError
        If the variable is neither a positive integer nor ``default``.
    """
    text = os.environ.get(BLAS_THREADS_VARIABLE, "1").strip()
    if text.lower() == "default":
        return None
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise ValueError(f"{BLAS_THREADS_VARIABLE}={text!r}: must be a positive integer or "
                         f"'default'")
    return n


def _blas_libraries() -> list:
    if not _controller:
        # Deferred: threadpoolctl inspects the loaded libraries, so scipy's
        # own OpenBLAS must be loaded first (or it would keep its threads).
        import scipy.linalg  # noqa: F401
        from threadpoolctl import ThreadpoolController

        _controller.append(ThreadpoolController().select(user_api="blas").lib_controllers)
    return _controller[0]


@contextlib.contextmanager
def limited_blas_threads() -> Iterator[None]:
    """Run the block with ``HPAMD_BLAS_THREADS`` BLAS threads (default 1), then restore.

    Nested blocks set the limit once; ``HPAMD_BLAS_THREADS=default`` leaves
    the library's threads alone.
    """
    n = blas_thread_count()
    depth = getattr(_state, "depth", 0)
    if n is None or depth:
        _state.depth = depth + 1
        try:
            yield
        finally:
            _state.depth -= 1
        return
    libraries = _blas_libraries()
    before = [lib.get_num_threads() for lib in libraries]
    for lib, threads in zip(libraries, before, strict=True):
        if threads != n:
            lib.set_num_threads(n)
    _state.depth = 1
    try:
        yield
    finally:
        _state.depth = 0
        for lib, threads in zip(libraries, before, strict=True):
            if threads != n:
                lib.set_num_threads(threads)


def with_limited_blas_threads(function: Callable) -> Callable:
    """Decorate ``function`` to run inside :func:`limited_blas_threads`.

    Parameters
    ----------
    function : callable

    Returns
    -------
    callable
        The same signature and docstring.
    """
    @functools.wraps(function)
    def limited(*args, **kwargs):
        with limited_blas_threads():
            return function(*args, **kwargs)

    return limited
