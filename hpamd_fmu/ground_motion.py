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

import numpy as np

__all__ = ["GROUND_MODEL", "ground_samples", "record_stop_time", "controller_stop_time",
           "FMPY_MAX_INTERVALS"]

GROUND_MODEL = "HPAMDGroundMotion"


def ground_samples(record, step: float) -> np.ndarray:
    """``w_0 .. w_n`` of ``record`` on the grid ``t_j = j·step`` (``n`` steps of ``hpamd cosim``).

    Parameters
    ----------
    record : GroundMotion
        Scaled and time-scaled as the user asked.
    step : float
        The communication step (s).
    """
    from control_design.records import resample

    return np.asarray(resample(record, step).accel, dtype=float)


def record_stop_time(record=None) -> float:
    """The record's duration (s): the ``DefaultExperiment`` stop time of a set's FMUs.

    Parameters
    ----------
    record : GroundMotion, optional
        Default El Centro, the default record of every command.
    """
    if record is None:
        from control_design.records import load_record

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
    """
    n = max(1, round(dt / step))
    return min(float(stop_time), FMPY_MAX_INTERVALS * step * (n & -n))
