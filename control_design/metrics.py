"""Performance measures of an earthquake response and their reductions.

Definitions (SI; peaks are maxima of the absolute value over the samples):

* ``roof_abs_accel_peak_m_s2``: max |ẍ_5 + ẍ_g|, roof absolute acceleration;
* ``roof_disp_peak_m``: max |x_5|, roof displacement relative to the ground;
* ``sri``: structural response index (J·s), the time integral of the strain
  plus kinetic energy of the frame, the AMD excluded::

      SRI = ∫ (½ x_sᵀ K_s x_s + ½ ẋ_sᵀ M_s ẋ_s) dt      (trapezoidal rule)

  (the paper: "the sum of the strain energy and the kinetic energy of the
  structure during the entire earthquake"; reductions are ratios, so the
  factor ½ and the quadrature do not matter to them);
* ``amd_stroke_peak_m``: max |x_a - x_5|; ``actuator_stroke_peak_m``: the
  same divided by α;
* ``force_peak_n`` / ``force_peak_kgf``: max |u| of the actuator;
* ``power_peak_w``: max |u (ẋ_a - ẋ_5) / α|, the hydraulic power of
  section 4.3;
* ``drift_peaks_m``: max |x_i - x_(i-1)| per storey, storey 1 (ground to 1f)
  first, storey 5 (4f to roof) last.

The uncontrolled structure is the bare frame: its AMD quantities are
``None``.  A reduction is ``1 - controlled / uncontrolled`` (0.70 for 70 %),
``None`` where the uncontrolled value is ``None``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.integrate

from .constants import newton_to_kgf
from .records import GroundMotion
from .response import DEFAULT_EVALUATION, Response, prepare_record, simulate, simulate_batch

__all__ = [
    "METRIC_KEYS",
    "PEAK_KEYS",
    "AMD_KEYS",
    "energy_history",
    "structural_response_index",
    "peak_metrics",
    "reductions",
    "response_metrics",
    "batch_metrics",
]

#: Scalar metrics, in the order of reports.
METRIC_KEYS = (
    "roof_abs_accel_peak_m_s2",
    "roof_disp_peak_m",
    "sri",
    "amd_stroke_peak_m",
    "actuator_stroke_peak_m",
    "force_peak_n",
    "force_peak_kgf",
    "power_peak_w",
)
#: Metrics of the device, ``None`` for the uncontrolled structure.
AMD_KEYS = METRIC_KEYS[3:]
#: Every key of :func:`peak_metrics`.
PEAK_KEYS = METRIC_KEYS + ("drift_peaks_m",)


def energy_history(resp: Response) -> np.ndarray:
    """Strain plus kinetic energy of the frame at each sample (J)."""
    x, v = resp.structure_displacements, resp.structure_velocities
    ks, ms = resp.model.Ks, resp.model.Ms
    return 0.5 * (np.einsum("ti,ij,tj->t", x, ks, x) + np.einsum("ti,ij,tj->t", v, ms, v))


def structural_response_index(resp: Response) -> float:
    """SRI: ∫ (strain + kinetic energy of the frame) dt (J·s), trapezoidal rule."""
    return float(scipy.integrate.trapezoid(energy_history(resp), dx=resp.dt))


def _peak(a: np.ndarray) -> float:
    return float(np.max(np.abs(a)))


def peak_metrics(resp: Response) -> dict:
    """The metrics of one response, keys :data:`PEAK_KEYS` (see module docs)."""
    out = {
        "roof_abs_accel_peak_m_s2": _peak(resp.roof_abs_accel),
        "roof_disp_peak_m": _peak(resp.roof_displacement),
        "sri": structural_response_index(resp),
    }
    if resp.controlled:
        force = _peak(resp.force)
        out.update(
            amd_stroke_peak_m=_peak(resp.amd_stroke),
            actuator_stroke_peak_m=_peak(resp.actuator_stroke),
            force_peak_n=force,
            force_peak_kgf=newton_to_kgf(force),
            power_peak_w=_peak(resp.power),
        )
    else:
        out.update(dict.fromkeys(AMD_KEYS))
    out["drift_peaks_m"] = np.max(np.abs(resp.drifts), axis=0).tolist()
    return out


def reductions(controlled: dict, uncontrolled: dict) -> dict:
    """``1 - controlled / uncontrolled`` per key (``None`` where undefined)."""
    out = {}
    for key in PEAK_KEYS:
        c, u = controlled.get(key), uncontrolled.get(key)
        if key == "drift_peaks_m":
            out[key] = None if c is None or u is None else [
                1.0 - ci / ui if ui else None for ci, ui in zip(c, u, strict=True)]
        else:
            out[key] = None if c is None or not u else 1.0 - c / u
    return out


def response_metrics(resp: Response, uncontrolled: Response | None = None) -> dict:
    """Metrics of a response, of the uncontrolled structure, and reductions.

    Parameters
    ----------
    resp : Response
        A controlled response.
    uncontrolled : Response, optional
        The uncontrolled structure under the same record (computed if
        omitted).

    Returns
    -------
    dict
        ``{"controlled": {...}, "uncontrolled": {...}, "reduction": {...}}``
        with the keys :data:`PEAK_KEYS` in each.
    """
    if uncontrolled is None:
        uncontrolled = simulate(None, resp.record, resp.evaluation, model=resp.model,
                                dt=resp.dt)
    ours, bare = peak_metrics(resp), peak_metrics(uncontrolled)
    return {"controlled": ours, "uncontrolled": bare, "reduction": reductions(ours, bare)}


def batch_metrics(
    designs: Sequence,
    record: GroundMotion,
    evaluation: str = DEFAULT_EVALUATION,
    chunk_size: int = 64,
    progress=None,
) -> list[dict]:
    """:func:`peak_metrics` of many designs, simulated in chunks.

    Parameters
    ----------
    designs : sequence of GainDesign
        Sharing one sampling period.
    record : GroundMotion
    evaluation : {"foh", "zoh"}
    chunk_size : int
        Designs simulated at once (memory ``chunk_size x T x 12`` floats).
    progress : callable, optional
        Called with the number of designs done after each chunk (e.g. a
        ``tqdm`` bar's ``update``).

    Returns
    -------
    list of dict
    """
    designs = list(designs)
    if int(chunk_size) != chunk_size or chunk_size < 1:
        raise ValueError(f"chunk_size must be a positive integer, got {chunk_size!r}")
    if designs and designs[0] is not None:
        record = prepare_record(record, designs[0].dt)
    out: list[dict] = []
    for start in range(0, len(designs), int(chunk_size)):
        chunk = designs[start:start + int(chunk_size)]
        out.extend(peak_metrics(r) for r in simulate_batch(chunk, record, evaluation))
        if progress is not None:
            progress(len(chunk))
    return out
