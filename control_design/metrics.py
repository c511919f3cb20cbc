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

from .constants import N_STOREYS, newton_to_kgf
from .model import HPAMDModel
from .records import GroundMotion
from .response import (
    DEFAULT_EVALUATION,
    BatchResponse,
    Response,
    prepare_record,
    simulate,
    simulate_batch,
)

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


def _peak(a: np.ndarray, axis=-1) -> np.ndarray:
    return np.max(np.abs(a), axis=axis)


def _batch_peak_metrics(batch: BatchResponse) -> list[dict]:
    """:func:`peak_metrics` of every member of a batch, vectorised over it."""
    states, force, w = batch.states, batch.force, batch.record.accel
    n = HPAMDModel.n_dof
    x_s, v_s = states[:, :, 1:1 + N_STOREYS], states[:, :, n + 1:n + 1 + N_STOREYS]
    models = batch.models
    ks = np.stack([m.Ks for m in models])
    ms = np.stack([m.Ms for m in models])
    alpha = np.array([m.alpha for m in models])
    acc_rows = []
    for m in models:
        cy, dy = m.output_matrices()
        row = m.output_names.index("roof_abs_accel")
        acc_rows.append((cy[row], dy[row, 0], dy[row, 1]))
    c_acc = np.stack([r[0] for r in acc_rows])
    roof_acc = ((states @ c_acc[:, :, None])[:, :, 0]
                + np.array([r[1] for r in acc_rows])[:, None] * force
                + np.array([r[2] for r in acc_rows])[:, None] * w[None, :])
    # Quadratic forms through matmul (BLAS), several times faster than einsum.
    energy = 0.5 * (np.sum((x_s @ ks) * x_s, axis=2) + np.sum((v_s @ ms) * v_s, axis=2))
    sri = scipy.integrate.trapezoid(energy, dx=batch.record.dt, axis=1)
    stroke = states[:, :, 0] - states[:, :, 1]
    power = force * (states[:, :, n] - states[:, :, n + 1]) / alpha[:, None]
    drifts = np.diff(x_s[:, :, ::-1], axis=2, prepend=0.0)  # storey 1 (ground-1f) first
    peaks = {
        "roof_abs_accel_peak_m_s2": _peak(roof_acc),
        "roof_disp_peak_m": _peak(x_s[:, :, 0]),
        "sri": sri,
        "amd_stroke_peak_m": _peak(stroke),
        "actuator_stroke_peak_m": _peak(stroke) / alpha,
        "force_peak_n": _peak(force),
        "force_peak_kgf": newton_to_kgf(_peak(force)),
        "power_peak_w": _peak(power),
    }
    drift_peaks = _peak(drifts, axis=1)
    out = []
    for i, design in enumerate(batch.designs):
        row = {key: float(np.atleast_1d(peaks[key])[i]) for key in METRIC_KEYS}
        if design is None:
            row.update(dict.fromkeys(AMD_KEYS))
        row["drift_peaks_m"] = drift_peaks[i].tolist()
        row["stable"] = bool(batch.stable[i])
        out.append(row)
    return out


def peak_metrics(resp: Response) -> dict:
    """The metrics of one response, keys :data:`PEAK_KEYS` (see module docs)."""
    batch = BatchResponse(designs=[resp.design], models=[resp.model],
                          evaluation=resp.evaluation, record=resp.record,
                          states=resp.states[None], force=resp.force[None],
                          stable=np.array([resp.extra.get("stable", True)]),
                          spectral_radius=np.array([resp.extra.get("spectral_radius", 1.0)]))
    row = _batch_peak_metrics(batch)[0]
    del row["stable"]
    return row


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
        Keys :data:`PEAK_KEYS` and ``"stable"``; the metrics of an unstable
        closed loop are NaN.
    """
    designs = list(designs)
    if int(chunk_size) != chunk_size or chunk_size < 1:
        raise ValueError(f"chunk_size must be a positive integer, got {chunk_size!r}")
    if designs and designs[0] is not None:
        record = prepare_record(record, designs[0].dt)
    out: list[dict] = []
    for start in range(0, len(designs), int(chunk_size)):
        chunk = designs[start:start + int(chunk_size)]
        out.extend(_batch_peak_metrics(simulate_batch(chunk, record, evaluation)))
        if progress is not None:
            progress(len(chunk))
    return out
