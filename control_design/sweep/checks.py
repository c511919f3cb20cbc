"""The checks of a study document: where each key is (file line), what each value
may be, and the record tables.
"""

from __future__ import annotations

import hashlib
import math

import numpy as np

from ..building_file import load_building, paper_building
from ..constants import N_STOREYS
from ..exceptions import BuildingFileError
from ..files import plain_name_problem
from ..gain import FEEDBACKS
from ..loops import RESPONSE_EVALUATIONS
from ..metrics import AMD_KEYS, DRIFT_KEYS, METRIC_KEYS
from ..plausibility import dt_warning, nyquist_warning, pga_warning, range_warning
from ..records import units_factor
from ..source_lines import line_of
from ..synthetic import (
    ENVELOPES,
    KT_DEFAULT_OMEGA_G,
    KT_DEFAULT_ZETA_G,
    Envelope,
    KanaiTajimi,
)
from ..work_limits import LIMITS, limit, steps_in

__all__ = ['RECORD_KINDS', 'GRID_KEYS', 'PAPER_BUILDING', 'drift_keys', 'study_metric_keys',
           'parse_buildings', 'parse_building_axes', 'building_id', 'parse_study_table',
           'study_warnings']


RECORD_KINDS = ("elcentro", "file", "folder", "kanai-tajimi")

#: The parameters a grid may sweep (exactly one of r_paper and r).
GRID_KEYS = ("r_paper", "r", "alpha", "mass", "delay", "coupling", "law", "building",
             "amd_floor")

#: ``[grid] building``: the paper's frame (the packaged file) by this name.
PAPER_BUILDING = "paper"

STUDY_KEYS = {
    "name": "a name for reports (default: the file's stem)",
    "description": "free text",
    "evaluation": "'zoh' (default) or 'foh'",
    "dt": "controller sampling period in s (default 0.01)",
    "feedback": "'output' (default) or 'state'",
    "lam": "step factor of the gain iteration (default 1)",
    "tol": "tolerance of the gain iteration (default 1e-10)",
    "chunk_cases": "cases per chunk file and task (default 256)",
}
TOP_KEYS = ("study", "grid", "records", "metrics")
METRICS_KEYS = ("names",)
RECORD_KEYS = {
    "elcentro": ("kind", "pga", "time_scale"),
    "file": ("kind", "path", "paths", "units", "pga", "time_scale"),
    "folder": ("kind", "path", "pattern", "units", "pga", "time_scale"),
    "kanai-tajimi": ("kind", "count", "seed", "s0", "omega_g", "zeta_g", "duration", "dt",
                     "pga", "time_scale", "envelope", "name"),
}
ENVELOPE_KEYS = ("kind", "rise", "plateau_end", "decay")
DEFAULT_CHUNK_CASES = 256


class Problems:
    """Collects problems, each prefixed with the file and line of its key."""

    def __init__(self, source: str | None, lines: dict[tuple, int] | None,
                 max_cases: int | None = None) -> None:
        self.source = source
        self.lines = lines or {}
        self.items: list[str] = []
        #: The case limit in force (``--max-cases``, else the ``cases`` work limit).
        self.max_cases = int(limit("cases")) if max_cases is None else int(max_cases)

    def over_limit(self, path: tuple, what: str, name: str = "cases") -> None:
        """Add "``what``, over the limit ..., raise it with ..." for the limit ``name``."""
        lim = LIMITS[name]
        bound = self.max_cases if name == "cases" else limit(name)
        self.add(path, f"{what}, over the limit of {bound:g} {lim.unit} ({lim.raise_hint()})")

    def where(self, path: tuple) -> str:
        line = line_of(self.lines, path)
        loc = self.source or "study"
        return f"{loc}:{line}" if line is not None else loc

    def add(self, path: tuple, message: str) -> None:
        self.items.append(f"{self.where(path)}: {_label(path)}: {message}")


def _label(path: tuple) -> str:
    if not path:
        return "(top level)"
    out = f"[{path[0]}]"
    rest = list(path[1:])
    if rest and isinstance(rest[0], int):
        out = f"[[{path[0]}]] #{rest.pop(0) + 1}"
    if rest:
        out += " " + ".".join(str(p) for p in rest)
    return out


# --- values ---------------------------------------------------------------------

