"""Chunks of a study: cases grouped by system order, one result file each.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass


@dataclass
class PreparedStudy:
    """A study's designs, loops and cases, before any file is written.

    ``records`` and ``points`` are the study's records and design points;
    ``point_loop[i]`` is the loop of point i, with its ``radius`` and
    ``stable``; ``case_rows`` are ``(case key, point, record)``, and
    ``base_keys[record]`` the key of the record's uncontrolled case.

    Attributes
    ----------
    records : list
        The study's records.
    points : list of DesignPoint
        The study's design points.
    designs : list
        Gain design of each point.
    point_loop : list of int
        Index of each point's closed loop.
    radius : list of float
        Spectral radius of each loop (dimensionless).
    stable : list of bool
        Whether each loop is stable.
    position : dict
        ``loop index -> (order, index in its stack)``.
    stacks : dict
        Stacked loops, by order (:func:`stack_systems`).
    case_rows : list of tuple
        ``(case key, point index, record index)`` of every controlled case.
    base_keys : dict
        ``(building, record index) -> case key`` of the uncontrolled cases.
    all_cases : list of tuple
        ``(case key, loop index, record index)`` of the cases to run.
    wanted : set of str
        Their case keys.
    hysteretic : HystereticSetup or None
        The controllers and bare buildings of the loops whose building has
        ``[hysteresis]`` (:mod:`control_design.sweep.hysteretic_cases`); their
        cases run through the hysteretic response, not the batched engine.
    """

    records: object
    points: object
    designs: object
    point_loop: object
    radius: object
    stable: object
    position: object
    stacks: object
    case_rows: object
    base_keys: object
    all_cases: object
    wanted: object
    hysteretic: object = None


@dataclass(frozen=True)
class ChunkTask:
    """One chunk of a study's cases, of one loop order, as a worker runs it.

    Attributes
    ----------
    key : str
        The chunk's name (a hash of its case keys).
    order : tuple of int
        The stack its loops are in (state order and output count).
    dt : float
        Sampling interval (s).
    keys : tuple of str
        Case keys.
    systems : tuple of int
        Index of each case's loop in the stack.
    records : tuple of int
        Index of each case's record.
    """
    key: str
    order: int
    dt: float
    keys: tuple[str, ...]
    systems: tuple[int, ...]  # index into the order's system stack
    records: tuple[int, ...]


def chunk_name(keys: Sequence[str]) -> str:
    """The name of a chunk: ``chunk-`` and a hash of its case keys.

    Parameters
    ----------
    keys : sequence of str
        The chunk's case keys.

    Returns
    -------
    str
    """
    h = hashlib.sha256("\n".join(keys).encode()).hexdigest()[:16]
    return f"chunk-{h}"


def plan_chunks(cases: list[tuple[str, int, int, int, int]], chunk_cases: int,
          dt: float) -> list[ChunkTask]:
    """Chunks of (key, order, system, record, length) cases, one order and length each.

    Parameters
    ----------
    cases : list of tuple
        ``(key, order, system, record, length)`` of each case, length in samples.
    chunk_cases : int
        Most cases per chunk.
    dt : float
        Sampling interval (s).

    Returns
    -------
    list of ChunkTask
    """
    groups: dict[tuple[int, int], list] = {}
    for key, order, system, rec, length in cases:
        groups.setdefault((order, length), []).append((system, rec, key))
    tasks = []
    for (order, _length), items in sorted(groups.items()):
        items.sort()
        for start in range(0, len(items), chunk_cases):
            part = items[start:start + chunk_cases]
            keys = tuple(k for _, _, k in part)
            tasks.append(ChunkTask(key=chunk_name(keys), order=order, dt=dt, keys=keys,
                               systems=tuple(s for s, _, _ in part),
                               records=tuple(r for _, r, _ in part)))
    return tasks
