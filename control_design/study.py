"""Parameter studies: a study file, its grid of cases, and a resumable batched run.

A *study* sweeps design parameters (R, α, m_a, loop delay, coupling) over a
set of ground motions (recorded, scaled, or synthetic Kanai–Tajimi) and
tabulates every metric of every design × record *case*.  The format of the
study file is documented in ``docs/STUDIES.md``; :func:`load_study` reads
it, :func:`validate_study` lists its problems (fmpy style: a list of
strings, empty when the file is good) and :func:`run_study` runs it:

1. the records are loaded (or generated) and brought to the controller's Δt;
2. every design is computed once per parameter point (cached by
   (α, m_a, coupling, R): the delay does not change the gain);
3. the cases not already in ``OUT/chunks`` are grouped into chunks (same
   state dimension and record length, so a chunk is one vectorised batch)
   and run on Dask (:mod:`control_design.distributed`) with
   :func:`control_design.batch.case_metrics`;
4. each finished chunk is written at once, atomically, as
   ``OUT/chunks/<key>.parquet``, its rows keyed by a hash of the case
   (parameters, record content, evaluation, Δt, results version), so a rerun
   with the same ``OUT`` reuses every finished case, whatever the chunking;
5. the tidy table (one row per case: parameters, record, every metric,
   the uncontrolled values and the reductions) is written as
   ``results.parquet`` and ``results.csv``, with ``summary.png`` and
   ``study.json``, each atomically.

A case's numbers depend only on its design and record, not on the chunk,
the batch or the worker it ran on (see
:func:`control_design.batch.lifted_recursion_cases`), so the in-process,
process and cluster runs and a resumed run give the same table bit for bit
on one machine.
"""

from __future__ import annotations

import fnmatch
import hashlib
import itertools
import json
import math
import re
import time
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._io import atomic_file
from .batch import (
    GRID_METRIC_KEYS,
    LAWS,
    STRUCTURE_KEYS,
    LoopSystem,
    case_metrics,
    lifted_operators,
    loop_system,
    stack_systems,
)
from .constants import (
    DEFAULT_SAMPLING_PERIOD,
    PAPER_AMD_MASS_KG,
    r_paper_to_si,
    r_si_to_paper,
)
from .gain import FEEDBACKS, design_controller
from .model import COUPLINGS, HPAMDModel
from .records import GroundMotion, load_record, scale_to_pga
from .response import (
    DEFAULT_EVALUATION,
    RESPONSE_EVALUATIONS,
    UNSTABLE_RADIUS,
    prepare_record,
)
from .synthetic import (
    ENVELOPES,
    KT_DEFAULT_OMEGA_G,
    KT_DEFAULT_ZETA_G,
    Envelope,
    KanaiTajimi,
)

__all__ = [
    "RESULTS_VERSION",
    "RECORD_KINDS",
    "GRID_KEYS",
    "StudyError",
    "DesignPoint",
    "StudyRecord",
    "Study",
    "StudyResult",
    "load_study",
    "validate_study",
    "run_study",
    "read_results",
]

#: Part of every case key: bump it when a metric's definition changes, so
#: that old chunk files are not reused.
RESULTS_VERSION = 1

RECORD_KINDS = ("elcentro", "file", "folder", "kanai-tajimi")

#: The parameters a grid may sweep (exactly one of r_paper and r).
GRID_KEYS = ("r_paper", "r", "alpha", "mass", "delay", "coupling", "law")

_STUDY_KEYS = {
    "name": "a name for reports (default: the file's stem)",
    "description": "free text",
    "evaluation": "'zoh' (default) or 'foh'",
    "dt": "controller sampling period in s (default 0.01)",
    "feedback": "'output' (default) or 'state'",
    "lam": "step factor of the gain iteration (default 1)",
    "tol": "tolerance of the gain iteration (default 1e-10)",
    "chunk_cases": "cases per chunk file and task (default 256)",
}
_TOP_KEYS = ("study", "grid", "records", "metrics")
_METRICS_KEYS = ("names",)
_RECORD_KEYS = {
    "elcentro": ("kind", "pga"),
    "file": ("kind", "path", "paths", "units", "pga"),
    "folder": ("kind", "path", "pattern", "units", "pga"),
    "kanai-tajimi": ("kind", "count", "seed", "s0", "omega_g", "zeta_g", "duration", "dt",
                     "pga", "envelope", "name"),
}
_ENVELOPE_KEYS = ("kind", "rise", "plateau_end", "decay")
_DEFAULT_CHUNK_CASES = 256


class StudyError(ValueError):
    """A study file (or study description) with problems.

    Attributes
    ----------
    problems : list of str
        One entry per problem, each naming the file, line and key where known.
    """

    def __init__(self, problems: Sequence[str], source: str | None = None) -> None:
        self.problems = list(problems)
        head = f"invalid study {source}: " if source else "invalid study: "
        super().__init__(head + "; ".join(self.problems))


# --- locating keys in a TOML file ---------------------------------------------

_HEADER = re.compile(r"^\s*(\[\[?)\s*([^\[\]]+?)\s*\]\]?\s*(#.*)?$")
_KEYLINE = re.compile(r"^\s*(\"[^\"]*\"|'[^']*'|[A-Za-z0-9_\-]+)\s*(?:\.[^=]*)?=")
_INLINE_KEY = re.compile(r"[{,]\s*(\"[^\"]*\"|[A-Za-z0-9_\-]+)\s*=")


