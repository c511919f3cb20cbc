"""The paper's three designs (α = 1, 2, 4 at its R): their responses behind Figs. 5 and
8-10, the paper's quoted numbers beside ours, and the readings of the paper we tried."""

from __future__ import annotations

from ..constants import (
    DEFAULT_DT,
    PAPER_AMD_MASS_KG,
    PAPER_CASES,
    PAPER_NUMBERS,
    STANDARD_GRAVITY,
    r_si_to_paper,
)
from ..gain import GainDesign, design_controller
from ..loops import DEFAULT_EVALUATION
from ..metrics import peak_metrics, reductions
from ..model import HPAMDModel
from ..records import GroundMotion, load_record, resample, scale_to_pga
from ..response import ResponseHistory, prepare_record, simulate_batch, simulate_history

__all__ = ["paper_case_designs", "paper_case_responses", "paper_numbers", "alpha4_summary",
           "sensitivity_study"]


def paper_case_designs(dt: float = DEFAULT_DT,
                       mass: float = PAPER_AMD_MASS_KG) -> dict[int, GainDesign]:
    """The paper's designs: α = 1, 2, 4 at R = 1e-5, 1e-6, 6e-7 (m_a = 400 kg).

    Parameters
    ----------
    dt : float
        Sampling period (s).
    mass : float
        AMD mass m_a (kg).

    Returns
    -------
    dict of int to GainDesign
        The design of each α.
    """
    return {a: design_controller(HPAMDModel(alpha=a, mass=mass), r_paper=r, dt=dt)
            for a, r in PAPER_CASES.items()}


def paper_case_responses(
    evaluation: str = DEFAULT_EVALUATION,
    record: GroundMotion | None = None,
    dt: float = DEFAULT_DT,
    time_scale: float = 1.0,
) -> tuple[dict[int, ResponseHistory], ResponseHistory]:
    """Responses of the paper's three designs and of the bare frame (Figs. 5, 8-10).

    Parameters
    ----------
    evaluation : {"zoh", "foh"}
        The discretisation of the loop.
    record : GroundMotion, optional
        Default El Centro.
    dt : float
        Sampling period (s).
    time_scale : float
        Multiply the record's time axis by this factor first (default 1).

    Returns
    -------
    responses : dict of int to ResponseHistory
        The response of each α's design.
    bare : ResponseHistory
        The bare frame's.
    """
    record = prepare_record(load_record() if record is None else record, dt, time_scale)
    designs = paper_case_designs(dt)
    responses = {a: simulate_history(d, record, evaluation) for a, d in designs.items()}
    bare = simulate_history(None, record, evaluation, model=HPAMDModel(), dt=dt)
    return responses, bare


def paper_numbers(responses: dict[int, ResponseHistory], bare: ResponseHistory) -> dict:
    """Our values of the paper's quoted numbers, from the paper's three designs.

    Parameters
    ----------
    responses : dict of int to ResponseHistory
        The responses of the paper's designs, by α (:func:`paper_case_responses`).
    bare : ResponseHistory
        The bare frame's under the same record.

    Returns
    -------
    dict
        The keys of :data:`control_design.constants.PAPER_NUMBERS` (reductions as
        fractions, strokes in m, forces in kgf and N, powers in W).
    """
    ours = {a: peak_metrics(r) for a, r in responses.items()}
    bare_m = peak_metrics(bare)
    red = {a: reductions(m, bare_m) for a, m in ours.items()}
    return {
        "alpha4_reduction_roof_absolute_acceleration":
            red[4]["roof_absolute_acceleration_peak_m_s2"],
        "alpha4_reduction_roof_displacement": red[4]["roof_displacement_peak_m"],
        "alpha4_reduction_sri": red[4]["sri"],
        "alpha4_amd_stroke_m": ours[4]["amd_stroke_peak_m"],
        "alpha4_actuator_stroke_m": ours[4]["actuator_stroke_peak_m"],
        "alpha4_force_kgf": ours[4]["actuator_force_peak_kgf"],
        "power_w": {a: m["hydraulic_power_peak_w"] for a, m in ours.items()},
        "reduction_sri": {a: r["sri"] for a, r in red.items()},
        "u_max_kgf": {a: m["actuator_force_peak_kgf"] for a, m in ours.items()},
        "uncontrolled": bare_m,
        "r_paper": {a: r_si_to_paper(resp.design.r) for a, resp in responses.items()},
        "actuator_force_peak_n": {a: m["actuator_force_peak_n"] for a, m in ours.items()},
    }


