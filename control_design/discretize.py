"""Discretisation of eq. (2): the paper's first-order hold and the zero-order hold.

The paper's eq. (3) is the exact discretisation for inputs interpolated
linearly between samples; its matrices are

* ``A  = e^{A_c Δt}``                      (eq. 4)
* ``P1 = ∫₀^Δt e^{A_c s} ds``             (eq. 5, ``φΔt``)
* ``Φ  = (1/Δt) ∫₀^Δt e^{A_c (Δt-s)} s ds`` (eq. 8), ``P2 = Φ - P1`` (eq. 6)

:func:`foh_matrices` evaluates them either by the paper's nested series
(eq. 8) or exactly by one matrix exponential of an augmented matrix.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg

from .validation import check_choice, check_finite_array, check_positive, check_square

if TYPE_CHECKING:
    import control

__all__ = [
    "FOHMatrices",
    "foh_matrices",
    "nested_series_terms",
    "zoh_matrices",
    "foh_statespace",
    "DISCRETIZATION_METHODS",
]

DISCRETIZATION_METHODS = ("expm", "series")


@dataclass(frozen=True)
class FOHMatrices:
    """Matrices of eq. (3) for one ``A_c`` and ``Δt``.

    Attributes
    ----------
    A, P1, P2, Phi : ndarray
        ``A`` (eq. 4), ``P1`` (eq. 5), ``P2`` (eq. 6) and ``Φ`` (eq. 8).
    dt : float
        Sampling period (s).
    """

    A: np.ndarray
    P1: np.ndarray
    P2: np.ndarray
    Phi: np.ndarray
    dt: float

    def input_matrices(self, Bc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(B1, B0) with ``z[k] = A z[k-1] + B1 u[k] + B0 u[k-1]`` (eqs. 3, 11).

        Parameters
        ----------
        Bc : ndarray, shape (n, m)
            Continuous input matrix.

        Returns
        -------
        B1, B0 : ndarray, shape (n, m)
            Input matrices of the current and the previous sample.
        """
        return (self.P1 + self.P2) @ Bc, -self.P2 @ Bc


def nested_series_terms(Ac: np.ndarray, dt: float, eps: float = 1e-18) -> int:
    """Number of terms ``n`` of eq. (8) for a truncation error below ``eps``.

    The terms of the series behave like ``(ρΔt)^j / (j+2)!`` with ρ the
    spectral radius of ``A_c``; a margin of 10 terms covers the transient
    growth of the non-normal powers (checked against the exponential in the
    tests).

    Parameters
    ----------
    Ac : ndarray, shape (n, n)
        Continuous state matrix (1/s).
    dt : float
        Sampling interval (s).
    eps : float, default 1e-18
        Truncation error allowed (relative).

    Returns
    -------
    int
        Number of terms.
    """
    rho_dt = float(np.max(np.abs(np.linalg.eigvals(Ac)))) * dt
    n, term = 2, 1.0
    while term > eps and n < 2000:
        n += 1
        term *= rho_dt / n
    return n + 10


def _nested_phi(Ac: np.ndarray, dt: float, terms: int) -> np.ndarray:
    # Eq. (8) evaluated from the innermost bracket outwards, as printed.
    eye = np.eye(Ac.shape[0])
    inner = eye + Ac * (dt / terms)
    for j in range(terms - 1, 2, -1):
        inner = eye + (Ac * (dt / j)) @ inner
    return (dt / 2.0) * inner


