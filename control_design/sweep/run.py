"""Running a study: plan the chunks, run them in process or on Dask, write the results.
"""

from __future__ import annotations

import contextlib
import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..constants import N_STOREYS, STANDARD_GRAVITY
from ..exceptions import StudyError
from ..files import (
    NotOwnedError,
    atomic_file,
    check_not_symlink,
    check_replaceable_file,
    output_lock,
    owned_files,
    record_owned,
    remove_stale_temporaries,
)
from ..gain import design_controller
from ..heap import heap_kept
from ..laws import law_for
from ..lifted import UNSTABLE_RADIUS
from ..loop_systems import LoopSystem, loop_system, stack_systems
from ..metrics import GRID_METRIC_KEYS
from ..model import HPAMDModel
from ..progress import note, progress_bar
from .buildings import study_metric_keys
from .engine import run_chunk
from .hysteretic_cases import HystereticSetup, plan_hysteretic_chunks, run_hysteretic_chunk
from .plan import ChunkTask, PreparedStudy, plan_chunks
from .results import (
    chunk_table,
    read_chunks,
    results_table,
    write_outputs,
    write_parquet,
)
from .schedulers import (
    DEFAULT_CONNECT_TIMEOUT,
    check_scheduler,
    dask_client,
    run_tasks,
)
from .spec import RESULTS_VERSION, Study

