"""Benchmark of the response engine against ``control.forced_response``.

Run: ``.venv/bin/python benchmarks/bench_response.py [--blas-threads N|default]``

Goals: one El Centro response (3,119 steps, 12 states) at least 30x
faster than ``control.forced_response`` on the same discrete system and equal
to it to 1e-9 relative; a batch of 1,000 designs in under 2 s.  Both are
measured in the same run, and the ratios printed.

BLAS threads: by default the benchmark runs OpenBLAS single-threaded, since
on a busy 2-core machine small threaded products are erratic (up to 50x
slower); ``--blas-threads default`` leaves the library's choice.
"""

from __future__ import annotations

import os
import sys


def _blas_threads_from_argv() -> str:
    value = "1"
    if "--blas-threads" in sys.argv:
        value = sys.argv[sys.argv.index("--blas-threads") + 1]
    return value


_THREADS = _blas_threads_from_argv()
if "numpy" in sys.modules:  # e.g. run by run_all.py after another benchmark
    _THREADS = "as set when numpy was first imported"
elif _THREADS != "default":  # must precede the first import of numpy
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = _THREADS

import time  # noqa: E402

import control  # noqa: E402
import numpy as np  # noqa: E402

import control_design as cd  # noqa: E402
from control_design.lifted import lifted_recursion  # noqa: E402
from control_design.loops import recursion_matrices  # noqa: E402
from control_design.records import load_record, resample  # noqa: E402
from control_design.response import (  # noqa: E402
    batch_metrics,  # noqa: E402
    simulate,
    simulate_batch,
)


def best_of(func, repeat: int, number: int = 1) -> float:
    """Best mean time of ``number`` calls over ``repeat`` rounds (s)."""
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            func()
        best = min(best, (time.perf_counter() - t0) / number)
    return best


def main() -> None:
    print(f"BLAS threads: {_THREADS}; numpy {np.__version__}, control {control.__version__}")
    record = resample(load_record(), 0.01)
    w = record.accel
    design = cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=6e-7)
    A, F1, F0, _ = recursion_matrices(design, "zoh")
    # The same discrete system for python-control, in causal form (ξ = z - F1 w).
    sysd = control.ss(A, (A @ F1 + F0)[:, None], np.eye(12), F1[:, None], 0.01)

    def reference():
        return control.forced_response(sysd, T=record.time, U=w, X0=-F1 * w[0]).outputs.T

    z_ref = reference()
    z = lifted_recursion(A, F1, F0, w)
    err = np.max(np.abs(z - z_ref)) / np.max(np.abs(z_ref))

    t_ref = best_of(reference, repeat=5)
    t_engine = best_of(lambda: lifted_recursion(A, F1, F0, w), repeat=7, number=50)
    t_simulate = best_of(lambda: simulate(design, record), repeat=7, number=20)
    print(f"\nOne El Centro response ({w.size} steps, 12 states), zoh, alpha = 4:")
    print(f"  control.forced_response        {1e3 * t_ref:8.3f} ms")
    print(f"  lifted_recursion (engine)      {1e3 * t_engine:8.3f} ms   "
          f"{t_ref / t_engine:6.1f}x faster (goal >= 30x)")
    print(f"  simulate() incl. loop matrices {1e3 * t_simulate:8.3f} ms   "
          f"{t_ref / t_simulate:6.1f}x faster")
    print(f"  max relative difference        {err:.2e}   (goal <= 1e-9)")

    n_batch = 1000
    alphas = (1.0, 2.0, 4.0, 3.0)
    r_grid = np.geomspace(1e-6, 1e-4, n_batch // len(alphas))  # zoh-stable for every α
    t0 = time.perf_counter()
    designs = [cd.design_controller(cd.HPAMDModel(alpha=a), r_paper=r)
               for a in alphas for r in r_grid]
    t_design = time.perf_counter() - t0

    def histories():
        for start in range(0, n_batch, 100):
            simulate_batch(designs[start:start + 100], record)

    t_batch = best_of(histories, repeat=3)
    t_metrics = best_of(lambda: batch_metrics(designs, record), repeat=3)
    print(f"\nBatch of {n_batch} designs (alpha = 1, 2, 3, 4; R on a log grid):")
    print(f"  gain designs (eq. 18)                 {t_design:7.3f} s  (not part of the goal)")
    print(f"  simulate_batch, full histories         {t_batch:7.3f} s  "
          f"(goal < 2 s; {1e3 * t_batch / n_batch:.3f} ms a design)")
    print(f"  batch_metrics (histories + metrics)    {t_metrics:7.3f} s")
    print(f"  control.forced_response, estimated     {n_batch * t_ref:7.3f} s  "
          f"({n_batch * t_ref / t_batch:.0f}x the batch)")


if __name__ == "__main__":
    main()
