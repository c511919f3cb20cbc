"""The FMU interface of a model: the variables of both FMUs and the structure's output map.

:func:`fmu_interface` turns a :class:`control_design.HPAMDModel` (any number
of floors and AMDs) and the controller's sensors into what the build writes:
the variables (names, value references, units, descriptions) of the
structure and controller FMUs, and the matrices of the structure's outputs,
which go into the resource file (:mod:`hpamd_fmu.resource`).  The C core and
the pythonfmu scripts read the dimensions and matrices from that file; they
hold no model of their own.

Names follow :mod:`control_design.signals`.  Value references:

* structure: ``actuator_force[_j]`` (k), ``ground_acceleration``; the outputs
  the paper's FMU has always had, generalised (each AMD's floor velocity and
  its own velocity, ``roof_displacement``, ``roof_absolute_acceleration``,
  each AMD's displacement and stroke, ``drift_n`` .. ``drift_1``); the
  parameters ``alpha[_j]``, ``mass[_j]``, ``coupling[_j]``, ``end_stops``,
  ``stroke_limit[_j]``; then every other state the controller senses (any
  state, drift or stroke may be sensed).  The paper's pair, with its two
  sensors, keeps the value references of earlier versions;
* controller: the sensors, ``actuator_force[_j]``, one gain per (force,
  sensor) (``gain_<sensor>`` for one force, ``gain_<j>_<sensor>`` for
  several), ``force_limit[_j]``, the command gains of delays 1..4 as k x k
  (``command_gain_<d>`` for one force, ``command_gain_<d>_<j>_<l>``: on the
  command of force l, d samples before, in force j), ``dt``, ``delay``,
  ``step``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from control_design import signals
from control_design.building import AMDSpec

from . import variable_table
from .structure_outputs import OutputMap, amd_sensors, floor_number, output_map

__all__ = ["Variable", "StructureInterface", "ControllerInterface", "FMUInterface",
           "fmu_interface", "structure_interface", "building_interface", "controller_interface",
           "OutputMap", "output_map",
           "model_amds", "default_sensors", "MAX_COMMAND_DELAYS", "MAX_DOF", "MAX_AMDS",
           "MAX_SENSORS"]

@dataclass(frozen=True)
class Variable:
    """One scalar variable of an FMU (FMI 2.0 terms).

    Attributes
    ----------
    name : str
        The variable's name (:mod:`control_design.signals`).
    value_reference : int
        Its value reference, from the variable table.
    type : str
        ``"Real"``, ``"Boolean"`` or ``"String"``.
    causality : str
        ``"input"``, ``"output"`` or ``"parameter"``.
    variability : str
        ``"continuous"``, ``"discrete"``, ``"fixed"`` or ``"tunable"``.
    description : str
        One line for the tool's variable browser.
    unit : str or None
        SI unit (None: a Boolean or String).
    """

    name: str
    value_reference: int
    type: str
    causality: str
    variability: str
    description: str
    unit: str | None = None


#: Delays (in samples) the command gains cover.
MAX_COMMAND_DELAYS = 4
#: Limits of the C core's fixed-size data (hpamd_core.h): AMDs plus floors,
#: AMDs, and controller inputs.  A model beyond them is refused by the build.
MAX_DOF = 60
MAX_AMDS = 8
MAX_SENSORS = 2 * MAX_DOF


def model_amds(model) -> tuple[AMDSpec, ...]:
    """The model's AMDs (its ``amds``, or the single AMD of a one-AMD model).

    Parameters
    ----------
    model : HPAMDModel
        Any number of floors and AMDs.

    Returns
    -------
    tuple of AMDSpec
    """
    amds = getattr(model, "amds", None)
    if amds:
        return tuple(amds)
    return (AMDSpec(floor=1, alpha=model.alpha, mass=model.mass,
                    stiffness=model.amd_stiffness, damping=model.amd_damping,
                    coupling=model.coupling),)


def _counts(model) -> tuple[int, int]:
    k = len(model_amds(model))
    n = int(np.shape(model.Ac)[0]) // 2 - k
    return n, k


def default_sensors(model) -> list[str]:
    """For each AMD its floor's velocity and its own velocity (the paper: roof, AMD).

    Parameters
    ----------
    model : HPAMDModel
        Any number of floors and AMDs.

    Returns
    -------
    list of str
        The sensors' names (:func:`hpamd_fmu.structure_outputs.amd_sensors`).
    """
    n, _ = _counts(model)
    return amd_sensors(n, model_amds(model))


def _unit(name: str) -> str:
    if name.endswith("_velocity"):
        return "m/s"
    if name.endswith("_acceleration"):
        return "m/s2"
    if name.startswith("actuator_force"):
        return "N"
    return "m"


def _describe(name: str, n: int, amds) -> str:
    """A short description of a signal of :mod:`control_design.signals`."""
    k = len(amds)
    for j, amd in enumerate(amds, 1):
        sfx = signals.amd_suffix(j, k)
        floor = floor_number(amd, n)
        where = "the roof" if floor == n else f"floor {floor}"
        of = "" if k == 1 else f" of AMD {j}"
        if name == f"amd_velocity{sfx}":
            return f"v_a, mass-block velocity{of} relative to the ground"
        if name == f"amd_displacement{sfx}":
            return f"x_a, mass-block displacement{of} relative to the ground"
        if name == f"amd_stroke{sfx}":
            return f"x_a - x_{floor}, mass-block stroke{of} relative to {where}"
    if name == "roof_absolute_acceleration":
        return f"x_{n}'' + x_g'', with the inputs of the last step"
    if name.startswith("drift_"):
        i = int(name[len("drift_"):])
        return f"x_{i} - x_{i - 1} (x_0 = 0), storey {i} drift"
    for quantity, sym in (("velocity", "v"), ("displacement", "x")):
        for floor in range(1, n + 1):
            if name == signals.floor_signal(quantity, floor, n):
                label = "roof" if floor == n else f"floor {floor}"
                return f"{sym}_{floor}, {label} {quantity} relative to the ground"
    raise ValueError(f"unknown signal {name!r}")


@dataclass(frozen=True)
class StructureInterface:
    """The structure FMU of a model: variables and the output map.

    Attributes
    ----------
    n_floors : int
    amds : tuple of AMDSpec
    variables : tuple of Variable
        In value-reference order.
    outputs : tuple of str
    output_states : ndarray, shape (len(outputs), 2 n_dof)
        ``y = output_states @ z`` for every output but the accelerations
        (zero rows).
    output_accelerations : tuple of int
        Per output, -1, or the index of the velocity state whose absolute
        acceleration it is (``ż`` of that row plus the ground's).
    storey_outputs : tuple of str
        A hysteretic building's storey forces, ductilities and energies (after
        ``outputs``; not linear in the states, so outside the output map);
        empty for a linear one.
    """

    n_floors: int
    amds: tuple
    variables: tuple
    outputs: tuple
    output_states: np.ndarray
    output_accelerations: tuple
    storey_outputs: tuple = ()

    @property
    def n_amds(self) -> int:
        return len(self.amds)

    @property
    def inputs(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.variables if v.causality == "input")

    @property
    def parameters(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.variables if v.causality == "parameter")

    def amd_parameter(self, quantity: str, j: int) -> str:
        """The name of a parameter of AMD ``j``.

        Parameters
        ----------
        quantity : str
            ``"alpha"``, ``"mass"``, ``"coupling"`` or ``"stroke_limit"``.
        j : int
            The AMD, 1-based.

        Returns
        -------
        str
            ``quantity`` for one AMD, ``quantity_j`` for several.
        """
        return signals.amd_signal(quantity, j, self.n_amds)


@dataclass(frozen=True)
class ControllerInterface:
    """The controller FMU for sensors and forces (:func:`controller_interface`).

    Attributes
    ----------
    sensors : tuple of str
        The controller's inputs, in order.
    forces : tuple of str
        Its outputs, ``actuator_force[_j]``.
    gains : tuple of tuple of str
        ``gains[j][i]``: the name of the gain of force j on sensor i.
    force_limits : tuple of str
        Per force, the name of its saturation limit.
    command_gains : tuple of tuple of tuple of str
        ``command_gains[d][j][l]``: the name of the gain of the command of
        force l, d + 1 samples before, in force j.
    variables : tuple of Variable
        In value-reference order.
    """

    sensors: tuple
    forces: tuple
    gains: tuple
    force_limits: tuple
    command_gains: tuple
    variables: tuple

    @property
    def parameters(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.variables if v.causality == "parameter")


@dataclass(frozen=True)
class FMUInterface:
    """Both FMUs of a model and a sensor set (:func:`fmu_interface`).

    Attributes
    ----------
    structure : StructureInterface
        The structure FMU's variables and output map.
    controller : ControllerInterface
        The controller FMU's variables.
    """

    structure: StructureInterface
    controller: ControllerInterface


def structure_interface(model, sensors=(), hysteretic: bool = False) -> StructureInterface:
    """The structure FMU's variables and output map for ``model`` and the sensed signals.

    Parameters
    ----------
    model : HPAMDModel
        Any number of floors and AMDs (uses ``Ac`` and the AMDs only).
    sensors : sequence of str
        The controller's sensors (:func:`output_map`).
    hysteretic : bool
        Yielding storeys: also each storey's force, ductility and dissipated energy.

    Returns
    -------
    StructureInterface
    """
    n, _ = _counts(model)
    return building_interface(n, model_amds(model), sensors, hysteretic)


def _check_size(n: int, amds: tuple) -> None:
    k = len(amds)
    if n + k > MAX_DOF or k > MAX_AMDS:
        raise ValueError(f"the structure FMU holds at most {MAX_DOF} degrees of freedom "
                         f"(floors plus AMDs) and {MAX_AMDS} AMDs; the model has {n} floors "
                         f"and {k} AMDs")


def _structure_entries(n: int, amds: tuple, omap: OutputMap, hysteretic: bool = False
                       ) -> dict[str, list]:
    """The structure FMU's variables by group: (name, description, unit)."""
    k = len(amds)
    forces = [signals.amd_signal("actuator_force", j, k) for j in range(1, k + 1)]
    sfx = [signals.amd_suffix(j, k) for j in range(1, k + 1)]
    of = ["" if k == 1 else f" of AMD {j}" for j in range(1, k + 1)]
    stroke_of = "x_a - x_5" if (n, k, amds[0].floor) == (5, 1, 1) else "the stroke"
    return {
        "FORCE": [(name, f"actuator force u{'' if k == 1 else f' of AMD {j + 1}'}, held over "
                   "each communication step", "N") for j, name in enumerate(forces)],
        "GROUND": [(signals.GROUND_ACCELERATION,
                    "ground acceleration x_g'', held over each step", "m/s2")],
        "OUTPUT": [(name, _describe(name, n, amds), _unit(name)) for name in omap.outputs],
        "ALPHA": [(f"alpha{s}", f"stroke amplification of the pulley block{o}", "1")
                  for s, o in zip(sfx, of, strict=True)],
        "MASS": [(f"mass{s}", f"mass block m_a{o}", "kg") for s, o in zip(sfx, of, strict=True)],
        "COUPLING": [(f"coupling{s}", f"'paper': B = [-1/alpha; L] as printed; 'momentum': B = "
                      f"[-1/alpha; L/alpha]{o}", None) for s, o in zip(sfx, of, strict=True)],
        "END_STOPS": [("end_stops", f"the actuator's end stops hold |{stroke_of}|/alpha <= "
                       "stroke_limit", None)],
        "STROKE_LIMIT": [(f"stroke_limit{s}", f"end stops of the piston{o} (MTS 244.11: 7.5 cm "
                          "dynamic)", "m") for s, o in zip(sfx, of, strict=True)],
        "SENSED": [(name, _describe(name, n, amds), _unit(name)) for name in omap.sensed],
        **_storey_entries(n if hysteretic else 0),
    }


