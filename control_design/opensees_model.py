"""The toolbox's hysteretic shear building as an OpenSees model (the optional ``opensees`` extra).

The independent engine of the hysteretic responses: zeroLength storeys
with ``Steel01`` (the bilinear law, no isotropic hardening), lumped floor
masses, Rayleigh damping on the initial stiffness (``-doRayleigh 1``, the
floors' masses and the storeys only: an AMD's mass block is undamped, as in
the toolbox), Newmark's average acceleration at a substep ``h``, Newton
iterations; the ground by ``UniformExcitation`` of the record interpolated
linearly.  An AMD is a node of its own, free but for the actuator, whose
force enters as nodal loads ``B u`` held over each controller sample.
"""

from __future__ import annotations

import numpy as np

from .exceptions import extra_hint
from .hysteresis import Hysteresis, storey_springs
from .response import prepare_record

__all__ = ["opensees_unavailable", "import_openseespy", "rayleigh_of", "OpenSeesShearBuilding"]


def opensees_unavailable() -> str | None:
    """Why ``from opensees import openseespy`` fails here (None: it works)."""
    try:
        import_openseespy()
    except ImportError as exc:
        return str(exc)
    return None


def import_openseespy():
    """The ``openseespy`` interface of the ``opensees`` package, or an ImportError that says
    how to get it."""
    try:
        from opensees import openseespy
    except ImportError as exc:
        raise ImportError(f"OpenSees is not available ({exc}): {extra_hint('opensees')}; "
                          f"its openseespy needs the BLAS and LAPACK libraries (Debian: "
                          f"libblas3, liblapack3)") from None
    except OSError as exc:  # a shared library missing
        raise ImportError(f"OpenSees is installed but does not load ({exc}); it needs the "
                          f"BLAS and LAPACK libraries (Debian: libblas3, liblapack3)") from None
    return openseespy


def rayleigh_of(model) -> tuple[float, float]:
    """``(a0, a1)`` with ``C_s = a0 M_s + a1 K_s`` (ValueError if the damping is not Rayleigh).

    Parameters
    ----------
    model : HPAMDModel
        The building.

    Returns
    -------
    a0, a1 : float
    """
    M, C, K = model.Ms, model.Cs, model.Ks
    basis = np.column_stack([M.ravel(), K.ravel()])
    (a0, a1), *_ = np.linalg.lstsq(basis, C.ravel(), rcond=None)
    if np.max(np.abs(a0 * M + a1 * K - C)) > 1e-9 * np.max(np.abs(C)):
        raise ValueError("OpenSees takes Rayleigh damping on the initial stiffness: give the "
                         "structure file a [rayleigh] table")
    return float(a0), float(a1)


