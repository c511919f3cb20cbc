"""Checks of output paths: no link followed, plain names, folders that can be made.

The toolbox writes only where the user said: an output is never written
through a symbolic link (:func:`check_not_symlink`), a name that becomes a
folder is a plain name (:func:`plain_name_problem`), and an output under a
file or in a missing folder is refused naming the option
(:func:`check_can_create`, :func:`check_parent_exists`), before any work.
:mod:`control_design.files` writes the outputs.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["NotOwnedError", "SymlinkError", "check_not_symlink", "plain_name_problem",
           "check_parent_exists", "check_can_create", "make_folder"]


class NotOwnedError(FileExistsError):
    """An output would replace or remove a file the toolbox did not write."""


class SymlinkError(NotOwnedError):
    """An output, lock or temporary would be written or removed through a symbolic link."""


def check_not_symlink(path, what: str = "") -> None:
    """Refuse ``path`` if it is a symbolic link (an output is never written through one).

    Parameters
    ----------
    path : str or os.PathLike
        The output file or folder.
    what : str, optional
        What it is, named in the message.

    Raises
    ------
    SymlinkError
        Naming the path and where it points.
    """
    path = Path(path)
    if path.is_symlink():
        label = f"{what} {path}" if what else str(path)
        try:
            target = os.readlink(path)
        except OSError:  # pragma: no cover - removed meanwhile
            target = "?"
        raise SymlinkError(f"{label}: is a symbolic link (to {target}); hpamd does not write "
                           f"or remove anything through a link: remove the link or choose "
                           f"another output")


def plain_name_problem(name: str) -> str | None:
    """Why ``name`` cannot name a file or folder in the current folder (None: it can).

    A plain name has no path separator, is not ``.`` or ``..``, not absolute
    (no drive either) and holds no NUL: an output named after it stays where
    the user runs the command.

    Parameters
    ----------
    name : str
        The proposed file or folder name.

    Returns
    -------
    str or None
        The reason, or None for a plain name.
    """
    if "/" in name or "\\" in name or "\0" in name:
        return "must be a plain name, without / or \\ (it names the output folder)"
    if name.strip(".") == "":
        return "must be a plain name, not . or .. (it names the output folder)"
    if os.path.isabs(name) or os.path.splitdrive(name)[0]:
        return "must be a plain name, not an absolute path (it names the output folder)"
    return None


def check_parent_exists(path, what: str = "") -> None:
    """Refuse an output file whose folder does not exist (rather than create it silently).

    Parameters
    ----------
    path : str or os.PathLike
        The output file.
    what : str, optional
        What the file is, named in the message (e.g. ``"--out"``).

    Raises
    ------
    FileNotFoundError
        Naming the missing folder.
    """
    path = Path(path)
    label = f"{what} {path}" if what else str(path)
    parent = path.absolute().parent
    if not parent.is_dir():
        raise FileNotFoundError(f"{label}: folder {parent} does not exist; create it first")


def check_can_create(folder, what: str = "") -> None:
    """Refuse an output folder under a file (``notes.txt/out``): it could not be made.

    Parameters
    ----------
    folder : str or os.PathLike
        The output folder.
    what : str, optional
        What it is, named in the message.

    Raises
    ------
    NotOwnedError
        Naming the file in the way.
    """
    folder = Path(folder)
    blocker = next((p for p in (folder, *folder.absolute().parents)
                    if p.exists() and not p.is_dir()), None)
    if blocker is not None:
        label = f"{what} {folder}" if what else str(folder)
        raise NotOwnedError(f"{label}: cannot create the folder: {blocker} is a file")


def make_folder(path) -> Path:
    """Create folder ``path`` and its parents (the umask's mode) if missing.

    Parameters
    ----------
    path : str or os.PathLike
        The folder.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    NotOwnedError
        A file stands where a folder of the path should be (named in the message).
    """
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)  # mode 0o777 & ~umask
    except (FileExistsError, NotADirectoryError):
        # A file where a folder of the path should be: name it, not "[Errno 17]".
        blocker = next((p for p in (path, *path.parents) if p.exists() and not p.is_dir()),
                       path)
        raise NotOwnedError(f"{path}: cannot create the folder: {blocker} is a file") from None
    return path
