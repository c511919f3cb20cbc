"""Gain design and one El Centro response for 5, 20 and 50 storeys, against the alternatives.

Run: ``.venv/bin/python benchmarks/bench_building_size.py [--blas-threads N|default]``

Shear buildings built here (equal floors, Rayleigh damping 2 % at the first
two modes, one AMD of 2 % of the building's mass on the roof).  For each
size, in the same run:

* ``design``: :func:`control_design.design_controller` (eq. (18), output
  feedback on the roof and AMD velocities);
* ``simulate``: :func:`control_design.simulate`, all in (the loop's
  matrices, its stability check, the engine, the response's signals);
* ``engine``: :func:`control_design.lifted.recursion`, the engine chosen by
  size (lifted up to ``LIFTED_MAX_STATES`` states, else the step loop), and
  ``lifted`` and ``step``: the two engines forced on the same loop;
* ``forced_response``: ``control.forced_response`` on the exported loop
  (:func:`control_design.loops.closed_loop_statespace`), the python-control
  user's obvious alternative;
* ``plain loop``: ``z = A z + F1 w[k] + F0 w[k-1]`` in a Python ``for``.

Ratios are alternative / ours (above 1: ours faster): ``forced_response``
against ``simulate`` (both from a design to the histories, the exported
system built beforehand), the plain loop against the engine (both from the
loop's matrices).  The results are
checked equal (1e-9 relative) before anything is timed.

Then a study over a structure file of the same building (50 and 70
storeys, ``STUDY_R`` designs and the uncontrolled case the study runs too,
under ``STUDY_RECORDS`` synthetic records of El Centro's length):
``run_study``'s engine time (``StudyResult.elapsed``: the
cases to their metrics, the designs made before) against the plain loop over
the same cases (histories only, no metrics; and with the metrics of each by
:func:`control_design.metrics.peak_metrics_on_grid`), against the same study with the
lifted engine forced at every size (rather than chosen
by size) and against ``simulate`` + ``response_metrics`` one case at a time.
The study's peaks are checked against the one-at-a-time metrics (1e-9) first
(for the first record).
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
if "numpy" in sys.modules:
    _THREADS = "as set when numpy was first imported"
elif _THREADS != "default":  # must precede the first import of numpy
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = _THREADS

import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import control  # noqa: E402
import numpy as np  # noqa: E402

import control_design as cd  # noqa: E402
from control_design.lifted import (  # noqa: E402
    LIFTED_MAX_STATES,
    lifted_recursion,
    recursion,
    step_recursion,
)
from control_design.loops import (  # noqa: E402
    closed_loop_initial_state,
    closed_loop_statespace,
    recursion_matrices,
)

SIZES = (5, 20, 50, 70)
#: Storeys of the building-file studies, and their designs (R in SI).
STUDY_SIZES = (50, 70)
STUDY_R = (2e-9, 3e-9, 5e-9, 1e-8)
#: Synthetic (Kanai-Tajimi) records of El Centro's length in those studies.
STUDY_RECORDS = 8


def shear_building(n: int) -> cd.HPAMDModel:
    """Equal floors of 100 t, storeys of 200 MN/m, Rayleigh 2 %; AMD 2 % on the roof."""
    m, k = 1.0e5, 2.0e8
    M = np.eye(n) * m
    K = np.zeros((n, n))
    for i in range(n):
        K[i, i] += k
        if i + 1 < n:
            K[i + 1, i + 1] += k
            K[i, i + 1] = K[i + 1, i] = -k
    w = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real)[:2])
    a, b = np.linalg.solve([[1 / (2 * w[0]), w[0] / 2], [1 / (2 * w[1]), w[1] / 2]],
                           [0.02, 0.02])
    return cd.HPAMDModel(structure=(M, a * M + b * K, K), mass=0.02 * n * m)


def best_of(func, repeat: int = 5) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        func()
        best = min(best, time.perf_counter() - t0)
    return best


def plain_loop(A, F1, F0, w):
    z = np.zeros((w.size, A.shape[0]))
    for k in range(1, w.size):
        z[k] = A @ z[k - 1] + F1 * w[k] + F0 * w[k - 1]
    return z


def measure(n: int, record) -> str:
    """One row of the table: the times for ``n`` storeys, results checked first."""
    w = record.accel
    model = shear_building(n)
    r = 3e-9  # SI; about 16 % first-mode damping at every size
    design = cd.design_controller(model, r=r)
    A, F1, F0, _ = recursion_matrices(design, "zoh")
    sys_cl = closed_loop_statespace(design)
    x0 = closed_loop_initial_state(design, w[0])
    ref = plain_loop(A, F1, F0, w)
    resp = cd.simulate(design, record)
    out = control.forced_response(sys_cl, record.time, w, x0)
    scale = np.abs(ref).max()
    assert np.abs(resp.state_history - ref).max() <= 1e-9 * scale
    assert np.abs(lifted_recursion(A, F1, F0, w) - ref).max() <= 1e-9 * scale
    assert np.abs(step_recursion(A, F1, F0, w) - ref).max() <= 1e-9 * scale
    assert np.max(np.abs(out.outputs - resp.outputs)
                  / np.abs(resp.outputs).max(axis=1, keepdims=True)) <= 1e-9
    t = {
        "design": best_of(lambda: cd.design_controller(model, r=r)),
        "simulate": best_of(lambda: cd.simulate(design, record)),
        "engine": best_of(lambda: recursion(A, F1, F0, w)),
        "lifted": best_of(lambda: lifted_recursion(A, F1, F0, w)),
        "step": best_of(lambda: step_recursion(A, F1, F0, w)),
        "forced": best_of(lambda: control.forced_response(sys_cl, record.time, w, x0), 3),
        "plain": best_of(lambda: plain_loop(A, F1, F0, w), 3),
    }
    times = " ".join(f"{1e3 * t[key]:>7.2f}ms" for key in
                     ("design", "simulate", "engine", "lifted", "step"))
    return (f"{n:>7} {A.shape[0]:>6} {times} {1e3 * t['forced']:>9.2f}ms "
            f"{1e3 * t['plain']:>7.2f}ms   {t['forced'] / t['simulate']:>6.1f}x "
            f"{t['plain'] / t['engine']:>6.1f}x")


def building_file(path: Path, n: int) -> Path:
    """:func:`shear_building` as a structure file (Rayleigh damping from the file)."""
    path.write_text(f"""name = "{n} storeys"
