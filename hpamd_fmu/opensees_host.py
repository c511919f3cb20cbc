"""A user's openseespy model as the structure, the controller FMU in the loop (``hpamd cosim
--opensees MODEL.py``).

The model script defines ``build(ops)``: it builds the model with ``ops``
(the ``openseespy`` interface: nodes, masses, elements, damping; one
dimension per node is enough, DOF 1 is the one the AMD moves along) and
returns what the controller needs::

    {"sensors": {"roof_velocity": 3, "amd_velocity": 100},   # controller input -> node
     "actuators": [{"mass_node": 100, "floor_node": 3, "alpha": 4.0}],
     "roof_node": 3}

* ``sensors``: every input of the controller FMU, by name, to the node whose
  DOF-1 velocity (relative to the ground) it measures;
* ``actuators``: one per controller output ``actuator_force[_j]``, in order:
  the AMD's mass block node and the node of the floor it acts on, α, and
  ``coupling`` (``"paper"``, the default: the floor receives the full force
  ``u``, the mass ``-u/α``; ``"momentum"``: the floor receives ``u/α``).  Give
  ``"mass"`` (kg) instead of ``"mass_node"`` for the adapter to add the mass
  block as a node of its own (free but for the actuator);
* ``roof_node``: reported (roof displacement and absolute acceleration).

The adapter adds the ground motion (``UniformExcitation`` of the record,
interpolated linearly), the actuator's loads (a ``Plain`` pattern, held over
each communication step) and the analysis (Newmark's average acceleration,
Newton, ``substeps`` per communication step); load patterns 1 and 2 and
time series 1 and 2 are its own.  Each communication step it reads the
sensors, steps the controller FMU (Jacobi, as ``hpamd cosim``'s fmpy host:
the command acts from the next step) and applies its output.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from control_design.opensees_model import import_openseespy

from .hosts._common import CosimError
from .hosts.fmpy_master import Instance

__all__ = ["OpenSeesModel", "OpenSeesLoop", "load_opensees_model", "model_script"]

_MASS_NODE_BASE = 900_000  # tags of the mass blocks the adapter adds


@dataclass
class OpenSeesModel:
    """What a model script's ``build(ops)`` returned, checked (module docstring).

    Attributes
    ----------
    sensors : dict
        Controller input name -> OpenSees node tag.
    actuators : list of dict
        Per AMD: ``floor_node``, ``alpha``, ``mass_node`` or ``mass`` (kg) and
        optionally ``coupling``.
    roof_node : int or None
        The node whose displacement and absolute acceleration are reported.
    source : str
        The model script's path.
    """

    sensors: dict
    actuators: list
    roof_node: int | None
    source: str


def model_script(path):
    """The ``build(ops)`` function of the model script ``path``.

    Parameters
    ----------
    path : path
        The user's model script.

    Returns
    -------
    callable
        Its ``build(ops)``.

    Raises
    ------
    CosimError
        The script is missing, fails to load or defines no ``build``.
    """
    path = Path(path)
    if not path.is_file():
        raise CosimError(f"{path}: no such model script")
    spec = importlib.util.spec_from_file_location(f"_opensees_model_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except Exception as exc:  # noqa: BLE001 - a user's script: say where it failed
        raise CosimError(f"{path}: the script failed to load ({type(exc).__name__}: "
                         f"{exc})") from None
    build = getattr(module, "build", None)
    if not callable(build):
        raise CosimError(f"{path}: defines no build(ops) function")
    return build


def load_opensees_model(path, ops) -> OpenSeesModel:
    """Run the script ``path``'s ``build(ops)`` and check what it returns.

    Parameters
    ----------
    path : path
        The user's model script.
    ops : module
        The openseespy interface (wiped first).

    Returns
    -------
    OpenSeesModel
        The sensors, actuators and roof node the script gave.

    Raises
    ------
    CosimError
        Naming the script, if ``build`` fails or returns something malformed.
    """
    path = Path(path)
    build = model_script(path)
    ops.wipe()
    try:
        doc = build(ops)
    except Exception as exc:  # noqa: BLE001
        raise CosimError(f"{path}: build(ops) failed ({type(exc).__name__}: {exc})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("sensors"), dict) or not \
            isinstance(doc.get("actuators"), list) or not doc["actuators"]:
        raise CosimError(f"{path}: build(ops) must return a dict with 'sensors' (controller "
                         f"input -> node) and 'actuators' (a list of "
                         f"{{'mass_node' or 'mass', 'floor_node', 'alpha'}})")
    for j, act in enumerate(doc["actuators"]):
        if not isinstance(act, dict) or "floor_node" not in act or "alpha" not in act or \
                ("mass_node" not in act) == ("mass" not in act):
            raise CosimError(f"{path}: actuators[{j}] needs 'floor_node', 'alpha' and one "
                             f"of 'mass_node', 'mass'")
        if act.get("coupling", "paper") not in ("paper", "momentum"):
            raise CosimError(f"{path}: actuators[{j}] coupling must be 'paper' or "
                             f"'momentum', got {act['coupling']!r}")
    return OpenSeesModel(dict(doc["sensors"]), list(doc["actuators"]), doc.get("roof_node"),
                         str(path))


class OpenSeesLoop:
    """The controller FMU coupled to an openseespy model, step by step.

    Parameters
    ----------
    controller : path
        The controller FMU (native or pythonfmu, FMI 2.0 or 3.0).
    values : dict
        Its parameters (gains, Δt, delay, force limit: those ``hpamd cosim``
        sets).
    model : path
        The model script (module docstring).
    step : float
        Communication step (s).
    substeps : int
        Newmark steps per communication step.
    tolerance : float
        OpenSees's ``NormDispIncr`` convergence tolerance (m).
    """

    def __init__(self, controller, values: dict, model, step: float, substeps: int = 2,
                 tolerance: float = 1e-12) -> None:
        self.ops = ops = import_openseespy()
        self.step, self.substeps, self.tolerance = float(step), int(substeps), tolerance
        self.model = load_opensees_model(model, ops)
        self.controller = Instance(controller, "controller")
        self.values = dict(values)
        ctl_md = self.controller.md
        self.inputs = [v.name for v in ctl_md.modelVariables if v.causality == "input"]
        self.outputs = [v.name for v in ctl_md.modelVariables if v.causality == "output"]
        missing = [name for name in self.inputs if name not in self.model.sensors]
        if missing:
            raise CosimError(f"{self.model.source}: 'sensors' names no node for the "
                             f"controller's input(s) {', '.join(missing)}")
        if len(self.model.actuators) != len(self.outputs):
            raise CosimError(f"{self.model.source}: {len(self.model.actuators)} actuators "
                             f"for the controller's {len(self.outputs)} outputs")
        for j, act in enumerate(self.model.actuators):
            if "mass_node" not in act:
                tag = _MASS_NODE_BASE + j
                ops.node(tag, 0.0)
                ops.mass(tag, float(act["mass"]))
                act["mass_node"] = tag

    def run(self, record) -> dict:
        """Co-simulate ``record`` from rest.

        Parameters
        ----------
        record : GroundMotion
            The ground motion (m/s²).

        Returns
        -------
        dict
            ``time`` (s), ``actuator_force`` (N), ``sensors`` (m/s),
            ``roof_displacement`` (m), ``roof_absolute_acceleration`` (m/s²)
            and ``amd_stroke`` (m), at every communication point.
        """
        ops, h = self.ops, self.step
        n = int(round(record.duration / h))
        if n < 1:
            raise CosimError(f"the record ({record.duration:g} s) is shorter than one step")
        ops.timeSeries("Path", 1, "-dt", float(record.dt), "-values", *map(float, record.accel))
        ops.pattern("UniformExcitation", 1, 1, "-accel", 1)
        ops.timeSeries("Constant", 2)
        ops.pattern("Plain", 2, 2)
        ops.constraints("Plain")
        ops.numberer("RCM")
        ops.system("BandGeneral")
        ops.test("NormDispIncr", self.tolerance, 50)
        ops.algorithm("Newton")
        ops.integrator("Newmark", 0.5, 0.25)
        ops.analysis("Transient")
        ctl = self.controller
        ctl.initialize(0.0, self.values)
        s_in, s_out = ctl.vrs(self.inputs), ctl.vrs(self.outputs)
        slave = ctl.slave
        get = slave.getFloat64 if ctl.fmi_version == 3 else slave.getReal
        set_ = slave.setFloat64 if ctl.fmi_version == 3 else slave.setReal
        sensor_nodes = [self.model.sensors[name] for name in self.inputs]
        roof = self.model.roof_node
        time = np.arange(n + 1) * h
        ground = np.interp(time, record.time, record.accel)
        force = np.zeros((n + 1, len(self.outputs)))
        sensed = np.zeros((n + 1, len(self.inputs)))
        roof_x = np.zeros(n + 1)
        roof_a = np.zeros(n + 1)
        strokes = np.zeros((n + 1, len(self.outputs)))
        h_sub = h / self.substeps
        try:
            for j in range(n + 1):
                sensed[j] = [ops.nodeVel(t, 1) for t in sensor_nodes]
                if roof is not None:
                    roof_x[j] = ops.nodeDisp(roof, 1)
                    roof_a[j] = ops.nodeAccel(roof, 1) + ground[j]
                for i, act in enumerate(self.model.actuators):
                    strokes[j, i] = (ops.nodeDisp(act["mass_node"], 1)
                                     - ops.nodeDisp(act["floor_node"], 1))
                u = np.array(get(list(s_out)))  # the command from the last step (Jacobi)
                force[j] = u
                if j == n:
                    break
                set_(list(s_in), list(map(float, sensed[j])))
                ctl.slave.doStep(currentCommunicationPoint=j * h, communicationStepSize=h)
                self._apply(u)
                if ops.analyze(self.substeps, h_sub) != 0:
                    raise CosimError(f"OpenSees did not converge at t = {j * h:.4f} s")
        finally:
            ctl.free()
        return {"time": time, "actuator_force": force, "sensors": sensed,
                "roof_displacement": roof_x, "roof_absolute_acceleration": roof_a,
                "amd_stroke": strokes}

    def _apply(self, u: np.ndarray) -> None:
        ops = self.ops
        ops.remove("loadPattern", 2)
        ops.pattern("Plain", 2, 2)
        loads: dict[int, float] = {}
        for value, act in zip(u, self.model.actuators, strict=True):
            alpha = float(act["alpha"])
            on_floor = value if act.get("coupling", "paper") == "paper" else value / alpha
            loads[act["mass_node"]] = loads.get(act["mass_node"], 0.0) - value / alpha
            loads[act["floor_node"]] = loads.get(act["floor_node"], 0.0) + on_floor
        for tag, value in loads.items():
            if value:
                ops.load(tag, float(value))