def _key_lines(text: str) -> dict[tuple, int]:
    """Line numbers of tables and keys of a TOML document, by key path.

    ``("grid", "alpha")``, ``("records", 0, "kind")``, ``("records", 1)``
    (the table's header) ...  An approximation (tomllib reports no
    positions): enough to point at the line of a bad key or value.
    """
    lines: dict[tuple, int] = {}
    counts: dict[str, int] = {}
    table: tuple = ()
    for lineno, raw in enumerate(text.splitlines(), 1):
        head = _HEADER.match(raw)
        if head:
            parts = [p.strip().strip('"').strip("'") for p in head.group(2).split(".")]
            if head.group(1) == "[[":
                name = ".".join(parts)
                counts[name] = counts.get(name, -1) + 1
                table = tuple(parts) + (counts[name],)
            else:
                # [records.envelope] belongs to the last [[records]].
                if parts[0] in counts and len(parts) > 1:
                    table = (parts[0], counts[parts[0]]) + tuple(parts[1:])
                else:
                    table = tuple(parts)
            lines.setdefault(table, lineno)
            continue
        key = _KEYLINE.match(raw)
        if key:
            name = key.group(1).strip('"').strip("'")
            lines.setdefault(table + (name,), lineno)
            for sub in _INLINE_KEY.finditer(raw):
                lines.setdefault(table + (name, sub.group(1).strip('"')), lineno)
    return lines


class _Problems:
    """Collects problems, each prefixed with the file and line of its key."""

    def __init__(self, source: str | None, lines: dict[tuple, int] | None) -> None:
        self.source = source
        self.lines = lines or {}
        self.items: list[str] = []

    def where(self, path: tuple) -> str:
        line = None
        for n in range(len(path), 0, -1):
            line = self.lines.get(tuple(path[:n]))
            if line is not None:
                break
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


def _number(p: _Problems, path, v, *, positive=False, nonneg=False, integer=False):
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


def _unknown(p: _Problems, path: tuple, table: dict, allowed) -> None:
    for key in table:
        if key not in allowed:
            p.add(path + (key,), f"unknown key {key!r}; allowed: {', '.join(allowed)}")


def _grid_values(p: _Problems, path: tuple, v, *, text=False, positive=False,
                 nonneg=False) -> list | None:
    """A grid axis: a value, a list of values, or {geomspace|linspace = [a, b], num = n}."""
    if isinstance(v, dict):
        _unknown(p, path, v, ("geomspace", "linspace", "num"))
        kinds = [k for k in ("geomspace", "linspace") if k in v]
        if text or len(kinds) != 1 or "num" not in v:
            p.add(path, "a range table needs exactly one of geomspace, linspace and num, "
                        "e.g. {geomspace = [1e-7, 1e-5], num = 9}")
            return None
        ends = v[kinds[0]]
        num = _number(p, path + ("num",), v["num"], positive=True, integer=True)
        if not (isinstance(ends, list) and len(ends) == 2):
            p.add(path + (kinds[0],), f"must be [start, stop], got {ends!r}")
            return None
        a = _number(p, path + (kinds[0],), ends[0], positive=kinds[0] == "geomspace"
                    or positive, nonneg=nonneg)
        b = _number(p, path + (kinds[0],), ends[1], positive=kinds[0] == "geomspace"
                    or positive, nonneg=nonneg)
        if None in (a, b, num):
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
            x = _number(p, path, item, positive=positive, nonneg=nonneg)
            if x is None:
                return None
            out.append(x)
    if len(set(out)) != len(out):
        p.add(path, f"repeats a value: {values!r}")
        return None
    return out


# --- the study --------------------------------------------------------------------

@dataclass(frozen=True)
class DesignPoint:
    """One point of the parameter grid (SI; R also as printed in the paper)."""

    r_si: float
    r_paper: float
    alpha: float
    mass: float
    delay: float
    coupling: str
    law: str = "paper"

    @property
    def design_key(self) -> tuple:
        """What the gain depends on (the delay does not change it)."""
        return (self.alpha, self.mass, self.coupling, self.r_si)


@dataclass(frozen=True)
class StudyRecord:
    """A ground motion of a study, at the controller's Δt.

    Attributes
    ----------
    motion : GroundMotion
    source : str
        Where it came from (``"elcentro"``, a path, ``"kanai-tajimi seed 1 #3"``).
    record_id : str
        Hash of the samples and Δt: the record's part of the case keys.
    """

    motion: GroundMotion
    source: str
    record_id: str


def _record_id(motion: GroundMotion) -> str:
    h = hashlib.sha256()
    h.update(np.float64(motion.dt).tobytes())
    h.update(np.ascontiguousarray(motion.accel, dtype="<f8").tobytes())
    return h.hexdigest()[:20]


