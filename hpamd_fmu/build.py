"""Build the controller and structure FMUs from a design (``hpamd fmu build``).

Two kinds of FMU with the same variables, units, start values and model
structure (:mod:`hpamd_fmu.variables`, one writer:
:func:`hpamd_fmu.model_description.model_description`):

* ``"native"`` (the default): the C core and FMI 2.0 layer of
  ``hpamd_fmu/c``, compiled for every platform by :mod:`hpamd_fmu.native`;
  no Python in the host;
* ``"python"``: pythonfmu slaves (:mod:`hpamd_fmu.controller`,
  :mod:`hpamd_fmu.structure`), which run inside the host's Python.

Parameters reach both kinds through ``resources/hpamd_parameters.txt``
(:mod:`hpamd_fmu.resource`), written here: the scripts and binaries are the
same for every design.  A pythonfmu script is shipped under a module name
that contains a hash of its content: pythonfmu imports every FMU's script
into the host's one Python process by module name, so two toolbox versions'
scripts must not share a name.

The GUID is a hash of the build inputs (model, kind, parameter file, code):
the same inputs give the same GUID.  Every FMU is written completely or not
at all.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from control_design.constants import ACTUATOR_DYNAMIC_STROKE_M, DEFAULT_COSIM_DELAY
from control_design.files import (
    atomic_files,
    check_replaceable_file,
    output_lock,
    record_owned,
    remove_stale_temporaries,
)
from control_design.gain import GainDesign
from control_design.hysteresis import Hysteresis
from control_design.perturb import evaluate_on

from . import controller as _controller_template
from . import controller_law as _controller_law
from . import stability as _stability
from . import structure as _structure_template
from .fmu_archive import content_hash, stable_guid
from .ground_motion import controller_stop_time, default_stop
from .interface import (
    MAX_COMMAND_DELAYS,
    FMUInterface,
    controller_interface,
    fmu_interface,
    model_amds,
)
from .model_fmu import build_model_fmu, controller_script
from .structure_resource import (
    BuildError,
    check_structure_plant,
    design_sensors,
    structure_data,
    structure_resource,
    structure_starts,
)
from .variables import PAPER_INTERFACE

__all__ = ["BuiltFMUs", "build_fmus", "FMUBuildOptions", "build_controller_fmu",
           "build_structure_fmu", "build_model_fmu", "DEFAULT_FORCE_LIMIT", "DEFAULT_STEP",
           "DEFAULT_DELAY", "DEFAULT_KIND", "KINDS", "CONTROLLER_MODEL", "STRUCTURE_MODEL",
           "BuildError", "structure_data", "structure_resource", "structure_starts",
           "check_structure_plant", "stable_guid", "design_sensors",
           "check_hysteretic_structure"]

CONTROLLER_MODEL = "HPAMDController"
STRUCTURE_MODEL = "HPAMDStructure"

#: No saturation, as ``hpamd fmu build`` without ``--force-limit`` or ``--limits``
#: (the MTS 244.11's 1.5 t is ``control_design.constants.ACTUATOR_CAPACITY_N``).
DEFAULT_FORCE_LIMIT: float = math.inf
DEFAULT_STEP: float = 0.001
DEFAULT_DELAY: float = DEFAULT_COSIM_DELAY

#: The kinds of FMU, the default first (docs/FMU.md, "Which kind").
KINDS = ("native", "python")
DEFAULT_KIND = "native"


@dataclass(frozen=True)
class BuiltFMUs:
    """Paths of a pair of built FMUs and the values they were built with.

    Attributes
    ----------
    controller, structure : pathlib.Path
        The controller's and the structure's FMU.
    gain : tuple of float
        G, forces x sensors, row by row (N·s/m on velocities, N/m on displacements).
    dt, delay, step : float
        The controller's sampling period Δt, delay τ and the communication step h (s).
    force_limit : float or tuple of float
        Saturation (N), one per force when they differ (inf: none).
    alpha, mass, coupling : float, float, str
        The first AMD's stroke amplification, mass (kg) and coupling.
    command_gains : tuple of float
        The delay-aware law's K_1..K_4, k x k each, zeros beyond those given.
    end_stops, stroke_limit : bool, float
        The structure's end stops and their stroke (m).
    kind : {"native", "python"}
        The FMUs' kind.
    notes : tuple of str
        What the native build has to say (a platform's shipped binary used).
    fmi_version : {2, 3}
        FMI 2.0 or 3.0.
    sensors : tuple of str
        The controller's inputs.
    n_floors, n_amds : int
        The building's floors and AMDs.
    stability : tuple of hpamd_fmu.stability.StabilityRow
        The closed loop's stability at every step the controller FMU knows.
    """

    controller: Path
    structure: Path
    gain: tuple[float, ...]
    dt: float
    delay: float
    step: float
    force_limit: float
    alpha: float
    mass: float
    coupling: str
    command_gains: tuple[float, ...] = (0.0,) * 4
    end_stops: bool = False
    stroke_limit: float = ACTUATOR_DYNAMIC_STROKE_M
    kind: str = DEFAULT_KIND
    notes: tuple[str, ...] = field(default=())
    fmi_version: int = 2
    sensors: tuple[str, ...] = ("roof_velocity", "amd_velocity")
    n_floors: int = 5
    n_amds: int = 1
    stability: tuple = ()


def _check_kind(kind: str, fmi_version: int = 2) -> None:
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {', '.join(KINDS)}, got {kind!r}")
    if fmi_version not in (2, 3):
        raise ValueError(f"fmi_version must be 2 or 3, got {fmi_version!r}")


def build_controller_fmu(out, gain, *, dt: float, delay: float = DEFAULT_DELAY,
                         step: float = DEFAULT_STEP,
                         force_limit: float = DEFAULT_FORCE_LIMIT,
                         command_gains=(), kind: str = DEFAULT_KIND,
                         platforms=None, fmi_version: int = 2, sensors=None) -> Path:
    """Build ``HPAMDController.fmu`` with the given start values.

    Parameters
    ----------
    out : path
        FMU file to write.
    gain : array_like, shape (k, r) (or r values for one force)
        G on the sensors (N·s/m on velocities, N/m on displacements).
    sensors : sequence of str, optional
        The r inputs (default ``roof_velocity``, ``amd_velocity``).
    dt, delay, step : float
        Δt, τ and h (s); checked here as the FMU checks them at initialisation.
    force_limit : float or sequence of k floats
        Saturation (N).
    command_gains : array_like, shape (d, k, k) (or d values for one force)
        K_1.. on the previous commands (delay-aware law), at most 4; the rest 0.
    kind : {"native", "python"}
    platforms : sequence of str, optional
        Native kind: FMI binary folders (default: every one of
        :data:`hpamd_fmu.native.PLATFORMS`, or ``PLATFORMS_FMI3``).
    fmi_version : {2, 3}
        FMI 2.0 or 3.0 (the python kind of FMI 3.0 is written by pythonfmu3).

    Returns
    -------
    pathlib.Path
        ``out``, the FMU written.
    """
    sensors = ("roof_velocity", "amd_velocity") if sensors is None else tuple(sensors)
    k = int(np.size(gain)) // len(sensors)
    interface = controller_interface(sensors, max(k, 1))
    return _controller(out, gain, dt=dt, delay=delay,
                       step=step, force_limit=force_limit,
                       command_gains=command_gains, kind=kind, platforms=platforms,
                       fmi_version=fmi_version, interface=interface)[0]


def _controller(out, gain, *, dt, delay, step, force_limit, command_gains, kind, platforms,
                fmi_version=2, interface=None, stop_time=None, stability=()):
    """``interface``: a :class:`~hpamd_fmu.interface.FMUInterface` or
    :class:`~hpamd_fmu.interface.ControllerInterface` (default the paper's);
    ``stability``: the rows of :func:`hpamd_fmu.stability.stability_table`
    shipped in the resource file (none: the FMU cannot warn)."""
    _check_kind(kind, fmi_version)
    if interface is None:
        interface = PAPER_INTERFACE
    if not isinstance(interface, FMUInterface):
        interface = FMUInterface(structure=PAPER_INTERFACE.structure, controller=interface)
    ci = interface.controller
    k, r = len(ci.forces), len(ci.sensors)
    g = [float(x) for x in np.ravel(gain)]
    if len(g) != k * r:
        raise ValueError(f"gain must have {k} x {r} entries (forces x sensors "
                         f"{', '.join(ci.sensors)}), got {len(g)}")
    cg = np.asarray(command_gains, dtype=float)
    if cg.size and cg.ndim == 1 and k == 1:
        cg = cg.reshape(-1, 1, 1)
    if cg.size == 0:
        cg = np.zeros((0, k, k))
    if cg.ndim != 3 or cg.shape[1:] != (k, k):
        raise ValueError(f"command_gains must be {k} x {k} per delay, got shape {cg.shape}")
    if cg.shape[0] > MAX_COMMAND_DELAYS:
        raise ValueError(f"command_gains: at most {MAX_COMMAND_DELAYS}, got {cg.shape[0]}")
    cg = np.concatenate([cg, np.zeros((MAX_COMMAND_DELAYS - cg.shape[0], k, k))])
    limits = [float(x) for x in np.broadcast_to(np.asarray(force_limit, dtype=float), (k,))]
    gain_names = [n for row in ci.gains for n in row]
    cg_names = [n for d in ci.command_gains for row in d for n in row]
    problems = _controller_law.timing_problems(
        dt, delay, step, limits if k > 1 else limits[0], g, list(cg.ravel()),
        names={"gains": gain_names, "force_limits": list(ci.force_limits),
               "command_gains": cg_names})
    if problems:
        raise ValueError("; ".join(problems))
    starts = {**dict(zip(gain_names, g, strict=True)),
              **dict(zip(ci.force_limits, limits, strict=True)),
              **dict(zip(cg_names, (float(x) for x in cg.ravel()), strict=True)),
              "dt": float(dt), "delay": float(delay), "step": float(step)}
    assert tuple(starts) == ci.parameters
    entries = {"sensors": float(r), "forces": float(k), "input_names": list(ci.sensors),
               "output_names": list(ci.forces), "parameter_names": list(ci.parameters),
               "variables": [v.name for v in ci.variables], **starts,
               **(_stability.resource_entries(list(stability)) if stability else {})}
    script = None
    options = dict(canGetAndSetFMUstate=True, canSerializeFMUstate=True)
    if kind == "python" and fmi_version == 3:
        from . import controller3

        script = controller_script("hpamd_controller3", controller3.__file__)
        options = dict(canGetAndSetFMUState=True, canSerializeFMUState=True)
    elif kind == "python":
        script = controller_script("hpamd_controller", _controller_template.__file__)
    return build_model_fmu(CONTROLLER_MODEL, kind, Path(out), starts, entries, step,
                           python_script=script, platforms=platforms, python_options=options,
                           fmi_version=fmi_version, interface=interface,
                           stop_time=stop_time and controller_stop_time(stop_time, step, dt))


def build_structure_fmu(out, model, *, step: float = DEFAULT_STEP,
                        end_stops: bool = False,
                        stroke_limit: float = ACTUATOR_DYNAMIC_STROKE_M,
                        kind: str = DEFAULT_KIND, platforms=None,
                        fmi_version: int = 2, outputs=None, hysteresis=None) -> Path:
    """Build ``HPAMDStructure.fmu`` for an :class:`~control_design.HPAMDModel`.

    Parameters
    ----------
    out : path
        FMU file to write.
    model : HPAMDModel
        The structure: any number of floors and AMDs.
    step : float
        The build's step h (s), the DefaultExperiment's; its hold is shipped,
        the FMU computes those of other steps.
    end_stops, stroke_limit : bool, float
        The piston's end stops at ``±stroke_limit`` (m), the start values of
        the FMU's parameters of the same names (one AMD).
    kind : {"native", "python"}
    platforms : sequence of str, optional
        Native kind: FMI binary folders (default every one).
    fmi_version : {2, 3}
        FMI 2.0 or 3.0 (native only for 3.0).
    outputs : sequence of str, optional
        The signals a controller senses (default
        :func:`~hpamd_fmu.interface.default_sensors`).
    hysteresis : Hysteresis, optional
        Yielding storeys (native only; see :class:`FMUBuildOptions`).

    Returns
    -------
    pathlib.Path
        ``out``, the FMU written.
    """
    return _structure(out, model, step=step,
                      end_stops=end_stops, stroke_limit=stroke_limit, kind=kind,
                      platforms=platforms, fmi_version=fmi_version,
                      interface=fmu_interface(model, outputs, hysteretic=hysteresis is not None),
                      hysteresis=hysteresis)[0]


def check_hysteretic_structure(hysteresis, kind: str, end_stops: bool) -> None:
    """Raise :class:`BuildError` unless a structure FMU of ``kind`` can carry ``hysteresis``.

    Parameters
    ----------
    hysteresis : Hysteresis or None
        Yielding storeys (:class:`control_design.hysteresis.Hysteresis`); None: linear.
    kind : {"native", "python"}
        The structure FMU's kind (the pythonfmu structure is linear).
    end_stops : bool
        Whether the structure has end stops (not modelled with yielding storeys).

    Raises
    ------
    ValueError
        If ``hysteresis`` is neither None nor a ``Hysteresis``.
    BuildError
        If the FMU cannot carry it.
    """
    if hysteresis is None:
        return
    if not isinstance(hysteresis, Hysteresis):
        raise ValueError("hysteresis must be a control_design.hysteresis.Hysteresis or None")
    if kind == "python":
        raise BuildError("a structure with hysteretic storeys is a native FMU only (the "
                         "pythonfmu structure is linear): build it with kind='native'")
    if end_stops:
        raise BuildError("end_stops are not modelled for a structure with hysteretic storeys")


def _structure(out, model, *, step, end_stops, stroke_limit, kind, platforms,
               fmi_version=2, interface=None, stop_time=None, hysteresis=None):
    _check_kind(kind, fmi_version)
    check_hysteretic_structure(hysteresis, kind, end_stops)
    if kind == "python" and fmi_version == 3:
        raise ValueError("FMI 3.0 structure FMUs are native only (the python kind of FMI "
                         "3.0 is the controller): build it with kind='native'")
    if not (np.isfinite(stroke_limit) and stroke_limit > 0):
        raise ValueError(f"stroke_limit must be positive and finite, got {stroke_limit!r}")
    if not (np.isfinite(step) and step > 0):
        raise ValueError(f"step must be positive and finite, got "
                         f"{step!r}")
    interface = interface or fmu_interface(model, hysteretic=hysteresis is not None)
    if end_stops and interface.structure.n_amds != 1:
        raise ValueError(f"end_stops are modelled for one AMD, the model has "
                         f"{interface.structure.n_amds}")
    check_structure_plant(model)
    entries = structure_resource(model, step, end_stops, stroke_limit, interface, hysteresis)
    starts = structure_starts(interface, end_stops, stroke_limit)
    script = None
    if kind == "python":
        source = Path(_structure_template.__file__).read_text(encoding="utf-8")
        script = (f"hpamd_structure_{content_hash(source)}", source, {})
    return build_model_fmu(STRUCTURE_MODEL, kind, Path(out), starts, entries, step,
                           python_script=script, platforms=platforms,
                           python_options=dict(canGetAndSetFMUstate=True,
                                               canSerializeFMUstate=True),
                           fmi_version=fmi_version, interface=interface, stop_time=stop_time)


@dataclass(frozen=True)
class FMUBuildOptions:
    """How :func:`build_fmus` builds the pair (everything but the design and folder).

    Attributes
    ----------
    delay, step, force_limit : float
        The controller's delay τ (s), the co-simulation step h (s), saturation (N).
    command_gains : sequence of float
        The delay-aware law's K_i (``control_design.multirate.cosim_law``).
    end_stops, stroke_limit :
        The structure FMU's end stops (see :func:`build_structure_fmu`).
    structure_model : HPAMDModel, optional
        The structure FMU's plant when not the design's (a perturbed frame).
    kind : {"native", "python"}
        Native C FMUs (default) or pythonfmu FMUs.
    platforms : sequence of str, optional
        Native kind: the binary folders to build (default all).
    fmi_version : {2, 3}
        FMI 2.0 or 3.0 (with ``kind="python"``: the pythonfmu3 controller, native structure).
    stop_time : float, optional
        DefaultExperiment stop time (s), default El Centro's duration (see ``ground_motion``).
    hysteresis : Hysteresis, optional
        Yielding storeys (:class:`control_design.hysteresis.Hysteresis`, a
        shear building): the native structure FMU steps the hysteretic
        integrators of :mod:`control_design.hysteretic_response` and also
        outputs each storey's force and ductility (docs/FMU.md).
    """

    delay: float = DEFAULT_DELAY
    step: float = DEFAULT_STEP
    force_limit: float = DEFAULT_FORCE_LIMIT
    command_gains: Sequence[float] = ()
    end_stops: bool = False
    stroke_limit: float = ACTUATOR_DYNAMIC_STROKE_M
    structure_model: object = None
    kind: str = DEFAULT_KIND
    platforms: Sequence[str] | None = None
    fmi_version: int = 2
    stop_time: float | None = None
    hysteresis: object = None


_BUILD_OPTION_NAMES = frozenset(f.name for f in fields(FMUBuildOptions))


def build_fmus(design: GainDesign, out="fmus", options: FMUBuildOptions | None = None,
               **changes) -> BuiltFMUs:
    """Build both FMUs for a design; the design's gains and Δt are the start values.

    Parameters
    ----------
    design : GainDesign
    out : path
        The folder of ``HPAMDController.fmu`` and ``HPAMDStructure.fmu``.
    options : FMUBuildOptions, optional
        Default :class:`FMUBuildOptions`.
    **changes
        Fields of :class:`FMUBuildOptions` given by name (``delay=0.002``,
        ``kind="python"``, ...), applied over ``options``.

    Returns
    -------
    BuiltFMUs
    """
    unknown = sorted(set(changes) - _BUILD_OPTION_NAMES)
    if unknown:
        raise TypeError(f"build_fmus() got an unexpected keyword argument {unknown[0]!r}")
    opts = replace(options if options is not None else FMUBuildOptions(), **changes)
    (delay, step, force_limit, command_gains, end_stops, stroke_limit, structure_model, kind,
     platforms, fmi_version, stop_time, hysteresis) = (getattr(opts, f.name)
                                                       for f in fields(opts))
    sensors = design_sensors(design)
    out = Path(out)
    ctrl, struct = out / f"{CONTROLLER_MODEL}.fmu", out / f"{STRUCTURE_MODEL}.fmu"
    plant = design.model if structure_model is None else structure_model
    # FMI 3.0's python kind has the pythonfmu3 controller and the native structure.
    check_hysteretic_structure(hysteresis, "native" if fmi_version == 3 else kind, end_stops)
    interface = fmu_interface(plant, sensors, hysteretic=hysteresis is not None)
    k = interface.structure.n_amds
    if design.gain.shape != (k, len(sensors)):
        raise ValueError(f"the design's gain is {design.gain.shape[0]} x "
                         f"{design.gain.shape[1]}, the FMUs take {k} forces x "
                         f"{len(sensors)} sensors")
    struct_kind = "native" if fmi_version == 3 else kind
    loop = design if structure_model is None else evaluate_on(design, structure_model)
    stability = _stability.stability_table(loop, delay, step, command_gains)  # the pair's loop
    # The pair is one unit: both FMUs replace the old pair, or neither does, and a
    # concurrent build into the same folder is refused before it starts.
    with output_lock(out):
        # Under the lock, temporaries of these names were left by a killed build.
        remove_stale_temporaries(out, [p.name for p in (ctrl, struct)]
                                 + [f".{p.name}.*.tmp" for p in (ctrl, struct)])
        # Only a pair an earlier build wrote is replaced; other files here are left alone.
        for path in (ctrl, struct):
            check_replaceable_file(path)
        with atomic_files([ctrl, struct]) as (c_tmp, s_tmp):
            _, notes_c = _controller(c_tmp, design.gain, dt=design.dt,
                                     delay=delay, step=step,
                                     force_limit=force_limit, command_gains=command_gains,
                                     kind=kind, platforms=platforms, fmi_version=fmi_version,
                                     interface=interface, stability=stability,
                                     stop_time=default_stop(stop_time))
            _, notes_s = _structure(s_tmp, plant, step=step,
                                    end_stops=end_stops, stroke_limit=stroke_limit,
                                    kind=struct_kind, platforms=platforms,
                                    fmi_version=fmi_version, interface=interface,
                                    stop_time=default_stop(stop_time), hysteresis=hysteresis)
        record_owned(out, [ctrl.name, struct.name])
    g = design.gain
    cg = [float(x) for x in np.ravel(command_gains)]
    first = model_amds(design.model)[0]
    limits = np.ravel(np.asarray(force_limit, dtype=float))
    return BuiltFMUs(controller=ctrl, structure=struct,
                     gain=tuple(float(x) for x in g.ravel()),
                     dt=design.dt, delay=float(delay),
                     step=float(step),
                     force_limit=float(limits[0]) if limits.size == 1 else tuple(limits),
                     alpha=first.alpha, mass=first.mass, coupling=first.coupling,
                     command_gains=tuple(cg + [0.0] * (4 * k * k - len(cg))),
                     end_stops=bool(end_stops), stroke_limit=float(stroke_limit), kind=kind,
                     notes=tuple(dict.fromkeys(notes_c + notes_s)), fmi_version=fmi_version,
                     sensors=tuple(sensors), n_floors=interface.structure.n_floors,
                     n_amds=k, stability=tuple(stability))
