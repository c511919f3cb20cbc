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

Temporaries and ``.old`` folders are listed in the manifest of their folder
while they exist (``"temporaries"``): a killed writer's leftovers are
removed by the next writer only when listed there, so a user's file of the
same pattern is never removed.  Nothing is written or removed through a
symbolic link: a link where a lock, a chunk folder or an output would go is
refused (:func:`check_not_symlink`), locks are opened with ``O_NOFOLLOW``.
"""

from __future__ import annotations

import contextlib
import fnmatch
import json
import os
import shutil
import stat
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path

from .paths import (  # the path checks, re-exported beside the writers
    NotOwnedError,
    SymlinkError,
    check_can_create,
    check_not_symlink,
    check_parent_exists,
    plain_name_problem,
)

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows: an exclusive lock file instead
    fcntl = None

__all__ = ["atomic_file", "atomic_write_text", "atomic_directory", "atomic_files",
           "output_lock", "OutputBusyError", "remove_stale_temporaries",
           "MANIFEST_NAME", "NotOwnedError", "owned_files", "foreign_files",
           "record_owned", "check_replaceable_file", "check_replaceable_folder",
           "check_parent_exists", "check_not_symlink", "SymlinkError", "listed_temporaries",
           "plain_name_problem", "check_can_create"]

#: The manifest of a folder: the names of the files the toolbox wrote there.
MANIFEST_NAME = ".hpamd-manifest.json"


class OutputBusyError(OSError):
    """Another process is writing the same output."""


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _manifest_lists(folder) -> tuple[set[str], set[str]]:
    """(files, temporaries) the manifest of ``folder`` lists; both empty without one.

    An unreadable manifest, or one that is a symbolic link, lists nothing: the
    safe reading.
    """
    path = Path(folder) / MANIFEST_NAME
    try:
        if path.is_symlink():
            return set(), set()
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return set(), set()
    out = []
    for key in ("files", "temporaries"):
        names = doc.get(key) if isinstance(doc, dict) else None
        out.append({f for f in names if isinstance(f, str)} if isinstance(names, list)
                   else set())
    return out[0], out[1]


def owned_files(folder) -> set[str]:
    """The names (relative POSIX paths) the manifest of ``folder`` lists; empty without one.

    An entry ending in ``/`` is a sub-folder the toolbox created (a study's
    ``chunks/``).  An unreadable manifest owns nothing: the safe reading.
    """
    return _manifest_lists(folder)[0]


def listed_temporaries(folder) -> set[str]:
    """The temporaries (and ``.old`` folders) the manifest of ``folder`` lists as the toolbox's."""
    return _manifest_lists(folder)[1]


def _write_manifest(folder: Path, files: set[str], temporaries: set[str]) -> Path:
    path = folder / MANIFEST_NAME
    if path.is_dir() and not path.is_symlink():
        raise NotOwnedError(f"{path}: is a folder, not the toolbox's manifest; not replacing "
                            f"it: move it or choose another output")
    if not files and not temporaries:  # nothing to list: no manifest left behind
        if path.is_file() and not path.is_symlink():
            path.unlink()
        return path
    doc = {"written_by": "hpamd",
           "note": "files in this folder written by hpamd; it replaces or removes only these",
           "files": sorted(files)}
    if temporaries:
        doc["temporaries"] = sorted(temporaries)
    with atomic_file(path, listed=False) as tmp:
        tmp.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    return path


def _list_temporaries(folder: Path, add=(), drop=()) -> None:
    """Add ``add`` to and remove ``drop`` from the temporaries the manifest of ``folder`` lists."""
    files, temps = _manifest_lists(folder)
    new = (temps | set(add)) - set(drop)
    if new != temps:
        _write_manifest(folder, files, new)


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
    current, temporaries = _manifest_lists(folder)
    return _write_manifest(folder, (set() if replace else current) | set(names), temporaries)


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
    check_not_symlink(path, what)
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


def _make_dir(path: Path) -> None:
    try:
        path.mkdir(parents=True, exist_ok=True)  # mode 0o777 & ~umask
    except (FileExistsError, NotADirectoryError):
        # A file where a folder of the path should be: name it, not "[Errno 17]".
        blocker = next((p for p in (path, *path.parents) if p.exists() and not p.is_dir()),
                       path)
        raise NotOwnedError(f"{path}: cannot create the folder: {blocker} is a file") from None


def _new_temporary(path: Path, suffix: str = ".tmp", folder: bool = False,
                   listed: bool = True) -> Path:
    """A new temporary ``.<name>.<random><suffix>`` beside ``path``, listed in its manifest.

    ``mkstemp``/``mkdtemp`` create it exclusively (never an existing file or a
    link's target); listed, a later writer may remove it if this one is killed.
    """
    prefix = f".{path.name}."
    if folder:
        tmp = Path(tempfile.mkdtemp(dir=path.parent, prefix=prefix, suffix=suffix))
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp's 0700 is not what a user expects
    else:
        fd, name = tempfile.mkstemp(dir=path.parent, prefix=prefix, suffix=suffix)
        os.close(fd)
        tmp = Path(name)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp's 0600 is not what a user expects
    if listed:
        try:
            _list_temporaries(path.parent, add=[tmp.name])
        except BaseException:
            _remove_own(tmp)
            raise
    return tmp


