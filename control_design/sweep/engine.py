"""The study engine: cases (a system and a ground motion each) through the closed-loop
recursion, straight to their metrics (:func:`case_metrics`).

The engine is the core's choice by size for cases with one input each
(:data:`control_design.lifted.LIFTED_MAX_STATES_CASES`, the batch counterpart
of ``LIFTED_MAX_STATES`` of :func:`control_design.lifted.recursion`): the
lifted recursion for the paper's loop and buildings up to that many states,
the step loop above it, where lifting costs more than it saves.
"""

from __future__ import annotations

import numpy as np

from ..lifted import (
    LIFTED_MAX_STATES_CASES,
    lifted_operators,
    lifted_recursion_cases,
    step_recursion_inputs,
)
from ..metrics import (
    AMD_KEYS,
    METRIC_KEYS,
    OUT_ACC,
    OUT_DRIFT,
    OUT_FORCE,
    OUT_RELVEL,
    OUT_ROOF,
    OUT_STROKE,
    metric_set,
)
from ..validation import check_finite_array
from .buildings import drift_keys
from .plan import ChunkTask
from .schedulers import single_threaded_blas

__all__ = ["case_metrics", "run_chunk", "lifts"]

#: Cases simulated at once by :func:`case_metrics`: about 10 MB of states
#: for El Centro, which stays in cache (measured: 16 cases run about 1.8x
#: faster per case than 128).
_BATCH = 16


def lifts(systems: dict) -> bool:
    """Whether the cases of ``systems`` (:func:`stack_systems`) run on the lifted engine.

    Parameters
    ----------
    systems : dict
        Stacked closed loops of one order (:func:`stack_systems`).

    Returns
    -------
    bool
    """
    return systems["A"].shape[1] <= LIFTED_MAX_STATES_CASES


def case_metrics(systems: dict, index, W, dt: float, ops: dict | None = None,
                 batch: int = _BATCH) -> dict:
    """Every metric (keys :data:`GRID_METRIC_KEYS`, drifts for every storey) of a list
    of cases.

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
        :func:`lifted_operators` of ``systems`` (computed if omitted and
        :func:`lifts`; unused by the step loop of larger systems).
    batch : int
        Cases simulated at once (memory and cache: about ``batch x T x 3 N``
        floats for systems of order ``N``); the results do not depend on it.

    Returns
    -------
    dict
        ``key -> ndarray (K,)``; the device metrics are NaN for uncontrolled
        systems.

    Notes
    -----
    The metrics are :func:`control_design.metrics.metric_set` of the
    projected histories, the definitions of every response.
    """
    index = np.asarray(index, dtype=int)
    W = check_finite_array("W", W, ndim=2)
    K = W.shape[0]
    if index.shape != (K,):
        raise ValueError(f"index must have {K} entries, got shape {index.shape}")
    if ops is None and lifts(systems):
        ops = lifted_operators(systems["A"], systems["F1"], systems["F0"])
    factors = _energy_factors(systems["energy"])
    out: dict = {}
    for start in range(0, K, int(batch)):
        part = slice(start, min(K, start + int(batch)))
        for key, value in _metrics_of_batch(systems, ops, index[part], W[part], dt,
                                            factors).items():
            out.setdefault(key, np.empty(K))[part] = value
    return out


def _states(systems, ops, index, W) -> np.ndarray:
    """``z[1] .. z[T-1]`` of each case (``z[0] = 0``, the structure at rest)."""
    T = W.shape[1]
    if ops is not None:
        return lifted_recursion_cases(ops, index, W)[:, :T - 1]
    z = np.empty((index.size, T - 1, systems["A"].shape[1]))
    for s in np.unique(index):  # the cases of one system: one product a step
        rows = np.flatnonzero(index == s)
        z[rows] = step_recursion_inputs(systems["A"][s], systems["F1"][s], systems["F0"][s],
                                        W[rows])[:, 1:]
    return z