def foh_matrices(
    Ac,
    dt: float,
    method: str = "expm",
    terms: int | None = None,
) -> FOHMatrices:
    """Matrices of the paper's first-order-hold discretisation, eqs. (4)-(8).

    Parameters
    ----------
    Ac : array_like
        Continuous system matrix (square, finite).
    dt : float
        Sampling period Δt (s), > 0.
    method : {"expm", "series"}
        ``"expm"``: exact, from one exponential of the augmented matrix
        ``[[A_c, I, 0], [0, 0, I], [0, 0, 0]]·Δt`` whose top block row is
        ``[e^{A_cΔt}, P1, ΔtΦ]``.  ``"series"``: the nested series of eq. (8)
        with ``terms`` terms (default: :func:`nested_series_terms`).
    terms : int, optional
        Number of terms ``n`` of eq. (8) for ``method="series"``.

    Returns
    -------
    FOHMatrices
    """
    Ac = check_square("Ac", Ac)
    dt = check_positive("dt", dt)
    check_choice("method", method, DISCRETIZATION_METHODS)
    n = Ac.shape[0]
    eye = np.eye(n)
    if method == "expm":
        aug = np.zeros((3 * n, 3 * n))
        aug[:n, :n] = Ac
        aug[:n, n:2 * n] = eye
        aug[n:2 * n, 2 * n:] = eye
        F = scipy.linalg.expm(aug * dt)
        A, P1, Phi = F[:n, :n], F[:n, n:2 * n], F[:n, 2 * n:] / dt
    else:
        if terms is None:
            terms = nested_series_terms(Ac, dt)
        if int(terms) != terms or terms < 3:
            raise ValueError(f"terms must be an integer >= 3, got {terms!r}")
        Phi = _nested_phi(Ac, dt, int(terms))
        varphi = eye + Ac @ Phi  # eq. (7)
        P1 = varphi * dt  # eq. (5)
        A = eye + Ac @ P1  # eq. (4)
    return FOHMatrices(A=A, P1=P1, P2=Phi - P1, Phi=Phi, dt=dt)


def zoh_matrices(Ac, Bc, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order hold: ``(e^{A_cΔt}, ∫₀^Δt e^{A_c s} ds B_c)``.

    Parameters
    ----------
    Ac : array_like, shape (n, n)
        Continuous state matrix (1/s).
    Bc : array_like, shape (n, p)
        Continuous input matrix.
    dt : float
        Hold period Δt (s).

    Returns
    -------
    Ad, Bd : ndarray
        ``(n, n)`` and ``(n, p)``.
    """
    Ac = check_square("Ac", Ac)
    Bc = check_finite_array("Bc", Bc, ndim=2)
    if Bc.shape[0] != Ac.shape[0]:
        raise ValueError(f"Bc must have {Ac.shape[0]} rows, got shape {Bc.shape}")
    dt = check_positive("dt", dt)
    n, m = Bc.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n], aug[:n, n:] = Ac, Bc
    F = scipy.linalg.expm(aug * dt)
    return F[:n, :n], F[:n, n:]


def foh_statespace(
    fohm: FOHMatrices, Bc, Cy, Dy=None, **kwargs
) -> control.StateSpace:
    """Eq. (3) as a causal discrete :class:`control.StateSpace`.

    Eq. (3) has ``u[k]`` on its right-hand side; with ``ξ[k] = z[k] - B1 u[k]``
    it becomes ``ξ[k] = A ξ[k-1] + (A B1 + B0) u[k-1]`` and
    ``y[k] = C_y ξ[k] + (C_y B1 + D_y) u[k]``.  This is not the realisation of
    ``control.sample_system(..., method="foh")``, only the same transfer
    function.

    Parameters
    ----------
    fohm : FOHMatrices
        The first-order hold of the plant (:func:`foh_matrices`).
    Bc : array_like, shape (2 n_dof, p)
        Continuous input matrix.
    Cy : array_like, shape (q, 2 n_dof)
        Output matrix.
    Dy : array_like, shape (q, p), optional
        Feedthrough (default zero).
    **kwargs
        Passed to ``control.ss`` (``dt`` is the hold's; names of the signals).

    Returns
    -------
    control.StateSpace
    """
    import control  # deferred: only the python-control objects need it

    B1, B0 = fohm.input_matrices(np.asarray(Bc, dtype=float))
    Cy = np.asarray(Cy, dtype=float)
    Dy = np.zeros((Cy.shape[0], B1.shape[1])) if Dy is None else np.asarray(Dy, float)
    return control.ss(fohm.A, fohm.A @ B1 + B0, Cy, Cy @ B1 + Dy, fohm.dt, **kwargs)