def _remove_own(path: Path) -> None:
    """Remove a temporary of ours (a folder with its contents); never a link's target."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return
    if stat.S_ISDIR(st.st_mode):
        shutil.rmtree(path, ignore_errors=True)  # does not follow links inside
    else:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(path)


def _unlist(paths: Sequence[Path]) -> None:
    by_folder: dict[Path, list[str]] = {}
    for p in paths:
        by_folder.setdefault(p.parent, []).append(p.name)
    for folder, names in by_folder.items():
        with contextlib.suppress(FileNotFoundError):
            _list_temporaries(folder, drop=names)


@contextlib.contextmanager
def atomic_file(path, *, listed: bool = True) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it to ``path`` on success.

    On an exception the temporary file is removed and ``path`` is left as it
    was.  The file gets the permissions the umask gives a new file (mkstemp's
    0600 is not what a user expects of a result).  The temporary is listed in
    the folder's manifest while it exists (``listed=False``: the manifest's own).

    Raises
    ------
    SymlinkError
        ``path`` is a symbolic link.
    """
    path = Path(path)
    check_not_symlink(path)
    _make_dir(path.parent)
    tmp = _new_temporary(path, listed=listed)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        _remove_own(tmp)
        raise
    finally:
        if listed:
            _unlist([tmp])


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
    for path in paths:
        check_not_symlink(path)
    tmps: list[Path] = []
    try:
        for path in paths:
            _make_dir(path.parent)
            tmps.append(_new_temporary(path))
        yield list(tmps)
        for tmp, path in zip(tmps, paths, strict=True):
            os.replace(tmp, path)
    except BaseException:
        for tmp in tmps:
            _remove_own(tmp)
        raise
    finally:
        _unlist(tmps)


def _lock_path(out: Path) -> Path:
    return out.parent / f".{out.name}.lock"


#: What a lock file holds: a file of a lock's name holding anything else is a user's.
_LOCK_TEXT = b"hpamd output lock\n"


@contextlib.contextmanager
def output_lock(out) -> Iterator[Path]:
    """Hold the lock of output ``out`` (a file or folder) for the block; refuse if taken.

    The lock is ``.<name>.lock`` beside ``out``, an advisory ``flock`` where
    the system has one; it is removed when the block ends.  A second writer
    gets :class:`OutputBusyError` immediately: it should not wait, since its
    result would replace the first's.  A symbolic link of the lock's name is
    refused (:class:`SymlinkError`), never followed, and so is a file of that
    name that is not a lock.
    """
    out = Path(out).absolute()
    _make_dir(out.parent)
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


def remove_stale_temporaries(folder, names: Sequence[str]) -> list[Path]:
    """Remove the temporaries a killed writer left for ``names`` in ``folder``.

    ``names`` are output names or glob patterns (``"chunk-*.parquet"``); only
    ``.<name>.*.tmp`` files and folders (and ``.<name>.*.old`` folders) that
    the folder's manifest lists as the toolbox's temporaries are removed: a
    user's file of the same pattern, the outputs themselves and anything
    reached through a symbolic link are left alone.  Call it holding
    :func:`output_lock`, so that no live writer's temporary is taken for a
    stale one.
    """
    folder = Path(folder)
    removed: list[Path] = []
    if folder.is_symlink() or not folder.is_dir():
        return removed
    patterns = [p for name in names for p in (f".{name}.*.tmp", f".{name}.*.old")]
    gone = []
    for entry in sorted(listed_temporaries(folder)):
        if "/" in entry or os.sep in entry or entry in ("", ".", ".."):
            gone.append(entry)  # not a name in this folder: never followed
            continue
        if not any(fnmatch.fnmatchcase(entry, p) for p in patterns):
            continue
        path = folder / entry
        try:
            st = os.lstat(path)
        except FileNotFoundError:
            gone.append(entry)
            continue
        if stat.S_ISLNK(st.st_mode):
            continue  # a link where a temporary was: not followed, not removed
        _remove_own(path)
        removed.append(path)
        gone.append(entry)
    if gone:
        _list_temporaries(folder, drop=gone)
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
    check_replaceable_folder(out)
    parent = out.resolve().parent
    _make_dir(parent)
    with output_lock(out):
        remove_stale_temporaries(parent, [out.name])
        check_replaceable_folder(out)  # again, under the lock
        with _swap_directory(parent / out.name, parent) as tmp:
            yield tmp
            written = [p.relative_to(tmp).as_posix() for p in sorted(tmp.rglob("*"))
                       if p.is_file() and p.name != MANIFEST_NAME]
            record_owned(tmp, written, replace=True)


@contextlib.contextmanager
def _swap_directory(out: Path, parent: Path) -> Iterator[Path]:
    tmp = _new_temporary(out, folder=True)
    try:
        yield tmp
    except BaseException:
        _remove_own(tmp)
        _unlist([tmp])
        raise
    old = None
    if out.exists():
        # An empty folder of ours that the old one is renamed over (rename(2)
        # replaces an empty folder), then removed.
        old = _new_temporary(out, suffix=".old", folder=True)
        os.replace(out, old)
    os.replace(tmp, out)
    _unlist([tmp])
    if old is not None:
        _remove_own(old)
        _unlist([old])
