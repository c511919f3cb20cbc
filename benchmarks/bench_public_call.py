"""The public call ``simulate`` against ``control.forced_response``, now and at a base commit.

Run: ``.venv/bin/python benchmarks/bench_public_call.py [--base COMMIT] [--rounds N]
[--study 10000]``

For the paper's frame (12 states) and a 20-storey shear building (42
states, :func:`bench_building_size.shear_building`), each over El Centro at
0.01 s (3,119 steps), in the same run:

* ``forced_response``: ``control.forced_response`` on the exported loop
  ``closed_loop_statespace(design)`` from ``closed_loop_initial_state``, the
  python-control user's obvious alternative;
* ``simulate``: ``control_design.simulate(design, record)``, a
  ``control.TimeResponseData``, the same design again (a script that runs
  one design under several records);
* ``simulate, new design``: the same for a design object simulated for the
  first time (``dataclasses.replace(design)``: its loop is built again).

The outputs of both are checked equal (1e-9 relative per output) before
anything is timed.  Each figure is the best of ``--rounds`` rounds (each
round a fresh interpreter per version, the versions taking turns; within a
round the alternatives take turns, each called 10 times).

Then under load: two processes spinning on the two cores, the BLAS library
left at its default threads (``OPENBLAS_NUM_THREADS`` unset, as in a user's
script), ``simulate`` of the paper's frame.  With ``--study 10000``, last,
``bench_study.py``'s study of that many cases in-process (wall and CPU time:
on a shared machine the CPU time is the steadier figure).

``--base COMMIT`` (default: the branch's merge base with main) measures the
same in a child interpreter with that commit's ``control_design`` (from
``git archive``), so that today's and the working tree's figures come from
one run on one machine.  The machine is shared: compare ratios within a run.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def _measure(rounds: int) -> dict:
    """Times (s) of the alternatives for 5 and 20 storeys in this interpreter."""
    import control
    import numpy as np

    import control_design as cd
    from control_design.records import load_record, resample

    sys.path.insert(0, str(HERE))
    from bench_building_size import shear_building

    record = resample(load_record("elcentro"), 0.01)
    out = {}
    for storeys in (5, 20):
        if storeys == 5:
            design = cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=6e-7)
        else:
            design = cd.design_controller(shear_building(storeys), r=3e-9)
        sys_cl = cd.closed_loop_statespace(design)
        x0 = cd.closed_loop_initial_state(design, record.accel[0])

        def forced(sys_cl=sys_cl, x0=x0):
            return control.forced_response(sys_cl, record.time, record.accel, x0)

        def warm(design=design):
            return cd.simulate(design, record)

        def cold(design=design):
            return cd.simulate(dataclasses.replace(design), record)

        ref, ours = forced().outputs, warm().outputs
        scale = np.abs(ref).max(axis=1, keepdims=True)
        assert np.all(np.abs(ours - ref) <= 1e-9 * scale), "simulate != forced_response"
        best = {"forced_response": np.inf, "simulate": np.inf, "simulate_new_design": np.inf}
        for _ in range(rounds):
            # As many calls of each: the best of fewer calls would be slower
            # on a shared machine, and flatter the ratios.
            for key, func, number in (("forced_response", forced, 10), ("simulate", warm, 10),
                                      ("simulate_new_design", cold, 10)):
                for _ in range(number):
                    t0 = time.perf_counter()
                    func()
                    best[key] = min(best[key], time.perf_counter() - t0)
        out[f"{storeys}_storeys"] = best
    return out


def _loaded(rounds: int) -> dict:
    """``simulate`` of the paper's frame (s), the BLAS library at its default threads."""
    import control_design as cd
    from control_design.records import load_record, resample

    record = resample(load_record("elcentro"), 0.01)
    design = cd.design_controller(cd.HPAMDModel(alpha=4), r_paper=6e-7)
    cd.simulate(design, record)
    best = float("inf")
    for _ in range(rounds * 10):
        t0 = time.perf_counter()
        cd.simulate(design, record)
        best = min(best, time.perf_counter() - t0)
    return {"simulate_loaded_default_threads": best}


def _study(cases: int) -> dict:
    """``run_study`` in-process of ``cases`` cases (bench_study.py's study): wall and CPU (s)."""
    sys.path.insert(0, str(HERE))
    from bench_study import SIZES, study_of

    from control_design.sweep.run import run_study

    study = study_of(*SIZES[cases])
    with tempfile.TemporaryDirectory() as out:
        wall, cpu = time.perf_counter(), time.process_time()
        res = run_study(study, out, scheduler="local", progress=False, plot=False)
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    return {"study_cases": res.n_cases, "study_wall_s": wall, "study_cpu_s": cpu,
            "study_engine_s": res.elapsed}


