"""Drift and centring: a ground-acceleration offset with and without a centring device.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..actuator import MTS244
from ..centring import centered_model, offset_record
from ..constants import STANDARD_GRAVITY
from ..gain import design_controller
from ..model import HPAMDModel
from ..modes import closed_loop_modes
from ..records import load_record
from ..response import prepare_record
from ..saturation import simulate_limited_batch

__all__ = ['DriftStudy', 'drift_study']



# --- Drift and centring ------------------------------------

#: The offset of the drift study: 0.005 g, a baseline-uncorrected record.
DRIFT_OFFSET_G = 0.005
#: Centring frequencies of the study (Hz, the mass block alone), undamped.
CENTERING_HZ = (0.2, 0.5)


@dataclass
class DriftStudy:
    """Stroke histories with and without centring, and the modal tables.

    Attributes
    ----------
    responses : dict
        ``(record label, centring label) -> LimitedResponse`` (MTS limits on).
    modal : dict
        ``centring label -> ModalAnalysis`` (zoh).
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
                offset_g: float = DRIFT_OFFSET_G, centering_hz=CENTERING_HZ,
                pad_seconds: float = 30.0) -> DriftStudy:
    """The AMD stroke under El Centro and under the offset record, centred or not."""

    record = prepare_record(load_record() if record is None else record, 0.01)
    a0 = offset_g * STANDARD_GRAVITY
    base = HPAMDModel(alpha=alpha)
    designs = {"velocity feedback only": design_controller(base, r_paper=r_paper)}
    for f in centering_hz:
        designs[f"centring {f:g} Hz"] = design_controller(centered_model(base, f),
                                                          r_paper=r_paper)
    records = {record.name: offset_record(record, 0.0, name=record.name,
                                          pad_seconds=pad_seconds),
               f"{record.name} + {offset_g:g} g offset":
               offset_record(record, a0, pad_seconds=pad_seconds)}
    responses = {}
    for rlabel, rec in records.items():
        batch = simulate_limited_batch(list(designs.values()), rec, MTS244)
        for clabel, resp in zip(designs, batch, strict=True):
            responses[rlabel, clabel] = resp
    modal = {label: closed_loop_modes(d, "zoh") for label, d in designs.items()}
    d0 = designs["velocity feedback only"]
    g_a = d0.gain[0, d0.outputs.index("amd_velocity")]
    return DriftStudy(responses=responses, modal=modal, designs=designs,
                      drift_speed=-alpha * d0.model.mass * a0 / g_a, offset=a0)
