"""Read and check an SSP package: what a host needs, or one line saying what is wrong.

:func:`ssp_problems` returns every problem of a package (fmpy's validators'
convention: a list of strings, empty when the package is good);
:func:`read_ssp` extracts it and returns an :class:`SSPSystem`, or raises
:class:`~hpamd_fmu.ssp.SSPError` with the first problem.  Each problem is
one line naming the package, the file inside it with the line, and the
element: a component whose FMU is not in the package, a connector or
connection naming a variable the FMU does not have, a parameter whose type
or value does not fit the FMU's variable.

The XML is parsed with lxml (an fmpy dependency) for the line numbers.
"""

from __future__ import annotations

import math
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

from lxml import etree

from .ssp import NAMESPACES, OSP_ANNOTATION, OSP_NAMESPACE, SSD_FILE, SSPConnection, SSPError

__all__ = ["SSPSystem", "SSPSystemComponent", "ssp_problems", "read_ssp"]

_NS = {**NAMESPACES, "osp": OSP_NAMESPACE}
#: SSP type -> FMI variable types it may set.
_FITS = {"Real": ("Real", "Float64"), "Float64": ("Real", "Float64"),
         "Boolean": ("Boolean",), "String": ("String",), "Integer": ("Integer", "Int32"),
         "Int32": ("Integer", "Int32")}


@dataclass(frozen=True)
class SSPSystemComponent:
    """A component of a read package.

    Attributes
    ----------
    name : str
    fmu : Path
        The extracted FMU.
    model_description : fmpy ModelDescription
    parameters : dict
        Parameter name -> value (float, bool, int or str) of its parameter set.
    """

    name: str
    fmu: Path
    model_description: object
    parameters: dict = field(default_factory=dict)


@dataclass(frozen=True)
class SSPSystem:
    """What a host needs of an SSP package (:func:`read_ssp`).

    Attributes
    ----------
    path : Path
    version, name : str
    components : tuple of SSPSystemComponent
    connections : tuple of SSPConnection
    start_time, stop_time, step : float
        The ``DefaultExperiment`` and its fixed step (the OSP annotation, else
        the FMUs' common ``DefaultExperiment`` step).
    parameter_set : str
        The name of the parameter sets (for a host that applies a set by name).
    """

    path: Path
    version: str
    name: str
    components: tuple
    connections: tuple
    start_time: float
    stop_time: float
    step: float
    parameter_set: str

    def component(self, name: str) -> SSPSystemComponent:
        """The component called ``name``.

        Parameters
        ----------
        name : str
            The component's name in the package.

        Returns
        -------
        SSPSystemComponent
            The component.

        Raises
        ------
        KeyError
            If the package has no component of that name.
        """
        for c in self.components:
            if c.name == name:
                return c
        raise KeyError(name)

    def unconnected_inputs(self) -> list[tuple[str, str]]:
        """``(component, input)`` pairs no connection drives (the host sets them)."""
        driven = {(c.end_element, c.end_connector) for c in self.connections}
        return [(c.name, v.name) for c in self.components
                for v in c.model_description.modelVariables
                if v.causality == "input" and (c.name, v.name) not in driven]


def _parse(z: zipfile.ZipFile, member: str, where: str, problems: list):
    try:
        return etree.fromstring(z.read(member))
    except etree.XMLSyntaxError as exc:
        problems.append(f"{where}: {member} is not well-formed XML ({exc})")
    return None


def _at(member: str, node) -> str:
    return f"{member} line {node.sourceline}"


def _value(ssp_type: str, text):
    """The value of an ``ssv`` parameter of ``ssp_type``, or raise ValueError."""
    if text is None:
        raise ValueError("has no value")
    if ssp_type in ("Real", "Float64"):
        value = float(text.replace("INF", "inf"))
        if math.isnan(value):
            raise ValueError(f"value {text!r} is not a number")
        return value
    if ssp_type == "Boolean":
        if text not in ("true", "false", "1", "0"):
            raise ValueError(f"value {text!r} is not true or false")
        return text in ("true", "1")
    if ssp_type in ("Integer", "Int32"):
        return int(text)
    return text


