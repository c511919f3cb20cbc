"""The work a study asks for, counted from its description before any of it is done.

A study's cases are its design points (the product of the grid's axes) times
its records (files × their PGA values, the matching files of a folder,
the synthetic motions, each at every intensity), and both are counted without building either, so
that a grid of a billion points is refused as fast as one of ten.
"""

from __future__ import annotations

import fnmatch
import math
from pathlib import Path

from ..constants import N_STOREYS
from ..work_limits import count_problem, matrix_mb, steps_in
from .checks import Problems

__all__ = ["count_design_points", "count_records", "check_study_size", "check_loop_memory"]


def count_design_points(grid: dict[str, list]) -> int:
    """Points of the grid's cross product (building × AMD floor × α × m_a × coupling ×
    law × delay × R).

    Parameters
    ----------
    grid : dict of str to list
        The study's ``[grid]``, each axis a list of values.

    Returns
    -------
    int
    """
    r = grid.get("r", grid.get("r_paper", []))
    return math.prod(len(grid[k]) for k in ("alpha", "mass", "coupling", "law", "delay")) \
        * len(r) * len(grid.get("building", [None])) * len(grid.get("amd_floor", [None]))


def check_loop_memory(p: Problems, grid: dict[str, list], buildings: dict, dt: float) -> None:
    """Add a problem if the study's closed loops would take more than the ``matrix_mb`` limit.

    Every design point's loop is kept for the run: three matrices of its order
    (the state matrix, the energy form, the outputs), the order being twice
    the building's floors plus AMD and the longest delay line.  Counted from
    the grid, before any design.

    Parameters
    ----------
    p : Problems
        Where the problem is added.
    grid : dict of str to list
        The study's ``[grid]``.
    buildings : dict
        The study's buildings, by name.
    dt : float
        Sampling interval (s).
    """
    per_building = count_design_points(grid) / max(1, len(grid.get("building", [None])))
    delay = max((steps_in(d, dt) for d in grid.get("delay", [0.0])), default=0.0)
    floors = [b.n_floors for b in buildings.values()] or [N_STOREYS]
    total = sum(matrix_mb(3 * per_building, 2 * (n + 1) + delay + 1) for n in floors)
    problem = count_problem("matrix_mb", total, f"MB for the closed loops of "
                            f"{count_design_points(grid)} design points")
    if problem:
        p.add(("grid",), problem)


def count_records(spec: dict, base_dir: Path) -> int:
    """Records one ``[[records]]`` table adds (a missing folder counts none).

    Parameters
    ----------
    spec : dict
        The ``[[records]]`` table.
    base_dir : pathlib.Path
        Folder its relative paths start from.

    Returns
    -------
    int
    """
    versions = len(spec.get("pga") or [None])
    kind = spec["kind"]
    if kind == "elcentro":
        return versions
    if kind == "file":
        return len(spec["paths"]) * versions
    if kind == "folder":
        folder = Path(spec["path"]).expanduser()
        folder = folder if folder.is_absolute() else base_dir / folder
        if not folder.is_dir():
            return 0
        pattern = spec.get("pattern", "*.AT2").lower()
        return versions * sum(1 for f in folder.iterdir()
                              if fnmatch.fnmatch(f.name.lower(), pattern))
    return int(spec["count"])


def check_study_size(p: Problems, grid: dict[str, list], records: list[dict],
                     base_dir: Path) -> None:
    """Add a problem if the study has more cases than ``p.max_cases``.

    Parameters
    ----------
    p : Problems
        Where the problem is added.
    grid : dict of str to list
        The study's ``[grid]``.
    records : list of dict
        The study's ``[[records]]`` tables.
    base_dir : pathlib.Path
        Folder their relative paths start from.
    """
    points = count_design_points(grid)
    n_records = sum(count_records(spec, base_dir) for spec in records) \
        * len(grid.get("intensity", [1.0]))
    cases = points * n_records
    if cases > p.max_cases:
        p.over_limit(("grid",), f"{points} design points x {n_records} records = "
                                f"{cases} cases")
