"""Structure files: a building and its AMDs in TOML or JSON (docs/BUILDINGS.md).

A file gives the floors' ``mass`` (one value per floor, or a matrix), the
``stiffness`` (a matrix, or ``storey_stiffness``: one spring per storey, a
shear building), the damping (a ``damping`` matrix, ``damping_ratios``: one
classical modal ratio per mode, or ``[rayleigh]``: two ratios at two modes),
its ``units`` (``"SI"``, the default, or ``"paper"``: Table I's kgf-based
units) and its AMDs (an ``[amd]`` table, or ``[[amd]]`` tables for several).
Every per-floor and per-storey list and every matrix runs roof first, like
Table I; an AMD's ``floor`` counts down from the roof (1 = roof).

:func:`validate_building_file` returns every problem (each naming the file,
line and key); :func:`load_building` raises :class:`BuildingFileError` with
all of them.  The paper's frame ships as ``data/buildings/paper_frame.toml``
(:func:`paper_building`).
"""

from __future__ import annotations

import json
import math
import re
import tomllib
from importlib.resources import as_file, files
from pathlib import Path

import numpy as np

from .building import AMDSpec, Building, classical_damping, rayleigh_damping, shear_stiffness
from .constants import COUPLINGS, STANDARD_GRAVITY
from .exceptions import BuildingFileError
from .hysteresis import hysteresis_from_table
from .source_lines import json_key_lines, line_of, toml_key_lines
from .validation import check_definite, check_symmetric
from .work_limits import LIMITS, floors_problem, limit

__all__ = ["load_building", "building_from_mapping", "validate_building_file",
           "paper_building", "paper_building_path", "UNITS", "BUILDING_KEYS", "AMD_KEYS"]

#: ``"SI"`` (kg, N/m, N·s/m) or ``"paper"`` (Table I: kgf·s²/m, kgf/m, kgf·s/m).
UNITS = ("SI", "paper")

#: The keys of a structure file, with what each holds.
BUILDING_KEYS = {
    "name": "a short label for reports (default: the file's stem)",
    "description": "free text",
    "units": "'SI' (default) or 'paper' (Table I's kgf-based units)",
    "mass": "floor masses, roof first, or the mass matrix",
    "stiffness": "the stiffness matrix, roof first",
    "storey_stiffness": "storey springs of a shear building, roof storey first",
    "damping": "the damping matrix, roof first",
    "damping_ratios": "classical modal damping: one ratio per mode, lowest mode first",
    "rayleigh": "Rayleigh damping: {modes = [i, j], ratios = [zeta_i, zeta_j]}",
    "amd": "an [amd] table, or [[amd]] tables for several AMDs",
    "hysteresis": "hysteretic storeys: {model, yield_drift, post_yield_ratio, ...} "
                  "(docs/HYSTERESIS.md)",
}
#: The keys of an ``[amd]`` table (always SI: kg, N/m, N·s/m).
AMD_KEYS = ("floor", "alpha", "mass", "stiffness", "damping", "coupling")
RAYLEIGH_KEYS = ("modes", "ratios")

#: What the units of a file multiply its matrices by to give SI (the AMDs stay SI).
_UNIT_FACTORS = {"SI": None, "paper": STANDARD_GRAVITY}
_TOML_POSITION = re.compile(r"\(at line (\d+), column \d+\)")


class _Problems:
    """Collects problems, each as ``file:line: key: message``."""

    def __init__(self, source: str | None, lines: dict[tuple, int] | None) -> None:
        self.source, self.lines, self.items = source, lines or {}, []

    def add(self, path: tuple, message: str, at: tuple | None = None) -> None:
        line = line_of(self.lines, at or path)
        where = (self.source or "") + (f":{line}" if line is not None else "")
        self.items.append(f"{where + ': ' if where else ''}{_label(path)}: {message}")


