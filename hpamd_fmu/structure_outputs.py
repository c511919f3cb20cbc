"""The structure FMU's output map: which states make each of its outputs.

The outputs every structure FMU has (each AMD's sensors, the roof's
displacement and absolute acceleration, each AMD's displacement and stroke,
the storey drifts), then every further state the controller senses, each a
combination of the state ``z = [x; ẋ]`` (:mod:`hpamd_fmu.interface` numbers
them as variables).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from control_design import signals
from control_design.building import AMDSpec

__all__ = ["OutputMap", "output_map", "amd_sensors", "floor_number"]


def floor_number(amd: AMDSpec, n: int) -> int:
    """The paper's floor number (1 = first floor, n = roof) of an AMD's ``floor``.

    Parameters
    ----------
    amd : AMDSpec
        The AMD; its ``floor`` counts from the roof (1 = roof).
    n : int
        Floors.

    Returns
    -------
    int
    """
    return n - amd.floor + 1


def amd_sensors(n: int, amds) -> list[str]:
    """For each AMD its floor's velocity and its own velocity, each name once.

    Parameters
    ----------
    n : int
        Floors.
    amds : sequence of AMDSpec
        The AMDs (their floors).

    Returns
    -------
    list of str
        Names of :mod:`control_design.signals` (the paper's pair: ``roof_velocity``,
        ``amd_velocity``).
    """
    k = len(amds)
    names: list[str] = []
    for j, amd in enumerate(amds, 1):
        for name in (signals.floor_signal("velocity", floor_number(amd, n), n),
                     signals.amd_signal("amd_velocity", j, k)):
            if name not in names:
                names.append(name)
    return names


@dataclass(frozen=True)
class OutputMap:
    """Which states make each output of the structure FMU (:func:`output_map`).

    Attributes
    ----------
    outputs : tuple of str
        The outputs every structure FMU has, in order: each AMD's sensors,
        ``roof_displacement``, ``roof_absolute_acceleration``, each AMD's
        displacement and stroke, ``drift_n`` .. ``drift_1``.
    sensed : tuple of str
        The further states the controller senses, in its order.
    rows : dict of str -> dict of int -> float
        Per output but the accelerations, its coefficients on the states.
    accelerations : dict of str -> int
        Per absolute acceleration, the index of the velocity state it derives.
    n_states : int
        ``2 n_dof``.
    """

    outputs: tuple
    sensed: tuple
    rows: dict
    accelerations: dict
    n_states: int

    def matrix(self, names) -> tuple[np.ndarray, tuple[int, ...]]:
        """``(C, acc)`` of the outputs ``names``: ``y = C z``, ``acc`` as in the interface.

        Parameters
        ----------
        names : sequence of str
            Outputs of :attr:`outputs` and :attr:`sensed`.

        Returns
        -------
        C : ndarray, shape (len(names), n_states)
            Zero rows for the accelerations.
        acc : tuple of int
            Per output, -1 or the velocity state of its absolute acceleration.
        """
        C = np.zeros((len(names), self.n_states))
        for r, name in enumerate(names):
            for col, value in self.rows.get(name, {}).items():
                C[r, col] = value
        return C, tuple(self.accelerations.get(name, -1) for name in names)


def output_map(n: int, amds, sensors=()) -> OutputMap:
    """The structure FMU's outputs as combinations of the state ``z = [x; ẋ]``.

    Parameters
    ----------
    n : int
        Floors.
    amds : sequence of AMDSpec
        The AMDs (their floors).
    sensors : sequence of str
        The controller's sensors: outputs of the structure, or any other state.

    Returns
    -------
    OutputMap

    Raises
    ------
    ValueError
        A sensor that is neither an output nor a state (or is an acceleration),
        naming the ones that can be sensed.
    """
    amds = tuple(amds)
    k = len(amds)
    states = signals.state_names(n, k)
    index = {name: i for i, name in enumerate(states)}

    def floor_index(floor_number: int) -> int:  # displacement of the paper's floor i
        return k + (n - floor_number)

    rows: dict[str, dict[int, float]] = {}
    accelerations: dict[str, int] = {}
    primary: list[str] = []
    for name in amd_sensors(n, amds):
        primary.append(name)
        rows[name] = {index[name]: 1.0}
    primary += ["roof_displacement", "roof_absolute_acceleration"]
    rows["roof_displacement"] = {index["roof_displacement"]: 1.0}
    accelerations["roof_absolute_acceleration"] = index["roof_velocity"]
    for j, amd in enumerate(amds, 1):
        disp = signals.amd_signal("amd_displacement", j, k)
        stroke = signals.amd_signal("amd_stroke", j, k)
        primary += [disp, stroke]
        rows[disp] = {index[disp]: 1.0}
        rows[stroke] = {index[disp]: 1.0, floor_index(floor_number(amd, n)): -1.0}
    for i in range(n, 0, -1):
        name = f"drift_{i}"
        primary.append(name)
        rows[name] = ({floor_index(1): 1.0} if i == 1
                      else {floor_index(i): 1.0, floor_index(i - 1): -1.0})
    unknown = [s for s in sensors if s not in rows and s not in index
               or s in accelerations]
    if unknown:
        known = [s for s in rows if s not in accelerations] + [s for s in states
                                                               if s not in rows]
        raise ValueError(f"outputs: {unknown[0]!r} cannot be sensed; choose from "
                         f"{', '.join(known)}")
    rest = [s for s in sensors if s not in rows]
    for name in rest:
        rows[name] = {index[name]: 1.0}
    return OutputMap(outputs=tuple(primary), sensed=tuple(rest), rows=rows,
                     accelerations=accelerations, n_states=len(states))