def _parameter_set(z, member, where, md, fmu_name, problems) -> tuple[str, dict]:
    root = _parse(z, member, where, problems)
    if root is None:
        return "", {}
    if root.tag != f"{{{NAMESPACES['ssv']}}}ParameterSet":
        problems.append(f"{where}: {_at(member, root)}: the root is not an ssv:ParameterSet")
        return "", {}
    variables = {v.name: v for v in md.modelVariables}
    values = {}
    for p in root.iterfind("ssv:Parameters/ssv:Parameter", _NS):
        name = p.get("name")
        here = f"{where}: {_at(member, p)}: ssv:Parameter {name!r}"
        typed = [child for child in p if isinstance(child.tag, str)
                 and child.tag.startswith(f"{{{NAMESPACES['ssv']}}}")]
        if not typed:
            problems.append(f"{here} has no value element")
            continue
        ssp_type = etree.QName(typed[0]).localname
        v = variables.get(name)
        if v is None or v.causality != "parameter":
            problems.append(f"{here}: {fmu_name} has no parameter of that name")
            continue
        if v.type not in _FITS.get(ssp_type, ()):
            problems.append(f"{here} is ssv:{ssp_type}, but {name} of {fmu_name} is a "
                            f"{v.type}")
            continue
        try:
            values[name] = _value(ssp_type, typed[0].get("value"))
        except ValueError as exc:
            problems.append(f"{here}: {exc}")
    return root.get("name") or "", values


def _experiment(ssd, where, problems) -> tuple[float, float, float | None]:
    node = ssd.find("ssd:DefaultExperiment", _NS)
    if node is None or node.get("stopTime") is None:
        problems.append(f"{where}: {SSD_FILE}: no DefaultExperiment with a stopTime")
        return 0.0, math.nan, None
    here = f"{where}: {_at(SSD_FILE, node)}: ssd:DefaultExperiment"
    try:
        start, stop = float(node.get("startTime", "0")), float(node.get("stopTime"))
    except ValueError:
        problems.append(f"{here}: startTime and stopTime must be numbers")
        return 0.0, math.nan, None
    if not stop > start:
        problems.append(f"{here}: stopTime {stop:g} s is not after startTime {start:g} s")
    step = None
    for annotation in node.iterfind("ssd:Annotations/ssc:Annotation", _NS):
        algorithm = annotation.find("osp:Algorithm/osp:FixedStepAlgorithm", _NS)
        if annotation.get("type") == OSP_ANNOTATION and algorithm is not None:
            try:
                step = float(algorithm.get("baseStepSize"))
            except (TypeError, ValueError):
                problems.append(f"{where}: {_at(SSD_FILE, algorithm)}: osp:FixedStepAlgorithm "
                                "baseStepSize must be a number")
    return start, stop, step


def _components(z, ssd, where, folder, problems):
    from fmpy import read_model_description

    names = set(z.namelist())
    components, connectors = [], {}
    sets = set()
    for node in ssd.iterfind("ssd:System/ssd:Elements/ssd:Component", _NS):
        name, source = node.get("name"), node.get("source") or ""
        here = f"{where}: {_at(SSD_FILE, node)}: ssd:Component {name!r}"
        member = str(PurePosixPath(source))
        connectors[name] = None  # a broken component: its connections are not reported again
        if member not in names:
            problems.append(f"{here}: its FMU {source} is not in the package")
            continue
        fmu = Path(folder) / member
        fmu.parent.mkdir(parents=True, exist_ok=True)
        fmu.write_bytes(z.read(member))
        try:
            md = read_model_description(str(fmu), validate=False)
        except Exception as exc:  # noqa: BLE001 - any failure to read the FMU
            problems.append(f"{here}: {source} is not a readable FMU ({exc})")
            continue
        variables = {v.name: v for v in md.modelVariables}
        connectors[name] = {}
        for c in node.iterfind("ssd:Connectors/ssd:Connector", _NS):
            cname, kind = c.get("name"), c.get("kind")
            v = variables.get(cname)
            at = f"{where}: {_at(SSD_FILE, c)}: ssd:Connector {name}.{cname}"
            if v is None:
                problems.append(f"{at}: {Path(source).name} has no variable of that name")
            elif kind in ("input", "output") and v.causality != kind:
                problems.append(f"{at} is an {kind}, but {cname} of {Path(source).name} is "
                                f"{'an' if v.causality[0] in 'aeiou' else 'a'} {v.causality}")
            else:
                connectors[name][cname] = kind
        parameters = {}
        for b in node.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", _NS):
            bsource = str(PurePosixPath(b.get("source") or ""))
            if bsource not in names:
                problems.append(f"{where}: {_at(SSD_FILE, b)}: ssd:ParameterBinding of "
                                f"{name!r}: {bsource} is not in the package")
                continue
            set_name, values = _parameter_set(z, bsource, where, md, Path(source).name,
                                              problems)
            sets.add(set_name)
            parameters.update(values)
        components.append(SSPSystemComponent(name=name, fmu=fmu, model_description=md,
                                             parameters=parameters))
    return components, connectors, sets


