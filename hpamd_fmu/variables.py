"""The FMUs' variables, once for both kinds (pythonfmu and native C).

The variables of a model's FMUs come from its interface
(:func:`hpamd_fmu.interface.fmu_interface`); the constants here are those of
the paper's frame (five floors, one AMD on the roof, roof and AMD velocity
sensed), the default of every function that takes an interface.  The model
description writer (:mod:`hpamd_fmu.model_description`) writes them; the
native C code (``hpamd_fmu/c``) computes the same value references from the
dimensions in the resource file, and the pythonfmu slaves register their
variables in this order (the build checks that pythonfmu's own description
agrees, name by name).
"""

from __future__ import annotations

from control_design.building import AMDSpec

from .ground_motion import GROUND_INTERFACE
from .interface import (
    ControllerInterface,
    FMUInterface,
    StructureInterface,
    Variable,
    building_interface,
    controller_interface,
)

__all__ = ["Variable", "CONTROLLER_VARIABLES", "STRUCTURE_VARIABLES", "COMMAND_GAINS",
           "STRUCTURE_OUTPUTS", "CONTROLLER_PARAMETERS", "STRUCTURE_PARAMETERS",
           "PAPER_INTERFACE", "variables_of", "units_of", "UNITS"]

#: The paper's pair: five floors, one AMD on the roof, roof and AMD velocity sensed.
PAPER_INTERFACE = FMUInterface(
    structure=building_interface(5, (AMDSpec(),)),
    controller=controller_interface(("roof_velocity", "amd_velocity"), 1))

#: Command gains K_1..K_4 on the previous commands (delays up to 4 samples).
COMMAND_GAINS = tuple(row[0][0] for row in PAPER_INTERFACE.controller.command_gains)

CONTROLLER_VARIABLES = PAPER_INTERFACE.controller.variables
STRUCTURE_VARIABLES = PAPER_INTERFACE.structure.variables

#: Outputs of the paper's structure, in value-reference order.
STRUCTURE_OUTPUTS = PAPER_INTERFACE.structure.outputs

#: Parameter names of each model, in value-reference order.
CONTROLLER_PARAMETERS = PAPER_INTERFACE.controller.parameters
STRUCTURE_PARAMETERS = PAPER_INTERFACE.structure.parameters


def variables_of(model: str, interface: FMUInterface | None = None) -> tuple[Variable, ...]:
    """The variables of one model's FMU, in value-reference order.

    Parameters
    ----------
    model : str
        ``"HPAMDController"``, ``"HPAMDStructure"`` or ``"HPAMDGroundMotion"``.
    interface : FMUInterface, optional
        The build's interface (:func:`hpamd_fmu.interface.fmu_interface`);
        default the paper's pair.

    Returns
    -------
    tuple of Variable
        The FMU's variables.
    """
    interface = PAPER_INTERFACE if interface is None else interface
    part = _part(model, interface)
    return part.variables


def _part(model: str, interface: FMUInterface) -> StructureInterface | ControllerInterface:
    if model == "HPAMDGroundMotion":  # the same for every build
        return GROUND_INTERFACE
    if model == "HPAMDController":
        return interface.controller
    if model == "HPAMDStructure":
        return interface.structure
    raise ValueError(f"model must be HPAMDController or HPAMDStructure, got {model!r}")


def units_of(model: str, interface: FMUInterface | None = None) -> dict[str, str]:
    """Unit of every variable of ``model`` that has one.

    Parameters
    ----------
    model : str
        ``"HPAMDController"``, ``"HPAMDStructure"`` or ``"HPAMDGroundMotion"``.
    interface : FMUInterface, optional
        The build's interface (:func:`hpamd_fmu.interface.fmu_interface`);
        default the paper's pair.

    Returns
    -------
    dict
        Variable name -> unit (``"N"``, ``"m/s2"``, ...).
    """
    return {v.name: v.unit for v in variables_of(model, interface) if v.unit}


#: Unit of every variable that has one, per model (the paper's pair).
UNITS = {model: units_of(model) for model in ("HPAMDController", "HPAMDStructure")}
