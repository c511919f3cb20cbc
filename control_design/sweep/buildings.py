"""The buildings of a study: ``[grid] building`` and ``amd_floor``, their metric columns
and their part of the case keys."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from ..building_file import load_building, paper_building
from ..constants import N_STOREYS
from ..exceptions import BuildingFileError
from ..metrics import AMD_KEYS, DRIFT_KEYS, METRIC_KEYS
from .checks import Problems, check_number, grid_values

__all__ = ["PAPER_BUILDING", "drift_keys", "HYSTERETIC_SUMMARY_KEYS", "hysteretic_keys",
           "study_metric_keys", "parse_buildings", "building_id", "parse_building_axes"]

#: ``[grid] building``: the paper's frame (the packaged file) by this name.
PAPER_BUILDING = "paper"


def drift_keys(n_floors: int) -> tuple[str, ...]:
    """The drift columns of a building of ``n_floors`` storeys, storey 1 (ground) first.

    Named like :data:`control_design.metrics.DRIFT_KEYS` (the paper's five).

    Parameters
    ----------
    n_floors : int
        Storeys of the building.

    Returns
    -------
    tuple of str
    """
    head, _, tail = DRIFT_KEYS[0].partition("1")  # the key of storey 1
    return tuple(f"{head}{i}{tail}" for i in range(1, int(n_floors) + 1))


#: The summary columns of a hysteretic building: largest ductility, total dissipated
#: energy (J), largest residual drift (m), number of yielded storeys.
HYSTERETIC_SUMMARY_KEYS = ("ductility_peak", "hysteretic_energy_total_j",
                           "residual_drift_peak_m", "yielded_storeys")


def hysteretic_keys(n_floors: int) -> tuple[str, ...]:
    """The columns a building with ``[hysteresis]`` adds, storey 1 (ground) first.

    :data:`HYSTERETIC_SUMMARY_KEYS`, then per storey ``i`` the ductility
    ``ductility_<i>`` (peak drift / yield drift), the dissipated energy
    ``hysteretic_energy_<i>_j`` (J) and the residual drift
    ``residual_drift_<i>_m`` (m): the keys of
    :func:`control_design.hysteretic_response.hysteretic_peak_metrics`.

    Parameters
    ----------
    n_floors : int
        Storeys of the building.

    Returns
    -------
    tuple of str
    """
    storeys = range(1, int(n_floors) + 1)
    return (HYSTERETIC_SUMMARY_KEYS + tuple(f"ductility_{i}" for i in storeys)
            + tuple(f"hysteretic_energy_{i}_j" for i in storeys)
            + tuple(f"residual_drift_{i}_m" for i in storeys))


def study_metric_keys(n_floors: int, hysteretic: bool = False
                      ) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(every metric column, the structure's columns) of buildings up to ``n_floors``.

    For the paper's frame these are ``GRID_METRIC_KEYS`` and ``STRUCTURE_KEYS``.

    Parameters
    ----------
    n_floors : int
        Storeys of the largest building.
    hysteretic : bool
        Add the columns of a building with ``[hysteresis]`` (:func:`hysteretic_keys`),
        which the uncontrolled building has too.

    Returns
    -------
    every, structure : tuple of str
    """
    drifts = drift_keys(n_floors) + (hysteretic_keys(n_floors) if hysteretic else ())
    return (tuple(METRIC_KEYS) + drifts,
            tuple(k for k in METRIC_KEYS if k not in AMD_KEYS) + drifts)


def parse_buildings(p: Problems, path: tuple, values: list[str], base_dir) -> dict:
    """``[grid] building``: structure files (or "paper") -> :class:`Building`, each checked.

    Parameters
    ----------
    p : Problems
        Where the problems are added.
    path : tuple
        The key's path in the document (for the messages).
    values : list of str
        The entries: structure files, or ``"paper"``.
    base_dir : path-like or None
        Folder the relative paths start from.

    Returns
    -------
    dict
        ``entry -> Building`` of the entries read without a problem.
    """
    out = {}
    for raw in values:
        if raw == PAPER_BUILDING:
            out[raw] = paper_building()
            continue
        file = Path(raw).expanduser()
        file = file if file.is_absolute() or base_dir is None else Path(base_dir) / file
        try:
            building = load_building(file)
        except BuildingFileError as exc:
            p.add(path, f"structure file {raw!r}: {'; '.join(exc.problems)}")
            continue
        if len(building.amds) > 1:
            p.add(path, f"structure file {raw!r} has {len(building.amds)} AMDs; a study's "
                        f"grid sets a single AMD (alpha, mass, coupling, amd_floor)")
            continue
        out[raw] = building
    return out


def building_id(building) -> str:
    """Hash of a building's matrices, AMD and hysteresis: its part of the case keys (not
    its path).

    Parameters
    ----------
    building : Building
        The building.

    Returns
    -------
    str
        20 hexadecimal digits.
    """
    h = hashlib.sha256()
    for arr in building.matrices():
        h.update(np.ascontiguousarray(arr, dtype="<f8").tobytes())
    h.update(repr(building.amds).encode())
    if building.hysteresis is not None:  # a linear building keeps the keys it had
        h.update(repr(sorted(building.hysteresis.as_dict().items())).encode())
    return h.hexdigest()[:20]


def parse_building_axes(p: Problems, grid_doc: dict, base_dir) -> tuple[dict, dict]:
    """``[grid] building`` and ``amd_floor``: (grid entries, the buildings read).

    Parameters
    ----------
    p : Problems
        Where the problems are added.
    grid_doc : dict
        The ``[grid]`` table.
    base_dir : path-like or None
        Folder the relative paths start from.

    Returns
    -------
    grid : dict
        ``"building"`` and ``"amd_floor"`` entries, as given and checked.
    buildings : dict
        ``entry -> Building``.
    """
    grid: dict[str, list] = {}
    buildings: dict = {}
    if "building" in grid_doc:
        names = grid_values(p, ("grid", "building"), grid_doc["building"], text=True)
        if names is not None:
            buildings = parse_buildings(p, ("grid", "building"), names, base_dir)
            if len(buildings) == len(names):
                grid["building"] = names
    if "amd_floor" in grid_doc:
        path = ("grid", "amd_floor")
        raw = grid_doc["amd_floor"]
        floors = [check_number(p, path, f, positive=True, integer=True)
                  for f in (raw if isinstance(raw, list) else [raw])]
        if not floors:
            p.add(path, "must not be empty")
        elif None not in floors:
            if len(set(floors)) != len(floors):
                p.add(path, f"repeats a value: {raw!r}")
            for name, b in buildings.items() if "building" in grid_doc else \
                    [(PAPER_BUILDING, None)]:
                n = b.n_floors if b is not None else N_STOREYS
                high = [f for f in floors if f > n]
                if high:
                    p.add(path, f"amd_floor = {high[0]} is not a floor of building "
                                f"{name!r} ({n} floors: 1 = roof .. {n} = the first floor)")
                    floors = None
                    break
            if floors:
                grid["amd_floor"] = floors
    return grid, buildings
