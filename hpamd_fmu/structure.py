"""A building with its HP-AMDs as a pythonfmu slave (exact hold per step).

This file is the structure FMU's script (the pythonfmu kind; the native kind
is the C code of ``hpamd_fmu/c``, with the same operations).  ``hpamd fmu
build --kind python`` ships it under a module name unique to its content
(see :mod:`hpamd_fmu.build`) together with the resource file
``hpamd_parameters.txt``: the frame's matrices, the build's plant and its
exact hold over the build's step, computed by :mod:`control_design` (so the
FMU needs only numpy at run time), and the dimensions, variable names and
output map of :func:`hpamd_fmu.interface.fmu_interface`: the script is the
same for every building (n floors, k AMDs).

The inputs, ``actuator_force[_j]`` (N) and ``ground_acceleration`` (m/s²), are
held constant over each communication step [t, t + h), and the state
advances by the exact zero-order-hold discretisation of eq. (2) for that h:
the build's for the build's step and plant, else computed here and kept in
a cache of :data:`CACHE_SIZE` step sizes.  Outputs at a communication point
use the inputs of the step that ended there (the left limit for the
acceleration).

With ``end_stops`` on (one AMD), the actuator's end stops hold the piston within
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

__all__ = ["HPAMDStructure", "OUTPUTS", "NUMPY_MISSING", "PARAMETER_FILE",
           "CACHE_SIZE", "plant_matrices", "output_matrices", "expm", "read_parameter_file"]

#: Name of the resource file written by the build (hpamd_fmu.resource).
PARAMETER_FILE = "hpamd_parameters.txt"

#: Step sizes whose hold is kept (the oldest is dropped first).
CACHE_SIZE = 8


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
            if name in ("input_names", "output_names", "parameter_names", "variables",
                        "build_coupling"):
                out[name] = values
            elif name in ("model", "guid", "coupling", "checksum") or name.startswith("coupling_"):
                out[name] = values[0]
            else:
                out[name] = [float.fromhex(v) for v in values]
    return out

#: The error text when the host's Python has no numpy (documented in docs/FMU.md).
NUMPY_MISSING = ("HPAMDStructure needs numpy in the Python interpreter that runs "
                 "this FMU (pythonfmu FMUs run inside the host's Python): install it "
                 "there with 'python -m pip install numpy'")

#: The paper's primary outputs, in value-reference order (after the two
#: inputs); a build's are its resource file's ``output_names``.
OUTPUTS = ("roof_velocity", "amd_velocity", "roof_displacement",
           "roof_absolute_acceleration", "amd_displacement", "amd_stroke",
           "drift_5", "drift_4", "drift_3", "drift_2", "drift_1")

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


def plant_matrices(data, alpha, mass, coupling):
    """(Ac, Bc, Ec) of eq. (2) from the frame matrices in ``data``.

    ``data``: ``Ms``, ``Cs``, ``Ks`` (n x n, roof first) and per AMD
    ``amd_floor`` (1 = roof), ``amd_damping``, ``amd_stiffness``; ``alpha``,
    ``mass``, ``coupling``: one value per AMD (or a scalar for one AMD).  The
    operations of :class:`control_design.model.HPAMDModel`: the build and the
    tests check that the results are the same.
    """
    Ms, Cs, Ks = (np.array(data[key], dtype=float) for key in ("Ms", "Cs", "Ks"))
    ns = int(round(math.sqrt(Ms.size)))
    Ms, Cs, Ks = (x.reshape(ns, ns) for x in (Ms, Cs, Ks))
    floors = [int(f) for f in np.ravel(data["amd_floor"])]
    k = len(floors)
    alpha, mass = np.broadcast_to(alpha, (k,)), np.broadcast_to(mass, (k,))
    coupling = [coupling] * k if isinstance(coupling, str) else list(coupling)
    cd_, kd = np.ravel(data["amd_damping"]), np.ravel(data["amd_stiffness"])
    n = ns + k
    M = np.zeros((n, n))
    M[k:, k:] = Ms
    C = np.zeros((n, n))
    C[k:, k:] = Cs
    K = np.zeros((n, n))
    K[k:, k:] = Ks
    B = np.zeros((n, k))
    for j, f in enumerate(floors):
        i = k + f - 1       # the AMD's floor, roof first
        M[j, j] = mass[j]
        # The device between the mass block and its floor (section 4.1's block form).
        for mat, device in ((C, float(cd_[j])), (K, float(kd[j]))):
            mat[j, j] += device
            mat[j, i] -= device
            mat[i, j] -= device
            mat[i, i] += device
        B[j, j] = -1.0 / alpha[j]
        B[i, j] = 1.0 if coupling[j] == "paper" else 1.0 / alpha[j]
    E = -M @ np.ones((n, 1))
    Ac = np.block([[np.zeros((n, n)), np.eye(n)],
                   [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    Bc = np.vstack([np.zeros((n, k)), np.linalg.solve(M, B)])
    Ec = np.vstack([np.zeros((n, 1)), np.linalg.solve(M, E)])
    return Ac, Bc, Ec


def output_matrices(Ac, Bc, Ec, output_states, output_accelerations):
    """(Cy, Dy) with ``y = Cy z + Dy [u; ẍ_g]`` for the output map of a resource file."""
    Cy = np.array(output_states, dtype=float).reshape(len(output_accelerations), Ac.shape[0])
    Dy = np.zeros((Cy.shape[0], Bc.shape[1] + 1))
    for r, v in enumerate(output_accelerations):
        if v >= 0:
            Cy[r] = Ac[v]
            Dy[r, :-1] = Bc[v]
            Dy[r, -1] = Ec[v, 0] + 1.0
    return Cy, Dy


def _suffix(j: int, k: int) -> str:
    return "" if k == 1 else f"_{j + 1}"


class HPAMDStructure(Fmi2Slave):
    """A building with its HP-AMDs (section 4.1 for any n, k), exact hold per step.

    Inputs ``actuator_force[_j]`` (N), ``ground_acceleration`` (m/s²); the
    outputs of the resource file; parameters ``alpha[_j]``, ``mass[_j]``
    (kg), ``coupling[_j]`` (``"paper"`` or ``"momentum"``), ``end_stops``,
    ``stroke_limit[_j]``.
    """

    author = "HP-AMD toolbox developers"
    description = ("HP-AMD building (Wang, Lee and Chen): inputs held over each "
                   "communication step, exact zero-order-hold discretisation")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._data = data = read_parameter_file(os.path.join(self.resources, PARAMETER_FILE))
        k = self._k = int(data["amds"][0])
        self._n_states = 2 * (int(data["floors"][0]) + k)
        self._inputs = list(data["input_names"])
        self._outputs = list(data["output_names"])
        self._names = {q: [f"{q}{_suffix(j, k)}" for j in range(k)]
                       for q in ("alpha", "mass", "coupling", "stroke_limit")}
        for names in self._names.values():
            for name in names:
                value = data[name]
                setattr(self, name, value if isinstance(value, str) else value[0])
        self.end_stops = bool(data["end_stops"][0])
        for name in self._inputs:
            setattr(self, name, 0.0)
        self._y = [0.0] * len(self._outputs)
        self._z = [0.0] * self._n_states
        self._start_time = 0.0
        self._time = 0.0
        self._cache = {}
        self._matrices = None
        self._initialized = False
        self._refusal = ""

        inp = dict(causality=Fmi2Causality.input, variability=Fmi2Variability.continuous)
        for name in self._inputs:
            self.register_variable(Real(name, **inp))
        self._output_index = {}
        output = dict(causality=Fmi2Causality.output, variability=Fmi2Variability.continuous)
        fixed = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        primary = len(self._outputs) - int(data["secondary_outputs"][0])
        for i, name in enumerate(self._outputs[:primary]):
            self._register_output(i, name, output)
        for name in self._names["alpha"] + self._names["mass"]:
            self.register_variable(Real(name, **fixed))
        for name in self._names["coupling"]:
            self.register_variable(String(name, **fixed))
        self.register_variable(Boolean("end_stops", **fixed))
        for name in self._names["stroke_limit"]:
            self.register_variable(Real(name, **fixed))
        for i, name in enumerate(self._outputs[primary:], primary):
            self._register_output(i, name, output)
        self._input_vrs = list(range(len(self._inputs)))

    def _register_output(self, i, name, output):
        var = Real(name, getter=lambda i=i: self._y[i], **output)
        self.register_variable(var)
        self._output_index[var.value_reference] = i

    def _amd_values(self, quantity):
        return [getattr(self, name) for name in self._names[quantity]]

    # --- FMI life cycle ------------------------------------------------------
    def setup_experiment(self, start_time, *args):
        self._start_time = float(start_time)

    def parameter_problems(self) -> list[str]:
        """Every problem with the parameters (empty: none)."""
        problems = []
        for quantity in ("alpha", "mass"):
            for name in self._names[quantity]:
                value = getattr(self, name)
                if not (math.isfinite(value) and value > 0):
                    problems.append(f"{name} must be positive and finite, got {value!r}")
        for name in self._names["coupling"]:
            if getattr(self, name) not in COUPLINGS:
                problems.append(f"{name} must be 'paper' or 'momentum', got "
                                f"{getattr(self, name)!r}")
        if self.end_stops and self._k != 1:
            problems.append("end_stops are modelled for one AMD, the building has "
                            f"{self._k}")
        elif self.end_stops:
            limit = self._amd_values("stroke_limit")[0]
            if not (math.isfinite(limit) and limit > 0):
                problems.append(f"stroke_limit must be positive and finite, got {limit!r}")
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
        n, k = self._n_states, self._k
        build_plant = all(getattr(self, name) == (data[name] if q == "coupling"
                                                  else data[name][0])
                          for q in ("alpha", "mass", "coupling") for name in self._names[q])
        if build_plant:
            Ac = np.array(data["Ac"]).reshape(n, n)
            Bc = np.array(data["Bc"]).reshape(n, k)
            Ec = np.array(data["Ec"]).reshape(n, 1)
        else:
            Ac, Bc, Ec = plant_matrices(data, self._amd_values("alpha"),
                                        self._amd_values("mass"), self._amd_values("coupling"))
        self._matrices = (Ac, Bc, Ec[:, 0].copy())
        self._build_hold = None
        if build_plant:
            self._build_hold = (data["step"][0], np.array(data["Ad"]).reshape(n, n),
                                np.array(data["BEd"]).reshape(n, k + 1))
        ny = len(self._outputs)
        self._output_states = np.array(data["output_states"]).reshape(ny, n)
        self._accelerations = [(r, int(v)) for r, v in enumerate(data["output_accelerations"])
                               if v >= 0]
        floor = int(data["amd_floor"][0])
        self._stroke = (0, k + floor - 1)   # x_a and its floor's x (one AMD)
        self._cache = {}
        self._x = np.array(self._z, dtype=float)
        self._time = self._start_time
        self._initialized = True

    def _discrete(self, h):
        # Exact zero-order hold of the inputs: the exponential of the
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
        n, k = Ac.shape[0], Bc.shape[1]
        aug = np.zeros((n + k + 1, n + k + 1))
        aug[:n, :n], aug[:n, n:n + k], aug[:n, n + k] = Ac, Bc, Ec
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
        inputs = [getattr(self, name) for name in self._inputs]
        if not all(math.isfinite(x) for x in inputs):
            listed = ", ".join(f"{name} = {x!r}" for name, x in zip(self._inputs, inputs,
                                                                     strict=True))
            return self._refuse(f"non-finite input at t = {t!r} s ({listed}); step refused")
        hold = self._discrete(h)
        if hold is None:
            return self._refuse(f"the hold over h = {h!r} s is not finite; step refused")
        A, BE = hold
        Ac, Bc, Ec = self._matrices
        k = self._k
        forces, w = inputs[:k], inputs[k]
        with np.errstate(all="ignore"):
            # The order of control_design.multirate: ((A z + B u) + E w).
            zn = A @ self._x
            for j in range(k):
                zn = zn + BE[:, j] * forces[j]
            zn = zn + BE[:, k] * w
            stop = 0.0
            if self.end_stops:
                xa, xf = self._stroke
                va, vf = xa + Ac.shape[0] // 2, xf + Ac.shape[0] // 2
                s = zn[xa] - zn[xf]
                lim = self.alpha * self._amd_values("stroke_limit")[0]
                if abs(s) > lim:
                    f = (math.copysign(lim, s) - s) / (BE[xa, 0] - BE[xf, 0])
                    zn = zn + BE[:, 0] * f
                    J = -(zn[va] - zn[vf]) / (Bc[va, 0] - Bc[vf, 0])
                    zn = zn + Bc[:, 0] * J
                    stop = f + J / h
            y = self._output_values(zn, forces, w, stop)
        if not (np.all(np.isfinite(zn)) and np.all(np.isfinite(y))):
            return self._refuse(f"the state is not finite after the step from t = {t!r} s "
                                "(inputs too large); step refused")
        self._x = zn
        self._y = y.tolist()
        self._time = t + h
        return True

    def _output_values(self, zn, forces, w, stop):
        # The output map; an absolute acceleration in the order of
        # control_design.multirate: ż row, then the held inputs (the stop
        # force with the first actuator's), then the ground.
        Ac, Bc, Ec = self._matrices
        y = self._output_states @ zn
        for r, v in self._accelerations:
            acc = float(zn @ Ac[v])
            for j, u in enumerate(forces):
                acc = acc + Bc[v, j] * (u + stop if j == 0 else u)
            y[r] = acc + (Ec[v] + 1.0) * w
        return y

    def set_real(self, vrs, values):
        # Fast path for the inputs (set every step by the host).
        if vrs == self._input_vrs:
            for name, value in zip(self._inputs, values, strict=True):
                setattr(self, name, value)
        elif self._initialized and any(vr >= len(self._inputs) for vr in vrs):
            # Every other Real is an output or a fixed parameter: refused after
            # initialisation (a logged error: pythonfmu 0.7 returns fmi2OK).
            for vr, value in zip(vrs, values, strict=True):
                if vr < len(self._inputs):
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
        outputs = set(self._outputs)
        super()._set_fmu_state({k: v for k, v in state.items() if k not in outputs})
        self._y = list(state["_y"])
        self._z = list(state["_z"])
        if self._initialized:
            self._x = np.array(self._z, dtype=float)