mass = {[1.0e5] * n}
storey_stiffness = {[2.0e8] * n}
rayleigh = {{modes = [1, 2], ratios = [0.02, 0.02]}}

[amd]
alpha = 4.0
mass = {0.02 * n * 1.0e5}
""", encoding="utf-8")
    return path


def study_row(n: int, folder: Path) -> str:
    """The study of a building file of ``n`` storeys against its alternatives."""
    import control_design.sweep.engine as engine
    from control_design.metrics import METRIC_KEYS, peak_metrics_on_grid
    from control_design.response import response_metrics
    from control_design.sweep import load_study
    from control_design.sweep.run import run_study

    file = building_file(folder / f"b{n}.toml", n)
    spec = folder / f"s{n}.toml"
    spec.write_text(f"""[study]
name = "b{n}"
dt = 0.01

[grid]
building = ["{file}"]
r = {list(STUDY_R)}
alpha = 4

[[records]]
kind = "kanai-tajimi"
count = {STUDY_RECORDS}
seed = 1
s0 = 0.005
duration = 31.18
envelope = {{kind = "amin-ang", rise = 2.0, plateau_end = 12.0, decay = 0.3}}
""", encoding="utf-8")
    study = load_study(spec)
    records = [cd.resample(r.motion, 0.01) for r in study.load_records()]
    model = cd.HPAMDModel(building=study.building(str(file)))
    bare = cd.HPAMDModel(structure=(model.Ms, model.Cs, model.Ks))
    designs = [cd.design_controller(model, r=r, dt=0.01) for r in STUDY_R]
    loops = [recursion_matrices(d, "zoh") for d in designs]
    loops.append(recursion_matrices(None, "zoh", model=bare, dt=0.01))
    models = [model] * len(designs) + [bare]
    cases = len(loops) * len(records)

    def run(tag):
        return run_study(study, folder / f"out{n}{tag}", progress=False, plot=False)

    first = {(row["r_si"], row["record_index"]): row
             for row in run("check").table.to_pylist()}
    for r, d in zip(STUDY_R, designs, strict=True):  # the first record, checked
        row = first[r, 0]
        ref = response_metrics(cd.simulate(d, records[0], "zoh"))["controlled"]
        assert all(abs(row[k] - ref[k]) <= 1e-9 * abs(ref[k]) for k in METRIC_KEYS)
    counter = iter(range(100))
    t_study = min(run(next(counter)).elapsed for _ in range(3))
    auto = engine.LIFTED_MAX_STATES_CASES
    engine.LIFTED_MAX_STATES_CASES = 10**9  # every size lifted, as studies did before
    try:
        t_lifted = min(run(f"L{next(counter)}").elapsed for _ in range(3))
    finally:
        engine.LIFTED_MAX_STATES_CASES = auto

    def plain(metrics: bool):
        for (A, F1, F0, K), m in zip(loops, models, strict=True):
            for rec in records:
                z = plain_loop(A, F1, F0, rec.accel)
                if metrics:
                    peak_metrics_on_grid(z, z @ K, rec.accel, 0.01, m, m is model)

    def api():
        for rec in records:
            b = cd.simulate(None, rec, "zoh", model=model, dt=0.01)
            for d in designs:
                response_metrics(cd.simulate(d, rec, "zoh"), b)

    t_plain = best_of(lambda: plain(False), 2)
    t_plain_metrics = best_of(lambda: plain(True), 2)
    t_api = best_of(api, 2)
    order = loops[0][0].shape[0]
    return (f"{n:>7} {order:>6} {cases:>5} {'lifted' if order <= auto else 'step':>7} "
            f"{t_study:>9.2f}s {t_lifted:>9.2f}s {t_plain:>9.2f}s "
            f"{t_plain_metrics:>9.2f}s {t_api:>9.2f}s   "
            f"{t_plain / t_study:>6.2f}x {t_plain_metrics / t_study:>6.2f}x "
            f"{t_lifted / t_study:>6.2f}x {t_api / t_study:>6.2f}x")


def main() -> int:
    record = cd.resample(cd.load_record(), 0.01)
    print(f"El Centro, {record.accel.size} samples at 0.01 s; BLAS threads: {_THREADS}; "
          f"lifted engine up to {LIFTED_MAX_STATES} states")
    print(f"{'storeys':>7} {'states':>6} {'design':>9} {'simulate':>9} {'engine':>9} "
          f"{'lifted':>9} {'step':>9} {'forced_resp':>11} {'plain':>9}   ratios: "
          f"forced_resp/simulate plain/engine")
    for n in SIZES:
        print(measure(n, record), flush=True)
    print(f"\nStudies of a building file: ({len(STUDY_R)} designs + the uncontrolled "
          f"case) x {STUDY_RECORDS} records of 3,119 steps (engine time; plain: the "
          f"same cases' histories in a Python loop, no metrics; +metrics: and "
          f"peak_metrics_on_grid of them; api: simulate + response_metrics per design)")
    print(f"{'storeys':>7} {'states':>6} {'cases':>5} {'engine':>7} {'study':>10} "
          f"{'lifted':>10} {'plain':>10} {'+metrics':>10} {'api':>10}   ratios: "
          f"plain/study plain+metrics/study lifted/study api/study")
    with tempfile.TemporaryDirectory() as folder:
        for n in STUDY_SIZES:
            print(study_row(n, Path(folder)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
