"""How often and how long an actuator's limits acted in a limited response.

The saturation counts of the saturating engine's responses (force,
velocity, end stops), numpy only; :mod:`control_design.metrics` re-exports
them beside the peaks.
"""

from __future__ import annotations

import numpy as np

__all__ = ["saturation_episodes", "saturation_metrics"]


def saturation_episodes(mask) -> tuple[int, int]:
    """``(episodes, longest)``: runs of True in ``mask`` and the longest, in samples.

    A (T, k) mask (k actuators) counts the samples in which any actuator is limited.

    Parameters
    ----------
    mask : array_like of bool, shape (T,) or (T, k)
        Where a limit acted.

    Returns
    -------
    episodes : int
    longest : int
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

    Parameters
    ----------
    resp : Response
        A response of the saturating engine (its limits' flags and forces).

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