def _label(path: tuple) -> str:
    """A key path as messages print it: ``mass``, ``[amd] floor``, ``[[amd]] #2 floor``."""
    if not path:
        return "(top level)"
    head, rest = str(path[0]), list(path[1:])
    if head in ("amd", "rayleigh", "hysteresis"):
        out = f"[{head}]"
        if rest and isinstance(rest[0], int):
            out = f"[[{head}]] #{rest.pop(0) + 1}"
        return " ".join([out] + [str(r) for r in rest])
    if rest:
        return f"{head} row {rest[0] + 1}" + (f", column {rest[1] + 1}" if len(rest) > 1 else "")
    return head


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _number(p: _Problems, path: tuple, value, *, positive=False, nonneg=False,
            integer=False):
    if not _is_number(value) or (integer and not isinstance(value, int)):
        p.add(path, f"must be {'an integer' if integer else 'a number'}, got {value!r}")
        return None
    if not math.isfinite(value):
        p.add(path, f"must be finite, got {value!r}")
        return None
    if (positive and value <= 0) or (nonneg and value < 0):
        p.add(path, f"must be {'positive' if positive else 'non-negative'}, got {value!r}")
        return None
    return value


def _vector(p: _Problems, path: tuple, value, n: int | None, what: str) -> np.ndarray | None:
    """A list of finite numbers (``n`` of them if known)."""
    if not isinstance(value, list) or not value:
        p.add(path, f"must be a non-empty list of numbers ({what}), got {value!r}")
        return None
    bad = next((i for i, v in enumerate(value) if not _is_number(v) or not math.isfinite(v)),
               None)
    if bad is not None:
        p.add(path, f"entry {bad + 1} must be a finite number, got {value[bad]!r}", path + (bad,))
        return None
    if n is not None and len(value) != n:
        p.add(path, f"has {len(value)} entries, expected {n} ({what})")
        return None
    return np.array(value, dtype=float)


def _matrix(p: _Problems, path: tuple, value, n: int | None) -> np.ndarray | None:
    """A square matrix of finite numbers, a list of rows (``n`` x ``n`` if known)."""
    if not isinstance(value, list) or not value or not all(isinstance(r, list) for r in value):
        p.add(path, f"must be a matrix (a list of rows, roof first), got {value!r:.60}")
        return None
    size = len(value) if n is None else n
    if len(value) != size:
        p.add(path, f"has {len(value)} rows, expected {size} (one per floor)")
        return None
    for i, row in enumerate(value):
        bad = next((j for j, v in enumerate(row) if not _is_number(v) or not math.isfinite(v)),
                   None)
        if bad is not None:
            p.add(path + (i, bad), f"must be a finite number, got {row[bad]!r}", path + (i,))
            return None
        if len(row) != size:
            p.add(path + (i,), f"has {len(row)} entries, expected {size} (a square matrix)")
            return None
    return np.array(value, dtype=float)


def _check_matrix(p: _Problems, path: tuple, arr: np.ndarray, semi: bool) -> bool:
    """Symmetric and positive (semi-)definite, else a problem naming the worst entry."""
    try:
        check_symmetric(path[0], arr)
    except ValueError:
        # The worst pair, named by its upper entry (row i < column j).
        i, j = np.unravel_index(np.argmax(np.abs(np.triu(arr - arr.T))), arr.shape)
        p.add(path, f"must be symmetric: row {i + 1}, column {j + 1} is {arr[i, j]:.10g} but "
                    f"row {j + 1}, column {i + 1} is {arr[j, i]:.10g}", path + (int(i),))
        return False
    try:
        check_definite(path[0], arr, semi=semi)
    except ValueError as exc:
        p.add(path, str(exc).removeprefix(f"{path[0]} "))
        return False
    return True


def _to_si(arr: np.ndarray | None, factor: float | None) -> np.ndarray | None:
    # As constants.structure_matrices_si: the array as read times g, once.
    return arr if arr is None or factor is None else arr * factor


def _exactly_one(p: _Problems, doc: dict, keys: tuple[str, ...]) -> str | None:
    given = [k for k in doc if k in keys]  # in the file's order
    if len(given) != 1:
        p.add((given[1],) if len(given) > 1 else (), f"give exactly one of {', '.join(keys)}"
              + (f" (got {', '.join(given)})" if given else ""))
        return None
    return given[0]


