"""Output files written completely or not at all, by one writer at a time.

A file is written to a temporary name beside it and renamed over it
(:func:`atomic_file`); a set of files that belong together, such as the
controller and structure FMUs, is renamed into place only when all of them
are complete (:func:`atomic_files`); a folder is built beside the old one and
swapped in (:func:`atomic_directory`).  Concurrent writers of one output take
its lock (:func:`output_lock`): the second is refused at once, before it does
any work, with an error naming the output, so that two runs never leave a
mixed result or each other's temporary folders.  Whoever holds the lock may
remove the temporaries a killed writer left (:func:`remove_stale_temporaries`).

Ownership: the toolbox replaces or removes only files it wrote.  Every folder
it writes into holds a manifest, ``.hpamd-manifest.json``, listing the names
it wrote there (:func:`record_owned`).  A file of the same name as an output
that the manifest does not list is refused, never replaced
(:func:`check_replaceable_file`); a folder replaced as a whole (``hpamd
reproduce --out``) is refused when it holds anything the manifest does not
list (:func:`check_replaceable_folder`).  Other files in a folder the toolbox
writes into are left untouched.  Folders are created with the umask's mode.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows: an exclusive lock file instead
    fcntl = None

__all__ = ["atomic_file", "atomic_write_text", "atomic_directory", "atomic_files",
           "output_lock", "OutputBusyError", "remove_stale_temporaries",
           "MANIFEST_NAME", "NotOwnedError", "owned_files", "foreign_files",
           "record_owned", "check_replaceable_file", "check_replaceable_folder",
           "check_parent_exists"]

#: The manifest of a folder: the names of the files the toolbox wrote there.
MANIFEST_NAME = ".hpamd-manifest.json"


class OutputBusyError(OSError):
    """Another process is writing the same output."""


class NotOwnedError(FileExistsError):
    """An output would replace or remove a file the toolbox did not write."""


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def owned_files(folder) -> set[str]:
    """The names (relative POSIX paths) the manifest of ``folder`` lists; empty without one.

    An entry ending in ``/`` is a sub-folder the toolbox created (a study's
    ``chunks/``).  An unreadable manifest owns nothing: the safe reading.
    """
    try:
        doc = json.loads((Path(folder) / MANIFEST_NAME).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return set()
    files = doc.get("files") if isinstance(doc, dict) else None
    return {f for f in files if isinstance(f, str)} if isinstance(files, list) else set()


def _bookkeeping(name: str) -> bool:
    """The manifest, a lock or a temporary of this module (``.<name>.<random>.tmp``)."""
    return name == MANIFEST_NAME or (name.startswith(".") and name.count(".") >= 2 and (
        name.endswith((".lock", ".tmp", ".old"))))


def foreign_files(folder) -> list[str]:
    """What ``folder`` holds that its manifest does not list (files and empty folders)."""
    folder = Path(folder)
    owned = owned_files(folder)
    owned_dirs = {f for f in owned if f.endswith("/")}
    foreign = []
    for path in sorted(folder.rglob("*")):
        rel = path.relative_to(folder).as_posix()
        if any(_bookkeeping(part) for part in rel.split("/")):
            continue
        if any(rel.startswith(d) for d in owned_dirs):
            continue
        if path.is_dir() and not path.is_symlink():
            if f"{rel}/" in owned or any(f.startswith(f"{rel}/") for f in owned):
                continue
        elif rel in owned:
            continue
        foreign.append(rel)
    return foreign


def record_owned(folder, names: Sequence[str], *, replace: bool = False) -> Path:
    """Add ``names`` to the manifest of ``folder`` (or make them its whole list); return it."""
    folder = Path(folder)
    current = set() if replace else owned_files(folder)
    doc = {"written_by": "hpamd",
           "note": "files in this folder written by hpamd; it replaces or removes only these",
           "files": sorted(current | set(names))}
    return atomic_write_text(folder / MANIFEST_NAME, json.dumps(doc, indent=2) + "\n")


def _few(names: Sequence[str]) -> str:
    shown = ", ".join(names[:3])
    return shown + (f" and {len(names) - 3} more" if len(names) > 3 else "")


def check_replaceable_file(path, what: str = "") -> None:
    """Refuse ``path`` as an output if it exists and the toolbox did not write it.

    Raises
    ------
    NotOwnedError
        ``path`` is a folder, or a file its folder's manifest does not list.
    """
    path = Path(path)
    label = f"{what} {path}" if what else str(path)
    if path.is_dir():
        raise NotOwnedError(f"{label}: is a folder; not replacing it")
    if (path.exists() or path.is_symlink()) and path.name not in owned_files(path.parent):
        raise NotOwnedError(f"{label}: exists and was not written by hpamd (not listed in "
                            f"{path.parent / MANIFEST_NAME}); not replacing it: move it or "
                            f"choose another path")


def check_replaceable_folder(out, what: str = "") -> None:
    """Refuse folder ``out`` as an output replaced as a whole unless the toolbox wrote all of it.

    Raises
    ------
    NotOwnedError
        ``out`` is a file, or holds a file its manifest does not list.
    """
    out = Path(out)
    label = f"{what} {out}" if what else str(out)
    if out.is_symlink() or (out.exists() and not out.is_dir()):
        raise NotOwnedError(f"{label}: exists and is not a folder; not replacing it")
    if out.is_dir():
        foreign = foreign_files(out)
        if foreign:
            raise NotOwnedError(f"{label}: holds files hpamd did not write ({_few(foreign)}); "
                                f"not replacing the folder: move them or choose another "
                                f"output folder")


def check_parent_exists(path, what: str = "") -> None:
    """Refuse an output file whose folder does not exist (rather than create it silently)."""
    path = Path(path)
    label = f"{what} {path}" if what else str(path)
    parent = path.absolute().parent
    if not parent.is_dir():
        raise FileNotFoundError(f"{label}: folder {parent} does not exist; create it first")


def _make_dir(path: Path) -> None:
    path.mkdir(parents=True, exist_ok=True)  # mode 0o777 & ~umask


@contextlib.contextmanager
def atomic_file(path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it to ``path`` on success.

    On an exception the temporary file is removed and ``path`` is left as it
    was.  The file gets the permissions the umask gives a new file (mkstemp's
    0600 is not what a user expects of a result).
    """
    path = Path(path)
    _make_dir(path.parent)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        os.chmod(tmp, 0o666 & ~_umask())
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_text(path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file and a rename."""
    with atomic_file(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


@contextlib.contextmanager
def atomic_files(paths: Sequence) -> Iterator[list[Path]]:
    """Yield temporary paths for ``paths``; rename them all into place on success.

    On an exception every temporary is removed and no file of ``paths`` is
    touched, so the set is replaced as one unit (both FMUs of a pair or
    neither).  Hold :func:`output_lock` of their folder to keep a concurrent
    writer from interleaving its renames with these.
    """
    paths = [Path(p) for p in paths]
    tmps: list[Path] = []
    try:
        for path in paths:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
            os.close(fd)
            tmps.append(Path(tmp))
            os.chmod(tmp, 0o666 & ~_umask())
        yield list(tmps)
        for tmp, path in zip(tmps, paths, strict=True):
            os.replace(tmp, path)
    except BaseException:
        for tmp in tmps:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        raise


def _lock_path(out: Path) -> Path:
    return out.parent / f".{out.name}.lock"


@contextlib.contextmanager
def output_lock(out) -> Iterator[Path]:
    """Hold the lock of output ``out`` (a file or folder) for the block; refuse if taken.

    The lock is ``.<name>.lock`` beside ``out``, an advisory ``flock`` where
    the system has one; it is removed when the block ends.  A second writer
    gets :class:`OutputBusyError` immediately: it should not wait, since its
    result would replace the first's.
    """
    out = Path(out).absolute()
    out.parent.mkdir(parents=True, exist_ok=True)
    lock = _lock_path(out)
    busy = OutputBusyError(f"{out}: another hpamd process is writing it (lock file "
                           f"{lock.name}); wait for it to finish or choose another output")
    for _ in range(10):  # retried only if the lock file was replaced while we took it
        if fcntl is None:  # pragma: no cover - Windows
            try:
                fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o666)
            except FileExistsError:
                raise busy from None
            break
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise busy from None
        try:
            same = os.stat(lock).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)  # the previous holder removed it after we opened it
    else:  # pragma: no cover - ten replacements in a row
        raise busy
    try:
        yield lock
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(lock)  # while still held: a new writer creates a new one
        os.close(fd)


def remove_stale_temporaries(folder, names: Sequence[str]) -> list[Path]:
    """Remove the temporaries this module left for ``names`` in ``folder`` (a killed writer).

    ``names`` are output names or glob patterns (``"chunk-*.parquet"``); only
    ``.<name>.*.tmp`` files and folders (and ``.<name>.*.old`` folders) match,
    never the outputs themselves.  Call it holding :func:`output_lock`, so that
    no live writer's temporary is taken for a stale one.
    """
    folder = Path(folder)
    removed = []
    if not folder.is_dir():
        return removed
    for name in names:
        for pattern in (f".{name}.*.tmp", f".{name}.*.old"):
            for path in folder.glob(pattern):
                if path.is_dir() and not path.is_symlink():
                    shutil.rmtree(path, ignore_errors=True)
                else:
                    with contextlib.suppress(FileNotFoundError):
                        path.unlink()
                removed.append(path)
    return removed


@contextlib.contextmanager
def atomic_directory(out) -> Iterator[Path]:
    """Yield a temporary folder that replaces ``out`` only if the block succeeds.

    The folder is created beside ``out`` (same file system, so the final
    rename is atomic).  On an exception it is removed and ``out`` is left as
    it was.  The block holds :func:`output_lock` of ``out``: a concurrent
    writer is refused before it starts, and the temporaries of a writer that
    was killed are removed first.
    """
    out = Path(out)
    parent = out.resolve().parent
    parent.mkdir(parents=True, exist_ok=True)
    check_replaceable_folder(out)
    with output_lock(out):
        remove_stale_temporaries(parent, [out.name])
        check_replaceable_folder(out)  # again, under the lock
        with _swap_directory(out, parent) as tmp:
            yield tmp
            written = [p.relative_to(tmp).as_posix() for p in sorted(tmp.rglob("*"))
                       if p.is_file() and p.name != MANIFEST_NAME]
            record_owned(tmp, written, replace=True)


@contextlib.contextmanager
def _swap_directory(out: Path, parent: Path) -> Iterator[Path]:
    tmp = Path(tempfile.mkdtemp(dir=parent, prefix=f".{out.name}.", suffix=".tmp"))
    os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp's 0700 is not what a user expects
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    old = None
    if out.exists():
        old = Path(tempfile.mkdtemp(dir=parent, prefix=f".{out.name}.", suffix=".old"))
        os.rmdir(old)
        os.replace(out, old)
    os.replace(tmp, out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
