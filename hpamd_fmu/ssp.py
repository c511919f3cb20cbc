"""The controlled building in one file for SSP tools: ``HPAMD.ssp``.

An SSP package (System Structure and Parameterization, Modelica Association)
is a zip holding ``SystemStructure.ssd`` (the components, their connectors,
the connections, units and a ``DefaultExperiment``), the FMUs under
``resources/`` and the parameter values as SSV parameter sets.
:func:`write_ssp_package` writes one from any list of FMUs
(:class:`SSPComponent`): each input of a component is connected from the
output of the same name of another component (the ground motion's
``ground_acceleration`` to the structure, the structure's sensors to the
controller, each ``actuator_force[_j]`` back), and every parameter of every
FMU is written to that component's parameter set with its value (the
build's start value unless the caller gives another), so that a tool that
applies the set runs the design the FMUs were built for; only an infinite
value that is the FMU's own start value (no force limit) is left to the FMU,
since libcosim cannot read ``INF``.

* SSP 1.0 (``version="1.0"``): connectors and parameters typed ``Real``,
  for FMI 2.0 FMUs;
* SSP 2.0 (``version="2.0"``): the FMI 3.0 FMUs, typed ``Float64``.

Written for the readers that exist, as well as for the schema: the step is
the ``DefaultExperiment`` annotation of the Open Simulation Platform
(``osp:FixedStepAlgorithm baseStepSize``), which libcosim reads; each
component binds its own parameter set (libcosim and Ecos read bindings on
components, not on the system, by variable name); every set has the same
name, :data:`PARAMETER_SET` (Ecos applies a set by name).  Both parse the
file with fixed prefixes (``ssd:``, ``ssc:``, ``ssv:``), so the writer uses
exactly those.  Inputs that no component feeds stay unconnected, for the
host to set (a pair of FMUs without the ground motion).
"""

from __future__ import annotations

import math
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree as ET

from control_design.files import (
    atomic_file,
    check_replaceable_file,
    output_lock,
    record_owned,
    remove_stale_temporaries,
)

from .model_description import xml_double

__all__ = ["SSPComponent", "SSPConnection", "SSP_VERSIONS", "PARAMETER_SET", "SSD_FILE",
           "NAMESPACES", "OSP_NAMESPACE", "OSP_ANNOTATION", "connect_by_name",
           "write_ssp_package", "ssd_document", "parameter_set_document", "SSPError"]

SSP_VERSIONS = ("1.0", "2.0")
SSD_FILE = "SystemStructure.ssd"
#: The name of every component's parameter set.
PARAMETER_SET = "design"
NAMESPACES = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
              "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
              "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
OSP_NAMESPACE = "http://opensimulationplatform.com/SSP/OSPAnnotations"
OSP_ANNOTATION = "com.opensimulationplatform"
#: FMI type -> SSP type of a connector or parameter, per SSP version.
_SSP_TYPES = {"1.0": {"Real": "Real", "Float64": "Real", "Boolean": "Boolean",
                      "String": "String", "Integer": "Integer"},
              "2.0": {"Real": "Float64", "Float64": "Float64", "Boolean": "Boolean",
                      "String": "String", "Integer": "Integer", "Int32": "Int32"}}


class SSPError(ValueError):
    """A bad SSP package: one line naming the file and the element."""


@dataclass(frozen=True)
class SSPComponent:
    """One FMU of a system.

    Attributes
    ----------
    name : str
        The element's name in the system (``"structure"``, ``"controller"``,
        ``"ground"``); hosts address its variables as ``name.variable``.
    fmu : path
        The FMU file.
    parameters : mapping, optional
        Values that replace the FMU's start values in the component's
        parameter set (every other parameter keeps its start value).
    """

    name: str
    fmu: Path
    parameters: Mapping[str, object] = field(default_factory=dict)


@dataclass(frozen=True)
class SSPConnection:
    """``start_element.start_connector`` drives ``end_element.end_connector``.

    Attributes
    ----------
    start_element, start_connector : str
        The driving component and its output.
    end_element, end_connector : str
        The driven component and its input.
    """

    start_element: str
    start_connector: str
    end_element: str
    end_connector: str

    def __str__(self) -> str:
        return (f"{self.start_element}.{self.start_connector} -> "
                f"{self.end_element}.{self.end_connector}")


def _q(prefix: str, tag: str) -> str:
    return f"{{{NAMESPACES[prefix]}}}{tag}"


def _variables(md, causalities) -> list:
    return [v for v in md.modelVariables if v.causality in causalities]