def _parse_mass(p: _Problems, doc: dict) -> np.ndarray | None:
    if "mass" not in doc:
        p.add((), "missing key 'mass' (floor masses, roof first, or the mass matrix)")
        return None
    value = doc["mass"]
    if isinstance(value, list) and value and all(isinstance(r, list) for r in value):
        return _matrix(p, ("mass",), value, None)
    masses = _vector(p, ("mass",), value, None, "one mass per floor, roof first")
    if masses is not None and np.any(masses <= 0):
        bad = int(np.argmax(masses <= 0))
        p.add(("mass",), f"entry {bad + 1} must be positive, got {value[bad]!r}", ("mass", bad))
        return None
    return None if masses is None else np.diag(masses)


def _size(doc: dict, mass: np.ndarray | None) -> int | None:
    """The number of floors: the mass's, else the stiffness's (to check the other keys)."""
    if mass is not None:
        return mass.shape[0]
    for key in ("storey_stiffness", "stiffness"):
        if isinstance(doc.get(key), list) and doc[key]:
            return len(doc[key])
    return None


def _parse_stiffness(p: _Problems, doc: dict, n, factor) -> np.ndarray | None:
    key = _exactly_one(p, doc, ("stiffness", "storey_stiffness"))
    if key == "stiffness":
        K = _matrix(p, (key,), doc[key], n)
        return _to_si(K, factor) if K is not None and _check_matrix(p, (key,), K, False) \
            else None
    if key == "storey_stiffness":
        k = _vector(p, (key,), doc[key], n, "one spring per storey, the roof's storey first")
        if k is not None and np.any(k <= 0):
            bad = int(np.argmax(k <= 0))
            p.add((key,), f"entry {bad + 1} must be positive, got {doc[key][bad]!r}", (key, bad))
            return None
        return None if k is None else shear_stiffness(_to_si(k, factor))
    return None


def _parse_damping(p: _Problems, doc: dict, n, factor, M, K) -> np.ndarray | None:
    key = _exactly_one(p, doc, ("damping", "damping_ratios", "rayleigh"))
    if key == "damping":
        C = _matrix(p, (key,), doc[key], n)
        return _to_si(C, factor) if C is not None and _check_matrix(p, (key,), C, True) \
            else None
    if key == "damping_ratios":
        zeta = _vector(p, (key,), doc[key], n, "one ratio per mode, lowest mode first")
        if zeta is not None and not np.all((zeta >= 0) & (zeta < 1)):
            bad = int(np.argmax((zeta < 0) | (zeta >= 1)))
            p.add((key,), f"entry {bad + 1} must lie in [0, 1), got {doc[key][bad]!r}",
                  (key, bad))
            return None
        try:
            return None if zeta is None or M is None or K is None else \
                classical_damping(M, K, zeta)
        except ValueError as exc:  # e.g. a stiffness that underflows: no mode to damp
            return p.add((key,), str(exc))  # (None)
    if key == "rayleigh":
        spec = doc[key]
        if not isinstance(spec, dict):
            p.add((key,), "must be a table {modes = [i, j], ratios = [zeta_i, zeta_j]}")
            return None
        _unknown(p, (key,), spec, RAYLEIGH_KEYS)
        modes, ratios = spec.get("modes"), spec.get("ratios")
        ok = True
        if not (isinstance(modes, list) and len(modes) == 2 and all(
                isinstance(m, int) and not isinstance(m, bool) and 1 <= m <= (n or m)
                for m in modes) and len(set(modes)) == 2):
            p.add((key, "modes"), f"must be two different mode numbers in 1..{n or 'n'} "
                                  f"(1 = lowest frequency), got {modes!r}")
            ok = False
        if not (isinstance(ratios, list) and len(ratios) == 2 and all(
                _is_number(z) and 0 <= z < 1 for z in ratios)):
            p.add((key, "ratios"), f"must be two damping ratios in [0, 1), got {ratios!r}")
            ok = False
        if ok and M is not None and K is not None:
            try:
                return rayleigh_damping(M, K, modes, ratios)
            except ValueError as exc:
                p.add((key,), str(exc))
    return None


