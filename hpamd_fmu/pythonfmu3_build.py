"""The pythonfmu3 step of an FMI 3.0 python-kind build (:mod:`hpamd_fmu.build`).

pythonfmu3 packs the controller script (:mod:`hpamd_fmu.controller3`) with
its C++ wrapper; the build keeps its files but replaces its model description
with the toolbox's (:func:`hpamd_fmu.model_description3.model_description_fmi3`),
after checking that the script registered the same variables.
"""

from __future__ import annotations

from pathlib import Path
from xml.etree import ElementTree as ET

from .model_description3 import time_value_reference
from .pythonfmu_build import script_fmu_files
from .variables import variables_of

__all__ = ["pythonfmu3_files", "pythonfmu3_variable_problems"]


def pythonfmu3_files(script, resource: str, options: dict) -> dict[str, bytes]:
    """The files of the FMU pythonfmu3 builds from ``script`` and ``resource``.

    Parameters
    ----------
    script : tuple
        (module name, source, {module name: source} shipped beside it).
    resource : str
        The parameter file's text (:mod:`hpamd_fmu.resource`), shipped as a
        project file.
    options : dict
        Keyword arguments of pythonfmu3's ``FmuBuilder.build_FMU``.

    Returns
    -------
    dict
        Name in the FMU -> bytes.
    """
    from pythonfmu3 import FmuBuilder

    def build(path: Path, project_files: list, folder: Path) -> Path:
        # pythonfmu3 writes <modelIdentifier>.fmu into the folder `dest`.
        return Path(FmuBuilder.build_FMU(path, dest=folder / "raw",
                                         project_files=project_files, **options))

    return script_fmu_files(script, resource, build)


def pythonfmu3_variable_problems(model: str, xml: bytes, interface=None) -> list[str]:
    """Whether pythonfmu3's description lists the variables of
    :mod:`hpamd_fmu.variables` in order, then ``time``.

    Parameters
    ----------
    model : str
        ``"HPAMDController"`` or ``"HPAMDStructure"``.
    xml : bytes
        The ``modelDescription.xml`` pythonfmu3 wrote.
    interface : FMUInterface, optional
        The pair's variables (:func:`hpamd_fmu.interface.fmu_interface`);
        default the paper's.

    Returns
    -------
    list of str
        The problems (empty: none).
    """
    mv = ET.fromstring(xml).find("ModelVariables")
    got = [(v.get("name"), int(v.get("valueReference")), v.get("causality")) for v in mv]
    want = [(v.name, v.value_reference, v.causality) for v in variables_of(model, interface)]
    want.append(("time", time_value_reference(model, interface), "independent"))
    if got != want:
        return [f"{model}: the pythonfmu3 script's variables differ from "
                f"hpamd_fmu.variables: {got} != {want}"]
    return []