def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def check_number(p: Problems, path, v, *, positive=False, nonneg=False, integer=False):
    if not _is_number(v) or (integer and not isinstance(v, int)):
        p.add(path, f"must be {'an integer' if integer else 'a number'}, got {v!r}")
        return None
    x = v if integer else float(v)
    if not math.isfinite(x):
        p.add(path, f"must be finite, got {v!r}")
        return None
    if positive and x <= 0:
        p.add(path, f"must be positive, got {v!r}")
        return None
    if nonneg and x < 0:
        p.add(path, f"must be non-negative, got {v!r}")
        return None
    return x


def check_unknown_keys(p: Problems, path: tuple, table: dict, allowed) -> None:
    for key in table:
        if key not in allowed:
            p.add(path + (key,), f"unknown key {key!r}; allowed: {', '.join(allowed)}")


def grid_values(p: Problems, path: tuple, v, *, text=False, positive=False,
                 nonneg=False) -> list | None:
    """A grid axis: a value, a list of values, or {geomspace|linspace = [a, b], num = n}."""
    if isinstance(v, dict):
        check_unknown_keys(p, path, v, ("geomspace", "linspace", "num"))
        kinds = [k for k in ("geomspace", "linspace") if k in v]
        if text or len(kinds) != 1 or "num" not in v:
            p.add(path, "a range table needs exactly one of geomspace, linspace and num, "
                        "e.g. {geomspace = [1e-7, 1e-5], num = 9}")
            return None
        ends = v[kinds[0]]
        num = check_number(p, path + ("num",), v["num"], positive=True, integer=True)
        if not (isinstance(ends, list) and len(ends) == 2):
            p.add(path + (kinds[0],), f"must be [start, stop], got {ends!r}")
            return None
        a = check_number(p, path + (kinds[0],), ends[0], positive=kinds[0] == "geomspace"
                    or positive, nonneg=nonneg)
        b = check_number(p, path + (kinds[0],), ends[1], positive=kinds[0] == "geomspace"
                    or positive, nonneg=nonneg)
        if None in (a, b, num):
            return None
        if num > p.max_cases:  # before the values are made
            p.over_limit(path + ("num",), f"num = {num} values")
            return None
        fn = np.geomspace if kinds[0] == "geomspace" else np.linspace
        return [float(x) for x in fn(a, b, num)]
    values = v if isinstance(v, list) else [v]
    if not values:
        p.add(path, "must not be empty")
        return None
    out = []
    for item in values:
        if text:
            if not isinstance(item, str):
                p.add(path, f"must be a string or a list of strings, got {item!r}")
                return None
            out.append(item)
        else:
            x = check_number(p, path, item, positive=positive, nonneg=nonneg)
            if x is None:
                return None
            out.append(x)
    if len(set(out)) != len(out):
        p.add(path, f"repeats a value: {values!r}")
        return None
    return out


def _parse_file_record(p: Problems, path: tuple, spec: dict, out: dict) -> None:
    """``kind = "file"``: one path or a list of them."""
    if ("path" in spec) == ("paths" in spec):
        p.add(path, "give exactly one of path and paths")
    else:
        paths = spec.get("paths", [spec.get("path")])
        if not isinstance(paths, list) or not paths or \
                not all(isinstance(x, str) and x for x in paths):
            p.add(path + ("paths" if "paths" in spec else "path",),
                  "must be a file path (or a non-empty list of them)")
        else:
            out["paths"] = paths


def _parse_folder_record(p: Problems, path: tuple, spec: dict, out: dict) -> None:
    """``kind = "folder"``: a folder and an optional glob pattern."""
    if not isinstance(spec.get("path"), str) or not spec["path"]:
        p.add(path + ("path",), "missing: the folder of the records")
    else:
        out["path"] = spec["path"]
    if "pattern" in spec:
        if isinstance(spec["pattern"], str) and spec["pattern"]:
            out["pattern"] = spec["pattern"]
        else:
            p.add(path + ("pattern",), "must be a glob pattern such as '*.AT2'")


