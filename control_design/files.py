"""Output files written completely or not at all, by one writer at a time.

A file is written to a temporary name beside it and renamed over it
(:func:`atomic_file`); a set of files that belong together, such as the
controller and structure FMUs, is renamed into place only when all of them
are complete (:func:`atomic_files`); a folder is built beside the old one and
swapped in (:func:`atomic_directory`).  Concurrent writers of one output take
its lock (:func:`output_lock`): the second is refused at once, before it does
any work, with an error naming the output, so that two runs never leave a
mixed result or each other's temporary folders (:mod:`control_design.locks`,
re-exported here).  Whoever holds the lock may
remove the temporaries a killed writer left (:func:`remove_stale_temporaries`).

Ownership: the toolbox replaces or removes only files it wrote.  Every folder
it writes into holds a manifest, ``.hpamd-manifest.json``, listing the names
it wrote there (:func:`record_owned`).  A file of the same name as an output
that the manifest does not list is refused, never replaced
(:func:`check_replaceable_file`); a folder replaced as a whole (``hpamd
reproduce --out``) is refused when it holds anything the manifest does not
list (:func:`check_replaceable_folder`; the manifest is read in
:mod:`control_design.manifest`, re-exported here).  Other files in a folder the toolbox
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

from .locks import OutputBusyError, output_lock
from .manifest import (
    MANIFEST_NAME,
    check_replaceable_file,
    check_replaceable_folder,
    foreign_files,
    listed_temporaries,
    manifest_lists,
    owned_files,
)
from .paths import (  # the path checks, re-exported beside the writers
    NotOwnedError,
    SymlinkError,
    check_can_create,
    check_not_symlink,
    check_parent_exists,
    make_folder,
    plain_name_problem,
)

__all__ = ["atomic_file", "atomic_write_text", "atomic_directory", "atomic_files",
           "output_lock", "OutputBusyError", "remove_stale_temporaries",
           "MANIFEST_NAME", "NotOwnedError", "owned_files", "foreign_files",
           "record_owned", "check_replaceable_file", "check_replaceable_folder",
           "check_parent_exists", "check_not_symlink", "SymlinkError", "listed_temporaries",
           "plain_name_problem", "check_can_create"]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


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
    files, temps = manifest_lists(folder)
    new = (temps | set(add)) - set(drop)
    if new != temps:
        _write_manifest(folder, files, new)


def record_owned(folder, names: Sequence[str], *, replace: bool = False) -> Path:
    """Add ``names`` to the manifest of ``folder`` (or make them its whole list).

    Parameters
    ----------
    folder : str or os.PathLike
        The folder the toolbox wrote into.
    names : sequence of str
        Relative POSIX paths of what it wrote (``"chunks/"``: a sub-folder).
    replace : bool
        The names become the manifest's whole list (default: added to it).

    Returns
    -------
    Path
        The manifest (removed when it would list nothing).
    """
    folder = Path(folder)
    current, temporaries = manifest_lists(folder)
    return _write_manifest(folder, (set() if replace else current) | set(names), temporaries)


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

    Parameters
    ----------
    path : str or os.PathLike
        The output file.
    listed : bool
        List the temporary in the folder's manifest while it exists.

    Yields
    ------
    Path
        The temporary to write.

    Raises
    ------
    SymlinkError
        ``path`` is a symbolic link.
    """
    path = Path(path)
    check_not_symlink(path)
    make_folder(path.parent)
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
    """Write ``text`` to ``path`` through a temporary file and a rename.

    Parameters
    ----------
    path : str or os.PathLike
        The output file.
    text : str
        Its whole content, written as UTF-8.

    Returns
    -------
    Path
        ``path``.
    """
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

    Parameters
    ----------
    paths : sequence of str or os.PathLike
        The output files.

    Yields
    ------
    list of Path
        One temporary per output, in the order of ``paths``.
    """
    paths = [Path(p) for p in paths]
    for path in paths:
        check_not_symlink(path)
    tmps: list[Path] = []
    try:
        for path in paths:
            make_folder(path.parent)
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


def remove_stale_temporaries(folder, names: Sequence[str]) -> list[Path]:
    """Remove the temporaries a killed writer left for ``names`` in ``folder``.

    ``names`` are output names or glob patterns (``"chunk-*.parquet"``); only
    ``.<name>.*.tmp`` files and folders (and ``.<name>.*.old`` folders) that
    the folder's manifest lists as the toolbox's temporaries are removed: a
    user's file of the same pattern, the outputs themselves and anything
    reached through a symbolic link are left alone.  Call it holding
    :func:`output_lock`, so that no live writer's temporary is taken for a
    stale one.

    Parameters
    ----------
    folder : str or os.PathLike
        The folder of the outputs.
    names : sequence of str
        Output names or glob patterns.

    Returns
    -------
    list of Path
        The temporaries removed.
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

    Parameters
    ----------
    out : str or os.PathLike
        The output folder, replaced as a whole (refused if it holds a file the
        toolbox did not write: :func:`check_replaceable_folder`).

    Yields
    ------
    Path
        The temporary folder to fill.
    """
    out = Path(out)
    check_replaceable_folder(out)
    parent = out.resolve().parent
    make_folder(parent)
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