@dataclass
class Study:
    """A validated study description (see ``docs/STUDIES.md``).

    Build one with :func:`load_study` (from a file) or :meth:`from_dict`.
    """

    name: str
    grid: dict[str, list]
    records: list[dict]
    metrics: tuple[str, ...] = GRID_METRIC_KEYS
    evaluation: str = DEFAULT_EVALUATION
    dt: float = DEFAULT_SAMPLING_PERIOD
    feedback: str = "output"
    lam: float = 1.0
    tol: float = 1e-10
    chunk_cases: int = _DEFAULT_CHUNK_CASES
    description: str = ""
    source: str | None = None
    base_dir: Path = field(default_factory=Path.cwd)
    record_lines: list[int | None] = field(default_factory=list)

    @classmethod
    def from_dict(cls, doc: dict, source: str | None = None, base_dir=None,
                  lines: dict[tuple, int] | None = None) -> Study:
        """Validate a parsed study document and build the study.

        Raises
        ------
        StudyError
            Listing every problem (:func:`validate_study`).
        """
        problems, study = _parse(doc, source, lines, base_dir)
        if problems:
            raise StudyError(problems, source)
        return study

    # --- grid ---------------------------------------------------------------
    def design_points(self) -> list[DesignPoint]:
        """The grid's points, α outermost, then m_a, coupling, law, delay, R."""
        g = self.grid
        if "r" in g:
            rs = [(r, r_si_to_paper(r)) for r in g["r"]]
        else:
            rs = [(r_paper_to_si(r), r) for r in g["r_paper"]]
        points = []
        for alpha, mass, coupling, law, delay, (r_si, r_paper) in itertools.product(
                g["alpha"], g["mass"], g["coupling"], g["law"], g["delay"], rs):
            points.append(DesignPoint(r_si=r_si, r_paper=r_paper, alpha=alpha, mass=mass,
                                      delay=delay, coupling=coupling, law=law))
        return points

    # --- records ------------------------------------------------------------
    def load_records(self) -> list[StudyRecord]:
        """Load, generate, resample and scale every record, in study order.

        Raises
        ------
        StudyError
            A missing file or folder, a folder without matching files, a
            malformed record (the reader's message, with the file and line).
        """
        out: list[StudyRecord] = []
        problems = _Problems(self.source, None)
        for i, spec in enumerate(self.records):
            where = f"[[records]] #{i + 1} ({spec['kind']})"
            try:
                out.extend(self._load_one(spec))
            except (ValueError, OSError) as exc:
                line = self.record_lines[i] if i < len(self.record_lines) else None
                loc = f"{self.source}:{line}" if self.source and line else (self.source or
                                                                             "study")
                problems.items.append(f"{loc}: {where}: {exc}")
        if problems.items:
            raise StudyError(problems.items, self.source)
        return out

    def _resolve(self, path: str) -> Path:
        p = Path(path).expanduser()
        return p if p.is_absolute() else self.base_dir / p

    def _scaled(self, motion: GroundMotion, source: str, pga) -> list[StudyRecord]:
        motion = prepare_record(motion, self.dt)
        versions = [motion] if pga is None else [scale_to_pga(motion, g) for g in pga]
        return [StudyRecord(m, source, _record_id(m)) for m in versions]

    def _load_one(self, spec: dict) -> list[StudyRecord]:
        kind = spec["kind"]
        pga = spec.get("pga")
        if kind == "elcentro":
            return self._scaled(load_record("elcentro"), "elcentro", pga)
        if kind == "file":
            paths = spec["paths"]
            out = []
            for raw in paths:
                path = self._resolve(raw)
                if not path.is_file():
                    raise ValueError(f"record file {str(path)!r} does not exist")
                out.extend(self._scaled(load_record(str(path), units=spec.get("units")),
                                        str(raw), pga))
            return out
        if kind == "folder":
            folder = self._resolve(spec["path"])
            if not folder.is_dir():
                raise ValueError(f"record folder {str(folder)!r} does not exist")
            pattern = spec.get("pattern", "*.AT2").lower()
            files = sorted(f for f in folder.iterdir()
                           if f.is_file() and fnmatch.fnmatch(f.name.lower(), pattern))
            if not files:
                raise ValueError(f"no file in {str(folder)!r} matches {pattern!r}")
            out = []
            for f in files:
                out.extend(self._scaled(load_record(str(f), units=spec.get("units")),
                                        str(Path(spec["path"]) / f.name), pga))
            return out
        gen = self.generator(spec)
        motions = gen.motions(int(spec["count"]))
        return [r for i, m in enumerate(motions)
                for r in self._scaled(m, f"kanai-tajimi seed {gen.seed} #{i}", None)]

    def generator(self, spec: dict) -> KanaiTajimi:
        """The :class:`~control_design.synthetic.KanaiTajimi` of a record table."""
        env = dict(spec.get("envelope", {"kind": "none"}))
        env.setdefault("kind", "amin-ang")
        pga = spec.get("pga")
        # Without s0 the motions are scaled to pga, so the level 1.0 is immaterial.
        return KanaiTajimi(
            s0=spec.get("s0", 1.0), omega_g=spec.get("omega_g", KT_DEFAULT_OMEGA_G),
            zeta_g=spec.get("zeta_g", KT_DEFAULT_ZETA_G),
            duration=spec.get("duration", 30.0), dt=spec.get("dt", self.dt),
            seed=spec.get("seed", 0), envelope=Envelope(**env),
            pga_g=None if pga is None else pga[0], name=spec.get("name", "kanai-tajimi"))

    # --- keys ---------------------------------------------------------------
    def _common(self) -> dict:
        return {"v": RESULTS_VERSION, "evaluation": self.evaluation, "dt": self.dt,
                "feedback": self.feedback, "lam": self.lam, "tol": self.tol}

    def case_key(self, point: DesignPoint | None, record: StudyRecord) -> str:
        """Hash identifying a case's result (``None``: the uncontrolled frame)."""
        doc = self._common() | {"record": record.record_id}
        if point is None:
            doc = {"v": RESULTS_VERSION, "evaluation": self.evaluation, "dt": self.dt,
                   "uncontrolled": True, "record": record.record_id}
        else:
            doc["design"] = [point.r_si, point.alpha, point.mass, point.delay,
                             point.coupling, point.law]
        text = json.dumps(doc, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:24]