class OpenSeesShearBuilding:
    """A hysteretic shear building (and its AMDs) in OpenSees, stepped sample by sample.

    Parameters
    ----------
    model : HPAMDModel
        A shear building with lumped masses and Rayleigh damping.
    hysteresis : Hysteresis
        Must be ``"bilinear"`` (``Steel01``).
    substep : float
        Newmark's step ``h`` (s).
    tolerance : float
        Newton's ``NormDispIncr`` tolerance (m).
    """

    def __init__(self, model, hysteresis: Hysteresis, substep: float,
                 tolerance: float = 1e-12) -> None:
        if hysteresis.model != "bilinear":
            raise ValueError("the OpenSees model takes the bilinear law (Steel01)")
        if np.count_nonzero(model.Ms - np.diag(np.diag(model.Ms))):
            raise ValueError("the OpenSees model needs lumped (diagonal) floor masses")
        self.ops = ops = import_openseespy()
        self.model, self.h = model, float(substep)
        springs, _ = storey_springs(model)
        dy, ratio = hysteresis.per_storey()
        a0, a1 = rayleigh_of(model)
        n, k = model.n_floors, model.n_amds
        self.n, self.k = n, k
        ops.wipe()
        ops.model("basic", "-ndm", 1, "-ndf", 1)
        ops.node(0, 0.0)
        ops.fix(0, 1)
        masses = np.diag(model.Ms)[::-1]  # storey 1's floor first
        for i in range(1, n + 1):
            ops.node(i, 0.0)
            ops.mass(i, float(masses[i - 1]))
            ops.uniaxialMaterial("Steel01", i, float(springs[i - 1] * dy[i - 1]),
                                 float(springs[i - 1]), float(ratio[i - 1]))
            ops.element("zeroLength", i, i - 1, i, "-mat", i, "-dir", 1, "-doRayleigh", 1)
        ops.region(1, "-nodeOnly", *range(1, n + 1), "-rayleigh", a0, 0.0, 0.0, 0.0)
        ops.region(2, "-eleOnly", *range(1, n + 1), "-rayleigh", 0.0, 0.0, a1, 0.0)
        # Each AMD: a node of its own with its mass block, free but for the actuator.
        self.amd_nodes = []
        for j, spec in enumerate(model.amds):
            if spec.stiffness or spec.damping:
                raise ValueError("the OpenSees model takes AMDs without a centring device")
            tag = 100 + j
            ops.node(tag, 0.0)
            ops.mass(tag, float(spec.mass))
            self.amd_nodes.append(tag)
        self.floor_node = [n - spec.floor + 1 for spec in model.amds]
        self._B = model.B  # (n_dof, k): the actuator's loads on the AMDs and floors
        self.springs = springs

    def _analysis(self, record_dt: float, accel: np.ndarray, tolerance: float) -> None:
        ops = self.ops
        ops.timeSeries("Path", 1, "-dt", float(record_dt), "-values", *map(float, accel))
        ops.pattern("UniformExcitation", 1, 1, "-accel", 1)
        ops.timeSeries("Constant", 2)  # the actuator's loads, held over a sample
        ops.pattern("Plain", 2, 2)
        ops.constraints("Plain")
        ops.numberer("Plain")
        ops.system("BandGeneral")
        ops.test("NormDispIncr", tolerance, 50)
        ops.algorithm("Newton")
        ops.integrator("Newmark", 0.5, 0.25)
        ops.analysis("Transient")

    def state(self) -> np.ndarray:
        """The toolbox's state ``z = [x; ẋ]`` (AMDs first, floors roof first)."""
        ops = self.ops
        nodes = self.amd_nodes + list(range(self.n, 0, -1))
        x = [ops.nodeDisp(t, 1) for t in nodes]
        v = [ops.nodeVel(t, 1) for t in nodes]
        return np.array(x + v)

    def storey_forces(self) -> np.ndarray:
        """Storey forces (N), storey 1 first."""
        ops = self.ops
        return np.array([ops.eleResponse(i, "force")[1] for i in range(1, self.n + 1)])

    def run(self, record, dt: float, controller=None, tolerance: float = 1e-12) -> dict:
        """The response to ``record`` sampled every ``dt``; ``controller(k, z) -> u`` (N, k
        values) is held over each sample as nodal loads ``B u``.

        Parameters
        ----------
        record : GroundMotion
            Resampled to ``dt`` if needed.
        dt : float
            Sampling period (s).
        controller : callable, optional
            ``controller(k, z) -> u``; None: uncontrolled.
        tolerance : float
            Newton's ``NormDispIncr`` tolerance (m).

        Returns
        -------
        dict
            ``states`` (T, 2 n_dof) at the samples, ``storey_forces`` (T, n),
            ``residual_drift`` (n): ``d - f/k`` at the end.
        """
        ops = self.ops
        rec = prepare_record(record, dt)
        m = int(round(dt / self.h))
        if abs(m * self.h - dt) > 1e-9 * dt:
            raise ValueError(f"substep {self.h:g} s must divide dt = {dt:g} s")
        self._analysis(rec.dt, rec.accel, tolerance)
        T = rec.accel.size
        states = np.zeros((T, 2 * self.model.n_dof))
        forces = np.zeros((T, self.n))
        nodes = self.amd_nodes + list(range(self.n, 0, -1))
        for step in range(T):
            states[step] = self.state()
            forces[step] = self.storey_forces()
            if step == T - 1:
                break
            if controller is not None:
                u = np.atleast_1d(controller(step, states[step]))
                loads = self._B @ u
                ops.remove("loadPattern", 2)
                ops.pattern("Plain", 2, 2)
                for tag, value in zip(nodes, loads, strict=True):
                    if value:
                        ops.load(tag, float(value))
            if ops.analyze(m, self.h) != 0:
                raise RuntimeError(f"OpenSees did not converge at t = {step * dt:.3f} s")
        drifts = states[:, :self.model.n_dof] @ storey_springs(self.model)[1].T
        return {"states": states, "storey_forces": forces,
                "residual_drift": drifts[-1] - forces[-1] / self.springs}
