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
import scipy.linalg

from .constants import N_STOREYS, newton_to_kgf
from .lifted import lifted_operators, lifted_recursion_cases
from .loops import (
    DEFAULT_EVALUATION,
    N_OUT,
    OUT_ACC,
    OUT_DRIFT,
    OUT_FORCE,
    OUT_RELVEL,
    OUT_ROOF,
    OUT_STROKE,
)
from .model import HPAMDModel
from .records import GroundMotion, scale_time
from .response import BatchResponse, Response, prepare_record, simulate, simulate_batch
from .validation import (
    check_finite_array,
)

__all__ = ["GRID_METRIC_KEYS", "DRIFT_KEYS", "STRUCTURE_KEYS", "case_metrics", "METRIC_KEYS",
           "PEAK_KEYS", "AMD_KEYS", "energy_history", "structural_response_index", "peak_metrics",
           "reductions", "response_metrics", "batch_metrics"]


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


#: Per-storey drift peaks as scalar columns (storey 1 = ground to 1f).
DRIFT_KEYS = tuple(f"drift_peak_{i}_m" for i in range(1, N_STOREYS + 1))

#: Every scalar metric computed here: :data:`control_design.metrics.METRIC_KEYS`
#: and the drift peaks, one column per storey.
GRID_METRIC_KEYS = tuple(METRIC_KEYS) + DRIFT_KEYS

#: Metrics that the uncontrolled structure has too (reductions exist for them).
STRUCTURE_KEYS = ("roof_abs_accel_peak_m_s2", "roof_disp_peak_m", "sri") + DRIFT_KEYS
#: Cases simulated at once by :func:`case_metrics`: about 10 MB of states
#: for El Centro, which stays in cache (measured: 16 cases run about 1.8x
#: faster per case than 128).
_BATCH = 16


def case_metrics(systems: dict, index, W, dt: float, ops: dict | None = None,
                 batch: int = _BATCH) -> dict:
    """Every metric (keys :data:`GRID_METRIC_KEYS`) of a list of cases.

    Parameters
    ----------
    systems : dict
        :func:`stack_systems` of ``S`` systems of one order.
    index : array_like of int, shape (K,)
        The system of each case.
    W : array_like, shape (K, T)
        The ground acceleration (m/s²) of each case at the controller's Δt;
        all cases of a call have the same number of samples ``T``.
    dt : float
        Sampling period (s).
    ops : dict, optional
        :func:`lifted_operators` of ``systems`` (computed if omitted).
    batch : int
        Cases simulated at once (memory and cache: about ``batch x T x 34``
        floats); the results do not depend on it.

    Returns
    -------
    dict
        ``key -> ndarray (K,)``; the device metrics are NaN for uncontrolled
        systems.

    Notes
    -----
    Same definitions as :func:`control_design.metrics.peak_metrics`: peaks
    of absolute values over the samples, SRI by the trapezoidal rule.
    """
    index = np.asarray(index, dtype=int)
    W = check_finite_array("W", W, ndim=2)
    K = W.shape[0]
    if index.shape != (K,):
        raise ValueError(f"index must have {K} entries, got shape {index.shape}")
    if ops is None:
        ops = lifted_operators(systems["A"], systems["F1"], systems["F0"])
    out = {key: np.empty(K) for key in GRID_METRIC_KEYS}
    for start in range(0, K, int(batch)):
        part = slice(start, min(K, start + int(batch)))
        for key, value in _metrics_of_batch(systems, ops, index[part], W[part], dt).items():
            out[key][part] = value
    return out


def _metrics_of_batch(systems, ops, index, W, dt) -> dict:
    K, T = W.shape
    z = lifted_recursion_cases(ops, index, W)
    R, n = z.shape[1:]
    z = z[:, :T - 1]  # z[1] .. z[T-1]
    proj = np.concatenate([systems["outputs"], systems["energy"]], axis=2)[index]
    Y = np.matmul(z, proj)  # (K, T-1, outputs + n)
    energy = np.einsum("ktj,ktj->kt", Y[..., N_OUT:], z)
    Y = Y[..., :N_OUT]
    ground = systems["accel_ground"][index]
    Y[..., OUT_ACC] += ground[:, None] * W[:, 1:]
    power = np.abs(Y[..., OUT_FORCE] * Y[..., OUT_RELVEL]).max(axis=1)
    peaks = np.abs(Y).max(axis=1)  # (K, outputs)

    out = {}
    # Sample 0 is at rest (z = 0): only the ground term of the acceleration.
    out["roof_abs_accel_peak_m_s2"] = np.maximum(peaks[:, OUT_ACC], np.abs(ground * W[:, 0]))
    out["roof_disp_peak_m"] = peaks[:, OUT_ROOF]
    # Trapezoid over samples 0 .. T-1 with E[0] = 0: dt (Σ E - E[T-1]/2).
    out["sri"] = dt * (energy.sum(axis=1) - 0.5 * energy[:, -1])
    stroke, force = peaks[:, OUT_STROKE], peaks[:, OUT_FORCE]
    alpha = systems["alpha"][index]
    device = {
        "amd_stroke_peak_m": stroke,
        "actuator_stroke_peak_m": stroke / alpha,
        "force_peak_n": force,
        "force_peak_kgf": newton_to_kgf(force),
        "power_peak_w": power / alpha,
    }
    unc = ~systems["controlled"][index]
    for key, value in device.items():
        value = np.array(value, dtype=float)
        value[unc] = np.nan
        out[key] = value
    for i, key in enumerate(DRIFT_KEYS):
        out[key] = peaks[:, OUT_DRIFT + i]
    return out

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


def peak_metrics_of_batch(batch: BatchResponse) -> list[dict]:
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
    through_pulley = force if batch.contact_force is None else force + batch.contact_force
    roof_acc = ((states @ c_acc[:, :, None])[:, :, 0]
                + np.array([r[1] for r in acc_rows])[:, None] * through_pulley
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
                          spectral_radius=np.array([resp.extra.get("spectral_radius", 1.0)]),
                          contact_force=None if "contact_force_n" not in resp.extra else
                          np.asarray(resp.extra["contact_force_n"])[None])
    row = peak_metrics_of_batch(batch)[0]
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
    time_scale: float = 1.0,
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
    time_scale : float
        Multiply the record's time axis by this factor first (default 1).

    Returns
    -------
    list of dict
        Keys :data:`PEAK_KEYS` and ``"stable"``; the metrics of an unstable
        closed loop are NaN.
    """
    designs = list(designs)
    if int(chunk_size) != chunk_size or chunk_size < 1:
        raise ValueError(f"chunk_size must be a positive integer, got {chunk_size!r}")
    record = scale_time(record, time_scale)
    if designs and designs[0] is not None:
        record = prepare_record(record, designs[0].dt)
    out: list[dict] = []
    for start in range(0, len(designs), int(chunk_size)):
        chunk = designs[start:start + int(chunk_size)]
        out.extend(peak_metrics_of_batch(simulate_batch(chunk, record, evaluation)))
        if progress is not None:
            progress(len(chunk))
    return out
