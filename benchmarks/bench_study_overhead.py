"""Per-case overhead of ``run_study`` against its engine alone (run on demand).

The engine alone is the same computation without the study machinery:
design the gains, build and stack the loop systems, generate the ground
motions, then :func:`control_design.sweep.engine.case_metrics` in chunks of
``chunk_cases`` (the chunks' part is also timed by itself).  ``run_study``
(in-process scheduler, no plot) adds the case keys, planning, Dask and the
Parquet and CSV files.  Both are timed in the same run, alternately, best of
``--repeat``; the goal is a ratio of at most 1.3.

Usage: ``python benchmarks/bench_study_overhead.py [--cases 1000] [--repeat 3]``.
"""

from __future__ import annotations

import sys
import tempfile
import time

import numpy as np
from bench_study import study_of

from control_design.gain import design_controller
from control_design.lifted import lifted_operators
from control_design.loop_systems import loop_system, stack_systems
from control_design.model import HPAMDModel
from control_design.sweep.engine import case_metrics
from control_design.sweep.run import run_study
from control_design.sweep.schedulers import single_threaded_blas

SHAPES = {1000: (20, 50), 10_000: (100, 100)}


def engine_alone(study) -> tuple[float, float]:
    """Seconds of (the whole computation, its chunks' part) without the machinery."""
    with single_threaded_blas():
        t0 = time.perf_counter()
        points = study.design_points()
        records = [r.motion.accel for r in study.load_records()]
        systems = [loop_system(design_controller(HPAMDModel(alpha=p.alpha, mass=p.mass),
                                                 r=p.r_si, dt=study.dt),
                               study.evaluation, p.delay, p.law) for p in points]
        systems.append(loop_system(None, study.evaluation, model=HPAMDModel(), dt=study.dt))
        stack = stack_systems(systems)
        cases = [(i, j) for i in range(len(systems)) for j in range(len(records))]
        t1 = time.perf_counter()
        ops = lifted_operators(stack["A"], stack["F1"], stack["F0"])
        for start in range(0, len(cases), study.chunk_cases):
            chunk = cases[start:start + study.chunk_cases]
            W = np.stack([records[j] for _, j in chunk])
            case_metrics(stack, np.array([i for i, _ in chunk]), W, study.dt, ops=ops)
        t2 = time.perf_counter()
    return t2 - t0, t2 - t1


def study_wall(study) -> float:
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        run_study(study, out, scheduler="local", progress=False, plot=False)
        return time.perf_counter() - t0


def main(argv) -> None:
    n = int(argv[argv.index("--cases") + 1]) if "--cases" in argv else 1000
    repeat = int(argv[argv.index("--repeat") + 1]) if "--repeat" in argv else 3
    study = study_of(*SHAPES[n])
    engine, chunks, wall = [], [], []
    for _ in range(repeat):
        e, c = engine_alone(study)
        engine.append(e)
        chunks.append(c)
        wall.append(study_wall(study))
    e, c, w = min(engine), min(chunks), min(wall)
    # The study also runs the uncontrolled frame once per record.
    n_run = n + len(study.load_records())
    print(f"{n_run} cases: engine alone {1e3 * e / n_run:.3f} ms/case (chunks "
          f"{1e3 * c / n_run:.3f}), run_study {1e3 * w / n_run:.3f} ms/case: "
          f"ratio {w / e:.2f} to the engine (goal <= 1.3), {w / c:.2f} to its chunks")


if __name__ == "__main__":
    main(sys.argv[1:])
