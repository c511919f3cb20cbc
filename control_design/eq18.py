"""Eq. (18)'s right-hand side ``Ḡ(G)``: the literal form and the reduced forms iterated.

:func:`eq18_update` evaluates eq. (18) as printed (explicit n x n inverses);
:class:`ReducedEq18` (any p, r), :class:`SingleInputEq18` (p = 1) and
:class:`TwoOutputEq18` (p = 1, r = 2, the paper's law) evaluate the same map
with r x r algebra, for the fixed-point iteration of section 3.3
(:func:`control_design.gain.instantaneous_optimal_gain`).
"""

from __future__ import annotations

from operator import mul

import numpy as np

__all__ = ["eq18_update", "ReducedEq18", "SingleInputEq18", "TwoOutputEq18"]


def eq18_update(G: np.ndarray, B1: np.ndarray, Q: np.ndarray, R: np.ndarray,
                D: np.ndarray) -> np.ndarray:
    """The right-hand side of eq. (18), Ḡ(G), evaluated directly as printed.

    This is the slow, literal form (explicit inverses of n x n matrices); the
    iteration uses an equivalent low-rank form.  Tests compare the two.

    Parameters
    ----------
    G : ndarray, shape (p, r)
        The gain at which to evaluate.
    B1 : ndarray, shape (n, p)
        The discrete input matrix of the actuator forces (eq. 3).
    Q : ndarray, shape (n, n)
        State weight.
    R : ndarray, shape (p, p)
        Control weight (SI).
    D : ndarray, shape (r, n)
        Output matrix of the fed-back signals.

    Returns
    -------
    ndarray, shape (p, r)
        ``Ḡ(G)``.
    """
    n = B1.shape[0]
    Tinv = np.eye(n) - B1 @ G @ D
    T = np.linalg.inv(Tinv)
    middle = Q + D.T @ G.T @ R @ G @ D
    N = D @ T @ T.T @ D.T
    return -np.linalg.solve(R, B1.T @ T.T @ middle @ T @ T.T @ D.T @ np.linalg.inv(N))


class ReducedEq18:
    """Eq. (18) reduced to r x r and p x r algebra.

    ``B1 G D`` has rank p, so by the Woodbury identity
    ``T = (I - B1 G D)^-1 = I + B1 S^-1 G D`` with ``S = I_p - G a`` and
    ``a = D B1``.  Then ``Tᵀ Dᵀ = Dᵀ X`` with ``X = I_r + Gᵀ S^-T aᵀ``,
    ``T Tᵀ Dᵀ = Dᵀ X + B1 Y`` with ``Y = S^-1 G Σ X`` and ``Σ = D Dᵀ``, and
    with ``Z = G (Σ X + a Y)``::

        Ḡ = -R^-1 S^-T (Ψ X + Ω Y + aᵀ Gᵀ R Z) (Xᵀ Σ X)^-1

    where ``Ψ = B1ᵀ Q Dᵀ`` and ``Ω = B1ᵀ Q B1`` are computed once.  No n x n
    product is left in the loop, which keeps the design well under a
    millisecond (numpy's per-call overhead dominates at these sizes).

    Parameters
    ----------
    B1 : ndarray, shape (n, p)
        The discrete input matrix of the actuator forces (eq. 3).
    Q : ndarray, shape (n, n)
        State weight.
    R : ndarray, shape (p, p)
        Control weight (SI).
    D : ndarray, shape (r, n)
        Output matrix of the fed-back signals.
    """

    def __init__(self, B1, Q, R, D):
        self.a = D @ B1
        self.aT = self.a.T
        self.Sigma = D @ D.T
        self.Psi = B1.T @ Q @ D.T
        self.Omega = B1.T @ Q @ B1
        self.R = R
        self.Rinv = np.linalg.inv(R)
        self.Ip = np.eye(B1.shape[1])
        self.Ir = np.eye(D.shape[0])

    def __call__(self, G):
        S = self.Ip - G @ self.a
        # p = 1 (one actuator) is the usual case: a scalar reciprocal saves a
        # LAPACK call per iteration.
        Sinv = 1.0 / S if S.shape == (1, 1) else np.linalg.inv(S)
        SinvT = Sinv.T
        X = self.Ir + G.T @ (SinvT @ self.aT)
        SX = self.Sigma @ X
        GSX = G @ SX
        Y = Sinv @ GSX
        Z = GSX + (G @ self.a) @ Y
        rhs = self.Psi @ X + self.Omega @ Y + self.aT @ (G.T @ (self.R @ Z))
        return np.linalg.solve(SX.T @ X, -(self.Rinv @ SinvT @ rhs).T).T


