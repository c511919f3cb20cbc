"""What every host returns, and the inputs they share."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from control_design import signals
from control_design.histories import TimeHistory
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
    """:class:`LoopWiring` of two fmpy model descriptions (controller, structure).

    Parameters
    ----------
    controller_md, structure_md : fmpy.model_description.ModelDescription
        The controller's and the structure's model descriptions.
    structure_name : str
        The structure's name in error messages (its file or component).

    Returns
    -------
    LoopWiring
        Sensors, forces and the recorded structure outputs, by name.

    Raises
    ------
    CosimError
        If a controller input or output has no structure variable of its name.
    """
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
    """:class:`LoopWiring` of two FMU files, from their model descriptions.

    Parameters
    ----------
    controller_fmu, structure_fmu : path
        The controller and structure FMUs.

    Returns
    -------
    LoopWiring
        As :func:`wiring_of`.
    """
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
        Controller force of each AMD (N).
    n_amds : int
        Number of AMDs.

    Returns
    -------
    dict
        Metric key -> peak (SI units, :func:`control_design.metrics.history_peaks`).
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


#: A state's name (:func:`control_design.signals.state_names`): an AMD's or a floor's
#: displacement or velocity relative to the ground.
_STATE_NAME = re.compile(r"^(?:amd_(?P<amd_q>displacement|velocity)(?:_(?P<j>\d+))?"
                         r"|(?:roof|floor_(?P<floor>\d+))_(?P<floor_q>displacement|velocity))$")


def _state_order(name: str) -> tuple:
    """Sort key of :func:`control_design.signals.state_names`' order: displacements
    before velocities, AMDs before floors, AMD 1 first, the roof first."""
    m = _STATE_NAME.match(name)
    if m["amd_q"]:
        return (m["amd_q"] == "velocity", 0, int(m["j"] or 1))
    return (m["floor_q"] == "velocity", 1, -int(m["floor"]) if m["floor"] else -np.inf)


@dataclass
class CosimResult(TimeHistory):
    """Time histories on the communication grid ``t_j = t_0 + j h`` and their peaks.

    A member of the time-history family (:class:`control_design.histories.TimeHistory`:
    ``time``, ``force``, ``ground``, ``dt``); its FMUs' states are not
    recorded (``state_history`` is None), its recorded outputs are named
    signals.  ``control_design.Response(result)`` is the co-simulation as a
    ``control.TimeResponseData`` with :func:`control_design.simulate`'s names
    (:meth:`named_signals`).

    Attributes
    ----------
    host, scheme : str
    step : float
        Communication step h (s), the grid's ``dt``.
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
    ground : ndarray, shape (n,), optional
        Ground acceleration (m/s²) held over each step (:func:`run_host` and
        the SSP runs record it); None if not known.
    """

    host: str
    scheme: str
    step: float
    time: np.ndarray
    outputs: dict
    force: np.ndarray
    metrics: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)
    ground: np.ndarray | None = None

    def __post_init__(self):
        self.state_history = None  # the FMUs' states are inside them
        self.contact_force = None
        force = np.asarray(self.force)
        k = 1 if force.ndim == 1 else force.shape[1]
        strokes = [signals.amd_signal("amd_stroke", j, k) for j in range(1, k + 1)]
        if not self.metrics and all(name in self.outputs for name in
                                    ("roof_displacement", "roof_absolute_acceleration",
                                     *strokes)):
            self.metrics = cosim_metrics(self.outputs, force, k)

    @property
    def n_amds(self) -> int:
        """The AMDs (one force column each)."""
        return 1 if np.ndim(self.force) == 1 else int(np.shape(self.force)[1])

    def state(self, name: str) -> np.ndarray:
        """A recorded state's history by name (``"roof_velocity"``), in m or m/s.

        Parameters
        ----------
        name : str
            A state name the structure outputs and the host recorded.

        Returns
        -------
        ndarray, shape (n + 1,)
        """
        if _STATE_NAME.match(name) is None or name not in self.outputs:
            known = [s for s in self.outputs if _STATE_NAME.match(s)]
            raise ValueError(f"{name!r} is not a recorded state; recorded: {', '.join(known)}")
        return self.outputs[name]

    def named_signals(self) -> dict:
        """The recorded signals under the names and in the order of ``simulate``'s.

        Outputs: ``roof_displacement``, ``roof_absolute_acceleration``, each
        AMD's ``amd_stroke`` and ``actuator_force`` (the controller's output,
        :attr:`force`), the recorded ``drift_i``; states: the recorded states
        (the sensors, each AMD's displacement, ``roof_displacement``), in the
        order of :func:`control_design.signals.state_names`; input:
        ``ground_acceleration`` held over each step, NaN at the last point
        (no step follows it), when :attr:`ground` is known.  Each row is the
        recorded array itself.

        Returns
        -------
        dict
            As :meth:`control_design.histories.TimeHistory.named_signals`.
        """
        k, rec = self.n_amds, self.outputs
        force = np.asarray(self.force, float).reshape(len(self.time), k)
        names = [n for n in ("roof_displacement", "roof_absolute_acceleration") if n in rec]
        names += [n for j in range(1, k + 1) if (n := signals.amd_signal("amd_stroke", j, k))
                  in rec]
        drifts = sorted((n for n in rec if re.fullmatch(r"drift_\d+", n)),
                        key=lambda n: int(n[len("drift_"):]))
        forces = [signals.amd_signal("actuator_force", j, k) for j in range(1, k + 1)]
        outputs = np.vstack([*(rec[n] for n in names), *force.T, *(rec[n] for n in drifts)])
        states = sorted((n for n in rec if _STATE_NAME.match(n)), key=_state_order)
        inputs = None
        if self.ground is not None:
            inputs = np.full((1, len(self.time)), np.nan)
            inputs[0, :len(self.ground)] = self.ground
        return {"outputs": outputs, "output_labels": names + forces + drifts,
                "states": np.vstack([rec[n] for n in states]) if states else None,
                "state_labels": states, "inputs": inputs,
                "input_labels": [signals.GROUND_ACCELERATION] if inputs is not None else None,
                "title": f"co-simulation ({self.host}, {self.scheme}, h = {self.step:g} s)"}
