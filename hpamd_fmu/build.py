"""Build the controller and structure FMUs from a design (``hpamd fmu build``).

Each FMU is built by pythonfmu from its template script
(:mod:`hpamd_fmu.controller`, :mod:`hpamd_fmu.structure`), written under a
module name that contains a hash of its content: pythonfmu imports every
FMU's script into the host's one Python process by module name, so two FMUs
with the same script name would silently share code (and start values).

pythonfmu 0.7's model description lacks ``ModelStructure/InitialUnknowns``,
units and round-trip start values; :func:`complete_model_description` adds
them (so that ``fmpy.validation.validate_fmu`` reports no problem), and the
FMU is written completely or not at all.
"""

from __future__ import annotations

import hashlib
import json
import re
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np

from control_design.constants import (
    ACTUATOR_CAPACITY_KGF,
    ACTUATOR_DYNAMIC_STROKE_M,
    DEFAULT_COSIM_DELAY,
    kgf_to_newton,
)
from control_design.files import (
    atomic_file,
    atomic_files,
    output_lock,
    remove_stale_temporaries,
)
from control_design.gain import GainDesign

from . import controller as _controller_template
from . import structure as _structure_template

__all__ = ["BuiltFMUs", "build_fmus", "build_controller_fmu", "build_structure_fmu",
           "complete_model_description", "DEFAULT_FORCE_LIMIT", "DEFAULT_STEP",
           "DEFAULT_DELAY", "CONTROLLER_MODEL", "STRUCTURE_MODEL", "BuildError"]

CONTROLLER_MODEL = "HPAMDController"
STRUCTURE_MODEL = "HPAMDStructure"

#: The MTS 244.11's 1.5 t, in N.
DEFAULT_FORCE_LIMIT: float = kgf_to_newton(ACTUATOR_CAPACITY_KGF)
DEFAULT_STEP: float = 0.001
DEFAULT_DELAY: float = DEFAULT_COSIM_DELAY

#: FMI 2.0 base-unit exponents of the units the FMUs use.
_BASE_UNITS = {
    "m": {"m": 1}, "m/s": {"m": 1, "s": -1}, "m/s2": {"m": 1, "s": -2},
    "N": {"kg": 1, "m": 1, "s": -2}, "N.s/m": {"kg": 1, "s": -1}, "s": {"s": 1},
    "kg": {"kg": 1}, "1": {},
}

#: Largest relative difference allowed between the FMU's plant assembly and
#: control_design's (both do the same floating-point operations: 0 expected).
_PLANT_RTOL = 1e-14


class BuildError(RuntimeError):
    """An FMU could not be built (reported as one line by the CLI)."""


@dataclass(frozen=True)
class BuiltFMUs:
    """Paths of a pair of built FMUs and the values they were built with."""

    controller: Path
    structure: Path
    gain: tuple[float, float]
    sample_period: float
    delay: float
    communication_step: float
    force_limit: float
    alpha: float
    mass: float
    coupling: str
    command_gains: tuple[float, ...] = (0.0,) * 4
    end_stops: bool = False
    stroke_limit: float = ACTUATOR_DYNAMIC_STROKE_M


def complete_model_description(xml_bytes: bytes, units: dict[str, str],
                               exact_starts: dict[str, float] | None = None) -> bytes:
    """Add units, ``InitialUnknowns`` and round-trip start values to a model description.

    Parameters
    ----------
    xml_bytes : bytes
        ``modelDescription.xml`` as written by pythonfmu.
    units : dict
        Variable name -> unit name (one of the keys of ``_BASE_UNITS``).
    exact_starts : dict, optional
        Variable name -> float start value, written with ``repr`` (17
        significant digits, exact) instead of pythonfmu's 16.
    """
    root = ET.fromstring(xml_bytes)
    used = sorted({u for u in units.values()})
    defs = ET.Element("UnitDefinitions")
    for name in used:
        unit = ET.SubElement(defs, "Unit", name=name)
        ET.SubElement(unit, "BaseUnit", {k: str(v) for k, v in _BASE_UNITS[name].items()})
    cosim = root.find("CoSimulation")
    root.insert(list(root).index(cosim) + 1, defs)
    variables = root.find("ModelVariables")
    initial_unknowns = []
    for index, sv in enumerate(variables.findall("ScalarVariable"), 1):
        name = sv.get("name")
        real = sv.find("Real")
        if real is not None and name in units:
            real.set("unit", units[name])
        if real is not None and exact_starts and name in exact_starts:
            real.set("start", _xml_double(exact_starts[name]))
        causality = sv.get("causality", "local")
        initial = sv.get("initial")
        if causality == "output" and initial in (None, "approx", "calculated"):
            initial_unknowns.append(index)
    structure = root.find("ModelStructure")
    if initial_unknowns and structure.find("InitialUnknowns") is None:
        node = ET.SubElement(structure, "InitialUnknowns")
        for index in initial_unknowns:
            # No dependencies attribute: an output's initial value may depend on
            # every input and parameter (FMI 2.0, section 2.2.8).
            ET.SubElement(node, "Unknown", index=str(index))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _xml_double(value) -> str:
    """``repr`` (17 digits, exact) in xs:double's spelling: ``INF``, not ``inf``."""
    value = float(value)
    if np.isinf(value):
        return "INF" if value > 0 else "-INF"
    return repr(value)


