"""The ground motion an FMU set plays: its samples and its duration.

``HPAMDGroundMotion`` plays a record as ``hpamd cosim`` feeds it: the record
(after ``--pga`` and ``--time-scale``) resampled on the communication grid
by :func:`control_design.records.resample`, each sample ``w_j`` the output
at ``t_j`` and held over ``[t_j, t_{j+1})``.  The FMUs of a set declare
the record's duration as their ``DefaultExperiment`` stop time
(:func:`record_stop_time`), so that a tool run with its defaults covers the
earthquake; the controller's is shorter where a tool's default step would
not divide its Δt (:func:`controller_stop_time`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from control_design.files import check_replaceable_file, output_lock, record_owned
from control_design.records import load_record, resample

from . import variable_table

__all__ = ["GROUND_MODEL", "GROUND_FMU", "GROUND_INTERFACE", "GroundInterface", "MAX_SAMPLES",
           "ground_samples", "record_stop_time", "default_stop", "controller_stop_time",
           "FMPY_MAX_INTERVALS", "build_ground_motion_fmu"]

GROUND_MODEL = "HPAMDGroundMotion"
GROUND_FMU = f"{GROUND_MODEL}.fmu"
#: Samples the C core holds (hpamd_ground_motion.c): 262 s at a step of 1 ms.
MAX_SAMPLES = 262144


@dataclass(frozen=True)
class GroundInterface:
    """The ground-motion FMU's variables (the same for every build).

    Attributes
    ----------
    variables : tuple of Variable
        ``ground_acceleration`` (output, m/s²) and ``scale`` (parameter), in
        value-reference order.
    """

    variables: tuple


def _ground_interface() -> GroundInterface:
    # The value references, types, causalities and variabilities are the table's.
    return GroundInterface(variables=tuple(variable_table.numbered(GROUND_MODEL, {"samples": 2}, {
        "OUTPUT": [("ground_acceleration", "ground acceleration of the record (times scale), "
                    "each sample held over its communication step; 0 after the record",
                    "m/s2")],
        "SCALE": [("scale", "factor on the record's accelerations (1: the record as built)",
                   "1")]})))


GROUND_INTERFACE = _ground_interface()


def ground_samples(record, step: float) -> np.ndarray:
    """``w_0 .. w_n`` of ``record`` on the grid ``t_j = j·step`` (``n`` steps of ``hpamd cosim``).

    Parameters
    ----------
    record : GroundMotion
        Scaled and time-scaled as the user asked.
    step : float
        The communication step (s).

    Returns
    -------
    ndarray, shape (n + 1,)
        Ground acceleration (m/s²) at each grid point.
    """
    return np.asarray(resample(record, step).accel, dtype=float)


def default_stop(stop_time: float | None) -> float:
    """``stop_time``, or El Centro's duration (the default record) if it is None.

    Parameters
    ----------
    stop_time : float or None
        The stop time asked for (s).

    Returns
    -------
    float
        The stop time (s).
    """
    return record_stop_time() if stop_time is None else float(stop_time)


def record_stop_time(record=None) -> float:
    """The record's duration (s): the ``DefaultExperiment`` stop time of a set's FMUs.

    Parameters
    ----------
    record : GroundMotion, optional
        Default El Centro, the default record of every command.

    Returns
    -------
    float
        The duration (s).
    """
    if record is None:
        record = load_record("elcentro")
    return float(record.duration)


#: fmpy's ``simulate_fmu`` doubles the DefaultExperiment step until a run
#: has at most this many communication intervals (fmpy 0.3, ``simulation.py``).
FMPY_MAX_INTERVALS = 1000


def controller_stop_time(stop_time: float, step: float, dt: float) -> float:
    """The controller's ``DefaultExperiment`` stop time: ``stop_time`` or less.

    The controller refuses a step that does not divide Δt, and a tool run
    with its defaults takes its step from the stop time (fmpy doubles the
    build's step ``h`` until at most :data:`FMPY_MAX_INTERVALS` intervals
    remain), so the stop time is at most the longest run whose doubled step
    still divides Δt: ``1000 · h · 2^k`` with ``2^k`` the largest power of
    two dividing ``Δt / h`` (2 s for h = 1 ms and Δt = 10 ms).

    Parameters
    ----------
    stop_time : float
        The record's duration (s).
    step : float
        The build's communication step h (s).
    dt : float
        The controller's sample period Δt (s).

    Returns
    -------
    float
        The stop time (s).
    """
    n = max(1, round(dt / step))
    return min(float(stop_time), FMPY_MAX_INTERVALS * step * (n & -n))


def build_ground_motion_fmu(folder, samples, *, step: float, stop_time: float,
                            fmi_version: int = 2, platforms=None) -> Path:
    """Build ``folder/HPAMDGroundMotion.fmu`` playing ``samples`` on the grid of ``step``.

    Parameters
    ----------
    folder : path
        Written into (the FMU replaces only an FMU the toolbox wrote there).
    samples : array_like, shape (n + 1,)
        ``w_0 .. w_n`` (m/s²), :func:`ground_samples` of the record.
    step : float
        The grid's step (s), the ``DefaultExperiment`` step.
    stop_time : float
        The record's duration (s), the ``DefaultExperiment`` stop time.
    fmi_version : {2, 3}
    platforms : sequence of str, optional
        Binary folders (default every platform).

    Returns
    -------
    Path
        The FMU written.

    Raises
    ------
    BuildError
        More than :data:`MAX_SAMPLES` samples, or a sample that is not finite.
    """
    from .model_fmu import build_model_fmu
    from .structure_resource import BuildError

    w = np.asarray(samples, dtype=float)
    if w.ndim != 1 or not 2 <= w.size <= MAX_SAMPLES:
        raise BuildError(f"{GROUND_MODEL} plays 2 to {MAX_SAMPLES} samples, the record has "
                         f"{w.size} at a step of {step:g} s: choose a longer --step or a "
                         "shorter record")
    if not np.all(np.isfinite(w)):
        raise BuildError(f"{GROUND_MODEL}: the record has a sample that is not finite")
    if not (math.isfinite(step) and step > 0):
        raise BuildError(f"step must be positive and finite, got {step!r}")
    path = Path(folder) / GROUND_FMU
    path.parent.mkdir(parents=True, exist_ok=True)
    with output_lock(path):
        check_replaceable_file(path)
        entries = {"samples": float(w.size), "sample_step": float(step), "record": w,
                   "variables": [v.name for v in GROUND_INTERFACE.variables], "scale": 1.0}
        build_model_fmu(GROUND_MODEL, "native", path, {"scale": 1.0}, entries, step,
                        interface=GROUND_INTERFACE, platforms=platforms,
                        fmi_version=fmi_version, stop_time=stop_time)
        record_owned(path.parent, [path.name])
    return path
