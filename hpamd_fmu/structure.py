"""The five-storey frame with the HP-AMD as a pythonfmu slave (exact hold per step).

This file is the structure FMU's script (the pythonfmu kind; the native kind
is the C code of ``hpamd_fmu/c``, with the same operations).  ``hpamd fmu
build --kind python`` ships it under a module name unique to its content
(see :mod:`hpamd_fmu.build`) together with the resource file
``hpamd_parameters.txt``: the frame's matrices, the build's plant and its
exact hold over the build's step, computed by :mod:`control_design` (so the
FMU needs only numpy at run time).

Both inputs, ``actuator_force`` (N) and ``ground_acceleration`` (m/s²), are
held constant over each communication step [t, t + h), and the state
advances by the exact zero-order-hold discretisation of eq. (2) for that h:
the build's for the build's step and plant, else computed here and kept in
a cache of :data:`CACHE_SIZE` step sizes.  Outputs at a communication point
use the inputs of the step that ended there (the left limit for the
acceleration).

With ``end_stops`` on, the actuator's end stops hold the piston within
``±stroke_limit`` (the mass block within ±α·stroke_limit), as
:mod:`control_design.saturation` does: when a step would end past the stop, the
stop's force over the step puts the piston at it and a plastic impact at the
end of the step brings the stroke velocity to zero; the stop force (its
impact spread over the step) enters the roof acceleration.
"""

from __future__ import annotations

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

__all__ = ["HPAMDStructure", "UNITS", "OUTPUTS", "NUMPY_MISSING", "PARAMETER_FILE",
           "CACHE_SIZE", "plant_matrices", "output_matrices", "expm", "read_parameter_file"]

#: Name of the resource file written by the build (hpamd_fmu.resource).
PARAMETER_FILE = "hpamd_parameters.txt"

#: Step sizes whose hold is kept (the oldest is dropped first).
CACHE_SIZE = 8

_N_STATES = 12


