"""A linear building with one or several active mass drivers (paper, section 4.1).

The displacement vector is ``x = [x_a1 .. x_ak; x_n, x_(n-1), .., x_1]``
(the AMDs' mass blocks first, then the floors roof first, all relative to the
ground), and the state is ``z = [x; ẋ]``, named by
:func:`control_design.signals.state_names`.  Everything is SI.  The default
is the paper's five-storey frame (Table I) with one AMD on the roof.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg

from .building import AMDSpec, Building
from .constants import COUPLINGS
from .model_inputs import AMD_SPEC_FIELD, amd_specs, checked_structure
from .sensors import selection_matrix, sensor_row
from .signals import (
    GROUND_ACCELERATION,
    amd_signal,
    drift_names,
    floor_signal,
    legacy_state_name,
    state_names,
)

if TYPE_CHECKING:  # python-control loads with the first StateSpace built (plant())
    import control
__all__ = ["HPAMDModel", "COUPLINGS", "legacy_state_name"]

# ``COUPLINGS`` (re-exported): ``"paper"``: B = [-1/α; L] as printed (the floor
# receives the full actuator force u, the mass u/α).  ``"momentum"``:
# B = [-1/α; L/α], the floor receives the reaction of the force on the mass.

#: A model on a congruent frame shares these with its own (arrays copied): free of C_s, K_s.
_FRAME_FREE = ("Ms", "amds", "n_floors", "n_amds", "n_dof", "building_name")
_FRAME_FREE_ARRAYS = ("alphas", "L", "M", "E", "B", "Bc", "Ec")


class HPAMDModel:
    """A building plus its active mass drivers, eq. (1) with section 4.1's matrices.

    Parameters
    ----------
    alpha : float
        Stroke amplification of the pulley block (mass stroke / actuator
        stroke), > 0 (default 4).
    mass : float
        Mass block m_a in kg, > 0 (default 400).
    coupling : {"paper", "momentum"}
        Location of the actuator force, see :data:`COUPLINGS` (default "paper").
    amd_damping, amd_stiffness : float
        C_a (N·s/m) and K_a (N/m) between the mass block and its floor; the
        paper uses 0 for both.
    structure : tuple of arrays, optional
        (M_s, C_s, K_s) of any n floors in SI, roof first (square, symmetric,
        M_s positive definite, C_s and K_s positive semidefinite); default
        Table I.
    floor : int, optional
        Level of the single AMD, counted down from the roof (1 = roof, the
        default).
    amds : sequence of AMDSpec, optional
        Several AMDs (in this order: ``_1`` .. ``_k`` in signal names); the
        single-AMD keywords above must then be left out.
    building : Building, optional
        The structure's matrices and, when it has any, its AMDs; the
        single-AMD keywords given override its single AMD's values.

    Notes
    -----
    The single-AMD keywords default to ``None``, "not given": the building's
    AMD's value, else the paper's (α = 4, m_a = 400 kg, "paper", 0, 0, roof).
    With ``amds`` (or a building of several AMDs) they may only be left out
    or repeat those values.

    Equation (1) reads ``M ẍ + C ẋ + K x = -E w + B u`` with
    ``E = [-m_a; -M_s 1]``.  We take the input ``w`` to be the ground
    acceleration ẍ_g and apply the physical inertial load ``-M 1 ẍ_g`` (the
    printed ``-E w`` would be the load of ``w = -ẍ_g``).  Peaks are unaffected;
    the roof absolute acceleration ``ẍ_n + ẍ_g`` needs the physical sign.
    """

    def __init__(
        self,
        alpha: float | None = None,
        mass: float | None = None,
        coupling: str | None = None,
        amd_damping: float | None = None,
        amd_stiffness: float | None = None,
        structure: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
        *,
        floor: int | None = None,
        amds: Sequence[AMDSpec] | None = None,
        building: Building | None = None,
    ) -> None:
        self.Ms, self.Cs, self.Ks = checked_structure(structure, building)
        self.amds = amd_specs({"alpha": alpha, "mass": mass, "coupling": coupling,
                                "amd_damping": amd_damping, "amd_stiffness": amd_stiffness,
                                "floor": floor}, amds, building)
        self.n_floors = int(self.Ms.shape[0])
        self.n_amds = len(self.amds)
        self.n_dof = self.n_amds + self.n_floors
        self.building_name = None if building is None else building.name
        for j, spec in enumerate(self.amds):
            if spec.floor > self.n_floors:
                where = "floor" if amds is None else f"amds[{j}].floor"
                raise ValueError(f"{where} must be in 1..{self.n_floors} (1 = roof) for a "
                                 f"building of {self.n_floors} floors, got {spec.floor}")
        with np.errstate(all="ignore"):
            finite = all(np.all(np.isfinite(m)) for m in (self.Ac, self.Bc, self.Ec))
        if not finite:
            raise ValueError(f"the model {self!r} is not finite (a parameter beyond "
                             f"float64's range)")

    # --- the AMDs ----------------------------------------------------------------
    def _single(self, name: str):
        if self.n_amds != 1:
            raise ValueError(f"{name} is defined for a single AMD; this model has "
                             f"{self.n_amds}: use model.amds[j].{AMD_SPEC_FIELD.get(name, name)}")
        return getattr(self.amds[0], AMD_SPEC_FIELD.get(name, name))

    @property
    def alpha(self) -> float:
        """α of the single AMD (ValueError for several: see :attr:`alphas`)."""
        return self._single("alpha")

    @property
    def mass(self) -> float:
        """m_a of the single AMD (kg)."""
        return self._single("mass")

    @property
    def coupling(self) -> str:
        """Coupling of the single AMD."""
        return self._single("coupling")

    @property
    def amd_damping(self) -> float:
        """C_a of the single AMD (N·s/m)."""
        return self._single("amd_damping")

    @property
    def amd_stiffness(self) -> float:
        """K_a of the single AMD (N/m)."""
        return self._single("amd_stiffness")

    @cached_property
    def alphas(self) -> np.ndarray:
        """α of every AMD, shape (k,)."""
        return np.array([spec.alpha for spec in self.amds])

    def amd_floor_index(self, j: int) -> int:
        """Row of AMD ``j``'s floor (0-based) among the floors, roof first.

        Parameters
        ----------
        j : int
            The AMD, 0-based (the order of :attr:`amds`).

        Returns
        -------
        int
        """
        return self.amds[j].floor - 1

    def amd_floor_number(self, j: int) -> int:
        """Paper number of AMD ``j``'s floor (1 = first floor, n = roof).

        Parameters
        ----------
        j : int
            The AMD, 0-based (the order of :attr:`amds`).

        Returns
        -------
        int
        """
        return self.n_floors - self.amds[j].floor + 1

    # --- second-order matrices -------------------------------------------------
    @cached_property
    def L(self) -> np.ndarray:
        """Location of the AMDs on the floors, shape (n, k): ``L[f, j] = 1``."""
        loc = np.zeros((self.n_floors, self.n_amds))
        for j in range(self.n_amds):
            loc[self.amd_floor_index(j), j] = 1.0
        return loc

    def _couple(self, structural: np.ndarray, device: np.ndarray) -> np.ndarray:
        # The block form of section 4.1 shared by C and K, one device per AMD.
        L = self.L
        top = np.hstack([np.diag(device), (-device)[:, None] * L.T])
        bottom = np.hstack([(-device)[None, :] * L, structural + L @ np.diag(device) @ L.T])
        return np.vstack([top, bottom])

    @cached_property
    def M(self) -> np.ndarray:
        """Mass matrix diag(m_a1 .. m_ak, M_s) (kg)."""
        return scipy.linalg.block_diag(np.diag([spec.mass for spec in self.amds]), self.Ms)

    @cached_property
    def C(self) -> np.ndarray:
        """Damping matrix with the AMDs' C_a (N·s/m)."""
        return self._couple(self.Cs, np.array([spec.damping for spec in self.amds]))

    @cached_property
    def K(self) -> np.ndarray:
        """Stiffness matrix with the AMDs' K_a (N/m)."""
        return self._couple(self.Ks, np.array([spec.stiffness for spec in self.amds]))

    @cached_property
    def E(self) -> np.ndarray:
        """Earthquake location matrix [-m_a; -M_s 1] as printed, shape (n_dof, 1)."""
        return -self.M @ np.ones((self.n_dof, 1))

    @cached_property
    def B(self) -> np.ndarray:
        """Control force location matrix, shape (n_dof, k), see :data:`COUPLINGS`."""
        floor = np.array([1.0 if spec.coupling == "paper" else 1.0 / spec.alpha
                          for spec in self.amds])
        return np.vstack([np.diag(-1.0 / self.alphas), floor[None, :] * self.L])

    # --- first-order form, eq. (2) -------------------------------------------
    @cached_property
    def Ac(self) -> np.ndarray:
        """Continuous system matrix (2 n_dof x 2 n_dof)."""
        n = self.n_dof
        minv_k = np.linalg.solve(self.M, self.K)
        minv_c = np.linalg.solve(self.M, self.C)
        return np.block([[np.zeros((n, n)), np.eye(n)], [-minv_k, -minv_c]])

    @cached_property
    def Bc(self) -> np.ndarray:
        """Continuous control input matrix (2 n_dof x k; inputs: actuator forces, N)."""
        return np.vstack([np.zeros((self.n_dof, self.n_amds)), np.linalg.solve(self.M, self.B)])

    @cached_property
    def Ec(self) -> np.ndarray:
        """Continuous ground input matrix (2 n_dof x 1; input: ẍ_g, m/s²)."""
        return np.vstack([np.zeros((self.n_dof, 1)), np.linalg.solve(self.M, self.E)])

    @cached_property
    def Q(self) -> np.ndarray:
        """Weighting matrix diag(K, M) of eq. (14): strain plus kinetic energy."""
        return scipy.linalg.block_diag(self.K, self.M)

    # --- names and outputs ---------------------------------------------------
    @cached_property
    def state_names(self) -> list[str]:
        """:func:`control_design.signals.state_names` of this model."""
        return state_names(self.n_floors, self.n_amds)

    @cached_property
    def input_names(self) -> list[str]:
        """``actuator_force[_j]`` of each AMD, then ``ground_acceleration``."""
        return self.amd_names("actuator_force") + [GROUND_ACCELERATION]

    def amd_names(self, quantity: str) -> list[str]:
        """``quantity`` of each AMD: ``["amd_stroke"]`` or ``["amd_stroke_1", ...]``.

        Parameters
        ----------
        quantity : str
            A per-AMD signal, e.g. ``"amd_stroke"``, ``"actuator_force"``.

        Returns
        -------
        list of str
        """
        return [amd_signal(quantity, j, self.n_amds) for j in range(1, self.n_amds + 1)]

    def floor_name(self, quantity: str, j: int) -> str:
        """``quantity`` of AMD ``j``'s floor (0-based ``j``): ``"roof_velocity"``.

        Parameters
        ----------
        quantity : str
            A per-floor signal, e.g. ``"velocity"``.
        j : int
            The AMD, 0-based.

        Returns
        -------
        str
        """
        return floor_signal(quantity, self.amd_floor_number(j), self.n_floors)

    def state_index(self, name: str) -> int:
        """Index of a state by name (old names ``x_5``, ``v_a`` warn and still work).

        Parameters
        ----------
        name : str
            A name of :attr:`state_names`.

        Returns
        -------
        int

        Raises
        ------
        ValueError
            For an unknown name, listing the known ones.
        """
        names = self.state_names
        if name in names:
            return names.index(name)
        new = legacy_state_name(str(name), self.n_floors, self.n_amds)
        if new is not None:
            warnings.warn(f"state name {name!r} is deprecated; use {new!r}",
                          DeprecationWarning, stacklevel=2)
            return names.index(new)
        raise ValueError(f"outputs: unknown state {name!r}; known: {', '.join(names)}")

    def sensor_names(self) -> list[str]:
        """Names a sensor may measure: the states, each AMD's ``amd_stroke`` and
        ``actuator_stroke``, the storey drifts."""
        return (self.state_names + self.amd_names("amd_stroke")
                + self.amd_names("actuator_stroke") + drift_names(self.n_floors))

    def sensor_row(self, name: str) -> np.ndarray:
        """The row ``d`` (2 n_dof) with ``d z`` the signal ``name`` (:meth:`sensor_names`).

        Parameters
        ----------
        name : str
            A state, an AMD's ``amd_stroke`` or ``actuator_stroke``, or a drift.

        Returns
        -------
        ndarray, shape (2 n_dof,)
        """
        return sensor_row(self, name)

    def selection_matrix(self, names) -> np.ndarray:
        """Matrix D (r x 2 n_dof) with ``y = D z``, one row per named signal.

        Parameters
        ----------
        names : iterable of str
            Names of :meth:`sensor_names` (states, strokes, drifts), linearly
            independent.

        Returns
        -------
        ndarray, shape (r, 2 n_dof)
        """
        return selection_matrix(self, names)

    def default_outputs(self) -> list[str]:
        """For each AMD its floor's velocity and its own: the paper's roof and AMD velocity."""
        out: list[str] = []
        amd_v = self.amd_names("amd_velocity")
        for j in range(self.n_amds):
            for name in (self.floor_name("velocity", j), amd_v[j]):
                if name not in out:
                    out.append(name)
        return out

    @cached_property
    def roof_acceleration_name(self) -> str:
        """``roof_absolute_acceleration``."""
        return floor_signal("absolute_acceleration", self.n_floors, self.n_floors)

    @cached_property
    def output_names(self) -> list[str]:
        """Outputs of :meth:`plant`: the states, the roof absolute acceleration, each
        AMD's ``amd_stroke`` and ``actuator_stroke``, the storey drifts."""
        return (self.state_names + [self.roof_acceleration_name]
                + self.amd_names("amd_stroke") + self.amd_names("actuator_stroke")
                + drift_names(self.n_floors))

    def stroke_matrix(self) -> np.ndarray:
        """Rows ``x_aj - x_f(j)`` on the state (k x 2 n_dof): each AMD's stroke."""
        S = np.zeros((self.n_amds, 2 * self.n_dof))
        for j in range(self.n_amds):
            S[j, j] = 1.0
            S[j, self.n_amds + self.amd_floor_index(j)] = -1.0
        return S

    def drift_matrix(self) -> np.ndarray:
        """Rows ``x_i - x_(i-1)`` on the state (n x 2 n_dof), storey 1 first."""
        Dr = np.zeros((self.n_floors, 2 * self.n_dof))
        k, n = self.n_amds, self.n_floors
        for storey in range(1, n + 1):
            Dr[storey - 1, k + n - storey] = 1.0
            if storey > 1:
                Dr[storey - 1, k + n - storey + 1] = -1.0
        return Dr

    def output_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """(C_y, D_y) with outputs ``C_y z + D_y [u; ẍ_g]`` of :meth:`plant`."""
        n2, k = 2 * self.n_dof, self.n_amds
        roof = self.n_dof + k  # row of ẍ_n in ż
        stroke = self.stroke_matrix()
        cy = np.vstack([np.eye(n2), self.Ac[[roof]], stroke, stroke / self.alphas[:, None],
                        self.drift_matrix()])
        dy = np.zeros((cy.shape[0], k + 1))
        dy[n2, :k] = self.Bc[roof, :]
        dy[n2, k] = self.Ec[roof, 0] + 1.0  # absolute = relative + ground
        return cy, dy

    def roof_acceleration_terms(self) -> tuple[np.ndarray, np.ndarray, float]:
        """``(c, d_u, d_w)`` with ``ẍ_n + ẍ_g = c z + d_u u + d_w ẍ_g`` (read-only arrays)."""
        return self._roof_acceleration_terms

    @cached_property
    def _roof_acceleration_terms(self) -> tuple[np.ndarray, np.ndarray, float]:
        # Every response and metric needs these rows: computed once per model.
        cy, dy = self.output_matrices()
        row = self.output_names.index(self.roof_acceleration_name)
        c, d_u = cy[row].copy(), dy[row, :self.n_amds].copy()
        c.flags.writeable = d_u.flags.writeable = False
        return c, d_u, float(dy[row, self.n_amds])

    def plant(self) -> control.StateSpace:
        """Continuous plant with inputs ``actuator_force[_j]`` (N), ``ground_acceleration``."""
        import control  # deferred: only the python-control objects need it

        cy, dy = self.output_matrices()
        return control.ss(self.Ac, np.hstack([self.Bc, self.Ec]), cy, dy,
                          inputs=self.input_names, outputs=self.output_names,
                          states=self.state_names, name=self._label())

    def uncontrolled_state_matrix(self) -> np.ndarray:
        """State matrix of the bare structure (no AMD), states ``[x_s; ẋ_s]``."""
        n, solve = self.n_floors, np.linalg.solve
        return np.block([[np.zeros((n, n)), np.eye(n)],
                         [-solve(self.Ms, self.Ks), -solve(self.Ms, self.Cs)]])

    def uncontrolled_structure(self) -> control.StateSpace:
        """The bare structure (no AMD), input ẍ_g, outputs its states."""
        import control  # deferred: only the python-control objects need it

        b = np.vstack([np.zeros((self.n_floors, 1)), -np.ones((self.n_floors, 1))])
        return control.ss(self.uncontrolled_state_matrix(), b, np.eye(b.shape[0]), 0,
                          name="frame")

    def replaced(self, *, structure=None, amds: Sequence[AMDSpec] | None = None
                 ) -> HPAMDModel:
        """The same building (name too) with other ``(M_s, C_s, K_s)`` or AMDs (else kept).

        Parameters
        ----------
        structure : tuple of arrays, optional
            ``(M_s, C_s, K_s)`` in SI.
        amds : sequence of AMDSpec, optional

        Returns
        -------
        HPAMDModel
        """
        out = HPAMDModel(structure=(self.Ms, self.Cs, self.Ks) if structure is None
                         else structure, amds=self.amds if amds is None else amds)
        out.building_name = self.building_name
        return out

    def _on_congruent_frame(self, cs: np.ndarray, ks: np.ndarray) -> HPAMDModel:
        """:meth:`replaced` with ``(M_s, cs, ks)``, ``cs``, ``ks`` congruent to ``C_s``, ``K_s``.

        For frames derived from this validated one (``Tᵀ S … S T``, S > 0: definiteness
        kept), not checked again; M, B, E, B_c, E_c: this model's.
        """
        out, mine = object.__new__(HPAMDModel), vars(self)
        out.__dict__.update({k: mine[k] for k in _FRAME_FREE})
        out.__dict__.update({k: mine[k].copy() for k in _FRAME_FREE_ARRAYS if k in mine})
        out.Cs, out.Ks = np.array(cs, float), np.array(ks, float)
        if np.all(np.isfinite(out.Ac)):
            return out
        raise ValueError(f"the model {out!r} is not finite (a parameter beyond float64's range)")

    def _label(self) -> str:
        if self.n_amds == 1:
            return f"hpamd_alpha{self.alpha:g}_m{self.mass:g}_{self.coupling}"
        return f"hpamd_{self.n_floors}floors_{self.n_amds}amds"

    def __repr__(self) -> str:
        if self.n_amds == 1:
            spec = self.amds[0]
            text = (f"HPAMDModel(alpha={spec.alpha:g}, mass={spec.mass:g}, "
                    f"coupling={spec.coupling!r}, amd_damping={spec.damping:g}, "
                    f"amd_stiffness={spec.stiffness:g}")
            if spec.floor != 1:
                text += f", floor={spec.floor}"
        else:
            text = f"HPAMDModel(amds={list(self.amds)!r}"
        if self.n_floors != 5 or self.building_name is not None:
            text += f", n_floors={self.n_floors}"
        return text + ")"