def _content_hash(*parts: str) -> str:
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()[:12]


def _replace_build_defaults(source: str, defaults: dict) -> str:
    pattern = re.compile(r"^BUILD_DEFAULTS = .*$", re.MULTILINE)
    if len(pattern.findall(source)) != 1:
        raise BuildError("controller template: expected one BUILD_DEFAULTS line")
    # float("inf") for an unlimited force: repr(inf) is not a Python literal.
    body = ", ".join(f"{k!r}: " + (f"float({str(float(v))!r})" if not np.isfinite(float(v))
                                    else repr(float(v))) for k, v in defaults.items())
    line = "BUILD_DEFAULTS = {" + body + "}  # noqa: E501"
    return pattern.sub(lambda _m: line, source)


def _build_one(script_name: str, source: str, out: Path, units: dict, extra_files=(),
               exact_starts=None, options=None) -> Path:
    from pythonfmu import FmuBuilder

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="hpamd_fmu_build_") as tmp:
        tmp = Path(tmp)
        script = tmp / f"{script_name}.py"
        script.write_text(source, encoding="utf-8")
        files = []
        for name, text in extra_files:
            (tmp / name).write_text(text, encoding="utf-8")
            files.append(tmp / name)
        raw = tmp / "raw.fmu"
        saved_path = list(sys.path)
        try:
            FmuBuilder.build_FMU(script, dest=raw, project_files=files, **(options or {}))
        finally:
            # pythonfmu imports the script into this process and leaves its folder
            # on sys.path; undo both so that loading the FMU later imports the copy
            # inside the FMU.
            sys.path[:] = saved_path
            sys.modules.pop(script_name, None)
        with atomic_file(out) as tmp_out, zipfile.ZipFile(raw) as zin, \
                zipfile.ZipFile(tmp_out, "w", zipfile.ZIP_DEFLATED) as zout:
            for item in zin.infolist():
                data = zin.read(item.filename)
                if item.filename == "modelDescription.xml":
                    data = complete_model_description(data, units, exact_starts)
                zout.writestr(item, data)
    return out


def build_controller_fmu(out, gain, *, sample_period: float, delay: float = DEFAULT_DELAY,
                         communication_step: float = DEFAULT_STEP,
                         force_limit: float = DEFAULT_FORCE_LIMIT,
                         command_gains=()) -> Path:
    """Build ``HPAMDController.fmu`` with the given start values.

    Parameters
    ----------
    out : path
        FMU file to write.
    gain : sequence of 2 floats
        G on [roof_velocity, amd_velocity] (N·s/m).
    sample_period, delay, communication_step : float
        Δt, τ and h (s); checked here as the FMU checks them at initialisation.
    force_limit : float
        Saturation (N).
    command_gains : sequence of float
        K_1.. on the previous commands (delay-aware law), at most 4; the rest 0.
    """
    g = [float(x) for x in np.ravel(gain)]
    if len(g) != 2:
        raise ValueError(f"gain must have 2 entries (roof, AMD velocity), got {len(g)}")
    names = _controller_template.COMMAND_GAINS
    cg = [float(x) for x in np.ravel(command_gains)]
    if len(cg) > len(names):
        raise ValueError(f"command_gains: at most {len(names)}, got {len(cg)}")
    cg += [0.0] * (len(names) - len(cg))
    problems = _controller_template.timing_problems(sample_period, delay, communication_step,
                                                    force_limit, g, cg)
    if problems:
        raise ValueError("; ".join(problems))
    defaults = {"gain_roof_velocity": g[0], "gain_amd_velocity": g[1],
                "sample_period": sample_period, "delay": delay,
                "force_limit": force_limit, "communication_step": communication_step,
                **dict(zip(names, cg, strict=True))}
    template = Path(_controller_template.__file__).read_text(encoding="utf-8")
    source = _replace_build_defaults(template, defaults)
    name = f"hpamd_controller_{_content_hash(source)}"
    return _build_one(name, source, Path(out), _controller_template.UNITS,
                      exact_starts=defaults,
                      options=dict(canGetAndSetFMUstate=True, canSerializeFMUstate=True,
                                   canHandleVariableCommunicationStepSize=False))


def structure_data(model, end_stops: bool = False,
                   stroke_limit: float = ACTUATOR_DYNAMIC_STROKE_M) -> dict:
    """The resource of the structure FMU: frame matrices and the build's plant.

    Every number comes from :class:`control_design.model.HPAMDModel` (its
    frame may be perturbed and carry a centring device: K_a, C_a).
    """
    return {
        "format": 1,
        "build": {"alpha": model.alpha, "mass": model.mass, "coupling": model.coupling,
                  "end_stops": bool(end_stops), "stroke_limit": float(stroke_limit)},
        "Ms": model.Ms.tolist(), "Cs": model.Cs.tolist(), "Ks": model.Ks.tolist(),
        "amd_damping": model.amd_damping, "amd_stiffness": model.amd_stiffness,
        "Ac": model.Ac.tolist(), "Bc": model.Bc.tolist(), "Ec": model.Ec.tolist(),
        "state_names": list(model.state_names),
    }


