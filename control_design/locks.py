"""The lock of an output: one writer at a time, the second refused at once.

Concurrent writers of one output take its lock (:func:`output_lock`): the
second gets :class:`OutputBusyError` before it does any work, with an error
naming the output, so that two runs never leave a mixed result or each
other's temporary folders.  :mod:`control_design.files` writes the outputs
under it and re-exports both names.
"""

from __future__ import annotations

import contextlib
import os
import stat
from collections.abc import Iterator
from pathlib import Path

from .paths import NotOwnedError, check_not_symlink, make_folder

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows: an exclusive lock file instead
    fcntl = None

__all__ = ["output_lock", "OutputBusyError"]


class OutputBusyError(OSError):
    """Another process is writing the same output."""


def _lock_path(out: Path) -> Path:
    return out.parent / f".{out.name}.lock"


#: What a lock file holds: a file of a lock's name holding anything else is a user's.
_LOCK_TEXT = b"hpamd output lock\n"


@contextlib.contextmanager
def output_lock(out) -> Iterator[Path]:
    """Hold the lock of output ``out`` (a file or folder) for the block; refuse if taken.

    Parameters
    ----------
    out : str or os.PathLike
        The output (file or folder) the block writes.

    Yields
    ------
    Path
        The lock file, ``.<name>.lock`` beside ``out``.

    Raises
    ------
    OutputBusyError
        Another process holds the lock.
    SymlinkError, NotOwnedError
        The lock's name is a symbolic link, or a file that is not a lock.

    Notes
    -----
    The lock is ``.<name>.lock`` beside ``out``, an advisory ``flock`` where
    the system has one; it is removed when the block ends.  A second writer
    gets :class:`OutputBusyError` immediately: it should not wait, since its
    result would replace the first's.  A symbolic link of the lock's name is
    refused (:class:`SymlinkError`), never followed, and so is a file of that
    name that is not a lock.
    """
    out = Path(out).absolute()
    make_folder(out.parent)
    lock = _lock_path(out)
    check_not_symlink(lock, "lock file")
    busy = OutputBusyError(f"{out}: another hpamd process is writing it (lock file "
                           f"{lock.name}); wait for it to finish or choose another output")
    nofollow = getattr(os, "O_NOFOLLOW", 0)
    for _ in range(10):  # retried only if the lock file was replaced while we took it
        if fcntl is None:  # pragma: no cover - Windows
            try:
                fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o666)
            except FileExistsError:
                raise busy from None
            break
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | nofollow, 0o666)
        except OSError as exc:
            if lock.is_symlink():  # made a link since the check: still not followed
                check_not_symlink(lock, "lock file")
            raise OSError(f"lock file {lock}: {exc.strerror or exc}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise busy from None
        try:
            same = os.stat(lock, follow_symlinks=False).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)  # the previous holder removed it after we opened it
    else:  # pragma: no cover - ten replacements in a row
        raise busy
    try:
        _claim_lock(fd, lock)
    except BaseException:
        os.close(fd)
        raise
    try:
        yield lock
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(lock)  # while still held: a new writer creates a new one
        os.close(fd)


def _claim_lock(fd: int, lock: Path) -> None:
    """Mark a new lock file as hpamd's; refuse a file of that name that is someone else's."""
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        raise NotOwnedError(f"lock file {lock}: is not a regular file; not using it")
    if st.st_size == 0:
        os.write(fd, _LOCK_TEXT)
        return
    head = os.pread(fd, len(_LOCK_TEXT) + 1, 0)
    if head != _LOCK_TEXT:
        raise NotOwnedError(f"lock file {lock}: exists and was not written by hpamd; not "
                            f"using or removing it: move it or choose another output")
