"""Drift and centring: a ground-acceleration offset with and without a centring device.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..actuator import MTS244
from ..centring import centered_model, offset_record
from ..constants import STANDARD_GRAVITY
from ..gain import design_controller
from ..model import HPAMDModel
from ..modes import closed_loop_modes
from ..records import load_record
from ..response import prepare_record
from ..saturation import limited_histories

__all__ = ['DriftStudy', 'drift_study', 'drift_rows', 'centring_mode_rows']



# --- Drift and centring ------------------------------------

#: The offset of the drift study: 0.005 g, a baseline-uncorrected record.
DRIFT_OFFSET_G = 0.005
#: Centring frequencies of the study (Hz, the mass block alone), undamped.
CENTRING_HZ = (0.2, 0.5)


@dataclass
class DriftStudy:
    """Stroke histories with and without centring, and the modal tables.

    Attributes
    ----------
    responses : dict
        ``(record label, centring label) -> LimitedHistory`` (MTS limits on).
    modal : dict
        ``centring label -> ModalAnalysis`` (zoh).
    designs : dict
        ``centring label -> GainDesign``.
    drift_speed : float
        Closed-form drift speed ``-α m_a a_0 / G_a`` of the uncentred design
        under the offset (m/s).
    offset : float
        ``a_0`` (m/s²).
    """

    responses: dict
    modal: dict
    designs: dict
    drift_speed: float
    offset: float


def drift_study(record=None, alpha: float = 4.0, r_paper: float = 6e-7,
                offset_g: float = DRIFT_OFFSET_G, centring_hz=CENTRING_HZ,
                pad_seconds: float = 30.0) -> DriftStudy:
    """The AMD stroke under El Centro and under the offset record, centred or not.

    Parameters
    ----------
    record : GroundMotion, optional
        The ground motion; El Centro by default.
    alpha : float, default 4.0
        Stroke amplification α (dimensionless).
    r_paper : float, default 6e-7
        Weighting R as printed in the paper.
    offset_g : float, optional
        Constant ground-acceleration offset of the second record (g).
    centring_hz : sequence of float, default (0.2, 0.5)
        Centring frequencies compared with velocity feedback alone (Hz).
    pad_seconds : float, default 30.0
        Quiet time appended to each record (s), so that a drift shows.

    Returns
    -------
    DriftStudy
    """

    record = prepare_record(load_record() if record is None else record, 0.01)
    a0 = offset_g * STANDARD_GRAVITY
    base = HPAMDModel(alpha=alpha)
    designs = {"velocity feedback only": design_controller(base, r_paper=r_paper)}
    for f in centring_hz:
        designs[f"centring {f:g} Hz"] = design_controller(centered_model(base, f),
                                                          r_paper=r_paper)
    records = {record.name: offset_record(record, 0.0, name=record.name,
                                          pad_seconds=pad_seconds),
               f"{record.name} + {offset_g:g} g offset":
               offset_record(record, a0, pad_seconds=pad_seconds)}
    responses = {}
    for rlabel, rec in records.items():
        batch = limited_histories(list(designs.values()), rec, MTS244)
        for clabel, resp in zip(designs, batch, strict=True):
            responses[rlabel, clabel] = resp
    modal = {label: closed_loop_modes(d, "zoh") for label, d in designs.items()}
    d0 = designs["velocity feedback only"]
    g_a = d0.gain[0, d0.outputs.index("amd_velocity")]
    return DriftStudy(responses=responses, modal=modal, designs=designs,
                      drift_speed=-alpha * d0.model.mass * a0 / g_a, offset=a0)


def drift_rows(study: DriftStudy) -> list[dict]:
    """Peak and final AMD stroke and time at the end stops of each history.

    Parameters
    ----------
    study : DriftStudy
        The drift study.

    Returns
    -------
    list of dict
        One JSON-ready row per (record, centring): strokes (m), times (s).
    """
    rows = []
    for (rlabel, clabel), resp in study.responses.items():
        rows.append({"record": rlabel, "centring": clabel,
                     "amd_stroke_peak_m": float(np.abs(resp.amd_stroke).max()),
                     "amd_stroke_final_m": float(resp.amd_stroke[-1]),
                     "end_stop_s": float(np.count_nonzero(resp.at_end_stop) * resp.dt)})
    return rows


def centring_mode_rows(study: DriftStudy) -> list[dict]:
    """The modal table of each centring: five modes, rigid-body poles, slowest pole.

    Parameters
    ----------
    study : DriftStudy
        The drift study.

    Returns
    -------
    list of dict
        One JSON-ready row per centring (Hz, dimensionless ratios).
    """
    modal_rows = []
    for label, m in study.modal.items():
        d = study.designs[label]
        row = {"centring": label, "amd_stiffness_n_m": d.model.amd_stiffness,
               "rigid_body_poles": len(m.rigid_body), "spectral_radius": m.spectral_radius}
        for j, mode in enumerate(m.modes, 1):
            row[f"mode{j}_frequency_hz"] = mode.frequency_hz
            row[f"mode{j}_damping_ratio"] = mode.damping_ratio
        slow = [e for e in m.extra if e.frequency_hz < 1.0]
        row["slowest_pole_s"] = slow[0].s.real if slow else 0.0
        modal_rows.append(row)
    return modal_rows