def _connections(ssd, where, connectors, problems) -> list[SSPConnection]:
    out = []
    for node in ssd.iterfind("ssd:System/ssd:Connections/ssd:Connection", _NS):
        c = SSPConnection(node.get("startElement") or "", node.get("startConnector") or "",
                          node.get("endElement") or "", node.get("endConnector") or "")
        here = f"{where}: {_at(SSD_FILE, node)}: ssd:Connection {c}"
        bad = False
        for element, connector, kind in ((c.start_element, c.start_connector, "output"),
                                         (c.end_element, c.end_connector, "input")):
            if element not in connectors:
                problems.append(f"{here}: no component {element!r}")
                bad = True
            elif connectors[element] is None:
                bad = True
            elif connectors[element].get(connector) != kind:
                problems.append(f"{here}: {element} has no {kind} connector {connector!r}")
                bad = True
        if not bad:
            out.append(c)
    return out


def _read(path, folder, problems: list) -> SSPSystem | None:
    path = Path(path)
    where = str(path)
    try:
        z = zipfile.ZipFile(path)
    except FileNotFoundError:
        problems.append(f"{where}: no such file")
        return None
    except (zipfile.BadZipFile, OSError) as exc:
        problems.append(f"{where}: not an SSP package (not a zip file: {exc})")
        return None
    with z:
        if SSD_FILE not in z.namelist():
            problems.append(f"{where}: has no {SSD_FILE} at its root")
            return None
        ssd = _parse(z, SSD_FILE, where, problems)
        if ssd is None:
            return None
        if ssd.tag != f"{{{NAMESPACES['ssd']}}}SystemStructureDescription":
            problems.append(f"{where}: {SSD_FILE}: the root is not an "
                            "ssd:SystemStructureDescription")
            return None
        version = ssd.get("version") or ""
        if not (version.startswith("1.") or version == "2.0"):
            problems.append(f"{where}: {SSD_FILE}: SSP version {version!r} (1.x and 2.0 are "
                            "read)")
        start, stop, step = _experiment(ssd, where, problems)
        components, connectors, sets = _components(z, ssd, where, folder, problems)
        connections = _connections(ssd, where, connectors, problems)
    if not components and not problems:
        problems.append(f"{where}: {SSD_FILE}: the system has no component")
    if step is None and components:
        steps = {c.model_description.defaultExperiment.stepSize for c in components
                 if c.model_description.defaultExperiment is not None}
        steps.discard(None)
        if len(steps) == 1:
            step = float(steps.pop())
        else:
            problems.append(f"{where}: {SSD_FILE}: no fixed step (osp:FixedStepAlgorithm) "
                            "and the FMUs do not agree on one")
    if len(sets) > 1:
        problems.append(f"{where}: the components' parameter sets have different names "
                        f"({', '.join(sorted(sets))})")
    if problems:
        return None
    return SSPSystem(path=path, version=version, name=ssd.get("name") or "",
                     components=tuple(components), connections=tuple(connections),
                     start_time=start, stop_time=stop, step=float(step),
                     parameter_set=sets.pop() if sets else "")


def ssp_problems(path) -> list[str]:
    """Every problem of the SSP package ``path`` (empty: it is good).

    Parameters
    ----------
    path : path
        The ``.ssp`` file.

    Returns
    -------
    list of str
        The problems, each naming the package member.
    """
    problems: list[str] = []
    with tempfile.TemporaryDirectory(prefix="hpamd_ssp_") as folder:
        _read(path, folder, problems)
    return problems


def read_ssp(path, folder) -> SSPSystem:
    """Extract the SSP package ``path`` into ``folder`` and read it.

    Parameters
    ----------
    path : path
        The ``.ssp`` file.
    folder : path
        An empty folder the caller owns (the FMUs are extracted there).

    Returns
    -------
    SSPSystem
        Its components, connections and default experiment.

    Raises
    ------
    SSPError
        The first problem of :func:`ssp_problems`.
    """
    problems: list[str] = []
    system = _read(path, folder, problems)
    if problems:
        raise SSPError(problems[0])
    return system