def alpha4_summary(design, record, evaluation, bare_metrics) -> dict:
    """Reductions and device demand of one design's response (a sensitivity row).

    Parameters
    ----------
    design : GainDesign
        The design.
    record : GroundMotion
        The record.
    evaluation : {"zoh", "foh"}
        The discretisation of the loop.
    bare_metrics : dict
        :func:`~control_design.metrics.peak_metrics` of the bare frame under ``record``.

    Returns
    -------
    dict
        ``acc``, ``disp``, ``sri`` (reductions, fractions), ``stroke_cm``,
        ``force_kgf``, ``power_w``.
    """
    return _summary(simulate_history(design, record, evaluation), bare_metrics)


def _summary(resp, bare_metrics) -> dict:
    m = peak_metrics(resp)
    r = reductions(m, bare_metrics)
    return {"acc": r["roof_absolute_acceleration_peak_m_s2"], "disp": r["roof_displacement_peak_m"],
            "sri": r["sri"], "stroke_cm": 100 * m["amd_stroke_peak_m"],
            "force_kgf": m["actuator_force_peak_kgf"], "power_w": m["hydraulic_power_peak_w"]}


def sensitivity_study(record) -> list[tuple[str, dict]]:
    """α = 4, R = 6e-7 under other readings of the paper (what we tried).

    Parameters
    ----------
    record : GroundMotion
        The record, at Δt = 0.01 s.

    Returns
    -------
    list of (str, dict)
        Each reading's label and :func:`alpha4_summary` (empty for an unstable loop).
    """
    rows = []
    r = PAPER_CASES[4]
    base_model = HPAMDModel(alpha=4)
    base = design_controller(base_model, r_paper=r)
    bare = peak_metrics(simulate_history(None, record, model=base_model))
    rows.append(("baseline: zoh, Δt = 0.01 s, coupling 'paper'",
                 alpha4_summary(base, record, "zoh", bare)))
    rows.append(("foh evaluation (eq. 19-22)", alpha4_summary(base, record, "foh", bare)))
    mom = design_controller(HPAMDModel(alpha=4, coupling="momentum"), r_paper=r)
    rows.append(("coupling 'momentum' (B = [-1/α; L/α])",
                 alpha4_summary(mom, record, "zoh", bare)))
    for dt in (0.005, 0.02):
        d = design_controller(base_model, r_paper=r, dt=dt)
        rec = resample(record, dt)
        bare_dt = peak_metrics(simulate_history(None, rec, model=base_model, dt=dt))
        batch = simulate_batch([d], rec, "zoh")
        if batch.stable[0]:
            rows.append((f"Δt = {dt:g} s (zoh)", _summary(batch.history(0), bare_dt)))
        else:
            rows.append((f"Δt = {dt:g} s (zoh): closed loop unstable", {}))
    ours = rows[0][1]["force_kgf"]
    pga = record.pga / STANDARD_GRAVITY * PAPER_NUMBERS["alpha4_force_kgf"] / ours
    scaled = scale_to_pga(record, pga)
    bare_s = peak_metrics(simulate_history(None, scaled, model=base_model))
    u_max = PAPER_NUMBERS["alpha4_force_kgf"]
    rows.append((f"record scaled to PGA {pga:.3f} g (matches u_max = {u_max:.0f} kgf)",
                 alpha4_summary(base, scaled, "zoh", bare_s)))
    return rows
