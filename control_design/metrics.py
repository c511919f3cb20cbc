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

The uncontrolled structure is the bare frame: its AMD quantities are
``None``.  A reduction is ``1 - controlled / uncontrolled`` (0.70 for 70 %),
``None`` where the uncontrolled value is ``None``.
"""

from __future__ import annotations

import numpy as np

from . import signals
from .constants import N_STOREYS, newton_to_kgf

#: Output columns of a loop system's projection (:func:`control_design.loop_systems.loop_system`):
#: roof displacement, roof absolute acceleration, AMD stroke, force, roof
#: relative velocity, then the storey drifts from ``OUT_DRIFT``.
OUT_ROOF, OUT_ACC, OUT_STROKE, OUT_FORCE, OUT_RELVEL = range(5)
OUT_DRIFT = 5
N_OUT = 5 + N_STOREYS

__all__ = ["peak_key", "ROOF_ACCELERATION_PEAK", "ROOF_DISPLACEMENT_PEAK", "SRI",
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


def peak_key(signal: str, unit: str) -> str:
    """The name of a peak metric: ``<signal>_peak_<unit>`` (:mod:`control_design.signals`)."""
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


def peak(a: np.ndarray, axis=-1) -> np.ndarray:
    """Maximum of the absolute value over ``axis`` (the samples)."""
    return np.max(np.abs(a), axis=axis)


def sri_of_energy(energy: np.ndarray, dt: float) -> np.ndarray:
    """SRI: the trapezoidal integral of the frame's energy over the last axis (J·s)."""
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
    """:data:`COSIM_METRIC_KEYS` of one set of histories (floats), e.g. of a co-simulation."""
    m = metric_set(roof_abs_accel=np.asarray(roof_absolute_acceleration),
                   roof_displacement=np.asarray(roof_displacement),
                   amd_stroke=np.asarray(amd_stroke), force=np.asarray(force))
    return {key: float(m[key]) for key in COSIM_METRIC_KEYS}


def energy_history(resp) -> np.ndarray:
    """Strain plus kinetic energy of the frame at each sample (J) of a ``Response``."""
    x, v = resp.structure_displacements, resp.structure_velocities
    ks, ms = resp.model.Ks, resp.model.Ms
    return 0.5 * (np.einsum("ti,ij,tj->t", x, ks, x) + np.einsum("ti,ij,tj->t", v, ms, v))


def structural_response_index(resp) -> float:
    """SRI of a ``Response``: ∫ (strain + kinetic energy of the frame) dt (J·s)."""
    return float(sri_of_energy(energy_history(resp), resp.dt))


def amd_metric_key(key: str, j: int, n_amds: int) -> str:
    """The key ``key`` of AMD ``j`` (1-based): unchanged for one AMD, else the suffix
    before ``_peak`` (``amd_stroke_peak_m`` -> ``amd_stroke_2_peak_m``)."""
    if n_amds == 1:
        return key
    head, sep, tail = key.partition("_peak")
    return f"{head}_{j}{sep}{tail}"


def metric_keys(n_amds: int = 1) -> tuple[str, ...]:
    """:data:`METRIC_KEYS` of a model with ``n_amds`` AMDs (each AMD's keys in turn)."""
    structure = tuple(k for k in METRIC_KEYS if k not in AMD_KEYS)
    return structure + tuple(amd_metric_key(key, j, n_amds)
                             for j in range(1, n_amds + 1) for key in AMD_KEYS)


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
    """:func:`peak_metrics` of every member of a ``BatchResponse``, vectorised over it."""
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
    """:func:`peak_metrics` of histories on a uniform grid ``dt``: ``(T, 2 n_dof)``, ``(T,)``."""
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


def saturation_episodes(mask) -> tuple[int, int]:
    """``(episodes, longest)``: runs of True in ``mask`` and the longest, in samples.

    A (T, k) mask (k actuators) counts the samples in which any actuator is limited.
    """
    mask = np.asarray(mask, bool)
    mask = (mask.any(axis=1) if mask.ndim == 2 else mask).astype(np.int8)
    if not mask.any():
        return 0, 0
    edges = np.diff(np.concatenate([[0], mask, [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return int(starts.size), int((ends - starts).max())


def saturation_metrics(resp) -> dict:
    """Counts and durations of saturation, and the peaks the limits bound, of a limited response.

    Returns
    -------
    dict
        ``engine``, ``limits`` (:meth:`ActuatorLimits.as_dict` or None),
        ``actuator_velocity_peak_m_s``, ``controller_force_peak_n``,
        ``end_stop_force_peak_n``, and per limit (``force``, ``velocity``,
        ``stroke``) ``{"samples", "time_s", "episodes", "longest_s"}``:
        samples at which it acted, their total time (samples x Δt), the
        number of separate episodes and the longest one; ``velocity`` also
        has ``unheld_samples``.
    """
    dt = resp.dt
    doc = {
        "engine": resp.engine,
        "limits": None if resp.limits is None else resp.limits.as_dict(),
        "actuator_velocity_peak_m_s": float(np.max(np.abs(resp.actuator_velocity))),
        "controller_force_peak_n": float(np.max(np.abs(resp.controller_force))),
        "end_stop_force_peak_n": float(np.max(np.abs(resp.end_stop_force))),
    }
    for key, mask in (("force", resp.force_saturated), ("velocity", resp.velocity_limited),
                      ("stroke", resp.at_end_stop)):
        episodes, longest = saturation_episodes(mask)
        n = int(np.count_nonzero(np.asarray(mask).reshape(len(mask), -1).any(axis=1)))
        doc[key] = {"samples": n, "time_s": n * dt, "episodes": episodes,
                    "longest_s": longest * dt}
    doc["velocity"]["unheld_samples"] = int(np.count_nonzero(resp.velocity_unheld))
    return doc
