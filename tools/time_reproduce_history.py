"""Wall time of ``hpamd reproduce`` at earlier commits and in the working tree, in one run.

    python tools/time_reproduce_history.py [--base COMMIT ...] [--repeat N]

Each base commit is checked out with ``git worktree add`` in a temporary
folder and run with this interpreter and ``PYTHONPATH`` set to that tree
(as in ``compare_reproduce.py``), so every side runs its own
``control_design`` with the same installed libraries, the same environment
(BLAS threads included: each side keeps its own default) and the same load.
The working tree also runs with ``--workers 1`` (the sections, and their
figures, one after the other in one process).  The sides run in turn,
``--repeat`` times; the best time of each is kept and the ratios base /
working tree are printed (> 1: the working tree is faster), for the wall
time and for the CPU time (user + system of the run and its workers, which
the other programs on the machine disturb less); also the median and range
of the wall-time ratios run by run (the sides of a run follow one another).
With ``--busy N``, N processes that only spin run beside every side, as on
a machine shared with a test suite or another job (multi-threaded BLAS then
competes with them for the cores).
A base whose report stops where scipy refuses an LQR design (see
``compare_reproduce.BASE_MENDS``) is mended to skip that design, and the run says so.
The default bases are 59ba180 (the main before the one-BLAS-thread default
and the layout) and 5919f43 (the main this branch started from).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from compare_reproduce import ROOT, mend_base, run_reproduce  # noqa: E402

DEFAULT_BASES = ("59ba180", "5919f43")
SERIAL = "working tree --workers 1"


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", action="append", default=None, metavar="COMMIT",
                        help=f"commit to time (repeatable; default {' '.join(DEFAULT_BASES)})")
    parser.add_argument("--repeat", type=int, default=1, metavar="N",
                        help="runs of each side, best kept (default 1)")
    parser.add_argument("--busy", type=int, default=0, metavar="N",
                        help="spinning processes beside the runs (default 0: none)")
    args = parser.parse_args(argv)
    bases = args.base or list(DEFAULT_BASES)
    sides = (*bases, "working tree", SERIAL)
    times: dict[str, list[float]] = {b: [] for b in sides}
    cpu: dict[str, list[float]] = {b: [] for b in sides}
    print(f"load average before: {_load()} (on {os.cpu_count()} cores)", flush=True)
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
            for _ in range(args.busy)]
    if busy:
        print(f"{len(busy)} spinning process(es) beside the runs", flush=True)
    with tempfile.TemporaryDirectory(prefix="bench-reproduce-") as tmp:
        tmp = Path(tmp)
        trees = {}
        try:
            for b in bases:
                trees[b] = tmp / f"tree-{b}"
                subprocess.run(["git", "worktree", "add", "--detach", "--quiet",
                                str(trees[b]), b], cwd=ROOT, check=True)
                mend_base(trees[b], b)
            trees["working tree"] = trees[SERIAL] = ROOT
            for k in range(args.repeat):
                for side, tree in trees.items():
                    extra = ("--workers", "1") if side == SERIAL else ()
                    cpu0 = _children_cpu()
                    seconds = run_reproduce(tree, tmp / f"out-{k}-{sides.index(side)}", extra)
                    times[side].append(seconds)
                    cpu[side].append(_children_cpu() - cpu0)
                    print(f"run {k + 1}: {side}: {seconds:.1f} s (CPU {cpu[side][-1]:.1f} s)",
                          flush=True)
        finally:
            for proc in busy:
                proc.kill()
                proc.wait()
            for b in bases:
                if b in trees:
                    subprocess.run(["git", "worktree", "remove", "--force", str(trees[b])],
                                   cwd=ROOT, check=False)
    print(f"load average after: {_load()}")
    best = {side: min(ts) for side, ts in times.items()}
    best_cpu = {side: min(ts) for side, ts in cpu.items()}
    print(f"hpamd reproduce, best of {args.repeat} (s): "
          + ", ".join(f"{side} {t:.1f}" for side, t in best.items()))
    print(f"CPU time, best of {args.repeat} (s): "
          + ", ".join(f"{side} {t:.1f}" for side, t in best_cpu.items()))
    for b in (*bases, SERIAL):
        # Each run's sides follow one another: their ratio is a pair, less
        # moved by a machine whose speed drifts between runs than the bests.
        paired = sorted(tb / tw for tb, tw in zip(times[b], times["working tree"], strict=True))
        print(f"speed-up of the working tree over {b}: {best[b] / best['working tree']:.2f}x "
              f"wall, {best_cpu[b] / best_cpu['working tree']:.2f}x CPU; run by run "
              f"{statistics.median(paired):.2f}x wall (median; {paired[0]:.2f}-{paired[-1]:.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
