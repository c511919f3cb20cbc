"""Parameter-study throughput (run on demand: ``make bench`` or directly).

Measures, in the same run:

* ``run_study`` wall time and cases per second against the number of cases
  (10, 100, 1,000, 10,000 design x record cases of El Centro length: 3,119
  steps at 0.01 s) in-process (``--scheduler local``) and on a
  ``LocalCluster`` of 1 and 2 worker processes;
* the same cases looped one at a time through ``hpamd simulate``'s API
  (``design_controller``, ``simulate`` of the design and of the uncontrolled
  frame, ``response_metrics``): the obvious alternative, timed right before
  each study run (same load) with BLAS limited to one thread like the study's
  workers (with OpenBLAS threads it is about 5x slower on a busy machine).

Each figure is the median of ``--repeat`` runs (default 3), every run into a
fresh output folder (nothing reused), the schedulers taking turns; the
machine's 1-minute load average before each run is printed beside it.  Goal: 10,000 cases in
under 60 s on the 2-core machine.  Other jobs share the machine: figures are
noisy, compare ratios within one run.

The engine runs with glibc's heap kept between chunks, in-process and in
the worker processes (:mod:`control_design.heap`), not with Dask's
``MALLOC_TRIM_THRESHOLD_=65536``: with Dask's setting one worker process ran
the engine at 899 cases/s against 1,547 without (``HPAMD_HEAP=default`` to
compare).

Usage: ``python benchmarks/bench_study.py [--quick] [--cases N] [--repeat N] [--json]``
(``--cases 10000``: that size only).  The last lines give the ratio of 2 to 1
worker processes with the load the machine had before those runs and before
and after the benchmark: ``python benchmarks/bench_study.py --cases 10000``
on an otherwise idle machine checks the 1.5x goal.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time

import numpy as np

# The toolbox is imported inside the functions: a LocalCluster's workers are
# spawned, and Python's "spawn" runs the main script's module-level imports
# again in every worker (measured: 1.5 s more per cluster start with the
# toolbox imported here).  The study's own worker code imports what it needs.

#: El Centro's length at 0.01 s: 3,119 samples = 31.18 s.
DURATION = 31.18
#: (design points, records) for each case count.
SIZES = {10: (10, 1), 100: (10, 10), 1000: (20, 50), 10_000: (100, 100)}


def study_of(n_points: int, n_records: int):
    from control_design.sweep.spec import Study

    return Study.from_dict({
        "study": {"name": f"bench-{n_points * n_records}"},
        "grid": {"r_paper": {"geomspace": [1e-6, 1e-5], "num": n_points}, "alpha": 4},
        "records": [{"kind": "kanai-tajimi", "count": n_records, "seed": 1, "s0": 0.005,
                     "duration": DURATION,
                     "envelope": {"kind": "amin-ang", "rise": 2.0, "plateau_end": 12.0,
                                  "decay": 0.3}}],
    })


def time_study(study, scheduler: str, workers: int | None) -> dict:
    """One run: wall and engine seconds, and the machine's 1-minute load before it."""
    from control_design.sweep.run import run_study

    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        res = run_study(study, out, scheduler=scheduler, workers=workers,
                        progress=False, plot=False)
        wall = time.perf_counter() - t0
    return {"cases": res.n_cases, "wall_s": wall, "engine_s": res.elapsed,
            "computed": res.n_computed, "load": load}


def summarise(runs: list[dict]) -> dict:
    wall = float(np.median([r["wall_s"] for r in runs]))
    engine = float(np.median([r["engine_s"] for r in runs]))
    n = runs[0]["cases"]
    return {"cases": n, "wall_s": wall, "engine_s": engine, "cases_per_s": n / wall,
            "engine_cases_per_s": runs[0]["computed"] / engine,
            "load_1min": [round(r["load"], 2) for r in runs]}