def _parse_kanai_tajimi(p: Problems, path: tuple, spec: dict, out: dict, dt: float,
                        n_before: int) -> None:
    """``kind = "kanai-tajimi"``: seeded synthetic motions, their envelope and size."""
    if "count" not in spec:
        p.add(path, "missing key 'count' (number of motions)")
    else:
        x = check_number(p, path + ("count",), spec["count"], positive=True, integer=True)
        if x is not None:
            out["count"] = x
    if "seed" not in spec:
        p.add(path, "missing key 'seed' (synthetic motions must be seeded)")
    else:
        x = check_number(p, path + ("seed",), spec["seed"], nonneg=True, integer=True)
        if x is not None:
            out["seed"] = x
    if "s0" not in spec and "pga" not in spec:
        p.add(path, "give s0 (white-noise PSD, (m/s²)²·s/rad) or pga (g), or both")
    for key in ("s0", "omega_g", "zeta_g", "duration", "dt"):
        if key in spec:
            x = check_number(p, path + (key,), spec[key], positive=True)
            if x is not None:
                out[key] = x
    if "name" in spec:
        if isinstance(spec["name"], str) and spec["name"]:
            out["name"] = spec["name"]
        else:
            p.add(path + ("name",), "must be a non-empty string")
    if "envelope" in spec:
        env = spec["envelope"]
        epath = path + ("envelope",)
        if not isinstance(env, dict):
            p.add(epath, "must be a table, e.g. {kind = 'amin-ang', rise = 2, "
                         "plateau_end = 10, decay = 0.25}")
        else:
            check_unknown_keys(p, epath, env, ENVELOPE_KEYS)
            if env.get("kind", "amin-ang") not in ENVELOPES:
                p.add(epath + ("kind",), f"unknown envelope {env.get('kind')!r}; one of "
                                         f"{', '.join(map(repr, ENVELOPES))}")
            else:
                clean = {k: v for k, v in env.items() if k in ENVELOPE_KEYS}
                try:
                    Envelope(**({"kind": "amin-ang"} | clean))
                    out["envelope"] = clean
                except (TypeError, ValueError) as exc:
                    p.add(epath, str(exc))
    if len(p.items) == n_before:
        try:
            gen = KanaiTajimi(s0=out.get("s0", 1.0), duration=out.get("duration", 30.0),
                              dt=out.get("dt", dt), seed=out.get("seed", 0),
                              omega_g=out.get("omega_g", KT_DEFAULT_OMEGA_G),
                              zeta_g=out.get("zeta_g", KT_DEFAULT_ZETA_G))
        except ValueError as exc:
            p.add(path, str(exc))
        else:
            count = out["count"]
            samples = count * (gen.burn_in + gen.n_samples)
            if count > p.max_cases:
                p.over_limit(path + ("count",), f"count = {count} motions")
            elif samples > limit("samples"):
                p.over_limit(path + ("count",), f"count = {count} motions of "
                             f"{gen.burn_in} + {gen.n_samples} samples = {samples} samples",
                             "samples")


def parse_record(p: Problems, path: tuple, spec: dict, dt: float) -> dict | None:
    kind = spec.get("kind")
    if kind not in RECORD_KINDS:
        p.add(path + ("kind",), "missing key 'kind'" if kind is None else
              f"unknown record kind {kind!r}; one of {', '.join(map(repr, RECORD_KINDS))}")
        return None
    n_before = len(p.items)
    check_unknown_keys(p, path, spec, RECORD_KEYS[kind])
    out = {"kind": kind}
    if "pga" in spec:
        if kind == "kanai-tajimi":
            x = check_number(p, path + ("pga",), spec["pga"], positive=True)
            out["pga"] = None if x is None else [x]
        else:
            out["pga"] = grid_values(p, path + ("pga",), spec["pga"], positive=True)
        big = [g for g in out["pga"] or () if not g <= limit("pga_g")]
        if big:
            p.over_limit(path + ("pga",), f"pga = {big[0]:g} g", "pga_g")
            out["pga"] = None
    if "time_scale" in spec:
        # The record's time axis times S, accelerations unchanged (records.scale_time).
        if kind == "kanai-tajimi":
            x = check_number(p, path + ("time_scale",), spec["time_scale"], positive=True)
            scales = None if x is None else [x]
        else:
            scales = grid_values(p, path + ("time_scale",), spec["time_scale"], positive=True)
        out["time_scale"] = None if scales is None else [float(x) for x in scales]
    if "units" in spec:
        try:
            units_factor(spec["units"])
            out["units"] = spec["units"]
        except ValueError as exc:
            p.add(path + ("units",), str(exc))
    if kind == "file":
        _parse_file_record(p, path, spec, out)
    elif kind == "folder":
        _parse_folder_record(p, path, spec, out)
    elif kind == "kanai-tajimi":
        _parse_kanai_tajimi(p, path, spec, out, dt, n_before)
    return out if len(p.items) == n_before else None


def check_delays(p: Problems, path: tuple, delays: list[float], dt: float) -> None:
    """Refuse a loop delay whose delay line is over the ``delay_samples`` limit."""
    for d in delays:
        samples = steps_in(d, dt)
        if not samples <= limit("delay_samples"):
            p.over_limit(path, f"delay = {d:g} s is {samples:g} samples of dt = {dt:g} s",
                         "delay_samples")
            return


# --- buildings -------------------------------------------------------------------

