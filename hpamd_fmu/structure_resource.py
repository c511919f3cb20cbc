"""The structure FMU's resource entries and the build's checks of its plant.

Written from a :class:`control_design.HPAMDModel` and its FMU interface
(:func:`hpamd_fmu.interface.fmu_interface`): the dimensions and output map,
the parameters' start values, the frame, the AMDs, the build's plant and its
exact hold over the build's step (:mod:`hpamd_fmu.build` writes them into
``resources/hpamd_parameters.txt``).
"""

from __future__ import annotations

import numpy as np

import control_design as cd
from control_design import signals
from control_design.constants import ACTUATOR_DYNAMIC_STROKE_M
from control_design.gain import GainDesign
from control_design.hysteresis import storey_springs

from . import structure as _structure_template
from .interface import fmu_interface, model_amds

__all__ = ["BuildError", "structure_data", "structure_resource", "hysteresis_entries",
           "structure_starts",
           "check_structure_plant", "design_sensors"]

#: Largest relative difference allowed between the FMU's plant assembly and
#: control_design's (both do the same floating-point operations: 0 expected).
_PLANT_RTOL = 1e-14


class BuildError(RuntimeError):
    """An FMU could not be built (reported as one line by the CLI)."""


def _frame(model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M_s, C_s, K_s) of the model's structure (roof first)."""
    if all(hasattr(model, name) for name in ("Ms", "Cs", "Ks")):
        return model.Ms, model.Cs, model.Ks
    building = getattr(model, "building", None)
    if building is not None:
        return building.matrices()
    raise BuildError("the model has neither Ms, Cs, Ks nor a building: the structure FMU "
                     "needs the structure's matrices")


def structure_data(model, end_stops: bool = False,
                   stroke_limit: float = ACTUATOR_DYNAMIC_STROKE_M) -> dict:
    """The structure's matrices, its AMDs and the build's plant, from an HPAMDModel.

    Every number comes from :class:`control_design.HPAMDModel` (its frame may
    be perturbed and its AMDs carry a centring device: K_a, C_a).

    Parameters
    ----------
    model : control_design.HPAMDModel
        The building and its AMDs (SI units).
    end_stops : bool
        Whether the AMDs' strokes end at rigid stops (the parameter's start value).
    stroke_limit : float
        Each AMD's stroke limit, m (the parameter's start value).

    Returns
    -------
    dict
        ``alpha``, ``mass`` (kg), ``coupling``, ``end_stops``, ``stroke_limit``,
        the frame ``Ms``, ``Cs``, ``Ks`` (SI), the AMDs' floors, damping (N s/m)
        and stiffness (N/m), and the plant ``Ac``, ``Bc``, ``Ec``.
    """
    amds = model_amds(model)
    Ms, Cs, Ks = _frame(model)
    return {
        "alpha": [a.alpha for a in amds], "mass": [a.mass for a in amds],
        "coupling": [a.coupling for a in amds], "end_stops": bool(end_stops),
        "stroke_limit": float(stroke_limit), "Ms": Ms, "Cs": Cs, "Ks": Ks,
        "amd_floor": [float(a.floor) for a in amds],
        "amd_damping": [float(a.damping) for a in amds],
        "amd_stiffness": [float(a.stiffness) for a in amds],
        "Ac": model.Ac, "Bc": model.Bc, "Ec": model.Ec,
    }


def structure_resource(model, step: float, end_stops: bool = False,
                       stroke_limit: float = ACTUATOR_DYNAMIC_STROKE_M,
                       interface=None, hysteresis=None) -> dict:
    """Entries of the structure's parameter file.

    The dimensions and output map of the interface (``interface``: an
    :class:`~hpamd_fmu.interface.FMUInterface`, default that of the model
    with its default sensors), the parameters' start values, the frame (to
    assemble the plant for other ``alpha``, ``mass``, ``coupling``), the
    build's plant and its exact hold over ``step``, by
    :func:`control_design.zoh_matrices` (the one of
    :func:`control_design.multirate.multirate_loop`).  With ``hysteresis``
    (:class:`control_design.hysteresis.Hysteresis`) also the storeys' laws
    (:func:`hysteresis_entries`).

    Parameters
    ----------
    model : control_design.HPAMDModel
        The building and its AMDs (SI units).
    step : float
        The FMU's communication step, s (the hold of the build's plant).
    end_stops : bool
        Whether the AMDs' strokes end at rigid stops (the parameter's start value).
    stroke_limit : float
        Each AMD's stroke limit, m (the parameter's start value).
    interface : hpamd_fmu.interface.FMUInterface, optional
        The FMU pair's variables (default: the model's, default sensors).
    hysteresis : control_design.hysteresis.Hysteresis, optional
        The storeys' hysteretic laws (None: a linear building).

    Returns
    -------
    dict
        The parameter file's entries, by name.
    """
    interface = interface or fmu_interface(model, hysteretic=hysteresis is not None)
    si = interface.structure
    data = structure_data(model, end_stops, stroke_limit)
    Ad, BEd = cd.zoh_matrices(model.Ac, np.hstack([model.Bc, model.Ec]), step)
    starts = structure_starts(interface, end_stops, stroke_limit)
    first_parameter = min(v.value_reference for v in si.variables if v.causality == "parameter")
    secondary = sum(1 for v in si.variables
                    if v.causality == "output" and v.value_reference > first_parameter
                    and v.name not in si.storey_outputs)
    storeys = {} if hysteresis is None else hysteresis_entries(model, hysteresis)
    return {"floors": float(si.n_floors), "amds": float(si.n_amds),
            "outputs": float(len(si.outputs)), "secondary_outputs": float(secondary),
            "input_names": list(si.inputs), "output_names": list(si.outputs),
            "variables": [v.name for v in si.variables],
            **{name: (float(v) if isinstance(v, bool) else v) for name, v in starts.items()},
            "build_alpha": data["alpha"], "build_mass": data["mass"],
            "build_coupling": list(data["coupling"]),
            "amd_floor": data["amd_floor"], "amd_damping": data["amd_damping"],
            "amd_stiffness": data["amd_stiffness"],
            "Ms": data["Ms"], "Cs": data["Cs"], "Ks": data["Ks"],
            "Ac": data["Ac"], "Bc": data["Bc"], "Ec": data["Ec"], "step": float(step),
            "Ad": Ad, "BEd": BEd, "output_states": si.output_states,
            "output_accelerations": [float(v) for v in si.output_accelerations],
            **storeys}


