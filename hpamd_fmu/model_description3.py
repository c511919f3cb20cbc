"""The FMI 3.0 variant of the ``modelDescription.xml`` writer, for both kinds.

The variables, value references, causalities, variabilities, units and start
values are those of :mod:`hpamd_fmu.variables`, as in FMI 2.0
(:func:`hpamd_fmu.model_description.model_description`), in FMI 3.0's
spelling: ``Float64``/``Boolean``/``String`` elements, the build's GUID as
``instantiationToken``, ``ModelStructure`` as ``Output`` and
``InitialUnknown`` elements by value reference.  FMI 3.0 adds:

* the independent variable ``time`` (FMI 3.0 requires exactly one), after
  the model's variables (:func:`time_value_reference`), so that every other
  value reference is the same in both versions;
* display units (cm for displacements, cm/s, cm/s2, kN, ms) beside the SI
  units the FMUs compute in.

The command gains stay four numbered scalars ``command_gain_1..4`` rather
than one ``Float64`` array: the names and value references are then the same
in FMI 2.0 and 3.0, so the same parameter sets (``hpamd cosim --fmus``, SSP
files, the FMU container's start values) apply to either version.

As in FMI 2.0 every output lists its dependencies and they are empty (no
output depends on an input of the same step).  There is no event mode and no
clock: see docs/FMU.md, "FMI 3.0".
"""

from __future__ import annotations

from collections.abc import Mapping
from xml.etree import ElementTree as ET

from .model_description import (
    AUTHOR,
    BASE_UNITS,
    COPYRIGHT,
    LICENSE,
    default_experiment,
    description_of,
    toolbox_version,
    xml_double,
)
from .variables import variables_of

__all__ = ["model_description_fmi3", "time_value_reference", "DISPLAY_UNITS"]

#: Unit -> (display unit, factor): display value = factor * value.
DISPLAY_UNITS = {
    "m": ("cm", 100.0), "m/s": ("cm/s", 100.0), "m/s2": ("cm/s2", 100.0),
    "N": ("kN", 0.001), "N.s/m": ("kN.s/m", 0.001), "N/m": ("kN/m", 0.001),
    "s": ("ms", 1000.0),
}

_LOG_CATEGORIES = (("logStatusWarning", "Log messages with fmi3Warning status."),
                   ("logStatusDiscard", "Log messages with fmi3Discard status."),
                   ("logStatusError", "Log messages with fmi3Error status."),
                   ("logStatusFatal", "Log messages with fmi3Fatal status."),
                   ("logAll", "Log all messages."))

_TYPES = {"Real": "Float64", "Boolean": "Boolean", "String": "String"}


def time_value_reference(model: str, interface=None) -> int:
    """Value reference of ``time``, the independent variable: after the model's.

    Parameters
    ----------
    model : str
        ``"HPAMDController"``, ``"HPAMDStructure"`` or ``"HPAMDGroundMotion"``.
    interface : FMUInterface, optional
        The pair's variables (:func:`hpamd_fmu.interface.fmu_interface`);
        default the paper's.

    Returns
    -------
    int
        One more than the model's largest value reference.
    """
    return max(v.value_reference for v in variables_of(model, interface)) + 1


