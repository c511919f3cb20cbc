"""Ecos (``ecospy``), a native C++ co-simulation engine, driven by an SSP description.

:func:`write_ssp` writes the loop as an SSP 1.0 folder: ``SystemStructure.ssd``
with the two FMUs under ``resources/``, their connections, and the
controller's parameters as an SSV parameter set (``initialValues``).  Ecos
loads the FMUs' binaries itself, in C++: no Python runs inside the loop's
FMUs (the native kind).  Its fixed-step algorithm steps every FMU from
``t_j`` and then transfers the outputs (Jacobi, measured: it reproduces
:mod:`control_design.multirate`'s ``"jacobi"`` model to round-off).

``ecospy``'s library needs oneTBB (``libtbb.so.12``), which the ``tbb``
package of PyPI installs into the environment's ``lib/``; it is loaded from
there before ``ecospy`` is imported.
"""

from __future__ import annotations

import ctypes
import shutil
import sys
import tempfile
import time as _time
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np

from ._common import CosimError, CosimResult, LoopWiring, loop_wiring
from .ssp_master import system_result

__all__ = ["run_ecos", "write_ssp", "ecos_available"]

_SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
_SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
_SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
_PARAMETER_SET = "initialValues"


def _load_tbb() -> None:
    for folder in (Path(sys.prefix) / "lib", Path(sys.base_prefix) / "lib"):
        lib = folder / "libtbb.so.12"
        if lib.is_file():
            ctypes.CDLL(str(lib), mode=ctypes.RTLD_GLOBAL)
            return


def ecos_available() -> str | None:
    """None if ecospy can run here, else the reason."""
    try:
        if sys.platform.startswith("linux"):
            _load_tbb()
        import ecospy  # noqa: F401
    except Exception as exc:  # noqa: BLE001 - any import failure is a reason
        return (f"ecospy is not usable here ({exc!r}); pip install "
                "'.[hosts]' in a clone of the hpamd repository")
    return None


def write_ssp(folder, controller_fmu, structure_fmu, controller_values=None,
              wiring: LoopWiring | None = None) -> Path:
    """The loop as an SSP folder (``SystemStructure.ssd``, ``resources/``, ``ssv/``).

    Each controller input is connected from the structure output of the same
    name and each force back (``wiring``, default
    :func:`~hpamd_fmu.hosts._common.loop_wiring` of the FMUs).  The
    structure's ``ground_acceleration`` is left unconnected: the caller sets
    it before each step.

    Parameters
    ----------
    folder : path
        The SSP folder, created if missing.
    controller_fmu, structure_fmu : path
        The controller and structure FMUs.
    controller_values : dict, optional
        Parameters of the controller, in the folder's parameter set.
    wiring : LoopWiring, optional
        Default: from the FMUs' model descriptions.

    Returns
    -------
    Path
        ``folder``.
    """
    wiring = wiring or loop_wiring(controller_fmu, structure_fmu)
    folder = Path(folder)
    (folder / "resources").mkdir(parents=True, exist_ok=True)
    (folder / "ssv").mkdir(exist_ok=True)
    shutil.copy(structure_fmu, folder / "resources" / "HPAMDStructure.fmu")
    shutil.copy(controller_fmu, folder / "resources" / "HPAMDController.fmu")
    ET.register_namespace("ssd", _SSD)
    ET.register_namespace("ssc", _SSC)
    ET.register_namespace("ssv", _SSV)
    root = ET.Element(f"{{{_SSD}}}SystemStructureDescription", name="HPAMDLoop",
                      version="1.0")
    system = ET.SubElement(root, f"{{{_SSD}}}System", name="HPAMDLoop",
                           description="HP-AMD controller and structure")
    elements = ET.SubElement(system, f"{{{_SSD}}}Elements")
    ports = {"structure": ("HPAMDStructure.fmu",
                           [(n, "input") for n in (*wiring.forces, "ground_acceleration")]
                           + [(n, "output") for n in wiring.recorded]),
             "controller": ("HPAMDController.fmu", [(n, "input") for n in wiring.sensors]
                            + [(n, "output") for n in wiring.forces])}
    for name, (source, connectors) in ports.items():
        comp = ET.SubElement(elements, f"{{{_SSD}}}Component", name=name,
                             source=f"resources/{source}")
        conns = ET.SubElement(comp, f"{{{_SSD}}}Connectors")
        for cname, kind in connectors:
            c = ET.SubElement(conns, f"{{{_SSD}}}Connector", name=cname, kind=kind)
            ET.SubElement(c, f"{{{_SSC}}}Real")
        if name == "controller" and controller_values:
            binds = ET.SubElement(comp, f"{{{_SSD}}}ParameterBindings")
            ET.SubElement(binds, f"{{{_SSD}}}ParameterBinding", source="ssv/controller.ssv")
            pset = ET.Element(f"{{{_SSV}}}ParameterSet", version="1.0", name=_PARAMETER_SET)
            params = ET.SubElement(pset, f"{{{_SSV}}}Parameters")
            for pname, value in controller_values.items():
                p = ET.SubElement(params, f"{{{_SSV}}}Parameter", name=pname)
                ET.SubElement(p, f"{{{_SSV}}}Real", value=repr(float(value)))
            ET.ElementTree(pset).write(folder / "ssv" / "controller.ssv", encoding="UTF-8",
                                       xml_declaration=True)
    connections = ET.SubElement(system, f"{{{_SSD}}}Connections")
    for start, sc, end, ec in ([("structure", n, "controller", n) for n in wiring.sensors]
                               + [("controller", n, "structure", n) for n in wiring.forces]):
        ET.SubElement(connections, f"{{{_SSD}}}Connection", startElement=start,
                      startConnector=sc, endElement=end, endConnector=ec)
    ET.indent(root)
    ET.ElementTree(root).write(folder / "SystemStructure.ssd", encoding="UTF-8",
                               xml_declaration=True)
    return folder