def _unknown(p: _Problems, path: tuple, table: dict, allowed) -> None:
    for key in table:
        if key not in allowed:
            p.add(path + (key,), f"unknown key {key!r}; allowed: {', '.join(allowed)}")


def _parse_amd(p: _Problems, path: tuple, spec, n: int | None) -> AMDSpec | None:
    if not isinstance(spec, dict):
        p.add(path, f"must be a table of {', '.join(AMD_KEYS)}, got {spec!r}")
        return None
    before = len(p.items)
    _unknown(p, path, spec, AMD_KEYS)
    values = {}
    for key in ("alpha", "mass"):
        if key not in spec:
            p.add(path, f"missing key {key!r}")
        else:
            values[key] = _number(p, path + (key,), spec[key], positive=True)
    for key in ("stiffness", "damping"):
        if key in spec:
            values[key] = _number(p, path + (key,), spec[key], nonneg=True)
    floor = spec.get("floor", 1)
    if _number(p, path + ("floor",), floor, integer=True) is not None:
        if floor < 1:
            p.add(path + ("floor",), f"must be a positive integer (1 = roof), got {floor!r}")
        elif n is not None and floor > n:
            p.add(path + ("floor",), f"must be in 1..{n} (1 = roof, counting down to "
                                     f"{n} = the first floor), got {floor!r}")
    coupling = spec.get("coupling", "paper")
    if coupling not in COUPLINGS:
        p.add(path + ("coupling",), f"must be one of {', '.join(map(repr, COUPLINGS))}, "
                                    f"got {coupling!r}")
    if len(p.items) > before:
        return None
    return AMDSpec(floor=floor, coupling=coupling, **values)


def _parse_amds(p: _Problems, doc: dict, n: int | None) -> tuple[AMDSpec, ...]:
    if "amd" not in doc:
        return ()
    value = doc["amd"]
    if isinstance(value, list):
        specs = [_parse_amd(p, ("amd", i), spec, n) for i, spec in enumerate(value)]
    else:
        specs = [_parse_amd(p, ("amd",), value, n)]
    return tuple(s for s in specs if s is not None)


def _parse_hysteresis(p: _Problems, doc: dict, n: int | None):
    """The ``[hysteresis]`` table (docs/HYSTERESIS.md), or None for a linear building."""
    if "hysteresis" not in doc:
        return None
    law, problems = hysteresis_from_table(doc["hysteresis"], n, "storey_stiffness" in doc)
    for key, message in problems:
        p.add(("hysteresis",) + key, message)
    return law


def _parse(p: _Problems, doc, name: str) -> Building | None:
    if not isinstance(doc, dict):
        p.add((), f"must be a table of {', '.join(BUILDING_KEYS)}")
        return None
    _unknown(p, (), doc, tuple(BUILDING_KEYS))
    for key in ("name", "description"):
        if key in doc and not (isinstance(doc[key], str) and doc[key].strip()):
            p.add((key,), f"must be a non-empty string, got {doc[key]!r}")
    units = doc.get("units", "SI")
    if units not in UNITS:
        p.add(("units",), f"must be one of {', '.join(map(repr, UNITS))}, got {units!r}")
    factor = _UNIT_FACTORS.get(units)
    too_tall = floors_problem(doc)  # before any matrix of the floors is made
    if too_tall:
        return p.add(*too_tall)  # (None)
    M = _parse_mass(p, doc)
    M = _to_si(M, factor) if M is not None and _check_matrix(p, ("mass",), M, False) else None
    n = _size(doc, M)
    K = _parse_stiffness(p, doc, n, factor)
    C = _parse_damping(p, doc, n, factor, M, K)
    amds = _parse_amds(p, doc, n)
    hysteresis = _parse_hysteresis(p, doc, n)
    if p.items:
        return None
    return Building(mass=M, damping=C, stiffness=K, amds=amds,
                    name=doc.get("name", name), source=p.source, hysteresis=hysteresis)