__all__ = ['StudyResult', 'run_study']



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
    notes : tuple of str
        What the run found and mended (a chunk that did not match its
        checksum, computed again); also printed on stderr.
    """

    table: object
    out: Path
    n_cases: int
    n_computed: int
    n_reused: int
    elapsed: float
    files: dict
    notes: tuple = ()

    @property
    def cases_per_second(self) -> float:
        return self.n_computed / self.elapsed if self.elapsed > 0 else float("nan")


def _prepare(study: Study) -> PreparedStudy:
    """Records, designs, loop systems (stacked per order), stability and case keys."""
    records = study.load_records()
    points = study.design_points()

    # Designs once per (α, m_a, coupling, R); loops once per design and delay.
    designs: dict[tuple, object] = {}
    for pt in points:
        if pt.design_key not in designs:
            # The paper's frame from its file: the same model as HPAMDModel(alpha, ...).
            model = HPAMDModel(building=study.building(pt.building), floor=pt.amd_floor,
                               alpha=pt.alpha, mass=pt.mass, coupling=pt.coupling)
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
    # One uncontrolled loop per building (its bare structure; a free AMD mass does
    # not move it), the last loops.
    names = list(dict.fromkeys(pt.building for pt in points))
    baseline = {name: len(loops) + i for i, name in enumerate(names)}
    for name in names:
        loops.append(loop_system(None, study.evaluation, dt=study.dt, model=HPAMDModel(
            structure=study.building(name).matrices())))
    # Stability as in control_design.metrics: spectral radius <= UNSTABLE_RADIUS
    # (the AMD's rigid-body pole is at z = 1); the bare frame is stable.
    radius = [float(np.max(np.abs(np.linalg.eigvals(s.A)))) if s.controlled else 1.0
              for s in loops]
    stable = [r <= UNSTABLE_RADIUS for r in radius]

    # Stacks per state dimension and output count (buildings of different sizes may
    # share an order), and every case's key.
    by_order: dict[tuple[int, int], list[int]] = {}
    for i, s in enumerate(loops):
        by_order.setdefault((s.order, s.outputs.shape[1]), []).append(i)
    position = {i: (order, j) for order, idx in by_order.items() for j, i in enumerate(idx)}
    stacks = {}
    for order, idx in by_order.items():
        stacks[order] = stack_systems([loops[i] for i in idx])
    case_rows = []  # (key, point index or None, record index)
    for ip, pt in enumerate(points):
        for ir, rec in enumerate(records):
            case_rows.append((study.case_key(pt, rec), ip, ir))
    # The uncontrolled case of each building under each record.
    base_keys = {(name, ir): study.case_key(name, rec) for name in names
                 for ir, rec in enumerate(records)}
    # Unstable loops diverge: their cases are not run and their metrics are NaN.
    all_cases = [(k, point_loop[ip], ir) for k, ip, ir in case_rows
                 if stable[point_loop[ip]]]
    all_cases += [(k, baseline[name], ir) for (name, ir), k in base_keys.items()]
    wanted = {k for k, _, _ in all_cases}
    if len({c[0] for c in case_rows} | set(base_keys.values())) != \
            len(case_rows) + len(base_keys):
        raise StudyError(["the study repeats a case (the same design point and record "
                          "twice: check the grid and the records)"], study.source)
    return PreparedStudy(records=records, points=points, designs=designs, point_loop=point_loop,
                     radius=radius, stable=stable, position=position, stacks=stacks,
                     case_rows=case_rows, base_keys=base_keys, all_cases=all_cases,
                     wanted=wanted,
                     hysteretic=_hysteretic_setup(study, points, point_loop, designs,
                                                  baseline))


def _hysteretic_setup(study: Study, points, point_loop, designs: dict,
                      baseline: dict) -> HystereticSetup | None:
    """The controllers (design, law, hysteresis) and bare buildings of the loops whose
    building has ``[hysteresis]`` (None: the study has none)."""
    controllers = {}
    for pt, loop in zip(points, point_loop, strict=True):
        if study.hysteretic(pt.building) and loop not in controllers:
            design = designs[pt.design_key]
            controllers[loop] = (design, law_for(design, pt.delay, pt.law),
                                 study.building(pt.building).hysteresis)
    bare = {loop: (HPAMDModel(structure=study.building(name).matrices()),
                   study.building(name).hysteresis)
            for name, loop in baseline.items() if study.hysteretic(name)}
    if not bare:
        return None
    return HystereticSetup(controllers=controllers, bare=bare, substeps=study.substeps)


def _manifest(study: Study, table, files: dict, prep: PreparedStudy, scheduler: str, *,
              computed: int, reused: int, chunks: int, elapsed: float) -> dict:
    """The contents of ``study.json``."""
    case_rows, points, records = prep.case_rows, prep.points, prep.records
    return {
        "study": study.name, "source": study.source, "results_version": RESULTS_VERSION,
        "cases": len(case_rows), "design_points": len(points), "records": len(records),
        "designs_computed": len(prep.designs), "computed": computed, "reused": reused,
        "unstable_design_points": sum(not prep.stable[i] for i in prep.point_loop),
        "chunks_run": chunks, "elapsed_s": elapsed,
        "cases_per_s": computed / elapsed if elapsed > 0 and computed else None,
        "scheduler": scheduler if "://" not in scheduler else "address",
        "evaluation": study.evaluation, "dt": study.dt, "feedback": study.feedback,
        "substeps": None if prep.hysteretic is None else prep.hysteretic.substeps,
        "metrics": list(study.metrics), "columns": table.column_names,
        "files": {k: v.name for k, v in files.items()},
    }


class _ChunkWriter:
    """``on_result`` of the chunks: write each to its Parquet file at once, keep its rows."""

    def __init__(self, chunk_dir: Path, done: dict, bar, on_chunk, check=None,
                 keys: tuple[str, ...] = GRID_METRIC_KEYS) -> None:
        self.chunk_dir, self.done, self.bar, self.on_chunk = chunk_dir, done, bar, on_chunk
        self.check = check  # refuses a chunk before it is written (non-finite metrics)
        self.keys = keys  # the study's columns: a smaller building's missing drifts are NaN
        self.written = 0

    def __call__(self, task: ChunkTask, result: dict) -> None:
        if self.check is not None:
            self.check(result)
        keys = result["case_key"]
        nan = np.full(len(keys), np.nan)
        columns = {k: np.asarray(result.get(k, nan), dtype=float) for k in self.keys}
        write_parquet(chunk_table(keys, columns), self.chunk_dir / f"{task.key}.parquet")
        values = {k: column.tolist() for k, column in columns.items()}
        for i, key in enumerate(keys):
            self.done[key] = {k: column[i] for k, column in values.items()}
        self.bar.update(len(task.keys))
        self.written += 1
        if self.on_chunk is not None:
            self.on_chunk(self.written)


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
        :data:`control_design.sweep.schedulers.DEFAULT_CONNECT_TIMEOUT`).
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
    control_design.sweep.schedulers.SchedulerError
        An unreachable scheduler (before anything is written).
    """
    scheduler = check_scheduler(scheduler)
    heap_kept()  # a bad HPAMD_HEAP is refused before anything is designed or written
    out = Path(out)
    prep = _prepare(study)
    records = prep.records

    # Connect before writing anything: an unreachable scheduler leaves no trace.
    timeout = DEFAULT_CONNECT_TIMEOUT if connect_timeout is None else connect_timeout
    with dask_client(scheduler, workers=workers, connect_timeout=timeout) as client, \
            _locked_output(out, study):
        chunk_dir = out / "chunks"
        notes: list[str] = []
        done = read_chunks(chunk_dir, prep.wanted, study.metric_columns()[0], notes)
        for text in notes:
            note(f"note: {text}")
        finite = _FiniteCheck(prep, study)
        finite.reused(done)  # a reused case is checked as a computed one is
        n_reused = len(done)
        tasks, yielding_tasks = _plan(study, prep, done)
        chunk_dir.mkdir(parents=True, exist_ok=True)
        bar = progress_bar(len(prep.all_cases), study.name, unit="case", enabled=progress,
                           initial=n_reused, dynamic_ncols=True)
        on_result = _ChunkWriter(chunk_dir, done, bar, on_chunk, finite,
                                 study.metric_columns()[0])
        t0 = time.perf_counter()
        accel = [r.motion.accel for r in records]
        try:
            run_tasks(client, run_chunk, tasks,
                      shared={"systems": prep.stacks, "records": accel},
                      on_result=on_result)
            run_tasks(client, run_hysteretic_chunk, yielding_tasks,
                      shared={"setup": prep.hysteretic, "records": accel},
                      on_result=on_result)
        finally:
            bar.close()
        elapsed = time.perf_counter() - t0
        computed = sum(len(task.keys) for task in tasks + yielding_tasks)

        # Still under the lock: the outputs of one run, never of two.
        table = results_table(study, prep, done)
        files = write_outputs(study, out, table, plot)
        manifest = _manifest(study, table, files, prep, scheduler, computed=computed,
                             reused=n_reused, chunks=len(tasks) + len(yielding_tasks),
                             elapsed=elapsed)
        files["manifest"] = out / "study.json"
        with atomic_file(files["manifest"]) as tmp:
            tmp.write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")
        record_owned(out, [Path(f).name for f in files.values()])
    return StudyResult(table=table, out=out, n_cases=len(prep.case_rows), n_computed=computed,
                       n_reused=n_reused, elapsed=elapsed, files=files, notes=tuple(notes))


