"""Performance measures of an earthquake response and their reductions.

Definitions (SI; peaks are maxima of the absolute value over the samples):

* ``roof_absolute_acceleration_peak_m_s2``: max |ẍ_5 + ẍ_g|, roof absolute acceleration;
* ``roof_displacement_peak_m``: max |x_5|, roof displacement relative to the ground;
* ``sri``: structural response index (J·s), the time integral of the strain
  plus kinetic energy of the frame, the AMD excluded::

      SRI = ∫ (½ x_sᵀ K_s x_s + ½ ẋ_sᵀ M_s ẋ_s) dt      (trapezoidal rule)

  (the paper: "the sum of the strain energy and the kinetic energy of the
  structure during the entire earthquake"; reductions are ratios, so the
  factor ½ and the quadrature do not matter to them);
* ``amd_stroke_peak_m``: max |x_a - x_5|; ``actuator_stroke_peak_m``: the
  same divided by α;
* ``actuator_force_peak_n`` / ``actuator_force_peak_kgf``: max |u| of the actuator;
* ``hydraulic_power_peak_w``: max |u (ẋ_a - ẋ_5) / α|, the hydraulic power of
  section 4.3;
* ``drift_peaks_m``: max |x_i - x_(i-1)| per storey, storey 1 (ground to 1f)
  first, storey 5 (4f to roof) last.

Any building: the roof is floor n and each AMD's stroke and velocity are
relative to its own floor; with k > 1 AMDs each AMD's keys carry its suffix
before ``_peak`` (:func:`amd_metric_key`), and ``drift_peaks_m`` has n entries.
The keys are named in :mod:`control_design.metric_keys`, re-exported here.

The uncontrolled structure is the bare frame: its AMD quantities are
``None``.  A reduction is ``1 - controlled / uncontrolled`` (0.70 for 70 %),
``None`` where the uncontrolled value is ``None``.
"""

from __future__ import annotations

import numpy as np

from .constants import newton_to_kgf
from .metric_keys import (
    ACTUATOR_FORCE_PEAK_KGF,
    ACTUATOR_FORCE_PEAK_N,
    ACTUATOR_STROKE_PEAK,
    AMD_KEYS,
    AMD_STROKE_PEAK,
    COSIM_METRIC_KEYS,
    DRIFT_KEYS,
    DRIFT_PEAKS,
    FORMER_METRIC_KEYS,
    GRID_METRIC_KEYS,
    HYDRAULIC_POWER_PEAK,
    METRIC_KEYS,
    N_OUT,
    OUT_ACC,
    OUT_DRIFT,
    OUT_FORCE,
    OUT_RELVEL,
    OUT_ROOF,
    OUT_STROKE,
    PEAK_KEYS,
    ROOF_ACCELERATION_PEAK,
    ROOF_DISPLACEMENT_PEAK,
    SRI,
    STRUCTURE_KEYS,
    amd_metric_key,
    metric_keys,
    peak_key,
)
from .saturation_counts import saturation_episodes, saturation_metrics

__all__ = ["OUT_ROOF", "OUT_ACC", "OUT_STROKE", "OUT_FORCE", "OUT_RELVEL", "OUT_DRIFT",
           "N_OUT", "peak_key", "ROOF_ACCELERATION_PEAK", "ROOF_DISPLACEMENT_PEAK", "SRI",
           "AMD_STROKE_PEAK", "ACTUATOR_STROKE_PEAK", "ACTUATOR_FORCE_PEAK_N",
           "ACTUATOR_FORCE_PEAK_KGF", "HYDRAULIC_POWER_PEAK", "DRIFT_PEAKS",
           "METRIC_KEYS", "FORMER_METRIC_KEYS", "AMD_KEYS", "PEAK_KEYS", "DRIFT_KEYS",
           "GRID_METRIC_KEYS",
           "STRUCTURE_KEYS", "COSIM_METRIC_KEYS", "peak", "sri_of_energy",
           "structural_response_index", "metric_set", "history_peaks", "energy_history",
           "peak_metrics", "peak_metrics_of_batch", "peak_metrics_of_responses",
           "peak_metrics_on_grid", "reductions",
           "amd_metric_key", "metric_keys",
           "saturation_episodes", "saturation_metrics"]


def peak(a: np.ndarray, axis=-1) -> np.ndarray:
    """Maximum of the absolute value over ``axis`` (the samples).

    Parameters
    ----------
    a : array_like
        Histories.
    axis : int
        The samples' axis.

    Returns
    -------
    ndarray
        ``a``'s shape without ``axis``.
    """
    return np.max(np.abs(a), axis=axis)


