"""The five-storey frame with the HP-AMD as a pythonfmu slave (exact hold per step).

This file is the template of the structure FMU's script; ``hpamd fmu build``
ships it under a module name unique to its content (see
:mod:`hpamd_fmu.build`) together with ``hpamd_structure_data.json``, the
frame's matrices and the build's plant matrices computed by
:mod:`control_design` (so the FMU needs only numpy at run time and the build
checks that the FMU's plant is the analysis model's).

Both inputs, ``actuator_force`` (N) and ``ground_acceleration`` (m/s²), are
held constant over each communication step [t, t + h), and the state
advances by the exact zero-order-hold discretisation of eq. (2) for that h
(cached per step size).  Outputs at a communication point use the inputs of
the step that ended there (the left limit for the acceleration).

With ``end_stops`` on, the actuator's end stops hold the piston within
``±stroke_limit`` (the mass block within ±α·stroke_limit), as
:mod:`control_design.saturation` does: when a step would end past the stop, the
stop's force over the step puts the piston at it and a plastic impact at the
end of the step brings the stroke velocity to zero; the stop force (its
impact spread over the step) enters the roof acceleration.
"""

from __future__ import annotations

import json
import math
import os

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Real, String
from pythonfmu.enums import Fmi2Status

try:  # the host's Python must provide numpy; say so clearly when it does not
    import numpy as np
except ImportError as _exc:  # pragma: no cover - exercised by a subprocess test
    np = None
    _NUMPY_IMPORT_ERROR = repr(_exc)
else:
    _NUMPY_IMPORT_ERROR = ""

__all__ = ["HPAMDStructure", "UNITS", "OUTPUTS", "NUMPY_MISSING", "DATA_FILE",
           "plant_matrices", "output_matrices", "expm"]

#: Name of the resource file written by the build.
DATA_FILE = "hpamd_structure_data.json"

#: The error text when the host's Python has no numpy (documented in docs/FMU.md).
NUMPY_MISSING = ("HPAMDStructure needs numpy in the Python interpreter that runs "
                 "this FMU (pythonfmu FMUs run inside the host's Python): install it "
                 "there with 'python -m pip install numpy'")

#: Outputs, in value-reference order (after the two inputs).
OUTPUTS = ("roof_velocity", "amd_velocity", "roof_displacement",
           "roof_absolute_acceleration", "amd_displacement", "amd_stroke",
           "drift_5", "drift_4", "drift_3", "drift_2", "drift_1")

UNITS = {
    "actuator_force": "N",
    "ground_acceleration": "m/s2",
    "roof_velocity": "m/s",
    "amd_velocity": "m/s",
    "roof_displacement": "m",
    "roof_absolute_acceleration": "m/s2",
    "amd_displacement": "m",
    "amd_stroke": "m",
    **{f"drift_{i}": "m" for i in range(1, 6)},
    "mass": "kg",
    "alpha": "1",
    "stroke_limit": "m",
}

_DESCRIPTIONS = {
    "roof_velocity": "v_5, roof velocity relative to the ground",
    "amd_velocity": "v_a, mass-block velocity relative to the ground",
    "roof_displacement": "x_5, roof displacement relative to the ground",
    "roof_absolute_acceleration": "x_5'' + x_g'', with the inputs of the last step",
    "amd_displacement": "x_a, mass-block displacement relative to the ground",
    "amd_stroke": "x_a - x_5, mass-block stroke relative to the roof",
    **{f"drift_{i}": f"x_{i} - x_{i - 1} (x_0 = 0), storey {i} drift" for i in range(1, 6)},
}

COUPLINGS = ("paper", "momentum")

# Padé(13) coefficients and the 1-norm bound θ13 of Higham (2005).
_PADE13 = (64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
           1187353796428800.0, 129060195264000.0, 10559470521600.0, 670442572800.0,
           33522128640.0, 1323241920.0, 40840800.0, 960960.0, 16380.0, 182.0, 1.0)
_THETA13 = 5.371920351148152


