"""The cases of a study's yielding buildings: each through the hysteretic response.

A building with ``[hysteresis]`` has no batched engine (its loop is not
linear), so each of its cases runs
:func:`control_design.hysteretic_response.simulate_hysteretic` (the design's
law, delay included, on the building at its initial stiffness; the
uncontrolled case on the bare building) and its metrics are
:func:`~control_design.hysteretic_response.hysteretic_peak_metrics`, as
``hpamd simulate --structure`` reports them.  The chunks run on Dask like the
linear ones (:func:`run_hysteretic_chunk` is the worker's function).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..hysteretic_response import DivergenceError, hysteretic_peak_metrics, simulate_hysteretic
from ..metrics import DRIFT_PEAKS, METRIC_KEYS
from ..records import GroundMotion
from .buildings import HYSTERETIC_SUMMARY_KEYS, drift_keys
from .plan import chunk_name
from .schedulers import single_threaded_blas

__all__ = ["HystereticTask", "HystereticSetup", "plan_hysteretic_chunks",
           "run_hysteretic_chunk", "study_row"]

#: Most hysteretic cases per chunk: each takes 15-80 ms over El Centro, so that a
#: chunk's result reaches the progress bar (and its file the disk) every second or so.
HYSTERETIC_CHUNK = 16


@dataclass(frozen=True)
class HystereticTask:
    """One chunk of a study's hysteretic cases.

    Attributes
    ----------
    key : str
        The chunk's name (a hash of its case keys).
    dt : float
        Sampling interval (s).
    keys : tuple of str
        Case keys.
    loops : tuple of int
        Each case's loop (an index of :attr:`HystereticSetup.controllers`, or of
        :attr:`HystereticSetup.bare` for an uncontrolled case).
    records : tuple of int
        Index of each case's record.
    """

    key: str
    dt: float
    keys: tuple[str, ...]
    loops: tuple[int, ...]
    records: tuple[int, ...]


@dataclass(frozen=True)
class HystereticSetup:
    """What a worker needs to run hysteretic cases, sent to every worker once.

    Attributes
    ----------
    controllers : dict
        ``loop index -> (GainDesign, DelayedLaw, Hysteresis)`` of the controlled loops.
    bare : dict
        ``loop index -> (HPAMDModel, Hysteresis)`` of the uncontrolled buildings.
    substeps : int
        Substeps per sample of the integrator.
    """

    controllers: dict
    bare: dict
    substeps: int


def plan_hysteretic_chunks(cases: list[tuple[str, int, int]], chunk_cases: int,
                           dt: float) -> list[HystereticTask]:
    """Chunks of ``(key, loop, record)`` hysteretic cases.

    Parameters
    ----------
    cases : list of tuple
        ``(case key, loop index, record index)`` of each case.
    chunk_cases : int
        Most cases per chunk (at most :data:`HYSTERETIC_CHUNK` are taken).
    dt : float
        Sampling interval (s).

    Returns
    -------
    list of HystereticTask
    """
    size = max(1, min(int(chunk_cases), HYSTERETIC_CHUNK))
    items = sorted(cases, key=lambda c: (c[1], c[2], c[0]))
    tasks = []
    for start in range(0, len(items), size):
        part = items[start:start + size]
        keys = tuple(c[0] for c in part)
        tasks.append(HystereticTask(key=chunk_name(keys), dt=dt, keys=keys,
                                    loops=tuple(c[1] for c in part),
                                    records=tuple(c[2] for c in part)))
    return tasks


def study_row(metrics: dict, n_floors: int) -> dict:
    """The study columns of :func:`~control_design.hysteretic_response.hysteretic_peak_metrics`.

    Parameters
    ----------
    metrics : dict
        The metrics of one hysteretic response (None for an uncontrolled device metric).
    n_floors : int
        Storeys of the building.

    Returns
    -------
    dict
        ``column -> float`` (NaN for None): :data:`control_design.metrics.METRIC_KEYS`,
        the drift peaks and the columns of
        :func:`control_design.sweep.buildings.hysteretic_keys`.
    """
    nan = float("nan")
    row = {k: nan if metrics[k] is None else float(metrics[k]) for k in METRIC_KEYS}
    row.update(zip(drift_keys(n_floors), map(float, metrics[DRIFT_PEAKS]), strict=True))
    residual = np.asarray(metrics["residual_drift_m"], float)
    summary = (max(metrics["ductility"]), metrics["hysteretic_energy_total_j"],
               float(np.max(np.abs(residual))), metrics["yielded_storeys"])
    row.update(zip(HYSTERETIC_SUMMARY_KEYS, map(float, summary), strict=True))
    for i in range(n_floors):
        row[f"ductility_{i + 1}"] = float(metrics["ductility"][i])
        row[f"hysteretic_energy_{i + 1}_j"] = float(metrics["hysteretic_energy_j"][i])
        row[f"residual_drift_{i + 1}_m"] = float(residual[i])
    return row


def run_hysteretic_chunk(task: HystereticTask, setup: HystereticSetup, records: list) -> dict:
    """Worker side: the metrics of one chunk of hysteretic cases.

    Parameters
    ----------
    task : HystereticTask
        The chunk's cases.
    setup : HystereticSetup
        The designs, laws, bare buildings and their hysteresis.
    records : list of ndarray
        Ground accelerations of the study's records (m/s²), at the study's Δt.

    Returns
    -------
    dict
        ``case_key``, one column per metric (SI; NaN where a case diverged) and
        ``diverged``: per case, the one-line message of a run that diverged, or "".
    """
    rows, diverged = [], []
    with single_threaded_blas():
        for loop, rec in zip(task.loops, task.records, strict=True):
            motion = GroundMotion(name="record", dt=task.dt, accel=records[rec])
            if loop in setup.controllers:
                design, law, hysteresis = setup.controllers[loop]
                model, kwargs = design.model, {"law": law}
            else:
                model, hysteresis = setup.bare[loop]
                design, kwargs = None, {"model": model, "dt": task.dt}
            try:
                h = simulate_hysteretic(design, motion, hysteresis, substeps=setup.substeps,
                                        **kwargs)
            except DivergenceError as exc:
                rows.append({})
                diverged.append(str(exc))
                continue
            rows.append(study_row(hysteretic_peak_metrics(h), model.n_floors))
            diverged.append("")
    columns = sorted({k for r in rows for k in r})
    nan = float("nan")
    out = {k: np.array([r.get(k, nan) for r in rows]) for k in columns}
    return {"case_key": list(task.keys), **out, "diverged": diverged}