def building_from_mapping(doc, source: str | None = None,
                          lines: dict[tuple, int] | None = None) -> Building:
    """A :class:`Building` from a parsed structure document (a dict).

    Parameters
    ----------
    doc : dict
        The document, as :func:`tomllib.load` or :func:`json.load` gives it.
    source : str, optional
        The file it came from, for messages and :attr:`Building.source`.
    lines : dict, optional
        Key path to line number (:mod:`control_design.source_lines`).

    Returns
    -------
    Building

    Raises
    ------
    BuildingFileError
        Listing every problem, each naming the key (and file and line if known).
    """
    p = _Problems(source, lines)
    building = _parse(p, doc, Path(source).stem if source else "building")
    if building is None:
        raise BuildingFileError(p.items, source)
    return building


def _read_document(path: Path) -> tuple[object, dict[tuple, int]]:
    fail = lambda message: BuildingFileError([f"{path}{message}"], str(path))  # noqa: E731
    suffix = path.suffix.lower()
    if suffix not in (".toml", ".json"):
        raise fail(": a structure file must be .toml or .json")
    try:
        size, max_kb = path.stat().st_size, limit("structure_kb")
        if size > max_kb * 1024:  # refused before it is read
            raise fail(f": {size / 1024:.0f} KB, over the limit of {max_kb:g} KB for a "
                       f"structure file ({LIMITS['structure_kb'].raise_hint()})")
        raw = path.read_bytes()
    except FileNotFoundError:
        raise fail(": no such file") from None
    except OSError as exc:
        raise fail(f": {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise fail(f": not UTF-8 text (byte {exc.start})") from None
    try:
        if suffix == ".toml":
            try:
                return tomllib.loads(text), toml_key_lines(text)
            except tomllib.TOMLDecodeError as exc:
                at = _TOML_POSITION.search(str(exc))
                raise fail(f"{':' + at.group(1) if at else ''}: TOML syntax: {exc}") from None
        duplicates: list[str] = []

        def pairs(items):
            keys = [k for k, _ in items]
            duplicates.extend(k for i, k in enumerate(keys) if k in keys[:i])
            return dict(items)

        try:
            doc = json.loads(text, object_pairs_hook=pairs)
        except json.JSONDecodeError as exc:
            raise fail(f":{exc.lineno}: JSON syntax: {exc.msg} (column {exc.colno})") from None
        lines = json_key_lines(text)
        if duplicates:
            p = _Problems(str(path), lines)
            for key in duplicates:
                p.add((key,), "appears twice in one object")
            raise BuildingFileError(p.items, str(path))
        return doc, lines
    except RecursionError:
        raise fail(": nested too deeply to parse") from None


def validate_building_file(path) -> list[str]:
    """Every problem of a structure file (empty if it is valid), each with file, line and key.

    Parameters
    ----------
    path : str or os.PathLike
        The structure file.

    Returns
    -------
    list of str
        One entry per problem.
    """
    try:
        load_building(path)
    except BuildingFileError as exc:
        return exc.problems
    return []


def load_building(path) -> Building:
    """Read a structure file (``.toml`` or ``.json``) into a :class:`Building` (SI).

    Parameters
    ----------
    path : str or os.PathLike
        The structure file.

    Returns
    -------
    Building

    Raises
    ------
    BuildingFileError
        Listing every problem, each naming the file, line and key.
    """
    path = Path(path)
    doc, lines = _read_document(path)
    return building_from_mapping(doc, str(path), lines)


def paper_building_path():
    """The packaged structure file of the paper's frame (Table I, the AMD of section 4)."""
    return files("control_design") / "data" / "buildings" / "paper_frame.toml"


def paper_building() -> Building:
    """The paper's five-storey frame with its AMD (α = 4, 400 kg, roof), read from its file.

    Its matrices equal :func:`control_design.constants.structure_matrices_si` bit for bit.
    """
    with as_file(paper_building_path()) as path:
        return load_building(path)