def _parse(doc, source, lines, base_dir) -> tuple[list[str], Study | None]:
    p = _Problems(source, lines)
    if not isinstance(doc, dict):
        p.add((), "a study must be a table")
        return p.items, None
    _unknown(p, (), doc, _TOP_KEYS)
    st = doc.get("study", {})
    if not isinstance(st, dict):
        p.add(("study",), "must be a table")
        st = {}
    _unknown(p, ("study",), st, tuple(_STUDY_KEYS))
    kw: dict = {}
    if "name" in st:
        if isinstance(st["name"], str) and st["name"].strip():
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
            x = _number(p, ("study", key), st[key], positive=True)
            if x is not None:
                kw[key] = x
    if "chunk_cases" in st:
        x = _number(p, ("study", "chunk_cases"), st["chunk_cases"], positive=True,
                    integer=True)
        if x is not None:
            kw["chunk_cases"] = x
    dt = kw.get("dt", DEFAULT_SAMPLING_PERIOD)
    del dt
    grid_doc = doc.get("grid")
    grid: dict[str, list] = {}
    if not isinstance(grid_doc, dict):
        p.add(("grid",), "missing: a [grid] table naming at least r_paper (or r) and alpha"
              if grid_doc is None else "must be a table")
        grid_doc = {}
    _unknown(p, ("grid",), grid_doc, GRID_KEYS)
    if ("r" in grid_doc) == ("r_paper" in grid_doc):
        p.add(("grid",), "give exactly one of r_paper (R as printed in the paper) and r (SI)")
    for key in ("r_paper", "r"):
        if key in grid_doc:
            v = _grid_values(p, ("grid", key), grid_doc[key], positive=True)
            if v is not None:
                grid[key] = v
    defaults = {"alpha": None, "mass": [PAPER_AMD_MASS_KG], "delay": [0.0],
                "coupling": ["paper"], "law": ["paper"]}
    for key, default in defaults.items():
        if key not in grid_doc:
            if default is None:
                p.add(("grid",), f"missing key {key!r}")
            else:
                grid[key] = default
            continue
        v = _grid_values(p, ("grid", key), grid_doc[key], text=key in ("coupling", "law"),
                         positive=key in ("alpha", "mass"), nonneg=key == "delay")
        if v is None:
            continue
        choices = {"coupling": COUPLINGS, "law": LAWS}.get(key)
        if choices is not None:
            bad = [c for c in v if c not in choices]
            if bad:
                p.add(("grid", key), f"unknown {key} {bad[0]!r}; one of "
                                     f"{', '.join(map(repr, choices))}")
                continue
        if key == "delay" and kw.get("evaluation", DEFAULT_EVALUATION) != "zoh" \
                and any(d > 0 for d in v):
            p.add(("grid", key), "a loop delay needs [study] evaluation = 'zoh' (the foh "
                                 "law of eq. 20 is instantaneous)")
            continue
        grid[key] = v

    recs = doc.get("records")
    records: list[dict] = []
    record_lines: list = []
    if recs is None:
        p.add(("records",), "missing: at least one [[records]] table")
        recs = []
    elif not isinstance(recs, list) or not all(isinstance(r, dict) for r in recs):
        p.add(("records",), "must be an array of tables ([[records]])")
        recs = []
    elif not recs:
        p.add(("records",), "must name at least one record")
    for i, spec in enumerate(recs):
        path = ("records", i)
        record_lines.append((lines or {}).get(path))
        rec = _parse_record(p, path, spec, kw.get("dt", DEFAULT_SAMPLING_PERIOD))
        if rec is not None:
            records.append(rec)

    metrics = doc.get("metrics", {})
    names = GRID_METRIC_KEYS
    if not isinstance(metrics, dict):
        p.add(("metrics",), "must be a table")
    else:
        _unknown(p, ("metrics",), metrics, _METRICS_KEYS)
        if "names" in metrics:
            v = metrics["names"]
            if not isinstance(v, list) or not v or not all(isinstance(x, str) for x in v):
                p.add(("metrics", "names"), "must be a non-empty list of metric names")
            else:
                bad = [x for x in v if x not in GRID_METRIC_KEYS]
                if bad:
                    p.add(("metrics", "names"), f"unknown metric {bad[0]!r}; known: "
                                                f"{', '.join(GRID_METRIC_KEYS)}")
                elif len(set(v)) != len(v):
                    p.add(("metrics", "names"), "repeats a metric")
                else:
                    names = tuple(k for k in GRID_METRIC_KEYS if k in v)
    if p.items:
        return p.items, None
    name = kw.pop("name", Path(source).stem if source else "study")
    study = Study(name=name, grid=grid, records=records, metrics=names, source=source,
                  base_dir=Path(base_dir) if base_dir is not None else Path.cwd(),
                  record_lines=record_lines, **kw)
    return [], study


