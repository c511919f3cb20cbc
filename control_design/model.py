"""The five-storey frame with the HP-AMD on its roof (paper, section 4.1).

The displacement vector is ``x = [x_a; x_5, x_4, x_3, x_2, x_1]`` (mass block
first, then the floors roof first, all relative to the ground), and the state
is ``z = [x; ẋ]``.  Everything is SI.
"""

from __future__ import annotations

from functools import cached_property

import control
import numpy as np
import scipy.linalg

from .constants import N_STOREYS, PAPER_AMD_MASS_KG, structure_matrices_si
from .validation import (
    check_choice,
    check_definite,
    check_nonnegative,
    check_positive,
    check_square,
)

__all__ = ["HPAMDModel", "COUPLINGS", "OUTPUT_ALIASES"]

#: ``"paper"``: B = [-1/α; L] as printed (the roof receives the full actuator
#: force u, the mass u/α).  ``"momentum"``: B = [-1/α; L/α], the roof receives
#: the reaction of the force on the mass, so the actuator is an internal force.
from .constants import COUPLINGS  # noqa: E402 - re-exported

#: Friendly names for single states, used when selecting feedback outputs.
OUTPUT_ALIASES = {
    "roof_velocity": "v_5",
    "amd_velocity": "v_a",
    "roof_displacement": "x_5",
    "amd_displacement": "x_a",
}