def hysteresis_entries(model, hysteresis) -> dict:
    """The hysteretic storeys' entries of the structure's parameter file.

    Storey 1 (the ground storey) first, as the integrators of
    :mod:`control_design.hysteretic_response`: the law, the storey springs
    and drift map of the shear building (``d = T x``, ``K_s = T_sᵀ diag(k)
    T_s``, which the C core checks), yield drifts, post-yield ratios, the
    Bouc-Wen shape and the spectral radius of ``A_c`` (the bilinear
    integrator's yield check margin, ``docs/HYSTERESIS.md``).

    Parameters
    ----------
    model : control_design.HPAMDModel
        The building and its AMDs (SI units).
    hysteresis : control_design.hysteresis.Hysteresis
        The storeys' laws, one storey per floor of the building.

    Returns
    -------
    dict
        The hysteretic entries of the parameter file, by name.

    Raises
    ------
    BuildError
        If the storeys do not match the building, or it is no shear building.
    """
    if hysteresis.n_storeys != model.n_floors:
        raise BuildError(f"hysteresis describes {hysteresis.n_storeys} storeys, the building "
                         f"has {model.n_floors}")
    try:
        springs, T = storey_springs(model)
    except ValueError as exc:
        raise BuildError(str(exc)) from None
    dy, ratio = hysteresis.per_storey()
    return {"hysteresis": hysteresis.model, "storey_stiffness": springs, "drift_map": T,
            "yield_drift": dy, "post_yield_ratio": ratio,
            "bouc_wen": [hysteresis.exponent, hysteresis.beta, hysteresis.gamma],
            "spectral_radius": float(np.max(np.abs(np.linalg.eigvals(model.Ac))))}


def structure_starts(interface, end_stops: bool = False,
                     stroke_limit: float = ACTUATOR_DYNAMIC_STROKE_M) -> dict:
    """The start values of the structure FMU's parameters, in value-reference order.

    Parameters
    ----------
    interface : hpamd_fmu.interface.FMUInterface
        The FMU pair's variables (its structure's AMDs name the parameters).
    end_stops : bool
        Whether the AMDs' strokes end at rigid stops (the parameter's start value).
    stroke_limit : float
        Each AMD's stroke limit, m (the parameter's start value).

    Returns
    -------
    dict
        Each parameter's start value, by variable name.
    """
    si = interface.structure
    starts: dict[str, object] = {}
    for quantity in ("alpha", "mass", "coupling"):
        for j, amd in enumerate(si.amds, 1):
            value = getattr(amd, quantity)
            name = si.amd_parameter(quantity, j)
            starts[name] = value if isinstance(value, str) else float(value)
    starts["end_stops"] = bool(end_stops)
    for j in range(1, si.n_amds + 1):
        starts[si.amd_parameter("stroke_limit", j)] = float(stroke_limit)
    return starts


def check_structure_plant(model) -> None:
    """Raise :class:`BuildError` unless the FMU's plant assembly equals control_design's.

    Parameters
    ----------
    model : control_design.HPAMDModel
        The building and its AMDs (SI units).

    Raises
    ------
    BuildError
        If ``Ac``, ``Bc`` or ``Ec`` differ (relative to their largest entry).
    """
    data = structure_data(model)
    mats = _structure_template.plant_matrices(data, data["alpha"], data["mass"],
                                              data["coupling"])
    for name, ours, ref in zip(("Ac", "Bc", "Ec"), mats, (model.Ac, model.Bc, model.Ec),
                               strict=True):
        scale = max(float(np.max(np.abs(ref))), np.finfo(float).tiny)
        err = float(np.max(np.abs(ours - ref))) / scale
        if err > _PLANT_RTOL:
            raise BuildError(f"structure FMU plant differs from control_design: {name} "
                             f"relative difference {err:.3g}")


def design_sensors(design: GainDesign) -> list[str]:
    """The design's sensors in the names of :mod:`control_design.signals`.

    Output feedback: its outputs (aliases of states by their state name);
    state feedback: every state.

    Parameters
    ----------
    design : control_design.gain.GainDesign
        The gain design (its model, feedback kind and outputs).

    Returns
    -------
    list of str
        The sensor names, in the gain's column order.
    """
    model = design.model
    n_amds = len(model_amds(model))
    names = signals.state_names(int(np.shape(model.Ac)[0]) // 2 - n_amds, n_amds)
    if design.feedback != "output":
        return names
    sensors = []
    for name in design.outputs:
        if name in names:
            sensors.append(name)
        else:
            sensors.append(names[model.state_index(name)])
    return sensors
