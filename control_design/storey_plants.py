"""The storeys' structure shared by the hysteretic integrators, and the Bouc-Wen one.

:class:`StoreyStructure` holds a shear building's matrices and storey laws
(docs/HYSTERESIS.md); :class:`BoucWenStoreys` integrates the Bouc-Wen
building with classical fourth-order Runge-Kutta per substep, the states,
``z`` and the energy integrals together, the ground exact at the stages.
The bilinear integrator is :mod:`control_design.bilinear_storeys`.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from .hysteresis import Hysteresis, storey_springs

__all__ = ["StoreyStructure", "BoucWenStoreys", "energy_forms", "van_loan"]


class StoreyStructure:
    """A shear building's matrices and its storeys: what both integrators share.

    Parameters
    ----------
    model : HPAMDModel
        A shear building (:func:`control_design.hysteresis.storey_springs`) and its AMDs.
    hysteresis : Hysteresis
        The storeys' law, one entry per storey.
    substeps : int
        Substeps per sample.
    dt : float
        The controller's sampling period Δt (s).
    """

    def __init__(self, model, hysteresis: Hysteresis, substeps: int, dt: float) -> None:
        if hysteresis.n_storeys != model.n_floors:
            raise ValueError(f"hysteresis describes {hysteresis.n_storeys} storeys, the "
                             f"building has {model.n_floors}")
        self.model, self.hysteresis = model, hysteresis
        self.k_spring, self.T = storey_springs(model)
        self.dy, self.ratio = hysteresis.per_storey()
        self.k_post = (1.0 - self.ratio) * self.k_spring  # the yielding part k'
        self.q_y = self.k_post * self.dy
        self.n, self.k, self.n_dof = model.n_floors, model.n_amds, model.n_dof
        self.nz = 2 * self.n_dof
        self.h = dt / substeps
        self.m = substeps
        M = model.M
        self.minv_tt = np.linalg.solve(M, self.T.T)  # (n_dof, n): storey forces -> ẍ
        self.ones_m = M @ np.ones(self.n_dof)

    def energy_now(self, x, v, hyst_elastic) -> tuple[float, float]:
        """``(kinetic, strain)`` (J): the strain of the elastic parts and of the hysteretic
        springs' recoverable deformation ``hyst_elastic`` (``d_y z``).

        Parameters
        ----------
        x, v : ndarray, shape (n_dof,)
            Displacements (m) and velocities (m/s).
        hyst_elastic : ndarray, shape (n,)
            The hysteretic springs' recoverable drift ``d_y z`` (m).

        Returns
        -------
        kinetic, strain : float
        """
        m = self.model
        d = self.T @ x
        strain = 0.5 * (x @ m.K @ x - self.k_post @ d ** 2 + self.k_post @ hyst_elastic ** 2)
        return 0.5 * v @ m.M @ v, float(strain)


def energy_forms(st: StoreyStructure, size: int, iu: slice, ig: int) -> np.ndarray:
    """``Q`` (3, size, size) with the input, damped and actuator powers ``Xᵀ Q X``.

    Parameters
    ----------
    st : StoreyStructure
        The building.
    size : int
        Length of the augmented state ``X``.
    iu : slice
        The held commands' entries of ``X``.
    ig : int
        The ground acceleration's entry of ``X``.

    Returns
    -------
    ndarray, shape (3, size, size)
    """
    m = st.model
    n_dof = st.n_dof
    v = slice(n_dof, 2 * n_dof)
    Q = np.zeros((3, size, size))
    Q[0, v, ig] = Q[0, ig, v] = -0.5 * st.ones_m  # -ẋᵀ M 1 ẍ_g
    Q[1, v, v] = m.C  # ẋᵀ C ẋ
    Q[2, v, iu] = 0.5 * m.B  # ẋᵀ B u
    Q[2, iu, v] = 0.5 * m.B.T
    return Q


def van_loan(A: np.ndarray, Q: np.ndarray, tau: float) -> np.ndarray:
    """``∫_0^τ e^{Aᵀs} Q e^{As} ds`` for each of the stacked ``Q`` (Van Loan, 1978).

    Parameters
    ----------
    A : ndarray, shape (size, size)
        The system matrix.
    Q : ndarray, shape (q, size, size)
        The quadratic forms.
    tau : float
        The interval (s).

    Returns
    -------
    ndarray, shape (q, size, size)
    """
    size = A.shape[0]
    out = np.empty_like(Q)
    for i, q in enumerate(Q):
        big = np.zeros((2 * size, 2 * size))
        big[:size, :size] = -A.T
        big[:size, size:] = q
        big[size:, size:] = A
        F = scipy.linalg.expm(big * tau)
        out[i] = F[size:, size:].T @ F[:size, size:]
    return out


class BoucWenStoreys(StoreyStructure):
    """The Bouc-Wen building: fourth-order Runge-Kutta per substep (module docstring).

    Parameters
    ----------
    model : HPAMDModel
        A shear building (:func:`control_design.hysteresis.storey_springs`) and its AMDs.
    hysteresis : Hysteresis
        The storeys' law, one entry per storey.
    substeps : int
        Substeps per sample.
    dt : float
        The controller's sampling period Δt (s).
    energy : bool
        Also integrate the energy balance.
    """

    def __init__(self, model, hysteresis, substeps, dt, energy: bool) -> None:
        super().__init__(model, hysteresis, substeps, dt)
        n, nz = self.n, self.nz
        self.iz = slice(nz, nz + n)
        # Energy integrals: input, damped, actuator, then each storey's hysteretic work.
        self.ie = slice(nz + n, nz + 2 * n + 3)
        self.size = nz + 2 * n + 3
        m = model
        self.Ax = m.Ac[self.n_dof:nz]  # (n_dof, nz): the linear accelerations
        self.Bu = m.Bc[self.n_dof:nz]
        self.soft = self.minv_tt * self.k_post[None, :]  # (n_dof, n)
        # One product gives the linear accelerations, the drifts and their rates.
        self.rows = np.vstack([self.Ax, np.hstack([self.T, np.zeros_like(self.T)]),
                               np.hstack([np.zeros_like(self.T), self.T])])
        self.cv = np.vstack([self.ones_m, model.C])  # (1 + n_dof, n_dof)
        self.flow_totals = np.zeros(3)
        self.X = np.zeros(self.size)
        self.law = (hysteresis.exponent, hysteresis.beta, hysteresis.gamma)
        self.C, self.B = m.C, m.B

    def _rate(self, X, bu, bv, g):
        n, n_dof, nz = self.n, self.n_dof, self.nz
        v, z = X[n_dof:nz], X[self.iz]
        r = self.rows @ X[:nz]
        d, dv = r[n_dof:n_dof + n], r[n_dof + n:]
        out = np.empty_like(X)
        out[:n_dof] = v
        out[n_dof:nz] = r[:n_dof] + bu - g + self.soft @ (d - self.dy * z)
        n_exp, beta, gamma = self.law
        az = np.abs(z)
        out[self.iz] = (dv - beta * np.abs(dv) * az ** (n_exp - 1) * z
                        - gamma * dv * az ** n_exp) / self.dy
        mc = self.cv @ v  # M 1 · v, C v
        out[nz + n] = -mc[0] * g
        out[nz + n + 1] = v @ mc[1:]
        out[nz + n + 2] = v @ bv
        out[nz + n + 3:] = self.q_y * z * dv
        return out

    def advance_rk(self, X, n_sub: int, u, g0: float, slope: float) -> np.ndarray:
        """``X`` after ``n_sub`` Runge-Kutta substeps under a held command.

        Parameters
        ----------
        X : ndarray
            The state, ``z`` and the energy integrals.
        n_sub : int
            Substeps.
        u : ndarray, shape (k,)
            The command held (N).
        g0 : float
            Ground acceleration at the start (m/s²).
        slope : float
            Its rate over the sample (m/s³): linear between samples.

        Returns
        -------
        ndarray
        """
        h, rate = self.h, self._rate
        bu, bv = self.Bu @ u, self.B @ u  # the held command's accelerations and loads
        half = 0.5 * h
        for j in range(n_sub):
            g = g0 + slope * j * h
            k1 = rate(X, bu, bv, g)
            k2 = rate(X + half * k1, bu, bv, g + half * slope)
            k3 = rate(X + half * k2, bu, bv, g + half * slope)
            k4 = rate(X + h * k3, bu, bv, g + h * slope)
            X = X + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        return X

    def impact(self, X, work: float) -> None:
        """An end stop's impact changed the velocities in ``X``: book its ``work`` (J) with
        the actuator's (``z`` follows the new drift rates by itself).

        Parameters
        ----------
        X : ndarray
            The state just after the impact, with its energy integrals.
        work : float
            The impact's work on the structure (J), booked with the actuator's.
        """
        X[self.nz + self.n + 2] += work

    def storey_force(self, X) -> np.ndarray:
        """Storey forces (N, storey 1 first) at the state ``X``.

        Parameters
        ----------
        X : ndarray
            The state with ``z``.

        Returns
        -------
        ndarray, shape (n,)
        """
        d = self.T @ X[:self.n_dof]
        return self.ratio * self.k_spring * d + self.q_y * X[self.iz]

    def forces_and_z(self, drifts, z) -> tuple[np.ndarray, np.ndarray]:
        """Storey forces (N) of drifts and ``z``, and ``z`` itself.

        Parameters
        ----------
        drifts : ndarray, shape (..., n)
            Storey drifts (m), storey 1 first.
        z : ndarray, shape (..., n)
            The hysteretic variables.

        Returns
        -------
        forces : ndarray
        z : ndarray
        """
        return self.ratio * self.k_spring * drifts + self.q_y * z, z


