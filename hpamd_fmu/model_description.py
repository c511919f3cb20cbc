"""One writer of ``modelDescription.xml`` for both kinds of FMU (FMI 2.0).

The pythonfmu and the native FMUs of a model have the same variables,
units, causalities, variabilities, start values and ``ModelStructure``
(:mod:`hpamd_fmu.variables`); they differ only where the kind differs:
``needsExecutionTool`` (a pythonfmu FMU runs inside the host's Python) and
``SourceFiles`` (the native FMU ships its C sources).

Every output lists its dependencies explicitly and they are empty: in FMI
2.0 co-simulation an output computed from the inputs of a step appears after
that step (the controller's force does not depend on its inputs of the same
step; the structure's outputs do not depend on the force of the same step),
and a missing ``dependencies`` attribute would mean "depends on every
input", which tools read as an algebraic loop.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from importlib import metadata
from xml.etree import ElementTree as ET

from .variables import variables_of

__all__ = ["model_description", "check_registered_variables", "default_experiment",
           "xml_double", "BASE_UNITS",
           "DESCRIPTIONS", "description_of", "AUTHOR", "COPYRIGHT",
           "LICENSE", "toolbox_version"]

AUTHOR = "HP-AMD toolbox developers"
COPYRIGHT = "Copyright (c) HP-AMD toolbox developers"
LICENSE = "BSD-3-Clause"

#: FMI 2.0 base-unit exponents of the units the FMUs use.
BASE_UNITS = {
    "m": {"m": 1}, "m/s": {"m": 1, "s": -1}, "m/s2": {"m": 1, "s": -2},
    "N": {"kg": 1, "m": 1, "s": -2}, "N.s/m": {"kg": 1, "s": -1}, "N/m": {"kg": 1, "s": -2},
    "s": {"s": 1},
    "kg": {"kg": 1}, "1": {}, "J": {"kg": 1, "m": 2, "s": -2},
}

DESCRIPTIONS = {
    "HPAMDController": ("HP-AMD controller: u_k = sat(G y_k + sum_i K_i u_(k-i)) sampled "
                        "every dt, applied after delay (at least one "
                        "communication step), held"),
    "HPAMDStructure": ("HP-AMD five-storey frame (Wang, Lee and Chen): inputs held over "
                       "each communication step, exact zero-order-hold discretisation"),
    "HPAMDGroundMotion": ("HP-AMD ground motion: a record played from the FMU's resources, "
                          "each sample held over its communication step"),
}



def description_of(model: str, interface=None) -> str:
    """The model's ``description`` attribute (the paper's, or of its building).

    Parameters
    ----------
    model : str
        ``"HPAMDController"``, ``"HPAMDStructure"`` or ``"HPAMDGroundMotion"``.
    interface : FMUInterface, optional
        The pair's variables (:func:`hpamd_fmu.interface.fmu_interface`);
        default the paper's.

    Returns
    -------
    str
        One sentence.
    """
    structure = getattr(interface, "structure", None)
    if model == "HPAMDStructure" and structure is not None and structure.storey_outputs:
        k = structure.n_amds
        return (f"HP-AMD {structure.n_floors}-storey building with {k} AMD"
                f"{'s' if k > 1 else ''} and yielding storeys: inputs held over each "
                "communication step, the toolbox's hysteretic integrators")
    if model == "HPAMDStructure" and structure is not None and (
            structure.n_floors, structure.n_amds, structure.amds[0].floor) != (5, 1, 1):
        k = structure.n_amds
        return (f"HP-AMD {structure.n_floors}-storey building with {k} AMD"
                f"{'s' if k > 1 else ''}: inputs held over each communication step, exact "
                "zero-order-hold discretisation")
    return DESCRIPTIONS[model]


_LOG_CATEGORIES = (("logStatusWarning", "Log messages with fmi2Warning status."),
                   ("logStatusDiscard", "Log messages with fmi2Discard status."),
                   ("logStatusError", "Log messages with fmi2Error status."),
                   ("logStatusFatal", "Log messages with fmi2Fatal status."),
                   ("logAll", "Log all messages."))


def toolbox_version() -> str:
    """The installed toolbox's version (the FMUs' ``version``)."""
    try:
        return metadata.version("hpamd")
    except metadata.PackageNotFoundError:  # pragma: no cover - source tree without install
        return "0+unknown"


def xml_double(value) -> str:
    """``repr`` (17 digits, exact) in xs:double's spelling: ``INF``, not ``inf``.

    Parameters
    ----------
    value : float
        The number.

    Returns
    -------
    str
        Its xs:double text.
    """
    value = float(value)
    if math.isinf(value):
        return "INF" if value > 0 else "-INF"
    return repr(value)


def default_experiment(step: float, stop_time: float | None = None) -> dict:
    """The ``DefaultExperiment`` attributes of every FMU (FMI 2.0 and 3.0 spell them alike).

    Parameters
    ----------
    step : float
        ``stepSize``, s.
    stop_time : float, optional
        ``stopTime``, s; left out when None.

    Returns
    -------
    dict
        Attribute name -> text.
    """
    attrs = {"startTime": "0.0"}
    if stop_time is not None:
        attrs["stopTime"] = xml_double(stop_time)
    attrs["stepSize"] = xml_double(step)
    return attrs


def model_description(model: str, *, kind: str, guid: str, starts: Mapping[str, object],
                      step: float, source_files: Sequence[str] = (),
                      can_handle_variable_step: bool = True, interface=None,
                      stop_time: float | None = None) -> bytes:
    """``modelDescription.xml`` of ``model`` for an FMU of ``kind``.

    Parameters
    ----------
    model : {"HPAMDController", "HPAMDStructure"}
    kind : {"native", "python"}
    guid : str
        Stable for the same build inputs (see :mod:`hpamd_fmu.build`).
    starts : mapping
        Parameter name -> start value (float, bool or str); every parameter.
    step : float
        The build's communication step: ``DefaultExperiment/@stepSize``.
    source_files : sequence of str
        C files under ``sources/`` (native kind).
    can_handle_variable_step : bool
        ``canHandleVariableCommunicationStepSize``.
    interface : FMUInterface, optional
        The pair's variables (:func:`hpamd_fmu.interface.fmu_interface`);
        default the paper's.
    stop_time : float, optional
        ``DefaultExperiment/@stopTime``: the duration of the build's record,
        so that a tool run with its defaults covers the earthquake.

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
        "fmiVersion": "2.0", "modelName": model, "guid": guid,
        "description": description_of(model, interface), "author": AUTHOR,
        "version": toolbox_version(), "copyright": COPYRIGHT, "license": LICENSE,
        "generationTool": f"hpamd {toolbox_version()} ({kind})",
        "variableNamingConvention": "structured", "numberOfEventIndicators": "0"})
    cosim = ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": model,
        "needsExecutionTool": "true" if kind == "python" else "false",
        "canHandleVariableCommunicationStepSize": str(can_handle_variable_step).lower(),
        "canInterpolateInputs": "false", "maxOutputDerivativeOrder": "0",
        "canRunAsynchronuously": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "true", "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true", "providesDirectionalDerivative": "false"})
    if source_files:
        files = ET.SubElement(cosim, "SourceFiles")
        for name in source_files:
            ET.SubElement(files, "File", name=name)
    units = sorted({v.unit for v in variables if v.unit})
    defs = ET.SubElement(root, "UnitDefinitions")
    for name in units:
        unit = ET.SubElement(defs, "Unit", name=name)
        ET.SubElement(unit, "BaseUnit", {k: str(e) for k, e in BASE_UNITS[name].items()})
    cats = ET.SubElement(root, "LogCategories")
    for name, text in _LOG_CATEGORIES:
        ET.SubElement(cats, "Category", name=name, description=text)
    ET.SubElement(root, "DefaultExperiment", default_experiment(step, stop_time))
    mv = ET.SubElement(root, "ModelVariables")
    outputs = []
    for index, v in enumerate(variables, 1):
        sv = ET.SubElement(mv, "ScalarVariable", {
            "name": v.name, "valueReference": str(v.value_reference),
            "description": v.description, "causality": v.causality,
            "variability": v.variability})
        attrs = {}
        if v.causality == "input":
            attrs["start"] = "0.0"
        elif v.causality == "parameter":
            value = starts[v.name]
            if v.type == "Real":
                attrs["start"] = xml_double(value)
            elif v.type == "Boolean":
                attrs["start"] = "true" if value else "false"
            else:
                attrs["start"] = str(value)
        else:
            outputs.append(index)
        if v.unit:
            attrs["unit"] = v.unit
        ET.SubElement(sv, v.type, attrs)
    structure = ET.SubElement(root, "ModelStructure")
    for tag in ("Outputs", "InitialUnknowns"):
        node = ET.SubElement(structure, tag)
        for index in outputs:
            # Empty: no output depends on an input of the same step (module docs).
            ET.SubElement(node, "Unknown", index=str(index), dependencies="")
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def check_registered_variables(model: str, xml: bytes, interface=None) -> None:
    """Raise BuildError unless a pythonfmu description registers the variables of
    :mod:`hpamd_fmu.variables`, in order.

    Parameters
    ----------
    model : str
        ``"HPAMDController"`` or ``"HPAMDStructure"``.
    xml : bytes
        The ``modelDescription.xml`` pythonfmu wrote.
    interface : FMUInterface, optional
        The pair's variables (:func:`hpamd_fmu.interface.fmu_interface`);
        default the paper's.
    """
    from .structure_resource import BuildError

    root = ET.fromstring(xml)
    got = [(sv.get("name"), int(sv.get("valueReference")), sv.get("causality"),
            sv.get("variability"), sv[0].tag) for sv in root.iter("ScalarVariable")]
    want = [(v.name, v.value_reference, v.causality, v.variability, v.type)
            for v in variables_of(model, interface)]
    if got != want:
        raise BuildError(f"{model}: the pythonfmu script's variables differ from "
                         f"hpamd_fmu.variables: {got} != {want}")
