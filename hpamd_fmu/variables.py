"""The FMUs' variables, once for both kinds (pythonfmu and native C).

The model description generator (:mod:`hpamd_fmu.model_description`) writes
these; the native C code (``hpamd_fmu/c``) uses the value references in
this order, and the pythonfmu slaves register their variables in this order
(the build checks that pythonfmu's own description agrees, name by name).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Variable", "CONTROLLER_VARIABLES", "STRUCTURE_VARIABLES", "COMMAND_GAINS",
           "STRUCTURE_OUTPUTS", "CONTROLLER_PARAMETERS", "STRUCTURE_PARAMETERS",
           "variables_of", "UNITS"]

#: Command gains K_1..K_4 on the previous commands (delays up to 4 samples).
COMMAND_GAINS = tuple(f"command_gain_{i}" for i in range(1, 5))

#: Outputs of the structure, in value-reference order (after the two inputs).
STRUCTURE_OUTPUTS = ("roof_velocity", "amd_velocity", "roof_displacement",
                     "roof_absolute_acceleration", "amd_displacement", "amd_stroke",
                     "drift_5", "drift_4", "drift_3", "drift_2", "drift_1")


@dataclass(frozen=True)
class Variable:
    """One scalar variable of an FMU (FMI 2.0 terms)."""

    name: str
    value_reference: int
    type: str            # "Real", "Boolean", "String"
    causality: str       # "input", "output", "parameter"
    variability: str     # "continuous", "discrete", "fixed", "tunable"
    description: str
    unit: str | None = None


def _controller() -> tuple[Variable, ...]:
    v = [Variable("roof_velocity", 0, "Real", "input", "continuous",
                  "roof (5th floor) velocity relative to the ground", "m/s"),
         Variable("amd_velocity", 1, "Real", "input", "continuous",
                  "mass-block velocity relative to the ground", "m/s"),
         Variable("actuator_force", 2, "Real", "output", "discrete",
                  "actuator force command in effect", "N"),
         Variable("gain_roof_velocity", 3, "Real", "parameter", "tunable",
                  "G_1, on roof_velocity", "N.s/m"),
         Variable("gain_amd_velocity", 4, "Real", "parameter", "tunable",
                  "G_2, on amd_velocity", "N.s/m"),
         Variable("force_limit", 5, "Real", "parameter", "tunable",
                  "saturation |u| <= force_limit (MTS 244.11: 1.5 t)", "N")]
    for i, name in enumerate(COMMAND_GAINS, 1):
        v.append(Variable(name, 5 + i, "Real", "parameter", "tunable",
                          f"K_{i}, on the command of {i} sample(s) before (delay-aware law; "
                          "0: the paper's)", "1"))
    v += [Variable("sample_period", 10, "Real", "parameter", "fixed",
                   "controller sampling period Δt", "s"),
          Variable("delay", 11, "Real", "parameter", "fixed",
                   "delay τ from sampling to actuation (effective: the first communication "
                   "point at least max(h, τ) after the sample)", "s"),
          Variable("communication_step", 12, "Real", "parameter", "fixed",
                   "the build's communication step h (DefaultExperiment); must divide "
                   "sample_period", "s")]
    return tuple(v)


_STRUCTURE_DESCRIPTIONS = {
    "roof_velocity": ("v_5, roof velocity relative to the ground", "m/s"),
    "amd_velocity": ("v_a, mass-block velocity relative to the ground", "m/s"),
    "roof_displacement": ("x_5, roof displacement relative to the ground", "m"),
    "roof_absolute_acceleration": ("x_5'' + x_g'', with the inputs of the last step", "m/s2"),
    "amd_displacement": ("x_a, mass-block displacement relative to the ground", "m"),
    "amd_stroke": ("x_a - x_5, mass-block stroke relative to the roof", "m"),
    **{f"drift_{i}": (f"x_{i} - x_{i - 1} (x_0 = 0), storey {i} drift", "m")
       for i in range(1, 6)},
}


def _structure() -> tuple[Variable, ...]:
    v = [Variable("actuator_force", 0, "Real", "input", "continuous",
                  "actuator force u, held over each communication step", "N"),
         Variable("ground_acceleration", 1, "Real", "input", "continuous",
                  "ground acceleration x_g'', held over each step", "m/s2")]
    for i, name in enumerate(STRUCTURE_OUTPUTS):
        text, unit = _STRUCTURE_DESCRIPTIONS[name]
        v.append(Variable(name, 2 + i, "Real", "output", "continuous", text, unit))
    v += [Variable("alpha", 13, "Real", "parameter", "fixed",
                   "stroke amplification of the pulley block", "1"),
          Variable("mass", 14, "Real", "parameter", "fixed", "mass block m_a", "kg"),
          Variable("coupling", 15, "String", "parameter", "fixed",
                   "'paper': B = [-1/alpha; L] as printed; 'momentum': B = [-1/alpha; "
                   "L/alpha]"),
          Variable("end_stops", 16, "Boolean", "parameter", "fixed",
                   "the actuator's end stops hold |x_a - x_5|/alpha <= stroke_limit"),
          Variable("stroke_limit", 17, "Real", "parameter", "fixed",
                   "end stops of the piston (MTS 244.11: 7.5 cm dynamic)", "m")]
    return tuple(v)


CONTROLLER_VARIABLES = _controller()
STRUCTURE_VARIABLES = _structure()

#: Parameter names of each model, in value-reference order.
CONTROLLER_PARAMETERS = tuple(v.name for v in CONTROLLER_VARIABLES
                              if v.causality == "parameter")
STRUCTURE_PARAMETERS = tuple(v.name for v in STRUCTURE_VARIABLES
                             if v.causality == "parameter")

#: Unit of every variable that has one, per model.
UNITS = {model: {v.name: v.unit for v in variables if v.unit}
         for model, variables in (("HPAMDController", CONTROLLER_VARIABLES),
                                  ("HPAMDStructure", STRUCTURE_VARIABLES))}


def variables_of(model: str) -> tuple[Variable, ...]:
    """The variables of ``"HPAMDController"`` or ``"HPAMDStructure"``."""
    if model == "HPAMDController":
        return CONTROLLER_VARIABLES
    if model == "HPAMDStructure":
        return STRUCTURE_VARIABLES
    raise ValueError(f"model must be HPAMDController or HPAMDStructure, got {model!r}")