def time_one_at_a_time(study, n_cases: int) -> float:
    """Seconds per case of the simulate API, looped (median over n_cases cases)."""
    from control_design import HPAMDModel, design_controller
    from control_design.response import response_metrics, simulate

    records = [r.motion for r in study.load_records()]
    points = study.design_points()
    times = []
    for i in range(n_cases):
        pt, rec = points[i % len(points)], records[i % len(records)]
        t0 = time.perf_counter()
        design = design_controller(HPAMDModel(alpha=pt.alpha, mass=pt.mass), r=pt.r_si)
        resp = simulate(design, rec, "zoh")
        bare = simulate(None, rec, "zoh", model=design.model, dt=design.dt)
        response_metrics(resp, bare)
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main(argv: list[str]) -> dict:
    from control_design.sweep.schedulers import single_threaded_blas

    quick = "--quick" in argv
    repeat = int(argv[argv.index("--repeat") + 1]) if "--repeat" in argv else 3
    sizes = {k: v for k, v in SIZES.items() if not quick or k <= 1000}
    if "--cases" in argv:
        n = int(argv[argv.index("--cases") + 1])
        sizes = {n: SIZES[n]}
    results: dict = {"repeat": repeat, "runs": [], "cpus": os.cpu_count(),
                     "load_1min_before": round(os.getloadavg()[0], 2)}
    loop_study = study_of(10, 10)
    schedulers = (("local", None), ("processes", 1), ("processes", 2))
    for p, m in sizes.values():
        study = study_of(p, m)
        # The schedulers take turns within each repeat, so that a change of
        # the machine's load (other jobs) falls on all of them alike.
        runs: dict = {s: [] for s in schedulers}
        loop: dict = {s: [] for s in schedulers}
        for _ in range(repeat):
            for sched in schedulers:
                # The loop is timed right before each study run (same load),
                # with single-threaded BLAS like the study's workers: with
                # OpenBLAS threads on a busy 2-core machine it is 5x slower.
                with single_threaded_blas():
                    loop[sched].append(time_one_at_a_time(loop_study, 60))
                runs[sched].append(time_study(study, *sched))
        for (scheduler, workers) in schedulers:
            row = summarise(runs[scheduler, workers])
            per_case = float(np.median(loop[scheduler, workers]))
            row.update(scheduler=scheduler, workers=workers or 1,
                       simulate_api_s_per_case=per_case,
                       speedup_vs_simulate_loop=per_case * row["cases"] / row["wall_s"])
            results["runs"].append(row)
    by = {(r["cases"], r["scheduler"], r["workers"]): r for r in results["runs"]}
    results["speedup_2_vs_1_workers"] = {
        n: by[(n, "processes", 1)]["wall_s"] / by[(n, "processes", 2)]["wall_s"]
        for n in sizes}
    # The same ratio of the engine time alone (run_tasks: shipping the systems
    # and records, the chunks, writing them), without starting the cluster.
    results["engine_speedup_2_vs_1_workers"] = {
        n: by[(n, "processes", 1)]["engine_s"] / by[(n, "processes", 2)]["engine_s"]
        for n in sizes}
    # The load the 1- and 2-worker runs saw (1-minute averages before each):
    # the 1.5x goal is for two otherwise idle cores, i.e. a load near 0.
    results["load_1min_of_worker_runs"] = {
        n: sorted(by[(n, "processes", 1)]["load_1min"] + by[(n, "processes", 2)]["load_1min"])
        for n in sizes}
    results["load_1min_after"] = round(os.getloadavg()[0], 2)
    return results


if __name__ == "__main__":
    res = main(sys.argv[1:])
    if "--json" in sys.argv:
        print(json.dumps(res, indent=2))
    else:
        print(f"{'cases':>6} {'scheduler':>10} {'workers':>7} {'wall s':>8} "
              f"{'cases/s':>9} {'engine cases/s':>15} {'loop ms/case':>13} {'vs loop':>8}")
        for r in res["runs"]:
            print(f"{r['cases']:>6} {r['scheduler']:>10} {r['workers']:>7} "
                  f"{r['wall_s']:>8.2f} {r['cases_per_s']:>9.0f} "
                  f"{r['engine_cases_per_s']:>15.0f} "
                  f"{1e3 * r['simulate_api_s_per_case']:>13.2f} "
                  f"{r['speedup_vs_simulate_loop']:>7.1f}x  load {r['load_1min']}")
        print(f"{res['cpus']} CPUs; 1-minute load {res['load_1min_before']} before the "
              f"benchmark, {res['load_1min_after']} after")
        for n, s in res["speedup_2_vs_1_workers"].items():
            loads = res["load_1min_of_worker_runs"][n]
            e = res["engine_speedup_2_vs_1_workers"][n]
            print(f"2 vs 1 worker processes at {n} cases: x{s:.2f} wall, x{e:.2f} engine "
                  f"(goal x1.5 on two otherwise idle cores; load before these runs "
                  f"{loads[0]}-{loads[-1]})")