def connect_by_name(descriptions: Mapping[str, object]) -> list[SSPConnection]:
    """Every input fed from the one output of the same name in another component.

    Parameters
    ----------
    descriptions : mapping of str -> fmpy ModelDescription
        Component name -> its FMU's model description, in system order.

    Returns
    -------
    list of SSPConnection
        In the order of the components and their inputs; an input that no
        other component outputs is left out (the host sets it).

    Raises
    ------
    SSPError
        An input that two components output.
    """
    outputs: dict[str, list[str]] = {}
    for comp, md in descriptions.items():
        for v in _variables(md, ("output",)):
            outputs.setdefault(v.name, []).append(comp)
    connections = []
    for comp, md in descriptions.items():
        for v in _variables(md, ("input",)):
            sources = [c for c in outputs.get(v.name, []) if c != comp]
            if len(sources) > 1:
                raise SSPError(f"input {comp}.{v.name} is output by {', '.join(sources)}: "
                               "connect it by hand")
            if sources:
                connections.append(SSPConnection(sources[0], v.name, comp, v.name))
    return connections


def _value_text(ssp_type: str, value) -> str:
    if ssp_type in ("Real", "Float64"):
        return xml_double(value)
    if ssp_type == "Boolean":
        if isinstance(value, str):
            return "true" if value.strip().lower() in ("true", "1") else "false"
        return "true" if value else "false"
    if ssp_type in ("Integer", "Int32"):
        return str(int(value))
    return str(value)


def parameter_set_document(version: str, md, values: Mapping[str, object]) -> ET.Element:
    """The ``ssv:ParameterSet`` of one FMU: every parameter, ``values`` over the start values.

    Parameters
    ----------
    version : {"1.0", "2.0"}
    md : fmpy ModelDescription
    values : mapping
        Parameter name -> value; names the FMU does not have are refused.

    Returns
    -------
    xml.etree.ElementTree.Element
        The ``ssv:ParameterSet`` root.
    """
    params = {v.name: v for v in _variables(md, ("parameter",))}
    unknown = [n for n in values if n not in params]
    if unknown:
        raise SSPError(f"{md.modelName} has no parameter {unknown[0]!r}")
    root = ET.Element(_q("ssv", "ParameterSet"), version=version, name=PARAMETER_SET)
    node = ET.SubElement(root, _q("ssv", "Parameters"))
    for name, v in params.items():
        ssp_type = _SSP_TYPES[version][v.type]
        value = values.get(name, v.start)
        if ssp_type in ("Real", "Float64") and math.isinf(float(value)) and (
                v.start is not None and float(v.start) == float(value)):
            # libcosim cannot read xs:double's INF: the FMU's start value is it.
            continue
        p = ET.SubElement(node, _q("ssv", "Parameter"), name=name)
        attrs = {"value": _value_text(ssp_type, value)}
        if ssp_type in ("Real", "Float64") and v.unit:
            attrs["unit"] = v.unit
        ET.SubElement(p, _q("ssv", ssp_type), attrs)
    units = sorted({v.unit for v in params.values() if v.unit})
    if units:
        _units(root, "ssv", units, md)
    return root


def _units(parent: ET.Element, prefix: str, names, *descriptions) -> None:
    """``Units`` with each unit's base-unit exponents, from the FMUs' unit definitions."""
    known = {}
    for md in descriptions:
        for unit in getattr(md, "unitDefinitions", []) or []:
            known.setdefault(unit.name, unit.baseUnit)
    node = ET.SubElement(parent, _q(prefix, "Units"))
    for name in names:
        unit = ET.SubElement(node, _q("ssc", "Unit"), name=name)
        base = known.get(name)
        exps = {} if base is None else {
            k: str(getattr(base, k)) for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
            if getattr(base, k, 0)}
        factor, offset = (1.0, 0.0) if base is None else (base.factor, base.offset)
        if factor != 1.0:
            exps["factor"] = xml_double(factor)
        if offset != 0.0:
            exps["offset"] = xml_double(offset)
        ET.SubElement(unit, _q("ssc", "BaseUnit"), exps)