def _plan(study: Study, prep: PreparedStudy, done: dict) -> tuple[list, list]:
    """The chunks of the cases not in ``done``: (batched engine's, hysteretic response's)."""
    setup = prep.hysteretic
    yielding = set() if setup is None else set(setup.controllers) | set(setup.bare)
    todo, todo_yielding = [], []
    for key, sys_i, rec_i in prep.all_cases:
        if key in done:
            continue
        if sys_i in yielding:
            todo_yielding.append((key, sys_i, rec_i))
        else:
            order, j = prep.position[sys_i]
            todo.append((key, order, j, rec_i, prep.records[rec_i].motion.n_samples))
    return (plan_chunks(todo, study.chunk_cases, study.dt),
            plan_hysteretic_chunks(todo_yielding, study.chunk_cases, study.dt))


#: The files a run writes in its output folder (besides ``chunks/``).
OUTPUT_NAMES = ("results.parquet", "results.csv", "summary.png", "study.json")


@contextlib.contextmanager
def _locked_output(out: Path, study: Study):
    """Hold the output folder's lock; remove what a killed run left there."""
    if out.exists() and not out.is_dir():
        raise StudyError([f"{out}: exists and is not a folder"], study.source)
    check_not_symlink(out / "chunks", "study chunks folder")
    with output_lock(out):
        check_not_symlink(out / "chunks", "study chunks folder")  # again, under the lock
        # Holding the lock, any temporary left here was left by a killed run.
        remove_stale_temporaries(out / "chunks", ["chunk-*.parquet"])
        remove_stale_temporaries(out, OUTPUT_NAMES)
        # Only what an earlier run wrote is replaced; anything else here is left alone.
        for name in OUTPUT_NAMES:
            check_replaceable_file(out / name)
        if (out / "chunks").exists() and "chunks/" not in owned_files(out):
            raise NotOwnedError(f"{out / 'chunks'}: exists and was not written by hpamd; "
                                f"not writing study chunks into it: move it or choose "
                                f"another --out")
        record_owned(out, ["chunks/"])
        yield