class HPAMDModel:
    """Structure plus active mass driver, eq. (1) with section 4.1's matrices.

    Parameters
    ----------
    alpha : float
        Stroke amplification of the pulley block (mass stroke / actuator
        stroke), > 0.
    mass : float
        Mass block m_a in kg, > 0.
    coupling : {"paper", "momentum"}
        Location of the actuator force, see :data:`COUPLINGS`.
    amd_damping, amd_stiffness : float
        C_a (N·s/m) and K_a (N/m) between the mass block and the roof; the
        paper uses 0 for both.
    structure : tuple of arrays, optional
        (M_s, C_s, K_s) of the frame in SI, roof first; default Table I.

    Notes
    -----
    Equation (1) reads ``M ẍ + C ẋ + K x = -E w + B u`` with
    ``E = [-m_a; -M_s 1]``.  We take the input ``w`` to be the ground
    acceleration ẍ_g and apply the physical inertial load ``-M 1 ẍ_g`` (the
    printed ``-E w`` would be the load of ``w = -ẍ_g``).  Peaks are unaffected;
    the roof absolute acceleration ``ẍ_5 + ẍ_g`` needs the physical sign.
    """

    n_dof: int = N_STOREYS + 1

    def __init__(
        self,
        alpha: float = 4.0,
        mass: float = PAPER_AMD_MASS_KG,
        coupling: str = "paper",
        amd_damping: float = 0.0,
        amd_stiffness: float = 0.0,
        structure: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    ) -> None:
        self.alpha = check_positive("alpha", alpha)
        self.mass = check_positive("mass", mass)
        self.coupling = check_choice("coupling", coupling, COUPLINGS)
        self.amd_damping = check_nonnegative("amd_damping", amd_damping)
        self.amd_stiffness = check_nonnegative("amd_stiffness", amd_stiffness)
        if structure is None:
            ms, cs, ks = structure_matrices_si()
        else:
            if len(structure) != 3:
                raise ValueError("structure must be a tuple (M_s, C_s, K_s)")
            ms, cs, ks = (
                check_square(name, arr, N_STOREYS)
                for name, arr in zip(("M_s", "C_s", "K_s"), structure, strict=True)
            )
            check_definite("M_s", ms)
            check_definite("C_s", cs, semi=True)
            check_definite("K_s", ks, semi=True)
        self.Ms, self.Cs, self.Ks = ms, cs, ks
        with np.errstate(all="ignore"):
            finite = all(np.all(np.isfinite(m)) for m in (self.Ac, self.Bc, self.Ec))
        if not finite:
            raise ValueError(f"the model with alpha = {self.alpha:g}, mass = {self.mass:g} kg, "
                             f"amd_stiffness = {self.amd_stiffness:g} N/m, amd_damping = "
                             f"{self.amd_damping:g} N·s/m is not finite (a parameter beyond "
                             f"float64's range)")

    # --- second-order matrices -------------------------------------------------
    @cached_property
    def L(self) -> np.ndarray:
        """Location of the AMD on the floors (roof), shape (5, 1)."""
        loc = np.zeros((N_STOREYS, 1))
        loc[0, 0] = 1.0
        return loc

    def _couple(self, structural: np.ndarray, device: float) -> np.ndarray:
        # The block form of section 4.1 shared by C and K.
        L = self.L
        top = np.hstack([[[device]], -device * L.T])
        bottom = np.hstack([-device * L, structural + device * (L @ L.T)])
        return np.vstack([top, bottom])

    @cached_property
    def M(self) -> np.ndarray:
        """6x6 mass matrix diag(m_a, M_s) (kg)."""
        return scipy.linalg.block_diag([[self.mass]], self.Ms)

    @cached_property
    def C(self) -> np.ndarray:
        """6x6 damping matrix with C_a (N·s/m)."""
        return self._couple(self.Cs, self.amd_damping)

    @cached_property
    def K(self) -> np.ndarray:
        """6x6 stiffness matrix with K_a (N/m)."""
        return self._couple(self.Ks, self.amd_stiffness)

    @cached_property
    def E(self) -> np.ndarray:
        """Earthquake location matrix [-m_a; -M_s 1] as printed, shape (6, 1)."""
        return -self.M @ np.ones((self.n_dof, 1))

    @cached_property
    def B(self) -> np.ndarray:
        """Control force location matrix, shape (6, 1), see :data:`COUPLINGS`."""
        roof = 1.0 if self.coupling == "paper" else 1.0 / self.alpha
        return np.vstack([[[-1.0 / self.alpha]], roof * self.L])

    # --- first-order form, eq. (2) -------------------------------------------
    @cached_property
    def Ac(self) -> np.ndarray:
        """12x12 continuous system matrix."""
        n = self.n_dof
        minv_k = np.linalg.solve(self.M, self.K)
        minv_c = np.linalg.solve(self.M, self.C)
        return np.block([[np.zeros((n, n)), np.eye(n)], [-minv_k, -minv_c]])

    @cached_property
    def Bc(self) -> np.ndarray:
        """12x1 continuous control input matrix (input: actuator force, N)."""
        return np.vstack([np.zeros((self.n_dof, 1)), np.linalg.solve(self.M, self.B)])

    @cached_property
    def Ec(self) -> np.ndarray:
        """12x1 continuous ground input matrix (input: ẍ_g, m/s²)."""
        return np.vstack([np.zeros((self.n_dof, 1)), np.linalg.solve(self.M, self.E)])

    @cached_property
    def Q(self) -> np.ndarray:
        """Weighting matrix diag(K, M) of eq. (14): strain plus kinetic energy."""
        return scipy.linalg.block_diag(self.K, self.M)

    # --- names and outputs ---------------------------------------------------
    @cached_property
    def state_names(self) -> list[str]:
        """``x_a, x_5 ... x_1, v_a, v_5 ... v_1``."""
        dofs = ["a"] + [str(i) for i in range(N_STOREYS, 0, -1)]
        return [f"x_{d}" for d in dofs] + [f"v_{d}" for d in dofs]

    def state_index(self, name: str) -> int:
        """Index of a state by name or alias (e.g. ``"roof_velocity"``)."""
        key = OUTPUT_ALIASES.get(name, name)
        try:
            return self.state_names.index(key)
        except ValueError:
            known = ", ".join(list(OUTPUT_ALIASES) + self.state_names)
            raise ValueError(f"outputs: unknown state {name!r}; known: {known}") from None

    def selection_matrix(self, names) -> np.ndarray:
        """Matrix D (r x 12) with ``y = D z`` picking the named states."""
        names = list(names)
        if not names:
            raise ValueError("outputs must name at least one state")
        D = np.zeros((len(names), 2 * self.n_dof))
        for row, name in enumerate(names):
            D[row, self.state_index(name)] = 1.0
        if np.linalg.matrix_rank(D) < len(names):
            raise ValueError(f"outputs must not repeat a state: {names}")
        return D

    @cached_property
    def output_names(self) -> list[str]:
        """Outputs of :meth:`plant`: the states, then derived quantities."""
        return self.state_names + ["roof_abs_accel", "amd_stroke", "actuator_stroke"]

    def output_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """(C_y, D_y) with outputs ``C_y z + D_y [u; ẍ_g]`` of :meth:`plant`."""
        n2 = 2 * self.n_dof
        roof = self.n_dof + 1  # row of ẍ_5 in ż
        i_a, i_5 = self.state_index("x_a"), self.state_index("x_5")
        stroke = np.zeros((1, n2))
        stroke[0, i_a], stroke[0, i_5] = 1.0, -1.0
        cy = np.vstack([np.eye(n2), self.Ac[[roof]], stroke, stroke / self.alpha])
        dy = np.zeros((n2 + 3, 2))
        dy[n2, 0] = self.Bc[roof, 0]
        dy[n2, 1] = self.Ec[roof, 0] + 1.0  # absolute = relative + ground
        return cy, dy

    def plant(self) -> control.StateSpace:
        """Continuous plant with inputs ``u`` (N) and ``ground_accel`` (m/s²)."""
        cy, dy = self.output_matrices()
        return control.ss(
            self.Ac,
            np.hstack([self.Bc, self.Ec]),
            cy,
            dy,
            inputs=["u", "ground_accel"],
            outputs=self.output_names,
            states=self.state_names,
            name=f"hpamd_alpha{self.alpha:g}_m{self.mass:g}_{self.coupling}",
        )

    def uncontrolled_structure(self) -> control.StateSpace:
        """The bare frame (no AMD), input ẍ_g, outputs its states."""
        n = N_STOREYS
        a = np.block(
            [[np.zeros((n, n)), np.eye(n)],
             [-np.linalg.solve(self.Ms, self.Ks), -np.linalg.solve(self.Ms, self.Cs)]]
        )
        b = np.vstack([np.zeros((n, 1)), -np.ones((n, 1))])
        return control.ss(a, b, np.eye(2 * n), 0, name="frame")

    def __repr__(self) -> str:
        return (f"HPAMDModel(alpha={self.alpha:g}, mass={self.mass:g}, "
                f"coupling={self.coupling!r}, amd_damping={self.amd_damping:g}, "
                f"amd_stiffness={self.amd_stiffness:g})")