def run_ecos(controller_fmu, structure_fmu, ground, step: float,
             controller_values=None) -> CosimResult:
    """Co-simulate from rest with Ecos, from an SSP folder written by :func:`write_ssp`.

    Parameters
    ----------
    controller_fmu, structure_fmu : path
        The controller and structure FMUs.
    ground : array_like, shape (n,)
        ``w_j`` (m/s²) for the steps ``[t_j, t_{j+1})``.
    step : float
        Communication step (s).
    controller_values : dict, optional
        Parameters of the controller (``step`` is set to ``step``).

    Returns
    -------
    CosimResult
        The recorded histories and their peaks.
    """
    reason = ecos_available()
    if reason:
        raise CosimError(reason)
    from ecospy import EcosLib, EcosSimulation

    w = np.asarray(ground, dtype=float)
    if w.ndim != 1 or w.size < 1 or not np.all(np.isfinite(w)):
        raise ValueError("ground must be a finite 1-D array with at least one sample")
    h = float(step)
    n = w.size
    EcosLib.set_log_level("warn")
    values = {"step": h, **(controller_values or {})}
    wiring = loop_wiring(controller_fmu, structure_fmu)
    with tempfile.TemporaryDirectory(prefix="hpamd_ecos_") as tmp:
        ssp = write_ssp(Path(tmp) / "loop", controller_fmu, structure_fmu, values, wiring)
        try:
            sim = EcosSimulation(h, ssp_path=str(ssp))
        except Exception as exc:  # noqa: BLE001 - ecospy raises plain Exception
            raise CosimError(f"ecos could not load the loop: {exc}") from None
        try:
            if not sim.init(parameter_set=_PARAMETER_SET):
                raise CosimError(f"ecos initialisation failed: {EcosLib.get_last_error()}")
            names = [f"structure::{k}" for k in wiring.recorded]
            forces = [f"controller::{k}" for k in wiring.forces]
            out, force, _, wall = _step_loop(
                sim, n, names, forces, [("structure::ground_acceleration", w)])
            sim.terminate()
        finally:
            sim.free()
    outputs = {name: out[:, i].copy() for i, name in enumerate(wiring.recorded)}
    return CosimResult(host="ecos", scheme="jacobi", step=h, time=h * np.arange(n + 1),
                       outputs=outputs, force=force[:, 0].copy() if len(forces) == 1 else force,
                       info={"wall_time_s": wall, "steps": n, "us_per_step": 1e6 * wall / n})


def _step_loop(sim, n: int, names, forces, sets, ground=None):
    """Step an initialised Ecos simulation ``n`` times, recording after each step.

    ``sets``: ``(identifier, values)`` set before each step; ``ground``:
    ``(identifier, before)``, the ground acceleration held over each step,
    read before the step (a component's output at ``t_j``) or after it (an
    input Ecos was given: it reads it back after the step it was used in).
    Returns (outputs, forces, ground, wall time).
    """
    get = sim.get_real
    out = np.zeros((n + 1, len(names)))
    force = np.zeros((n + 1, len(forces)))
    held = np.zeros(n)
    out[0] = [get(k) for k in names]
    force[0] = [get(k) for k in forces]
    wall = _time.perf_counter()
    for j in range(n):
        for name, values in sets:
            sim.set_real(name, float(values[j]))
        if ground is not None and ground[1]:
            held[j] = get(ground[0])
        sim.step(1)
        if ground is not None and not ground[1]:
            held[j] = get(ground[0])
        out[j + 1] = [get(k) for k in names]
        force[j + 1] = [get(k) for k in forces]
    return out, force, held, _time.perf_counter() - wall


def run_ecos_ssp(system, roles, n: int, external: dict) -> CosimResult:
    """Run a read SSP package (:func:`hpamd_fmu.ssp_read.read_ssp`) as Ecos loads it.

    Ecos reads the package file itself (components, connections, the
    parameter set :attr:`~hpamd_fmu.ssp_read.SSPSystem.parameter_set`); the
    values of ``external`` (``(component, input) -> w_j``) are set before
    each step.  See :func:`hpamd_fmu.hosts.ssp_master.run_ssp`.
    """
    reason = ecos_available()
    if reason:
        raise CosimError(reason)
    from ecospy import EcosLib, EcosSimulation

    EcosLib.set_log_level("warn")
    try:
        sim = EcosSimulation(system.step, ssp_path=str(system.path))
    except Exception as exc:  # noqa: BLE001 - ecospy raises plain Exception
        raise CosimError(f"ecos could not load {system.path}: {exc}") from None
    w = roles.wiring
    s, c = roles.structure, roles.controller
    names = [f"{s}::{k}" for k in w.recorded]
    forces = [f"{c}::{k}" for k in w.forces]
    source = f"{roles.ground or s}::ground_acceleration"
    sets = [(f"{comp}::{var}", values) for (comp, var), values in external.items()]
    try:
        if not sim.init(parameter_set=system.parameter_set or None):
            raise CosimError(f"ecos initialisation failed: {EcosLib.get_last_error()}")
        out, force, ground, wall = _step_loop(sim, n, names, forces, sets,
                                              (source, roles.ground is not None))
        sim.terminate()
    finally:
        sim.free()
    outputs = {name: out[:, i].copy() for i, name in enumerate(w.recorded)}
    return system_result("ecos", system, roles, outputs, force, ground, wall)