def _energy_factors(energy: np.ndarray) -> np.ndarray:
    """``F`` (S, N, r) with ``energy = F Fᵀ``: the frame's energy as a sum of r squares.

    ``energy`` is ``½ blockdiag(K_s, M_s)`` on the frame's states (positive
    semi-definite, rank ``r = 2 n_floors``): its eigenvectors scaled by the
    square roots of the r non-zero eigenvalues.  The squares are then rows of
    the one product that gives the outputs (:func:`_metrics_of_batch`),
    instead of two more products and a reduction over the samples.
    """
    lam, Q = np.linalg.eigh(energy)
    r = int(np.max(np.sum(lam > 1e-12 * lam[..., -1:], axis=-1)))
    return Q[..., -r:] * np.sqrt(np.clip(lam[..., -r:], 0.0, None))[..., None, :]


def _metrics_of_batch(systems, ops, index, W, dt, factors) -> dict:
    K, T = W.shape
    z = _states(systems, ops, index, W)
    n_out = systems["outputs"].shape[2]  # OUT_DRIFT + the building's storeys
    maps = np.concatenate([systems["outputs"][index], factors[index]], axis=2)
    # Samples last (K, outputs + squares, T-1): each signal a contiguous row.
    Y = np.matmul(maps.transpose(0, 2, 1), z.transpose(0, 2, 1))
    squares = Y[:, n_out:]
    with np.errstate(invalid="ignore", over="ignore"):  # non-finite cases: named later
        energy = np.sum(squares * squares, axis=1)
    ground = systems["accel_ground"][index]
    Y[:, OUT_ACC] += ground[:, None] * W[:, 1:]
    at_rest = np.zeros((K, 1))
    m = metric_set(
        # Sample 0: only the ground term of the acceleration; every state is 0.
        roof_abs_accel=np.concatenate([(ground * W[:, 0])[:, None], Y[:, OUT_ACC]], axis=1),
        roof_displacement=Y[:, OUT_ROOF], amd_stroke=Y[:, OUT_STROKE],
        force=Y[:, OUT_FORCE], relative_velocity=Y[:, OUT_RELVEL],
        alpha=systems["alpha"][index], energy=np.concatenate([at_rest, energy], axis=1), dt=dt,
        drifts=Y[:, OUT_DRIFT:n_out].transpose(0, 2, 1))
    unc = ~systems["controlled"][index]
    out = {}
    for key in METRIC_KEYS:
        value = np.array(m[key], dtype=float)
        if key in AMD_KEYS:
            value[unc] = np.nan
        out[key] = value
    for i, key in enumerate(drift_keys(n_out - OUT_DRIFT)):
        out[key] = m["drift_peaks_m"][:, i]
    return out


def run_chunk(task: ChunkTask, systems: dict, records: list) -> dict:
    """Worker side: the metrics of one chunk of a study.

    Here rather than in :mod:`control_design.sweep.run` so that a Dask
    worker, which imports this module to unpickle the function, loads numpy
    and scipy only (no python-control, no matplotlib: about a second saved
    per worker).

    Parameters
    ----------
    task : ChunkTask
        The chunk's cases.
    systems : dict
        The stacked closed loops, by order (:func:`stack_systems`).
    records : list of ndarray
        Ground accelerations of the study's records (m/s²).

    Returns
    -------
    dict
        ``case_key`` and one metric column (SI) per metric.
    """
    stack = systems[task.order]
    used, local = np.unique(np.asarray(task.systems), return_inverse=True)
    sub = {k: v[used] for k, v in stack.items()}
    W = np.stack([records[i] for i in task.records])
    with single_threaded_blas():
        ops = lifted_operators(sub["A"], sub["F1"], sub["F0"]) if lifts(sub) else None
        metrics = case_metrics(sub, local, W, task.dt, ops=ops)
    return {"case_key": list(task.keys), **metrics}