def model_description_fmi3(model: str, *, kind: str, guid: str, starts: Mapping[str, object],
                           step: float, can_handle_variable_step: bool = True,
                           interface=None, stop_time: float | None = None) -> bytes:
    """FMI 3.0 ``modelDescription.xml`` of ``model`` for an FMU of ``kind``.

    FMI 3.0 lists the C sources in ``sources/buildDescription.xml``, not here.

    Parameters
    ----------
    model : {"HPAMDController", "HPAMDStructure", "HPAMDGroundMotion"}
    kind : {"native", "python"}
    guid : str
        The ``instantiationToken``, stable for the same build inputs.
    starts : mapping
        Parameter name -> start value (float, bool or str); every parameter.
    step : float
        The build's communication step, s: ``DefaultExperiment/@stepSize``.
    can_handle_variable_step : bool
        ``canHandleVariableCommunicationStepSize``.
    interface : FMUInterface, optional
        The pair's variables (:func:`hpamd_fmu.interface.fmu_interface`);
        default the paper's.
    stop_time : float, optional
        ``DefaultExperiment/@stopTime``, s: the duration of the build's record.

    Returns
    -------
    bytes
        The XML document, UTF-8.
    """
    if kind not in ("native", "python"):
        raise ValueError(f"kind must be 'native' or 'python', got {kind!r}")
    variables = variables_of(model, interface)
    missing = [v.name for v in variables if v.causality == "parameter" and v.name not in starts]
    if missing:
        raise ValueError(f"{model}: no start value for {', '.join(missing)}")
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "3.0", "modelName": model, "instantiationToken": guid,
        "description": description_of(model, interface), "author": AUTHOR,
        "version": toolbox_version(), "copyright": COPYRIGHT, "license": LICENSE,
        "generationTool": f"hpamd {toolbox_version()} ({kind})",
        "variableNamingConvention": "structured"})
    ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": model,
        "needsExecutionTool": "true" if kind == "python" else "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canGetAndSetFMUState": "true", "canSerializeFMUState": "true",
        "providesDirectionalDerivatives": "false", "providesAdjointDerivatives": "false",
        "providesPerElementDependencies": "false",
        "canHandleVariableCommunicationStepSize": str(can_handle_variable_step).lower(),
        "maxOutputDerivativeOrder": "0", "providesIntermediateUpdate": "false",
        "mightReturnEarlyFromDoStep": "false", "canReturnEarlyAfterIntermediateUpdate": "false",
        "hasEventMode": "false", "providesEvaluateDiscreteStates": "false"})
    units = sorted({v.unit for v in variables if v.unit} | {"s"})
    defs = ET.SubElement(root, "UnitDefinitions")
    for name in units:
        unit = ET.SubElement(defs, "Unit", name=name)
        ET.SubElement(unit, "BaseUnit", {k: str(e) for k, e in BASE_UNITS[name].items()})
        if name in DISPLAY_UNITS:
            display, factor = DISPLAY_UNITS[name]
            ET.SubElement(unit, "DisplayUnit", name=display, factor=xml_double(factor))
    cats = ET.SubElement(root, "LogCategories")
    for name, text in _LOG_CATEGORIES:
        ET.SubElement(cats, "Category", name=name, description=text)
    ET.SubElement(root, "DefaultExperiment", default_experiment(step, stop_time))
    mv = ET.SubElement(root, "ModelVariables")
    outputs = []
    for v in variables:
        attrs = {"name": v.name, "valueReference": str(v.value_reference),
                 "description": v.description, "causality": v.causality,
                 "variability": v.variability}
        start = None
        if v.causality == "input":
            start = 0.0
        elif v.causality == "parameter":
            start = starts[v.name]
        else:
            outputs.append(v.value_reference)
        if start is not None and v.type == "Real":
            attrs["start"] = xml_double(start)
        elif start is not None and v.type == "Boolean":
            attrs["start"] = "true" if start else "false"
        if v.unit:
            attrs["unit"] = v.unit
            if v.unit in DISPLAY_UNITS:
                attrs["displayUnit"] = DISPLAY_UNITS[v.unit][0]
        node = ET.SubElement(mv, _TYPES[v.type], attrs)
        if start is not None and v.type == "String":
            ET.SubElement(node, "Start", value=str(start))
    ET.SubElement(mv, "Float64", {
        "name": "time", "valueReference": str(time_value_reference(model, interface)),
        "description": "simulation time", "causality": "independent",
        "variability": "continuous", "unit": "s"})
    structure = ET.SubElement(root, "ModelStructure")
    for tag in ("Output", "InitialUnknown"):
        for vr in outputs:
            # Empty: no output depends on an input of the same step.
            ET.SubElement(structure, tag, valueReference=str(vr), dependencies="")
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)
