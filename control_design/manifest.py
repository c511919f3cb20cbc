"""Which files of a folder are the toolbox's: its manifest, read, and the checks it makes.

Every folder the toolbox writes into holds a manifest, ``.hpamd-manifest.json``,
listing the names it wrote there (written by
:func:`control_design.files.record_owned`), and the temporaries and ``.old``
folders it has there while they exist.  A file of the same name as an output
that the manifest does not list is refused, never replaced
(:func:`check_replaceable_file`); a folder replaced as a whole is refused when
it holds anything the manifest does not list (:func:`check_replaceable_folder`).
:mod:`control_design.files` re-exports these names beside the writers.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from .paths import NotOwnedError, check_not_symlink

__all__ = ["MANIFEST_NAME", "manifest_lists", "owned_files", "listed_temporaries",
           "foreign_files", "check_replaceable_file", "check_replaceable_folder"]

#: The manifest of a folder: the names of the files the toolbox wrote there.
MANIFEST_NAME = ".hpamd-manifest.json"


def manifest_lists(folder) -> tuple[set[str], set[str]]:
    """(files, temporaries) the manifest of ``folder`` lists; both empty without one.

    An unreadable manifest, or one that is a symbolic link, lists nothing: the
    safe reading.

    Parameters
    ----------
    folder : str or os.PathLike
        The folder whose manifest is read.

    Returns
    -------
    tuple of (set of str, set of str)
        :func:`owned_files` and :func:`listed_temporaries`.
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

    Parameters
    ----------
    folder : str or os.PathLike
        The folder whose manifest is read.

    Returns
    -------
    set of str
    """
    return manifest_lists(folder)[0]


def listed_temporaries(folder) -> set[str]:
    """The temporaries (and ``.old`` folders) the manifest of ``folder`` lists as the toolbox's.

    Parameters
    ----------
    folder : str or os.PathLike
        The folder whose manifest is read.

    Returns
    -------
    set of str
        Their names in ``folder``.
    """
    return manifest_lists(folder)[1]


def _bookkeeping(name: str) -> bool:
    """The manifest, a lock or a temporary of this module (``.<name>.<random>.tmp``)."""
    return name == MANIFEST_NAME or (name.startswith(".") and name.count(".") >= 2 and (
        name.endswith((".lock", ".tmp", ".old"))))


def foreign_files(folder) -> list[str]:
    """What ``folder`` holds that its manifest does not list (files and empty folders).

    Parameters
    ----------
    folder : str or os.PathLike
        The folder searched, with its sub-folders.

    Returns
    -------
    list of str
        Relative POSIX paths, sorted; the manifest, locks and temporaries left out.
    """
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


def _few(names: Sequence[str]) -> str:
    shown = ", ".join(names[:3])
    return shown + (f" and {len(names) - 3} more" if len(names) > 3 else "")


def check_replaceable_file(path, what: str = "") -> None:
    """Refuse ``path`` as an output if it exists and the toolbox did not write it.

    Parameters
    ----------
    path : str or os.PathLike
        The output file.
    what : str
        What the file is, for the message (an option's name, ``"--out"``).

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

    Parameters
    ----------
    out : str or os.PathLike
        The output folder.
    what : str
        What the folder is, for the message.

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
