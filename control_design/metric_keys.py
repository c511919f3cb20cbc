"""The names of the performance measures: one key per quantity, per AMD.

The keys are made from the signal names of :mod:`control_design.signals`
(``<signal>_peak_<unit>``, :func:`peak_key`); their definitions are in
:mod:`control_design.metrics`, which computes them and re-exports every
name here.
"""

from __future__ import annotations

from . import signals
from .constants import N_STOREYS

__all__ = ["OUT_ROOF", "OUT_ACC", "OUT_STROKE", "OUT_FORCE", "OUT_RELVEL", "OUT_DRIFT",
           "N_OUT", "peak_key", "ROOF_ACCELERATION_PEAK", "ROOF_DISPLACEMENT_PEAK", "SRI",
           "AMD_STROKE_PEAK", "ACTUATOR_STROKE_PEAK", "ACTUATOR_FORCE_PEAK_N",
           "ACTUATOR_FORCE_PEAK_KGF", "HYDRAULIC_POWER_PEAK", "DRIFT_PEAKS",
           "METRIC_KEYS", "FORMER_METRIC_KEYS", "AMD_KEYS", "PEAK_KEYS", "DRIFT_KEYS",
           "GRID_METRIC_KEYS", "STRUCTURE_KEYS", "COSIM_METRIC_KEYS", "amd_metric_key",
           "metric_keys"]

#: Output columns of a loop system's projection (:func:`control_design.loop_systems.loop_system`):
#: roof displacement, roof absolute acceleration, AMD stroke, force, roof
#: relative velocity, then the storey drifts from ``OUT_DRIFT``.
OUT_ROOF, OUT_ACC, OUT_STROKE, OUT_FORCE, OUT_RELVEL = range(5)
OUT_DRIFT = 5
N_OUT = 5 + N_STOREYS



def peak_key(signal: str, unit: str) -> str:
    """The name of a peak metric: ``<signal>_peak_<unit>`` (:mod:`control_design.signals`).

    Parameters
    ----------
    signal : str
        A signal name of :mod:`control_design.signals` (``"amd_stroke"``).
    unit : str
        The unit's suffix (``"m"``, ``"m_s2"``, ``"n"``, ``"kgf"``, ``"w"``).

    Returns
    -------
    str
    """
    return f"{signal}_peak_{unit}"


_ROOF = signals.floor_prefix(N_STOREYS, N_STOREYS)
#: The metric keys, one per quantity, from the signal names of
#: :mod:`control_design.signals` (one AMD, hence no suffix).
ROOF_ACCELERATION_PEAK = peak_key(f"{_ROOF}_absolute_acceleration", "m_s2")
ROOF_DISPLACEMENT_PEAK = peak_key(f"{_ROOF}_displacement", "m")
SRI = "sri"
AMD_STROKE_PEAK = peak_key(signals.amd_signal("amd_stroke", 1, 1), "m")
ACTUATOR_STROKE_PEAK = peak_key(signals.amd_signal("actuator_stroke", 1, 1), "m")
ACTUATOR_FORCE_PEAK_N = peak_key(signals.amd_signal("actuator_force", 1, 1), "n")
ACTUATOR_FORCE_PEAK_KGF = peak_key(signals.amd_signal("actuator_force", 1, 1), "kgf")
HYDRAULIC_POWER_PEAK = peak_key(signals.amd_signal("hydraulic_power", 1, 1), "w")
DRIFT_PEAKS = "drift_peaks_m"

#: Scalar metrics, in the order of reports.
METRIC_KEYS = (
    ROOF_ACCELERATION_PEAK,
    ROOF_DISPLACEMENT_PEAK,
    SRI,
    AMD_STROKE_PEAK,
    ACTUATOR_STROKE_PEAK,
    ACTUATOR_FORCE_PEAK_N,
    ACTUATOR_FORCE_PEAK_KGF,
    HYDRAULIC_POWER_PEAK,
)
#: Metrics of the device, ``None`` for the uncontrolled structure.
AMD_KEYS = METRIC_KEYS[3:]
#: Every key of :func:`peak_metrics`.
PEAK_KEYS = METRIC_KEYS + (DRIFT_PEAKS,)


#: Per-storey drift peaks as scalar columns ``drift_<i>_peak_m`` (storey 1 = ground to 1f).
DRIFT_KEYS = tuple(peak_key(name, "m") for name in signals.drift_names(N_STOREYS))

#: The former names of the metric keys (before the signal vocabulary), for the
#: messages that refuse them: former name -> name.
FORMER_METRIC_KEYS = {
    "roof_abs_accel_peak_m_s2": ROOF_ACCELERATION_PEAK,
    "roof_disp_peak_m": ROOF_DISPLACEMENT_PEAK,
    "force_peak_n": ACTUATOR_FORCE_PEAK_N,
    "force_peak_kgf": ACTUATOR_FORCE_PEAK_KGF,
    "power_peak_w": HYDRAULIC_POWER_PEAK,
    **{f"drift_peak_{i}_m": key for i, key in enumerate(DRIFT_KEYS, 1)},
}

#: Every scalar metric computed here: :data:`control_design.metrics.METRIC_KEYS`
#: and the drift peaks, one column per storey.
GRID_METRIC_KEYS = tuple(METRIC_KEYS) + DRIFT_KEYS

#: Metrics that the uncontrolled structure has too (reductions exist for them).
STRUCTURE_KEYS = (ROOF_ACCELERATION_PEAK, ROOF_DISPLACEMENT_PEAK, SRI) + DRIFT_KEYS

#: The peak metrics of a co-simulation: those of :data:`METRIC_KEYS` that are
#: peaks of the FMUs' outputs, in the same order and with the same names.
COSIM_METRIC_KEYS = tuple(k for k in METRIC_KEYS if k in (
    ROOF_ACCELERATION_PEAK, ROOF_DISPLACEMENT_PEAK, AMD_STROKE_PEAK, ACTUATOR_FORCE_PEAK_N,
    ACTUATOR_FORCE_PEAK_KGF))


def amd_metric_key(key: str, j: int, n_amds: int) -> str:
    """The key ``key`` of AMD ``j`` (1-based): unchanged for one AMD, else the suffix
    before ``_peak`` (``amd_stroke_peak_m`` -> ``amd_stroke_2_peak_m``).

    Parameters
    ----------
    key : str
        A key of :data:`AMD_KEYS`.
    j : int
        The AMD, from 1.
    n_amds : int
        The AMDs of the building.

    Returns
    -------
    str
    """
    if n_amds == 1:
        return key
    head, sep, tail = key.partition("_peak")
    return f"{head}_{j}{sep}{tail}"


def metric_keys(n_amds: int = 1) -> tuple[str, ...]:
    """:data:`METRIC_KEYS` of a model with ``n_amds`` AMDs (each AMD's keys in turn).

    Parameters
    ----------
    n_amds : int
        The AMDs of the building.

    Returns
    -------
    tuple of str
        The structure's keys, then each AMD's keys (:func:`amd_metric_key`).
    """
    structure = tuple(k for k in METRIC_KEYS if k not in AMD_KEYS)
    return structure + tuple(amd_metric_key(key, j, n_amds)
                             for j in range(1, n_amds + 1) for key in AMD_KEYS)