def read_parameter_file(path: str) -> dict:
    """Name -> float(s) or word of a parameter file (hpamd_fmu.resource's format).

    A copy of :func:`hpamd_fmu.resource.parse_parameter_file`, because the
    FMU's script runs without the toolbox installed; a test checks both.
    """
    out = {}
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            if not line.strip() or line.startswith("#"):
                continue
            name, *values = line.split()
            if name in ("model", "guid", "coupling"):
                out[name] = values[0]
            else:
                out[name] = [float.fromhex(v) for v in values]
    return out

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
        self._data = read_parameter_file(os.path.join(self.resources, PARAMETER_FILE))
        data = self._data
        self.alpha = data["alpha"][0]
        self.mass = data["mass"][0]
        self.coupling = data["coupling"]
        self.end_stops = bool(data["end_stops"][0])
        self.stroke_limit = data["stroke_limit"][0]
        self.actuator_force = 0.0
        self.ground_acceleration = 0.0
        self._y = [0.0] * len(OUTPUTS)
        self._z = [0.0] * _N_STATES
        self._start_time = 0.0
        self._time = 0.0
        self._cache = {}
        self._matrices = None
        self._initialized = False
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
        data = self._data
        n = _N_STATES
        build_plant = (self.alpha == data["alpha"][0] and self.mass == data["mass"][0]
                       and self.coupling == data["coupling"])
        if build_plant:
            Ac = np.array(data["Ac"]).reshape(n, n)
            Bc = np.array(data["Bc"]).reshape(n, 1)
            Ec = np.array(data["Ec"]).reshape(n, 1)
        else:
            frame = {k: np.array(data[k]).reshape(5, 5) for k in ("Ms", "Cs", "Ks")}
            frame.update(amd_damping=data["amd_damping"][0],
                         amd_stiffness=data["amd_stiffness"][0])
            Ac, Bc, Ec = plant_matrices(frame, self.alpha, self.mass, self.coupling)
        self._matrices = (Ac, Bc[:, 0].copy(), Ec[:, 0].copy())
        self._build_hold = None
        if build_plant:
            self._build_hold = (data["step"][0], np.array(data["Ad"]).reshape(n, n),
                                np.array(data["BEd"]).reshape(n, 2))
        self._cache = {}
        self._x = np.array(self._z, dtype=float)
        self._time = self._start_time
        self._initialized = True

    def _discrete(self, h):
        # Exact zero-order hold of both inputs: the exponential of the
        # augmented matrix [[Ac, [Bc Ec]], [0, 0]]·h; the build's for its
        # step, others cached (at most CACHE_SIZE: a run with varying steps
        # costs bounded memory).
        hold = self._build_hold
        if hold is not None and h == hold[0]:
            return hold[1], hold[2]
        try:
            return self._cache[h]
        except KeyError:
            pass
        Ac, Bc, Ec = self._matrices
        n = Ac.shape[0]
        aug = np.zeros((n + 2, n + 2))
        aug[:n, :n], aug[:n, n], aug[:n, n + 1] = Ac, Bc, Ec
        with np.errstate(all="ignore"):
            F = expm(aug * h)
        if not np.all(np.isfinite(F)):
            return None
        if len(self._cache) >= CACHE_SIZE:
            self._cache.pop(next(iter(self._cache)))
        self._cache[h] = (F[:n, :n], F[:n, n:])
        return self._cache[h]

    def _refuse(self, message):
        self.log(f"HPAMDStructure: {message}", Fmi2Status.error)
        return False

    def do_step(self, current_time, step_size):
        if not self._initialized:
            return self._refuse(self._refusal[len("HPAMDStructure: "):] if self._refusal
                                else "doStep before a successful initialisation")
        t, h = float(current_time), float(step_size)
        if not (math.isfinite(t) and math.isfinite(h) and h > 0):
            return self._refuse(f"doStep(t = {t!r} s, h = {h!r} s): the time must be finite "
                                "and the step positive and finite")
        if abs(t - self._time) > 1e-6 * h:
            return self._refuse(f"doStep at t = {t!r} s, expected {self._time!r} s (steps "
                                "must follow each other)")
        u, w = self.actuator_force, self.ground_acceleration
        if not (math.isfinite(u) and math.isfinite(w)):
            return self._refuse(f"non-finite input at t = {t!r} s (actuator_force = {u!r}, "
                                f"ground_acceleration = {w!r}); step refused")
        hold = self._discrete(h)
        if hold is None:
            return self._refuse(f"the hold over h = {h!r} s is not finite; step refused")
        A, BE = hold
        Ac, Bc, Ec = self._matrices
        with np.errstate(all="ignore"):
            # The order of control_design.multirate: (A z + B u) + E w.
            zn = A @ self._x + BE[:, 0] * u + BE[:, 1] * w
            stop = 0.0
            if self.end_stops:
                s = zn[0] - zn[1]
                lim = self.alpha * self.stroke_limit
                if abs(s) > lim:
                    f = (math.copysign(lim, s) - s) / (BE[0, 0] - BE[1, 0])
                    zn = zn + BE[:, 0] * f
                    J = -(zn[6] - zn[7]) / (Bc[6] - Bc[7])
                    zn = zn + Bc * J
                    stop = f + J / h
            acc = float(zn @ Ac[7]) + Bc[7] * (u + stop) + (Ec[7] + 1.0) * w
        if not (np.all(np.isfinite(zn)) and math.isfinite(acc)):
            return self._refuse(f"the state is not finite after the step from t = {t!r} s "
                                "(inputs too large); step refused")
        self._x = zn
        z = zn.tolist()
        self._y = [z[7], z[6], z[1], acc, z[0], z[0] - z[1],
                   z[1] - z[2], z[2] - z[3], z[3] - z[4], z[4] - z[5], z[5]]
        self._time = t + h
        return True

    def set_real(self, vrs, values):
        # Fast path for the two inputs (set every step by the host).
        if vrs == [0, 1]:
            self.actuator_force, self.ground_acceleration = values
        elif self._initialized and any(vr > 1 for vr in vrs):
            # Every other Real is an output or a fixed parameter: refused after
            # initialisation (a logged error: pythonfmu 0.7 returns fmi2OK).
            for vr, value in zip(vrs, values, strict=True):
                if vr <= 1:
                    super().set_real([vr], [value])
                else:
                    self.log(f"HPAMDStructure: value reference {vr} is an output or a fixed "
                             "parameter and cannot be set after initialisation",
                             Fmi2Status.error)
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
        state.update(_y=list(self._y), _time=self._time, _start_time=self._start_time,
                     _z=(self._x.tolist() if self._initialized else list(self._z)))
        return state

    def _set_fmu_state(self, state):
        outputs = set(OUTPUTS)
        super()._set_fmu_state({k: v for k, v in state.items() if k not in outputs})
        self._y = list(state["_y"])
        self._z = list(state["_z"])
        if self._initialized:
            self._x = np.array(self._z, dtype=float)