def ssd_document(version: str, name: str, components: Sequence[tuple[str, str, object]],
                 connections: Sequence[SSPConnection], start_time: float, stop_time: float,
                 step: float, description: str = "") -> ET.Element:
    """``SystemStructure.ssd`` of components ``(name, source in the package, description)``.

    Each component has its inputs and outputs as connectors (typed, with
    units) and binds ``resources/<name>.ssv``.

    Parameters
    ----------
    version : {"1.0", "2.0"}
    name : str
        The system's name.
    components : sequence of (str, str, fmpy ModelDescription)
        Each component's name, its FMU's path in the package and its model
        description.
    connections : sequence of SSPConnection
    start_time, stop_time : float
        The ``DefaultExperiment`` (s).
    step : float
        The communication step (s), as a fixed-step annotation.
    description : str
        The system's description (none if empty).

    Returns
    -------
    xml.etree.ElementTree.Element
        The ``ssd:SystemStructureDescription`` root.
    """
    root = ET.Element(_q("ssd", "SystemStructureDescription"), version=version, name=name)
    system = ET.SubElement(root, _q("ssd", "System"), name=name,
                           **({"description": description} if description else {}))
    elements = ET.SubElement(system, _q("ssd", "Elements"))
    units: set[str] = set()
    for comp, source, md in components:
        node = ET.SubElement(elements, _q("ssd", "Component"), name=comp, source=source,
                             type="application/x-fmu-sharedlibrary",
                             implementation="CoSimulation")
        connectors = ET.SubElement(node, _q("ssd", "Connectors"))
        for v in _variables(md, ("input", "output")):
            c = ET.SubElement(connectors, _q("ssd", "Connector"), name=v.name, kind=v.causality)
            ET.SubElement(c, _q("ssc", _SSP_TYPES[version][v.type]),
                          {"unit": v.unit} if v.unit else {})
            if v.unit:
                units.add(v.unit)
        if _variables(md, ("parameter",)):
            bindings = ET.SubElement(node, _q("ssd", "ParameterBindings"))
            ET.SubElement(bindings, _q("ssd", "ParameterBinding"),
                          type="application/x-ssp-parameter-set",
                          source=f"resources/{comp}.ssv")
    if connections:
        node = ET.SubElement(system, _q("ssd", "Connections"))
        for c in connections:
            ET.SubElement(node, _q("ssd", "Connection"), startElement=c.start_element,
                          startConnector=c.start_connector, endElement=c.end_element,
                          endConnector=c.end_connector)
    if units:
        _units(root, "ssd", sorted(units), *(md for _, _, md in components))
    experiment = ET.SubElement(root, _q("ssd", "DefaultExperiment"),
                               startTime=xml_double(start_time), stopTime=xml_double(stop_time))
    annotations = ET.SubElement(experiment, _q("ssd", "Annotations"))
    annotation = ET.SubElement(annotations, _q("ssc", "Annotation"), type=OSP_ANNOTATION)
    algorithm = ET.SubElement(annotation, f"{{{OSP_NAMESPACE}}}Algorithm")
    ET.SubElement(algorithm, f"{{{OSP_NAMESPACE}}}FixedStepAlgorithm",
                  baseStepSize=xml_double(step))
    return root


def _xml(root: ET.Element) -> bytes:
    for prefix, uri in NAMESPACES.items():
        ET.register_namespace(prefix, uri)
    ET.register_namespace("osp", OSP_NAMESPACE)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _check_version(version: str, descriptions: Mapping[str, object]) -> None:
    if version not in SSP_VERSIONS:
        raise SSPError(f"SSP version must be one of {', '.join(SSP_VERSIONS)}, got {version!r}")
    want = "2.0" if version == "1.0" else "3.0"
    for comp, md in descriptions.items():
        if md.fmiVersion != want:
            raise SSPError(f"component {comp}: an FMI {md.fmiVersion} FMU in an SSP "
                           f"{version} package, which holds FMI {want} FMUs")


def write_ssp_package(out, components: Sequence[SSPComponent], *, step: float,
                      stop_time: float, start_time: float = 0.0, version: str = "1.0",
                      name: str = "HPAMD", description: str = "") -> Path:
    """Write the SSP package ``out`` (a zip) of ``components``.

    Parameters
    ----------
    out : path
        The ``.ssp`` file; written completely or not at all, and only over a
        file the toolbox wrote.
    components : sequence of SSPComponent
        The FMUs, each with a unique name; connected by :func:`connect_by_name`.
    step : float
        The fixed communication step (s) of the ``DefaultExperiment``.
    stop_time, start_time : float
        The ``DefaultExperiment`` (s).
    version : {"1.0", "2.0"}
        SSP 1.0 with FMI 2.0 FMUs, or SSP 2.0 with FMI 3.0 FMUs.
    name, description : str
        The system's name and description.

    Returns
    -------
    Path
    """
    from fmpy import read_model_description

    if not (math.isfinite(step) and step > 0):
        raise SSPError(f"step must be positive and finite, got {step!r}")
    if not (math.isfinite(start_time) and math.isfinite(stop_time) and stop_time > start_time):
        raise SSPError(f"the experiment must end after it starts, got {start_time!r} .. "
                       f"{stop_time!r} s")
    names = [c.name for c in components]
    if len(set(names)) != len(names) or not names:
        raise SSPError(f"components need unique names, got {names}")
    descriptions = {c.name: read_model_description(str(c.fmu)) for c in components}
    _check_version(version, descriptions)
    connections = connect_by_name(descriptions)
    entries = {}
    listed = []
    for c in components:
        source = f"resources/{Path(c.fmu).name}"
        if source in entries:
            raise SSPError(f"two components' FMUs are named {Path(c.fmu).name}")
        entries[source] = Path(c.fmu).read_bytes()
        md = descriptions[c.name]
        listed.append((c.name, source, md))
        if _variables(md, ("parameter",)):
            entries[f"resources/{c.name}.ssv"] = _xml(
                parameter_set_document(version, md, c.parameters))
    entries[SSD_FILE] = _xml(ssd_document(version, name, listed, connections, start_time,
                                          stop_time, step, description))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with output_lock(out):
        remove_stale_temporaries(out.parent, [out.name])
        check_replaceable_file(out)
        with atomic_file(out) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
            for entry in [SSD_FILE, *sorted(e for e in entries if e != SSD_FILE)]:
                info = zipfile.ZipInfo(entry, date_time=(2020, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                z.writestr(info, entries[entry])
        record_owned(out.parent, [out.name])
    return out
