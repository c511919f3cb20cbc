"""Parameter studies: a study file, its grid of cases, and a resumable batched run.

A *study* sweeps design parameters (R, α, m_a, loop delay, coupling) over a
set of ground motions (recorded, scaled, or synthetic Kanai–Tajimi) and
tabulates every metric of every design × record *case*.  The format of the
study file is documented in ``docs/STUDIES.md``; :func:`load_study` reads
it (:mod:`control_design.sweep.parse`), :func:`validate_study` lists its
problems (fmpy style: a list of strings, empty when the file is good) and
:func:`run_study` runs it:

1. the records are loaded (or generated), brought to the controller's Δt and
   taken at each intensity of ``[grid] intensity``
   (:mod:`control_design.sweep.study_records`);
2. every design is computed once per parameter point (cached by
   (α, m_a, coupling, R): the delay does not change the gain);
3. the cases not already in ``OUT/chunks`` are grouped into chunks (same
   state dimension and record length, so a chunk is one vectorised batch)
   and run on Dask (:mod:`control_design.sweep.schedulers`) with
   :func:`control_design.sweep.engine.case_metrics`; the cases of a building
   with ``[hysteresis]`` run one by one through the hysteretic response
   (:mod:`control_design.sweep.hysteretic_cases`);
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

import hashlib
import itertools
import json
from dataclasses import dataclass, field
from pathlib import Path

from ..building_file import paper_building
from ..constants import DEFAULT_DT, PAPER_AMD_MASS_KG, r_paper_to_si, r_si_to_paper
from ..exceptions import StudyError
from ..hysteretic_response import DEFAULT_SUBSTEPS
from ..loops import DEFAULT_EVALUATION
from ..metrics import GRID_METRIC_KEYS
from ..synthetic import KanaiTajimi
from .buildings import PAPER_BUILDING, building_id, study_metric_keys
from .study_records import StudyRecord, kanai_tajimi_generator, load_study_records
from .study_table import DEFAULT_CHUNK_CASES

__all__ = ['RESULTS_VERSION', 'DesignPoint', 'StudyRecord', 'Study']


#: Part of every case key: bump it when a metric's definition changes, so
#: that old chunk files are not reused.
RESULTS_VERSION = 1


@dataclass(frozen=True)
class DesignPoint:
    """One point of the parameter grid (SI; R also as printed in the paper).

    Attributes
    ----------
    r_si : float
        Control weight R in SI (1/N²).
    r_paper : float
        The same R as printed in the paper (kgf-based).
    alpha : float
        Stroke amplification α of the pulley block (dimensionless).
    mass : float
        AMD mass m_a (kg).
    delay : float
        Loop delay τ (s).
    coupling : str
        The AMD's coupling to its floor (:data:`control_design.model.COUPLINGS`).
    law : str
        The control law for a delay (``"paper"`` or ``"delay-aware"``).
    building : str
        ``[grid] building`` as written (``"paper"``: the paper's frame).
    amd_floor : int
        The AMD's floor, counted down from the roof (1 = roof).
    """

    r_si: float
    r_paper: float
    alpha: float
    mass: float
    delay: float
    coupling: str
    law: str = "paper"
    building: str = PAPER_BUILDING
    amd_floor: int = 1

    @property
    def design_key(self) -> tuple:
        """What the gain depends on (the delay does not change it)."""
        return (self.alpha, self.mass, self.coupling, self.r_si, self.building, self.amd_floor)


@dataclass
class Study:
    """A validated study description (see ``docs/STUDIES.md``).

    Build one with :func:`load_study` (from a file) or :meth:`from_dict`.

    Attributes
    ----------
    name : str
        Name of the study (reports, the default output folder).
    grid : dict of str to list
        The swept parameters, each axis a list of values (``[grid]``).
    records : list of dict
        The checked ``[[records]]`` tables.
    metrics : tuple of str
        The metric columns of the results.
    evaluation : str
        ``"zoh"`` or ``"foh"``: the discretisation of the loop.
    dt : float
        Controller sampling period Δt (s).
    feedback : str
        ``"output"`` or ``"state"``: the gain's feedback.
    lam : float
        Step factor of the gain iteration (dimensionless).
    tol : float
        Tolerance of the gain iteration.
    chunk_cases : int
        Cases per chunk file and task.
    description : str
        Free text.
    source : str or None
        The study file (None: built from a document).
    base_dir : pathlib.Path
        Folder the relative paths start from.
    record_lines : list of int or None
        Source line of each ``[[records]]`` table.
    buildings : dict
        ``[grid] building`` entry -> :class:`~control_design.building.Building`
        (default: the paper's frame only).
    substeps : int
        Substeps per sample of the hysteretic response (buildings with
        ``[hysteresis]`` only; docs/HYSTERESIS.md).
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
    buildings: dict = field(default_factory=dict)
    substeps: int = DEFAULT_SUBSTEPS

    def building(self, name: str = PAPER_BUILDING):
        """The :class:`~control_design.building.Building` of a ``[grid] building`` entry.

        Parameters
        ----------
        name : str
            The entry as written in ``[grid] building`` (``"paper"``: the paper's frame).

        Returns
        -------
        Building
        """
        if name not in self.buildings:
            self.buildings[name] = paper_building()  # only "paper" is ever missing
        return self.buildings[name]

    def hysteretic(self, name: str = PAPER_BUILDING) -> bool:
        """Whether the building of a ``[grid] building`` entry has ``[hysteresis]``.

        Parameters
        ----------
        name : str
            The entry as written in ``[grid] building``.

        Returns
        -------
        bool
        """
        return self.building(name).hysteresis is not None

    def metric_columns(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """(every metric column, the structure's) for the study's largest building,
        with the hysteretic columns if any building has ``[hysteresis]``."""
        names = self.grid.get("building", [PAPER_BUILDING])
        return study_metric_keys(max(self.building(b).n_floors for b in names),
                                 any(self.hysteretic(b) for b in names))

    @classmethod
    def from_dict(cls, doc: dict, source: str | None = None, base_dir=None,
                  lines: dict[tuple, int] | None = None,
                  max_cases: int | None = None) -> Study:
        """Validate a parsed study document and build the study.

        Parameters
        ----------
        doc : dict
            The parsed document (TOML or YAML).
        source : str, optional
            The file it came from, for the messages.
        base_dir : path-like, optional
            Folder the relative paths start from (default: the working folder).
        lines : dict, optional
            ``key path -> line`` of the document's keys, for the messages.
        max_cases : int, optional
            Bound on the cases (design points × records) and each grid axis;
            default: the ``cases`` work limit (docs/WORK_LIMITS.md).

        Returns
        -------
        Study

        Raises
        ------
        StudyError
            Listing every problem (:func:`validate_study`).
        """
        from .parse import parse_study  # the parser builds a Study: imported on use

        problems, study = parse_study(doc, source, lines, base_dir, max_cases)
        if problems:
            raise StudyError(problems, source)
        return study

    # --- grid ---------------------------------------------------------------
    def design_points(self) -> list[DesignPoint]:
        """The grid's points: building outermost, then the AMD floor, α, m_a, coupling,
        law, delay, R.

        Returns
        -------
        list of DesignPoint
        """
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
        """Load, generate, resample and scale every record, in study order, each at
        every intensity of ``[grid] intensity`` in turn.

        Returns
        -------
        list of StudyRecord

        Raises
        ------
        StudyError
            A missing file or folder, a folder without matching files, a
            malformed record (the reader's message, with the file and line).
        """
        return load_study_records(self)

    def generator(self, spec: dict) -> KanaiTajimi:
        """The :class:`~control_design.synthetic.KanaiTajimi` of a record table.

        Parameters
        ----------
        spec : dict
            A checked ``[[records]]`` table of kind ``"kanai-tajimi"``.

        Returns
        -------
        KanaiTajimi
        """
        return kanai_tajimi_generator(spec, self.dt)

    # --- keys ---------------------------------------------------------------
    def _common(self) -> dict:
        return {"v": RESULTS_VERSION, "evaluation": self.evaluation, "dt": self.dt,
                "feedback": self.feedback, "lam": self.lam, "tol": self.tol}

    def case_key(self, point: DesignPoint | str | None, record: StudyRecord) -> str:
        """Hash identifying a case's result.

        Parameters
        ----------
        point : DesignPoint, str or None
            The design point; a ``[grid] building`` entry (or None, the paper's
            frame): that building uncontrolled.
        record : StudyRecord
            The record, at its intensity.

        Returns
        -------
        str
            24 hexadecimal digits.
        """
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
        if self.hysteretic(building):
            doc["substeps"] = self.substeps
        text = json.dumps(doc, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:24]
