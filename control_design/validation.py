"""Argument checks shared by the public functions.

Each raises ``ValueError`` naming the offending parameter, so that the CLI can
print it as a one-line message.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "check_positive",
    "check_nonnegative",
    "check_finite_array",
    "check_square",
    "check_symmetric",
    "check_definite",
    "check_choice",
    "check_finite_result",
]


def _finite_float(name: str, value) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x}")
    return x


def check_positive(name: str, value) -> float:
    """Return ``value`` as float if it is finite and > 0, else raise.

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    value : float
        Its value.

    Returns
    -------
    float
    """
    x = _finite_float(name, value)
    if x <= 0:
        raise ValueError(f"{name} must be positive, got {x}")
    return x


def check_nonnegative(name: str, value) -> float:
    """Return ``value`` as float if it is finite and >= 0, else raise.

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    value : float
        Its value.

    Returns
    -------
    float
    """
    x = _finite_float(name, value)
    if x < 0:
        raise ValueError(f"{name} must be non-negative, got {x}")
    return x


def check_finite_array(name: str, value, ndim: int | None = None, *, copy: bool = True
                       ) -> np.ndarray:
    """Return ``value`` as a float array; raise on NaN/Inf or wrong rank.

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    value : array_like
        Its value.
    ndim : int, optional
        The rank required.
    copy : bool
        Always a new array (default); False: ``value`` itself when it is a
        float array already, for a caller that only reads it.

    Returns
    -------
    ndarray of float
    """
    try:
        arr = np.array(value, dtype=float) if copy else np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numeric") from None
    if ndim is not None and arr.ndim != ndim:
        raise ValueError(f"{name} must be {ndim}-dimensional, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or Inf")
    return arr


def check_square(name: str, value, n: int | None = None) -> np.ndarray:
    """Return a finite square matrix (of size ``n`` if given), else raise.

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    value : array_like
        Its value.
    n : int, optional
        The size required.

    Returns
    -------
    ndarray of float, shape (n, n)
    """
    arr = check_finite_array(name, value, ndim=2)
    if arr.shape[0] != arr.shape[1]:
        raise ValueError(f"{name} must be square, got shape {arr.shape}")
    if n is not None and arr.shape[0] != n:
        raise ValueError(f"{name} must be {n}x{n}, got shape {arr.shape}")
    return arr


def check_symmetric(name: str, arr: np.ndarray, rtol: float = 1e-10) -> np.ndarray:
    """Raise unless ``arr`` is symmetric to ``rtol`` relative to its size.

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    arr : ndarray
        The square matrix.
    rtol : float, default 1e-10
        Asymmetry allowed, relative to the matrix's largest entry.

    Returns
    -------
    ndarray
        ``arr``.
    """
    scale = max(np.max(np.abs(arr)), np.finfo(float).tiny)
    if np.max(np.abs(arr - arr.T)) > rtol * scale:
        raise ValueError(f"{name} must be symmetric")
    return arr


def check_definite(name: str, arr: np.ndarray, semi: bool = False) -> np.ndarray:
    """Raise unless symmetric ``arr`` is positive (semi-)definite.

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    arr : ndarray
        The symmetric matrix.
    semi : bool, default False
        Whether positive semidefinite suffices.

    Returns
    -------
    ndarray
        ``arr``.
    """
    check_symmetric(name, arr)
    eig = np.linalg.eigvalsh((arr + arr.T) / 2)
    scale = max(np.max(np.abs(eig)), np.finfo(float).tiny) if eig.size else 1.0
    # Round-off tolerance so that e.g. a rank-deficient Q still counts as PSD.
    tol = 1e-12 * scale * arr.shape[0]
    if semi and np.min(eig) < -tol:
        raise ValueError(f"{name} must be positive semidefinite "
                         f"(smallest eigenvalue {np.min(eig):.3g})")
    if not semi and np.min(eig) <= tol:
        raise ValueError(f"{name} must be positive definite "
                         f"(smallest eigenvalue {np.min(eig):.3g})")
    return arr


def check_choice(name: str, value, choices) -> str:
    """Raise unless ``value`` is one of ``choices``.

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    value : str
        Its value.
    choices : sequence of str
        The values allowed.

    Returns
    -------
    str
        ``value``.
    """
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))}; "
                         f"got {value!r}")
    return value


def _first_non_finite(value, path: str):
    if isinstance(value, dict):
        items = value.items()
    elif isinstance(value, (list, tuple, np.ndarray)):
        items = ((f"{path}[{i}]" if path else str(i), v) for i, v in enumerate(value))
        return next((hit for k, v in items if (hit := _first_non_finite(v, k))), None)
    elif isinstance(value, (bool, np.bool_)) or value is None or isinstance(value, str):
        return None
    else:
        try:
            x = float(value)
        except (TypeError, ValueError):
            return None
        return None if math.isfinite(x) else (path, x)
    return next((hit for k, v in items
                 if (hit := _first_non_finite(v, f"{path}.{k}" if path else str(k)))), None)


def check_finite_result(what: str, result) -> None:
    """Raise if a (nested dict/list of) result numbers holds NaN or ±inf, naming the first.

    A computation that overflows is an error, never a result with "nan" in it.

    Parameters
    ----------
    what : str
        The result's name, for the message.
    result : float, dict or list
        The result, nested dicts and lists of numbers.
    """
    hit = _first_non_finite(result, "")
    if hit is not None:
        raise ValueError(f"{what} is not finite: {hit[0]} = {hit[1]} (the computation "
                         f"overflowed)")