class SingleInputEq18:
    """Eq. (18) for one actuator (p = 1) and few outputs, in plain floats.

    With p = 1 the reduced form collapses further (``Z = Y``, rank-one
    ``X``) to a handful of r-vectors and one r x r solve.  At the paper's
    r = 2, numpy's per-call overhead (about 1 µs a call, 20 calls an
    iteration) costs more than the arithmetic, so this path is written with
    Python floats; it is used for r <= 4 and checked against the literal
    eq. (18) in the tests.

    Parameters
    ----------
    B1 : ndarray, shape (n, p)
        The discrete input matrix of the actuator forces (eq. 3).
    Q : ndarray, shape (n, n)
        State weight.
    R : ndarray, shape (p, p)
        Control weight (SI).
    D : ndarray, shape (r, n)
        Output matrix of the fed-back signals.
    """

    def __init__(self, B1, Q, R, D):
        self.a = (D @ B1)[:, 0].tolist()
        self.Sigma = (D @ D.T).tolist()
        self.Psi = (B1.T @ Q @ D.T)[0].tolist()
        self.Omega = float((B1.T @ Q @ B1)[0, 0])
        self.R = float(R[0, 0])
        self.r = len(self.a)

    def __call__(self, g: list[float]) -> list[float]:
        # sum(map(mul, ...)) adds the same products in the same order as a
        # loop would (from 0), with less interpreter work per term.
        a, Sig, Psi, R = self.a, self.Sigma, self.Psi, self.R
        ga = sum(map(mul, g, a))
        S = 1.0 - ga
        Sg = [sum(map(mul, row, g)) for row in Sig]
        gSg = sum(map(mul, g, Sg))
        c = gSg / S
        Y = [(si + c * ai) / S for si, ai in zip(Sg, a, strict=True)]
        pg = sum(map(mul, Psi, g)) / S
        k = self.Omega + ga * R
        RS = R * S
        rhs = [-(pi + pg * ai + k * yi) / RS for pi, ai, yi in zip(Psi, a, Y, strict=True)]
        c2 = gSg / (S * S)
        N = [[sij + (si * aj + ai * sj) / S + c2 * ai * aj
              for sij, aj, sj in zip(row, a, Sg, strict=True)]
             for row, si, ai in zip(Sig, Sg, a, strict=True)]
        return _solve_small(N, rhs)


class TwoOutputEq18(SingleInputEq18):
    """:class:`SingleInputEq18` for r = 2 outputs (the paper's law), unrolled.

    The same operations in the same order as the general path, so the same
    bits (tested): ``sum`` of two products is ``0.0 + x + y`` (the float sum
    starts at 0.0), and the 2 x 2 solve is :func:`_solve_small`'s
    elimination.  Unrolled because the loops and lists were most of an
    iteration's cost, and every design of a study iterates 50-150 times.
    """

    def __call__(self, g: list[float]) -> list[float]:
        g0, g1 = g
        a0, a1 = self.a
        (s00, s01), (s10, s11) = self.Sigma
        p0, p1 = self.Psi
        R = self.R
        ga = 0.0 + g0 * a0 + g1 * a1
        S = 1.0 - ga
        Sg0 = 0.0 + s00 * g0 + s01 * g1
        Sg1 = 0.0 + s10 * g0 + s11 * g1
        gSg = 0.0 + g0 * Sg0 + g1 * Sg1
        c = gSg / S
        Y0 = (Sg0 + c * a0) / S
        Y1 = (Sg1 + c * a1) / S
        pg = (0.0 + p0 * g0 + p1 * g1) / S
        k = self.Omega + ga * R
        RS = R * S
        b0 = -(p0 + pg * a0 + k * Y0) / RS
        b1 = -(p1 + pg * a1 + k * Y1) / RS
        c2 = gSg / (S * S)
        n00 = s00 + (Sg0 * a0 + a0 * Sg0) / S + c2 * a0 * a0
        n01 = s01 + (Sg0 * a1 + a0 * Sg1) / S + c2 * a0 * a1
        n10 = s10 + (Sg1 * a0 + a1 * Sg0) / S + c2 * a1 * a0
        n11 = s11 + (Sg1 * a1 + a1 * Sg1) / S + c2 * a1 * a1
        f = n10 / n00
        x1 = (b1 - f * b0) / (n11 - f * n01)
        return [(b0 - (0.0 + n01 * x1)) / n00, x1]


def _solve_small(N: list[list[float]], b: list[float]) -> list[float]:
    # Gaussian elimination without pivoting: N = Xᵀ Σ X is symmetric
    # positive definite whenever D has full row rank and X is regular.
    n = len(b)
    M = [row + [bi] for row, bi in zip(N, b, strict=True)]
    for col in range(n):
        pivot_row = M[col]
        pivot = pivot_row[col]
        for row in M[col + 1:]:
            f = row[col] / pivot
            for cc in range(col, n + 1):
                row[cc] -= f * pivot_row[cc]
    x = [0.0] * n
    for i in range(n - 1, -1, -1):
        Mi = M[i]
        x[i] = (Mi[n] - sum(Mi[j] * x[j] for j in range(i + 1, n))) / Mi[i]
    return x