class _FiniteCheck:
    """Refuse a chunk with a non-finite metric of a stable loop, naming the case."""

    def __init__(self, prep, study: Study | None = None) -> None:
        self.prep = prep
        points = prep.points
        self.case_of = {k: (ip, ir, points[ip].building) for k, ip, ir in prep.case_rows}
        self.case_of.update({k: (None, ir, name) for (name, ir), k in prep.base_keys.items()})
        self.columns = {}  # building -> (its metric columns, its structure's)
        for _, _, name in self.case_of.values():
            if name not in self.columns:
                n = study.building(name).n_floors if study is not None else N_STOREYS
                self.columns[name] = study_metric_keys(
                    n, study is not None and study.hysteretic(name))

    def reused(self, done: dict) -> None:
        """Check the cases found in the chunks (``case key -> metrics``) as computed ones."""
        if done:
            keys = list(done)
            self({"case_key": keys} | {m: np.array([done[k].get(m, np.nan) for k in keys])
                                       for m in next(iter(done.values()))})

    def __call__(self, result: dict) -> None:
        if not self._has_problem(result):
            return
        diverged = result.get("diverged") or [""] * len(result["case_key"])
        for i, key in enumerate(result["case_key"]):
            ip, ir, name = self.case_of[key]
            if diverged[i]:
                raise StudyError([f"{self._case(ip, ir)}: {diverged[i]}"])
            # The uncontrolled frame has no AMD: its stroke, force and power are NaN.
            for metric in self.columns[name][0 if ip is not None else 1]:
                value = float(result[metric][i])
                if np.isfinite(value):
                    continue
                raise StudyError([f"{metric} is not finite ({value}) for "
                                  f"{self._case(ip, ir)}: the response overflowed; check "
                                  f"the record's pga and units"])

    def _has_problem(self, result: dict) -> bool:
        """Whether a case diverged or a metric it has is not finite: one test per column.

        The cases of one kind (building, controlled or not) share their
        metrics; the loop of :meth:`__call__` then names the first problem.
        """
        if any(result.get("diverged") or ()):
            return True
        kinds: dict[tuple, list[int]] = {}
        for i, key in enumerate(result["case_key"]):
            ip, _, name = self.case_of[key]
            kinds.setdefault((name, ip is None), []).append(i)
        for (name, bare), rows in kinds.items():
            for metric in self.columns[name][1 if bare else 0]:
                if not np.isfinite(np.asarray(result[metric], dtype=float)[rows]).all():
                    return True
        return False

    def _case(self, ip, ir) -> str:
        """The case in words: its design point (or the uncontrolled frame) and record."""
        points, rec = self.prep.points, self.prep.records[ir]
        design = "the uncontrolled frame" if ip is None else (
            f"r_paper = {points[ip].r_paper:g}, alpha = {points[ip].alpha:g}, "
            f"mass = {points[ip].mass:g}, delay = {points[ip].delay:g}")
        pga = rec.motion.pga / STANDARD_GRAVITY
        return f"{design} under record {rec.motion.name!r} (PGA {pga:g} g)"
