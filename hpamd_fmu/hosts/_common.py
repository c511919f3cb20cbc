"""What every host returns, and the inputs they share."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from control_design import signals
from control_design.metrics import AMD_KEYS, amd_metric_key
from control_design.metrics import history_peaks as peak_metrics

__all__ = ["CosimResult", "CosimError", "RECORDED_OUTPUTS", "HOST_SCHEMES", "LoopWiring",
           "loop_wiring", "wiring_of", "cosim_metrics"]

#: Structure outputs every host records, in this order (the first two feed
#: the controller).
RECORDED_OUTPUTS = ("roof_velocity", "amd_velocity", "roof_displacement",
                    "roof_absolute_acceleration", "amd_displacement", "amd_stroke")

#: Coupling scheme of each host (see control_design.multirate.SCHEMES).
HOST_SCHEMES = {"fmpy": ("jacobi",), "container": ("jacobi", "gauss-seidel"),
                "libcosim": ("jacobi",), "ecos": ("jacobi",)}


class CosimError(RuntimeError):
    """A co-simulation failed: an FMU returned a non-OK status (its log is in the message)."""


@dataclass(frozen=True)
class LoopWiring:
    """The connections of a controller and structure pair, by variable name.

    Attributes
    ----------
    sensors : tuple of str
        The controller's inputs, each fed by the structure output of the same name.
    forces : tuple of str
        The controller's outputs (``actuator_force[_j]``), each driving the
        structure input of the same name.
    recorded : tuple of str
        The structure outputs every host records: the sensors, then those of
        :data:`RECORDED_OUTPUTS` and each AMD's velocity, displacement and
        stroke that the structure has.
    """

    sensors: tuple
    forces: tuple
    recorded: tuple


def wiring_of(controller_md, structure_md, structure_name: str = "the structure") -> LoopWiring:
    """:class:`LoopWiring` of two fmpy model descriptions (controller, structure)."""
    def names(md, causality):
        return [v.name for v in md.modelVariables if v.causality == causality]

    sensors, forces = names(controller_md, "input"), names(controller_md, "output")
    s_in, s_out = names(structure_md, "input"), names(structure_md, "output")
    missing = [n for n in sensors if n not in s_out]
    if missing:
        raise CosimError(f"{structure_name} has no output {missing[0]!r} for the "
                         f"controller's input")
    missing = [n for n in forces if n not in s_in]
    if missing:
        raise CosimError(f"{structure_name} has no input {missing[0]!r} for the "
                         f"controller's output")
    recorded = list(sensors)
    amd = ("amd_velocity", "amd_displacement", "amd_stroke")
    # A structure with yielding storeys: also every drift and storey output.
    storeys = ("drift_", "storey_force_", "ductility_", "hysteretic_energy_") if any(
        n.startswith("storey_force_") for n in s_out) else ()
    for name in [*RECORDED_OUTPUTS, *(n for n in s_out if n.startswith(amd + storeys))]:
        if name in s_out and name not in recorded:
            recorded.append(name)
    return LoopWiring(sensors=tuple(sensors), forces=tuple(forces), recorded=tuple(recorded))


def loop_wiring(controller_fmu, structure_fmu) -> LoopWiring:
    """:class:`LoopWiring` of two FMU files, from their model descriptions."""
    from pathlib import Path

    from fmpy import read_model_description

    return wiring_of(read_model_description(str(controller_fmu)),
                     read_model_description(str(structure_fmu)), Path(structure_fmu).name)


def cosim_metrics(outputs: dict, force, n_amds: int) -> dict:
    """The peaks of a co-simulation's histories, each AMD's keys by :func:`amd_metric_key`.

    Parameters
    ----------
    outputs : dict of str -> ndarray
        ``roof_displacement``, ``roof_absolute_acceleration`` and each AMD's
        ``amd_stroke[_j]`` (names of :mod:`control_design.signals`).
    force : ndarray, shape (T,) or (T, n_amds)
    n_amds : int
    """
    force = np.asarray(force, dtype=float).reshape(len(force), -1)
    metrics: dict = {}
    for j in range(1, n_amds + 1):
        peaks = peak_metrics(outputs["roof_displacement"],
                             outputs["roof_absolute_acceleration"],
                             outputs[signals.amd_signal("amd_stroke", j, n_amds)],
                             force[:, j - 1])
        if j == 1:  # the structure's keys once, first
            metrics.update({key: v for key, v in peaks.items() if key not in AMD_KEYS})
        metrics.update({amd_metric_key(key, j, n_amds): v for key, v in peaks.items()
                        if key in AMD_KEYS})
    return metrics


@dataclass
class CosimResult:
    """Time histories on the communication grid ``t_j = t_0 + j h`` and their peaks.

    Attributes
    ----------
    host, scheme : str
    step : float
        Communication step h (s).
    time : ndarray, shape (n + 1,)
    outputs : dict of str -> ndarray, shape (n + 1,)
        The recorded structure outputs (:attr:`LoopWiring.recorded`) at each
        communication point.
    force : ndarray, shape (n + 1,) or (n + 1, k)
        Controller output at each communication point (the force the
        structure holds over the following step); one column per AMD for
        several.
    metrics : dict
        :func:`cosim_metrics` of the histories (each AMD's keys for several).
    info : dict
        Host-specific details (FMU paths, parameters, timings).
    """

    host: str
    scheme: str
    step: float
    time: np.ndarray
    outputs: dict
    force: np.ndarray
    metrics: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        force = np.asarray(self.force)
        k = 1 if force.ndim == 1 else force.shape[1]
        strokes = [signals.amd_signal("amd_stroke", j, k) for j in range(1, k + 1)]
        if not self.metrics and all(name in self.outputs for name in
                                    ("roof_displacement", "roof_absolute_acceleration",
                                     *strokes)):
            self.metrics = cosim_metrics(self.outputs, force, k)
