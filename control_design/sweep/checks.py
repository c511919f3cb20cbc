"""The values of a study document: where each key is (file and line), what each value
may be, and the problems found, each naming its key."""


from __future__ import annotations

import math

import numpy as np

from ..source_lines import line_of
from ..work_limits import LIMITS, limit, steps_in

__all__ = ["Problems", "check_number", "check_unknown_keys", "grid_values", "check_delays"]


class Problems:
    """Collects problems, each prefixed with the file and line of its key.

    Parameters
    ----------
    source : str or None
        The study file (None: a document without a file, named "study").
    lines : dict or None
        ``key path -> line`` of the document's keys.
    max_cases : int, optional
        The case limit in force (default: the ``cases`` work limit).
    """

    def __init__(self, source: str | None, lines: dict[tuple, int] | None,
                 max_cases: int | None = None) -> None:
        self.source = source
        self.lines = lines or {}
        self.items: list[str] = []
        #: The case limit in force (``--max-cases``, else the ``cases`` work limit).
        self.max_cases = int(limit("cases")) if max_cases is None else int(max_cases)

    def over_limit(self, path: tuple, what: str, name: str = "cases") -> None:
        """Add "``what``, over the limit ..., raise it with ..." for the limit ``name``.

        Parameters
        ----------
        path : tuple
            The key's path in the document.
        what : str
            What is over the limit, in words.
        name : str
            The work limit (docs/WORK_LIMITS.md).
        """
        lim = LIMITS[name]
        bound = self.max_cases if name == "cases" else limit(name)
        self.add(path, f"{what}, over the limit of {bound:g} {lim.unit} ({lim.raise_hint()})")

    def where(self, path: tuple) -> str:
        """``file:line`` of a key (the file alone if its line is unknown).

        Parameters
        ----------
        path : tuple
            The key's path in the document.

        Returns
        -------
        str
        """
        line = line_of(self.lines, path)
        loc = self.source or "study"
        return f"{loc}:{line}" if line is not None else loc

    def add(self, path: tuple, message: str) -> None:
        """Add ``file:line: [table] key: message``.

        Parameters
        ----------
        path : tuple
            The key's path in the document.
        message : str
            What is wrong with it.
        """
        self.items.append(f"{self.where(path)}: {_label(path)}: {message}")


def _label(path: tuple) -> str:
    if not path:
        return "(top level)"
    out = f"[{path[0]}]"
    rest = list(path[1:])
    if rest and isinstance(rest[0], int):
        out = f"[[{path[0]}]] #{rest.pop(0) + 1}"
    if rest:
        out += " " + ".".join(str(p) for p in rest)
    return out


# --- values ---------------------------------------------------------------------

def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def check_number(p: Problems, path, v, *, positive=False, nonneg=False, integer=False):
    """A finite number (bool excluded), or None with a problem added.

    Parameters
    ----------
    p : Problems
        Where the problem is added.
    path : tuple
        The key's path in the document.
    v : object
        The value.
    positive, nonneg, integer : bool
        Also require ``v > 0``, ``v >= 0``, an integer.

    Returns
    -------
    float, int or None
        The value (float unless ``integer``); None if it has a problem.
    """
    if not _is_number(v) or (integer and not isinstance(v, int)):
        p.add(path, f"must be {'an integer' if integer else 'a number'}, got {v!r}")
        return None
    x = v if integer else float(v)
    if not math.isfinite(x):
        p.add(path, f"must be finite, got {v!r}")
        return None
    if positive and x <= 0:
        p.add(path, f"must be positive, got {v!r}")
        return None
    if nonneg and x < 0:
        p.add(path, f"must be non-negative, got {v!r}")
        return None
    return x


def check_unknown_keys(p: Problems, path: tuple, table: dict, allowed) -> None:
    """Add a problem for every key of ``table`` not in ``allowed``, listing those.

    Parameters
    ----------
    p : Problems
        Where the problems are added.
    path : tuple
        The table's path in the document.
    table : dict
        The table.
    allowed : sequence of str
        Its keys.
    """
    for key in table:
        if key not in allowed:
            p.add(path + (key,), f"unknown key {key!r}; allowed: {', '.join(allowed)}")


def grid_values(p: Problems, path: tuple, v, *, text=False, positive=False,
                 nonneg=False) -> list | None:
    """A grid axis: a value, a list of values, or {geomspace|linspace = [a, b], num = n}.

    Parameters
    ----------
    p : Problems
        Where the problems are added.
    path : tuple
        The key's path in the document.
    v : object
        The value as written.
    text : bool
        Strings (else numbers, finite).
    positive, nonneg : bool
        Numbers > 0, >= 0.

    Returns
    -------
    list or None
        The values, without repeats; None if they have a problem.
    """
    if isinstance(v, dict):
        check_unknown_keys(p, path, v, ("geomspace", "linspace", "num"))
        kinds = [k for k in ("geomspace", "linspace") if k in v]
        if text or len(kinds) != 1 or "num" not in v:
            p.add(path, "a range table needs exactly one of geomspace, linspace and num, "
                        "e.g. {geomspace = [1e-7, 1e-5], num = 9}")
            return None
        ends = v[kinds[0]]
        num = check_number(p, path + ("num",), v["num"], positive=True, integer=True)
        if not (isinstance(ends, list) and len(ends) == 2):
            p.add(path + (kinds[0],), f"must be [start, stop], got {ends!r}")
            return None
        a = check_number(p, path + (kinds[0],), ends[0], positive=kinds[0] == "geomspace"
                    or positive, nonneg=nonneg)
        b = check_number(p, path + (kinds[0],), ends[1], positive=kinds[0] == "geomspace"
                    or positive, nonneg=nonneg)
        if None in (a, b, num):
            return None
        if num > p.max_cases:  # before the values are made
            p.over_limit(path + ("num",), f"num = {num} values")
            return None
        fn = np.geomspace if kinds[0] == "geomspace" else np.linspace
        return [float(x) for x in fn(a, b, num)]
    values = v if isinstance(v, list) else [v]
    if not values:
        p.add(path, "must not be empty")
        return None
    out = []
    for item in values:
        if text:
            if not isinstance(item, str):
                p.add(path, f"must be a string or a list of strings, got {item!r}")
                return None
            out.append(item)
        else:
            x = check_number(p, path, item, positive=positive, nonneg=nonneg)
            if x is None:
                return None
            out.append(x)
    if len(set(out)) != len(out):
        p.add(path, f"repeats a value: {values!r}")
        return None
    return out


def check_delays(p: Problems, path: tuple, delays: list[float], dt: float) -> None:
    """Refuse a loop delay whose delay line is over the ``delay_samples`` limit.

    Parameters
    ----------
    p : Problems
        Where the problem is added.
    path : tuple
        The key's path in the document.
    delays : list of float
        Loop delays (s).
    dt : float
        Sampling interval (s).
    """
    for d in delays:
        samples = steps_in(d, dt)
        if not samples <= limit("delay_samples"):
            p.over_limit(path, f"delay = {d:g} s is {samples:g} samples of dt = {dt:g} s",
                         "delay_samples")
            return