def _storey_entries(n: int) -> dict[str, list]:
    """The yielding storeys' outputs by group (none for ``n = 0``: a linear building)."""
    storeys = range(n, 0, -1)
    return {
        "STOREY_FORCE": [(f"storey_force_{i}", f"shear force of storey {i}, the hysteretic "
                          "law's (a k d + (1 - a) k d_y z)", "N") for i in storeys],
        "DUCTILITY": [(f"ductility_{i}", f"peak |drift_{i}| over its yield drift, over the "
                       "communication points so far", "1") for i in storeys],
        "HYSTERETIC_ENERGY": [(f"hysteretic_energy_{i}", f"energy storey {i} has dissipated "
                               "so far (the toolbox's dissipated_energy)", "J")
                              for i in storeys],
    }


def building_interface(n: int, amds, sensors=(), hysteretic: bool = False
                       ) -> StructureInterface:
    """The structure FMU's interface for ``n`` floors, the AMDs ``amds`` and ``sensors``.

    The size is checked against the C core's limits, the outputs computed by
    :func:`output_map`, the variables numbered by the variable table.

    Parameters
    ----------
    n : int
        Floors.
    amds : sequence of AMDSpec
        The AMDs.
    sensors : sequence of str
        The controller's sensors (:func:`output_map`).
    hysteretic : bool
        Yielding storeys: also each storey's force, ductility and dissipated
        energy (:attr:`StructureInterface.storey_outputs`).

    Returns
    -------
    StructureInterface
    """
    amds = tuple(amds)
    _check_size(n, amds)
    omap = output_map(n, amds, sensors)
    entries = _structure_entries(n, amds, omap, hysteretic)
    v = variable_table.numbered("HPAMDStructure", {"amds": len(amds),
                                                   "outputs": len(omap.outputs),
                                                   "sensed": len(omap.sensed),
                                                   "storeys": n if hysteretic else 0},
                                entries)
    storey_outputs = tuple(name for key in ("STOREY_FORCE", "DUCTILITY", "HYSTERETIC_ENERGY")
                           for name, _, _ in entries[key])
    out_names = [x.name for x in v if x.causality == "output" and x.name not in storey_outputs]
    C, acc = omap.matrix(out_names)
    return StructureInterface(n_floors=n, amds=amds, variables=tuple(v),
                              outputs=tuple(out_names), output_states=C,
                              output_accelerations=acc, storey_outputs=storey_outputs)