def _parse_record(p: _Problems, path: tuple, spec: dict, dt: float) -> dict | None:
    kind = spec.get("kind")
    if kind not in RECORD_KINDS:
        p.add(path + ("kind",), "missing key 'kind'" if kind is None else
              f"unknown record kind {kind!r}; one of {', '.join(map(repr, RECORD_KINDS))}")
        return None
    n_before = len(p.items)
    _unknown(p, path, spec, _RECORD_KEYS[kind])
    out = {"kind": kind}
    if "pga" in spec:
        if kind == "kanai-tajimi":
            x = _number(p, path + ("pga",), spec["pga"], positive=True)
            out["pga"] = None if x is None else [x]
        else:
            out["pga"] = _grid_values(p, path + ("pga",), spec["pga"], positive=True)
    if "units" in spec:
        from .records import units_factor

        try:
            units_factor(spec["units"])
            out["units"] = spec["units"]
        except ValueError as exc:
            p.add(path + ("units",), str(exc))
    if kind == "file":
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
    elif kind == "folder":
        if not isinstance(spec.get("path"), str) or not spec["path"]:
            p.add(path + ("path",), "missing: the folder of the records")
        else:
            out["path"] = spec["path"]
        if "pattern" in spec:
            if isinstance(spec["pattern"], str) and spec["pattern"]:
                out["pattern"] = spec["pattern"]
            else:
                p.add(path + ("pattern",), "must be a glob pattern such as '*.AT2'")
    elif kind == "kanai-tajimi":
        if "count" not in spec:
            p.add(path, "missing key 'count' (number of motions)")
        else:
            x = _number(p, path + ("count",), spec["count"], positive=True, integer=True)
            if x is not None:
                out["count"] = x
        if "seed" not in spec:
            p.add(path, "missing key 'seed' (synthetic motions must be seeded)")
        else:
            x = _number(p, path + ("seed",), spec["seed"], nonneg=True, integer=True)
            if x is not None:
                out["seed"] = x
        if "s0" not in spec and "pga" not in spec:
            p.add(path, "give s0 (white-noise PSD, (m/s²)²·s/rad) or pga (g), or both")
        for key in ("s0", "omega_g", "zeta_g", "duration", "dt"):
            if key in spec:
                x = _number(p, path + (key,), spec[key], positive=True)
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
                _unknown(p, epath, env, _ENVELOPE_KEYS)
                if env.get("kind", "amin-ang") not in ENVELOPES:
                    p.add(epath + ("kind",), f"unknown envelope {env.get('kind')!r}; one of "
                                             f"{', '.join(map(repr, ENVELOPES))}")
                else:
                    clean = {k: v for k, v in env.items() if k in _ENVELOPE_KEYS}
                    try:
                        Envelope(**({"kind": "amin-ang"} | clean))
                        out["envelope"] = clean
                    except (TypeError, ValueError) as exc:
                        p.add(epath, str(exc))
        if len(p.items) == n_before:
            try:
                KanaiTajimi(s0=out.get("s0", 1.0), duration=out.get("duration", 30.0),
                            dt=out.get("dt", dt), seed=out.get("seed", 0))
            except ValueError as exc:
                p.add(path, str(exc))
    return out if len(p.items) == n_before else None


def _read_document(path: Path) -> tuple[dict, dict[tuple, int]]:
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise StudyError([f"{path}: no such file"], str(path)) from None
    except OSError as exc:
        raise StudyError([f"{path}: {exc.strerror or exc}"], str(path)) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise StudyError([f"{path}: not UTF-8 text (byte {exc.start})"], str(path)) from None
    suffix = path.suffix.lower()
    if suffix == ".toml":
        try:
            doc = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise StudyError([f"{path}: TOML syntax: {exc}"], str(path)) from None
        return doc, _key_lines(text)
    if suffix in (".yaml", ".yml"):
        return _read_yaml(path, text)
    raise StudyError([f"{path}: a study file must be .toml (or .yaml/.yml)"], str(path))


def _read_yaml(path: Path, text: str) -> tuple[dict, dict[tuple, int]]:
    try:
        import yaml
    except ImportError:
        raise StudyError([f"{path}: YAML study files need PyYAML (pip install pyyaml)"],
                         str(path)) from None
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise StudyError([f"{path}: YAML syntax: {exc}".replace("\n", " ")],
                         str(path)) from None
    lines: dict[tuple, int] = {}

    def walk(n, prefix):
        if isinstance(n, yaml.MappingNode):
            for k, v in n.value:
                key = prefix + (k.value,)
                lines.setdefault(key, k.start_mark.line + 1)
                walk(v, key)
        elif isinstance(n, yaml.SequenceNode):
            for i, v in enumerate(n.value):
                lines.setdefault(prefix + (i,), v.start_mark.line + 1)
                walk(v, prefix + (i,))

    if node is not None:
        walk(node, ())
    return doc if doc is not None else {}, lines


def validate_study(path) -> list[str]:
    """Problems of a study file (empty if it is valid), each with file, line and key.

    Checks the document only; missing record files are found by
    :meth:`Study.load_records` (and :func:`run_study`).
    """
    path = Path(path)
    try:
        doc, lines = _read_document(path)
    except StudyError as exc:
        return exc.problems
    problems, _ = _parse(doc, str(path), lines, path.parent)
    return problems


def load_study(path) -> Study:
    """Read and validate a study file (TOML; YAML if PyYAML is installed).

    Raises
    ------
    StudyError
        Listing every problem with file, line and key.
    """
    path = Path(path)
    doc, lines = _read_document(path)
    return Study.from_dict(doc, source=str(path), base_dir=path.parent.resolve(),
                           lines=lines)


# --- running --------------------------------------------------------------------

