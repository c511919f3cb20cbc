"""glibc's heap kept between the engine's allocations: the studies' batches, the public calls.

Each batch of a study allocates and frees temporaries of a few MiB (the
states and outputs of 16 cases over a record).  A fresh glibc process serves
blocks above its mmap threshold (128 KiB until a larger mmapped block has
been freed) with ``mmap`` and gives freed memory above its trim threshold
back to the system, so every batch faults its pages in again: an in-process
study of 10,000 cases took 10.6-13.7 s here, 3-6 s of it in the kernel for
1.1-1.4 million page faults, against 4.4-7.2 s and 5,000-19,000 faults with
the heap kept (``benchmarks/bench_study.py --cases 10000``: 5.3 s).

The same holds for one response: for a 20-storey building over El Centro
each call of :func:`~control_design.response.simulate` allocates some 3 MiB
in blocks of about 1 MiB; with glibc's defaults a script that drops each
response before the next gives them back to the system and faults them in
again (528 page faults a call, 2.6 ms against 1.2 ms with the heap kept).

:func:`keep_heap` sets the two thresholds to 32 MiB and 64 MiB (once per
process; the response engine calls it); :func:`kept_heap` does so for a
study's run and afterwards gives the heap's free memory back
(``malloc_trim``).  These are the values glibc's own dynamic thresholds reach
in any process that has freed a 32 MiB block (its maximum on 64-bit
systems: the mmap threshold becomes the freed block's size, the trim
threshold twice that), and glibc never lowers them again; so a caller's
process is left as glibc itself may leave it.  The worker processes of a
LocalCluster start with the same values (:func:`malloc_environment`).  Only
glibc has these settings (ctypes: no library offers them); elsewhere, or
with ``HPAMD_HEAP=default``, nothing is changed.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import os
import sys
from collections.abc import Iterator

__all__ = ["keep_heap", "kept_heap", "heap_kept", "malloc_environment", "HEAP_VARIABLE",
           "MMAP_THRESHOLD_BYTES", "TRIM_THRESHOLD_BYTES"]

#: Environment variable: ``default`` leaves glibc's heap settings alone.
HEAP_VARIABLE = "HPAMD_HEAP"
#: Blocks below this come from the heap, not from ``mmap`` (glibc's
#: ``DEFAULT_MMAP_THRESHOLD_MAX`` on 64-bit systems).
MMAP_THRESHOLD_BYTES = 32 << 20
#: Free memory at the heap's top beyond this goes back to the system.
TRIM_THRESHOLD_BYTES = 2 * MMAP_THRESHOLD_BYTES

# mallopt's parameter numbers (glibc's malloc.h).
_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3

@functools.cache
def _glibc_library():
    """The process's glibc (its ``mallopt`` and ``malloc_trim``), or None."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        process = ctypes.CDLL(None)
    except OSError:
        return None
    # gnu_get_libc_version: glibc, not musl (which has no mallopt thresholds).
    names = ("gnu_get_libc_version", "mallopt", "malloc_trim")
    return process if all(hasattr(process, name) for name in names) else None


def heap_kept() -> bool:
    """Whether ``HPAMD_HEAP`` asks for the kept heap (``kept``, the default).

    Returns
    -------
    bool

    Raises
    ------
    ValueError
        If ``HPAMD_HEAP`` is neither ``kept`` nor ``default``.
    """
    text = os.environ.get(HEAP_VARIABLE, "kept").strip().lower()
    if text not in ("kept", "default"):
        raise ValueError(f"{HEAP_VARIABLE}={text!r}: must be 'kept' or 'default'")
    return text == "kept"


def malloc_environment() -> dict[str, str]:
    """glibc's environment variables for a worker process that keeps its heap.

    Returns
    -------
    dict of str -> str
        ``MALLOC_MMAP_THRESHOLD_`` and ``MALLOC_TRIM_THRESHOLD_`` (bytes), or
        nothing with ``HPAMD_HEAP=default``.
    """
    if not heap_kept():
        return {}
    return {"MALLOC_MMAP_THRESHOLD_": str(MMAP_THRESHOLD_BYTES),
            "MALLOC_TRIM_THRESHOLD_": str(TRIM_THRESHOLD_BYTES)}


def keep_heap() -> bool:
    """Set glibc's mmap and trim thresholds to the kept values (once per process).

    Nothing is done off glibc or with ``HPAMD_HEAP=default``.

    Returns
    -------
    bool
        Whether the thresholds are the kept ones.

    Raises
    ------
    ValueError
        If ``HPAMD_HEAP`` is neither ``kept`` nor ``default``.
    """
    return heap_kept() and _set_thresholds()


@functools.cache
def _set_thresholds() -> bool:
    lib = _glibc_library()
    if lib is None:
        return False
    lib.mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)
    lib.mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES)
    return True


@contextlib.contextmanager
def kept_heap() -> Iterator[None]:
    """Keep glibc's heap between allocations for the duration of the block.

    The thresholds of :func:`keep_heap`; on leaving, the heap's free memory
    goes back to the system.  Nothing is done off glibc or with
    ``HPAMD_HEAP=default``.

    Yields
    ------
    None

    Raises
    ------
    ValueError
        If ``HPAMD_HEAP`` is neither ``kept`` nor ``default``.
    """
    if not keep_heap():
        yield
        return
    try:
        yield
    finally:
        _glibc_library().malloc_trim(0)