def sri_of_energy(energy: np.ndarray, dt: float) -> np.ndarray:
    """SRI: the trapezoidal integral of the frame's energy over the last axis (J·s).

    Parameters
    ----------
    energy : ndarray
        Strain plus kinetic energy of the frame (J), samples on the last axis.
    dt : float
        Sample period (s).

    Returns
    -------
    ndarray
        ``energy``'s shape without its last axis.
    """
    # numpy's trapezoid is scipy.integrate's arithmetic without its 0.16 s import.
    return np.trapezoid(energy, dx=dt, axis=-1)


def metric_set(*, roof_abs_accel=None, roof_displacement=None, amd_stroke=None, force=None,
               relative_velocity=None, alpha=None, energy=None, dt=None,
               drifts=None) -> dict:
    """The metrics of time histories, samples on the last axis (drifts: ``(..., T, 5)``).

    Every history has the same leading shape (one entry per response); each
    metric is an array of that shape.  Only the metrics whose histories are
    given are returned: the roof's with its histories, the AMD's with
    ``amd_stroke`` and ``force``, the
    actuator stroke and power with ``alpha`` (and ``relative_velocity``
    ``ẋ_a - ẋ_f``), the SRI with ``energy`` and ``dt``, the drift peaks with
    ``drifts``.  Definitions: the module docstring.

    Parameters
    ----------
    roof_abs_accel : ndarray, optional
        Roof absolute acceleration (m/s²).
    roof_displacement : ndarray, optional
        Roof displacement relative to the ground (m).
    amd_stroke : ndarray, optional
        AMD stroke ``x_a - x_f`` (m).
    force : ndarray, optional
        Actuator force (N).
    relative_velocity : ndarray, optional
        ``ẋ_a - ẋ_f`` (m/s), for the hydraulic power.
    alpha : float or ndarray, optional
        The pulley ratio α, one per response (leading shape).
    energy : ndarray, optional
        The frame's strain plus kinetic energy (J), for the SRI.
    dt : float, optional
        Sample period (s), with ``energy``.
    drifts : ndarray, optional
        Storey drifts ``(..., T, n)`` (m), storey 1 first.

    Returns
    -------
    dict of str -> ndarray
        The metrics given, in the order of :data:`PEAK_KEYS`.
    """
    out = {}
    if roof_abs_accel is not None:
        out[ROOF_ACCELERATION_PEAK] = peak(roof_abs_accel)
    if roof_displacement is not None:
        out[ROOF_DISPLACEMENT_PEAK] = peak(roof_displacement)
    if energy is not None:
        out[SRI] = sri_of_energy(energy, dt)
    if amd_stroke is not None:
        out[AMD_STROKE_PEAK] = peak(amd_stroke)
        if alpha is not None:
            out[ACTUATOR_STROKE_PEAK] = out[AMD_STROKE_PEAK] / alpha
    if force is not None:
        out[ACTUATOR_FORCE_PEAK_N] = peak(force)
        out[ACTUATOR_FORCE_PEAK_KGF] = newton_to_kgf(out[ACTUATOR_FORCE_PEAK_N])
        if relative_velocity is not None and alpha is not None:
            out[HYDRAULIC_POWER_PEAK] = peak(force * relative_velocity
                                             / np.expand_dims(alpha, -1))
    if drifts is not None:
        out[DRIFT_PEAKS] = peak(drifts, axis=-2)
    return {key: out[key] for key in PEAK_KEYS if key in out}


def history_peaks(roof_displacement, roof_absolute_acceleration, amd_stroke, force) -> dict:
    """:data:`COSIM_METRIC_KEYS` of one set of histories (floats), e.g. of a co-simulation.

    Parameters
    ----------
    roof_displacement : array_like
        Roof displacement relative to the ground (m).
    roof_absolute_acceleration : array_like
        Roof absolute acceleration (m/s²).
    amd_stroke : array_like
        AMD stroke (m).
    force : array_like
        Actuator force (N).

    Returns
    -------
    dict of str -> float
    """
    m = metric_set(roof_abs_accel=np.asarray(roof_absolute_acceleration),
                   roof_displacement=np.asarray(roof_displacement),
                   amd_stroke=np.asarray(amd_stroke), force=np.asarray(force))
    return {key: float(m[key]) for key in COSIM_METRIC_KEYS}


def energy_history(resp) -> np.ndarray:
    """Strain plus kinetic energy of the frame at each sample (J) of a ``Response``.

    Parameters
    ----------
    resp : ResponseHistory or Response
        One response (its structure's displacements, velocities and model).

    Returns
    -------
    ndarray, shape (T,)
    """
    x, v = resp.structure_displacements, resp.structure_velocities
    ks, ms = resp.model.Ks, resp.model.Ms
    return 0.5 * (np.einsum("ti,ij,tj->t", x, ks, x) + np.einsum("ti,ij,tj->t", v, ms, v))