@dataclass
class StudyResult:
    """What :func:`run_study` did.

    Attributes
    ----------
    table : pyarrow.Table
        The tidy results (one row per design × record case).
    out : Path
    n_cases : int
        Controlled cases (rows).
    n_computed, n_reused : int
        Cases (controlled and uncontrolled baselines) computed in this run and
        found in ``OUT/chunks``.
    elapsed : float
        Wall time of the case computations (s).
    files : dict
        ``name -> Path`` of the outputs.
    """

    table: object
    out: Path
    n_cases: int
    n_computed: int
    n_reused: int
    elapsed: float
    files: dict

    @property
    def cases_per_second(self) -> float:
        return self.n_computed / self.elapsed if self.elapsed > 0 else float("nan")


@dataclass(frozen=True)
class _Task:
    key: str
    order: int
    dt: float
    keys: tuple[str, ...]
    systems: tuple[int, ...]  # index into the order's system stack
    records: tuple[int, ...]


def _chunk_name(keys: Sequence[str]) -> str:
    h = hashlib.sha256("\n".join(keys).encode()).hexdigest()[:16]
    return f"chunk-{h}"


def _run_chunk(task: _Task, systems: dict, records: list) -> dict:
    """Worker side: the metrics of one chunk (module level, so Dask can ship it)."""
    from .distributed import single_threaded_blas

    stack = systems[task.order]
    used, local = np.unique(np.asarray(task.systems), return_inverse=True)
    sub = {k: v[used] for k, v in stack.items()}
    W = np.stack([records[i] for i in task.records])
    with single_threaded_blas():
        ops = lifted_operators(sub["A"], sub["F1"], sub["F0"])
        metrics = case_metrics(sub, local, W, task.dt, ops=ops)
    return {"case_key": list(task.keys), **metrics}


def _write_parquet(table, path: Path) -> None:
    import pyarrow.parquet as pq

    with atomic_file(path) as tmp:
        pq.write_table(table, tmp)


def _read_chunks(folder: Path, wanted: set[str]) -> dict[str, dict]:
    """Rows of the finished chunks whose case keys are in ``wanted``."""
    import pyarrow.parquet as pq

    found: dict[str, dict] = {}
    if not folder.is_dir():
        return found
    for f in sorted(folder.glob("chunk-*.parquet")):
        try:
            t = pq.read_table(f)
        except Exception as exc:  # a foreign or damaged file: say which
            raise StudyError([f"{f}: unreadable result chunk ({exc}); delete it to "
                              f"recompute its cases"]) from None
        if "case_key" not in t.column_names or any(
                k not in t.column_names for k in GRID_METRIC_KEYS):
            continue  # another results version: its keys cannot match anyway
        keys = t.column("case_key").to_pylist()
        cols = {k: t.column(k).to_numpy(zero_copy_only=False) for k in GRID_METRIC_KEYS}
        for i, key in enumerate(keys):
            if key in wanted and key not in found:
                found[key] = {k: float(cols[k][i]) for k in GRID_METRIC_KEYS}
    return found


def _plan(cases: list[tuple[str, int, int, int, int]], chunk_cases: int,
          dt: float) -> list[_Task]:
    """Chunks of (key, order, system, record, length) cases, one order and length each."""
    groups: dict[tuple[int, int], list] = {}
    for key, order, system, rec, length in cases:
        groups.setdefault((order, length), []).append((system, rec, key))
    tasks = []
    for (order, _length), items in sorted(groups.items()):
        items.sort()
        for start in range(0, len(items), chunk_cases):
            part = items[start:start + chunk_cases]
            keys = tuple(k for _, _, k in part)
            tasks.append(_Task(key=_chunk_name(keys), order=order, dt=dt, keys=keys,
                               systems=tuple(s for s, _, _ in part),
                               records=tuple(r for _, r, _ in part)))
    return tasks