def _child(source: Path | None, what: str, rounds: int) -> dict:
    env = {k: v for k, v in os.environ.items()
           if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
                        "HPAMD_BLAS_THREADS")}
    if what == "measure":
        env["OPENBLAS_NUM_THREADS"] = "1"  # as bench_response.py: the engines, not the threads
    env["PYTHONPATH"] = str(source if source is not None else ROOT)
    if what.startswith("study"):
        env["OPENBLAS_NUM_THREADS"] = "1"  # as a study's workers run
    out = subprocess.run([sys.executable, str(Path(__file__)), "--child", what,
                          "--rounds", str(rounds)], env=env, capture_output=True, text=True,
                         check=True, cwd=source or ROOT)
    return json.loads(out.stdout.splitlines()[-1])


def _under_load(source: Path | None, rounds: int) -> dict:
    spin = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        time.sleep(0.5)
        return _child(source, "loaded", rounds)
    finally:
        for p in spin:
            p.kill()
            p.wait()


def _base_commit(base: str | None) -> str:
    ref = base or subprocess.run(["git", "merge-base", "HEAD", "main"], cwd=ROOT, text=True,
                                 capture_output=True, check=True).stdout.strip()
    return subprocess.run(["git", "rev-parse", "--short", ref], cwd=ROOT, text=True,
                          capture_output=True, check=True).stdout.strip()


def _export(commit: str, folder: Path) -> Path:
    archive = subprocess.run(["git", "archive", commit, "control_design", "benchmarks"],
                             cwd=ROOT, capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)
    return folder


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", help="commit of today's figures (default: merge base)")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--study", type=int, default=0, choices=(0, 1000, 10_000),
                        help="also time an in-process study of this many cases (default: none)")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        result = (_measure(args.rounds) if args.child == "measure" else
                  _loaded(args.rounds) if args.child == "loaded" else
                  _study(int(args.child.removeprefix("study"))))
        print(json.dumps(result))
        return 0
    commit = _base_commit(args.base)
    runs: dict = {"base": {}, "now": {}}
    with tempfile.TemporaryDirectory() as tmp:
        sources = {"base": _export(commit, Path(tmp)), "now": None}
        # The two versions take turns, one round each, so that a change of
        # the machine's load falls on both; each keeps its best times.
        for _ in range(args.rounds):
            for version, source in sources.items():
                for size, times in _child(source, "measure", 1).items():
                    best = runs[version].setdefault(size, times)
                    for key, value in times.items():
                        best[key] = min(best[key], value)
        for version, source in sources.items():
            runs[version].update(_under_load(source, args.rounds))
        if args.study:
            for version, source in sources.items():
                runs[version].update(_child(source, f"study{args.study}", 1))
    print(f"El Centro (3,119 steps at 0.01 s); base {commit} and the working tree, one run; "
          f"load before: {os.getloadavg()[0]:.2f}")
    print(f"{'':24} {'base ms':>9} {'ratio':>7} {'now ms':>9} {'ratio':>7}   "
          f"(ratio: forced_response / the call)")
    for size in ("5_storeys", "20_storeys"):
        print(size.replace("_", " "))
        for key in ("forced_response", "simulate", "simulate_new_design"):
            b, n = runs["base"][size], runs["now"][size]
            print(f"  {key:22} {1e3 * b[key]:>9.3f} {b['forced_response'] / b[key]:>6.1f}x "
                  f"{1e3 * n[key]:>9.3f} {n['forced_response'] / n[key]:>6.1f}x")
    b, n = (runs[k]["simulate_loaded_default_threads"] for k in ("base", "now"))
    print(f"simulate under load (2 spinning processes), default BLAS threads: base "
          f"{1e3 * b:.3f} ms, now {1e3 * n:.3f} ms ({b / n:.1f}x)")
    if args.study:
        b, n = runs["base"], runs["now"]
        print(f"study of {n['study_cases']} cases in-process: base {b['study_wall_s']:.2f} s "
              f"wall ({b['study_cpu_s']:.2f} s CPU), now {n['study_wall_s']:.2f} s wall "
              f"({n['study_cpu_s']:.2f} s CPU): {b['study_wall_s'] / n['study_wall_s']:.2f}x "
              f"wall, {b['study_cpu_s'] / n['study_cpu_s']:.2f}x CPU")
    print(json.dumps(runs))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
