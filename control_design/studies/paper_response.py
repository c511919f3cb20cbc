"""Section 4 of the paper: efficiency curves, the three designs' responses, their readings."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..constants import DEFAULT_DT, PAPER_NUMBERS, PAPER_TIME_SCALE
from ..metrics import energy_history, peak_metrics
from ..records import load_record
from ..response import prepare_record
from .efficiency import (
    CURVE_KEYS,
    DEFAULT_R_GRID,
    FIGURE4_CONFIGS,
    FIGURE7_CONFIGS,
    FIGURE11_CONFIGS,
    best_reduction,
    efficiency_curves,
    force_matched_reductions,
    max_gap_at_equal_force,
)
from .frequency_response import transfer_functions
from .paper_cases import paper_case_responses, paper_numbers, sensitivity_study

__all__ = ["peak_index", "history_peaks", "RESPONSE_EVALUATIONS", "ResponseStudy", "response_study",
           "response_study_steps"]

#: Evaluations of the response section, the default first.
RESPONSE_EVALUATIONS = ("zoh", "foh")
#: Masses of Fig. 11 read at the paper's α = 4 u_max.
FIGURE11_MASSES = (100, 400, 800)


@dataclass
class ResponseStudy:
    """Everything the response section is written from.

    Attributes
    ----------
    record_raw, record : GroundMotion
        The bundled record and the one simulated (time-scaled, at Δt).
    curves : dict
        ``(configuration label, evaluation) -> EfficiencyCurve``.
    ours : dict
        ``evaluation ->`` :func:`~control_design.studies.paper_cases.paper_numbers`.
    sensitivity : list
        :func:`~control_design.studies.paper_cases.sensitivity_study` rows.
    transfer : dict
        :func:`~control_design.studies.frequency_response.transfer_functions` (zoh).
    responses, bare
        The paper's three designs' zoh responses (by α) and the bare frame's.
    peak_energy : dict
        α -> 1 − peak energy / uncontrolled peak energy.
    metrics, bare_metrics : dict
        Peak metrics of ``responses`` (by α) and of ``bare``.
    best : dict
        ``(label, key) ->`` (best reduction, force at it, R at it) of each zoh curve.
    force_matched : dict
        ``(label, evaluation) ->`` reductions at the paper's u_max (of that α;
        of α = 4 for the mass curves).
    feedback_gaps : dict
        key -> largest gap between output and state feedback at equal force (zoh).
    transfer_peaks : dict
        label -> (first-mode peak below 5 Hz, its frequency).
    unstable_below : dict
        label -> largest R of the zoh curve whose loop is unstable (None: none).
    reproduced : dict
        The paper's qualitative claims checked on ours: ``fig8_order``,
        ``fig9_order``, ``fig10_trend``, ``fig11_saturation``.
    mass_gains : tuple
        Best roof-acceleration reduction gained from 100 to 400 kg and from
        400 to 800 kg.
    history_peaks : dict
        The samples the figures mark as peaks (:func:`peak_index`):
        ``"amd_stroke"`` and ``"force"`` of α = 4 (Fig. 5) and, per α,
        ``"roof_abs_accel"``, ``"roof_displacement"``, ``"power"`` (Figs. 8-10).
    """

    record_raw: object
    record: object
    curves: dict
    ours: dict
    sensitivity: list
    transfer: dict
    responses: dict
    bare: object
    peak_energy: dict
    metrics: dict
    bare_metrics: dict
    best: dict
    force_matched: dict
    feedback_gaps: dict
    transfer_peaks: dict
    unstable_below: dict
    reproduced: dict
    mass_gains: tuple
    history_peaks: dict


def peak_index(values) -> int:
    """Index of the sample of largest ``|value|`` (NaN ignored): the peak a figure marks.

    Parameters
    ----------
    values : array_like
        A history.

    Returns
    -------
    int
    """
    return int(np.nanargmax(np.abs(np.asarray(values))))


def history_peaks(responses: dict) -> dict:
    """:attr:`ResponseStudy.history_peaks` of the paper's three designs' responses (by α).

    Parameters
    ----------
    responses : dict
        ``alpha -> ResponseHistory`` of the paper's designs.

    Returns
    -------
    dict
        ``quantity -> sample index`` (by α for the roof's quantities and the power).
    """
    out = {q: {a: peak_index(getattr(r, q)) for a, r in responses.items()}
           for q in ("roof_abs_accel", "roof_displacement", "power")}
    out.update({q: peak_index(getattr(responses[4], q)) for q in ("amd_stroke", "force")})
    return out


def response_study_steps() -> int:
    """Number of progress steps of :func:`response_study` (its efficiency curves)."""
    configs = FIGURE4_CONFIGS + FIGURE7_CONFIGS + FIGURE11_CONFIGS
    return len(configs) * len(DEFAULT_R_GRID) * (1 + len(RESPONSE_EVALUATIONS))


def _force_matched(curves: dict) -> dict:
    u_max = PAPER_NUMBERS["u_max_kgf"]
    fm = {}
    for a in (1, 2, 4):
        for ev in RESPONSE_EVALUATIONS:
            fm[f"α = {a}", ev] = force_matched_reductions(curves[f"α = {a}", ev], u_max[a])
    for m in FIGURE11_MASSES:
        fm[f"m_a = {m} kg", "zoh"] = force_matched_reductions(curves[f"m_a = {m} kg", "zoh"],
                                                              u_max[4])
    return fm


def _transfer_peaks(tf: dict) -> dict:
    f = tf["frequency_hz"]
    return {label: (float(np.max(acc[f < 5])), float(f[f < 5][np.argmax(acc[f < 5])]))
            for label, (acc, _) in tf["curves"].items()}


def _unstable_below(curve):
    unstable = curve.r_paper[~curve.stable]
    return float(unstable.max()) if unstable.size else None


def response_study(time_scale: float = PAPER_TIME_SCALE,
                   progress: Callable[[int], object] | None = None) -> ResponseStudy:
    """The computations behind the response section (Figs. 4-11, the paper's numbers).

    Parameters
    ----------
    time_scale : float
        Multiplies the record's time axis (the paper's reading is
        :data:`~control_design.constants.PAPER_TIME_SCALE`; 1 is real time).
    progress : callable, optional
        Called with a number of steps done (:func:`response_study_steps` in all).

    Returns
    -------
    ResponseStudy
    """
    record_raw = load_record()
    record = prepare_record(record_raw, DEFAULT_DT, time_scale)
    configs = FIGURE4_CONFIGS + FIGURE7_CONFIGS + FIGURE11_CONFIGS
    curves = efficiency_curves(configs, DEFAULT_R_GRID, RESPONSE_EVALUATIONS, record,
                               progress=progress)
    resp = {ev: paper_case_responses(ev, record) for ev in RESPONSE_EVALUATIONS}
    ours = {ev: paper_numbers(*resp[ev]) for ev in RESPONSE_EVALUATIONS}
    responses, bare = resp["zoh"]
    tf = transfer_functions(evaluation="zoh")
    sens = sensitivity_study(record)
    e_bare = energy_history(bare).max()
    peak_energy = {a: 1.0 - energy_history(r).max() / e_bare for a, r in responses.items()}
    zoh = {label: c for (label, ev), c in curves.items() if ev == "zoh"}
    best = {(label, key): best_reduction(c, key) for label, c in zoh.items() for key in CURVE_KEYS}
    metrics = {a: peak_metrics(r) for a, r in responses.items()}
    acc = {a: m["roof_absolute_acceleration_peak_m_s2"] for a, m in metrics.items()}
    disp = {a: m["roof_displacement_peak_m"] for a, m in metrics.items()}
    pw = ours["zoh"]["power_w"]
    mass_best = {m: best[f"m_a = {m} kg", "roof_absolute_acceleration_peak_m_s2"][0]
                 for m in FIGURE11_MASSES}
    gain_low, gain_high = mass_best[400] - mass_best[100], mass_best[800] - mass_best[400]
    out4, st4 = curves["output feedback", "zoh"], curves["state feedback", "zoh"]
    return ResponseStudy(
        record_raw=record_raw, record=record, curves=curves, ours=ours, sensitivity=sens,
        transfer=tf, responses=responses, bare=bare, peak_energy=peak_energy,
        metrics=metrics, bare_metrics=peak_metrics(bare), best=best,
        force_matched=_force_matched(curves),
        feedback_gaps={k: max_gap_at_equal_force(out4, st4, k) for k in CURVE_KEYS},
        transfer_peaks=_transfer_peaks(tf),
        unstable_below={label: _unstable_below(c) for label, c in zoh.items()},
        reproduced={"fig8_order": acc[1] > acc[2] > acc[4],
                    "fig9_order": disp[1] > disp[2] > disp[4],
                    "fig10_trend": pw[4] < pw[2],
                    "fig11_saturation": gain_low > 2 * max(gain_high, 0)},
        mass_gains=(gain_low, gain_high), history_peaks=history_peaks(responses))
