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
   and run on Dask (:mod:`control_design.sweep.schedulers`) with
   :func:`control_design.sweep.engine.case_metrics`;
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
:func:`control_design.lifted.lifted_recursion_cases`), so the in-process,
process and cluster runs and a resumed run give the same table bit for bit
on one machine.
"""

from __future__ import annotations

import fnmatch
import hashlib
import itertools
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..constants import (
    DEFAULT_DT,
    PAPER_AMD_MASS_KG,
    r_paper_to_si,
    r_si_to_paper,
)
from ..exceptions import StudyError
from ..laws import DELAY_LAWS
from ..loops import DEFAULT_EVALUATION
from ..metrics import FORMER_METRIC_KEYS, GRID_METRIC_KEYS
from ..model import COUPLINGS
from ..records import GroundMotion, load_record, scale_to_pga
from ..response import prepare_record
from ..synthetic import (
    KT_DEFAULT_OMEGA_G,
    KT_DEFAULT_ZETA_G,
    Envelope,
    KanaiTajimi,
)
from ..work_limits import check_count
from .checks import (
    DEFAULT_CHUNK_CASES,
    GRID_KEYS,
    METRICS_KEYS,
    PAPER_BUILDING,
    TOP_KEYS,
    Problems,
    building_id,
    check_delays,
    check_unknown_keys,
    grid_values,
    parse_building_axes,
    parse_record,
    parse_study_table,
    study_metric_keys,
)
from .size import check_loop_memory, check_study_size

__all__ = ['RESULTS_VERSION', 'DesignPoint', 'StudyRecord', 'Study']


#: Part of every case key: bump it when a metric's definition changes, so
#: that old chunk files are not reused.
RESULTS_VERSION = 1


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
    #: ``[grid] building`` as written ("paper": the paper's frame) and the AMD's
    #: floor, counted down from the roof (1 = roof).
    building: str = PAPER_BUILDING
    amd_floor: int = 1

    @property
    def design_key(self) -> tuple:
        """What the gain depends on (the delay does not change it)."""
        return (self.alpha, self.mass, self.coupling, self.r_si, self.building, self.amd_floor)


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
    dt: float = DEFAULT_DT
    feedback: str = "output"
    lam: float = 1.0
    tol: float = 1e-10
    chunk_cases: int = DEFAULT_CHUNK_CASES
    description: str = ""
    source: str | None = None
    base_dir: Path = field(default_factory=Path.cwd)
    record_lines: list[int | None] = field(default_factory=list)
    #: ``[grid] building`` entry -> :class:`~control_design.building.Building`
    #: (default: the paper's frame only).
    buildings: dict = field(default_factory=dict)

    def building(self, name: str = PAPER_BUILDING):
        """The :class:`~control_design.building.Building` of a ``[grid] building`` entry."""
        if name not in self.buildings:
            from ..building_file import paper_building

            self.buildings[name] = paper_building()  # only "paper" is ever missing
        return self.buildings[name]

    def metric_columns(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """(every metric column, the structure's) for the study's largest building."""
        names = self.grid.get("building", [PAPER_BUILDING])
        return study_metric_keys(max(self.building(b).n_floors for b in names))

    @classmethod
    def from_dict(cls, doc: dict, source: str | None = None, base_dir=None,
                  lines: dict[tuple, int] | None = None,
                  max_cases: int | None = None) -> Study:
        """Validate a parsed study document and build the study.

        ``max_cases`` bounds the cases (design points × records) and each grid
        axis; default: the ``cases`` work limit (docs/WORK_LIMITS.md).

        Raises
        ------
        StudyError
            Listing every problem (:func:`validate_study`).
        """
        problems, study = parse_study(doc, source, lines, base_dir, max_cases)
        if problems:
            raise StudyError(problems, source)
        return study

    # --- grid ---------------------------------------------------------------
    def design_points(self) -> list[DesignPoint]:
        """The grid's points: building outermost, then the AMD floor, α, m_a, coupling,
        law, delay, R."""
        g = self.grid
        if "r" in g:
            rs = [(r, r_si_to_paper(r)) for r in g["r"]]
        else:
            rs = [(r_paper_to_si(r), r) for r in g["r_paper"]]
        points = []
        for building, floor, alpha, mass, coupling, law, delay, (r_si, r_paper) in \
                itertools.product(g.get("building", [PAPER_BUILDING]),
                                  g.get("amd_floor", [None]), g["alpha"], g["mass"],
                                  g["coupling"], g["law"], g["delay"], rs):
            # Not in the grid: the building file's AMD (its floor and mass), else the
            # roof and the paper's mass.
            amd = self.building(building).amds[0] if self.building(building).amds else None
            floor = floor if floor is not None else amd.floor if amd else 1
            mass = mass if mass is not None else amd.mass if amd else PAPER_AMD_MASS_KG
            points.append(DesignPoint(r_si=r_si, r_paper=r_paper, alpha=alpha, mass=mass,
                                      delay=delay, coupling=coupling, law=law,
                                      building=building, amd_floor=int(floor)))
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
        problems = Problems(self.source, None)
        for i, spec in enumerate(self.records):
            where = f"[[records]] #{i + 1} ({spec['kind']})"
            try:
                out.extend(self._load_one(spec))
                check_count("samples", sum(r.motion.n_samples for r in out),
                            "samples in the records so far", "the study's records")
            except (ValueError, OSError) as exc:
                line = self.record_lines[i] if i < len(self.record_lines) else None
                loc = f"{self.source}:{line}" if self.source and line else (self.source or
                                                                             "study")
                problems.items.append(f"{loc}: {where}: {exc}")
                if "HPAMD_MAX_SAMPLES" in str(exc):
                    break  # loading more would only add to it
        if problems.items:
            raise StudyError(problems.items, self.source)
        return out

    def _resolve(self, path: str) -> Path:
        p = Path(path).expanduser()
        return p if p.is_absolute() else self.base_dir / p

    def _scaled(self, motion: GroundMotion, source: str, pga,
                time_scales=None) -> list[StudyRecord]:
        timed = [prepare_record(motion, self.dt, s) for s in (time_scales or [1.0])]
        versions = [m if pga is None else scale_to_pga(m, g) for m in timed
                    for g in (pga or [None])]
        return [StudyRecord(m, source, _record_id(m)) for m in versions]

    def _load_one(self, spec: dict) -> list[StudyRecord]:
        kind = spec["kind"]
        pga = spec.get("pga")
        if kind != "kanai-tajimi":
            return self._load_recorded(spec, pga, spec.get("time_scale"))
        gen = self.generator(spec)
        motions = gen.motions(int(spec["count"]))
        return [r for i, m in enumerate(motions)
                for r in self._scaled(m, f"kanai-tajimi seed {gen.seed} #{i}", None,
                                      spec.get("time_scale"))]

    def _load_recorded(self, spec: dict, pga, time_scales) -> list[StudyRecord]:
        kind = spec["kind"]
        if kind == "elcentro":
            return self._scaled(load_record("elcentro"), "elcentro", pga, time_scales)
        if kind == "file":
            paths = spec["paths"]
            out = []
            for raw in paths:
                path = self._resolve(raw)
                if not path.is_file():
                    raise ValueError(f"record file {str(path)!r} does not exist")
                out.extend(self._scaled(load_record(str(path), units=spec.get("units")),
                                        str(raw), pga, time_scales))
            return out
        folder = self._resolve(spec["path"])  # kind "folder"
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
                                    str(Path(spec["path"]) / f.name), pga, time_scales))
        return out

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
        if point is None or isinstance(point, str):  # a building's uncontrolled case
            building = point or PAPER_BUILDING
            doc = {"v": RESULTS_VERSION, "evaluation": self.evaluation, "dt": self.dt,
                   "uncontrolled": True, "record": record.record_id}
        else:
            building = point.building
            doc["design"] = [point.r_si, point.alpha, point.mass, point.delay,
                             point.coupling, point.law]
            if point.amd_floor != 1:
                doc["amd_floor"] = point.amd_floor
        if building != PAPER_BUILDING:  # the paper's keys are those of earlier runs
            doc["building"] = building_id(self.building(building))
        text = json.dumps(doc, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:24]


def _parse_grid(p: Problems, doc: dict, kw: dict, base_dir=None) -> dict[str, list]:
    """The [grid] table: name -> values, with the defaults of the keys left out."""
    grid_doc = doc.get("grid")
    grid: dict[str, list] = {}
    if not isinstance(grid_doc, dict):
        p.add(("grid",), "missing: a [grid] table naming at least r_paper (or r) and alpha"
              if grid_doc is None else "must be a table")
        grid_doc = {}
    check_unknown_keys(p, ("grid",), grid_doc, GRID_KEYS)
    axes, kw["buildings"] = parse_building_axes(p, grid_doc, base_dir)
    grid.update(axes)
    if ("r" in grid_doc) == ("r_paper" in grid_doc):
        p.add(("grid",), "give exactly one of r_paper (R as printed in the paper) and r (SI)")
    for key in ("r_paper", "r"):
        if key in grid_doc:
            v = grid_values(p, ("grid", key), grid_doc[key], positive=True)
            if v is not None and key == "r_paper" and min(map(r_paper_to_si, v)) <= 0:
                p.add(("grid", key), f"{min(v):g} is zero in SI (R_SI = R_paper / g underflows)")
            elif v is not None:
                grid[key] = v
    # With building files, m_a defaults to each file's AMD mass (None: resolved per building).
    defaults = {"alpha": None, "mass": [None if "building" in grid_doc else PAPER_AMD_MASS_KG],
                "delay": [0.0], "coupling": ["paper"], "law": ["paper"]}
    for key, default in defaults.items():
        if key not in grid_doc:
            if default is None:
                p.add(("grid",), f"missing key {key!r}")
            else:
                grid[key] = default
            continue
        v = grid_values(p, ("grid", key), grid_doc[key], text=key in ("coupling", "law"),
                         positive=key in ("alpha", "mass"), nonneg=key == "delay")
        if v is None:
            continue
        choices = {"coupling": COUPLINGS, "law": DELAY_LAWS}.get(key)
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
        if key == "delay":
            check_delays(p, ("grid", key), v, kw.get("dt", DEFAULT_DT))
        grid[key] = v
    return grid


def _parse_records(p: Problems, doc: dict, lines, dt: float) -> tuple[list[dict], list]:
    """The [[records]] tables, and the source line of each."""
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
        rec = parse_record(p, path, spec, dt)
        if rec is not None:
            records.append(rec)
    return records, record_lines


def _parse_metrics(p: Problems, doc: dict,
                   known: tuple[str, ...] = GRID_METRIC_KEYS) -> tuple[str, ...]:
    """The [metrics] table: the metric names, in the order of ``known`` (the study's
    columns, :data:`known` for the paper's frame)."""
    metrics = doc.get("metrics", {})
    names = known
    if not isinstance(metrics, dict):
        p.add(("metrics",), "must be a table")
        return names
    check_unknown_keys(p, ("metrics",), metrics, METRICS_KEYS)
    if "names" in metrics:
        v = metrics["names"]
        if not isinstance(v, list) or not v or not all(isinstance(x, str) for x in v):
            p.add(("metrics", "names"), "must be a non-empty list of metric names")
        else:
            bad = [x for x in v if x not in known]
            if bad:
                renamed = FORMER_METRIC_KEYS.get(bad[0])
                hint = f" (renamed {renamed!r})" if renamed else ""
                p.add(("metrics", "names"), f"unknown metric {bad[0]!r}{hint}; known: "
                                            f"{', '.join(known)}")
            elif len(set(v)) != len(v):
                p.add(("metrics", "names"), "repeats a metric")
            else:
                names = tuple(k for k in known if k in v)
    return names


def parse_study(doc, source, lines, base_dir,
                max_cases: int | None = None) -> tuple[list[str], Study | None]:
    """A parsed study document: (problems, study); the study is None if any problem."""
    p = Problems(source, lines, max_cases)
    if not isinstance(doc, dict):
        p.add((), "a study must be a table")
        return p.items, None
    check_unknown_keys(p, (), doc, TOP_KEYS)
    kw = parse_study_table(p, doc)
    grid = _parse_grid(p, doc, kw, base_dir)
    records, record_lines = _parse_records(p, doc, lines,
                                           kw.get("dt", DEFAULT_DT))
    floors = max([b.n_floors for b in kw["buildings"].values()], default=5)
    names = _parse_metrics(p, doc, study_metric_keys(floors)[0])
    if not p.items:
        check_study_size(p, grid, records,
                         Path(base_dir) if base_dir is not None else Path.cwd())
    if not p.items:
        check_loop_memory(p, grid, kw["buildings"], kw.get("dt", DEFAULT_DT))
    if p.items:
        return p.items, None
    name = kw.pop("name", Path(source).stem if source else "study")
    study = Study(name=name, grid=grid, records=records, metrics=names, source=source,
                  base_dir=Path(base_dir) if base_dir is not None else Path.cwd(),
                  record_lines=record_lines, **kw)
    return [], study