def run_study(
    study: Study,
    out,
    scheduler: str = "local",
    workers: int | None = None,
    progress: bool = True,
    connect_timeout: float | None = None,
    on_chunk: Callable[[int], None] | None = None,
    plot: bool = True,
) -> StudyResult:
    """Run a study (resumably) and write its results.

    Parameters
    ----------
    study : Study
    out : path-like
        Output folder; ``out/chunks`` keeps finished cases, so a rerun with the
        same folder only computes what is missing.
    scheduler : str
        ``"local"`` (in-process, default), ``"processes"`` (a LocalCluster) or
        a Dask scheduler address.
    workers : int, optional
        Worker processes for ``"processes"`` (default 2).
    progress : bool
        Show a tqdm bar (cases done, rate, time left) on stderr.
    connect_timeout : float, optional
        Seconds to wait for a scheduler address (default
        :data:`control_design.distributed.DEFAULT_CONNECT_TIMEOUT`).
    on_chunk : callable, optional
        Called with the number of chunks written so far after each one.
    plot : bool
        Write ``summary.png``.

    Returns
    -------
    StudyResult

    Raises
    ------
    StudyError
        Bad records (before anything is written).
    control_design.distributed.SchedulerError
        An unreachable scheduler (before anything is written).
    """
    from tqdm.auto import tqdm

    from .distributed import DEFAULT_CONNECT_TIMEOUT, check_scheduler, dask_client, run_tasks

    scheduler = check_scheduler(scheduler)
    out = Path(out)
    records = study.load_records()
    points = study.design_points()

    # Designs once per (α, m_a, coupling, R); loops once per design and delay.
    designs: dict[tuple, object] = {}
    for pt in points:
        if pt.design_key not in designs:
            model = HPAMDModel(alpha=pt.alpha, mass=pt.mass, coupling=pt.coupling)
            designs[pt.design_key] = design_controller(
                model, r=pt.r_si, dt=study.dt, feedback=study.feedback, lam=study.lam,
                tol=study.tol)
    loops: list[LoopSystem] = []
    loop_index: dict[tuple, int] = {}
    point_loop: list[int] = []
    for pt in points:
        k = (pt.design_key, pt.delay, pt.law)
        if k not in loop_index:
            loop_index[k] = len(loops)
            loops.append(loop_system(designs[pt.design_key], study.evaluation, pt.delay,
                                     pt.law))
        point_loop.append(loop_index[k])
    baseline = len(loops)
    loops.append(loop_system(None, study.evaluation, model=HPAMDModel(), dt=study.dt))
    # Stability as in control_design.response: spectral radius <= UNSTABLE_RADIUS
    # (the AMD's rigid-body pole is at z = 1); the bare frame is stable.
    radius = [float(np.max(np.abs(np.linalg.eigvals(s.A)))) if s.controlled else 1.0
              for s in loops]
    stable = [r <= UNSTABLE_RADIUS for r in radius]

    # Stacks per state dimension, and every case's key.
    by_order: dict[int, list[int]] = {}
    for i, s in enumerate(loops):
        by_order.setdefault(s.order, []).append(i)
    position = {i: (order, j) for order, idx in by_order.items() for j, i in enumerate(idx)}
    stacks = {}
    for order, idx in by_order.items():
        stacks[order] = stack_systems([loops[i] for i in idx])
    case_rows = []  # (key, point index or None, record index)
    for ip, pt in enumerate(points):
        for ir, rec in enumerate(records):
            case_rows.append((study.case_key(pt, rec), ip, ir))
    base_keys = [study.case_key(None, rec) for rec in records]
    # Unstable loops diverge: their cases are not run and their metrics are NaN.
    all_cases = [(k, point_loop[ip], ir) for k, ip, ir in case_rows
                 if stable[point_loop[ip]]]
    all_cases += [(k, baseline, ir) for ir, k in enumerate(base_keys)]
    wanted = {k for k, _, _ in all_cases}
    if len({c[0] for c in case_rows} | set(base_keys)) != len(case_rows) + len(base_keys):
        raise StudyError(["the study repeats a case (the same design point and record "
                          "twice: check the grid and the records)"], study.source)

    # Connect before writing anything: an unreachable scheduler leaves no trace.
    timeout = DEFAULT_CONNECT_TIMEOUT if connect_timeout is None else connect_timeout
    with dask_client(scheduler, workers=workers, connect_timeout=timeout) as client:
        chunk_dir = out / "chunks"
        done = _read_chunks(chunk_dir, wanted)
        n_reused = len(done)
        todo = []
        for key, sys_i, rec_i in all_cases:
            if key not in done:
                order, j = position[sys_i]
                todo.append((key, order, j, rec_i, records[rec_i].motion.n_samples))
        tasks = _plan(todo, study.chunk_cases, study.dt)
        chunk_dir.mkdir(parents=True, exist_ok=True)
        bar = tqdm(total=len(all_cases), initial=n_reused, unit="case",
                   desc=study.name, disable=not progress, dynamic_ncols=True)
        written = 0

        def on_result(task: _Task, result: dict) -> None:
            nonlocal written
            import pyarrow as pa

            table = pa.table({"case_key": pa.array(result["case_key"], pa.string()),
                              **{k: pa.array(result[k], pa.float64())
                                 for k in GRID_METRIC_KEYS}})
            _write_parquet(table, chunk_dir / f"{task.key}.parquet")
            for i, key in enumerate(result["case_key"]):
                done[key] = {k: float(result[k][i]) for k in GRID_METRIC_KEYS}
            bar.update(len(task.keys))
            written += 1
            if on_chunk is not None:
                on_chunk(written)

        t0 = time.perf_counter()
        try:
            run_tasks(client, _run_chunk, tasks,
                      shared={"systems": stacks,
                              "records": [r.motion.accel for r in records]},
                      on_result=on_result)
        finally:
            bar.close()
        elapsed = time.perf_counter() - t0

    table = _results_table(study, points, records, case_rows, base_keys, done, radius,
                           stable, point_loop)
    files = _write_outputs(study, out, table, plot)
    manifest = {
        "study": study.name, "source": study.source, "results_version": RESULTS_VERSION,
        "cases": len(case_rows), "design_points": len(points), "records": len(records),
        "designs_computed": len(designs), "computed": len(todo), "reused": n_reused,
        "unstable_design_points": sum(not stable[i] for i in point_loop),
        "chunks_run": len(tasks), "elapsed_s": elapsed,
        "cases_per_s": len(todo) / elapsed if elapsed > 0 and todo else None,
        "scheduler": scheduler if "://" not in scheduler else "address",
        "evaluation": study.evaluation, "dt": study.dt, "feedback": study.feedback,
        "metrics": list(study.metrics), "columns": table.column_names,
        "files": {k: v.name for k, v in files.items()},
    }
    files["manifest"] = out / "study.json"
    with atomic_file(files["manifest"]) as tmp:
        tmp.write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")
    return StudyResult(table=table, out=out, n_cases=len(case_rows), n_computed=len(todo),
                       n_reused=n_reused, elapsed=elapsed, files=files)