def expm(A):
    """Matrix exponential by scaling and squaring with a degree-13 Padé approximant.

    Hand-written because the FMU must run with numpy alone (scipy is not
    required in the host's Python); this is Higham's (2005) algorithm for
    ``‖A‖₁ > θ13``, as in ``scipy.linalg.expm``, and the tests compare both.
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    norm = float(np.max(np.sum(np.abs(A), axis=0))) if n else 0.0
    s = max(0, int(math.ceil(math.log2(norm / _THETA13)))) if norm > _THETA13 else 0
    A = A / (2.0 ** s)
    b = _PADE13
    eye = np.eye(n)
    A2 = A @ A
    A4 = A2 @ A2
    A6 = A4 @ A2
    U = A @ (A6 @ (b[13] * A6 + b[11] * A4 + b[9] * A2)
             + b[7] * A6 + b[5] * A4 + b[3] * A2 + b[1] * eye)
    V = (A6 @ (b[12] * A6 + b[10] * A4 + b[8] * A2)
         + b[6] * A6 + b[4] * A4 + b[2] * A2 + b[0] * eye)
    R = np.linalg.solve(V - U, V + U)
    for _ in range(s):
        R = R @ R
    return R


def _couple(structural, device, L):
    # The block form of section 4.1 shared by C and K (as control_design.model).
    top = np.hstack([[[device]], -device * L.T])
    bottom = np.hstack([-device * L, structural + device * (L @ L.T)])
    return np.vstack([top, bottom])


def plant_matrices(data, alpha, mass, coupling):
    """(Ac, Bc, Ec) of eq. (2) from the frame matrices in ``data``.

    The same operations as :class:`control_design.model.HPAMDModel`; the
    build and the tests check that the results are identical.
    """
    Ms, Cs, Ks = (np.array(data[k], dtype=float) for k in ("Ms", "Cs", "Ks"))
    ns = Ms.shape[0]
    n = ns + 1
    L = np.zeros((ns, 1))
    L[0, 0] = 1.0
    M = np.zeros((n, n))
    M[0, 0] = mass
    M[1:, 1:] = Ms
    C = _couple(Cs, float(data["amd_damping"]), L)
    K = _couple(Ks, float(data["amd_stiffness"]), L)
    E = -M @ np.ones((n, 1))
    roof = 1.0 if coupling == "paper" else 1.0 / alpha
    B = np.vstack([[[-1.0 / alpha]], roof * L])
    Ac = np.block([[np.zeros((n, n)), np.eye(n)],
                   [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    Bc = np.vstack([np.zeros((n, 1)), np.linalg.solve(M, B)])
    Ec = np.vstack([np.zeros((n, 1)), np.linalg.solve(M, E)])
    return Ac, Bc, Ec


def output_matrices(Ac, Bc, Ec):
    """(Cy, Dy) with ``[OUTPUTS] = Cy z + Dy [u, ẍ_g]`` for z = [x_a, x_5..x_1, v_a, v_5..v_1]."""
    n2 = Ac.shape[0]
    n = n2 // 2
    rows = {"roof_velocity": {n + 1: 1.0}, "amd_velocity": {n: 1.0},
            "roof_displacement": {1: 1.0}, "amd_displacement": {0: 1.0},
            "amd_stroke": {0: 1.0, 1: -1.0}}
    for storey in range(1, n):          # storey i is state index n - i (x_5 at 1)
        idx = n - storey
        rows[f"drift_{storey}"] = {idx: 1.0} if storey == 1 else {idx: 1.0, idx + 1: -1.0}
    Cy = np.zeros((len(OUTPUTS), n2))
    Dy = np.zeros((len(OUTPUTS), 2))
    for r, name in enumerate(OUTPUTS):
        if name == "roof_absolute_acceleration":
            Cy[r] = Ac[n + 1]
            Dy[r] = Bc[n + 1, 0], Ec[n + 1, 0] + 1.0
        else:
            for col, value in rows[name].items():
                Cy[r, col] = value
    return Cy, Dy


class HPAMDStructure(Fmi2Slave):
    """Five-storey frame with the HP-AMD (Table I, section 4.1), exact hold per step.

    Inputs ``actuator_force`` (N), ``ground_acceleration`` (m/s²); outputs
    :data:`OUTPUTS`; parameters ``alpha``, ``mass`` (kg) and ``coupling``
    (``"paper"`` or ``"momentum"``).
    """

    author = "HP-AMD toolbox developers"
    description = ("HP-AMD five-storey frame (Wang, Lee and Chen): inputs held over "
                   "each communication step, exact zero-order-hold discretisation")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        with open(os.path.join(self.resources, DATA_FILE), encoding="utf-8") as fh:
            self._data = json.load(fh)
        build = self._data["build"]
        self.alpha = float(build["alpha"])
        self.mass = float(build["mass"])
        self.coupling = str(build["coupling"])
        # End stops: off unless the build says otherwise.
        self.end_stops = bool(build.get("end_stops", False))
        self.stroke_limit = float(build.get("stroke_limit", 0.075))
        self.actuator_force = 0.0
        self.ground_acceleration = 0.0
        self._y = [0.0] * len(OUTPUTS)
        self._z = [0.0] * (2 * (len(self._data["Ms"]) + 1))
        self._step_index = 0
        self._start_time = 0.0
        self._cache = {}
        self._matrices = None
        self._refusal = ""

        inp = dict(causality=Fmi2Causality.input, variability=Fmi2Variability.continuous)
        self.register_variable(Real("actuator_force", description="actuator force u, "
                                    "held over each communication step", **inp))
        self.register_variable(Real("ground_acceleration", description="ground "
                                    "acceleration x_g'', held over each step", **inp))
        self._output_index = {}
        for i, name in enumerate(OUTPUTS):
            var = Real(name, causality=Fmi2Causality.output,
                       variability=Fmi2Variability.continuous,
                       description=_DESCRIPTIONS[name], getter=lambda i=i: self._y[i])
            self.register_variable(var)
            self._output_index[var.value_reference] = i
        fixed = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        self.register_variable(Real("alpha", description="stroke amplification of the "
                                    "pulley block", **fixed))
        self.register_variable(Real("mass", description="mass block m_a", **fixed))
        self.register_variable(String("coupling", description="'paper': B = [-1/alpha; L]"
                                      " as printed; 'momentum': B = [-1/alpha; L/alpha]",
                                      **fixed))
        self.register_variable(Boolean("end_stops", description="the actuator's end "
                                       "stops hold |x_a - x_5|/alpha <= stroke_limit",
                                       **fixed))
        self.register_variable(Real("stroke_limit", description="end stops of the "
                                    "piston (MTS 244.11: 7.5 cm dynamic)", **fixed))

    # --- FMI life cycle ------------------------------------------------------
    def setup_experiment(self, start_time, *args):
        self._start_time = float(start_time)

    def parameter_problems(self) -> list[str]:
        """Every problem with the parameters (empty: none)."""
        problems = []
        for name in ("alpha", "mass"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                problems.append(f"{name} must be positive and finite, got {value!r}")
        if self.coupling not in COUPLINGS:
            problems.append(f"coupling must be 'paper' or 'momentum', got {self.coupling!r}")
        if self.end_stops and not (math.isfinite(self.stroke_limit) and self.stroke_limit > 0):
            problems.append(f"stroke_limit must be positive and finite, got "
                            f"{self.stroke_limit!r}")
        return problems

    def exit_initialization_mode(self):
        # A refusal is logged and makes every doStep return fmi2Discard; not an
        # exception, which pythonfmu 0.7 turns into fmi2Fatal (see controller).
        if np is None:
            self.log(f"{NUMPY_MISSING} ({_NUMPY_IMPORT_ERROR})", Fmi2Status.error)
            self._refusal = f"HPAMDStructure: refused at initialisation: {NUMPY_MISSING}"
            self.log(self._refusal, Fmi2Status.error)
            return
        problems = self.parameter_problems()
        if problems:
            for p in problems:
                self.log(f"HPAMDStructure: {p}", Fmi2Status.error)
            self._refusal = "HPAMDStructure: refused at initialisation: " + "; ".join(problems)
            self.log(self._refusal, Fmi2Status.error)
            return
        Ac, Bc, Ec = plant_matrices(self._data, self.alpha, self.mass, self.coupling)
        Cy, Dy = output_matrices(Ac, Bc, Ec)
        self._matrices = (Ac, np.hstack([Bc, Ec]), Cy, Dy)
        self._impulse = Bc[:, 0].copy()  # [0; M^-1 B]: state change per unit impulse
        self._cache = {}
        self._nz = Ac.shape[0]
        self._x = np.zeros(self._nz + 2)           # [z; u; w]
        self._x[:self._nz] = self._z

    def _discrete(self, h):
        # Exact zero-order hold of both inputs: one exponential of the
        # augmented matrix [[Ac, [Bc Ec]], [0, 0]]·h, cached per step size.
        # The step map and the outputs are fused into one matrix acting on
        # x = [z; u; w]: [z'; y'] = [[A, B], [Cy A, Cy B + Dy]] x, so that a step
        # costs one small matrix-vector product.
        try:
            return self._cache[h]
        except KeyError:
            pass
        Ac, Bin, Cy, Dy = self._matrices
        n, m = Bin.shape
        aug = np.zeros((n + m, n + m))
        aug[:n, :n], aug[:n, n:] = Ac, Bin
        F = expm(aug * h)
        A, B = F[:n, :n], F[:n, n:]
        self._cache[h] = np.vstack([np.hstack([A, B]), np.hstack([Cy @ A, Cy @ B + Dy])])
        return self._cache[h]

    def do_step(self, current_time, step_size):
        if self._matrices is None:
            self.log(self._refusal or "HPAMDStructure: doStep before initialisation",
                     Fmi2Status.error)
            return False
        u, w = self.actuator_force, self.ground_acceleration
        if not (math.isfinite(u) and math.isfinite(w)):
            self.log(f"HPAMDStructure: non-finite input at t = {current_time!r} s "
                     f"(actuator_force = {u!r}, ground_acceleration = {w!r}); step refused",
                     Fmi2Status.error)
            return False
        if not (step_size > 0):
            self.log(f"HPAMDStructure: step size must be positive, got {step_size!r}",
                     Fmi2Status.error)
            return False
        x = self._x
        x[self._nz] = u
        x[self._nz + 1] = w
        D = self._discrete(step_size)
        r = D @ x
        nz = self._nz
        if self.end_stops:
            s = r[0] - r[1]
            lim = self.alpha * self.stroke_limit
            if abs(s) > lim:
                r = self._end_stop(r, s, lim, D, u, w, step_size)
        x[:nz] = r[:nz]
        self._y = r[nz:].tolist()
        self._step_index += 1
        return True

    def _end_stop(self, r, s, lim, D, u, w, h):
        # The stop force f over the step (through the force column of the
        # step map) puts the piston at the stop; a plastic impact J at the end
        # zeroes the stroke velocity (indices: x_a 0, x_5 1, v_a n, v_5 n+1).
        nz = self._nz
        n = nz // 2
        Bd = D[:nz, nz]
        imp = self._impulse
        f = (math.copysign(lim, s) - s) / (Bd[0] - Bd[1])
        z = r[:nz] + Bd * f
        J = -(z[n] - z[n + 1]) / (imp[n] - imp[n + 1])
        z = z + imp * J
        _, _, Cy, Dy = self._matrices
        y = Cy @ z + Dy[:, 0] * (u + f + J / h) + Dy[:, 1] * w
        return np.concatenate([z, y])

    def set_real(self, vrs, values):
        # Fast path for the two inputs (set every step by the host).
        if vrs == [0, 1]:
            self.actuator_force, self.ground_acceleration = values
        else:
            super().set_real(vrs, values)

    def get_real(self, vrs):
        # Fast path for the outputs (read every step); anything else goes
        # through pythonfmu's generic getter.
        try:
            y, index = self._y, self._output_index
            return [y[index[vr]] for vr in vrs]
        except KeyError:
            return super().get_real(vrs)

    # --- FMU state: variables plus the continuous state ------------------------
    def _get_fmu_state(self):
        state = super()._get_fmu_state()
        state.update(_y=list(self._y), _step_index=self._step_index,
                     _start_time=self._start_time,
                     _z=(self._x[:self._nz].tolist() if self._matrices is not None
                         else list(self._z)))
        return state

    def _set_fmu_state(self, state):
        outputs = set(OUTPUTS)
        super()._set_fmu_state({k: v for k, v in state.items() if k not in outputs})
        self._y = list(state["_y"])
        self._z = list(state["_z"])
        if self._matrices is not None:
            self._x[:self._nz] = self._z