def controller_interface(sensors, n_forces: int = 1, n_floors: int = 5) -> ControllerInterface:
    """The controller FMU's variables for ``sensors`` and ``n_forces`` forces.

    Parameters
    ----------
    sensors : sequence of str
        The controller's inputs, distinct, at most :data:`MAX_SENSORS`.
    n_forces : int
        Forces (one per AMD), at most :data:`MAX_AMDS`.
    n_floors : int
        Floors of the building (the controller's variables do not depend on them).

    Returns
    -------
    ControllerInterface

    Raises
    ------
    ValueError
        Sensors that repeat or are too many, or a number of forces out of range.
    """
    sensors = tuple(sensors)
    k = int(n_forces)
    if not sensors or len(set(sensors)) != len(sensors):
        raise ValueError(f"the controller needs distinct sensors, got {list(sensors)}")
    if len(sensors) > MAX_SENSORS or not 1 <= k <= MAX_AMDS:
        raise ValueError(f"the controller FMU takes at most {MAX_SENSORS} sensors and "
                         f"{MAX_AMDS} forces; got {len(sensors)} and {k}")
    forces = tuple(signals.amd_signal("actuator_force", j, k) for j in range(1, k + 1))
    r = len(sensors)
    gains = tuple(tuple(f"gain_{s}" if k == 1 else f"gain_{j}_{s}" for s in sensors)
                  for j in range(1, k + 1))
    limits = tuple(signals.amd_signal("force_limit", j, k) for j in range(1, k + 1))
    cgains = tuple(tuple(tuple(f"command_gain_{d}" if k == 1 else f"command_gain_{d}_{j}_{m}"
                               for m in range(1, k + 1)) for j in range(1, k + 1))
                   for d in range(1, MAX_COMMAND_DELAYS + 1))
    paper = sensors == ("roof_velocity", "amd_velocity")
    entries: dict[str, list] = {"SENSOR": [], "FORCE": [], "GAIN": [], "FORCE_LIMIT": [],
                                "COMMAND_GAIN": []}
    for i, name in enumerate(sensors):
        text = ("roof (5th floor) velocity relative to the ground" if paper and i == 0
                else "mass-block velocity relative to the ground" if paper
                else f"the sensed {name.replace('_', ' ')}")
        entries["SENSOR"].append((name, text, _unit(name)))
    entries["FORCE"] = [(name, "actuator force command in effect", "N") for name in forces]
    for j in range(k):
        for i, name in enumerate(gains[j]):
            unit = "N.s/m" if _unit(sensors[i]) == "m/s" else "N/m"
            label = f"G_{i + 1}" if k == 1 else f"G_{j + 1},{i + 1}"
            entries["GAIN"].append((name, f"{label}, on {sensors[i]}", unit))
    entries["FORCE_LIMIT"] = [(name, f"saturation |u| <= {name} (MTS 244.11: 1.5 t)", "N")
                              for name in limits]
    for d in range(MAX_COMMAND_DELAYS):
        for j in range(k):
            for m in range(k):
                of = "" if k == 1 else f" of force {m + 1}"
                entries["COMMAND_GAIN"].append(
                    (cgains[d][j][m], f"K_{d + 1}, on the command{of} of {d + 1} sample(s) "
                     "before (delay-aware law; 0: the paper's)", "1"))
    entries["DT"] = [("dt", "controller sampling period Δt", "s")]
    entries["DELAY"] = [("delay", "delay τ from sampling to actuation (effective: the first "
                         "communication point at least max(h, τ) after the sample)", "s")]
    entries["STEP"] = [("step", "the build's communication step h (DefaultExperiment); must "
                        "divide dt", "s")]
    v = variable_table.numbered("HPAMDController", {"sensors": r, "forces": k}, entries)
    return ControllerInterface(sensors=sensors, forces=forces, gains=gains,
                               force_limits=limits, command_gains=cgains, variables=tuple(v))


def fmu_interface(model, outputs=None, hysteretic: bool = False) -> FMUInterface:
    """The FMU pair of ``model`` whose controller senses ``outputs``.

    Parameters
    ----------
    model : HPAMDModel
        Any number of floors and AMDs (uses ``Ac`` and the AMDs only).
    outputs : sequence of str, optional
        The controller's sensors, names of :mod:`control_design.signals` that
        the structure outputs; default :func:`default_sensors`.
    hysteretic : bool
        The structure has yielding storeys: it also outputs their forces and
        ductilities.

    Returns
    -------
    FMUInterface
    """
    sensors = list(default_sensors(model) if outputs is None else outputs)
    structure = structure_interface(model, sensors, hysteretic)
    controller = controller_interface(sensors, structure.n_amds, structure.n_floors)
    return FMUInterface(structure=structure, controller=controller)