def structural_response_index(resp) -> float:
    """SRI of a ``Response``: ∫ (strain + kinetic energy of the frame) dt (J·s).

    Parameters
    ----------
    resp : ResponseHistory or Response
        One response.

    Returns
    -------
    float
    """
    return float(sri_of_energy(energy_history(resp), resp.dt))


def _state_metrics(states, force, w, dt, models, contact_force) -> dict:
    """:func:`metric_set` of state histories ``(K, T, 2 n_dof)`` of ``models`` (one size).

    ``force`` is ``(K, T)`` for one AMD, ``(K, T, k)`` for k; each AMD's keys
    carry its suffix (:func:`amd_metric_key`).
    """
    m0 = models[0]
    n_dof, k, n = m0.n_dof, m0.n_amds, m0.n_floors
    x_s, v_s = states[:, :, k:k + n], states[:, :, n_dof + k:n_dof + k + n]
    ks = np.stack([m.Ks for m in models])
    ms = np.stack([m.Ms for m in models])
    acc_rows = [m.roof_acceleration_terms() for m in models]
    c_acc = np.stack([r[0] for r in acc_rows])
    d_u = np.stack([r[1] for r in acc_rows])
    d_w = np.array([r[2] for r in acc_rows])
    through_pulley = force if contact_force is None else force + contact_force
    if k == 1:
        roof_acc = ((states @ c_acc[:, :, None])[:, :, 0] + d_u[:, 0][:, None] * through_pulley
                    + d_w[:, None] * w[None, :])
    else:
        roof_acc = ((states @ c_acc[:, :, None])[:, :, 0]
                    + np.einsum("ntp,np->nt", through_pulley, d_u) + d_w[:, None] * w[None, :])
    energy = 0.5 * (_quadratic_form(x_s, ks) + _quadratic_form(v_s, ms))
    out = metric_set(roof_abs_accel=roof_acc, roof_displacement=x_s[:, :, 0], energy=energy,
                     dt=dt)
    out[DRIFT_PEAKS] = _drift_peaks(x_s)  # the last of PEAK_KEYS, as metric_set puts it
    for j in range(k):
        f = k + m0.amd_floor_index(j)
        amd = metric_set(amd_stroke=states[:, :, j] - states[:, :, f],
                         force=force if k == 1 else force[:, :, j],
                         relative_velocity=states[:, :, n_dof + j] - states[:, :, n_dof + f],
                         alpha=np.array([m.amds[j].alpha for m in models]))
        out.update({amd_metric_key(key, j + 1, k): amd[key] for key in AMD_KEYS})
    return out


def _quadratic_form(x: np.ndarray, m: np.ndarray) -> np.ndarray:
    """``xᵀ m x`` of each sample: ``x`` (K, T, n), ``m`` (K, n, n) -> (K, T).

    Through matmul (BLAS), several times faster than einsum; the n products
    of a sample are added column by column, first to last: numpy's sum over
    the short last axis (n = 5) gives the same numbers in twice the time.
    """
    z = x @ m
    np.multiply(z, x, out=z)
    out = z[:, :, 0].copy()
    for i in range(1, z.shape[2]):
        out += z[:, :, i]
    return out


def _drift_peaks(x_s: np.ndarray) -> np.ndarray:
    """``peak(drifts, axis=-2)`` of floor displacements ``(K, T, n)`` (roof first), (K, n).

    The drifts of ``metric_set`` (``x_i - x_(i-1)``, storey 1 first), the same
    subtractions and maxima, taken along contiguous rows of the samples: the
    strided ``np.diff`` of the state's columns took four times as long.
    """
    xt = np.ascontiguousarray(x_s.transpose(0, 2, 1))  # (K, n, T): floor n (roof) first
    d = np.empty(xt.shape)
    d[:, 0] = xt[:, -1]  # storey 1: the first floor against the ground (x_1 - 0 = x_1)
    np.subtract(xt[:, :-1][:, ::-1], xt[:, 1:][:, ::-1], out=d[:, 1:])
    return np.max(np.abs(d, out=d), axis=2)


def _rows(peaks: dict, i: int, n_amds: int, controlled: bool) -> dict:
    row = {key: float(np.atleast_1d(peaks[key])[i]) for key in metric_keys(n_amds)}
    if not controlled:
        row.update(dict.fromkeys(amd_metric_key(key, j, n_amds)
                                 for j in range(1, n_amds + 1) for key in AMD_KEYS))
    row["drift_peaks_m"] = peaks["drift_peaks_m"][i].tolist()
    return row


