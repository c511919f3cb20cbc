"""Progress on long work: a tqdm bar on a terminal, a few plain lines elsewhere.

In a CI log (stderr not a terminal) a bar's carriage-return redraws become
hundreds of lines; there a bar is replaced by :class:`PlainProgress`, which
prints a line when it starts, at each quarter and when it ends.
"""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

__all__ = ["progress_bar", "PlainProgress", "note"]


class PlainProgress:
    """A stand-in for a tqdm bar that prints at most six plain lines.

    Parameters
    ----------
    total : int or None
        Number of units of the whole work; None when unknown.
    desc : str
        What the work is, at the start of each line.
    unit : str, default "it"
        What one unit is.
    initial : int, default 0
        Units already done.
    file : file-like, optional
        Where the lines go; ``sys.stderr`` by default.
    """

    def __init__(self, total: int | None, desc: str, unit: str = "it", initial: int = 0,
                 file: TextIO | None = None) -> None:
        self.total, self.desc, self.unit, self.n = total, desc, unit, initial
        self.file = file
        self._t0 = time.perf_counter()
        self._quarter = 0
        self._closed = False
        self._print(f"started, {initial}/{total} {unit}" if total else "started")

    def _print(self, text: str) -> None:
        print(f"{self.desc}: {text}", file=self.file or sys.stderr, flush=True)

    def update(self, n: int = 1) -> None:
        """Count ``n`` more units done (a line at each quarter of ``total``).

        Parameters
        ----------
        n : int, default 1
            Units done since the last call.
        """
        self.n += n
        if self.total:
            quarter = min(3, int(4 * self.n / self.total))
            if quarter > self._quarter:
                self._quarter = quarter
                self._print(f"{25 * quarter}% ({self.n}/{self.total} {self.unit})")

    def close(self) -> None:
        """Print the closing line (units done, seconds taken), once."""
        if not self._closed:
            self._closed = True
            self._print(f"done, {self.n} {self.unit} in {time.perf_counter() - self._t0:.1f} s")

    def __enter__(self) -> PlainProgress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class _Silent:
    n = 0

    def update(self, n: int = 1) -> None:
        self.n += n

    def close(self) -> None:
        pass

    def __enter__(self) -> _Silent:
        return self

    def __exit__(self, *exc) -> None:
        pass


def progress_bar(total: int | None, desc: str, unit: str = "it", enabled: bool = True,
                 initial: int = 0, **tqdm_options: Any):
    """A tqdm bar on a terminal, :class:`PlainProgress` lines otherwise, nothing if disabled.

    Parameters
    ----------
    total : int or None
        Number of units of the whole work; None when unknown.
    desc : str
        What the work is, shown before the bar.
    unit : str, default "it"
        What one unit is.
    enabled : bool, default True
        Whether to show anything.
    initial : int, default 0
        Units already done.
    **tqdm_options
        Further options of :class:`tqdm.tqdm`.

    Returns
    -------
    tqdm.tqdm, PlainProgress or a silent stand-in
        A context manager with ``update(n)`` and ``close()``.
    """
    if not enabled:
        return _Silent()
    if sys.stderr.isatty():
        from tqdm import tqdm  # deferred: only a terminal draws bars

        return tqdm(total=total, desc=desc, unit=unit, initial=initial, **tqdm_options)
    return PlainProgress(total, desc, unit, initial)


def note(text: str, enabled: bool = True) -> None:
    """One progress line on stderr (``hpamd: <text>``).

    Parameters
    ----------
    text : str
        The line, without the ``hpamd:`` prefix.
    enabled : bool, default True
        Whether to print it.
    """
    if enabled:
        # One write of the whole line: print() writes the newline apart, and the
        # lines of reproduce's worker processes then ran into each other.
        sys.stderr.write(f"hpamd: {text}\n")
        sys.stderr.flush()