def check_structure_plant(model) -> None:
    """Raise :class:`BuildError` unless the FMU's plant equals control_design's."""
    data = structure_data(model)
    mats = _structure_template.plant_matrices(data, model.alpha, model.mass, model.coupling)
    for name, ours, ref in zip(("Ac", "Bc", "Ec"), mats, (model.Ac, model.Bc, model.Ec),
                               strict=True):
        scale = max(float(np.max(np.abs(ref))), np.finfo(float).tiny)
        err = float(np.max(np.abs(ours - ref))) / scale
        if err > _PLANT_RTOL:
            raise BuildError(f"structure FMU plant differs from control_design: {name} "
                             f"relative difference {err:.3g}")


def build_structure_fmu(out, model, *, end_stops: bool = False,
                        stroke_limit: float = ACTUATOR_DYNAMIC_STROKE_M) -> Path:
    """Build ``HPAMDStructure.fmu`` for an :class:`~control_design.model.HPAMDModel`.

    ``end_stops``: the piston's end stops at ``±stroke_limit`` (m), the start
    values of the FMU's parameters of the same names.
    """
    if not (np.isfinite(stroke_limit) and stroke_limit > 0):
        raise ValueError(f"stroke_limit must be positive and finite, got {stroke_limit!r}")
    check_structure_plant(model)
    data = json.dumps(structure_data(model, end_stops, stroke_limit))
    template = Path(_structure_template.__file__).read_text(encoding="utf-8")
    name = f"hpamd_structure_{_content_hash(template)}"
    return _build_one(name, template, Path(out), _structure_template.UNITS,
                      extra_files=[(_structure_template.DATA_FILE, data)],
                      exact_starts={"alpha": model.alpha, "mass": model.mass,
                                    "stroke_limit": float(stroke_limit)},
                      options=dict(canGetAndSetFMUstate=True, canSerializeFMUstate=True))


def build_fmus(design: GainDesign, out="fmus", *, delay: float = DEFAULT_DELAY,
               communication_step: float = DEFAULT_STEP,
               force_limit: float = DEFAULT_FORCE_LIMIT, command_gains=(),
               end_stops: bool = False, stroke_limit: float = ACTUATOR_DYNAMIC_STROKE_M,
               structure_model=None) -> BuiltFMUs:
    """Build both FMUs for a design; the design's gains and Δt are the start values.

    Parameters
    ----------
    command_gains : sequence of float
        The delay-aware law's K_i (``control_design.multirate.cosim_law``).
    end_stops, stroke_limit :
        The structure FMU's end stops (see :func:`build_structure_fmu`).
    structure_model : HPAMDModel, optional
        The plant of the structure FMU when it is not the design's (a
        perturbed frame: the controller keeps the nominal gains).

    Returns
    -------
    BuiltFMUs
    """
    if design.gain.shape != (1, 2) or design.feedback != "output":
        raise ValueError("the controller FMU implements output feedback on roof and AMD "
                         "velocity: design with feedback='output' and the default outputs")
    if list(design.outputs) != ["roof_velocity", "amd_velocity"]:
        raise ValueError(f"the controller FMU takes roof_velocity, amd_velocity; the design "
                         f"feeds back {design.outputs}")
    out = Path(out)
    ctrl, struct = out / f"{CONTROLLER_MODEL}.fmu", out / f"{STRUCTURE_MODEL}.fmu"
    plant = design.model if structure_model is None else structure_model
    # The pair is one unit: both FMUs replace the old pair, or neither does, and a
    # concurrent build into the same folder is refused before it starts.
    with output_lock(out):
        # Under the lock, temporaries of these names were left by a killed build.
        remove_stale_temporaries(out, [p.name for p in (ctrl, struct)]
                                 + [f".{p.name}.*.tmp" for p in (ctrl, struct)])
        with atomic_files([ctrl, struct]) as (c_tmp, s_tmp):
            build_controller_fmu(c_tmp, design.gain.ravel(), sample_period=design.dt,
                                 delay=delay, communication_step=communication_step,
                                 force_limit=force_limit, command_gains=command_gains)
            build_structure_fmu(s_tmp, plant, end_stops=end_stops, stroke_limit=stroke_limit)
    g = design.gain.ravel()
    cg = [float(x) for x in np.ravel(command_gains)]
    return BuiltFMUs(controller=ctrl, structure=struct, gain=(float(g[0]), float(g[1])),
                     sample_period=design.dt, delay=float(delay),
                     communication_step=float(communication_step),
                     force_limit=float(force_limit), alpha=design.model.alpha,
                     mass=design.model.mass, coupling=design.model.coupling,
                     command_gains=tuple(cg + [0.0] * (4 - len(cg))),
                     end_stops=bool(end_stops), stroke_limit=float(stroke_limit))