def drift_keys(n_floors: int) -> tuple[str, ...]:
    """The drift columns of a building of ``n_floors`` storeys, storey 1 (ground) first.

    Named like :data:`control_design.metrics.DRIFT_KEYS` (the paper's five).
    """
    head, _, tail = DRIFT_KEYS[0].partition("1")  # the key of storey 1
    return tuple(f"{head}{i}{tail}" for i in range(1, int(n_floors) + 1))


def study_metric_keys(n_floors: int) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(every metric column, the structure's columns) of buildings up to ``n_floors``.

    For the paper's frame these are ``GRID_METRIC_KEYS`` and ``STRUCTURE_KEYS``.
    """
    drifts = drift_keys(n_floors)
    return (tuple(METRIC_KEYS) + drifts,
            tuple(k for k in METRIC_KEYS if k not in AMD_KEYS) + drifts)


def parse_buildings(p: Problems, path: tuple, values: list[str], base_dir) -> dict:
    """``[grid] building``: structure files (or "paper") -> :class:`Building`, each checked."""
    from pathlib import Path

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
        if building.hysteresis is not None:  # the batched engine is linear
            p.add(path, f"structure file {raw!r} has [hysteresis]: a study runs linear "
                        f"buildings (a yielding one: hpamd evaluate, or "
                        f"control_design.hysteretic_response over the cases)")
            continue
        out[raw] = building
    return out


def building_id(building) -> str:
    """Hash of a building's matrices and AMD: its part of the case keys (not its path)."""
    h = hashlib.sha256()
    for arr in building.matrices():
        h.update(np.ascontiguousarray(arr, dtype="<f8").tobytes())
    h.update(repr(building.amds).encode())
    return h.hexdigest()[:20]


def parse_building_axes(p: Problems, grid_doc: dict, base_dir) -> tuple[dict, dict]:
    """``[grid] building`` and ``amd_floor``: (grid entries, the buildings read)."""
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


def parse_study_table(p: Problems, doc: dict) -> dict:
    """The [study] table: keyword arguments of :class:`Study`."""
    st = doc.get("study", {})
    if not isinstance(st, dict):
        p.add(("study",), "must be a table")
        st = {}
    check_unknown_keys(p, ("study",), st, tuple(STUDY_KEYS))
    kw: dict = {}
    if "name" in st:
        if isinstance(st["name"], str) and st["name"].strip():
            problem = plain_name_problem(st["name"].strip())
            if problem:
                p.add(("study", "name"), f"{problem}, got {st['name']!r}")
            else:
                kw["name"] = st["name"].strip()
        else:
            p.add(("study", "name"), f"must be a non-empty string, got {st['name']!r}")
    if "description" in st:
        if isinstance(st["description"], str):
            kw["description"] = st["description"]
        else:
            p.add(("study", "description"), "must be a string")
    for key, choices in (("evaluation", RESPONSE_EVALUATIONS), ("feedback", FEEDBACKS)):
        if key in st:
            if st[key] in choices:
                kw[key] = st[key]
            else:
                p.add(("study", key), f"must be one of {', '.join(map(repr, choices))}; "
                                      f"got {st[key]!r}")
    for key in ("dt", "lam", "tol"):
        if key in st:
            x = check_number(p, ("study", key), st[key], positive=True)
            if x is not None:
                kw[key] = x
    if "chunk_cases" in st:
        x = check_number(p, ("study", "chunk_cases"), st["chunk_cases"], positive=True,
                    integer=True)
        if x is not None:
            kw["chunk_cases"] = x
    return kw


def study_warnings(study) -> list[str]:
    """The study's plausibility warnings (docs/WORK_LIMITS.md): Δt, PGAs, α, m_a and
    each building's modes against the Nyquist frequency of Δt."""
    where = study.source or "study"
    out = [dt_warning(study.dt, f"{where}: [study] dt")]
    for i, spec in enumerate(study.records):
        out += [pga_warning(g, f"{where}: [[records]] #{i + 1} pga")
                for g in spec.get("pga") or ()]
    out += [range_warning("alpha", a, f"{where}: [grid] alpha") for a in study.grid["alpha"]]
    out += [range_warning("amd_mass", m, f"{where}: [grid] mass")
            for m in study.grid["mass"] if m is not None]
    for name in study.grid.get("building", [PAPER_BUILDING]):
        M, _, K = study.building(name).matrices()
        out.append(nyquist_warning(M, K, study.dt, f"{where}: [grid] building {name!r}",
                                   "[study] dt"))
    return list(dict.fromkeys(w for w in out if w))
