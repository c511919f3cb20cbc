"""Results kept by the arrays that define them, within a byte budget (the oldest dropped first).

The studies of ``hpamd reproduce`` ask for the same design or discretisation
many times, each time on a model built anew (equal matrices, another
object): keyed by the arrays' shapes and bytes, a kept result is found again
whatever object holds them.  Written by hand: ``functools.lru_cache`` needs
hashable arguments (arrays are not) and counts entries, not bytes.

Each kept result carries a SHA-256 of its content and of the key (the case)
that made it, checked on every look-up: a result changed after it was kept
(a caller writing into an array it was handed) is dropped and computed
again, never returned.
"""

from __future__ import annotations

import dataclasses
import hashlib
import threading

import numpy as np

__all__ = ["KeptResults", "arrays_key", "kept_discretization", "content_digest"]


def arrays_key(*arrays: np.ndarray) -> tuple:
    """A hashable key of arrays: each one's shape and bytes.

    Parameters
    ----------
    *arrays : ndarray
        The arrays.

    Returns
    -------
    tuple
    """
    return tuple((a.shape, a.tobytes()) for a in (np.asarray(x) for x in arrays))


def _nbytes(value) -> int:
    if isinstance(value, np.ndarray):
        return value.nbytes
    if isinstance(value, bytes):
        return len(value)
    if isinstance(value, (tuple, list)):
        return sum(_nbytes(v) for v in value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return sum(_nbytes(getattr(value, f.name)) for f in dataclasses.fields(value))
    return 0


def _feed(h, value) -> None:
    if isinstance(value, np.ndarray):
        h.update(f"a{value.dtype.str}{value.shape}".encode())
        h.update(np.ascontiguousarray(value).tobytes())
    elif isinstance(value, bytes):
        h.update(b"b%d:" % len(value))
        h.update(value)
    elif isinstance(value, (tuple, list)):
        h.update(b"(%d" % len(value))
        for v in value:
            _feed(h, v)
        h.update(b")")
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        h.update(type(value).__name__.encode())
        for f in dataclasses.fields(value):
            h.update(f.name.encode())
            _feed(h, getattr(value, f.name))
    else:
        h.update(repr(value).encode())


def content_digest(*parts) -> bytes:
    """SHA-256 of arrays, bytes, scalars and dataclasses of them (their dtype, shape, bytes).

    Parameters
    ----------
    *parts : ndarray, bytes, scalar or dataclass
        The content.

    Returns
    -------
    bytes
        The 32-byte digest.
    """
    h = hashlib.sha256()
    for part in parts:
        _feed(h, part)
    return h.digest()


class KeptResults:
    """A dict of results that drops its oldest entries past ``max_bytes``.

    The size of an entry is the bytes of the arrays (and ``bytes``) in its key
    and value; :meth:`get` returns the value itself (callers copy what they
    hand out) if it still matches the checksum taken when it was kept, else
    None (``mismatches`` counts those).  A value larger than the budget is not
    kept; a lock keeps the store consistent when threads share it.

    Parameters
    ----------
    max_bytes : int
        Memory budget of the kept entries (bytes).
    """

    def __init__(self, max_bytes: int) -> None:
        self.max_bytes = int(max_bytes)
        self._values: dict = {}
        self._sizes: dict = {}
        self._digests: dict = {}
        self.nbytes = 0
        self.mismatches = 0
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return len(self._values)

    def get(self, key):
        """The value kept under ``key`` if unchanged since, else None.

        Parameters
        ----------
        key : hashable
            The entry's key.

        Returns
        -------
        object or None
        """
        value = self._values.get(key)
        if value is None or content_digest(key, value) == self._digests.get(key):
            return value
        with self._lock:  # changed since it was kept: dropped, computed again
            if key in self._values:
                del self._values[key], self._digests[key]
                self.nbytes -= self._sizes.pop(key)
            self.mismatches += 1
        return None

    def clear(self) -> None:
        """Forget every kept result."""
        with self._lock:
            self._values.clear()
            self._sizes.clear()
            self._digests.clear()
            self.nbytes = 0

    def put(self, key, value) -> None:
        """Keep ``value`` under ``key`` (not if larger than the budget or already kept).

        Parameters
        ----------
        key : hashable
            The entry's key.
        value : object
            The result.
        """
        size = _nbytes(key) + _nbytes(value)
        if size > self.max_bytes:
            return
        digest = content_digest(key, value)
        with self._lock:
            if key in self._values:
                return
            self._values[key], self._sizes[key], self._digests[key] = value, size, digest
            self.nbytes += size
            while self.nbytes > self.max_bytes:
                oldest = next(iter(self._values))
                del self._values[oldest], self._digests[oldest]
                self.nbytes -= self._sizes.pop(oldest)


#: Discretisations already computed, by kind, the plant's matrices and the
#: step: the studies build many loops and designs on few distinct plants
#: (every gain, delay and reading of B1 on the same model, or on the same
#: model built anew), each one to three exponentials.
_KEPT = KeptResults(8_000_000)


def kept_discretization(kind: str, Ac: np.ndarray, Bc: np.ndarray | None, step: float):
    """``zoh_matrices(Ac, Bc, step)`` (``kind="zoh"``) or ``foh_matrices(Ac, step)``
    (``"foh"``, by the exponential), computed once for equal matrices and step; a
    copy each call.

    Parameters
    ----------
    kind : {"zoh", "foh"}
        The hold.
    Ac : ndarray, shape (n, n)
        Continuous state matrix (1/s).
    Bc : ndarray or None
        Continuous input matrix (``"zoh"``); None for ``"foh"``.
    step : float
        Sampling interval (s).

    Returns
    -------
    tuple of ndarray
        What :func:`zoh_matrices` or :func:`foh_matrices` returns.
    """
    from .discretize import FOHMatrices, foh_matrices, zoh_matrices

    key = (kind, float(step), *arrays_key(*((Ac,) if Bc is None else (Ac, Bc))))
    value = _KEPT.get(key)
    if value is None:
        if kind == "zoh":
            value = zoh_matrices(Ac, Bc, step)
        else:
            f = foh_matrices(Ac, step)
            value = (f.A, f.P1, f.P2, f.Phi, f.dt)
        _KEPT.put(key, value)
    if kind == "zoh":
        return value[0].copy(), value[1].copy()
    A, P1, P2, Phi, dt = value
    return FOHMatrices(A=A.copy(), P1=P1.copy(), P2=P2.copy(), Phi=Phi.copy(), dt=dt)