def peak_metrics_of_batch(batch) -> list[dict]:
    """:func:`peak_metrics` of every member of a ``BatchResponse``, vectorised over it.

    Parameters
    ----------
    batch : BatchResponse
        Responses of one building size to one record.

    Returns
    -------
    list of dict
        One per member, with ``stable`` besides the metrics.
    """
    peaks = _state_metrics(batch.states, batch.force, batch.record.accel, batch.record.dt,
                           batch.models, batch.contact_force)
    k = batch.models[0].n_amds
    out = []
    for i, design in enumerate(batch.designs):
        row = _rows(peaks, i, k, design is not None)
        row["stable"] = bool(batch.stable[i])
        out.append(row)
    return out


def peak_metrics(resp) -> dict:
    """The metrics of one ``Response``: keys :data:`PEAK_KEYS` (one AMD; module docs)
    or :func:`metric_keys` and ``drift_peaks_m`` (several).

    Parameters
    ----------
    resp : ResponseHistory or Response
        One response.

    Returns
    -------
    dict
    """
    contact = resp.extra.get("contact_force_n")
    peaks = _state_metrics(resp.state_history[None], resp.force[None], resp.record.accel,
                           resp.record.dt, [resp.model],
                           None if contact is None else np.asarray(contact)[None])
    return _rows(peaks, 0, resp.model.n_amds, resp.design is not None)


def peak_metrics_of_responses(responses, chunk: int = 32) -> list[dict]:
    """:func:`peak_metrics` of each of ``responses`` (one building size), ``chunk`` at a time.

    One vectorised computation per chunk instead of one per response: each
    response's metrics are the same numbers (every product and reduction runs
    along one response's own samples).

    Parameters
    ----------
    responses : iterable of ResponseHistory or Response
        Responses of buildings of one size.
    chunk : int
        Responses computed together.

    Returns
    -------
    list of dict
        One per response, in order.
    """
    responses = list(responses)
    out: list[dict] = []
    for start in range(0, len(responses), int(chunk)):
        part = responses[start:start + int(chunk)]
        contact = [r.extra.get("contact_force_n") for r in part]
        if any(c is None for c in contact):
            contact = None if all(c is None for c in contact) else [
                np.zeros_like(np.asarray(r.force, float)) if c is None else c
                for r, c in zip(part, contact, strict=True)]
        first = part[0]
        if any(r.record.dt != first.record.dt or (r.record.accel is not first.record.accel
               and not np.array_equal(r.record.accel, first.record.accel)) for r in part):
            out.extend(peak_metrics(r) for r in part)  # different records: one by one
            continue
        peaks = _state_metrics(np.stack([r.state_history for r in part]),
                               np.stack([r.force for r in part]), first.record.accel,
                               first.record.dt, [r.model for r in part],
                               None if contact is None else np.stack(contact))
        out.extend(_rows(peaks, i, first.model.n_amds, r.design is not None)
                   for i, r in enumerate(part))
    return out


def peak_metrics_on_grid(states, force, ground, dt: float, model, controlled: bool) -> dict:
    """:func:`peak_metrics` of histories on a uniform grid ``dt``.

    Parameters
    ----------
    states : array_like, shape (T, 2 n_dof)
        The state ``[x; ẋ]`` at each sample.
    force : array_like, shape (T,) or (T, k)
        Actuator force (N).
    ground : array_like, shape (T,)
        Ground acceleration (m/s²).
    dt : float
        Sample period (s).
    model : HPAMDModel
        The building.
    controlled : bool
        False: the AMD quantities are ``None`` (the bare frame).

    Returns
    -------
    dict
    """
    peaks = _state_metrics(np.asarray(states)[None], np.asarray(force)[None],
                           np.asarray(ground), dt, [model], None)
    return _rows(peaks, 0, model.n_amds, controlled)


def _amds_of(*metrics: dict) -> int:
    """Number of AMDs whose keys a metrics dict carries (1: the unsuffixed keys)."""
    k = 1
    while any(amd_metric_key(AMD_KEYS[0], k + 1, k + 1) in m for m in metrics):
        k += 1
    return k


def reductions(controlled: dict, uncontrolled: dict) -> dict:
    """``1 - controlled / uncontrolled`` per key (``None`` where undefined).

    The keys are those of the metrics: :data:`PEAK_KEYS` for one AMD,
    :func:`metric_keys` and ``drift_peaks_m`` for several (each AMD's suffix).

    Parameters
    ----------
    controlled, uncontrolled : dict
        Metrics of the two responses (:func:`peak_metrics`).

    Returns
    -------
    dict
        ``drift_peaks_m``: one reduction per storey.
    """
    out = {}
    for key in metric_keys(_amds_of(controlled, uncontrolled)) + PEAK_KEYS[len(METRIC_KEYS):]:
        c, u = controlled.get(key), uncontrolled.get(key)
        if key == "drift_peaks_m":
            out[key] = None if c is None or u is None else [
                1.0 - ci / ui if ui else None for ci, ui in zip(c, u, strict=True)]
        else:
            out[key] = None if c is None or not u else 1.0 - c / u
    return out
