"""Actuator limits: the paper's designs under El Centro with the MTS 244.11's limits."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..actuator import MTS244
from ..constants import (
    ACTUATOR_PISTON_AREA_M2,
    ACTUATOR_SUPPLY_PRESSURE_PA,
    DEFAULT_DT,
    PAPER_CASES,
    SERVO_VALVE_RATED_FLOW_M3_S,
    newton_to_kgf,
    servo_valve_velocity,
)
from ..gain import design_controller
from ..laws import law_for
from ..metrics import peak_metrics, reductions, saturation_metrics
from ..model import HPAMDModel
from ..records import GroundMotion, load_record, resample
from ..response import simulate_history
from ..saturation import limited_histories
from .alpha import CURVE_KEYS

__all__ = ["LimitCases", "limit_cases_study", "reproduction_record"]

#: Cases whose linear and limited histories are drawn.
HISTORY_CASES = ("α = 1, R = 1e-5", "α = 4, R = 4e-7")


def reproduction_record(dt: float = DEFAULT_DT) -> GroundMotion:
    """The bundled El Centro record resampled at ``dt`` (real time).

    Parameters
    ----------
    dt : float, default 0.01
        Sampling interval (s).

    Returns
    -------
    GroundMotion
    """
    return resample(load_record(), dt)


@dataclass
class LimitCases:
    """The paper's designs with and without the actuator's limits.

    Attributes
    ----------
    rows : list of dict
        One per case: ``case``, ``engine``, saturation times and peaks,
        ``reduction_<key>_linear`` (NaN when the loop is unstable) and
        ``reduction_<key>_limited``.
    histories : dict
        ``case -> (linear response, limited response)`` of :data:`HISTORY_CASES`.
    stall_force_kgf : float
        ``p_s A``, the piston's stall force.
    velocity_no_load_m_s, velocity_max_power_m_s : float
        The servo-valve's load-flow law without load and at the maximum-power
        point (``|F|/A = 2 p_s / 3``).
    """

    rows: list
    histories: dict
    stall_force_kgf: float
    velocity_no_load_m_s: float
    velocity_max_power_m_s: float


def _limit_cases(tau: float) -> dict:
    d = {a: design_controller(HPAMDModel(alpha=a), r_paper=r, dt=tau)
         for a, r in PAPER_CASES.items()}
    d4b = design_controller(HPAMDModel(alpha=4), r_paper=4e-7, dt=tau)
    return {
        "α = 1, R = 1e-5": (d[1], None),
        "α = 2, R = 1e-6": (d[2], None),
        "α = 4, R = 6e-7": (d[4], None),
        "α = 4, R = 4e-7": (d4b, None),
        "α = 4, R = 4e-7, τ = Δt, delay-aware": (d4b, law_for(d4b, tau, "delay-aware")),
        "α = 4, R = 6e-7, τ = Δt, paper's law (unstable)": (d[4], law_for(d[4], tau, "paper")),
    }


def _case_row(label: str, limited, free, bare: dict) -> dict:
    sat = saturation_metrics(limited)
    red_l = reductions(peak_metrics(limited), bare)
    red_f = None if free is None else reductions(peak_metrics(free), bare)
    row = {"case": label, "engine": limited.engine,
           "force_saturated_s": sat["force"]["time_s"],
           "force_episodes": sat["force"]["episodes"],
           "velocity_limited_s": sat["velocity"]["time_s"],
           "end_stop_s": sat["stroke"]["time_s"],
           "actuator_force_peak_kgf": newton_to_kgf(float(np.abs(limited.force).max())),
           "command_peak_kgf": newton_to_kgf(float(np.abs(limited.command).max())),
           "actuator_velocity_peak_m_s": sat["actuator_velocity_peak_m_s"],
           "actuator_stroke_peak_m": float(np.abs(limited.actuator_stroke).max())}
    for key in CURVE_KEYS:
        row[f"reduction_{key}_linear"] = np.nan if red_f is None else red_f[key]
        row[f"reduction_{key}_limited"] = red_l[key]
    return row


def limit_cases_study(record: GroundMotion | None = None,
                      tau: float = DEFAULT_DT) -> LimitCases:
    """The paper's designs (and α = 4, R = 4e-7) with the MTS 244.11's limits.

    Parameters
    ----------
    record : GroundMotion, optional
        Default :func:`reproduction_record`.
    tau : float
        Δt of the designs and the delay of the delayed cases (one sample).

    Returns
    -------
    LimitCases
    """
    record = reproduction_record() if record is None else record
    bare = peak_metrics(simulate_history(None, record, model=HPAMDModel()))
    rows, hist = [], {}
    for label, (design, law) in _limit_cases(tau).items():
        limited = limited_histories([design], record, MTS244, [law])[0]
        # An unstable loop has no linear response: only the limits bound it.
        free = (limited_histories([design], record, None, [law])[0]
                if limited.extra["stable"] else None)
        rows.append(_case_row(label, limited, free, bare))
        if free is not None and label in HISTORY_CASES:
            hist[label] = (free, limited)
    return LimitCases(
        rows=rows, histories=hist,
        stall_force_kgf=newton_to_kgf(ACTUATOR_SUPPLY_PRESSURE_PA * ACTUATOR_PISTON_AREA_M2),
        velocity_no_load_m_s=servo_valve_velocity(0.0),
        velocity_max_power_m_s=SERVO_VALVE_RATED_FLOW_M3_S / ACTUATOR_PISTON_AREA_M2)