def _results_table(study, points, records, case_rows, base_keys, done, radius, stable,
                   point_loop):
    import pyarrow as pa

    n = len(case_rows)
    ip = np.array([c[1] for c in case_rows], dtype=int)
    ir = np.array([c[2] for c in case_rows], dtype=int)
    cols: dict[str, object] = {"case_key": pa.array([c[0] for c in case_rows], pa.string())}
    pt_cols = {
        "r_paper": [p.r_paper for p in points], "r_si": [p.r_si for p in points],
        "alpha": [p.alpha for p in points], "mass_kg": [p.mass for p in points],
        "delay_s": [p.delay for p in points], "coupling": [p.coupling for p in points],
        "law": [p.law for p in points],
    }
    for key, values in pt_cols.items():
        cols[key] = pa.array([values[i] for i in ip])
    cols["feedback"] = pa.array([study.feedback] * n, pa.string())
    cols["evaluation"] = pa.array([study.evaluation] * n, pa.string())
    cols["dt_s"] = pa.array(np.full(n, study.dt))
    cols["spectral_radius"] = pa.array(np.array([radius[point_loop[i]] for i in ip]))
    cols["stable"] = pa.array([stable[point_loop[i]] for i in ip], pa.bool_())
    cols["record_index"] = pa.array(ir)
    cols["record_name"] = pa.array([records[i].motion.name for i in ir], pa.string())
    cols["record_source"] = pa.array([records[i].source for i in ir], pa.string())
    cols["record_id"] = pa.array([records[i].record_id for i in ir], pa.string())
    cols["record_pga_m_s2"] = pa.array(np.array([records[i].motion.pga for i in ir]))
    cols["record_duration_s"] = pa.array(np.array([records[i].motion.duration for i in ir]))
    nan_row = dict.fromkeys(GRID_METRIC_KEYS, float("nan"))
    rows = [done.get(c[0], nan_row) for c in case_rows]
    base = [done[base_keys[i]] for i in ir]
    for key in study.metrics:
        cols[key] = pa.array(np.array([r[key] for r in rows]))
    for key in study.metrics:
        if key in STRUCTURE_KEYS:
            cols[f"uncontrolled_{key}"] = pa.array(np.array([b[key] for b in base]))
    for key in study.metrics:
        if key in STRUCTURE_KEYS:
            c = np.array([r[key] for r in rows])
            u = np.array([b[key] for b in base])
            with np.errstate(divide="ignore", invalid="ignore"):
                red = np.where(u != 0, 1.0 - c / u, np.nan)
            cols[f"reduction_{key}"] = pa.array(red)
    return pa.table(cols)


def _write_outputs(study: Study, out: Path, table, plot: bool) -> dict:
    import pyarrow.csv as pcsv

    files = {"parquet": out / "results.parquet", "csv": out / "results.csv"}
    _write_parquet(table, files["parquet"])
    with atomic_file(files["csv"]) as tmp:
        pcsv.write_csv(table, tmp)
    if plot:
        files["summary"] = out / "summary.png"
        with atomic_file(files["summary"]) as tmp:
            summary_plot(table, tmp, title=study.name)
    return files


def summary_plot(table, path, title: str = "") -> None:
    """Median and 84th percentile reductions against R, one line per α.

    One panel per reduction column of ``table``; the percentiles are over
    records and every other swept parameter (m_a, delay, coupling) at the
    same (α, R).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    red_cols = [c for c in table.column_names if c.startswith("reduction_")][:3]
    if not red_cols:
        red_cols = []
    r = table.column("r_paper").to_numpy()
    alpha = table.column("alpha").to_numpy()
    fig, axes = plt.subplots(1, max(1, len(red_cols)), figsize=(4.2 * max(1, len(red_cols)),
                                                                3.6), squeeze=False)
    labels = {"reduction_roof_abs_accel_peak_m_s2": "roof acceleration",
              "reduction_roof_disp_peak_m": "roof displacement",
              "reduction_sri": "SRI"}
    for ax, col in zip(axes[0], red_cols, strict=False):
        vals = table.column(col).to_numpy(zero_copy_only=False)
        for a in np.unique(alpha):
            pts = []
            for x in np.unique(r[alpha == a]):
                v = vals[(alpha == a) & (r == x)]
                v = v[np.isfinite(v)]  # unstable designs (NaN) are left out
                if v.size:
                    pts.append((x, np.median(v), np.percentile(v, 84)))
            if not pts:
                continue
            rs, med, p84 = (np.array(c) for c in zip(*pts, strict=True))
            line, = ax.semilogx(rs, 100 * med, "o-", label=f"α = {a:g} median")
            ax.semilogx(rs, 100 * p84, "--", color=line.get_color(),
                        label=f"α = {a:g} 84th pct")
        ax.set_xlabel("R (paper's units)")
        ax.set_ylabel(f"reduction of {labels.get(col, col[10:])} (%)")
        ax.grid(True, which="both", alpha=0.3)
    if red_cols:
        axes[0][0].legend(fontsize=7)
    fig.suptitle(f"{title}: {table.num_rows} cases" if title else f"{table.num_rows} cases")
    fig.tight_layout()
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)


def read_results(out):
    """The results table of a study output folder (``pyarrow.Table``)."""
    import pyarrow.parquet as pq

    return pq.read_table(Path(out) / "results.parquet")
